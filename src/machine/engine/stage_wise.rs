//! The stage-wise RK4 stepper: the four stages evaluated from the
//! program's sparse rows and nonlinear terms, for any board.
//!
//! **Switching inside a step.** A term that switches on the sign of an
//! input (a comparator's switch or relay) makes the derivative jump. The
//! stepper freezes every switch in its position at the start of the step
//! and integrates; if a control input has changed sign by the end, it
//! locates the switching instant by bisection on the step fraction (to
//! 2⁻⁴⁰ of the step), integrates up to just past it with the old positions,
//! switches, and integrates the rest of the step with the new ones. Each
//! piece is smooth, so RK4 keeps its order across the switch. A control
//! that crosses 0 and back within one step is not seen.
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
//! located in one step (two relays chattering against each other beyond
//! that are integrated with their positions frozen).

use super::Stepper;
use super::folded::Source;
use crate::machine::program::{Clock, Program, Term};

/// Switchings located within one step at most.
pub const MAX_SWITCHES_PER_STEP: usize = 8;

/// Bisection steps that locate a switching instant (2⁻⁴⁰ of the step).
const BISECTIONS: usize = 40;

/// A control that changes sign within this fraction of the rest of the
/// step changes "at once" (2⁻³⁰: far above the bisection's resolution, so a
/// switching just located counts).
const AT_ONCE: f64 = 1.0 / (1u64 << 30) as f64;

/// The stage-wise stepper: owns the state while it runs.
pub struct StageWise {
    x: Vec<f64>,
    trial: Vec<f64>,
    start: Vec<f64>,
    work: Work,
    /// `(basis index, op input)` of each switching term's control.
    controls: Vec<(usize, usize)>,
    /// Control signs at the start of a piece, and at a trial end.
    signs: Vec<f64>,
    now: Vec<f64>,
}

impl StageWise {
    /// A stepper for this program.
    pub fn new(p: &Program) -> Self {
        let n = p.n_states();
        let controls = p
            .nonlinear()
            .filter_map(|(b, op, _)| op.switches_on().map(|j| (b, j)))
            .collect::<Vec<_>>();
        Self {
            x: p.ic.clone(),
            trial: vec![0.0; n],
            start: vec![0.0; n],
            work: Work {
                k: [vec![0.0; n], vec![0.0; n], vec![0.0; n], vec![0.0; n]],
                tmp: vec![0.0; n],
                basis: vec![0.0; p.basis_len()],
                scratch: vec![0.0; p.max_op_inputs()],
                frozen: vec![f64::NAN; p.basis_len()],
            },
            signs: vec![0.0; controls.len()],
            now: vec![0.0; controls.len()],
            controls,
        }
    }

