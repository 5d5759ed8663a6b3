//! The engine: runs a compiled [`Program`] through the machine's modes
//! IC → OP → HOLD with fixed-step classical RK4, until every integral-square
//! meter settles, the run reaches its end, the board diverges, or a
//! caller's stop rule holds it.
//!
//! **Problem, state, method** (as diffsol splits a solver): the problem is
//! the [`Program`] and the [`RunRequest`] (with its [`RunPlan`]); the state
//! is the [`Machine`]'s mode, time, steps and states; the method is a
//! [`Stepper`]. [`Machine::step`] takes one step, [`Machine::operate_steps`]
//! a number of them, [`Machine::operate`] runs to the end and
//! [`Machine::operate_until`] until a caller's [`StopRule`] holds the
//! machine; each returns a [`Progress`]: still running, held, or stopped
//! and why. A machine paused ([`Machine::hold`]) or held and operated
//! again ends bit for bit as one uninterrupted run.
//!
//! **Observers of accepted steps** ([`observers`]): the overload watch, the
//! recorder, the settle rule and the caller's rule. The run loop is
//! written once over them and over the stepper: each observer keeps a
//! countdown to the next step boundary it must see, and the loop takes the
//! quiet steps in between with nothing but the step and the stepper's
//! quick range check; the inner loop allocates nothing, divides nothing
//! and looks nothing up by name.
//!
//! **Settle rule.** At the end of every window of `settle_window` macsecs the
//! meter voltages are compared with their values one window earlier; the run
//! has settled when, for every meter, `|Δm| ≤ settle_tolerance · |m|`
//! (plus 1e-12 of the reference, so a meter that reads exactly 0 settles).
//!
//! **Overload.** After every step each amplifier output is compared with
//! ± reference; the first overload of each amplifier (when, value) and its
//! peak are kept. A voltage beyond the divergence limit, or not finite, ends
//! the run as diverged: no NaN reaches a reading.
//!
//! **Two steppers, one method** ([`Stepper`]): [`stage_wise`] evaluates the
//! four RK4 stages from the program's rows and terms, for any board, each
//! stage one pass down their straight-line form ([`tape`]), which a run
//! that lasts compiles to native code ([`native`], the same numbers);
//! [`folded`] applies the same step as one precomputed matrix product where
//! that is exact (linear dynamics, product terms feeding only meters).
//! [`kernel`] holds the matrix products (one run's, and four runs' laid
//! out by lane); it and [`native`] hold every `unsafe` of the crate. [`lanes`] steps many
//! independent folded runs together ([`run_lanes`]), each bit for bit as
//! alone.
//!
//! **Recorder.** A run request names its channels and a sample interval;
//! the recorder keeps at most [`RunRequest::max_samples`] samples, halving
//! its rate (dropping every other sample) when full, so a long run records
//! fewer points rather than more memory; it goes on looking at the
//! request's rate, and every sample keeps each channel's exact least and
//! greatest value over its interval ([`Extremes`]), so no peak is lost.

pub mod folded;
// The AVX2 build of the hot loop: one of the two homes of `unsafe`.
#[allow(unsafe_code)]
pub mod kernel;
pub mod lanes;
mod machine;
// The tape compiled to native code: the other home of `unsafe`.
#[allow(unsafe_code)]
pub mod native;
pub mod observers;
pub mod stage_wise;
pub mod tape;

pub use folded::Folded;
pub use lanes::run_lanes;
pub use machine::{Machine, Progress};
pub use observers::{Moment, StopRule};
pub use stage_wise::StageWise;

use folded::Source;

use crate::machine::program::Program;
pub use crate::machine::program::RunOptions;

/// Machine mode.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mode {
    /// Integrators held at their initial conditions.
    Ic,
    /// Computing.
    Op,
    /// Integrators frozen; meters read.
    Hold,
}

/// Why a run stopped.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Stop {
    /// Every meter settled at this machine time (macsecs).
    Settled {
        /// Machine time of settling.
        at: f64,
    },
    /// The run reached the end it was given before the meters settled:
    /// the longest run, the plan's read time, or the step boundary at
    /// which a caller's [`StopRule`] held it ([`run_until`]).
    TimeLimit {
        /// Machine time at the end.
        at: f64,
    },
    /// An amplifier's output left the divergence limit (or was not finite).
    Diverged {
        /// Machine time of divergence.
        at: f64,
        /// Component index.
        component: usize,
        /// Its value, volts; ± the divergence limit if it overflowed
        /// within one step (0 V if it became NaN).
        value: f64,
    },
}

