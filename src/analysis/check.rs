//! `anacomp check`: every meter three ways (RK4 run, Lyapunov, frequency
//! domain), the modes, the spectra beyond the paper (Dryden, von Kármán),
//! zero crossings, and the step-gust response with Duhamel's integral
//! against the RK4 trace. Numbers only: their text and charts are made
//! by the presentation layer (present/check.rs).

use crate::analysis::linear::{FrequencyModel, LinearError, LinearModel, ModeInfo, exact_physical};
use crate::analysis::spectrum::Spectrum;
use crate::machine::bookkeeping;
use crate::machine::engine::{self, Run};
use crate::machine::program::Program;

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
    /// The metered variable is 0 at every instant on this board (its row
    /// over the states sees none of the motion from the initial state:
    /// [`LinearModel::identically_zero`]): every comparison of it (the
    /// three methods, the spectra, N0, Duhamel) tests nothing.
    pub identically_zero: bool,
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
    pub frequency: Option<FrequencyModel>,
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
    /// Every metered variable is 0 at every instant on this board.
    #[error(
        "every metered variable is identically 0 on this board, so the methods have nothing to compare"
    )]
    NothingVaries,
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
    /// Lyapunov, frequency domain vs Lyapunov) over the meters whose
    /// variable is not identically 0, or why there is nothing to compare:
    /// no meters, a run that is not valid, no metered variable that varies,
    /// or a meter without an RK4 or Lyapunov value.
    pub fn worst_difference(&self) -> Result<f64, NotJudged> {
        if self.meters.is_empty() {
            return Err(NotJudged::NoMeters);
        }
        if !self.run_valid {
            return Err(NotJudged::RunInvalid);
        }
        if self.meters.iter().all(|m| m.identically_zero) {
            return Err(NotJudged::NothingVaries);
        }
        let mut worst = 0.0f64;
        for m in self.meters.iter().filter(|m| !m.identically_zero) {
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
    let mut traced = p.clone();
    traced.recorder = p
        .meters
        .iter()
        .map(|m| p.variables[m.variable].at)
        .collect();
    let run: Run = engine::run(&traced);
    let (frequency, frequency_note) = match FrequencyModel::new(p, &lin) {
        Ok(f) if modes.iter().all(ModeInfo::is_stable) => (Some(f), None),
        Ok(_) => (
            None,
            Some("the board is unstable: no mean square exists".to_string()),
        ),
        Err(e) => (None, Some(e.to_string())),
    };
    let spectra = frequency.as_ref().map_or(vec![], |f| {
        let exp = f.exponential_spectrum();
        let dryden = Spectrum::dryden_of(&exp).expect("exponential");
        let vk = Spectrum::von_karman_of(&dryden).expect("Dryden");
        vec![exp, dryden, vk]
    });
    let samples = comparison_samples(&modes, &run, p.time.problem_per_macsec);
    let methods = Methods {
        p,
        lin: &lin,
        run: &run,
        readings: bookkeeping::readings(p, &run.meters),
        exact: exact_physical(p, &lin).unwrap_or_else(|| vec![f64::INFINITY; p.meters.len()]),
        frequency: frequency.as_ref(),
        spectra: &spectra,
        samples: &samples,
    };
    let meters = (0..p.meters.len()).map(|i| methods.meter(i)).collect();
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
        run_valid: run.is_valid(),
        frequency,
    })
}

/// The trace samples the responses are compared at: five time constants of
/// the slowest mode (the whole trace if none decays), at most 300 of them.
fn comparison_samples(modes: &[ModeInfo], run: &Run, problem_per_macsec: f64) -> Vec<usize> {
    let slowest = modes
        .iter()
        .map(|m| -m.lambda.re)
        .filter(|r| *r > 0.0)
        .fold(f64::INFINITY, f64::min);
    let window = if slowest.is_finite() {
        5.0 / slowest / problem_per_macsec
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
    (0..n_window.min(run.trace.times.len()))
        .step_by(stride)
        .collect()
}

/// What the meters are checked with: the board, its linear model, the RK4
/// run (recording each metered variable) and its readings, the Lyapunov
/// integral squares (infinite if the board is unstable), the frequency
/// model with its spectra, and the trace samples compared.
struct Methods<'a> {
    p: &'a Program,
    lin: &'a LinearModel,
    run: &'a Run,
    readings: Vec<bookkeeping::Reading>,
    exact: Vec<f64>,
    frequency: Option<&'a FrequencyModel>,
    spectra: &'a [Spectrum],
    samples: &'a [usize],
}

impl Methods<'_> {
    /// Meter `i` checked every way.
    fn meter(&self, i: usize) -> MeterCheck {
        let (p, run) = (self.p, self.run);
        let m = &p.meters[i];
        let var = &p.variables[m.variable];
        let k = p.time.problem_per_macsec;
        let times: Vec<f64> = self
            .samples
            .iter()
            .map(|&j| run.trace.times[j] * k)
            .collect();
        let trace = self
            .samples
            .iter()
            .map(|&j| run.trace.values[i][j] / var.volts_per_unit)
            .collect();
        let reading = &self.readings[i];
        let fd = self.frequency;
        let spectrum = |s: usize| fd.map(|f| f.mean_square(i, &self.spectra[s]));
        let crossings = |s: usize| fd.and_then(|f| f.zero_crossings(i, &self.spectra[s]));
        MeterCheck {
            name: m.name.clone(),
            variable: var.name.clone(),
            unit: var.unit.clone(),
            rk4: match reading.integral_square {
                Some(v) if run.is_valid() => v,
                _ => f64::NAN,
            },
            lyapunov: self.exact[i],
            frequency: spectrum(0),
            dryden: spectrum(1),
            von_karman: spectrum(2),
            n0_exponential: crossings(0),
            n0_dryden: crossings(1),
            step: fd.map_or(vec![], |f| f.step_response(i, &times)),
            duhamel: fd.map_or(vec![], |f| f.exponential_response(i, &times)),
            times,
            trace,
            floor: 1e-6
                * reading
                    .factors
                    .iter()
                    .map(|f| f.value)
                    .product::<f64>()
                    .abs(),
            identically_zero: self
                .lin
                .row_over_states(&p.components[var.at].output)
                .is_some_and(|l| self.lin.identically_zero(&l)),
        }
    }
}
