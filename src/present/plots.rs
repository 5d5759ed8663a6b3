//! What the studies draw: sweep curves (Figs. 11, 13, 15, 17, 19–22),
//! overlaid transients (Figs. 12, 14, 16), spectra (Figs. 4, 5) and
//! response comparisons. Each builds a [`Chart`] for [`crate::present::render`].

use crate::machine::bookkeeping::Reading;
use crate::machine::engine::{Run, Trace};
use crate::machine::setup::Compiled;
use crate::present;
use crate::present::render::{self, Chart, Marker, Panel, Series, Style};
use crate::present::{outcome, readout};
use crate::study::Evaluation;
use crate::study::measure::Measure;
use crate::study::outcome::{Outcome, Status};

/// `unit²` as [`present::unit`] composes it: `g²`, `(rad/s)²`, `1` for a
/// pure number.
pub fn squared(unit: &str) -> String {
    present::unit(&[(unit, 2)])
}

/// One sweep to draw: legend, values of the parameter, evaluations.
pub type SweepLine<'a> = (String, &'a [f64], &'a [Evaluation]);

/// How a sweep chart's y axes are scaled.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum YScale {
    /// The whole range of the valid values.
    Full,
    /// At most this multiple of the least valid value (when that is
    /// positive), so a blow-up near a stability edge does not squash the
    /// region around the optimum; the axis label says so.
    Clip(f64),
    /// A logarithmic axis.
    Log,
}

/// The sweep charts' default: clipped at 4× the least value.
pub const DEFAULT_Y_SCALE: YScale = YScale::Clip(4.0);

/// The mark and legend word of an invalid point's cause (`None` for a
/// valid point).
pub fn cause_mark(status: Status) -> Option<(Marker, &'static str)> {
    match status {
        s if s.valid() => None,
        Status::Unstable => Some((Marker::Cross, "unstable")),
        Status::Diverged => Some((Marker::Triangle, "diverged")),
        Status::Overloaded => Some((Marker::Square, "overload")),
        Status::NotSettled => Some((Marker::Circle, "not settled")),
        _ => Some((Marker::Diamond, "refused")),
    }
}

/// A clipped sweep panel reaches up to its baseline if that lies within
/// this multiple of the clip.
const BASELINE_REACH: f64 = 2.0;

/// The value at the swept parameter's 0 (the uncontrolled airplane, for a
/// gain), if the sweep has that point and it is valid: the baseline the
/// other points are read against.
fn baseline(xs: &[f64], ys: &[f64]) -> Option<f64> {
    xs.iter()
        .zip(ys)
        .find(|(x, y)| **x == 0.0 && y.is_finite())
        .map(|(_, y)| *y)
}

/// The y range of a panel whose curves have the valid values `curves`
/// under `scale`: `Some((just below 0, cap))`, the cap the largest of
/// `factor ×` each curve's least value (so every curve's optimum stays in
/// view), when clipping cuts something off; else `None` (the data's range).
pub fn clipped_range(curves: &[Vec<f64>], scale: YScale) -> Option<(f64, f64)> {
    let YScale::Clip(factor) = scale else {
        return None;
    };
    let finite = |c: &Vec<f64>| {
        c.iter()
            .copied()
            .filter(|y| y.is_finite())
            .collect::<Vec<_>>()
    };
    let curves: Vec<Vec<f64>> = curves
        .iter()
        .map(finite)
        .filter(|c| !c.is_empty())
        .collect();
    let least = |c: &Vec<f64>| c.iter().copied().fold(f64::INFINITY, f64::min);
    if factor <= 1.0 || curves.is_empty() || curves.iter().any(|c| least(c) <= 0.0) {
        return None;
    }
    let cap = curves.iter().map(|c| factor * least(c)).fold(0.0, f64::max);
    let hi = curves
        .iter()
        .flatten()
        .copied()
        .fold(f64::NEG_INFINITY, f64::max);
    (hi > cap).then_some((-0.04 * cap, cap))
}

/// Mean squares of every meter, and the first criterion, against one
/// parameter, for one or more sweeps overlaid: invalid points marked per
/// cause in their sweep's colour, each curve's least value starred, the y
/// axes clipped by [`DEFAULT_Y_SCALE`].
pub fn sweep_chart(
    p: &Compiled,
    name: &str,
    unit: &str,
    sweeps: &[SweepLine],
    subtitle: String,
) -> Chart {
    sweep_chart_with(p, name, unit, sweeps, subtitle, DEFAULT_Y_SCALE, &[])
}