/// The overload record of one amplifier.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Overload {
    /// Component index.
    pub component: usize,
    /// Machine time of the first overload, macsecs.
    pub first_at: f64,
    /// Largest |output| seen, volts (signed value at the peak).
    pub peak: f64,
    /// Machine time of the peak.
    pub peak_at: f64,
}

/// Counters of work done.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Stats {
    /// RK4 steps taken.
    pub steps: u64,
    /// Derivative evaluations (4 per step; folded steps count their 4 stages).
    pub evaluations: u64,
}

/// Strip-chart recording of the recorder channels.
#[derive(Debug, Clone, Default)]
pub struct Trace {
    /// Component index of each channel.
    pub channels: Vec<usize>,
    /// Sample times, macsecs.
    pub times: Vec<f64>,
    /// `values[c][k]`: channel `c` at `times[k]`, volts.
    pub values: Vec<Vec<f64>>,
    /// `extremes[c][k]`: the least and greatest value of channel `c` over
    /// every look of the recorder (at the request's record interval) from
    /// `times[k]` up to the next sample, so a thinned trace keeps every
    /// peak the unthinned one had. Empty until the recorder first thins
    /// the trace (until then each sample is its own extremes: see
    /// [`Trace::range`]).
    pub extremes: Vec<Vec<Extremes>>,
}

/// The least and greatest value of a channel over one sample's interval,
/// with the machine times (macsecs) at which they were seen.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Extremes {
    /// Least value, volts.
    pub low: f64,
    /// When it was seen, macsecs.
    pub low_at: f64,
    /// Greatest value, volts.
    pub high: f64,
    /// When it was seen, macsecs.
    pub high_at: f64,
}

impl Extremes {
    /// One value `v` seen at `time`.
    pub fn at(v: f64, time: f64) -> Self {
        Extremes {
            low: v,
            low_at: time,
            high: v,
            high_at: time,
        }
    }

    /// Both intervals' extremes (the earlier one's on a tie).
    pub fn merge(self, later: Extremes) -> Self {
        let mut e = self;
        e.fold(later.low, later.low_at);
        e.fold(later.high, later.high_at);
        e
    }

    /// Takes in value `v` seen at `time`.
    #[inline]
    fn fold(&mut self, v: f64, time: f64) {
        if v < self.low {
            self.low = v;
            self.low_at = time;
        }
        if v > self.high {
            self.high = v;
            self.high_at = time;
        }
    }
}

impl Trace {
    /// The recorder's look at channel `c`: value `v` at `time`, a new
    /// sample if `push` (with its extremes once the trace is `thinned`),
    /// else folded into the last sample's extremes (only a thinned trace
    /// has looks between samples).
    #[inline]
    fn take(&mut self, c: usize, time: f64, v: f64, (push, thinned): (bool, bool)) {
        if push {
            self.values[c].push(v);
            if thinned {
                self.extremes[c].push(Extremes::at(v, time));
            }
        } else if let Some(e) = self.extremes[c].last_mut() {
            e.fold(v, time);
        }
    }

    /// Each sample's extremes, made its own value, for the first thinning.
    fn start_extremes(&mut self) {
        for (e, values) in self.extremes.iter_mut().zip(&self.values) {
            *e = values
                .iter()
                .zip(&self.times)
                .map(|(&v, &t)| Extremes::at(v, t))
                .collect();
        }
    }

    /// After a look at every channel: its time, if it was a sample.
    #[inline]
    fn end_look(&mut self, time: f64, push: bool) {
        if push {
            self.times.push(time);
        }
    }

    /// The trace of `channels` alone (those it holds, in that order).
    pub fn only(&self, channels: &[usize]) -> Trace {
        let held: Vec<usize> = channels
            .iter()
            .filter_map(|c| self.channels.iter().position(|k| k == c))
            .collect();
        Trace {
            channels: held.iter().map(|&k| self.channels[k]).collect(),
            times: self.times.clone(),
            values: held.iter().map(|&k| self.values[k].clone()).collect(),
            extremes: held.iter().map(|&k| self.extremes[k].clone()).collect(),
        }
    }

