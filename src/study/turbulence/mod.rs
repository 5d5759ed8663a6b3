//! Random turbulence on the machine: Etkin's theorem by experiment.
//!
//! Etkin's theorem (McClean 1960, Sec. 2.3) says that the integral square of
//! a linear system's response to the transient gust `A e^(−at)` equals its
//! mean square in random turbulence of the one-sided spectrum
//! `A²/(π(a² + ω²))` ([`Spectrum::Exponential`]). A board that drives the
//! system from a noise generator through a shaping filter with that output
//! spectrum measures the second number directly: the long-run time average
//! of the metered square.
//!
//! [`run`] makes `runs` independent runs of such a board in parallel
//! (rayon), run `k` with every noise generator's seed rewritten to
//! `seed + k` (the `j`-th generator of the board to `seed + k + j·2³²`), so
//! a run is reproduced bit for bit by its seed alone. Each run is
//! `duration` macsecs long; its meters are recorded on a grid of
//! [`Request::points`] samples, and the mean square of each metered
//! variable is the increase of its integral square after the warm-up,
//! divided by the problem time it took. Over the runs: the mean, its
//! standard error `s/√runs` and a **95 % Student-t** confidence interval
//! `mean ± t₀.₉₇₅(runs − 1) · s/√runs` (the per-run mean squares are close to
//! normal for runs much longer than the correlation time). Beside them,
//! [`exact()`] gives what the board must converge to (discrete Lyapunov of
//! the held samples, and the white-noise value), and [`gust_reference`]
//! what the exponential-gust board gives (its RK4 integral square, the
//! Lyapunov integral square, and the frequency-domain mean square in the
//! Dryden spectrum of the same variance and scale). The text and the charts
//! (a strip chart of one run, the running mean square converging) are made
//! by the presentation layer (present/turbulence.rs).

pub mod exact;

use std::path::{Path, PathBuf};

use rayon::prelude::*;

use crate::analysis::linear::{FrequencyModel, LinearModel, exact_physical};
use crate::analysis::spectrum::Spectrum;
use crate::machine::board::LoadedBoard;
use crate::machine::bookkeeping;
use crate::machine::compiler::{self, Settings};
use crate::machine::engine::{self, RunRequest, Stop, Trace};
use crate::machine::limits::MAX_TURBULENCE_WORK;
use crate::machine::number::{Quantity, number, show};
use crate::machine::program::Program;
use crate::machine::setup::Compiled;

pub use exact::{Exact, ExactError, exact};

/// What to run: how long, how often, from which seed.
#[derive(Debug, Clone, PartialEq)]
pub struct Request {
    /// Length of each run, macsecs.
    pub duration: f64,
    /// Number of independent runs (seeds `seed`, `seed + 1`, …).
    pub runs: usize,
    /// Seed of the first run.
    pub seed: u64,
    /// Start of the averaging, macsecs; `None`: five time constants of the
    /// slowest mode (the variance is then within `e⁻¹⁰` of stationary).
    pub warm_up: Option<f64>,
    /// Length of the strip chart of the first run, macsecs; `None`: twenty
    /// time constants of the slowest mode (at most the run).
    pub strip: Option<f64>,
    /// Samples of each meter per run (the running mean square's grid).
    pub points: usize,
    /// Worker threads; `None`: rayon's global pool.
    pub threads: Option<usize>,
    /// Most RK4 steps the study may take in all (runs × steps per run),
    /// checked before any run starts ([`MAX_TURBULENCE_WORK`] by default).
    pub max_work: u64,
}

impl Request {
    /// `runs` runs of `duration` macsecs from `seed`, the rest by default.
    pub fn new(duration: f64, runs: usize, seed: u64) -> Self {
        Self {
            duration,
            runs,
            seed,
            warm_up: None,
            strip: None,
            points: 1000,
            threads: None,
            max_work: MAX_TURBULENCE_WORK,
        }
    }
}

