//! `anacomp check`: every meter three ways (RK4 run, Lyapunov, frequency
//! domain), the modes, the spectra beyond the paper (Dryden, von Kármán),
//! zero crossings, and the step-gust response with Duhamel's integral
//! against the RK4 trace.

use std::fmt::Write;

use crate::analysis::linear::{FrequencyModel, LinearError, LinearModel, ModeInfo, exact_physical};
use crate::analysis::spectrum::Spectrum;
use crate::machine::bookkeeping;
use crate::machine::engine::{self, Run};
use crate::machine::program::Program;
use crate::machine::setup::Compiled;
use crate::present::plots::curves;
use crate::present::render::Chart;
use crate::present::{self, NO_READING, finite, labelled, sig};

/// One meter checked three ways, plus what the spectra beyond the paper give.
#[derive(Debug, Clone)]
pub struct MeterCheck {
    /// Meter label.
    pub name: String,
    /// Metered variable and its unit.
    pub variable: String,
    /// Unit of the variable.
    pub unit: String,
    /// `∫ y² dt` from the RK4 run (NaN if the run is not valid).
    pub rk4: f64,
    /// From the Lyapunov equation.
    pub lyapunov: f64,
    /// `∫|G|²Φ dω` with the board's exponential spectrum.
    pub frequency: Option<f64>,
    /// With the Dryden spectrum of the same variance and scale.
    pub dryden: Option<f64>,
    /// With the von Kármán spectrum of the same variance and scale.
    pub von_karman: Option<f64>,
    /// Zero crossings per unit problem time, exponential spectrum.
    pub n0_exponential: Option<f64>,
    /// Zero crossings, Dryden spectrum.
    pub n0_dryden: Option<f64>,
    /// Sample times of the comparison (problem time).
    pub times: Vec<f64>,
    /// RK4 trace of the variable at `times`.
    pub trace: Vec<f64>,
    /// Response to a unit step of the input (Eq. A8).
    pub step: Vec<f64>,
    /// Response to the board's exponential input by Duhamel (Eq. 10).
    pub duhamel: Vec<f64>,
    /// The physical value of a 1 µV meter reading: differences below it are
    /// rounding (a meter that reads 0 V).
    pub floor: f64,
}

impl MeterCheck {
    /// `|a − b|` relative to the larger of them and the meter's floor.
    pub fn relative(&self, a: f64, b: f64) -> f64 {
        (a - b).abs() / a.abs().max(b.abs()).max(self.floor)
    }
}

impl MeterCheck {
    /// Largest difference between Duhamel and the RK4 trace, relative to
    /// the trace's peak.
    pub fn duhamel_difference(&self) -> f64 {
        let peak = self.trace.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let worst = self
            .trace
            .iter()
            .zip(&self.duhamel)
            .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
        if peak > 0.0 { worst / peak } else { worst }
    }
}

/// Everything `check` found.
#[derive(Debug, Clone)]
pub struct CheckResult {
    /// Modes, least stable first.
    pub modes: Vec<ModeInfo>,
    /// Per meter.
    pub meters: Vec<MeterCheck>,
    /// Why the frequency-domain part is missing, if it is.
    pub frequency_note: Option<String>,
    /// The input spectra (exponential, Dryden, von Kármán), if any.
    pub spectra: Vec<Spectrum>,
    /// Name of the input variable.
    pub input: String,
    /// Its unit.
    pub input_unit: String,
    /// Whether the RK4 run gave valid readings.
    pub run_valid: bool,
    /// The frequency model, for the plots.
    frequency: Option<FrequencyModel>,
}

/// Why a check's methods cannot be compared: what is missing, and for a
/// meter which one.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum NotJudged {
    /// The board has no meters.
    #[error("the board has no meters, so there is nothing to check")]
    NoMeters,
    /// The RK4 run gave no valid readings.
    #[error(
        "the RK4 run is not valid (unstable, diverged, overloaded or not settled), so it has no readings to compare"
    )]
    RunInvalid,
    /// This meter has no RK4 reading.
    #[error("meter {0} has no RK4 reading (a pot in its chain is at 0)")]
    NoRk4(String),
    /// This meter has no Lyapunov value.
    #[error(
        "meter {0} has no Lyapunov value (the board is unstable, or a pot in its chain is at 0)"
    )]
    NoLyapunov(String),
    /// This meter's frequency-domain mean square is not finite.
    #[error("meter {0}: the frequency-domain mean square is not a finite number")]
    FrequencyNotFinite(String),
    /// The relative difference of this meter's methods is not finite.
    #[error("meter {0}: the difference of the methods is not a finite number")]
    DifferenceNotFinite(String),
}