    /// Channel `c`'s extremes over the whole trace (`None` if it has no
    /// sample).
    pub fn range(&self, c: usize) -> Option<Extremes> {
        let extremes = self.extremes.get(c)?;
        if extremes.is_empty() {
            let samples = self.values.get(c)?.iter().zip(&self.times);
            return samples
                .map(|(&v, &t)| Extremes::at(v, t))
                .reduce(Extremes::merge);
        }
        extremes.iter().copied().reduce(Extremes::merge)
    }

    /// Channel `c`'s peak: the value of largest magnitude over every look
    /// and its time, `(volts, macsecs)`.
    pub fn peak(&self, c: usize) -> Option<(f64, f64)> {
        let e = self.range(c)?;
        Some(if e.high.abs() >= e.low.abs() {
            (e.high, e.high_at)
        } else {
            (e.low, e.low_at)
        })
    }
}

/// The outcome of one run.
#[derive(Debug, Clone)]
pub struct Run {
    /// Why it stopped.
    pub stop: Stop,
    /// The plan it was run to.
    pub plan: RunPlan,
    /// Mode the machine was left in.
    pub mode: Mode,
    /// Machine time at the end, macsecs.
    pub time: f64,
    /// Meter voltages in [`Program::meters`] order, volts (NaN never appears:
    /// a diverged run keeps the last finite values, flagged by `stop`).
    pub meters: Vec<f64>,
    /// Every state at the end, volts.
    pub states: Vec<f64>,
    /// Amplifiers that overloaded, in order of first overload.
    pub overloads: Vec<Overload>,
    /// Recorder trace.
    pub trace: Trace,
    /// Work counters.
    pub stats: Stats,
}

impl Run {
    /// Whether the readings can be trusted: the run ended as its plan
    /// means (settled under [`RunPlan::Settle`], at the end under the
    /// others) with nothing overloaded. The one validity rule: the
    /// study's outcome ([`crate::study::outcome`]) reads it from here.
    pub fn is_valid(&self) -> bool {
        self.overloads.is_empty()
            && match self.stop {
                Stop::Settled { .. } => true,
                Stop::TimeLimit { .. } => self.plan != RunPlan::Settle,
                Stop::Diverged { .. } => false,
            }
    }
}

/// When a run stops and is read: the stop rule a caller asks for, kept
/// apart from the [`RunOptions`] so that no study bends the settle window
/// to switch settling off.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum RunPlan {
    /// Until every meter settles by the settle rule; reaching `max_time`
    /// first means the meters did not settle (a board with meters).
    #[default]
    Settle,
    /// For the whole `max_time`, the settle rule off: a board with no
    /// meters, or one whose meters are driven by a random source and so
    /// grow with the run, or a transient.
    FullLength,
    /// Until this machine time, macsecs, the settle rule off: a drifting
    /// machine (offsets, drift, leak) whose meters never settle, read when
    /// the ideal machine's meters settle, as the operator of 1960 did.
    ReadAt(f64),
}

impl RunPlan {
    /// The plan a board means: [`RunPlan::FullLength`] for a board with no
    /// meters or one driven by a random source (a noise generator), else
    /// [`RunPlan::Settle`]. (A time base's ramp settles.)
    pub fn of(p: &Program) -> Self {
        if p.meters.is_empty() || p.nonlinear().any(|(_, op, _)| op.is_random()) {
            RunPlan::FullLength
        } else {
            RunPlan::Settle
        }
    }

    /// The machine time at which the run ends if nothing stops it first.
    pub fn end(self, options: &RunOptions) -> f64 {
        match self {
            RunPlan::ReadAt(t) => t,
            RunPlan::Settle | RunPlan::FullLength => options.max_time,
        }
    }
}

/// Which stepper to use.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Method {
    /// Folded RK4 where the board allows it, else stage-wise.
    #[default]
    Auto,
    /// Always evaluate the four stages from the rows and terms.
    StageWise,
}