/// Why a turbulence study has no numbers.
#[derive(Debug, thiserror::Error)]
pub enum TurbulenceError {
    /// The board or its settings do not compile.
    #[error("{0}")]
    Compile(#[from] crate::machine::diagnostics::Problems),
    /// The request cannot be run (the message says why and what to do).
    #[error("{0}")]
    Request(String),
    /// The run options the request makes cannot be run (the duration
    /// against the board's step and `max_steps`).
    #[error(transparent)]
    Options(#[from] crate::machine::program::OptionsError),
    /// The study would take more steps in all than its work limit allows.
    #[error("{0}")]
    Work(Work),
    /// A run's readings are not valid: the run's seed and what happened.
    #[error("run with seed {seed}: {what}")]
    Run {
        /// The seed of the run.
        seed: u64,
        /// What went wrong, and what to do.
        what: String,
    },
}

/// One meter over all runs.
#[derive(Debug, Clone, PartialEq)]
pub struct MeterResult {
    /// Meter label.
    pub name: String,
    /// Metered variable.
    pub variable: String,
    /// Its unit.
    pub unit: String,
    /// Each run's mean square, physical units.
    pub per_run: Vec<f64>,
    /// Their mean.
    pub mean: f64,
    /// `s/√runs`; `None` for a single run.
    pub standard_error: Option<f64>,
    /// The 95 % Student-t confidence interval of the mean; `None` for a
    /// single run.
    pub ci95: Option<(f64, f64)>,
}

/// The running mean square against time.
#[derive(Debug, Clone, PartialEq)]
pub struct Running {
    /// Machine time of each point, macsecs (after the warm-up).
    pub times: Vec<f64>,
    /// Per meter: the first run's running mean square at `times`.
    pub first: Vec<Vec<f64>>,
    /// Per meter: the running mean square averaged over the runs.
    pub mean: Vec<Vec<f64>>,
}

/// Everything a turbulence study measured.
#[derive(Debug, Clone)]
pub struct Turbulence {
    /// The compiled board with the first run's seeds.
    pub program: Compiled,
    /// Each run's length, macsecs.
    pub duration: f64,
    /// Start of the averaging, macsecs (on the recording grid).
    pub warm_up: f64,
    /// Number of runs.
    pub runs: usize,
    /// Seed of the first run.
    pub seed: u64,
    /// Per meter, in [`Program::meters`] order.
    pub meters: Vec<MeterResult>,
    /// The running mean squares.
    pub running: Running,
    /// The first run's recorder channels over its first [`Request::strip`]
    /// macsecs.
    pub strip: Trace,
    /// What the board converges to, or why that is not known.
    pub exact: Result<Exact, ExactError>,
    /// RK4 steps taken by all runs (the strip chart's excepted).
    pub steps: u64,
}

impl Turbulence {
    /// The averaging length of each run in problem time.
    pub fn averaged_problem_time(&self) -> f64 {
        (self.duration - self.warm_up) * self.program.time.problem_per_macsec
    }
}

/// The settings with every noise generator reseeded from `seed`
/// ([`Settings::seed`]; run `k` of a study is seeded with `seed + k`).
fn reseeded<'a>(settings: &Settings<'a>, seed: u64) -> Settings<'a> {
    Settings {
        seed: Some(seed),
        ..settings.clone()
    }
}

/// Runs the turbulence study: `request.runs` runs of the board with its
/// settings, in parallel, and the statistics of every meter.
pub fn run(
    board: &LoadedBoard,
    settings: &Settings,
    request: &Request,
) -> Result<Turbulence, TurbulenceError> {
    if request.runs == 0 {
        return refused("runs must be at least 1".into());
    }
    if request.points < 2 {
        return refused("points must be at least 2".into());
    }
    let program = compiler::compile(board, &reseeded(settings, request.seed))?;
    if exact::noise_sources(&program).is_empty() {
        return refused(format!(
            "`{}` has no noise generator: there is no turbulence to average",
            program.setup.title
        ));
    }
    if program.meters.is_empty() {
        return refused(format!(
            "`{}` has no meters: nothing to average",
            program.setup.title
        ));
    }
    let ex = exact(&program);
    let plan = Plan::new(&program, request, ex.as_ref().ok())?;
    let results = plan.all(board, settings, &program, request)?;
    let strip = plan.strip(&program, request);
    let meters = program
        .meters
        .iter()
        .enumerate()
        .map(|(i, m)| {
            let var = &program.variables[m.variable];
            MeterResult::of(
                m.name.clone(),
                var,
                results.iter().map(|r| r.finals[i]).collect(),
            )
        })
        .collect();
    Ok(Turbulence {
        steps: results.iter().map(|r| r.steps).sum(),
        running: Running::of(&results, program.meters.len()),
        program,
        duration: request.duration,
        warm_up: plan.warm_up,
        runs: request.runs,
        seed: request.seed,
        meters,
        strip,
        exact: ex,
    })
}