impl CheckResult {
    /// The largest relative difference between the methods (RK4 vs
    /// Lyapunov, frequency domain vs Lyapunov), or why there is nothing to
    /// compare: no meters, a run that is not valid, or a meter without an
    /// RK4 or Lyapunov value.
    pub fn worst_difference(&self) -> Result<f64, NotJudged> {
        if self.meters.is_empty() {
            return Err(NotJudged::NoMeters);
        }
        if !self.run_valid {
            return Err(NotJudged::RunInvalid);
        }
        let mut worst = 0.0f64;
        for m in &self.meters {
            let meter = || m.name.clone();
            if !m.rk4.is_finite() {
                return Err(NotJudged::NoRk4(meter()));
            }
            if !m.lyapunov.is_finite() {
                return Err(NotJudged::NoLyapunov(meter()));
            }
            if m.frequency.is_some_and(|f| !f.is_finite()) {
                return Err(NotJudged::FrequencyNotFinite(meter()));
            }
            for d in std::iter::once(m.relative(m.rk4, m.lyapunov))
                .chain(m.frequency.map(|f| m.relative(f, m.lyapunov)))
            {
                if !d.is_finite() {
                    return Err(NotJudged::DifferenceNotFinite(meter()));
                }
                worst = worst.max(d);
            }
        }
        Ok(worst)
    }
}

/// Runs every check on a compiled board.
pub fn check(p: &Program) -> Result<CheckResult, LinearError> {
    let lin = LinearModel::extract(p)?;
    let modes = lin.modes();
    let exact = exact_physical(p, &lin).unwrap_or_else(|| vec![f64::INFINITY; p.meters.len()]);
    let mut traced = p.clone();
    traced.recorder = p
        .meters
        .iter()
        .map(|m| p.variables[m.variable].at)
        .collect();
    let run: Run = engine::run(&traced);
    let readings = bookkeeping::readings(p, &run.meters);
    let run_valid = run.is_valid();
    let (frequency, frequency_note) = match FrequencyModel::new(p, &lin) {
        Ok(f) if modes.iter().all(ModeInfo::is_stable) => (Some(f), None),
        Ok(_) => (
            None,
            Some("the board is unstable: no mean square exists".to_string()),
        ),
        Err(e) => (None, Some(e.to_string())),
    };
    let k = p.time.problem_per_macsec;
    let spectra = frequency.as_ref().map_or(vec![], |f| {
        let exp = f.exponential_spectrum();
        let dryden = Spectrum::dryden_of(&exp).expect("exponential");
        let vk = Spectrum::von_karman_of(&dryden).expect("Dryden");
        vec![exp, dryden, vk]
    });
    // The comparison window: five time constants of the slowest mode; at
    // most 300 samples of the trace.
    let slowest = modes
        .iter()
        .map(|m| -m.lambda.re)
        .filter(|r| *r > 0.0)
        .fold(f64::INFINITY, f64::min);
    let window = if slowest.is_finite() {
        5.0 / slowest / k
    } else {
        f64::INFINITY
    };
    let n_window = run
        .trace
        .times
        .iter()
        .take_while(|&&t| t <= window)
        .count()
        .max(2);
    let stride = n_window.div_ceil(300).max(1);
    let idx: Vec<usize> = (0..n_window.min(run.trace.times.len()))
        .step_by(stride)
        .collect();
    let times: Vec<f64> = idx.iter().map(|&i| run.trace.times[i] * k).collect();
    let meters = p
        .meters
        .iter()
        .enumerate()
        .map(|(i, m)| {
            let var = &p.variables[m.variable];
            let trace: Vec<f64> = idx
                .iter()
                .map(|&j| run.trace.values[i][j] / var.volts_per_unit)
                .collect();
            let fd = frequency.as_ref();
            MeterCheck {
                name: m.name.clone(),
                variable: var.name.clone(),
                unit: var.unit.clone(),
                rk4: if run_valid {
                    readings[i].integral_square.unwrap_or(f64::NAN)
                } else {
                    f64::NAN
                },
                lyapunov: exact[i],
                frequency: fd.map(|f| f.mean_square(i, &spectra[0])),
                dryden: fd.map(|f| f.mean_square(i, &spectra[1])),
                von_karman: fd.map(|f| f.mean_square(i, &spectra[2])),
                n0_exponential: fd.and_then(|f| f.zero_crossings(i, &spectra[0])),
                n0_dryden: fd.and_then(|f| f.zero_crossings(i, &spectra[1])),
                step: fd.map_or(vec![], |f| f.step_response(i, &times)),
                duhamel: fd.map_or(vec![], |f| f.exponential_response(i, &times)),
                times: times.clone(),
                trace,
                floor: 1e-6
                    * readings[i]
                        .factors
                        .iter()
                        .map(|f| f.value)
                        .product::<f64>()
                        .abs(),
            }
        })
        .collect();
    let input = frequency
        .as_ref()
        .map_or(String::new(), |f| f.input_name.clone());
    let input_unit = p
        .variables
        .iter()
        .find(|v| v.name == input)
        .map_or(String::new(), |v| v.unit.clone());
    Ok(CheckResult {
        modes,
        meters,
        frequency_note,
        spectra,
        input,
        input_unit,
        run_valid,
        frequency,
    })
}