/// What one run asks of the machine, kept apart from the [`Program`] so a
/// study can run one program many ways without copying it.
#[derive(Debug, Clone, PartialEq)]
pub struct RunRequest {
    /// Step, run length, settle rule, record interval, divergence limit
    /// (default: the board's own, [`Program::defaults`]).
    pub options: RunOptions,
    /// When the run stops (default: the board's own, [`RunPlan::of`]).
    pub plan: RunPlan,
    /// The stepper (default: [`Method::Auto`]).
    pub method: Method,
    /// Recorder channels, component indices (default: the board's
    /// `recorder`; empty records nothing).
    pub channels: Vec<usize>,
    /// Most samples the recorder keeps per channel (default 20 000); past
    /// it the recorder halves its rate.
    pub max_samples: usize,
}

impl RunRequest {
    /// The board's own request: its options, recorder and the auto stepper.
    pub fn new(p: &Program) -> Self {
        Self {
            options: p.defaults.clone(),
            plan: RunPlan::of(p),
            method: Method::Auto,
            channels: p.recorder.clone(),
            max_samples: 20_000,
        }
    }

    /// The board's options with nothing recorded (for studies that only
    /// read the meters).
    pub fn unrecorded(p: &Program) -> Self {
        Self {
            channels: Vec::new(),
            ..Self::new(p)
        }
    }
}

/// Runs a program IC → OP → HOLD with the board's own request.
pub fn run(program: &Program) -> Run {
    run_with(program, &RunRequest::new(program))
}

/// Board runs made by this process so far (for reporting how much work a
/// study did).
static RUNS: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);

/// How many board runs this process has made.
pub fn runs_so_far() -> u64 {
    RUNS.load(std::sync::atomic::Ordering::Relaxed)
}

/// Runs a program as requested.
pub fn run_with(program: &Program, request: &RunRequest) -> Run {
    RUNS.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let mut machine = Machine::new(program, request);
    machine.operate();
    machine.finish()
}

/// Runs a program as requested until the run stops or `rule` holds the
/// machine, and hands over the results; a run the rule held ends as
/// [`Stop::TimeLimit`] at that time, valid (unless something overloaded)
/// under any plan but [`RunPlan::Settle`], whose meters have not settled.
pub fn run_until(program: &Program, request: &RunRequest, rule: &mut dyn StopRule) -> Run {
    RUNS.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let mut machine = Machine::new(program, request);
    machine.operate_until(rule);
    machine.finish()
}

/// One RK4 method, two ways of taking its step. The machine hands the state
/// to the stepper ([`Stepper::load`]) and takes it back ([`Stepper::store`]).
pub trait Stepper {
    /// Takes over the states `x`.
    fn load(&mut self, x: &[f64]);
    /// Writes the states back into `x`.
    fn store(&self, x: &mut [f64]);
    /// Prepares the step starting at `time`; returns whether every amplifier
    /// is surely within `±reference` there (false: look closer).
    fn begin(&mut self, reference: f64, time: f64) -> bool;
    /// The basis at the step start (after [`Stepper::begin`]), with `x`
    /// the stored states.
    fn basis(&mut self, p: &Program, x: &[f64], time: f64, basis: &mut [f64]);
    /// Completes the step of `h` begun at `time`.
    fn advance(&mut self, p: &Program, time: f64, h: f64);
    /// Where the stepper holds each recorder channel, if it holds all.
    fn sources(&self, p: &Program, channels: &[usize]) -> Option<Vec<Source>>;
    /// A held channel's value at the step start (after [`Stepper::begin`]).
    fn value(&self, source: Source) -> f64;
    /// Up to `quiet` steps of `h`, the first from `steps_done` steps, each
    /// begun and completed, stopping before a step whose quick check
    /// fails (the caller begins that one again); the steps taken.
    #[inline(always)]
    fn quiet(&mut self, p: &Program, h: f64, steps_done: f64, quiet: u64) -> u64 {
        step_by_step(self, p, h, steps_done, quiet)
    }
}

/// [`Stepper::quiet`] one [`Stepper::begin`] and [`Stepper::advance`] at a
/// time.
#[inline(always)]
pub fn step_by_step<S: Stepper + ?Sized>(
    s: &mut S,
    p: &Program,
    h: f64,
    steps_done: f64,
    quiet: u64,
) -> u64 {
    let reference = p.reference;
    let mut done = 0;
    while done < quiet {
        let t = (steps_done + done as f64) * h;
        if !s.begin(reference, t) {
            break;
        }
        s.advance(p, t, h);
        done += 1;
    }
    done
}
