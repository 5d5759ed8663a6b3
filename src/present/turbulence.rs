//! A turbulence study ([`crate::study::turbulence`]) as the user reads it:
//! the text `anacomp turbulence` prints, a strip chart of one run, and the
//! running mean square converging on the exact value inside its predicted
//! 95 % band.

use std::fmt::Write as _;

use crate::present::plots::squared;
use crate::present::render::{self, Chart, Panel, Series};
use crate::present::{Quantity, exact, finite, reading, show};
use crate::study::turbulence::{GustReference, MeterResult, Turbulence, Untested};

/// A study's results as the CLI prints them: the board, the runs, the
/// paired exponential-gust board (if any), then per meter the mean square,
/// its 95 % interval, the exact held value, the gust board's RK4 and exact
/// integral squares and whether the exact value is inside the interval
/// ([`interval_verdict`]; a meter whose interval tests nothing says so
/// instead of its numbers), and a note on the seeds.
pub fn text(t: &Turbulence, gust: Option<&GustReference>) -> String {
    let mut text = format!("board     {}\n", t.program.setup.title);
    let _ = writeln!(
        text,
        "runs      {} × {} macsecs from seed {}, averaged after {} macsecs ({} {} each)",
        t.runs,
        exact(t.duration),
        t.seed,
        show(t.warm_up, Quantity::Time),
        show(t.averaged_problem_time(), Quantity::Time),
        t.program.time.problem_unit
    );
    text += &match gust {
        Some(g) => format!(
            "gust      {} (exponential gust, by Etkin's theorem)\n",
            g.title
        ),
        None => "gust      no exponential-gust board pairs with this one\n".into(),
    };
    let _ = writeln!(
        text,
        "{:<8} {:>12} {:>27} {:>12} {:>12} {:>12}  exact held value",
        "meter", "mean square", "95 % interval (Student t)", "exact held", "gust RK4", "gust exact"
    );
    for (i, m) in t.meters.iter().enumerate() {
        text += &meter_row(t, gust, i, m);
    }
    if let Err(e) = &t.exact {
        let _ = writeln!(text, "exact     not available: {e}");
    }
    let _ = writeln!(
        text,
        "          (seeds {}…{}; a 95 % interval misses the true value one time in twenty, and a rerun whose seeds overlap these repeats those runs)",
        t.seed,
        t.seed + t.runs as u64 - 1
    );
    text
}

/// Meter `i`'s row of the table.
fn meter_row(t: &Turbulence, gust: Option<&GustReference>, i: usize, m: &MeterResult) -> String {
    let held = t.exact.as_ref().ok().map(|e| e.held[i]);
    if m.untested() == Some(Untested::IdenticallyZero) {
        return format!("{:<8} {}\n", m.name, interval_verdict(m, held));
    }
    let figure = |v: f64| show(v, Quantity::Figure);
    let interval = m.ci95.map_or("one run: none".to_string(), |(lo, hi)| {
        format!("[{}, {}]", figure(lo), figure(hi))
    });
    let g = gust.and_then(|g| g.meters.iter().find(|x| x.name == m.name));
    format!(
        "{:<8} {:>12} {:>27} {:>12} {:>12} {:>12}  {}\n",
        m.name,
        figure(m.mean),
        interval,
        reading(held),
        reading(g.map(|g| g.rk4).and_then(finite)),
        reading(g.map(|g| g.lyapunov)),
        interval_verdict(m, held)
    )
}

/// Whether the exact value `held` is inside the meter's 95 % interval:
/// "inside the interval", "OUTSIDE the interval", nothing without an
/// interval or an exact value, and "not tested" with the reason where the
/// interval cannot test it ([`MeterResult::untested`]: a variable that is
/// identically 0, or runs that do not scatter).
pub fn interval_verdict(m: &MeterResult, held: Option<f64>) -> String {
    match (m.untested(), m.ci95, held) {
        (Some(Untested::IdenticallyZero), ..) => {
            format!("not tested: {} is identically 0 on this board", m.variable)
        }
        (Some(Untested::NoScatter), ..) => {
            "not tested: every run gives the same mean square, so the interval has no width".into()
        }
        (None, Some((lo, hi)), Some(x)) if (lo..=hi).contains(&x) => "inside the interval".into(),
        (None, Some(_), Some(_)) => "OUTSIDE the interval".into(),
        _ => String::new(),
    }
}

/// The two-sided 95 % point of the normal distribution.
const Z95: f64 = 1.959_963_984_540_054;

/// The first run's recorder channels: the turbulence strip chart.
pub fn strip_chart(t: &Turbulence) -> Chart {
    let mut chart = render::trace_chart(
        &t.program,
        &t.strip,
        format!(
            "random turbulence, seed {}: the first {} macsecs of a {} macsec run",
            t.seed,
            show(t.strip.times.last().copied().unwrap_or(0.0), Quantity::Time),
            exact(t.duration)
        ),
    );
    chart.title = format!("{}: strip chart", t.program.setup.title);
    chart
}

