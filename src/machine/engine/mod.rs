//! The engine: runs a compiled [`Program`] through the machine's modes
//! IC → OP → HOLD with fixed-step classical RK4, until every integral-square
//! meter settles, the longest run is reached, or the board diverges.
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
//! four RK4 stages from the program's rows and terms, for any board;
//! [`folded`] applies the same step as one precomputed matrix product where
//! that is exact (linear dynamics, product terms feeding only meters). The
//! run loop is written once, generic over the stepper; the inner loop
//! allocates nothing and looks nothing up by name. [`kernel`] holds the
//! matrix product and every `unsafe` of the crate.
//!
//! **Recorder.** A run request names its channels and a sample interval;
//! the recorder keeps at most [`RunRequest::max_samples`] samples, halving
//! its rate (dropping every other sample) when full, so a long run records
//! fewer points rather than more memory.

pub mod folded;
// Every `unsafe` of the crate (the AVX2 build of the hot loop).
#[allow(unsafe_code)]
pub mod kernel;
pub mod stage_wise;

pub use folded::Folded;
pub use stage_wise::StageWise;

use folded::Source;

pub use crate::machine::program::RunOptions;
use crate::machine::program::{Program, Row};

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
    /// The longest run was reached before the meters settled.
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
}

/// Rows over the basis, flattened into two arrays.
struct FlatRows {
    /// `(start, end)` into `index`/`coef` of each row.
    spans: Vec<(usize, usize)>,
    index: Vec<usize>,
    coef: Vec<f64>,
}

impl FlatRows {
    fn new<'a>(rows: impl Iterator<Item = &'a Row>) -> Self {
        let mut f = FlatRows {
            spans: Vec::new(),
            index: Vec::new(),
            coef: Vec::new(),
        };
        for row in rows {
            let start = f.index.len();
            for &(b, v) in &row.0 {
                f.index.push(b);
                f.coef.push(v);
            }
            f.spans.push((start, f.index.len()));
        }
        f
    }

    /// Row `i` evaluated on `basis`.
    #[inline]
    fn eval(&self, i: usize, basis: &[f64]) -> f64 {
        let (start, end) = self.spans[i];
        self.index[start..end]
            .iter()
            .zip(&self.coef[start..end])
            .map(|(&b, &k)| k * basis[b])
            .sum()
    }
}

/// What the machine watches for overload, flattened for the inner loop.
struct Watch {
    /// `(component, state)` of each integrator.
    states: Vec<(usize, usize)>,
    /// Component of each row in `rows`: every other amplifier.
    components: Vec<usize>,
    /// Their output rows.
    rows: FlatRows,
}

impl Watch {
    fn new(p: &Program) -> Self {
        let mut states = Vec::new();
        let mut components = Vec::new();
        for (i, c) in p.components.iter().enumerate() {
            match c.state {
                Some(state) => states.push((i, state)),
                None if c.amplifier => components.push(i),
                None => {}
            }
        }
        let rows = FlatRows::new(components.iter().map(|&i| &p.components[i].output));
        Watch {
            states,
            components,
            rows,
        }
    }
}

/// The stepper chosen for a run.
enum Steppers {
    Folded(Box<Folded>),
    StageWise,
}

/// The machine: a program, its state and mode.
pub struct Machine<'p> {
    program: &'p Program,
    request: RunRequest,
    mode: Mode,
    time: f64,
    x: Vec<f64>,
    basis: Vec<f64>,
    general: StageWise,
    chosen: Steppers,
    overloads: Vec<Overload>,
    overload_of: Vec<Option<usize>>,
    watch: Watch,
    channel_rows: FlatRows,
    /// Record every this many steps (doubles when the recorder is full).
    record_every: u64,
    trace: Trace,
    stats: Stats,
    stop: Option<Stop>,
}

impl<'p> Machine<'p> {
    /// A machine in IC mode with the program patched in.
    pub fn new(program: &'p Program, request: &RunRequest) -> Self {
        let h = request.options.step;
        let chosen = match request.method {
            Method::Auto => Folded::new(program, h)
                .map_or(Steppers::StageWise, |f| Steppers::Folded(Box::new(f))),
            Method::StageWise => Steppers::StageWise,
        };
        let channels = request.channels.clone();
        let record_every = record_every(request);
        Self {
            program,
            request: request.clone(),
            mode: Mode::Ic,
            time: 0.0,
            x: program.ic.clone(),
            basis: vec![0.0; program.basis_len()],
            general: StageWise::new(program),
            chosen,
            overloads: Vec::new(),
            overload_of: vec![None; program.components.len()],
            watch: Watch::new(program),
            channel_rows: FlatRows::new(channels.iter().map(|&c| &program.components[c].output)),
            record_every,
            trace: Trace {
                values: vec![Vec::new(); channels.len()],
                times: Vec::new(),
                channels,
            },
            stats: Stats::default(),
            stop: None,
        }
    }

    /// Current mode.
    pub fn mode(&self) -> Mode {
        self.mode
    }

