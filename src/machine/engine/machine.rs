//! The machine, as problem, state and method: the [`Problem`] (the program
//! and the request, with the step counts they give), the [`State`] (mode,
//! time, steps, states, the stop) with its observers, and the method (a
//! [`Stepper`]). The run loop is written once, [`State::advance`], over any
//! stepper and the observers; every way of operating the machine (to the
//! end, a number of steps, one step, until a caller's rule holds it) is
//! that loop with a budget of steps and, perhaps, a rule.

use super::folded::{Folded, Unheld};
use super::observers::{Moment, NEVER, OverloadWatch, Recorder, SettleRule, StopRule};
use super::stage_wise::StageWise;
use super::{Method, Mode, Run, RunPlan, RunRequest, Stats, Stepper, Stop};
use crate::machine::program::Program;

/// How a call to operate the machine left it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Progress {
    /// The steps asked for were taken; the machine is in OP at this
    /// machine time (macsecs) and has not stopped.
    Running {
        /// Machine time, macsecs.
        at: f64,
    },
    /// The caller's stop rule held the machine in HOLD at this machine
    /// time; operating again resumes the run where it was held.
    Held {
        /// Machine time, macsecs.
        at: f64,
    },
    /// The run has ended (HOLD); [`Machine::reset`] to run it again.
    Stopped(Stop),
}

/// The problem: the program, the request, and the step counts they give.
struct Problem<'p> {
    program: &'p Program,
    request: RunRequest,
    h: f64,
    /// Where the run ends if nothing stops it first, macsecs.
    end: f64,
    /// Whole steps of `h` to the end.
    full_steps: u64,
    /// The partial step after them (0 if none).
    remainder: f64,
}

impl<'p> Problem<'p> {
    fn new(program: &'p Program, request: &RunRequest) -> Self {
        let options = &request.options;
        let end = request.plan.end(options);
        let h = options.step;
        // The options were checked when the program or request was made;
        // the cap holds whatever the caller passes.
        let full_steps = (((end / h) * (1.0 + 1e-12)).floor() as u64).min(options.max_steps);
        let remainder = if full_steps == options.max_steps {
            0.0
        } else {
            end - full_steps as f64 * h
        };
        Problem {
            program,
            request: request.clone(),
            h,
            end,
            full_steps,
            remainder,
        }
    }

    /// Steps per settle window, or [`NEVER`] when the plan does not settle
    /// (then no window ends inside the run).
    fn window(&self) -> u64 {
        let options = &self.request.options;
        if self.request.plan == RunPlan::Settle && !self.program.meters.is_empty() {
            ((options.settle_window / self.h).round() as u64).max(1)
        } else {
            NEVER
        }
    }

    /// Steps between recorder samples: the request's interval, or (with
    /// no channels) never after the first, so nothing interrupts the quiet
    /// steps.
    fn record_every(&self) -> u64 {
        let r = &self.request;
        if r.channels.is_empty() {
            return NEVER;
        }
        ((r.options.record_interval / r.options.step).round() as u64).max(1)
    }
}

/// The observers of accepted steps.
struct Observers {
    watch: OverloadWatch,
    recorder: Recorder,
    settle: SettleRule,
}

/// How one leg of the run loop ended.
enum Leg {
    /// The budget of steps is spent.
    Spent,
    /// The caller's rule held the machine.
    Held,
    /// An observer stopped the run.
    Stopped(Stop),
    /// The whole steps are done: the end is next.
    End,
}

/// The state of a run: mode, time, steps taken, the machine's states and
/// basis, and why it stopped.
struct State {
    mode: Mode,
    time: f64,
    /// Steps taken (whole steps of `h`).
    step: u64,
    /// The same count as a float, for the times of the quiet steps.
    steps_done: f64,
    x: Vec<f64>,
    basis: Vec<f64>,
    stop: Option<Stop>,
    /// The observers have seen boundary `step` and a rule held the machine
    /// there: the next leg starts with that step.
    pending: bool,
    stats: Stats,
}

impl State {
    fn new(p: &Program) -> Self {
        State {
            mode: Mode::Ic,
            time: 0.0,
            step: 0,
            steps_done: 0.0,
            x: p.ic.clone(),
            basis: vec![0.0; p.basis_len()],
            stop: None,
            pending: false,
            stats: Stats::default(),
        }
    }

