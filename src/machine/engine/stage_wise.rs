//! The stage-wise RK4 stepper: the four stages evaluated from the
//! program's sparse rows and nonlinear terms, for any board, each stage
//! one pass down their straight-line form ([`super::tape`]). The step's
//! first stage is evaluated by [`Stepper::begin`], whose quick range check
//! reads the basis it fills, and kept for the step; on a board with
//! piecewise terms `begin` holds the step's pieces instead.
//!
//! **Pieces inside a step.** A piecewise term ([`Op::piecewise`]) has one
//! smooth formula per piece of its input range: a comparator's switch
//! jumps from one input to the other when its control changes sign, a
//! limiter's output has corners at its bounds, a function generator's at
//! its breakpoints. A step across a jump or a corner would mix two formulas
//! in its stages and lose RK4's order. The stepper holds every piecewise
//! term on its piece at the start of the step ([`Op::eval_on`], the piece's
//! formula continued past its edges) and integrates; if a term is on
//! another piece by the end ([`Op::piece`]), it locates the first instant
//! one changes by bisection on the step fraction (to 2⁻⁴⁰ of the step),
//! integrates up to just past it on the old pieces, moves to the new ones,
//! and integrates the rest of the step. Each stretch is smooth, so RK4
//! keeps its order across switchings and corners. An input that crosses
//! an edge and back within one step is not seen. A board with no
//! piecewise term takes plain RK4 steps with nothing held.
//!
//! **Sliding.** When both positions drive the control towards 0 (a relay
//! in a loop that it holds at the switching point, `x' = −A·sign(x)`), the
//! ideal relay chatters infinitely fast and the motion slides along
//! `control = 0` (Filippov). The stepper recognises it when a control
//! changes sign at once — within 2⁻³⁰ of the rest of the step — and the
//! other position brings it straight back by the end of the step: it then
//! integrates the rest of the step in both positions and takes the
//! average of the two ends, weighted by the time fractions that put the
//! control back at 0 (exact when the two positions' derivatives are
//! constant, first order otherwise). Without this, every step of a sliding
//! relay would locate [`MAX_SWITCHES_PER_STEP`] switchings and chatter by
//! about a step's worth of its rate. At most that many switchings are
//! located in one step (beyond that, e.g. two relays chattering against
//! each other, the step is integrated on the pieces it has reached).

use super::Stepper;
use super::folded::Source;
use super::tape::Tape;
use crate::machine::program::{Clock, Op, Program, Term};

/// Steps a run takes on the interpreted tape before it is compiled to
/// native code: about what the compile costs in steps saved (it takes some
/// 30–90 µs per instruction and row term, and saves about 10 ns of each in
/// every step), so a run never spends much more than twice what it would
/// have on either; a short run, or a stepper kept only for a run's partial
/// last step, never pays it.
pub const NATIVE_AFTER: u64 = 8192;

/// The step at which a run looks for native code compiled before for a
/// board of its shape (a run of fewer steps, such as a folded run's
/// partial last step, does not spend the look-up).
pub const NATIVE_LOOKUP: u64 = 16;

/// Switchings located within one step at most.
pub const MAX_SWITCHES_PER_STEP: usize = 8;

/// Bisection steps that locate a switching instant (2⁻⁴⁰ of the step).
const BISECTIONS: usize = 40;

/// A control that changes sign within this fraction of the rest of the
/// step changes "at once" (2⁻³⁰: far above the bisection's resolution, so a
/// switching just located counts).
const AT_ONCE: f64 = 1.0 / (1u64 << 30) as f64;

/// The stage-wise stepper: owns the state while it runs.
pub struct StageWise<'p> {
    program: &'p Program,
    x: Vec<f64>,
    trial: Vec<f64>,
    start: Vec<f64>,
    work: Work,
    /// Basis index of each piecewise term (switch, limiter, function
    /// generator).
    controls: Vec<usize>,
    /// Pieces per basis entry at a trial end.
    now: Vec<u32>,
    /// The step start at which [`Stepper::begin`] has done the step's
    /// first work on the states loaded (the first stage's derivatives, or
    /// the pieces held), if it has.
    begun: Option<f64>,
    /// Steps advanced, up to [`NATIVE_AFTER`].
    steps: u64,
}

