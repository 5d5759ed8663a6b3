//! A turbulence study ([`crate::study::turbulence`]) as the user reads it:
//! the text `anacomp turbulence` prints, a strip chart of one run, and the
//! running mean square converging on the exact value inside its predicted
//! 95 % band.

use crate::present::plots::squared;
use crate::present::render::{self, Chart, Panel, Series};
use crate::study::turbulence::{GustReference, Turbulence};

/// A study's results as the CLI prints them: the board, the runs, the
/// paired exponential-gust board (if any), then per meter the mean square,
/// its 95 % interval, the exact held value, the gust board's RK4 and exact
/// integral squares and whether the exact value is inside the interval,
/// and a note on the seeds.
pub fn text(t: &Turbulence, gust: Option<&GustReference>) -> String {
    use crate::present::{finite, reading, sig};
    use std::fmt::Write as _;
    let mut text = String::new();
    // Writing to a `String` cannot fail.
    macro_rules! line {
        ($($arg:tt)*) => {{
            let _ = writeln!(text, $($arg)*);
        }};
    }
    line!("board     {}", t.program.setup.title);
    line!(
        "runs      {} × {} macsecs from seed {}, averaged after {} macsecs ({} {} each)",
        t.runs,
        crate::present::exact(t.duration),
        t.seed,
        sig(t.warm_up, 4),
        sig(t.averaged_problem_time(), 4),
        t.program.time.problem_unit
    );
    match gust {
        Some(g) => line!(
            "gust      {} (exponential gust, by Etkin's theorem)",
            g.title
        ),
        None => line!("gust      no exponential-gust board pairs with this one"),
    }
    line!(
        "{:<8} {:>12} {:>27} {:>12} {:>12} {:>12}  exact held value",
        "meter",
        "mean square",
        "95 % interval (Student t)",
        "exact held",
        "gust RK4",
        "gust exact"
    );
    for (i, m) in t.meters.iter().enumerate() {
        let interval = m.ci95.map_or("one run: none".to_string(), |(lo, hi)| {
            format!("[{}, {}]", sig(lo, 5), sig(hi, 5))
        });
        let held = t.exact.as_ref().ok().map(|e| e.held[i]);
        let g = gust.and_then(|g| g.meters.iter().find(|x| x.name == m.name));
        let inside = match (m.ci95, held) {
            (Some((lo, hi)), Some(x)) if (lo..=hi).contains(&x) => "inside the interval",
            (Some(_), Some(_)) => "OUTSIDE the interval",
            _ => "",
        };
        line!(
            "{:<8} {:>12} {:>27} {:>12} {:>12} {:>12}  {inside}",
            m.name,
            sig(m.mean, 5),
            interval,
            reading(held),
            reading(g.map(|g| g.rk4).and_then(finite)),
            reading(g.map(|g| g.lyapunov))
        );
    }
    if let Err(e) = &t.exact {
        line!("exact     not available: {e}");
    }
    line!(
        "          (seeds {}…{}; a 95 % interval misses the true value one time in twenty, and a rerun whose seeds overlap these repeats those runs)",
        t.seed,
        t.seed + t.runs as u64 - 1
    );
    text
}

/// The two-sided 95 % point of the normal distribution.
const Z95: f64 = 1.959_963_984_540_054;

/// The first run's recorder channels: the turbulence strip chart.
pub fn strip_chart(t: &Turbulence) -> Chart {
    let mut chart = render::trace_chart(
        &t.program,
        &t.strip,
        format!(
            "random turbulence, seed {}: the first {:.0} macsecs of a {:.0} macsec run",
            t.seed,
            t.strip.times.last().copied().unwrap_or(0.0),
            t.duration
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
    let unit = &t.program.time.problem_unit;
    let averaged = t.averaged_problem_time();
    let start = match t
        .exact
        .as_ref()
        .ok()
        .and_then(|e| Some((e.held[0], e.scatter[0]?)))
    {
        Some((held, c)) if held != 0.0 => (Z95 * c / (0.2 * held.abs())).powi(2),
        _ => 0.05 * averaged,
    }
    .min(0.5 * averaged);
    let keep: Vec<usize> = (0..t.running.times.len())
        .filter(|&j| (t.running.times[j] - t.warm_up) * k >= start)
        .collect();
    let xs: Vec<f64> = keep.iter().map(|&j| t.running.times[j] * k).collect();
    let since: Vec<f64> = keep
        .iter()
        .map(|&j| (t.running.times[j] - t.warm_up) * k)
        .collect();
    let pick = |v: &[f64]| -> Vec<f64> { keep.iter().map(|&j| v[j]).collect() };
    let runs = t.runs as f64;
    let panels = t
        .meters
        .iter()
        .enumerate()
        .map(|(i, m)| {
            let flat = |v: f64| vec![v; xs.len()];
            let mut series = vec![Series::line(
                format!("seed {}", t.seed),
                xs.clone(),
                pick(&t.running.first[i]),
            )];
            if t.runs > 1 {
                series.push(Series::line(
                    format!("mean of {} runs", t.runs),
                    xs.clone(),
                    pick(&t.running.mean[i]),
                ));
            }
            let exact = t.exact.as_ref().ok();
            match exact.map(|e| (e.held[i], e.scatter[i])) {
                Some((held, scatter)) => {
                    series.push(Series::line(
                        format!("exact (held noise) {}", crate::study::sig(held)),
                        xs.clone(),
                        flat(held),
                    ));
                    if let Some(c) = scatter {
                        let band = |n: f64| {
                            let half = |s: f64| Z95 * c / (n * s).sqrt();
                            let upper = since.iter().map(|&s| held + half(s));
                            let lower = since.iter().map(|&s| held - half(s));
                            let ys = upper.chain([f64::NAN]).chain(lower).collect();
                            (ys, both(&xs))
                        };
                        let (ys, bx) = band(1.0);
                        series.push(Series::line("predicted 95 % band, one run", bx, ys));
                        if t.runs > 1 {
                            let (ys, bx) = band(runs);
                            series.push(Series::line(
                                format!("predicted 95 % band, mean of {} runs", t.runs),
                                bx,
                                ys,
                            ));
                        }
                    }
                }
                None => {
                    if let Some((lo, hi)) = m.ci95 {
                        let ys = flat(hi).into_iter().chain([f64::NAN]).chain(flat(lo));
                        series.push(Series::line(
                            "95 % interval of the runs' mean",
                            both(&xs),
                            ys.collect(),
                        ));
                    }
                }
            }
            Panel {
                y_label: crate::present::labelled(
                    &format!("running mean square of {}", m.variable),
                    &squared(&m.unit),
                ),
                series,
                limits: vec![],
                ..Panel::default()
            }
        })
        .collect();
    Chart {
        title: format!("{}: running mean square", t.program.setup.title),
        subtitle: format!(
            "{} runs of {:.0} macsecs from seed {}, averaged after a warm-up of {:.1} macsecs",
            t.runs, t.duration, t.seed, t.warm_up
        ),
        x_label: format!("problem time ({unit})"),
        panels,
        ..Chart::default()
    }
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
