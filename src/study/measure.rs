//! Measures of a channel, for any board (as SPICE's `.meas` measures a
//! circuit): besides the integral-square meters, a named number read off a
//! run recorded on every step — `peak(X)`, `at(X, T)`, `final(X)`,
//! `rms(X, T0, T1)`, `cross(X, LEVEL)`, `period(X[, LEVEL])`. A channel is a
//! variable of the board (read in its unit) or a component (read in
//! volts); times are machine times in macsecs. A measure can be the
//! objective of `sweep` and `optimize` ([`crate::study::Objective`]).
//!
//! Between the steps a value is read off the cubic through the four
//! nearest samples (so `at` and the crossings are accurate to O(h⁴)); a
//! peak is refined by the parabola through its sample and their two
//! neighbours; the RMS is the trapezoidal rule over the steps (O(h²)).

use crate::machine::board::{LoadedBoard, LoadedSheet};
use crate::machine::compiler::settings::{did_you_mean, resolve_name};
use crate::machine::diagnostics::{SourceText, locate_in};
use crate::machine::engine::{RunRequest, Trace};
use crate::machine::number::exact;
use crate::machine::program::Program;

/// What a measure reads off its channel.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Kind {
    /// The value of largest magnitude (signed).
    Peak,
    /// The value at machine time `τ`, macsecs.
    At(f64),
    /// The value at the end of the run.
    Final,
    /// The root mean square over `[τ0, τ1]`, macsecs.
    Rms(f64, f64),
    /// The machine time (macsecs) at which the channel first crosses the
    /// level (in the channel's unit), either way.
    Cross(f64),
    /// The interval (macsecs) between the last two upward crossings of the
    /// level (in the channel's unit; default 0).
    Period(f64),
}

/// A channel a measure reads: a component's output, in volts, or the
/// board's variable there, in its unit.
#[derive(Debug, Clone, PartialEq)]
pub struct Channel {
    /// The name as the board spells it.
    pub name: String,
    /// Component index.
    pub component: usize,
    /// Volts per unit of the value read (1 for volts).
    pub volts_per_unit: f64,
    /// The unit of the value read (`V` for a component's output).
    pub unit: String,
}

impl Channel {
    /// The channel `given` names in `p`: a variable (matched regardless of
    /// case), else a component; refused with the name it most likely
    /// means.
    pub fn resolve(p: &Program, given: &str) -> Result<Self, MeasureError> {
        let variables: Vec<&str> = p.variables.iter().map(|v| v.name.as_str()).collect();
        let components: Vec<&str> = p.components.iter().map(|c| c.name.as_str()).collect();
        let variable = |n: &str| {
            let v = p.variables.iter().find(|v| v.name == n).expect("resolved");
            Channel {
                name: n.to_string(),
                component: v.at,
                volts_per_unit: v.volts_per_unit,
                unit: v.unit.clone(),
            }
        };
        let component = |n: &str| Channel {
            name: n.to_string(),
            component: p.find(n).expect("resolved"),
            volts_per_unit: 1.0,
            unit: "V".into(),
        };
        // A name spelt exactly wins over one matched regardless of case
        // (`X` the integrator, `x` the variable it carries).
        if variables.contains(&given) {
            return Ok(variable(given));
        }
        if components.contains(&given) {
            return Ok(component(given));
        }
        if let Ok(n) = resolve_name(given, &variables) {
            return Ok(variable(n));
        }
        if let Ok(n) = resolve_name(given, &components) {
            return Ok(component(n));
        }
        let all = variables.iter().chain(&components).copied();
        Err(MeasureError::UnknownChannel {
            name: given.to_string(),
            guess: did_you_mean(given, all).map(str::to_string),
        })
    }
}

/// A measure: what it reads off which channel, and how it was written.
#[derive(Debug, Clone, PartialEq)]
pub struct Measure {
    /// Its name: the name a board or sheet declares it under, else its
    /// text.
    pub name: String,
    /// The text as written, spaces removed (`peak(X)`).
    pub text: String,
    /// What it reads.
    pub kind: Kind,
    /// Off which channel.
    pub channel: Channel,
}

