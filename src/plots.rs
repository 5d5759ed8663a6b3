//! What the studies draw: sweep curves (Figs. 11, 13, 15, 17, 19–22),
//! overlaid transients (Figs. 12, 14, 16), spectra (Figs. 4, 5) and
//! response comparisons. Each builds a [`Chart`] for [`crate::render`].

use crate::compiler::Program;
use crate::engine::Trace;
use crate::render::{Chart, Panel, Series, Style};
use crate::study::{Evaluation, Status};

/// `unit²`, with parentheses where the unit is a ratio.
pub fn squared(unit: &str) -> String {
    if unit.is_empty() {
        "1".into()
    } else if unit.contains('/') {
        format!("({unit})²")
    } else {
        format!("{unit}²")
    }
}

/// Mean squares of every meter, and the first criterion, against one
/// parameter; invalid points marked.
pub fn sweep_chart(
    p: &Program,
    name: &str,
    unit: &str,
    values: &[f64],
    evals: &[Evaluation],
    subtitle: String,
) -> Chart {
    let valid: Vec<bool> = evals.iter().map(|e| e.status == Status::Valid).collect();
    let pick = |f: &dyn Fn(&Evaluation) -> f64| -> Vec<f64> {
        evals
            .iter()
            .zip(&valid)
            .map(|(e, ok)| if *ok { f(e) } else { f64::NAN })
            .collect()
    };
    let invalid: Vec<f64> = values
        .iter()
        .zip(&valid)
        .filter(|(_, ok)| !**ok)
        .map(|(v, _)| *v)
        .collect();
    let mark = |series: &mut Vec<Series>| {
        if !invalid.is_empty() {
            series.push(Series {
                label: "no reading (unstable, diverged or overloaded)".into(),
                xs: invalid.clone(),
                ys: vec![0.0; invalid.len()],
                style: Style::Invalid,
            });
        }
    };
    let mut panels = Vec::new();
    for (i, m) in p.meters.iter().enumerate() {
        let var = &p.variables[m.variable];
        let mut series = vec![Series {
            label: format!("mean square of {}", var.name),
            xs: values.to_vec(),
            ys: pick(&|e| e.mean_squares[i]),
            style: Style::LineDots,
        }];
        mark(&mut series);
        panels.push(Panel {
            y_label: format!("{} mean square ({})", var.name, squared(&var.unit)),
            series,
            limits: vec![],
        });
    }
    if let Some(c) = p.criteria.first() {
        let mut series = vec![Series {
            label: format!("{} ({})", c.name, c.source),
            xs: values.to_vec(),
            ys: pick(&|e| e.criteria[0].machine),
            style: Style::LineDots,
        }];
        mark(&mut series);
        panels.push(Panel {
            y_label: format!("{} (V²·macsec)", c.name),
            series,
            limits: vec![],
        });
    }
    Chart {
        title: format!("{}: sweep of {name}", p.title),
        subtitle,
        x_label: format!("{name} ({unit})"),
        panels,
    }
}

/// Recorder traces of several runs overlaid, one panel per channel.
pub fn transient_chart(p: &Program, runs: &[(String, Trace)], subtitle: String) -> Chart {
    let channels = runs.first().map_or(vec![], |(_, t)| t.channels.clone());
    let panels = channels
        .iter()
        .enumerate()
        .map(|(c, &comp)| {
            let name = &p.components[comp].name;
            let y_label = match p.variable_at(comp) {
                Some(v) => format!(
                    "{name}: {} × {} V/{} (V)",
                    v.name,
                    v.volts_per_unit,
                    if v.unit.is_empty() { "unit" } else { &v.unit }
                ),
                None => format!("{name} (V)"),
            };
            Panel {
                y_label,
                series: runs
                    .iter()
                    .map(|(label, t)| {
                        Series::line(label.clone(), t.times.clone(), t.values[c].clone())
                    })
                    .collect(),
                limits: vec![p.reference, -p.reference],
            }
        })
        .collect();
    Chart {
        title: format!("{}: transient response", p.title),
        subtitle,
        x_label: "machine time τ (macsecs)".into(),
        panels,
    }
}

/// One curve: legend, abscissae, ordinates.
pub type Curve = (String, Vec<f64>, Vec<f64>);

/// Curves `y(x)` on one panel each: `(y label, curves)`.
pub fn curves(
    title: String,
    subtitle: String,
    x_label: String,
    panels: Vec<(String, Vec<Curve>)>,
) -> Chart {
    Chart {
        title,
        subtitle,
        x_label,
        panels: panels
            .into_iter()
            .map(|(y_label, series)| Panel {
                y_label,
                series: series
                    .into_iter()
                    .map(|(l, x, y)| Series::line(l, x, y))
                    .collect(),
                limits: vec![],
            })
            .collect(),
    }
}
