//! The exact expectations of a noise-driven linear board, for its
//! turbulence runs to be measured against.
//!
//! The dynamics `ż = A z + B u` (machine time, active states) are driven by
//! the noise generators' held samples `u`: each generator holds a Gaussian
//! sample of variance `σ²` for `Δ` macsecs (a zero-order hold), every
//! generator on the same grid. Between sample instants the augmented state
//! `w = (z, u)` obeys `ẇ = Ā w`, `Ā = [A B; 0 0]`, so over one interval
//! `z_{k+1} = Φ z_k + Γ u_k` with `[Φ Γ]` the top rows of `e^{ĀΔ}`. Its
//! stationary covariance solves the **discrete Lyapunov equation**
//! `P = Φ P Φᵀ + Γ Σ Γᵀ` (by Kronecker products), and inside an interval
//! `E[w(kΔ + s) w(kΔ + s)ᵀ] = e^{Ās} diag(P, Σ) e^{Āᵀs}`. The run's time
//! average converges to the average of that over the interval, taken here by
//! composite five-point Gauss–Legendre quadrature (the integrand is entire;
//! panels are kept short against the fastest mode, so the rule is exact to
//! rounding). That is the **held** value: what the machine's meters measure,
//! up to the RK4 error of the run (its step divides `Δ`, so every step sees
//! one sample and the RK4 error is that of a smooth linear system, about
//! `(hλ)⁴/120` relative) and the clipping of samples beyond ±reference
//! (below 1.2·10⁻⁴ of σ² at the largest allowed rms).
//!
//! The **white** value is the continuous white-noise approximation that
//! Etkin's theorem speaks of: one-sided density `σ²Δ/π` (the held noise's
//! `Φ(0)`), so intensity `q = σ²Δ`, and `A P + P Aᵀ + B (σ²Δ) Bᵀ = 0`.
//! Held and white differ by the holding error: the sample-and-hold
//! spectrum `σ²Δ sinc²(ωΔ/2)/π` falls below white by `(ωΔ)²/12` at low
//! frequency, so a first-order filter of corner `a` loses about `aΔ/3` of
//! its output's variance.
//!
//! The **scatter** is the predicted standard deviation of one run's mean
//! square over a run of length `L`: for a stationary Gaussian process and a
//! meter integrating `zᵀ M z`, the covariance of the integrand at lag `τ`
//! is `2 tr(M R(τ) M R(τ)ᵀ)` with `R(τ) = e^{Aτ} P`, whose integral over
//! all lags is `4 tr(M X)` with `A X + X Aᵀ + P M P = 0`; so the variance of
//! the time average over `L` macsecs is `4 tr(M X)/L` (to first order in
//! the correlation time over `L`), with the white `P`.

use nalgebra::{DMatrix, DVector};

use crate::machine::bookkeeping;
use crate::machine::number::{Quantity, show};
use crate::machine::program::{Program, Term};

/// One noise generator of the board, as the exact analysis needs it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NoiseSource {
    /// Component index.
    pub component: usize,
    /// Basis index of its output term.
    pub term: usize,
    /// Sample standard deviation σ, volts.
    pub rms: f64,
    /// Hold interval Δ, macsecs.
    pub interval: f64,
}

/// The noise generators of a compiled board, in file order.
pub fn noise_sources(p: &Program) -> Vec<NoiseSource> {
    p.noise_generators()
        .into_iter()
        .map(|(component, term, noise)| NoiseSource {
            component,
            term,
            rms: noise.rms,
            interval: noise.interval,
        })
        .collect()
}

/// Why a board has no exact turbulence expectation.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ExactError {
    /// No noise generator drives the board.
    #[error("no noise generator drives the board")]
    NoNoise,
    /// Something other than integrators, linear elements and noise feeds
    /// the dynamics: the state fed, the element's kind and its name.
    #[error(
        "`{0}` is fed through a {1} (`{2}`): the board is not linear in its noise, so it has no exact expectation"
    )]
    Nonlinear(String, &'static str, String),
    /// The reference feeds the dynamics: the mean is not zero.
    #[error("`{0}` is driven by the reference: the exact analysis needs zero-mean dynamics")]
    ConstantInput(String),
    /// A meter integrates more than products of linear voltages.
    #[error("meter `{0}` integrates more than a squarer's output")]
    NotAMeter(String),
    /// The noise generators do not share one sample grid that the step divides.
    #[error("{0}")]
    Grid(String),
    /// A mode does not decay, so no stationary state exists.
    #[error(
        "a mode does not decay (λ = {} per macsec): no stationary mean square exists",
        show(*.0, Quantity::Mode)
    )]
    Unstable(f64),
}