/// Why a measure's text cannot be read.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum MeasureError {
    /// Not `KIND(CHANNEL, NUMBERS…)` with a known kind and its count of
    /// numbers.
    #[error("`{text}`: {why}; a measure is one of {FORMS}")]
    Syntax {
        /// The text given.
        text: String,
        /// What is wrong with it.
        why: String,
    },
    /// A measure a board or sheet declares cannot be read.
    #[error("{place}: measure `{name}`: {error}")]
    Declared {
        /// `FILE:LINE:COLUMN` of its name.
        place: String,
        /// Its name.
        name: String,
        /// Why.
        error: Box<MeasureError>,
    },
    /// The channel is neither a variable nor a component of the board.
    #[error(
        "`{name}` is neither a variable nor a component of the board{}",
        .guess.as_ref().map_or(String::new(), |g| format!("; did you mean {g}?"))
    )]
    UnknownChannel {
        /// The name given.
        name: String,
        /// The name it most likely means.
        guess: Option<String>,
    },
}

/// The forms a measure takes, as the syntax error lists them.
pub const FORMS: &str = "peak(X), at(X, T), final(X), rms(X, T0, T1), cross(X, LEVEL), period(X) or period(X, LEVEL) (X a variable or component, times in macsecs)";

/// Whether `text` is written as a measure (a name followed by `(`), not as
/// the name of a meter or criterion.
pub fn looks_like_measure(text: &str) -> bool {
    text.contains('(')
}

impl Measure {
    /// Reads `text` against program `p`.
    pub fn parse(p: &Program, text: &str) -> Result<Self, MeasureError> {
        let compact: String = text.chars().filter(|c| !c.is_whitespace()).collect();
        let syntax = |why: String| MeasureError::Syntax {
            text: text.trim().to_string(),
            why,
        };
        let (kind, rest) = compact
            .split_once('(')
            .ok_or_else(|| syntax("no `(`".into()))?;
        let args = rest
            .strip_suffix(')')
            .ok_or_else(|| syntax("it must end in `)`".into()))?;
        let mut parts = args.split(',');
        let channel = parts.next().unwrap_or_default();
        if channel.is_empty() {
            return Err(syntax("no channel named".into()));
        }
        let numbers = parts
            .map(|a| match a.parse::<f64>() {
                Ok(v) if v.is_finite() => Ok(v),
                _ => Err(syntax(format!("`{a}` is not a finite number"))),
            })
            .collect::<Result<Vec<f64>, _>>()?;
        let count = |n: &[usize]| {
            if n.contains(&numbers.len()) {
                Ok(())
            } else {
                Err(syntax(format!(
                    "{kind} takes {} number{} after the channel, not {}",
                    n.iter()
                        .map(|k| k.to_string())
                        .collect::<Vec<_>>()
                        .join(" or "),
                    if n == [1] { "" } else { "s" },
                    numbers.len()
                )))
            }
        };
        let kind = match kind.to_ascii_lowercase().as_str() {
            "peak" => count(&[0]).map(|()| Kind::Peak)?,
            "at" => count(&[1]).map(|()| Kind::At(numbers[0]))?,
            "final" => count(&[0]).map(|()| Kind::Final)?,
            "rms" => {
                count(&[2])?;
                let (from, to) = (numbers[0], numbers[1]);
                if from < 0.0 || to <= from {
                    return Err(syntax(format!(
                        "the window {}…{} macsecs must start at 0 or later and end after it starts",
                        exact(from),
                        exact(to)
                    )));
                }
                Kind::Rms(from, to)
            }
            "cross" => count(&[1]).map(|()| Kind::Cross(numbers[0]))?,
            "period" => {
                count(&[0, 1]).map(|()| Kind::Period(numbers.first().copied().unwrap_or(0.0)))?
            }
            other => return Err(syntax(format!("`{other}` is not a kind of measure"))),
        };
        let channel = Channel::resolve(p, channel)?;
        Ok(Measure {
            name: compact.clone(),
            text: compact.clone(),
            kind,
            channel,
        })
    }