impl<'p> StageWise<'p> {
    /// A stepper for this program.
    pub fn new(p: &'p Program) -> Self {
        let n = p.n_states();
        let controls = p
            .nonlinear()
            .filter(|(_, op, _)| op.piecewise())
            .map(|(b, _, _)| b)
            .collect::<Vec<_>>();
        // No piecewise term: the held pieces stay empty, so every stage
        // evaluates its ops directly.
        let pieces = if controls.is_empty() {
            0
        } else {
            p.basis_len()
        };
        Self {
            program: p,
            x: p.ic.clone(),
            trial: vec![0.0; n],
            start: vec![0.0; n],
            work: Work {
                k: [vec![0.0; n], vec![0.0; n], vec![0.0; n], vec![0.0; n]],
                tape: Tape::new(p),
                scratch: vec![0.0; p.scratch_len()],
                held: vec![0; pieces],
            },
            now: vec![0; pieces],
            controls,
            begun: None,
            steps: 0,
        }
    }

    /// Puts every piecewise term back on its rest piece (a relay in its
    /// `in1` position), and every open amplifier's solution back to its
    /// `start` (the basis it starts from emptied), as for a new run.
    pub fn restart(&mut self) {
        self.work.held.iter_mut().for_each(|h| *h = 0);
        self.work.tape.clear();
        self.begun = None;
    }