/// The work a study asks, refused past its limit: runs × steps per run,
/// and how long that would take at the rate measured on the board.
#[derive(Debug, Clone, PartialEq)]
pub struct Work {
    /// Runs asked.
    pub runs: usize,
    /// RK4 steps each run takes.
    pub steps_per_run: u64,
    /// Steps in all (saturating).
    pub total: u64,
    /// The limit in force ([`Request::max_work`]).
    pub limit: u64,
    /// Steps per second measured on a short pilot of the first run, times
    /// the threads that share the runs.
    pub rate: f64,
    /// Those threads.
    pub threads: usize,
}

/// Steps of the pilot run that measures a study's rate.
const PILOT_STEPS: u64 = 20_000;

impl Work {
    /// `Ok` if `request.runs` runs of `steps` steps are within the
    /// request's limit; else the work, with the rate measured by a pilot
    /// of [`PILOT_STEPS`] steps of `program` at `options`.
    fn check(
        program: &Compiled,
        request: &Request,
        options: &engine::RunOptions,
        steps: u64,
    ) -> Result<(), TurbulenceError> {
        let total = steps.saturating_mul(request.runs as u64);
        if total <= request.max_work {
            return Ok(());
        }
        let threads = request
            .threads
            .unwrap_or_else(rayon::current_num_threads)
            .clamp(1, request.runs.max(1));
        let mut pilot = RunRequest::new(program);
        pilot.options = options.clone();
        pilot.options.max_time = options.step * PILOT_STEPS.min(steps) as f64;
        pilot.options.max_steps = PILOT_STEPS.min(steps) + 1;
        pilot.plan = engine::RunPlan::FullLength;
        let start = std::time::Instant::now();
        let r = engine::run_with(program, &pilot);
        let seconds = start.elapsed().as_secs_f64().max(1e-9);
        Err(TurbulenceError::Work(Work {
            runs: request.runs,
            steps_per_run: steps,
            total,
            limit: request.max_work,
            rate: r.stats.steps.max(1) as f64 / seconds * threads as f64,
            threads,
        }))
    }

    /// The seconds the work would take at the measured rate.
    pub fn seconds(&self) -> f64 {
        self.total as f64 / self.rate
    }
}

impl std::fmt::Display for Work {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        use crate::machine::number::{about, duration};
        let steps = |v: u64| about(v as f64);
        write!(
            f,
            "{} runs × {} steps = {} steps, more than the {} a study may take; about {} at the {} steps/s measured on this board ({} thread{})",
            self.runs,
            steps(self.steps_per_run),
            steps(self.total),
            steps(self.limit),
            duration(self.seconds()),
            about(self.rate),
            self.threads,
            if self.threads == 1 { "" } else { "s" }
        )?;
        write!(
            f,
            "\n    hint: raise the limit with --max-work {} if that is meant, or run fewer or shorter runs",
            crate::machine::number::exact(self.total as f64)
        )
    }
}

/// A request the study refuses, and why.
fn refused<T>(why: String) -> Result<T, TurbulenceError> {
    Err(TurbulenceError::Request(why))
}

/// How every run of a study is made: the recording grid, the warm-up, the
/// run options, and each meter's physical value per volt.
struct Plan {
    /// The RK4 step, macsecs.
    step: f64,
    /// Recorded samples that fit every run (so the recorder never halves
    /// its rate).
    samples: usize,
    /// Recorded samples before the averaging starts.
    warm_steps: usize,
    /// Start of the averaging, macsecs (on the recording grid).
    warm_up: f64,
    /// The slowest mode's decay rate, per macsec (infinite if none decays).
    slowest: f64,
    /// The run options of every run.
    options: engine::RunOptions,
    /// Per meter: the physical integral square of one volt of reading.
    per_volt: Vec<f64>,
}

