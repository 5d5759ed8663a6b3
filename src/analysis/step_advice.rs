//! Step advice: how closely fixed-step RK4 follows each mode of a board
//! (the linearised board where a nonlinear element is in the dynamics), the
//! mode it follows worst, and the round step that would follow it to
//! [`ACCURACY`].
//!
//! Over one step a mode `e^{λt}` is multiplied by `e^z` (`z = λh`, `λ` per
//! macsec); RK4 multiplies it by `R(z) = 1 + z + z²/2 + z³/6 + z⁴/24`. The
//! error per step, in amplitude and phase together, is
//! `δ = |ln R(z) − z|` (`≈ |z|⁵/120` for small `z`). It accumulates over
//! the steps the mode lives: the mode's error relative to its starting
//! amplitude after `n` steps is `|e^{nΔ} − 1|·e^{−a n}` (`Δ = ln R(z) − z`,
//! `a = −Re z`), about `n·δ·e^{−a n}`, which is largest, `δ/(e·a)`, at
//! `n = 1/a`; a mode that does not decay within the run's `N` steps
//! reaches `|e^{NΔ} − 1|`. The **error over its life** is the first at
//! `n = 1/a` where the mode decays within the run, else the second.

use nalgebra::Complex;

use crate::analysis::linear::{ModeInfo, Stability};

/// The error over its life (see the module) up to which RK4 is said to
/// follow a mode accurately: 10⁻⁶ of the mode's starting amplitude.
pub const ACCURACY: f64 = 1e-6;

/// The mode a step follows worst, when it follows it worse than
/// [`ACCURACY`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepAdvice {
    /// The mode, per unit of problem time.
    pub mode: ModeInfo,
    /// `|λh|`, `λ` per macsec and `h` the step.
    pub lambda_h: f64,
    /// The mode's error over its life at the step (relative to its
    /// starting amplitude).
    pub error: f64,
    /// A round step (1, 2 or 5 times a power of ten), macsecs, at which
    /// every mode is followed to [`ACCURACY`].
    pub serving: f64,
}

/// `R(z)`, RK4's factor over one step of `y' = λy`, `z = λh`.
fn rk4_factor(z: Complex<f64>) -> Complex<f64> {
    let one = Complex::new(1.0, 0.0);
    one + z * (one + z * (0.5 + z * (1.0 / 6.0 + z / 24.0)))
}

/// The error over its life of a mode `lambda` (per macsec) at `step`
/// macsecs, in a run of at most `steps` steps; infinite where RK4 does not
/// decay a decaying mode or grows one that neither grows nor decays.
pub fn life_error(lambda: Complex<f64>, step: f64, steps: f64) -> f64 {
    let z = lambda * step;
    let r = rk4_factor(z);
    if r.norm() > 1.0 && z.re <= 0.0 || r.norm() >= 1.0 && z.re < 0.0 || r.norm() == 0.0 {
        return f64::INFINITY;
    }
    // ln R(z) − z, with the branch of ln R nearest z's phase (|Im z| < π
    // wherever the step is usable), over the steps of the mode's life; the
    // error of its complex amplitude is |e^{that} − 1|, damped by e^{−1}
    // where the mode has decayed by then.
    let per_step = r.ln() - z;
    let decay = -z.re;
    let (life, left) = if decay > 0.0 && 1.0 / decay < steps {
        (1.0 / decay, (-1.0f64).exp())
    } else {
        (steps, 1.0)
    };
    ((per_step * life).exp() - 1.0).norm() * left
}

/// The largest round step (1, 2 or 5 times a power of ten) at most `limit`.
pub fn round_step(limit: f64) -> f64 {
    let decade = 10f64.powf(limit.log10().floor());
    [5.0, 2.0, 1.0]
        .into_iter()
        .map(|m| m * decade)
        .find(|&s| s <= limit)
        .unwrap_or(decade)
}

/// The worst-followed decaying or marginal mode of the board at `step`
/// macsecs over a run of at most `run` macsecs, if RK4 follows it worse
/// than [`ACCURACY`]. Growing modes are left out: a run of a growing mode
/// means nothing at any step (the stability line says so).
pub fn advise(stability: &Stability, step: f64, run: f64) -> Option<StepAdvice> {
    let per_macsec = stability.model.problem_per_macsec;
    let modes: Vec<ModeInfo> = stability
        .model
        .modes()
        .into_iter()
        .filter(|m| m.lambda.re <= 0.0 && m.omega > 0.0)
        .collect();
    let worst = |h: f64| -> Option<(ModeInfo, f64)> {
        let steps = (run / h).max(1.0);
        modes
            .iter()
            .map(|m| (*m, life_error(m.lambda * per_macsec, h, steps)))
            .max_by(|a, b| a.1.total_cmp(&b.1))
    };
    let (mode, error) = worst(step)?;
    if error <= ACCURACY {
        return None;
    }
    // The error goes as h⁴ (δ as h⁵, the steps of a life as 1/h): a first
    // guess, then halved until every mode is followed.
    let guess = if error.is_finite() {
        step * (ACCURACY / error).powf(0.25)
    } else {
        step / 4.0
    };
    let mut serving = round_step(guess);
    for _ in 0..60 {
        match worst(serving) {
            Some((_, e)) if e > ACCURACY => serving = round_step(serving / 1.5),
            _ => break,
        }
    }
    Some(StepAdvice {
        mode,
        lambda_h: mode.omega * per_macsec * step,
        error,
        serving,
    })
}