fn rel(m: &MeterCheck, a: f64, b: f64) -> String {
    match finite(m.relative(a, b)) {
        Some(d) if a.is_finite() && b.is_finite() => format!("{d:.1e}"),
        _ => "—".into(),
    }
}

/// A value in exponent form to `decimals`, or "no reading" if it is not
/// finite (or missing).
fn e_form(v: Option<f64>, decimals: usize) -> String {
    v.and_then(finite)
        .map_or(NO_READING.into(), |v| format!("{v:.decimals$e}"))
}

/// An imaginary part with its sign, e.g. `+0.5`.
fn signed(v: f64) -> String {
    if v < 0.0 {
        sig(v, 6)
    } else {
        format!("+{}", sig(v, 6))
    }
}

/// The check as text for the terminal.
pub fn text(p: &Compiled, r: &CheckResult, tolerance: f64) -> String {
    let mut s = String::new();
    let time = p.time.problem_unit.as_str();
    let unit = &p.time.problem_unit;
    let _ = writeln!(s, "board     {}", p.setup.title);
    let _ = writeln!(s, "modes     (per {unit}; least stable first)");
    for m in &r.modes {
        let _ = writeln!(
            s,
            "          λ = {:>11} {:>12}i   ω = {} {}   ζ = {:>7}   {}",
            sig(m.lambda.re, 6),
            signed(m.lambda.im),
            sig(m.omega, 6),
            present::unit(&[("rad", 1), (time, -1)]),
            sig(m.zeta, 4),
            if m.is_stable() { "stable" } else { "UNSTABLE" }
        );
    }
    if !r.run_valid {
        let _ = writeln!(
            s,
            "RK4 run   not valid (unstable, diverged, overloaded or not settled)"
        );
    }
    let _ = writeln!(
        s,
        "\n{:<8} {:<8} {:>15} {:>15} {:>15} {:>9} {:>9}",
        "meter", "variable", "RK4 ∫y²dt", "Lyapunov", "∫|G|²Φ (exp)", "RK4−Lyap", "FD−Lyap"
    );
    for m in &r.meters {
        let _ = writeln!(
            s,
            "{:<8} {:<8} {:>15} {:>15} {:>15} {:>9} {:>9}",
            m.name,
            m.variable,
            e_form(Some(m.rk4), 9),
            e_form(Some(m.lyapunov), 9),
            m.frequency.map_or("—".into(), |f| e_form(Some(f), 9)),
            rel(m, m.rk4, m.lyapunov),
            m.frequency.map_or("—".into(), |f| rel(m, f, m.lyapunov))
        );
    }
    let _ = match r.worst_difference() {
        Ok(worst) => writeln!(
            s,
            "agreement {} (worst {worst:.1e}, tolerance {tolerance:e})",
            if worst <= tolerance { "OK" } else { "FAILED" },
        ),
        Err(why) => writeln!(s, "agreement not judged: {why}"),
    };
    if let Some(note) = &r.frequency_note {
        let _ = writeln!(s, "frequency domain: {note}");
    } else {
        let _ = writeln!(
            s,
            "\nbeyond the paper: the same mean squares in other spectra of the same variance and scale"
        );
        if let [
            Spectrum::Exponential { amplitude, rate },
            Spectrum::Dryden { variance, scale },
            _,
        ] = r.spectra.as_slice()
        {
            let _ = writeln!(
                s,
                "  input {}: the board's A e^(−bt), A = {}, b = {} per {unit}, stands for σ² = {} with scale λ = {} {unit}",
                r.input,
                sig(*amplitude, 4),
                sig(*rate, 4),
                sig(*variance, 4),
                sig(*scale, 4)
            );
        }
        let _ = writeln!(
            s,
            "{:<8} {:>14} {:>14} {:>9} {:>14} {:>9} {:>12} {:>12}",
            "meter", "exponential", "Dryden", "Δ", "von Kármán", "Δ", "N0 exp", "N0 Dryden"
        );
        for m in &r.meters {
            let d = |v: Option<f64>| match (v, m.frequency) {
                (Some(a), Some(b)) if b != 0.0 && finite(a / b).is_some() => {
                    format!("{:+.1} %", 100.0 * (a / b - 1.0))
                }
                _ => "—".into(),
            };
            let n0 = |v: Option<f64>| v.map_or("∞".into(), |x| e_form(Some(x), 4));
            let _ = writeln!(
                s,
                "{:<8} {:>14} {:>14} {:>9} {:>14} {:>9} {:>12} {:>12}",
                m.name,
                m.frequency.map_or("—".into(), |v| e_form(Some(v), 6)),
                m.dryden.map_or("—".into(), |v| e_form(Some(v), 6)),
                d(m.dryden),
                m.von_karman.map_or("—".into(), |v| e_form(Some(v), 6)),
                d(m.von_karman),
                n0(m.n0_exponential),
                n0(m.n0_dryden)
            );
        }
        let _ = writeln!(
            s,
            "  (N0: zero crossings per {unit}, Eq. 9; ∞ where the response spectrum falls no faster than ω⁻³)"
        );
        for m in &r.meters {
            let _ = writeln!(
                s,
                "duhamel   {}: Eq. 10 over the Eq. A8 step response vs the RK4 trace: {} of peak",
                m.name,
                e_form(Some(m.duhamel_difference()), 1)
            );
        }
    }
    s
}

