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
//! piece is smooth, so RK4 keeps its order across the switch. At most
//! [`MAX_SWITCHES_PER_STEP`] switchings are located in one step (a chattering
//! relay beyond that is integrated with its positions frozen).

use super::Stepper;
use super::folded::Source;
use crate::program::{Clock, Program, Term};

/// Switchings located within one step at most.
pub const MAX_SWITCHES_PER_STEP: usize = 8;

/// Bisection steps that locate a switching instant (2⁻⁴⁰ of the step).
const BISECTIONS: usize = 40;

/// The stage-wise stepper: owns the state while it runs.
pub struct StageWise {
    x: Vec<f64>,
    k: [Vec<f64>; 4],
    tmp: Vec<f64>,
    trial: Vec<f64>,
    start: Vec<f64>,
    basis: Vec<f64>,
    scratch: Vec<f64>,
    /// `(basis index, op input)` of each switching term's control.
    controls: Vec<(usize, usize)>,
    /// Frozen control sign per basis entry (NaN: not frozen).
    frozen: Vec<f64>,
    /// Control signs at the step start, and at a trial end.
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
            k: [vec![0.0; n], vec![0.0; n], vec![0.0; n], vec![0.0; n]],
            tmp: vec![0.0; n],
            trial: vec![0.0; n],
            start: vec![0.0; n],
            basis: vec![0.0; p.basis_len()],
            scratch: vec![0.0; p.max_op_inputs()],
            frozen: vec![f64::NAN; p.basis_len()],
            signs: vec![0.0; controls.len()],
            now: vec![0.0; controls.len()],
            controls,
        }
    }

    /// A step with switching instants located (see the module doc).
    fn switched_step(&mut self, p: &Program, time: f64, h: f64) {
        let Self {
            x,
            k,
            tmp,
            trial,
            start,
            basis,
            scratch,
            controls,
            frozen,
            signs,
            now,
        } = self;
        let mut t0 = time;
        let mut remaining = h;
        for switches in 0..=MAX_SWITCHES_PER_STEP {
            control_signs(p, x, clock_at(t0, time), basis, scratch, controls, signs);
            for (&(b, _), s) in controls.iter().zip(signs.iter()) {
                frozen[b] = *s;
            }
            let mut stage = Stage {
                p,
                k,
                tmp,
                basis,
                scratch,
                frozen,
                step_start: time,
            };
            stage.rk4(x, trial, t0, remaining);
            control_signs(
                p,
                trial,
                clock_at(t0 + remaining, time),
                basis,
                scratch,
                controls,
                now,
            );
            if now == signs || switches == MAX_SWITCHES_PER_STEP {
                std::mem::swap(x, trial);
                break;
            }
            // Bisect for the first fraction at which a control has changed sign.
            start.copy_from_slice(x);
            let (mut lo, mut hi) = (0.0f64, 1.0f64);
            for _ in 0..BISECTIONS {
                let mid = 0.5 * (lo + hi);
                let mut stage = Stage {
                    p,
                    k,
                    tmp,
                    basis,
                    scratch,
                    frozen,
                    step_start: time,
                };
                stage.rk4(start, trial, t0, mid * remaining);
                control_signs(
                    p,
                    trial,
                    clock_at(t0 + mid * remaining, time),
                    basis,
                    scratch,
                    controls,
                    now,
                );
                if now == signs {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            let mut stage = Stage {
                p,
                k,
                tmp,
                basis,
                scratch,
                frozen,
                step_start: time,
            };
            stage.rk4(start, x, t0, hi * remaining);
            t0 += hi * remaining;
            remaining -= hi * remaining;
            if remaining <= 0.0 {
                break;
            }
        }
        frozen.iter_mut().for_each(|f| *f = f64::NAN);
    }
}

/// The buffers of one RK4 step.
struct Stage<'a> {
    p: &'a Program,
    k: &'a mut [Vec<f64>; 4],
    tmp: &'a mut [f64],
    basis: &'a mut [f64],
    scratch: &'a mut [f64],
    frozen: &'a [f64],
    step_start: f64,
}

impl Stage<'_> {
    /// One RK4 step of `h` from `src` (at `time`) into `dst`, switches as
    /// frozen.
    #[inline]
    fn rk4(&mut self, src: &[f64], dst: &mut [f64], time: f64, h: f64) {
        let [k1, k2, k3, k4] = &mut *self.k;
        let clock = |t: f64| clock_at(t, self.step_start);
        let (p, basis, scratch, frozen) =
            (self.p, &mut *self.basis, &mut *self.scratch, self.frozen);
        derivative(p, src, clock(time), basis, scratch, frozen, k1);
        for (t, (xi, ki)) in self.tmp.iter_mut().zip(src.iter().zip(k1.iter())) {
            *t = xi + 0.5 * h * ki;
        }
        derivative(
            p,
            self.tmp,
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
            self.tmp,
            clock(time + 0.5 * h),
            basis,
            scratch,
            frozen,
            k3,
        );
        for (t, (xi, ki)) in self.tmp.iter_mut().zip(src.iter().zip(k3.iter())) {
            *t = xi + h * ki;
        }
        derivative(p, self.tmp, clock(time + h), basis, scratch, frozen, k4);
        for (i, d) in dst.iter_mut().enumerate() {
            *d = src[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
    }
}

/// The sign (±1) of every control input at states `x`, unfrozen.
fn control_signs(
    p: &Program,
    x: &[f64],
    clock: Clock,
    basis: &mut [f64],
    scratch: &mut [f64],
    controls: &[(usize, usize)],
    out: &mut [f64],
) {
    p.fill_basis(x, clock, basis, scratch, &[]);
    for (o, &(b, j)) in out.iter_mut().zip(controls) {
        if let Some(Term::Nonlinear { inputs, .. }) = p.basis.get(b) {
            *o = if inputs[j].eval(basis) >= 0.0 {
                1.0
            } else {
                -1.0
            };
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
        p.fill_basis(x, clock_at(time, time), basis, &mut self.scratch, &[]);
    }

    fn advance(&mut self, p: &Program, time: f64, h: f64) {
        if self.controls.is_empty() {
            let mut stage = Stage {
                p,
                k: &mut self.k,
                tmp: &mut self.tmp,
                basis: &mut self.basis,
                scratch: &mut self.scratch,
                frozen: &self.frozen,
                step_start: time,
            };
            stage.rk4(&self.x, &mut self.trial, time, h);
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