/// [`sweep_chart`] with a y scale and reference values of the parameter
/// (e.g. the paper's optimum: `(sweep index, label, value)`), each marked
/// by a black diamond on that sweep's curve.
pub fn sweep_chart_with(
    p: &Compiled,
    name: &str,
    unit: &str,
    sweeps: &[SweepLine],
    subtitle: String,
    scale: YScale,
    references: &[(usize, String, f64)],
) -> Chart {
    let panel = |y_label: String, value: &dyn Fn(&Evaluation) -> f64| {
        sweep_panel(sweeps, name, scale, references, y_label, value)
    };
    let mut panels = Vec::new();
    for (i, m) in p.meters.iter().enumerate() {
        let var = &p.variables[m.variable];
        panels.push(panel(
            present::labelled(&format!("mean square of {}", var.name), &squared(&var.unit)),
            &|e| e.mean_squares[i],
        ));
    }
    if let Some(c) = p.setup.criteria.first() {
        panels.push(panel(present::labelled(&c.name, "V²·macsec"), &|e| {
            e.criteria[0].machine
        }));
    }
    Chart {
        title: format!("{}: {name} varied", p.setup.title),
        subtitle,
        x_label: present::labelled(name, unit),
        panels,
        ..Chart::default()
    }
}

/// `chart` (a [`sweep_chart`] of `sweeps` of `name`) with a panel of
/// `measure`, the sweeps' objective, below the meters' (the only panel of
/// a board with no meters).
pub fn with_measure(
    mut chart: Chart,
    sweeps: &[SweepLine],
    name: &str,
    measure: &Measure,
) -> Chart {
    chart.panels.push(sweep_panel(
        sweeps,
        name,
        DEFAULT_Y_SCALE,
        &[],
        present::labelled(&measure.name, measure.unit()),
        &|e| e.measured.unwrap_or(f64::NAN),
    ));
    chart
}

/// One panel of a sweep chart: `value` of each valid evaluation against the
/// parameter, a curve per sweep with its marks (see [`sweep_chart_with`]).
fn sweep_panel(
    sweeps: &[SweepLine],
    name: &str,
    scale: YScale,
    references: &[(usize, String, f64)],
    y_label: String,
    value: &dyn Fn(&Evaluation) -> f64,
) -> Panel {
    let mut series = Vec::new();
    let mut marks = Vec::new();
    let mut all = Vec::new();
    let mut levels = Vec::new();
    for (k, (label, xs, evals)) in sweeps.iter().enumerate() {
        let ys: Vec<f64> = evals
            .iter()
            .map(|e| {
                if e.outcome.valid() {
                    value(e)
                } else {
                    f64::NAN
                }
            })
            .collect();
        all.push(ys.clone());
        marks.extend(cause_marks(k, label, xs, evals));
        marks.extend(least_mark(k, label, name, xs, &ys));
        for (_, what, x) in references.iter().filter(|r| r.0 == k) {
            let y = interpolate(xs, &ys, *x);
            marks.push(Series {
                label: format!(
                    "{what}: {name} = {}",
                    present::show(*x, present::Quantity::Figure)
                ),
                xs: vec![*x],
                ys: vec![y],
                style: Style::Points(Marker::Diamond, None),
            });
        }
        if let Some(y) = baseline(xs, &ys) {
            levels.push(y);
            marks.push(Series {
                label: format!(
                    "{label}: at {name} = 0, {}",
                    present::show(y, present::Quantity::Reading)
                ),
                xs: vec![],
                ys: vec![y],
                style: Style::Level(Some(k)),
            });
        }
        series.push(Series {
            label: label.clone(),
            xs: xs.to_vec(),
            ys,
            style: Style::LineDots,
        });
    }
    series.extend(marks);
    let (y_label, y_range) = sweep_y_axis(y_label, &all, &levels, scale);
    Panel {
        y_label,
        series,
        limits: vec![],
        log_y: scale == YScale::Log,
        y_range,
    }
}

/// Sweep `k`'s failed runs flagged along the foot, one series per cause.
fn cause_marks(k: usize, label: &str, xs: &[f64], evals: &[Evaluation]) -> Vec<Series> {
    let mut causes: Vec<(Marker, &str, Vec<f64>)> = Vec::new();
    for (x, e) in xs.iter().zip(evals.iter()) {
        if let Some((m, word)) = cause_mark(e.outcome.status) {
            match causes.iter_mut().find(|c| c.0 == m) {
                Some(c) => c.2.push(*x),
                None => causes.push((m, word, vec![*x])),
            }
        }
    }
    causes
        .into_iter()
        .map(|(m, word, cx)| Series {
            label: format!("{label}: {word}"),
            ys: vec![0.0; cx.len()],
            xs: cx,
            style: Style::Flagged(m, Some(k)),
        })
        .collect()
}