    /// IC mode: integrators back to their initial conditions; the stop
    /// reason, overloads, trace and counters are cleared.
    pub fn reset(&mut self) {
        self.mode = Mode::Ic;
        self.time = 0.0;
        self.x.copy_from_slice(&self.program.ic);
        self.stop = None;
        self.overloads.clear();
        self.overload_of.iter_mut().for_each(|o| *o = None);
        self.trace.times.clear();
        self.trace.values.iter_mut().for_each(Vec::clear);
        self.record_every = record_every(&self.request);
        self.stats = Stats::default();
    }

    /// OP mode until the meters settle, the longest run ends or the board
    /// diverges; then HOLD.
    pub fn operate(&mut self) {
        match std::mem::replace(&mut self.chosen, Steppers::StageWise) {
            Steppers::Folded(mut f) => {
                self.operate_with(&mut *f);
                self.chosen = Steppers::Folded(f);
            }
            Steppers::StageWise => {
                let mut s = StageWise::new(self.program);
                self.operate_with(&mut s);
            }
        }
    }

    /// The run loop, once for either stepper.
    fn operate_with<S: Stepper>(&mut self, s: &mut S) {
        self.mode = Mode::Op;
        let p = self.program;
        let reference = p.reference;
        let options = self.request.options.clone();
        let plan = self.request.plan;
        let max_time = plan.end(&options);
        let h = options.step;
        // The options were checked when the program or request was made;
        // the cap holds whatever the caller passes.
        let full_steps = (((max_time / h) * (1.0 + 1e-12)).floor() as u64).min(options.max_steps);
        let remainder = if full_steps == options.max_steps {
            0.0
        } else {
            max_time - full_steps as f64 * h
        };
        let can_settle = plan == RunPlan::Settle && !p.meters.is_empty();
        // A plan that does not settle never ends a window inside the run.
        let window = if can_settle {
            ((options.settle_window / h).round() as u64).max(1)
        } else {
            u64::MAX / 2
        };
        let mut previous = vec![0.0; p.meters.len()];
        let mut current = vec![0.0; p.meters.len()];
        let mut windows_seen = 0u32;
        // Countdowns instead of `step % k`: no division in the inner loop.
        let mut to_record = 0u64;
        let mut to_window = window;
        let sources = s.sources(p, &self.trace.channels);
        s.load(&self.x);
        let mut steps_done = 0.0;
        let mut step = 0u64;
        while step < full_steps {
            // The quiet steps before the next record or window end: nothing
            // but the step and the quick range check, in a tight loop. A
            // step that the quick check cannot clear drops to the full step
            // below, which looks closer.
            let quiet = to_record.min(to_window).min(full_steps - step);
            let mut done = 0;
            while done < quiet {
                let t = (steps_done + done as f64) * h;
                if !s.begin(reference, t) {
                    break;
                }
                s.advance(p, t, h);
                done += 1;
            }
            steps_done += done as f64;
            step += done;
            to_record -= done;
            to_window -= done;
            self.stats.steps += done;
            if step == full_steps {
                break;
            }
            step += 1;
            let record = to_record == 0;
            to_record = if record {
                self.record_every - 1
            } else {
                to_record - 1
            };
            let window_end = to_window == 0;
            self.time = steps_done * h;
            let quick = s.begin(reference, self.time);
            let fast_record = record && quick && sources.is_some();
            if fast_record {
                // Record straight from the stepper.
                self.trace.times.push(self.time);
                for (values, &src) in self.trace.values.iter_mut().zip(sources.iter().flatten()) {
                    values.push(s.value(src));
                }
            }
            if !quick || (record && !fast_record) || window_end {
                s.store(&mut self.x);
                s.basis(p, &self.x, self.time, &mut self.basis);
            }
            let record_slowly = record && !fast_record;
            if (!quick || record_slowly) && !self.watch(!quick, record_slowly) {
                // The states were stored above (the quick check failed) and
                // made finite by the watch.
                return self.hold();
            }
            if record {
                self.thin_trace();
            }
            if window_end {
                to_window = window;
                for (m, meter) in current.iter_mut().zip(&p.meters) {
                    *m = self.x[meter.state];
                }
                windows_seen += 1;
                if can_settle
                    && windows_seen > 1
                    && settled(&previous, &current, options.settle_tolerance, reference)
                {
                    self.stop = Some(Stop::Settled { at: self.time });
                    return self.hold();
                }
                std::mem::swap(&mut previous, &mut current);
            }
            to_window -= 1;
            s.advance(p, self.time, h);
            self.stats.steps += 1;
            steps_done += 1.0;
        }
        self.time = steps_done * h;
        s.store(&mut self.x);
        if remainder > 1e-9 * h {
            self.general.load(&self.x);
            self.general.advance(p, self.time, remainder);
            self.general.store(&mut self.x);
            self.stats.steps += 1;
            self.time = max_time;
        }
        self.general.basis(p, &self.x, self.time, &mut self.basis);
        if self.watch(true, true) {
            self.stop = Some(Stop::TimeLimit { at: self.time });
        }
        self.hold();
    }