/// The exact expectations of a noise-driven linear board.
#[derive(Debug, Clone, PartialEq)]
pub struct Exact {
    /// Per meter (in [`Program::meters`] order): the stationary mean square
    /// of its variable with the held samples, physical units (the reading's
    /// unit per unit of problem time).
    pub held: Vec<f64>,
    /// Per meter: the same in the continuous white-noise approximation;
    /// `None` where white noise reaches the meter without a filter (infinite
    /// variance).
    pub white: Vec<Option<f64>>,
    /// Per meter: `c` such that one run's mean square over `L` units of
    /// problem time scatters with standard deviation `c/√L`; `None` where
    /// the white value is.
    pub scatter: Vec<Option<f64>>,
    /// Per meter: the expected rate of its reading, volts per macsec (so a
    /// run of `T` macsecs reads about `rate · T`).
    pub meter_rate: Vec<f64>,
    /// Every linear amplifier but the meters: component index and its
    /// stationary rms output, volts (held samples).
    pub amplifier_rms: Vec<(usize, f64)>,
}

/// Exact turbulence expectations of a compiled board whose dynamics are
/// linear and driven only by its noise generators.
pub fn exact(p: &Program) -> Result<Exact, ExactError> {
    let model = NoiseModel::of(p)?;
    let aug = model.held_second_moment();
    let white_p = model.white_covariance();
    let per_volt: Vec<f64> = bookkeeping::readings(p, &vec![1.0; p.meters.len()])
        .iter()
        .map(|r| r.integral_square.unwrap_or(f64::NAN))
        .collect();
    let k = p.time.problem_per_macsec;
    let mut held = Vec::new();
    let mut white = Vec::new();
    let mut scatter = Vec::new();
    let mut meter_rate = Vec::new();
    for (i, meter) in p.meters.iter().enumerate() {
        // M over the augmented coordinates (states, noise, 1).
        let mut m = DMatrix::zeros(model.dim(), model.dim());
        for &(b, w) in &p.derivatives[meter.state].0 {
            let Some(Term::Nonlinear { op, inputs, .. }) = p.basis.get(b) else {
                return Err(ExactError::NotAMeter(meter.name.clone()));
            };
            let Some(prod) = op.product() else {
                return Err(ExactError::NotAMeter(meter.name.clone()));
            };
            let la = model
                .row(&inputs[prod.a])
                .ok_or_else(|| ExactError::NotAMeter(meter.name.clone()))?;
            let lb = model
                .row(&inputs[prod.b])
                .ok_or_else(|| ExactError::NotAMeter(meter.name.clone()))?;
            m += (&la * lb.transpose() + &lb * la.transpose()) * (0.5 * w * prod.scale);
        }
        let rate = (&m * &aug).trace();
        meter_rate.push(rate);
        held.push(rate * per_volt[i] / k);
        // White noise: only the states' block may be weighted.
        let ns = model.a.nrows();
        let reaches_noise = (ns..model.dim()).any(|r| (0..model.dim()).any(|c| m[(r, c)] != 0.0));
        if reaches_noise {
            white.push(None);
            scatter.push(None);
            continue;
        }
        let ms = m.view((0, 0), (ns, ns)).into_owned();
        white.push(Some((&ms * &white_p).trace() * per_volt[i] / k));
        let x = lyapunov(&model.a, &(&white_p * &ms * &white_p));
        // Var(rate over L macsecs) = 4 tr(M X)/L; L macsecs = L k problem time.
        let var_l = 4.0 * (&ms * x).trace();
        scatter.push(Some((var_l * k).max(0.0).sqrt() * per_volt[i].abs() / k));
    }
    let amplifier_rms = p
        .components
        .iter()
        .enumerate()
        .filter(|(_, c)| c.amplifier)
        .filter_map(|(i, c)| {
            // Meters (passive states) and nonlinear units have no row here.
            let r = model.row(&c.output)?;
            Some((i, (r.transpose() * &aug * &r)[(0, 0)].max(0.0).sqrt()))
        })
        .collect();
    Ok(Exact {
        held,
        white,
        scatter,
        meter_rate,
        amplifier_rms,
    })
}