/// Sweep `k`'s least value, starred (none if it has no finite value).
fn least_mark(k: usize, label: &str, name: &str, xs: &[f64], ys: &[f64]) -> Option<Series> {
    let values: Vec<Option<f64>> = ys.iter().map(|&y| present::finite(y)).collect();
    let least = crate::study::least(xs, &values)?;
    let end = least
        .end
        .map_or(String::new(), |e| format!(" ({})", readout::end_note(e)));
    Some(Series {
        label: format!(
            "{label}: least {} at {name} = {}{end}",
            present::show(least.objective, present::Quantity::Reading),
            present::exact(least.value)
        ),
        xs: vec![least.value],
        ys: vec![least.objective],
        style: Style::Points(Marker::Star, Some(k)),
    })
}

/// A sweep panel's y label and range: the curves clipped by `scale`, the
/// baselines `levels` kept in view unless one is a blow-up far above the
/// clip, which would squash the sweep.
fn sweep_y_axis(
    y_label: String,
    all: &[Vec<f64>],
    levels: &[f64],
    scale: YScale,
) -> (String, Option<(f64, f64)>) {
    let y_range = clipped_range(all, scale).map(|(lo, hi)| {
        let top = levels
            .iter()
            .filter(|&&y| y <= BASELINE_REACH * hi)
            .fold(hi, |h, &y| h.max(1.05 * y));
        (lo.min(-0.04 * top), top)
    });
    let y_label = match (scale, y_range) {
        (YScale::Clip(f), Some(_)) => {
            format!("{y_label}, clipped at {}× least", present::exact(f))
        }
        (YScale::Log, _) => format!("{y_label}, log scale"),
        _ => y_label,
    };
    (y_label, y_range)
}

/// `ys` at `x` by linear interpolation between the neighbouring finite
/// points (NaN where there are none).
fn interpolate(xs: &[f64], ys: &[f64], x: f64) -> f64 {
    let pts: Vec<(f64, f64)> = xs
        .iter()
        .zip(ys)
        .filter(|(a, b)| a.is_finite() && b.is_finite())
        .map(|(&a, &b)| (a, b))
        .collect();
    pts.windows(2)
        .find(|w| (w[0].0 <= x && x <= w[1].0) || (w[1].0 <= x && x <= w[0].0))
        .map_or(f64::NAN, |w| {
            let t = if w[1].0 == w[0].0 {
                0.0
            } else {
                (x - w[0].0) / (w[1].0 - w[0].0)
            };
            w[0].1 + t * (w[1].1 - w[0].1)
        })
}

/// A run's strip chart as the operator reads it: `title` (board, sheet,
/// parameters), the settings line, the banner of the run's `outcome`
/// ([`outcome::banner`]), and each meter channel on the recorder labelled
/// by its final reading, e.g. `M = 59.92 V (∫x² dt = 479.35 s)`; the
/// physical value only if the outcome is valid (`∫x² dt invalid`).
pub fn run_chart(
    p: &Compiled,
    (run, outcome): (&Run, &Outcome),
    readings: &[Reading],
    title: String,
    subtitle: String,
) -> Chart {
    let mut chart = render::trace_chart(p, &run.trace, subtitle);
    chart.title = title;
    chart.banner = Some(outcome::banner(outcome));
    for (panel, &c) in chart.panels.iter_mut().zip(&run.trace.channels) {
        let Some(i) = p.meters.iter().position(|m| m.component == c) else {
            continue;
        };
        let (Some(series), Some(r)) = (panel.series.first_mut(), readings.get(i)) else {
            continue;
        };
        let volts = format!(
            "{} = {} V",
            p.components[c].name,
            present::show(
                r.volts,
                present::Quantity::meter(p.profile.meter_resolution)
            )
        );
        series.label = if outcome.valid() {
            format!(
                "{volts} (∫{}² dt = {} {})",
                r.variable,
                r.integral_square.map_or_else(
                    || present::NO_READING.to_string(),
                    |v| present::show(v, present::Quantity::Reading)
                ),
                r.result_unit
            )
        } else {
            format!("{volts} (∫{}² dt invalid)", r.variable)
        };
    }
    chart
}

/// Recorder traces of several runs overlaid, one panel per channel, each
/// clipped by [`render::machine_range`] where a run leaves the machine's
/// range.
pub fn transient_chart(p: &Compiled, runs: &[TransientRun], subtitle: String) -> Chart {
    let channels = runs.first().map_or(vec![], |(_, t, _)| t.channels.clone());
    let panels = channels
        .iter()
        .enumerate()
        .map(|(c, &comp)| {
            let name = &p.components[comp].name;
            let y_label = match p.variable_at(comp) {
                Some(v) => format!(
                    "{name}: {} × {} {} (V)",
                    v.name,
                    v.volts_per_unit,
                    present::volts_per(&v.unit)
                ),
                None => format!("{name} (V)"),
            };
            let all: Vec<f64> = runs
                .iter()
                .flat_map(|(_, t, _)| t.values[c].iter().copied())
                .collect();
            let y_range = render::machine_range(&all, p.reference);
            Panel {
                y_label: if y_range.is_some() {
                    format!("{y_label}{}", render::CLIPPED)
                } else {
                    y_label
                },
                series: runs
                    .iter()
                    .map(|(label, t, outcome)| {
                        let label = if outcome.valid() {
                            label.clone()
                        } else {
                            format!("{label}: {}", outcome::word(outcome).to_uppercase())
                        };
                        Series::line(label, t.times.clone(), t.values[c].clone())
                    })
                    .collect(),
                limits: vec![p.reference, -p.reference],
                y_range,
                ..Panel::default()
            }
        })
        .collect();
    Chart {
        title: format!("{}: transient response", p.setup.title),
        subtitle,
        x_label: render::MACHINE_TIME.into(),
        panels,
        banner: Some(transient_banner(runs, p.reference)),
        ..Chart::default()
    }
}