    /// When the recorder is full, keeps every other sample and halves the
    /// rate from here on.
    fn thin_trace(&mut self) {
        if self.trace.times.len() < self.request.max_samples.max(2) {
            return;
        }
        fn halve(v: &mut Vec<f64>) {
            let mut k = 0;
            for i in (0..v.len()).step_by(2) {
                v[k] = v[i];
                k += 1;
            }
            v.truncate(k);
        }
        halve(&mut self.trace.times);
        self.trace.values.iter_mut().for_each(halve);
        // The next sample is due at the old rate and falls on the new grid;
        // the ones after it come at half the rate.
        self.record_every *= 2;
    }

    /// HOLD: integrators frozen.
    pub fn hold(&mut self) {
        self.mode = Mode::Hold;
    }

    /// Checks overloads and divergence on the current basis if asked, and
    /// records a sample if asked. Returns false if the run diverged.
    #[inline]
    fn watch(&mut self, check: bool, record: bool) -> bool {
        if check && !self.check() {
            return false;
        }
        if record {
            self.trace.times.push(self.time);
            for (i, values) in self.trace.values.iter_mut().enumerate() {
                values.push(self.channel_rows.eval(i, &self.basis));
            }
        }
        true
    }

    /// Checks every amplifier on the current basis for overload and
    /// divergence. Returns false if the run diverged.
    fn check(&mut self) -> bool {
        let reference = self.program.reference;
        let mut ok = true;
        for i in 0..self.watch.states.len() {
            let (c, j) = self.watch.states[i];
            let v = self.x[j];
            if !within(v, reference) {
                ok &= self.out_of_range(c, v);
            }
        }
        for i in 0..self.watch.components.len() {
            let c = self.watch.components[i];
            let v = self.watch.rows.eval(i, &self.basis);
            if !within(v, reference) {
                ok &= self.out_of_range(c, v);
            }
        }
        if !ok {
            self.sanitize();
        }
        ok
    }

    /// Records an overload of component `c` at value `v`; returns false (and
    /// sets the stop) if `v` is beyond the divergence limit or not finite.
    #[cold]
    fn out_of_range(&mut self, c: usize, v: f64) -> bool {
        if !v.is_finite() || v.abs() > self.request.options.divergence_limit {
            if self.stop.is_none() {
                // A value that overflowed in one step is reported as the
                // limit it passed, with its sign (0 V for NaN).
                let limit = self.request.options.divergence_limit;
                let value = if v.is_finite() {
                    v
                } else if v.is_nan() {
                    0.0
                } else {
                    limit.copysign(v)
                };
                self.stop = Some(Stop::Diverged {
                    at: self.time,
                    component: c,
                    value,
                });
            }
            return false;
        }
        match self.overload_of[c] {
            None => {
                self.overload_of[c] = Some(self.overloads.len());
                self.overloads.push(Overload {
                    component: c,
                    first_at: self.time,
                    peak: v,
                    peak_at: self.time,
                });
            }
            Some(k) => {
                let o = &mut self.overloads[k];
                if v.abs() > o.peak.abs() {
                    o.peak = v;
                    o.peak_at = self.time;
                }
            }
        }
        true
    }

    /// After divergence: keep states finite so no NaN reaches a reading
    /// (an infinite state is held at ± the divergence limit, a NaN at 0 V).
    fn sanitize(&mut self) {
        let limit = self.request.options.divergence_limit;
        for v in &mut self.x {
            if v.is_nan() {
                *v = 0.0;
            } else if v.is_infinite() {
                *v = limit.copysign(*v);
            }
        }
    }

    /// Ends the run and hands over the results.
    pub fn finish(mut self) -> Run {
        self.stats.evaluations = 4 * self.stats.steps;
        let meters = self
            .program
            .meters
            .iter()
            .map(|m| self.x[m.state])
            .collect();
        Run {
            stop: self.stop.unwrap_or(Stop::TimeLimit { at: self.time }),
            plan: self.request.plan,
            mode: self.mode,
            time: self.time,
            meters,
            states: self.x,
            overloads: self.overloads,
            trace: self.trace,
            stats: self.stats,
        }
    }
}

/// Steps between recorder samples: the request's interval, or (with no
/// channels) never after the first, so nothing interrupts the quiet steps.
fn record_every(request: &RunRequest) -> u64 {
    if request.channels.is_empty() {
        return u64::MAX / 2;
    }
    ((request.options.record_interval / request.options.step).round() as u64).max(1)
}

/// `|v| ≤ reference`; false for NaN, so `!within` catches NaN too.
#[inline]
fn within(v: f64, reference: f64) -> bool {
    v.abs() <= reference
}

fn settled(prev: &[f64], now: &[f64], tol: f64, reference: f64) -> bool {
    prev.iter()
        .zip(now)
        .all(|(a, b)| (b - a).abs() <= tol * b.abs() + 1e-12 * reference)
}