    /// The run loop: at most `budget` steps with stepper `s`, shown to the
    /// observers (and `rule`) at the boundaries they are due. Between them
    /// the quiet steps: nothing but the step and the quick range check, in
    /// a tight loop; a step that the quick check cannot clear drops to
    /// [`State::observe`], whose watch looks closer.
    fn advance<S: Stepper>(
        &mut self,
        pb: &Problem,
        obs: &mut Observers,
        s: &mut S,
        mut budget: u64,
        mut rule: Option<&mut dyn StopRule>,
    ) -> Leg {
        let (p, h) = (pb.program, pb.h);
        s.load(&self.x);
        if self.pending && budget > 0 {
            // The boundary was observed before the hold: step on from it.
            self.pending = false;
            self.time = self.steps_done * h;
            s.begin(p.reference, self.time);
            self.step_on(pb, obs, s);
            budget -= 1;
        }
        let mut to_rule = if rule.is_some() { 0 } else { NEVER };
        loop {
            let quiet = (obs.recorder.due.min(obs.settle.due).min(to_rule))
                .min(pb.full_steps - self.step)
                .min(budget);
            let done = s.quiet(p, h, self.steps_done, quiet);
            self.steps_done += done as f64;
            self.step += done;
            self.stats.steps += done;
            obs.recorder.due -= done;
            obs.settle.due -= done;
            to_rule -= done;
            budget -= done;
            if self.step == pb.full_steps || budget == 0 {
                self.time = self.steps_done * h;
                s.store(&mut self.x);
                return if self.step == pb.full_steps {
                    Leg::End
                } else {
                    Leg::Spent
                };
            }
            let look = if to_rule == 0 {
                rule.as_deref_mut()
            } else {
                None
            };
            if let Some(every) = look.as_ref().map(|r| r.every().max(1)) {
                to_rule = every;
            }
            if let Some(leg) = self.observe(pb, obs, s, look) {
                return leg;
            }
            self.step_on(pb, obs, s);
            budget -= 1;
            to_rule -= 1;
        }
    }

    /// Shows the boundary `step` to the observers that are due, and to the
    /// watch if the stepper's quick check cannot clear it. Returns how the
    /// leg ends if one of them stops the run or `rule` holds it.
    #[inline]
    fn observe<'r, S: Stepper>(
        &mut self,
        pb: &Problem,
        obs: &mut Observers,
        s: &mut S,
        rule: Option<&mut (dyn StopRule + 'r)>,
    ) -> Option<Leg> {
        let p = pb.program;
        let record = obs.recorder.due == 0;
        let window_end = obs.settle.due == 0;
        self.time = self.steps_done * pb.h;
        let quick = s.begin(p.reference, self.time);
        let fast_record = record && quick && obs.recorder.held_by_stepper();
        if fast_record {
            obs.recorder.sample_stepper(self.time, s);
        }
        let record_slowly = record && !fast_record;
        if !quick || record_slowly || window_end || rule.is_some() {
            s.store(&mut self.x);
            s.basis(p, &self.x, self.time, &mut self.basis);
        }
        if !quick && let Err(stop) = obs.watch.check(&mut self.x, &self.basis, self.time) {
            // The states were stored above and made finite by the watch.
            return Some(self.stopped(stop));
        }
        if record_slowly {
            obs.recorder.sample_basis(self.time, &self.basis);
        }
        if record {
            obs.recorder.sampled();
        }
        if window_end && obs.settle.settled(p, &self.x) {
            return Some(self.stopped(Stop::Settled { at: self.time }));
        }
        let moment = || Moment::new(p, self.time, self.step, &self.x, &self.basis);
        if rule.is_some_and(|r| r.holds(&moment())) {
            self.pending = true;
            self.mode = Mode::Hold;
            return Some(Leg::Held);
        }
        None
    }