    /// A step with the instants at which a piecewise term changes piece
    /// located (see the module doc).
    /// `held`: [`Stepper::begin`] has held the pieces at the step start.
    fn switched_step(&mut self, p: &Program, time: f64, h: f64, held: bool) {
        let Self {
            x,
            trial,
            start,
            work,
            controls,
            now,
            ..
        } = self;
        let mut t0 = time;
        let mut remaining = h;
        for switches in 0..=MAX_SWITCHES_PER_STEP {
            if switches > 0 || !held {
                work.hold_pieces_at(p, x, clock_at(t0, time), controls);
            }
            let end = clock_at(t0 + remaining, time);
            work.rk4(p, x, trial, t0, remaining, time);
            if work.same_pieces(p, trial, end, controls, now) || switches == MAX_SWITCHES_PER_STEP {
                std::mem::swap(x, trial);
                break;
            }
            if work.slides(p, (x, trial, start), (t0, remaining, time), controls, now) {
                break;
            }
            // Bisect for the first fraction at which a piece has changed.
            start.copy_from_slice(x);
            let (mut lo, mut hi) = (0.0f64, 1.0f64);
            for _ in 0..BISECTIONS {
                let mid = 0.5 * (lo + hi);
                work.rk4(p, start, trial, t0, mid * remaining, time);
                let at = clock_at(t0 + mid * remaining, time);
                if work.same_pieces(p, trial, at, controls, now) {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            work.rk4(p, start, x, t0, hi * remaining, time);
            t0 += hi * remaining;
            remaining -= hi * remaining;
            if remaining <= 0.0 {
                break;
            }
        }
    }
}

/// The one control whose piece differs between `held` and `now`, if
/// exactly one does.
fn single_change(controls: &[usize], held: &[u32], now: &[u32]) -> Option<usize> {
    let mut changed = controls.iter().filter(|&&b| held[b] != now[b]);
    let first = changed.next().copied();
    if changed.next().is_some() {
        None
    } else {
        first
    }
}

/// The buffers of the RK4 stages and the switch positions they hold.
struct Work {
    k: [Vec<f64>; 4],
    /// The program in straight-line form; its registers hold the stage's
    /// states and the basis.
    tape: Tape,
    scratch: Vec<f64>,
    /// The piece each piecewise term is held on, per basis entry (empty
    /// when the board has none).
    held: Vec<u32>,
}

impl Work {
    /// One RK4 step of `h` from `src` (at `time`) into `dst`, switches as
    /// held, within the machine step that began at `step_start`.
    #[inline]
    fn rk4(
        &mut self,
        p: &Program,
        src: &[f64],
        dst: &mut [f64],
        time: f64,
        h: f64,
        step_start: f64,
    ) {
        for (x, s) in self.tape.states_and_derivatives().0.iter_mut().zip(src) {
            *x = *s;
        }
        self.stage(p, 0, clock_at(time, step_start));
        self.rk4_on(p, src, dst, (time, h, step_start));
    }

    /// Writes `dx/dτ` at the state registers into stage `s`'s buffer.
    #[inline]
    fn stage(&mut self, p: &Program, s: usize, clock: Clock) {
        self.tape.run(p, clock, &self.held, &mut self.scratch);
        let (_, d) = self.tape.states_and_derivatives();
        for (k, d) in self.k[s].iter_mut().zip(d) {
            *k = *d;
        }
    }

    /// The state registers made `src + c · k[s]`.
    #[inline]
    fn towards(&mut self, src: &[f64], c: f64, s: usize) {
        let (x, _) = self.tape.states_and_derivatives();
        for (t, (xi, ki)) in x.iter_mut().zip(src.iter().zip(self.k[s].iter())) {
            *t = xi + c * ki;
        }
    }

    /// The derivatives the tape last wrote kept as stage `s`'s, and the
    /// state registers made `src + c` times them.
    #[inline]
    fn take_towards(&mut self, src: &[f64], c: f64, s: usize) {
        let (x, d) = self.tape.states_and_derivatives();
        for (i, (t, k)) in x.iter_mut().zip(self.k[s].iter_mut()).enumerate() {
            let di = d[i];
            *k = di;
            *t = src[i] + c * di;
        }
    }

    /// [`Work::rk4`] from its first stage's derivatives, already in
    /// `k[0]`; `span` is the step's time, length and the machine step's
    /// start.
    #[inline]
    fn rk4_on(
        &mut self,
        p: &Program,
        src: &[f64],
        dst: &mut [f64],
        (time, h, step_start): (f64, f64, f64),
    ) {
        let [k1, ..] = &self.k;
        let span = (time, h, step_start);
        if self
            .tape
            .native_step(p, &self.held, &mut self.scratch, (src, k1, dst), span)
        {
            return;
        }
        let clock = |t: f64| clock_at(t, step_start);
        self.towards(src, 0.5 * h, 0);
        self.tape
            .run(p, clock(time + 0.5 * h), &self.held, &mut self.scratch);
        self.take_towards(src, 0.5 * h, 1);
        self.tape
            .run(p, clock(time + 0.5 * h), &self.held, &mut self.scratch);
        self.take_towards(src, h, 2);
        self.tape
            .run(p, clock(time + h), &self.held, &mut self.scratch);
        let (_, k4) = self.tape.states_and_derivatives();
        let [k1, k2, k3, _] = &self.k;
        for (i, d) in dst.iter_mut().enumerate() {
            *d = src[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
    }

    /// Moves the held pieces to those of states `x` (the basis is left
    /// filled at `x`); `controls` are the piecewise terms.
    fn hold_pieces_at(&mut self, p: &Program, x: &[f64], clock: Clock, controls: &[usize]) {
        if self.pieces_hold_at(p, x, clock, controls) {
            return;
        }
        let basis = self.tape.basis_mut();
        p.update_pieces(x, clock, basis, &mut self.scratch, &mut self.held);
    }

    /// Whether every piecewise term is on its held piece at states `x`;
    /// `now` gets the pieces there, and the basis is left filled at `x`.
    fn same_pieces(
        &mut self,
        p: &Program,
        x: &[f64],
        clock: Clock,
        controls: &[usize],
        now: &mut [u32],
    ) -> bool {
        now.copy_from_slice(&self.held);
        if self.pieces_hold_at(p, x, clock, controls) {
            return true;
        }
        let basis = self.tape.basis_mut();
        p.update_pieces(x, clock, basis, &mut self.scratch, now);
        controls.iter().all(|&b| now[b] == self.held[b])
    }

    /// The quick way to the pieces at states `x`: one pass of the tape on
    /// the held pieces, and whether every piecewise term stays on its
    /// piece there ([`Program::pieces_hold`]), in which case the basis is
    /// the one [`Program::update_pieces`] would fill and the pieces those
    /// it would leave.
    fn pieces_hold_at(&mut self, p: &Program, x: &[f64], clock: Clock, controls: &[usize]) -> bool {
        if !p.open_loops.is_empty() {
            return false;
        }
        self.tape.states_and_derivatives().0.copy_from_slice(x);
        self.tape.run(p, clock, &self.held, &mut self.scratch);
        p.pieces_hold(controls, self.tape.basis(), &mut self.scratch, &self.held)
    }

    /// Sliding (see the module doc): if one switch alone changed over by the
    /// end of the step from `x` (its end in `trial`, with `now` its pieces
    /// there), at once, and its other position drives its control straight
    /// back, writes Filippov's average into `x` and says so. `span` is the
    /// piece's start, its length and the step's start.
    fn slides(
        &mut self,
        p: &Program,
        (x, trial, other_end): (&mut [f64], &[f64], &mut [f64]),
        (t0, remaining, step_start): (f64, f64, f64),
        controls: &[usize],
        now: &mut [u32],
    ) -> bool {
        let Some(b) = single_change(controls, &self.held, now) else {
            return false;
        };
        let Some(j) = op_of(p, b).and_then(|op| op.switches_on()) else {
            return false;
        };
        let (piece, other) = (self.held[b], now[b]);
        let held_ctl = self.control(p, b, j);
        let soon = AT_ONCE * remaining;
        self.rk4(p, x, other_end, t0, soon, step_start);
        self.same_pieces(p, other_end, clock_at(t0 + soon, step_start), controls, now);
        if now[b] == piece {
            return false;
        }
        self.held[b] = other;
        self.rk4(p, x, other_end, t0, remaining, step_start);
        let end = clock_at(t0 + remaining, step_start);
        self.same_pieces(p, other_end, end, controls, now);
        let back = controls
            .iter()
            .all(|&k| now[k] == if k == b { piece } else { self.held[k] });
        if back {
            // Filippov's average: the time fractions of the two positions
            // that bring the control back to 0.
            let other_ctl = self.control(p, b, j);
            let alpha = other_ctl / (other_ctl - held_ctl);
            for (xi, (a, o)) in x.iter_mut().zip(trial.iter().zip(other_end.iter())) {
                *xi = alpha * a + (1.0 - alpha) * o;
            }
        }
        self.held[b] = piece;
        back
    }

    /// Input `j` of the term at basis entry `b`, on the basis last filled.
    fn control(&self, p: &Program, b: usize, j: usize) -> f64 {
        match p.basis.get(b) {
            Some(Term::Nonlinear { inputs, .. }) => inputs[j].eval(self.tape.basis()),
            _ => 0.0,
        }
    }
}

/// The op of the term at basis entry `b`.
fn op_of(p: &Program, b: usize) -> Option<&dyn Op> {
    match p.basis.get(b) {
        Some(Term::Nonlinear { op, .. }) => Some(&**op),
        _ => None,
    }
}

/// The clock at `t` within the step that started at `step_start`.
fn clock_at(t: f64, step_start: f64) -> Clock {
    Clock {
        time: t,
        step_start,
    }
}

impl Stepper for StageWise<'_> {
    fn load(&mut self, x: &[f64]) {
        self.x.copy_from_slice(x);
        self.begun = None;
    }

    fn store(&self, x: &mut [f64]) {
        x.copy_from_slice(&self.x);
    }

    /// The step's first work on the states (the first stage's derivatives,
    /// or the pieces held at the step start), with the basis there as
    /// [`Stepper::basis`] fills it (in the tape's basis registers, or, in
    /// native code without call backs, in machine registers), then the
    /// overload check on it.
    /// A board with an open amplifier is always looked at closer (its
    /// Newton solve starts from the basis it last solved, so the watch's
    /// basis must be filled at every step, as it ever was).
    fn begin(&mut self, reference: f64, time: f64) -> bool {
        let p = self.program;
        if !p.open_loops.is_empty() {
            return false;
        }
        let clock = clock_at(time, time);
        if self.controls.is_empty() {
            let w = &mut self.work;
            let [k1, ..] = &mut w.k;
            let at = (clock, &w.held[..], &mut w.scratch[..]);
            if let Some(within) = w.tape.native_begin(p, at, (&self.x, k1), reference) {
                self.begun = Some(time);
                return within;
            }
            for (r, x) in w.tape.states_and_derivatives().0.iter_mut().zip(&self.x) {
                *r = *x;
            }
            w.stage(p, 0, clock);
        } else {
            self.work.hold_pieces_at(p, &self.x, clock, &self.controls);
        }
        self.begun = Some(time);
        self.work.tape.within(reference)
    }

    fn basis(&mut self, p: &Program, x: &[f64], time: f64, basis: &mut [f64]) {
        if self.controls.is_empty() {
            p.fill_basis(x, clock_at(time, time), basis, &mut self.work.scratch, &[]);
            return;
        }
        // The pieces reached at `x` (a latched relay's position is memory).
        self.now.copy_from_slice(&self.work.held);
        p.update_pieces(
            x,
            clock_at(time, time),
            basis,
            &mut self.work.scratch,
            &mut self.now,
        );
    }

    fn advance(&mut self, p: &Program, time: f64, h: f64) {
        if self.steps < NATIVE_AFTER {
            // Code compiled for a board of this shape serves from an early
            // step; a run that lasts compiles its own.
            self.steps += 1;
            if self.steps == NATIVE_LOOKUP || self.steps == NATIVE_AFTER {
                let held = !self.work.held.is_empty();
                let compile = self.steps == NATIVE_AFTER;
                self.work.tape.compile_native(held, compile);
            }
        }
        let begun = self.begun.take() == Some(time);
        if self.controls.is_empty() {
            if begun {
                self.work
                    .rk4_on(p, &self.x, &mut self.trial, (time, h, time));
            } else {
                self.work.rk4(p, &self.x, &mut self.trial, time, h, time);
            }
            std::mem::swap(&mut self.x, &mut self.trial);
        } else {
            self.switched_step(p, time, h, begun);
        }
    }

    /// Where the tape has native code for quiet steps (no piecewise term,
    /// no call back: [`Tape::native_quiet`]), the steps run in it with the
    /// states kept in machine registers; otherwise one at a time, up to the
    /// step at which the tape looks for native code or is compiled, and on
    /// in native code from there if it then has some.
    fn quiet(&mut self, p: &Program, h: f64, steps_done: f64, quiet: u64) -> u64 {
        let mut done = 0;
        while done < quiet {
            let (x, span) = (&mut self.x, (h, p.reference));
            if let Some(more) = self.work.tape.native_quiet(x, span, quiet - done) {
                // The step that failed its check is begun again by itself.
                self.begun = None;
                return done + more;
            }
            let next = match self.steps {
                s if s < NATIVE_LOOKUP => NATIVE_LOOKUP,
                s if s < NATIVE_AFTER => NATIVE_AFTER,
                _ => u64::MAX,
            };
            let stretch = (quiet - done).min(next - self.steps);
            let from = steps_done + done as f64;
            let taken = super::step_by_step(self, p, h, from, stretch);
            done += taken;
            if taken < stretch {
                break;
            }
        }
        done
    }

    fn sources(&self, _p: &Program, _channels: &[usize]) -> Option<Vec<Source>> {
        None
    }

    fn value(&self, _source: Source) -> f64 {
        f64::NAN
    }
}
