//! What `anacomp bode` shows of a frequency response
//! ([`crate::analysis::transfer`]): the text (what was driven and read,
//! the units, the poles, the gain at the ends and its peak, a row per
//! decade), the CSV (every frequency, full precision) and the chart (gain
//! in dB over phase in degrees, against frequency on a log axis).

use crate::analysis::transfer::{self, Point, Steadiness, Transfer};
use crate::present::render::{Chart, Panel, Series, Severity};
use crate::present::{Quantity, exact, finite, labelled, show, table};

/// The gain in decibels, `20 log₁₀ |G|` (re one unit of the gain's unit).
pub fn decibels(gain: f64) -> f64 {
    20.0 * gain.log10()
}

/// The frequency unit, `rad/UNIT` (`rad/s`, `rad/airsec`), or `rad per
/// unit problem time` where the board names no unit.
pub fn omega_unit(t: &Transfer) -> String {
    if t.problem_unit.is_empty() {
        "rad per unit problem time".to_string()
    } else {
        format!("rad/{}", t.problem_unit)
    }
}

/// What the gain is: `x/f` of the variables, else `e_TO/e_FROM`, with its
/// unit.
fn gain_name(t: &Transfer) -> String {
    match &t.variables {
        Some((f, x)) => labelled(&format!("|{x}/{f}|"), &t.unit),
        None => format!("|e_{}/e_{}| (V/V)", t.to, t.from),
    }
}

/// The CSV of a response: frequency in problem and machine units, gain as a
/// ratio and in dB, phase in degrees; a value that is not finite (a
/// frequency on a pole) is an empty cell.
pub fn csv(t: &Transfer, points: &[Point]) -> String {
    let unit = if t.unit == "1" { "ratio" } else { &t.unit };
    let head = vec![
        format!("omega_{}", omega_unit(t).replace(' ', "_")),
        "omega_rad_per_macsec".to_string(),
        format!("gain_{unit}"),
        "gain_dB".to_string(),
        "phase_deg".to_string(),
    ];
    let cell = |v: f64| finite(v).map_or(String::new(), exact);
    let rows = points.iter().map(|q| {
        vec![
            exact(q.omega),
            exact(q.omega * t.k),
            cell(q.gain),
            cell(decibels(q.gain)),
            cell(q.phase),
        ]
    });
    table::write(std::iter::once(head).chain(rows))
}

/// The two-panel chart: gain in dB over phase in degrees, log frequency.
pub fn chart(t: &Transfer, points: &[Point], title: String, subtitle: String) -> Chart {
    let xs: Vec<f64> = points.iter().map(|q| q.omega).collect();
    let gain = Panel {
        y_label: format!("gain {} in dB", gain_name(t)),
        series: vec![Series::line(
            format!("{} → {}", t.from, t.to),
            xs.clone(),
            points.iter().map(|q| decibels(q.gain)).collect(),
        )],
        ..Panel::default()
    };
    let phase = Panel {
        y_label: "phase (degrees)".to_string(),
        series: vec![Series::line(
            format!("{} → {}", t.from, t.to),
            xs,
            points.iter().map(|q| q.phase).collect(),
        )],
        ..Panel::default()
    };
    Chart {
        title,
        subtitle,
        x_label: format!("frequency ω ({})", omega_unit(t)),
        panels: vec![gain, phase],
        banner: no_steady_response(t).map(|why| (why.to_string(), Severity::Warning)),
        log_x: true,
    }
}

/// Why `G(iω)` is no steady response, where it is not (the chart's banner
/// and the text's poles line say it in these words).
pub fn no_steady_response(t: &Transfer) -> Option<&'static str> {
    match t.steadiness() {
        Steadiness::Stable => None,
        Steadiness::Marginal => {
            Some("a pole on the imaginary axis: no steady response; G(iω) is the transfer function")
        }
        Steadiness::Unstable => {
            Some("unstable between these jacks: no steady response; G(iω) is the transfer function")
        }
    }
}

/// A response's text: the definition, the poles, the ends and the peak,
/// and a row at each whole decade of the range.
pub fn text(t: &Transfer, points: &[Point]) -> String {
    let mut s = format!(
        "frequency response from {} (its output broken open and driven) to {}\n",
        t.from, t.to
    );
    s += &format!(
        "gain      {}; phase in degrees; ω in {}\n",
        gain_name(t),
        omega_unit(t)
    );
    let poles: Vec<String> = t
        .poles()
        .iter()
        .map(|l| {
            if l.im == 0.0 {
                show(l.re, Quantity::Mode)
            } else {
                format!(
                    "{} {} {}i",
                    show(l.re, Quantity::Mode),
                    if l.im < 0.0 { "−" } else { "+" },
                    show(l.im.abs(), Quantity::Mode)
                )
            }
        })
        .collect();
    s += &format!(
        "poles     {}{}\n",
        if poles.is_empty() {
            "none (a pure gain)".to_string()
        } else {
            poles.join(", ")
        },
        no_steady_response(t).map_or(String::new(), |why| format!("  ({why})"))
    );
    if let Some(peak) = transfer::peak(t, points) {
        s += &format!(
            "peak      {} ({} dB) at ω = {}\n",
            show(peak.gain, Quantity::Figure),
            show(decibels(peak.gain), Quantity::Figure),
            show(peak.omega, Quantity::Figure)
        );
    }
    s += &format!(
        "{:>12}  {:>16}  {:>10}  {:>10}\n",
        "ω", "gain", "dB", "phase °"
    );
    for q in decades(points) {
        let cell = |v: f64, k: Quantity| finite(v).map_or("—".to_string(), |v| show(v, k));
        s += &format!(
            "{:>12}  {:>16}  {:>10}  {:>10}\n",
            show(q.omega, Quantity::Figure),
            cell(q.gain, Quantity::Reading),
            cell(decibels(q.gain), Quantity::Figure),
            cell(q.phase, Quantity::Figure)
        );
    }
    s
}

/// The first point, the point nearest each whole decade inside the range,
/// and the last.
fn decades(points: &[Point]) -> Vec<Point> {
    let (Some(first), Some(last)) = (points.first(), points.last()) else {
        return Vec::new();
    };
    let mut picked = vec![*first];
    let (lo, hi) = (first.omega.log10().ceil(), last.omega.log10().floor());
    let mut d = lo;
    while d <= hi {
        let distance = |q: &Point| (q.omega.log10() - d).abs();
        let nearest = points
            .iter()
            .min_by(|a, b| distance(a).total_cmp(&distance(b)));
        if let Some(q) = nearest.filter(|q| picked.last() != Some(*q)) {
            picked.push(*q);
        }
        d += 1.0;
    }
    if picked.last() != Some(last) {
        picked.push(*last);
    }
    picked
}