    /// The unit of its value: the channel's, or macsecs for a time.
    pub fn unit(&self) -> &str {
        match self.kind {
            Kind::Cross(_) | Kind::Period(_) => "macsec",
            _ => &self.channel.unit,
        }
    }

    /// `base` changed to record this measure's channel on every step,
    /// never thinned.
    pub fn request(&self, base: &RunRequest) -> RunRequest {
        recording(base, std::slice::from_ref(self))
    }

    /// Its value off `trace` (which records the channel on every step),
    /// in [`Measure::unit`]; `None` if the run does not reach what it asks
    /// for (a time past the end, no crossing, fewer than two upward ones).
    pub fn value(&self, trace: &Trace) -> Option<f64> {
        let k = trace
            .channels
            .iter()
            .position(|&c| c == self.channel.component)?;
        let scale = self.channel.volts_per_unit;
        let ys: Vec<f64> = trace.values[k].iter().map(|v| v / scale).collect();
        let ts = &trace.times;
        if ys.is_empty() {
            return None;
        }
        let v = match self.kind {
            Kind::Peak => peak(ts, &ys),
            Kind::At(t) => at(ts, &ys, t)?,
            Kind::Final => *ys.last()?,
            Kind::Rms(t0, t1) => rms(ts, &ys, t0, t1)?,
            Kind::Cross(level) => crossings(ts, &ys, level, false).next()?,
            Kind::Period(level) => {
                let up: Vec<f64> = crossings(ts, &ys, level, true).collect();
                let [.., a, b] = up[..] else {
                    return None;
                };
                b - a
            }
        };
        v.is_finite().then_some(v)
    }
}

/// The measures a board and its sheet declare (`measures: { NAME: TEXT }`),
/// in name order, the sheet's replacing the board's of the same name; a
/// text that cannot be read is refused at its place in the file.
pub fn declared(
    p: &Program,
    board: &LoadedBoard,
    sheet: Option<&LoadedSheet>,
) -> Result<Vec<Measure>, MeasureError> {
    let mut texts: Vec<(&str, &str, Vec<&SourceText>)> = Vec::new();
    let from_sheet = sheet.into_iter().flat_map(|s| {
        (s.sheet.measures.iter()).map(move |(n, t)| (n.as_str(), t.as_str(), vec![&s.source]))
    });
    let from_board =
        (board.file.measures.iter()).map(|(n, t)| (n.as_str(), t.as_str(), board.sources()));
    for (name, text, sources) in from_sheet.chain(from_board) {
        if !texts.iter().any(|(n, _, _)| *n == name) {
            texts.push((name, text, sources));
        }
    }
    texts.sort_by(|a, b| a.0.cmp(b.0));
    texts
        .into_iter()
        .map(|(name, text, sources)| {
            let mut m = Measure::parse(p, text).map_err(|error| {
                let (src, (line, column)) = locate_in(&sources, "measures", name, 0);
                MeasureError::Declared {
                    place: format!("{}:{line}:{column}", src.path.display()),
                    name: name.to_string(),
                    error: Box::new(error),
                }
            })?;
            m.name = name.to_string();
            Ok(m)
        })
        .collect()
}

/// `base` changed to record the channels of `measures` on every step,
/// never thinned.
pub fn recording(base: &RunRequest, measures: &[Measure]) -> RunRequest {
    let mut r = base.clone();
    r.channels = Vec::new();
    for m in measures {
        if !r.channels.contains(&m.channel.component) {
            r.channels.push(m.channel.component);
        }
    }
    r.options.record_interval = r.options.step;
    let steps = (r.plan.end(&r.options) / r.options.step).ceil();
    r.max_samples = (steps.min(r.options.max_steps as f64) as usize).saturating_add(2);
    r
}

/// The values of `measures` on one run of `p` as `base` asks (recording
/// their channels on every step), each `None` where the run does not reach
/// what it asks for.
pub fn measure(p: &Program, base: &RunRequest, measures: &[Measure]) -> Vec<Option<f64>> {
    let run = crate::machine::engine::run_with(p, &recording(base, measures));
    measures.iter().map(|m| m.value(&run.trace)).collect()
}

