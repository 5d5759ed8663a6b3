//! What the studies draw: sweep curves (Figs. 11, 13, 15, 17, 19–22),
//! overlaid transients (Figs. 12, 14, 16), spectra (Figs. 4, 5) and
//! response comparisons. Each builds a [`Chart`] for [`crate::render`].

use crate::engine::Trace;
use crate::program::Program;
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

/// One sweep to draw: legend, values of the parameter, evaluations.
pub type SweepLine<'a> = (String, &'a [f64], &'a [Evaluation]);

/// Mean squares of every meter, and the first criterion, against one
/// parameter, for one or more sweeps overlaid; invalid points marked.
pub fn sweep_chart(
    p: &Program,
    name: &str,
    unit: &str,
    sweeps: &[SweepLine],
    subtitle: String,
) -> Chart {
    let invalid: Vec<f64> = sweeps
        .iter()
        .flat_map(|(_, xs, evals)| {
            xs.iter()
                .zip(evals.iter())
                .filter(|(_, e)| e.status != Status::Valid)
                .map(|(x, _)| *x)
        })
        .collect();
    let panel = |y_label: String, value: &dyn Fn(&Evaluation) -> f64| {
        let mut series: Vec<Series> = sweeps
            .iter()
            .map(|(label, xs, evals)| Series {
                label: label.clone(),
                xs: xs.to_vec(),
                ys: evals
                    .iter()
                    .map(|e| {
                        if e.status == Status::Valid {
                            value(e)
                        } else {
                            f64::NAN
                        }
                    })
                    .collect(),
                style: Style::LineDots,
            })
            .collect();
        if !invalid.is_empty() {
            series.push(Series {
                label: "no reading (unstable, diverged or overloaded)".into(),
                xs: invalid.clone(),
                ys: vec![0.0; invalid.len()],
                style: Style::Invalid,
            });
        }
        Panel {
            y_label,
            series,
            limits: vec![],
        }
    };
    let mut panels = Vec::new();
    for (i, m) in p.meters.iter().enumerate() {
        let var = &p.variables[m.variable];
        panels.push(panel(
            format!("mean square of {} ({})", var.name, squared(&var.unit)),
            &|e| e.mean_squares[i],
        ));
    }
    if let Some(c) = p.criteria.first() {
        panels.push(panel(format!("{} (V²·macsec)", c.name), &|e| {
            e.criteria[0].machine
        }));
    }
    Chart {
        title: format!("{}: {name} varied", p.title),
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