/// A transient's run: its legend label, trace and outcome.
pub type TransientRun = (String, Trace, Outcome);

/// The banner of a transient chart: every run's end when all are valid
/// ([`outcome::transient_phrase`]), else how many failed and how, each
/// failed run named (a failure's severity).
fn transient_banner(runs: &[TransientRun], reference: f64) -> (String, render::Severity) {
    let failed: Vec<String> = runs
        .iter()
        .filter(|(_, _, o)| !o.valid())
        .map(|(label, _, o)| format!("{label}: {}", outcome::phrase(o)))
        .collect();
    match (failed.is_empty(), runs.first()) {
        (true, Some((_, _, first))) => (
            format!("every run {}", outcome::transient_phrase(first, reference)),
            render::Severity::Ok,
        ),
        (true, None) => ("no runs".into(), render::Severity::Warning),
        (false, _) => (
            format!(
                "{} of {} runs failed; {}",
                failed.len(),
                runs.len(),
                failed.join("; ")
            ),
            render::Severity::Failure,
        ),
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
                ..Panel::default()
            })
            .collect(),
        ..Chart::default()
    }
}

/// The units of an X–Y plot's axes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum XyUnits {
    /// Machine volts.
    #[default]
    Volts,
    /// The board's variables' units where a variable is declared at the
    /// channel (volts, said so on the axis, where none is).
    Physical,
}

/// One axis of an X–Y plot: channel `c`'s recorded values in `units`,
/// and the axis label saying what and in which unit.
fn xy_axis(p: &Compiled, trace: &Trace, c: usize, units: XyUnits) -> (Vec<f64>, String) {
    let name = &p.components[c].name;
    let values = trace
        .channels
        .iter()
        .position(|&k| k == c)
        .map_or_else(Vec::new, |k| trace.values[k].clone());
    match (units, p.variable_at(c)) {
        (XyUnits::Physical, Some(v)) => (
            values.iter().map(|e| e / v.volts_per_unit).collect(),
            present::labelled(&format!("{} (at {name})", v.name), &v.unit),
        ),
        _ => (values, format!("{name} output (V)")),
    }
}

/// The X–Y plotter's phase portrait of channel `x` against channel `y`
/// (component indices, recorded in `run`'s trace), in `units`: the path,
/// its start and its end marked, the run's outcome as the banner (as on
/// the strip chart). Render it with [`render::render_portrait_png`].
pub fn xy_chart(
    p: &Compiled,
    (run, outcome): (&Run, &Outcome),
    (x, y): (usize, usize),
    units: XyUnits,
    (title, subtitle): (String, String),
) -> Chart {
    let (xs, x_label) = xy_axis(p, &run.trace, x, units);
    let (ys, y_label) = xy_axis(p, &run.trace, y, units);
    let time = |k: Option<usize>| {
        k.and_then(|k| run.trace.times.get(k)).map_or_else(
            || present::NO_READING.to_string(),
            |&t| present::show(t, present::Quantity::Time),
        )
    };
    let last = xs.len().checked_sub(1);
    let mark = |label: String, k: Option<usize>, marker: Marker, colour: usize| Series {
        label,
        xs: k.map(|k| vec![xs[k]]).unwrap_or_default(),
        ys: k.map(|k| vec![ys[k]]).unwrap_or_default(),
        style: Style::Points(marker, Some(colour)),
    };
    let first = (!xs.is_empty()).then_some(0);
    let series = vec![
        Series::line(
            format!("{} against {}", p.components[y].name, p.components[x].name),
            xs.clone(),
            ys.clone(),
        ),
        mark(
            format!("start, τ = {} macsecs", time(first)),
            first,
            Marker::Circle,
            1,
        ),
        mark(
            format!("end, τ = {} macsecs", time(last)),
            last,
            Marker::Square,
            2,
        ),
    ];
    Chart {
        title,
        subtitle,
        x_label,
        panels: vec![Panel {
            y_label,
            series,
            ..Panel::default()
        }],
        banner: Some(outcome::banner(outcome)),
        log_x: false,
    }
}