/// One run's results.
struct OneRun {
    /// Per meter: the mean square over the averaging.
    finals: Vec<f64>,
    /// Per meter: the running mean square at `times`.
    running: Vec<Vec<f64>>,
    /// RK4 steps taken.
    steps: u64,
    /// Machine times of the running mean squares, macsecs.
    times: Vec<f64>,
}

impl Plan {
    /// The plan of `request` on `program`, or why it cannot be run: a
    /// duration that is not positive, a warm-up that leaves nothing to
    /// average, a meter that would outgrow the reference (by the exact
    /// analysis, where there is one), options the engine refuses, or a
    /// meter without a reading.
    fn new(
        program: &Compiled,
        request: &Request,
        ex: Option<&Exact>,
    ) -> Result<Self, TurbulenceError> {
        let h = program.defaults.step;
        let d = request.duration;
        if !(d.is_finite() && d > 0.0) {
            return refused(format!(
                "duration {} macsecs must be positive and finite",
                number(d)
            ));
        }
        let record_every = ((d / (request.points as f64 * h)).round() as u64).max(1);
        let grid = record_every as f64 * h;
        // Five (twenty) time constants of the slowest mode by default.
        let slowest = crate::analysis::linear::Stability::of(program)
            .model
            .modes()
            .iter()
            .map(|m| -m.lambda.re * program.time.problem_per_macsec)
            .filter(|r| *r > 0.0)
            .fold(f64::INFINITY, f64::min);
        let warm_up = request.warm_up.unwrap_or(if slowest.is_finite() {
            5.0 / slowest
        } else {
            0.0
        });
        // Up to whole record intervals; a warm-up within rounding of one
        // (5/0.1 computed as 50.000000000001) is that one, not the next.
        let warm_steps = (warm_up.max(0.0) / grid * (1.0 - 1e-9)).ceil() as usize;
        let warm_up = warm_steps as f64 * grid;
        if warm_up >= d - grid {
            return refused(format!(
                "the warm-up of {} macsecs leaves nothing of a {} macsec run to average: lengthen the run",
                show(warm_up, Quantity::Time),
                number(d)
            ));
        }
        if let Some(e) = ex {
            fits_the_reference(program, e, d)?;
        }
        // Each run within the board's own `max_steps` (never raised here).
        let mut options = program.defaults.clone();
        options.max_time = d;
        options.record_interval = grid;
        let steps = options.check()?;
        Work::check(program, request, &options, steps)?;
        let per_volt: Vec<f64> = bookkeeping::readings(program, &vec![1.0; program.meters.len()])
            .iter()
            .map(|r| r.integral_square.unwrap_or(f64::NAN))
            .collect();
        if let Some(i) = per_volt.iter().position(|v| !v.is_finite()) {
            return refused(format!(
                "meter `{}` carries no reading (a pot in its chain is at 0)",
                program.meters[i].name
            ));
        }
        Ok(Self {
            step: h,
            samples: (d / grid).floor() as usize + 4,
            warm_steps,
            warm_up,
            slowest,
            options,
            per_volt,
        })
    }

    /// Every run of the request, in seed order: batches of seeds stepped
    /// together in lanes ([`engine::run_lanes`], each bit for bit its run
    /// alone), the batches in parallel (on `request.threads` threads if
    /// given).
    fn all(
        &self,
        board: &LoadedBoard,
        settings: &Settings,
        program: &Compiled,
        request: &Request,
    ) -> Result<Vec<OneRun>, TurbulenceError> {
        let work = || {
            let ks: Vec<usize> = (0..request.runs).collect();
            let batches = ks
                .par_chunks(engine::lanes::BATCH)
                .map(|chunk| self.batch(board, settings, program, request.seed, chunk))
                .collect::<Result<Vec<_>, _>>()?;
            Ok(batches.into_iter().flatten().collect())
        };
        match request.threads {
            Some(n) => rayon::ThreadPoolBuilder::new()
                .num_threads(n)
                .build()
                .map_err(|e| TurbulenceError::Request(format!("cannot start {n} threads: {e}")))?
                .install(work),
            None => work(),
        }
    }