/// `ż = A z + B u` over the active states, with the noise statistics.
struct NoiseModel {
    /// Program state index of each entry of `z`.
    states: Vec<usize>,
    /// Basis index of each noise input.
    inputs: Vec<usize>,
    a: DMatrix<f64>,
    b: DMatrix<f64>,
    /// Sample variance of each input, V².
    variance: DVector<f64>,
    /// The common hold interval, macsecs.
    interval: f64,
    /// Index of the constant 1 in the basis.
    constant: usize,
    /// The largest |eigenvalue| of `A`, per macsec.
    fastest_rate: f64,
}

impl NoiseModel {
    fn of(p: &Program) -> Result<Self, ExactError> {
        let sources = noise_sources(p);
        let first = sources.first().ok_or(ExactError::NoNoise)?;
        let interval = first.interval;
        if let Some(other) = sources.iter().find(|s| s.interval != interval) {
            return Err(ExactError::Grid(format!(
                "noise generators `{}` and `{}` hold their samples for different intervals: the exact analysis needs one grid",
                p.components[first.component].name, p.components[other.component].name
            )));
        }
        let h = p.defaults.step;
        let per = interval / h;
        if (per - per.round()).abs() > 1e-9 * per.max(1.0) || per.round() < 1.0 {
            return Err(ExactError::Grid(format!(
                "noise interval {interval} macsec is not a whole number of steps of {h} macsec: the held samples jitter, and the exact analysis assumes they do not"
            )));
        }
        let n = p.n_states();
        let passive = p.passive_states();
        let states: Vec<usize> = (0..n).filter(|j| !passive.contains(j)).collect();
        let inputs: Vec<usize> = sources.iter().map(|s| s.term).collect();
        let name = |j: usize| p.components[p.state_owner[j]].name.clone();
        let (m, q) = (states.len(), inputs.len());
        let mut a = DMatrix::zeros(m, m);
        let mut b = DMatrix::zeros(m, q);
        for (r, &j) in states.iter().enumerate() {
            for &(e, c) in &p.derivatives[j].0 {
                if let Some(col) = states.iter().position(|&s| s == e) {
                    a[(r, col)] += c;
                } else if let Some(col) = inputs.iter().position(|&s| s == e) {
                    b[(r, col)] += c;
                } else if e == n {
                    return Err(ExactError::ConstantInput(name(j)));
                } else {
                    let c = p.owner_of(e).map(|c| &p.components[c]);
                    return Err(ExactError::Nonlinear(
                        name(j),
                        c.map_or("nonlinear element", |c| c.kind),
                        c.map_or(String::new(), |c| c.name.clone()),
                    ));
                }
            }
        }
        let eig = if m > 0 {
            crate::analysis::eigen::eigenvalues(&a)
        } else {
            Vec::new()
        };
        if let Some(l) = eig.iter().find(|l| l.re >= 0.0) {
            return Err(ExactError::Unstable(l.re));
        }
        let fastest_rate = eig.iter().map(|l| l.norm()).fold(0.0, f64::max);
        Ok(Self {
            states,
            inputs,
            a,
            b,
            variance: DVector::from_iterator(q, sources.iter().map(|s| s.rms * s.rms)),
            interval,
            constant: n,
            fastest_rate,
        })
    }

    /// Augmented dimension: states, noise inputs, the constant.
    fn dim(&self) -> usize {
        self.states.len() + self.inputs.len() + 1
    }

    /// A row over the basis as a vector over (states, noise, 1); `None` if
    /// it reads anything else (a nonlinear term, a meter).
    fn row(&self, row: &crate::machine::program::Row) -> Option<DVector<f64>> {
        let (m, q) = (self.states.len(), self.inputs.len());
        let mut v = DVector::zeros(self.dim());
        for &(e, c) in &row.0 {
            if let Some(i) = self.states.iter().position(|&s| s == e) {
                v[i] += c;
            } else if let Some(i) = self.inputs.iter().position(|&s| s == e) {
                v[m + i] += c;
            } else if e == self.constant {
                v[m + q] += c;
            } else {
                return None;
            }
        }
        Some(v)
    }