/// The sample of largest magnitude, refined by the parabola through it and
/// its neighbours where they are equally spaced.
fn peak(ts: &[f64], ys: &[f64]) -> f64 {
    let k = (0..ys.len())
        .max_by(|&a, &b| ys[a].abs().total_cmp(&ys[b].abs()))
        .expect("non-empty");
    if k == 0 || k + 1 == ys.len() {
        return ys[k];
    }
    let (h0, h1) = (ts[k] - ts[k - 1], ts[k + 1] - ts[k]);
    let curvature = ys[k + 1] - 2.0 * ys[k] + ys[k - 1];
    if (h0 - h1).abs() > 1e-9 * h0 || curvature == 0.0 {
        return ys[k];
    }
    let slope = ys[k + 1] - ys[k - 1];
    ys[k] - slope * slope / (8.0 * curvature)
}

/// The cubic through the four samples nearest interval `k` (`ts[k]…ts[k+1]`)
/// evaluated at `t` (Lagrange's form; all the samples if there are fewer).
fn cubic(ts: &[f64], ys: &[f64], k: usize, t: f64) -> f64 {
    let hi = (k.saturating_sub(1) + 4).min(ts.len());
    let lo = hi.saturating_sub(4);
    let mut sum = 0.0;
    for i in lo..hi {
        let mut w = 1.0;
        for j in lo..hi {
            if j != i {
                w *= (t - ts[j]) / (ts[i] - ts[j]);
            }
        }
        sum += w * ys[i];
    }
    sum
}

/// The interval `k` with `ts[k] ≤ t ≤ ts[k+1]`, if `t` is within the trace.
fn interval(ts: &[f64], t: f64) -> Option<usize> {
    let (first, last) = (*ts.first()?, *ts.last()?);
    if t < first || t > last {
        return None;
    }
    let k = ts.partition_point(|&s| s <= t).saturating_sub(1);
    Some(k.min(ts.len().saturating_sub(2)))
}

/// The value at `t` (`None` outside the run).
fn at(ts: &[f64], ys: &[f64], t: f64) -> Option<f64> {
    if ts.len() == 1 {
        return (t == ts[0]).then_some(ys[0]);
    }
    Some(cubic(ts, ys, interval(ts, t)?, t))
}

/// √(mean of y²) over `[t0, t1]` by the trapezoidal rule on the steps,
/// the window's ends interpolated (`None` if the run does not cover it).
fn rms(ts: &[f64], ys: &[f64], t0: f64, t1: f64) -> Option<f64> {
    let (y0, y1) = (at(ts, ys, t0)?, at(ts, ys, t1)?);
    let mut points = vec![(t0, y0)];
    points.extend(
        ts.iter()
            .zip(ys)
            .filter(|(t, _)| **t > t0 && **t < t1)
            .map(|(&t, &y)| (t, y)),
    );
    points.push((t1, y1));
    let integral: f64 = points
        .windows(2)
        .map(|w| 0.5 * (w[1].0 - w[0].0) * (w[0].1 * w[0].1 + w[1].1 * w[1].1))
        .sum();
    Some((integral / (t1 - t0)).sqrt())
}

/// The times at which `ys` crosses `level` (upward only if `upward`), each
/// located on the interpolating cubic by bisection.
fn crossings<'a>(
    ts: &'a [f64],
    ys: &'a [f64],
    level: f64,
    upward: bool,
) -> impl Iterator<Item = f64> + 'a {
    (0..ys.len().saturating_sub(1)).filter_map(move |k| {
        let (a, b) = (ys[k] - level, ys[k + 1] - level);
        let up = a < 0.0 && b >= 0.0;
        let down = a > 0.0 && b <= 0.0;
        if !(up || (down && !upward)) {
            return None;
        }
        let f = |t: f64| cubic(ts, ys, k, t) - level;
        let (mut lo, mut hi) = (ts[k], ts[k + 1]);
        let rising = up;
        for _ in 0..60 {
            let mid = 0.5 * (lo + hi);
            if (f(mid) < 0.0) == rising {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        Some(0.5 * (lo + hi))
    })
}