    /// Runs `ks` (run `k` the board reseeded with `seed + k`; run 0 is
    /// `program`), stepped together.
    fn batch(
        &self,
        board: &LoadedBoard,
        settings: &Settings,
        program: &Compiled,
        seed: u64,
        ks: &[usize],
    ) -> Result<Vec<OneRun>, TurbulenceError> {
        let programs = ks
            .iter()
            .map(|&k| {
                let seed = seed.wrapping_add(k as u64);
                Ok(if k == 0 {
                    program.clone()
                } else {
                    compiler::compile(board, &reseeded(settings, seed))?
                })
            })
            .collect::<Result<Vec<Compiled>, TurbulenceError>>()?;
        let requests: Vec<RunRequest> = programs
            .iter()
            .map(|p| RunRequest {
                options: self.options.clone(),
                plan: engine::RunPlan::FullLength,
                method: engine::Method::Auto,
                channels: p.meters.iter().map(|m| m.component).collect(),
                max_samples: self.samples,
            })
            .collect();
        let lanes: Vec<(&Program, &RunRequest)> =
            programs.iter().map(|p| &p.program).zip(&requests).collect();
        let runs = engine::run_lanes(&lanes);
        ks.iter()
            .zip(&programs)
            .zip(&runs)
            .map(|((&k, p), r)| self.one(p, program, seed.wrapping_add(k as u64), r))
            .collect()
    }

    /// Run `r` of `p` (seed `seed`): its mean squares and running mean
    /// squares after the warm-up.
    fn one(
        &self,
        p: &Program,
        program: &Compiled,
        seed: u64,
        r: &engine::Run,
    ) -> Result<OneRun, TurbulenceError> {
        if let Some(why) = invalid(p, r) {
            return Err(TurbulenceError::Run { seed, what: why });
        }
        let k_time = program.time.problem_per_macsec;
        let w = self.warm_steps;
        let t_w = r.trace.times[w];
        let mut finals = Vec::new();
        let mut running = Vec::new();
        for (i, f) in self.per_volt.iter().enumerate() {
            let trace = &r.trace.values[i];
            let at_w = trace[w] * f;
            finals.push((r.meters[i] * f - at_w) / ((r.time - t_w) * k_time));
            running.push(
                r.trace.times[w + 1..]
                    .iter()
                    .zip(&trace[w + 1..])
                    .map(|(t, v)| (v * f - at_w) / ((t - t_w) * k_time))
                    .collect(),
            );
        }
        Ok(OneRun {
            finals,
            running,
            steps: r.stats.steps,
            times: r.trace.times[w + 1..].to_vec(),
        })
    }

    /// The first run's recorder channels over the strip's length (the same
    /// trajectory: a run is a function of its seed).
    fn strip(&self, program: &Compiled, request: &Request) -> Trace {
        let d = request.duration;
        let strip_len = request
            .strip
            .unwrap_or(if self.slowest.is_finite() {
                20.0 / self.slowest
            } else {
                d
            })
            .clamp(self.step, d);
        let mut strip_req = RunRequest::new(program);
        strip_req.options = self.options.clone();
        strip_req.options.max_time = strip_len;
        strip_req.options.record_interval = program.defaults.record_interval;
        engine::run_with(program, &strip_req).trace
    }
}

/// Refuses a run of `d` macsecs in which a meter would outgrow the
/// reference (it integrates the square over the whole run).
fn fits_the_reference(program: &Program, e: &Exact, d: f64) -> Result<(), TurbulenceError> {
    for (m, rate) in program.meters.iter().zip(&e.meter_rate) {
        let end = rate * d;
        if end.abs() > 0.9 * program.reference {
            let fits = 0.9 * program.reference / rate.abs();
            return refused(format!(
                "meter `{}` would read about {} V after {} macsecs, beyond the ±{} V reference (it integrates the square over the whole run): run at most {} macsecs, or lower the pot feeding the meter integrator",
                m.name,
                show(end, Quantity::Volts),
                number(d),
                number(program.reference),
                show(fits, Quantity::Time)
            ));
        }
    }
    Ok(())
}

impl MeterResult {
    /// The statistics of one meter's per-run mean squares.
    fn of(name: String, var: &crate::machine::program::Variable, per_run: Vec<f64>) -> Self {
        let (mean, se) = mean_and_error(&per_run);
        let runs = per_run.len() as f64;
        Self {
            name,
            variable: var.name.clone(),
            unit: var.unit.clone(),
            ci95: se.map(|s| {
                let t = student_t_quantile(0.95, runs - 1.0) * s;
                (mean - t, mean + t)
            }),
            per_run,
            mean,
            standard_error: se,
        }
    }