    /// One step from the boundary just observed (after [`Stepper::begin`]).
    #[inline]
    fn step_on<S: Stepper>(&mut self, pb: &Problem, obs: &mut Observers, s: &mut S) {
        s.advance(pb.program, self.time, pb.h);
        self.stats.steps += 1;
        self.steps_done += 1.0;
        self.step += 1;
        obs.recorder.due -= 1;
        obs.settle.due -= 1;
    }

    /// The run stopped: HOLD.
    fn stopped(&mut self, stop: Stop) -> Leg {
        self.stop = Some(stop);
        self.mode = Mode::Hold;
        Leg::Stopped(stop)
    }
}

/// The machine: a program patched in (the problem), its state and mode
/// with the observers, and the stepper (the method).
pub struct Machine<'p> {
    problem: Problem<'p>,
    state: State,
    observers: Observers,
    /// The folded stepper, where the board and method allow it.
    folded: Option<Box<Folded>>,
    /// The stage-wise stepper: the method where there is no folded one,
    /// and the partial step at the end.
    general: StageWise<'p>,
}

impl<'p> Machine<'p> {
    /// A machine in IC mode with the program patched in.
    pub fn new(program: &'p Program, request: &RunRequest) -> Self {
        let problem = Problem::new(program, request);
        let folded = match request.method {
            Method::Auto => Folded::new(program, problem.h).map(Box::new),
            Method::StageWise => None,
        };
        let general = StageWise::new(program);
        let channels = &request.channels;
        let sources = match &folded {
            Some(f) => f.sources(program, channels),
            None => general.sources(program, channels),
        };
        let observers = Observers {
            watch: OverloadWatch::new(program, request.options.divergence_limit),
            recorder: Recorder::new(
                program,
                channels,
                problem.record_every(),
                request.max_samples,
                sources,
            ),
            settle: SettleRule::new(program, problem.window(), request.options.settle_tolerance),
        };
        Self {
            state: State::new(program),
            problem,
            observers,
            folded,
            general,
        }
    }

    /// Current mode.
    pub fn mode(&self) -> Mode {
        self.state.mode
    }

    /// Machine time, macsecs (at the last step boundary the machine
    /// stopped, paused or was held at).
    pub fn time(&self) -> f64 {
        self.state.time
    }

    /// Every state, volts, as of [`Machine::time`].
    pub fn states(&self) -> &[f64] {
        &self.state.x
    }

    /// Why the run stopped, if it has.
    pub fn stop(&self) -> Option<Stop> {
        self.state.stop
    }

    /// IC mode: integrators back to their initial conditions; the stop
    /// reason, overloads, trace and counters are cleared.
    pub fn reset(&mut self) {
        self.state = State::new(self.problem.program);
        self.general.restart();
        self.observers.watch.clear();
        self.observers.recorder.clear();
        self.observers.settle.clear();
    }

    /// OP mode until the meters settle, the run reaches its end or the
    /// board diverges; then HOLD. A machine paused or held resumes where
    /// it was, and ends exactly as one uninterrupted run would.
    pub fn operate(&mut self) -> Progress {
        self.drive(u64::MAX, None)
    }

    /// OP mode for at most `steps` steps (the step that reaches the end
    /// also takes the partial step to it); the machine stays in OP unless
    /// the run stops. [`Machine::hold`] then pauses it.
    pub fn operate_steps(&mut self, steps: u64) -> Progress {
        self.drive(steps, None)
    }

    /// One step: [`Machine::operate_steps`] of 1.
    pub fn step(&mut self) -> Progress {
        self.drive(1, None)
    }

    /// OP mode until the run stops or `rule` holds the machine (then HOLD;
    /// operating again resumes from there).
    pub fn operate_until(&mut self, rule: &mut dyn StopRule) -> Progress {
        self.drive(u64::MAX, Some(rule))
    }

    /// HOLD: integrators frozen.
    pub fn hold(&mut self) {
        self.state.mode = Mode::Hold;
    }