    /// `e^{Ās}`, `Ā = [A B; 0 0]`.
    fn flow(&self, s: f64) -> DMatrix<f64> {
        let (m, q) = (self.states.len(), self.inputs.len());
        let mut abar = DMatrix::zeros(m + q, m + q);
        abar.view_mut((0, 0), (m, m)).copy_from(&self.a);
        abar.view_mut((0, m), (m, q)).copy_from(&self.b);
        (abar * s).exp()
    }

    /// The second moment of (states, noise, 1) averaged over a hold
    /// interval, in the stationary state of the held-noise system.
    fn held_second_moment(&self) -> DMatrix<f64> {
        let (m, q) = (self.states.len(), self.inputs.len());
        let sigma = DMatrix::from_diagonal(&self.variance);
        let e = self.flow(self.interval);
        let phi = e.view((0, 0), (m, m)).into_owned();
        let gamma = e.view((0, m), (m, q)).into_owned();
        let p = discrete_lyapunov(&phi, &(&gamma * &sigma * gamma.transpose()));
        let mut s0 = DMatrix::zeros(m + q, m + q);
        s0.view_mut((0, 0), (m, m)).copy_from(&p);
        s0.view_mut((m, m), (q, q)).copy_from(&sigma);
        // Panels short against the fastest mode: the 5-point rule is then
        // exact to rounding for the entire integrand.
        let panels = ((4.0 * self.interval * self.fastest_rate).ceil() as usize).clamp(1, 1000);
        let width = self.interval / panels as f64;
        let mut avg = DMatrix::zeros(m + q, m + q);
        for k in 0..panels {
            for (x, w) in gauss_legendre_5() {
                let s = width * (k as f64 + 0.5 * (1.0 + x));
                let f = self.flow(s);
                avg += (&f * &s0 * f.transpose()) * (0.5 * w / panels as f64);
            }
        }
        let mut out = DMatrix::zeros(self.dim(), self.dim());
        out.view_mut((0, 0), (m + q, m + q)).copy_from(&avg);
        out[(m + q, m + q)] = 1.0;
        out
    }

    /// The stationary covariance of the states under white noise of
    /// intensity `σ²Δ` per input.
    fn white_covariance(&self) -> DMatrix<f64> {
        let q = DMatrix::from_diagonal(&(&self.variance * self.interval));
        lyapunov(&self.a, &(&self.b * q * self.b.transpose()))
    }
}

/// Nodes and weights of five-point Gauss–Legendre quadrature on [−1, 1].
fn gauss_legendre_5() -> [(f64, f64); 5] {
    let r = (10.0f64 / 7.0).sqrt();
    let (x1, x2) = ((5.0 - 2.0 * r).sqrt() / 3.0, (5.0 + 2.0 * r).sqrt() / 3.0);
    let s70 = 70.0f64.sqrt();
    let (w1, w2) = ((322.0 + 13.0 * s70) / 900.0, (322.0 - 13.0 * s70) / 900.0);
    [
        (-x2, w2),
        (-x1, w1),
        (0.0, 128.0 / 225.0),
        (x1, w1),
        (x2, w2),
    ]
}

/// `X` with `A X + X Aᵀ + Q = 0` (continuous Lyapunov), by Kronecker
/// products; `A` stable.
fn lyapunov(a: &DMatrix<f64>, q: &DMatrix<f64>) -> DMatrix<f64> {
    let n = a.nrows();
    let id = DMatrix::<f64>::identity(n, n);
    let k = id.kronecker(a) + a.kronecker(&id);
    solve_vec(k, q, -1.0)
}

/// `P` with `P = Φ P Φᵀ + Q` (discrete Lyapunov), by Kronecker products;
/// `Φ` inside the unit circle.
fn discrete_lyapunov(phi: &DMatrix<f64>, q: &DMatrix<f64>) -> DMatrix<f64> {
    let n = phi.nrows();
    let k = DMatrix::<f64>::identity(n * n, n * n) - phi.kronecker(phi);
    solve_vec(k, q, 1.0)
}

/// The symmetric matrix `X` with `K vec(X) = sign · vec(Q)`.
fn solve_vec(k: DMatrix<f64>, q: &DMatrix<f64>, sign: f64) -> DMatrix<f64> {
    let n = q.nrows();
    let rhs = DVector::from_column_slice(q.as_slice()) * sign;
    let x = k
        .lu()
        .solve(&rhs)
        .unwrap_or_else(|| DVector::from_element(n * n, f64::NAN));
    let x = DMatrix::from_column_slice(n, n, x.as_slice());
    (&x + x.transpose()) * 0.5
}