    /// Why this meter's interval tests nothing, if it does not: its
    /// variable was 0 over every run's averaging, or every run gave the
    /// same mean square (the noise does not reach it) so the interval has
    /// no width.
    pub fn untested(&self) -> Option<Untested> {
        if self.per_run.iter().all(|&v| v == 0.0) {
            Some(Untested::IdenticallyZero)
        } else if self.standard_error == Some(0.0) {
            Some(Untested::NoScatter)
        } else {
            None
        }
    }
}

/// Why a meter's 95 % interval cannot test the exact value.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Untested {
    /// The metered variable was 0 over every run's averaging: every mean
    /// square is 0 and so is the interval.
    IdenticallyZero,
    /// Every run gave the same mean square (the noise does not reach the
    /// meter): the interval has no width.
    NoScatter,
}

impl Running {
    /// The first run's running mean squares and their mean over the runs.
    fn of(results: &[OneRun], meters: usize) -> Self {
        let n_points = results[0].times.len();
        let runs = results.len() as f64;
        Self {
            times: results[0].times.clone(),
            first: results[0].running.clone(),
            mean: (0..meters)
                .map(|i| {
                    (0..n_points)
                        .map(|j| results.iter().map(|r| r.running[i][j]).sum::<f64>() / runs)
                        .collect()
                })
                .collect(),
        }
    }
}

/// Why a run's readings cannot be used, if they cannot.
fn invalid(p: &Program, r: &engine::Run) -> Option<String> {
    if let Stop::Diverged { at, component, .. } = r.stop {
        return Some(format!(
            "`{}` diverged at τ = {} macsecs",
            p.components[component].name,
            show(at, Quantity::Time)
        ));
    }
    let o = r.overloads.first()?;
    let c = &p.components[o.component];
    let hint = if p.meters.iter().any(|m| m.component == o.component) {
        "the meter integrates the square over the whole run: shorten the run or lower the pot feeding the meter"
    } else {
        "random turbulence reaches many standard deviations over a long run: lower the scale factors (a pot sheet's `scales` and the noise level)"
    };
    Some(format!(
        "`{}` overloaded at τ = {} macsecs (peak {} V): {hint}",
        c.name,
        show(o.first_at, Quantity::Time),
        show(o.peak, Quantity::Volts)
    ))
}

/// The mean and, for two or more values, the standard error of the mean.
pub fn mean_and_error(values: &[f64]) -> (f64, Option<f64>) {
    let n = values.len() as f64;
    let mean = values.iter().sum::<f64>() / n;
    if values.len() < 2 {
        return (mean, None);
    }
    let var = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0);
    (mean, Some((var / n).sqrt()))
}

/// `P(|T| ≤ t)` for Student's t with `df` (a whole number ≥ 1) degrees of
/// freedom, by the finite series of Abramowitz & Stegun 26.7.3–4.
fn t_two_sided(t: f64, df: u64) -> f64 {
    let theta = (t / (df as f64).sqrt()).atan();
    let (s, c) = theta.sin_cos();
    let c2 = c * c;
    if df % 2 == 1 {
        let mut sum = 0.0;
        if df > 1 {
            let mut term = c;
            sum = c;
            for k in (3..df - 1).step_by(2) {
                term *= c2 * (k - 1) as f64 / k as f64;
                sum += term;
            }
        }
        2.0 / std::f64::consts::PI * (theta + s * sum)
    } else {
        let mut term = 1.0;
        let mut sum = 1.0;
        for k in (2..df - 1).step_by(2) {
            term *= c2 * (k - 1) as f64 / k as f64;
            sum += term;
        }
        s * sum
    }
}