/// The plots: input spectra and `|G|²Φ` (Figs. 4, 5), and the responses.
pub fn charts(p: &Compiled, r: &CheckResult) -> Vec<(String, Chart)> {
    let Some(f) = &r.frequency else { return vec![] };
    let unit = p.time.problem_unit.as_str();
    // Angular frequency in rad per problem-time unit; densities per it.
    let omega = present::unit(&[("rad", 1), (unit, -1)]);
    let density = |of: &str| present::unit(&[(of, 2), (&omega, -1)]);
    // Frequency range: up to where every response spectrum (exponential
    // input) has 98 % of its area, on a logarithmic grid.
    let b = f.rate / f.k;
    let grid: Vec<f64> = (0..=600)
        .map(|i| b * 1e-2 * 10f64.powf(i as f64 / 100.0))
        .collect();
    let w_max = (0..r.meters.len())
        .map(|i| {
            let v: Vec<f64> = grid
                .iter()
                .map(|&w| f.transfer(i, w).norm_sqr() * r.spectra[0].density(w))
                .collect();
            let mut cum = vec![0.0];
            for k in 1..grid.len() {
                cum.push(cum[k - 1] + 0.5 * (v[k] + v[k - 1]) * (grid[k] - grid[k - 1]));
            }
            let total = *cum.last().expect("grid");
            grid[cum
                .iter()
                .position(|&c| c >= 0.98 * total)
                .unwrap_or(grid.len() - 1)]
        })
        .fold(b, f64::max);
    // Log-log axes: from two decades below the input's corner to a decade
    // past where the responses have 98 % of their area.
    let ws: Vec<f64> = grid
        .iter()
        .copied()
        .filter(|&w| w <= 10.0 * w_max)
        .collect();
    let mut panels = vec![(
        labelled(&format!("Φ of {}", r.input), &density(&r.input_unit)),
        r.spectra
            .iter()
            .map(|s| {
                (
                    s.label().to_string(),
                    ws.clone(),
                    ws.iter().map(|&w| s.density(w)).collect(),
                )
            })
            .collect(),
    )];
    for (i, m) in r.meters.iter().enumerate() {
        panels.push((
            labelled(&format!("|G|²Φ of {}", m.variable), &density(&m.unit)),
            r.spectra
                .iter()
                .map(|s| {
                    (
                        s.label().to_string(),
                        ws.clone(),
                        ws.iter()
                            .map(|&w| f.transfer(i, w).norm_sqr() * s.density(w))
                            .collect(),
                    )
                })
                .collect(),
        ));
    }
    let mut spectrum = curves(
        format!("{}: spectra (one-sided)", p.setup.title),
        "input spectra and response spectra |G(iω)|²Φ(ω); area = mean square; log-log axes".into(),
        format!("{}, log scale", labelled("ω", &omega)),
        panels,
    );
    spectrum.log_x = true;
    for panel in &mut spectrum.panels {
        panel.log_y = true;
    }
    let mut resp = Vec::new();
    for m in &r.meters {
        resp.push((
            labelled(&m.variable, &m.unit),
            vec![
                ("RK4 trace".to_string(), m.times.clone(), m.trace.clone()),
                (
                    "Duhamel (Eq. 10) over the Fourier step response".to_string(),
                    m.times.clone(),
                    m.duhamel.clone(),
                ),
            ],
        ));
        resp.push((
            labelled(
                &format!("{} per unit step of {}", m.variable, r.input),
                &present::unit(&[(&m.unit, 1), (&r.input_unit, -1)]),
            ),
            vec![(
                "step response (Eq. A8)".to_string(),
                m.times.clone(),
                m.step.clone(),
            )],
        ));
    }
    let response = curves(
        format!("{}: response to the board's input", p.setup.title),
        "RK4 trace against Duhamel's integral; unit-step response from the transfer function"
            .into(),
        labelled("problem time", unit),
        resp,
    );
    vec![("spectrum".into(), spectrum), ("response".into(), response)]
}