/// Per meter, the running mean square `(∫y² dt from the warm-up) / time`
/// against problem time: the first run, the mean over the runs, the exact
/// (held-noise) value, and the 95 % band the predicted scatter gives around
/// it for one run and for the mean of all runs (`±1.96 c/√t`, narrowing as
/// `1/√t`). Without an exact value, the runs' final 95 % interval is drawn
/// instead of the bands. The chart starts where the first meter's one-run
/// band has narrowed to ±20 % (or at a twentieth of the run), so the early
/// swings do not set the scale.
pub fn convergence_chart(t: &Turbulence) -> Chart {
    let k = t.program.time.problem_per_macsec;
    let start = chart_start(t);
    let keep: Vec<usize> = (0..t.running.times.len())
        .filter(|&j| (t.running.times[j] - t.warm_up) * k >= start)
        .collect();
    let axis = Axis {
        xs: keep.iter().map(|&j| t.running.times[j] * k).collect(),
        since: keep
            .iter()
            .map(|&j| (t.running.times[j] - t.warm_up) * k)
            .collect(),
        keep,
    };
    let panels = t
        .meters
        .iter()
        .enumerate()
        .map(|(i, m)| Panel {
            y_label: crate::present::labelled(
                &format!("running mean square of {}", m.variable),
                &squared(&m.unit),
            ),
            series: convergence_series(t, &axis, i, m),
            limits: vec![],
            ..Panel::default()
        })
        .collect();
    Chart {
        title: format!("{}: running mean square", t.program.setup.title),
        subtitle: format!(
            "{} runs of {} macsecs from seed {}, averaged after a warm-up of {} macsecs",
            t.runs,
            exact(t.duration),
            t.seed,
            show(t.warm_up, Quantity::Time)
        ),
        x_label: format!("problem time ({})", t.program.time.problem_unit),
        panels,
        ..Chart::default()
    }
}

/// Problem time after the warm-up at which the convergence chart starts:
/// where the first meter's one-run band has narrowed to ±20 % of its exact
/// value (a twentieth of the averaging without one), at most half of it.
fn chart_start(t: &Turbulence) -> f64 {
    let averaged = t.averaged_problem_time();
    match t
        .exact
        .as_ref()
        .ok()
        .and_then(|e| Some((e.held[0], e.scatter[0]?)))
    {
        Some((held, c)) if held != 0.0 => (Z95 * c / (0.2 * held.abs())).powi(2),
        _ => 0.05 * averaged,
    }
    .min(0.5 * averaged)
}

/// The convergence chart's abscissae: the indices of the running mean
/// squares kept, their problem times, and the problem time since the
/// warm-up of each.
struct Axis {
    keep: Vec<usize>,
    xs: Vec<f64>,
    since: Vec<f64>,
}

impl Axis {
    /// The kept points of `v`.
    fn pick(&self, v: &[f64]) -> Vec<f64> {
        self.keep.iter().map(|&j| v[j]).collect()
    }

    /// `v` at every point.
    fn flat(&self, v: f64) -> Vec<f64> {
        vec![v; self.xs.len()]
    }
}

/// Meter `i`'s curves on the convergence chart: the first run, the mean of
/// the runs, and the exact value with its predicted bands (or the runs'
/// final interval without an exact value).
fn convergence_series(t: &Turbulence, axis: &Axis, i: usize, m: &MeterResult) -> Vec<Series> {
    let xs = &axis.xs;
    let mut series = vec![Series::line(
        format!("seed {}", t.seed),
        xs.clone(),
        axis.pick(&t.running.first[i]),
    )];
    if t.runs > 1 {
        series.push(Series::line(
            format!("mean of {} runs", t.runs),
            xs.clone(),
            axis.pick(&t.running.mean[i]),
        ));
    }
    match t.exact.as_ref().ok().map(|e| (e.held[i], e.scatter[i])) {
        Some((held, scatter)) => {
            series.push(Series::line(
                format!("exact (held noise) {}", show(held, Quantity::Reading)),
                xs.clone(),
                axis.flat(held),
            ));
            if let Some(c) = scatter {
                series.extend(bands(t, axis, held, c));
            }
        }
        None => {
            if let Some((lo, hi)) = m.ci95 {
                let ys = axis
                    .flat(hi)
                    .into_iter()
                    .chain([f64::NAN])
                    .chain(axis.flat(lo));
                series.push(Series::line(
                    "95 % interval of the runs' mean",
                    both(xs),
                    ys.collect(),
                ));
            }
        }
    }
    series
}

/// The predicted 95 % bands `held ± 1.96 c/√(n t)` for one run and, with
/// more than one, for the mean of all runs.
fn bands(t: &Turbulence, axis: &Axis, held: f64, c: f64) -> Vec<Series> {
    let band = |n: f64| {
        let half = |s: f64| Z95 * c / (n * s).sqrt();
        let upper = axis.since.iter().map(|&s| held + half(s));
        let lower = axis.since.iter().map(|&s| held - half(s));
        upper.chain([f64::NAN]).chain(lower).collect::<Vec<f64>>()
    };
    let mut series = vec![Series::line(
        "predicted 95 % band, one run",
        both(&axis.xs),
        band(1.0),
    )];
    if t.runs > 1 {
        series.push(Series::line(
            format!("predicted 95 % band, mean of {} runs", t.runs),
            both(&axis.xs),
            band(t.runs as f64),
        ));
    }
    series
}

/// The abscissae twice, split by a gap: two lines of one series (a band's
/// edges) drawn in one colour under one legend entry.
fn both(xs: &[f64]) -> Vec<f64> {
    xs.iter()
        .copied()
        .chain([f64::NAN])
        .chain(xs.iter().copied())
        .collect()
}