/// The two-sided Student-t critical value: `t` with `P(|T| ≤ t) =
/// confidence` for `df` degrees of freedom (rounded down to a whole number,
/// at least 1), by bisection on the exact distribution.
pub fn student_t_quantile(confidence: f64, df: f64) -> f64 {
    let df = df.max(1.0) as u64;
    let mut hi = 1.0;
    while t_two_sided(hi, df) < confidence && hi < 1e300 {
        hi *= 2.0;
    }
    let mut lo = 0.0;
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if t_two_sided(mid, df) < confidence {
            lo = mid;
        } else {
            hi = mid;
        }
        if hi - lo <= 1e-15 * hi {
            break;
        }
    }
    0.5 * (lo + hi)
}

/// What the exponential-gust board gives for each of its meters: the values
/// a turbulence board's mean squares are compared with.
#[derive(Debug, Clone, PartialEq)]
pub struct GustReference {
    /// Board title.
    pub title: String,
    /// Per meter.
    pub meters: Vec<GustMeter>,
}

/// One meter of the exponential-gust board.
#[derive(Debug, Clone, PartialEq)]
pub struct GustMeter {
    /// Meter label.
    pub name: String,
    /// `∫ y² dt` read from the board's RK4 run (NaN if the run is not valid).
    pub rk4: f64,
    /// `∫ y² dt` by the Lyapunov equation: by Etkin's theorem, the mean
    /// square in turbulence of the exponential spectrum.
    pub lyapunov: f64,
    /// `∫|G|²Φ dω` in the Dryden spectrum of the same variance and scale
    /// ([`Spectrum::dryden_of`]).
    pub dryden: f64,
}

/// The exponential-gust board's integral squares (run and exact) and its
/// frequency-domain mean squares in the Dryden spectrum.
pub fn gust_reference(
    board: &LoadedBoard,
    settings: &Settings,
) -> Result<GustReference, TurbulenceError> {
    let p = compiler::compile(board, settings)?;
    let lin = LinearModel::extract(&p).map_err(|e| TurbulenceError::Request(e.to_string()))?;
    let fm = FrequencyModel::new(&p, &lin).map_err(|e| TurbulenceError::Request(e.to_string()))?;
    let exact = exact_physical(&p, &lin).ok_or_else(|| {
        TurbulenceError::Request(format!(
            "`{}` is unstable: no mean square exists",
            p.setup.title
        ))
    })?;
    let r = engine::run_with(&p, &RunRequest::unrecorded(&p));
    let readings = bookkeeping::readings(&p, &r.meters);
    let exp = fm.exponential_spectrum();
    let dryden = Spectrum::dryden_of(&exp).expect("an exponential spectrum");
    let meters = p
        .meters
        .iter()
        .enumerate()
        .map(|(i, m)| GustMeter {
            name: m.name.clone(),
            rk4: if r.is_valid() {
                readings[i].integral_square.unwrap_or(f64::NAN)
            } else {
                f64::NAN
            },
            // A mean square is never negative: −1e-18 is rounding of 0.
            lyapunov: exact[i].max(0.0),
            dryden: fm.mean_square(i, &dryden),
        })
        .collect();
    Ok(GustReference {
        title: p.setup.title,
        meters,
    })
}

/// The shipped exponential-gust board and sheet that a shipped turbulence
/// board and sheet pair with (same directory): `fig3_turbulence.ron` with
/// `fig3_etkin.ron`; `airplane_turbulence.ron` and `airplane_dryden.ron`
/// with `airplane.ron`; the sheets `cruise_turbulence.ron` and
/// `landing_turbulence.ron` with `cruise.ron` and `landing.ron`.
pub fn paired_gust(board: &Path, sheet: Option<&Path>) -> Option<(PathBuf, Option<PathBuf>)> {
    let swap = |path: &Path, pairs: &[(&str, &str)]| {
        let name = path.file_name()?.to_str()?;
        let (_, to) = pairs.iter().find(|(from, _)| *from == name)?;
        Some(path.with_file_name(to))
    };
    let gust = swap(
        board,
        &[
            ("fig3_turbulence.ron", "fig3_etkin.ron"),
            ("airplane_turbulence.ron", "airplane.ron"),
            ("airplane_dryden.ron", "airplane.ron"),
        ],
    )?;
    let sheet = match sheet {
        None => None,
        Some(s) => Some(swap(
            s,
            &[
                ("cruise_turbulence.ron", "cruise.ron"),
                ("landing_turbulence.ron", "landing.ron"),
            ],
        )?),
    };
    Some((gust, sheet))
}