    /// A step with switching instants located (see the module doc).
    fn switched_step(&mut self, p: &Program, time: f64, h: f64) {
        let Self {
            x,
            trial,
            start,
            work,
            controls,
            signs,
            now,
        } = self;
        let mut t0 = time;
        let mut remaining = h;
        for switches in 0..=MAX_SWITCHES_PER_STEP {
            work.signs(p, x, clock_at(t0, time), controls, signs);
            for (&(b, _), s) in controls.iter().zip(signs.iter()) {
                work.frozen[b] = *s;
            }
            let end = clock_at(t0 + remaining, time);
            work.rk4(p, x, trial, t0, remaining, time);
            work.signs(p, trial, end, controls, now);
            if now == signs || switches == MAX_SWITCHES_PER_STEP {
                std::mem::swap(x, trial);
                break;
            }
            if let Some(c) = single_change(signs, now) {
                // Sliding: the control crosses at once, and the other
                // position drives it straight back.
                let held = work.control(p, controls[c]);
                let soon = AT_ONCE * remaining;
                work.rk4(p, x, start, t0, soon, time);
                work.signs(p, start, clock_at(t0 + soon, time), controls, now);
                if now[c] != signs[c] {
                    let (b, _) = controls[c];
                    work.frozen[b] = -signs[c];
                    work.rk4(p, x, start, t0, remaining, time);
                    work.signs(p, start, end, controls, now);
                    if now == signs {
                        // Filippov's average: the time fractions of the two
                        // positions that bring the control back to 0.
                        let other = work.control(p, controls[c]);
                        let alpha = other / (other - held);
                        for (xi, (a, b)) in x.iter_mut().zip(trial.iter().zip(start.iter())) {
                            *xi = alpha * a + (1.0 - alpha) * b;
                        }
                        break;
                    }
                    work.frozen[b] = signs[c];
                }
            }
            // Bisect for the first fraction at which a control has changed sign.
            start.copy_from_slice(x);
            let (mut lo, mut hi) = (0.0f64, 1.0f64);
            for _ in 0..BISECTIONS {
                let mid = 0.5 * (lo + hi);
                work.rk4(p, start, trial, t0, mid * remaining, time);
                work.signs(
                    p,
                    trial,
                    clock_at(t0 + mid * remaining, time),
                    controls,
                    now,
                );
                if now == signs {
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
        work.frozen.iter_mut().for_each(|f| *f = f64::NAN);
    }
}

/// The index of the one control whose sign differs, if exactly one does.
fn single_change(signs: &[f64], now: &[f64]) -> Option<usize> {
    let mut changed = signs
        .iter()
        .zip(now)
        .enumerate()
        .filter(|(_, (a, b))| a != b);
    let first = changed.next().map(|(c, _)| c);
    if changed.next().is_some() {
        None
    } else {
        first
    }
}

/// The buffers of the RK4 stages and the switch positions they hold.
struct Work {
    k: [Vec<f64>; 4],
    tmp: Vec<f64>,
    basis: Vec<f64>,
    scratch: Vec<f64>,
    /// Frozen control sign per basis entry (NaN: not frozen).
    frozen: Vec<f64>,
}

impl Work {
    /// One RK4 step of `h` from `src` (at `time`) into `dst`, switches as
    /// frozen, within the machine step that began at `step_start`.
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
        let [k1, k2, k3, k4] = &mut self.k;
        let clock = |t: f64| clock_at(t, step_start);
        let (basis, scratch, frozen) = (&mut self.basis, &mut self.scratch, &self.frozen);
        derivative(p, src, clock(time), basis, scratch, frozen, k1);
        for (t, (xi, ki)) in self.tmp.iter_mut().zip(src.iter().zip(k1.iter())) {
            *t = xi + 0.5 * h * ki;
        }
        derivative(
            p,
            &self.tmp,
            clock(time + 0.5 * h),
            basis,
            scratch,
            frozen,
            k2,
        );
        for (t, (xi, ki)) in self.tmp.iter_mut().zip(src.iter().zip(k2.iter())) {
            *t = xi + 0.5 * h * ki;
        }
        derivative(
            p,
            &self.tmp,
            clock(time + 0.5 * h),
            basis,
            scratch,
            frozen,
            k3,
        );
        for (t, (xi, ki)) in self.tmp.iter_mut().zip(src.iter().zip(k3.iter())) {
            *t = xi + h * ki;
        }
        derivative(p, &self.tmp, clock(time + h), basis, scratch, frozen, k4);
        for (i, d) in dst.iter_mut().enumerate() {
            *d = src[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
    }

    /// The sign (±1) of every control input at states `x`, unfrozen; the
    /// basis is left filled at `x`.
    fn signs(
        &mut self,
        p: &Program,
        x: &[f64],
        clock: Clock,
        controls: &[(usize, usize)],
        out: &mut [f64],
    ) {
        p.fill_basis(x, clock, &mut self.basis, &mut self.scratch, &[]);
        for (o, &control) in out.iter_mut().zip(controls) {
            *o = if self.control(p, control) >= 0.0 {
                1.0
            } else {
                -1.0
            };
        }
    }

    /// A control input's voltage on the basis last filled by
    /// [`Work::signs`].
    fn control(&self, p: &Program, (b, j): (usize, usize)) -> f64 {
        match p.basis.get(b) {
            Some(Term::Nonlinear { inputs, .. }) => inputs[j].eval(&self.basis),
            _ => 0.0,
        }
    }
}

/// The clock at `t` within the step that started at `step_start`.
fn clock_at(t: f64, step_start: f64) -> Clock {
    Clock {
        time: t,
        step_start,
    }
}

/// Fills `basis` from states `x` and writes `dx/dτ`.
#[inline]
fn derivative(
    p: &Program,
    x: &[f64],
    clock: Clock,
    basis: &mut [f64],
    scratch: &mut [f64],
    frozen: &[f64],
    out: &mut [f64],
) {
    p.fill_basis(x, clock, basis, scratch, frozen);
    for (o, row) in out.iter_mut().zip(&p.derivatives) {
        *o = row.eval(basis);
    }
}

impl Stepper for StageWise {
    fn load(&mut self, x: &[f64]) {
        self.x.copy_from_slice(x);
    }

    fn store(&self, x: &mut [f64]) {
        x.copy_from_slice(&self.x);
    }

    fn begin(&mut self, _reference: f64, _time: f64) -> bool {
        false
    }

    fn basis(&mut self, p: &Program, x: &[f64], time: f64, basis: &mut [f64]) {
        p.fill_basis(x, clock_at(time, time), basis, &mut self.work.scratch, &[]);
    }

    fn advance(&mut self, p: &Program, time: f64, h: f64) {
        if self.controls.is_empty() {
            self.work.rk4(p, &self.x, &mut self.trial, time, h, time);
            std::mem::swap(&mut self.x, &mut self.trial);
        } else {
            self.switched_step(p, time, h);
        }
    }

    fn sources(&self, _p: &Program, _channels: &[usize]) -> Option<Vec<Source>> {
        None
    }

    fn value(&self, _source: Source) -> f64 {
        f64::NAN
    }
}