    /// The run loop with the chosen stepper, then the end if it is reached.
    fn drive(&mut self, budget: u64, rule: Option<&mut dyn StopRule>) -> Progress {
        if let Some(stop) = self.state.stop {
            self.state.mode = Mode::Hold;
            return Progress::Stopped(stop);
        }
        self.state.mode = Mode::Op;
        let (pb, obs) = (&self.problem, &mut self.observers);
        // A board without held sources steps without setting their
        // columns: the choice is made here, outside the run loop.
        let leg = match &mut self.folded {
            Some(f) if f.holds_sources() => self.state.advance(pb, obs, &mut **f, budget, rule),
            Some(f) => self.state.advance(pb, obs, &mut Unheld(f), budget, rule),
            None => self.state.advance(pb, obs, &mut self.general, budget, rule),
        };
        let at = self.state.time;
        match leg {
            Leg::Spent => Progress::Running { at },
            Leg::Held => Progress::Held { at },
            Leg::End => Progress::Stopped(self.reach_end()),
            Leg::Stopped(stop) => Progress::Stopped(stop),
        }
    }

    /// After the whole steps: the partial step to the end (stage-wise),
    /// the last look of the watch and the recorder; HOLD.
    fn reach_end(&mut self) -> Stop {
        let (pb, st, obs) = (&self.problem, &mut self.state, &mut self.observers);
        let p = pb.program;
        if pb.remainder > 1e-9 * pb.h {
            self.general.load(&st.x);
            self.general.advance(p, st.time, pb.remainder);
            self.general.store(&mut st.x);
            st.stats.steps += 1;
            st.time = pb.end;
        }
        self.general.basis(p, &st.x, st.time, &mut st.basis);
        let stop = match obs.watch.check(&mut st.x, &st.basis, st.time) {
            Ok(()) => {
                obs.recorder.sample_end(st.time, &st.basis);
                Stop::TimeLimit { at: st.time }
            }
            Err(stop) => stop,
        };
        st.stopped(stop);
        stop
    }

    /// Lanes ([`super::lanes`]): loads the states into the folded stepper
    /// for a stretch of quiet steps and returns how many the run may take
    /// from here before an observer or the end is due (0 once stopped);
    /// `None` on the stage-wise method.
    pub(super) fn start_lane(&mut self) -> Option<u64> {
        let folded = self.folded.as_deref_mut()?;
        let (st, obs, pb) = (&self.state, &self.observers, &self.problem);
        folded.load(&st.x);
        Some(if st.stop.is_some() {
            0
        } else {
            (obs.recorder.due.min(obs.settle.due)).min(pb.full_steps - st.step)
        })
    }

    /// Lanes: the folded stepper (loaded by [`Machine::start_lane`]).
    pub(super) fn folded_mut(&mut self) -> Option<&mut Folded> {
        self.folded.as_deref_mut()
    }

    /// The reference, volts.
    pub(super) fn reference(&self) -> f64 {
        self.problem.program.reference
    }

    /// Lanes: the steps taken, as the float the run loop makes step times
    /// of, and the step, macsecs.
    pub(super) fn clock(&self) -> (f64, f64) {
        (self.state.steps_done, self.problem.h)
    }

    /// Lanes: `done` quiet steps were taken (each after its quick check
    /// cleared it) since [`Machine::start_lane`], and their states written
    /// into the folded stepper; the counters follow and the states are
    /// stored, as [`State::advance`] leaves them.
    pub(super) fn took_quiet(&mut self, done: u64) {
        let (st, obs) = (&mut self.state, &mut self.observers);
        st.steps_done += done as f64;
        st.step += done;
        st.stats.steps += done;
        obs.recorder.due -= done;
        obs.settle.due -= done;
        st.time = st.steps_done * self.problem.h;
        if let Some(f) = self.folded.as_deref() {
            f.store(&mut st.x);
        }
    }

    /// Ends the run and hands over the results.
    pub fn finish(self) -> Run {
        let Machine {
            problem,
            mut state,
            observers,
            ..
        } = self;
        state.stats.evaluations = 4 * state.stats.steps;
        let meters = problem
            .program
            .meters
            .iter()
            .map(|m| state.x[m.state])
            .collect();
        Run {
            stop: state.stop.unwrap_or(Stop::TimeLimit { at: state.time }),
            plan: problem.request.plan,
            mode: state.mode,
            time: state.time,
            meters,
            states: state.x,
            overloads: observers.watch.overloads,
            trace: observers.recorder.trace,
            stats: state.stats,
        }
    }
}
