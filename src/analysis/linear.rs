//! Linear analysis of a compiled board: the state-space model of its linear
//! part, its modes, the exact integral squares the RK4 run converges to
//! (Lyapunov equation), and the frequency-domain method of the RAE paper
//! (transfer functions, `∫|G|²Φ dω`, zero crossings `N0`, step-gust response
//! by Fourier integral and Duhamel's integral).
//!
//! Everything here works from the [`Program`]: the same rows the engine
//! integrates, never the file.

use nalgebra::{Complex, DMatrix, DVector};

use crate::analysis::eigen::{eigenvalues, real_schur};
use crate::analysis::quadrature;
use crate::analysis::spectrum::Spectrum;
use crate::machine::bookkeeping;
use crate::machine::program::{Clock, Link, Program, Row, Term};

/// Why a board has no linear model of the kind asked for.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LinearError {
    /// A nonlinear element feeds the dynamics (not only meters): the state
    /// fed, the element's kind and its name.
    #[error(
        "`{0}` feeds the board's dynamics through a {1} (`{2}`): the board is not linear, so it has no exact linear analysis"
    )]
    Nonlinear(String, &'static str, String),
    /// The reference feeds the dynamics directly: integral squares grow without bound.
    #[error(
        "`{0}` is driven by the reference: a constant input makes every integral square grow without bound"
    )]
    ConstantInput(String),
    /// A meter integrates more than squares.
    #[error("meter `{0}` integrates more than a squarer's output")]
    NotAMeter(String),
    /// No exponential generator drives the board.
    #[error(
        "no input generator found: the frequency-domain method needs one integrator with only its own feedback (the gust generator of Fig. 3) driving the rest"
    )]
    NoGenerator,
    /// The plant does not start from rest.
    #[error(
        "`{}` starts from {} V: the frequency-domain method needs every state but the generator to start from 0",
        .0,
        crate::machine::number::number(*.1)
    )]
    NotAtRest(String, f64),
}

/// The linear part of a board: `ż = A z` over the active states (machine
/// time, per macsec), from `z0`, with each meter reading
/// `Σ wₖ/E_ref ∫ (lₖ·z)² dτ`.
#[derive(Debug, Clone)]
pub struct LinearModel {
    /// Program state index of each entry of `z`.
    pub states: Vec<usize>,
    /// Dynamics, per macsec.
    pub a: DMatrix<f64>,
    /// Initial state, volts.
    pub z0: DVector<f64>,
    /// Per meter (in [`Program::meters`] order): `(weight, l_a, l_b)` of
    /// each product `weight · (l_a·z)(l_b·z)` it integrates (a squarer:
    /// `l_a = l_b`, weight over `E_ref`).
    pub meters: Vec<Vec<MeterTerm>>,
    /// Problem-time units per macsec (to report modes in problem time).
    pub problem_per_macsec: f64,
}

/// One product a meter integrates: `weight · (l_a·z)(l_b·z)`.
pub type MeterTerm = (f64, DVector<f64>, DVector<f64>);

/// Relative distance from the imaginary axis within which a mode counts as
/// marginal (neither growing nor decaying, to rounding).
pub const MARGINAL: f64 = 1e-9;

/// Relative size below which a signal's projection counts as 0 (see
/// [`LinearModel::identically_zero`]): rounding of a sum of products.
pub const ZERO_SIGNAL: f64 = 1e-12;

/// One mode of the board's dynamics.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ModeInfo {
    /// Eigenvalue per unit of problem time.
    pub lambda: Complex<f64>,
    /// Natural frequency `|λ|`, rad per unit problem time.
    pub omega: f64,
    /// Damping ratio `−Re λ / |λ|`.
    pub zeta: f64,
}

impl ModeInfo {
    /// Whether the mode decays (faster than rounding: a mode within
    /// 1e-9 of the imaginary axis, relative to its size, is marginal).
    pub fn is_stable(&self) -> bool {
        self.lambda.re < -MARGINAL * (1.0 + self.omega)
    }

    /// Whether the mode neither grows nor decays, to rounding.
    pub fn is_marginal(&self) -> bool {
        self.lambda.re.abs() <= MARGINAL * (1.0 + self.omega)
    }
}

/// The modes of `ż = a z` (per macsec) in problem time, least stable first.
fn modes_of(a: &DMatrix<f64>, problem_per_macsec: f64) -> Vec<ModeInfo> {
    if a.nrows() == 0 {
        return Vec::new();
    }
    let mut m: Vec<ModeInfo> = eigenvalues(a)
        .iter()
        .filter(|l| l.im >= 0.0)
        .map(|l| {
            let lambda = l / problem_per_macsec;
            let omega = lambda.norm();
            ModeInfo {
                lambda,
                omega,
                zeta: if omega > 0.0 { -lambda.re / omega } else { 1.0 },
            }
        })
        .collect();
    m.sort_by(|a, b| b.lambda.re.total_cmp(&a.lambda.re));
    m
}

/// `a` restricted to the rows and columns `keep`.
fn submatrix(a: &DMatrix<f64>, keep: &[usize]) -> DMatrix<f64> {
    DMatrix::from_fn(keep.len(), keep.len(), |r, c| a[(keep[r], keep[c])])
}

/// RK4's amplification of a mode per step, `|R(z)|` at `z = λh`, with
/// `R(z) = 1 + z + z²/2 + z³/6 + z⁴/24`: the mode decays on the machine
/// while it is below 1.
pub fn rk4_amplification(z: Complex<f64>) -> f64 {
    let one = Complex::new(1.0, 0.0);
    (one + z * (one + z * (0.5 + z * (1.0 / 6.0 + z / 24.0)))).norm()
}

/// How far along the direction of `lambda` (left half-plane) RK4 decays:
/// the `|z|` at which `|R(z)|` first reaches 1 (2.785 on the negative real
/// axis, 2.828 on the imaginary one).
fn rk4_reach(lambda: Complex<f64>) -> f64 {
    let u = lambda / lambda.norm();
    let decays = |r: f64| rk4_amplification(u * r) <= 1.0;
    // The boundary lies between 2.5 and 3 for every direction of the left
    // half-plane; scan from below it, then bisect.
    let mut lo = 0.0;
    let mut hi = 0.01;
    while decays(hi) && hi < 4.0 {
        lo = hi;
        hi += 0.01;
    }
    for _ in 0..50 {
        let mid = 0.5 * (lo + hi);
        if decays(mid) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    lo
}

/// A decaying mode that RK4 at some step makes grow: the mode, `|λh|` per
/// step (machine time) and the longest step that decays every decaying
/// mode.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepTooLong {
    /// The mode RK4 amplifies, per unit problem time.
    pub mode: ModeInfo,
    /// `|λh|`, with `λ` per macsec and `h` the step.
    pub lambda_h: f64,
    /// RK4's reach along that mode's direction (2.785 for a real mode).
    pub reach: f64,
    /// The longest step, macsecs, at which RK4 decays every decaying mode.
    pub longest: f64,
}

impl StepTooLong {
    /// A round step (1, 2 or 5 times a power of ten) at most half of
    /// [`StepTooLong::longest`], which decays every mode with room to spare.
    pub fn step_that_serves(&self) -> f64 {
        let half = 0.5 * self.longest;
        let decade = 10f64.powf(half.log10().floor());
        [5.0, 2.0, 1.0]
            .into_iter()
            .map(|m| m * decade)
            .find(|&s| s <= half)
            .unwrap_or(decade)
    }
}

impl LinearModel {
    /// Extracts the linear model; refuses boards with other nonlinearities
    /// in their dynamics or with constant inputs.
    pub fn extract(p: &Program) -> Result<Self, LinearError> {
        let n = p.n_states();
        let name = |j: usize| p.components[p.state_owner[j]].name.clone();
        let nonlinear = |fed: String, b: usize| {
            let c = p.owner_of(b).map(|c| &p.components[c]);
            LinearError::Nonlinear(
                fed,
                c.map_or("nonlinear element", |c| c.kind),
                c.map_or(String::new(), |c| c.name.clone()),
            )
        };
        let passive = p.passive_states();
        let states: Vec<usize> = (0..n).filter(|j| !passive.contains(j)).collect();
        for &j in &states {
            if let Some(&(b, _)) = p.derivatives[j].0.iter().find(|&&(b, _)| b > n) {
                return Err(nonlinear(name(j), b));
            }
        }
        for &j in &states {
            if p.derivatives[j].coef(n) != 0.0 {
                return Err(LinearError::ConstantInput(name(j)));
            }
        }
        let m = states.len();
        let pos = |b: usize| states.iter().position(|&j| j == b);
        let to_vec = |row: &Row| {
            let mut v = DVector::zeros(m);
            for &(b, c) in &row.0 {
                if let Some(i) = pos(b) {
                    v[i] += c;
                }
            }
            v
        };
        let mut a = DMatrix::zeros(m, m);
        for (r, &j) in states.iter().enumerate() {
            a.set_row(r, &to_vec(&p.derivatives[j]).transpose());
        }
        let z0 = DVector::from_iterator(m, states.iter().map(|&j| p.ic[j]));
        let mut meters = Vec::new();
        for meter in &p.meters {
            let mut terms = Vec::new();
            for &(b, w) in &p.derivatives[meter.state].0 {
                // Each entry must be a product of rows over the states alone.
                let Some(Term::Nonlinear { op, inputs, .. }) = p.basis.get(b) else {
                    return Err(LinearError::NotAMeter(meter.name.clone()));
                };
                let Some(prod) = op.product() else {
                    return Err(LinearError::NotAMeter(meter.name.clone()));
                };
                if let Some(&(e, _)) = inputs.iter().flat_map(|r| &r.0).find(|&&(e, _)| e >= n) {
                    if e == n {
                        return Err(LinearError::ConstantInput(meter.name.clone()));
                    }
                    return Err(nonlinear(meter.name.clone(), e));
                }
                terms.push((
                    w * prod.scale,
                    to_vec(&inputs[prod.a]),
                    to_vec(&inputs[prod.b]),
                ));
            }
            meters.push(terms);
        }
        Ok(Self {
            states,
            a,
            z0,
            meters,
            problem_per_macsec: p.time.problem_per_macsec,
        })
    }

    /// Eigenvalues of `A`, per macsec.
    pub fn eigenvalues(&self) -> Vec<Complex<f64>> {
        if self.a.nrows() == 0 {
            return Vec::new();
        }
        eigenvalues(&self.a)
    }

    /// The modes in problem time, least stable first.
    pub fn modes(&self) -> Vec<ModeInfo> {
        modes_of(&self.a, self.problem_per_macsec)
    }

    /// The least stable mode if any mode fails to decay.
    pub fn unstable_mode(&self) -> Option<ModeInfo> {
        self.modes().into_iter().find(|m| !m.is_stable())
    }

    /// `∫₀^∞ (l·z)² dτ` from the Gramian of the free motion ([`Self::gramian`]);
    /// `None` if `A` is not stable.
    pub fn integral_square(&self, l: &DVector<f64>) -> Option<f64> {
        self.integral_product(l, l)
    }

    /// `∫₀^∞ (l_a·z)(l_b·z) dτ = l_aᵀ X l_b` with `X` the Gramian of the
    /// free motion; `None` if `A` is not stable.
    pub fn integral_product(&self, la: &DVector<f64>, lb: &DVector<f64>) -> Option<f64> {
        let x = self.gramian()?;
        Some((la.transpose() * x * lb)[(0, 0)])
    }

    /// The Gramian `X = ∫₀^∞ z zᵀ dτ` of the free motion from `z0`, solving
    /// `A X + X Aᵀ + z0 z0ᵀ = 0` ([`Lyapunov`]); `None` if a mode fails to
    /// decay ([`Self::unstable_mode`]).
    pub fn gramian(&self) -> Option<DMatrix<f64>> {
        if self.unstable_mode().is_some() {
            return None;
        }
        let q = &self.z0 * self.z0.transpose();
        Lyapunov::new(&self.a).map(|l| l.solve(&q))
    }

    /// Whether `l·z(τ)` is 0 at every instant of the free motion `z(τ) =
    /// e^{Aτ} z0`, to rounding: `l·Aᵏz0 = 0` for every `k` below the number
    /// of states (by Cayley–Hamilton the higher powers are combinations of
    /// these). Each `Aᵏz0` is normalised, and `|l·v|` counts as 0 below
    /// [`ZERO_SIGNAL`] of `|l|·|v|`.
    pub fn identically_zero(&self, l: &DVector<f64>) -> bool {
        let scale = l.norm();
        let mut v = self.z0.clone();
        for _ in 0..self.a.nrows().max(1) {
            let size = v.norm();
            if scale == 0.0 || size == 0.0 {
                return true;
            }
            if l.dot(&v).abs() > ZERO_SIGNAL * scale * size {
                return false;
            }
            v = &self.a * (v / size);
        }
        true
    }

    /// The row `l` over the model's states with `y = l·z` for a row over
    /// the program's basis (a component's output); `None` if `y` is not a
    /// linear function of these states alone (it has a constant, a
    /// nonlinear term, or a state the model leaves out, such as a meter's).
    pub fn row_over_states(&self, row: &Row) -> Option<DVector<f64>> {
        let mut l = DVector::zeros(self.states.len());
        for &(b, c) in &row.0 {
            l[self.states.iter().position(|&j| j == b)?] += c;
        }
        Some(l)
    }

    /// The exact meter voltages the RK4 run converges to; `None` if unstable.
    pub fn exact_meters(&self) -> Option<Vec<f64>> {
        let x = self.gramian()?;
        Some(
            self.meters
                .iter()
                .map(|terms| {
                    terms
                        .iter()
                        .map(|(w, la, lb)| w * (la.transpose() * &x * lb)[(0, 0)])
                        .sum()
                })
                .collect(),
        )
    }
}

/// The continuous Lyapunov equation `A X + X Aᵀ + Q = 0` by the method of
/// Bartels and Stewart: `A = U T Uᵀ` in real Schur form once, then for each
/// `Q` the equation `T Y + Y Tᵀ = −Uᵀ Q U` solved block by block from the
/// bottom right (each block a Sylvester equation of order at most 2 in
/// each direction), and `X = U Y Uᵀ`: O(n³), where the Kronecker-product
/// system of order n² costs O(n⁶).
#[derive(Debug, Clone)]
pub struct Lyapunov {
    u: DMatrix<f64>,
    t: DMatrix<f64>,
    /// The diagonal blocks of `T`: (first index, order 1 or 2).
    blocks: Vec<(usize, usize)>,
}

impl Lyapunov {
    /// The Schur form of `a`; `None` if it cannot be found with bounded
    /// work ([`real_schur`]).
    pub fn new(a: &DMatrix<f64>) -> Option<Self> {
        let (u, t) = real_schur(a)?;
        let n = t.nrows();
        let mut blocks = Vec::new();
        let mut i = 0;
        while i < n {
            let p = if i + 1 < n && t[(i + 1, i)] != 0.0 {
                2
            } else {
                1
            };
            blocks.push((i, p));
            i += p;
        }
        Some(Lyapunov { u, t, blocks })
    }

    /// Whether every eigenvalue of `A` has a negative real part (each
    /// diagonal block of `T`: a 1×1 block negative, a 2×2 block of negative
    /// trace and positive determinant).
    pub fn stable(&self) -> bool {
        self.blocks.iter().all(|&(i, p)| {
            let t = &self.t;
            if p == 1 {
                t[(i, i)] < 0.0
            } else {
                let tr = t[(i, i)] + t[(i + 1, i + 1)];
                let det = t[(i, i)] * t[(i + 1, i + 1)] - t[(i, i + 1)] * t[(i + 1, i)];
                tr < 0.0 && det > 0.0
            }
        })
    }

    /// The `X` with `A X + X Aᵀ + Q = 0` (unique where no two eigenvalues
    /// of `A` sum to 0, as for a stable `A`; entries not finite otherwise).
    pub fn solve(&self, q: &DMatrix<f64>) -> DMatrix<f64> {
        let t = &self.t;
        let n = t.nrows();
        let mut y = -(self.u.transpose() * q * &self.u);
        for &(j, qj) in self.blocks.iter().rev() {
            for &(i, pi) in self.blocks.iter().rev() {
                // C_IJ − Σ_{K>I} T_IK Y_KJ − Σ_{L>J} Y_IL T_JLᵀ: the blocks
                // below (I, J) in its column and right of it are solved.
                let mut c = [[0.0; 2]; 2];
                for (a, row) in c.iter_mut().enumerate().take(pi) {
                    for (b, v) in row.iter_mut().enumerate().take(qj) {
                        let (ia, jb) = (i + a, j + b);
                        let mut s = y[(ia, jb)];
                        for k in i + pi..n {
                            s -= t[(ia, k)] * y[(k, jb)];
                        }
                        for l in j + qj..n {
                            s -= y[(ia, l)] * t[(jb, l)];
                        }
                        *v = s;
                    }
                }
                let block = sylvester(t, (i, pi), (j, qj), &c);
                for (a, row) in block.iter().enumerate().take(pi) {
                    for (b, v) in row.iter().enumerate().take(qj) {
                        y[(i + a, j + b)] = *v;
                    }
                }
            }
        }
        &self.u * y * self.u.transpose()
    }
}

/// The `Y` (p×q, p and q at most 2) with `S Y + Y Rᵀ = C` for the diagonal
/// blocks `S` and `R` of `t` at `(i, p)` and `(j, q)`: the Kronecker system
/// `(I ⊗ S + R ⊗ I) vec Y = vec C` of order p·q, padded to 4 with the
/// identity (no allocation).
fn sylvester(
    t: &DMatrix<f64>,
    (i, p): (usize, usize),
    (j, q): (usize, usize),
    c: &[[f64; 2]; 2],
) -> [[f64; 2]; 2] {
    let mut k = nalgebra::Matrix4::<f64>::identity();
    let mut v = nalgebra::Vector4::<f64>::zeros();
    for b in 0..q {
        for a in 0..p {
            let row = a + 2 * b;
            v[row] = c[a][b];
            k[(row, row)] = 0.0;
            for e in 0..p {
                k[(row, e + 2 * b)] += t[(i + a, i + e)];
            }
            for d in 0..q {
                k[(row, a + 2 * d)] += t[(j + b, j + d)];
            }
        }
    }
    let x = k
        .lu()
        .solve(&v)
        .unwrap_or_else(|| nalgebra::Vector4::from_element(f64::NAN));
    [[x[0], x[2]], [x[1], x[3]]]
}

/// The eigenvalue stability test of a board's dynamics: exact where the
/// dynamics are linear, and otherwise linearised about the initial
/// operating point (the states at τ = 0), which the test says.
#[derive(Debug, Clone)]
pub struct Stability {
    /// `ż = A z` over the states the dynamics use (no meters).
    pub model: LinearModel,
    /// Whether `A` is a linearisation (a nonlinear element whose output
    /// depends on the states is in the dynamics).
    pub linearised: bool,
    /// Indices into `model.states` of the input generator: the states that
    /// feed the loop (the largest cycle of dependence) and that nothing of
    /// the loop feeds back, like the gust generator of Fig. 3, so their
    /// modes are the input's own and no gain changes them.
    pub inputs: Vec<usize>,
    /// A linearised board whose initial point is not an equilibrium: the
    /// program state moving at τ = 0 (the linearisation there says nothing
    /// of whether the motion settles).
    pub moving: Option<usize>,
}

/// Indices into the states of `a` of the input generator (see
/// [`Stability::inputs`]): the strict ancestors of the largest cycle of
/// dependence, the loop (of two as large, the one downstream).
fn input_states(a: &DMatrix<f64>) -> Vec<usize> {
    let m = a.nrows();
    // `reach[i][j]`: state i's rate depends on state j, however indirectly
    // (or i = j).
    let reach: Vec<Vec<bool>> = (0..m)
        .map(|start| {
            let mut seen = vec![false; m];
            let mut todo = vec![start];
            seen[start] = true;
            while let Some(i) = todo.pop() {
                for j in 0..m {
                    if a[(i, j)] != 0.0 && !seen[j] {
                        seen[j] = true;
                        todo.push(j);
                    }
                }
            }
            seen
        })
        .collect();
    let cycle = |i: usize| (0..m).filter(|&j| reach[i][j] && reach[j][i]).count();
    let upstream = |i: usize| reach[i].iter().filter(|&&r| r).count();
    let Some(root) = (0..m).max_by_key(|&i| (cycle(i), upstream(i))) else {
        return Vec::new();
    };
    (0..m)
        .filter(|&j| reach[root][j] && !reach[j][root])
        .collect()
}

impl Stability {
    /// The dynamics' Jacobian at the initial conditions. Sources that
    /// depend only on time (noise, time base) drive the dynamics but do not
    /// change `A`.
    pub fn of(p: &Program) -> Self {
        let passive = p.passive_states();
        let states: Vec<usize> = (0..p.n_states()).filter(|j| !passive.contains(j)).collect();
        let jac = p.basis_jacobian(&p.ic);
        let m = states.len();
        let a = DMatrix::from_fn(m, m, |r, c| {
            p.derivatives[states[r]]
                .0
                .iter()
                .map(|&(b, w)| w * jac[b][states[c]])
                .sum()
        });
        // Terms that depend on the states, directly or through earlier ones
        // (sources, and what only shapes them such as a limited ramp, do not).
        let n = p.n_states();
        let mut on_states = vec![false; p.basis_len()];
        on_states[..n].iter_mut().for_each(|d| *d = true);
        // Twice: an open amplifier's sum reads the entries of its loop,
        // which come after it.
        for _ in 0..if p.open_loops.is_empty() { 1 } else { 2 } {
            for (b, _, inputs) in p.nonlinear() {
                on_states[b] = inputs.iter().flat_map(|r| &r.0).any(|&(e, _)| on_states[e]);
            }
        }
        let linearised = p.nonlinear_in_dynamics().iter().any(|&b| on_states[b]);
        let inputs = input_states(&a);
        let moving = if linearised {
            let mut basis = vec![0.0; p.basis_len()];
            // Each switch, limiter or function generator on its piece there.
            p.pieces_at(&p.ic, Clock::default(), &mut basis);
            // Moving: a rate of more than a nanovolt per macsec per volt of
            // reference.
            let tolerance = 1e-9 * p.reference;
            states
                .iter()
                .copied()
                .find(|&j| p.derivatives[j].eval(&basis).abs() > tolerance)
        } else {
            None
        };
        Self {
            model: LinearModel {
                z0: DVector::from_iterator(m, states.iter().map(|&j| p.ic[j])),
                states,
                a,
                meters: Vec::new(),
                problem_per_macsec: p.time.problem_per_macsec,
            },
            linearised,
            inputs,
            moving,
        }
    }

    /// The modes of the dynamics the gains change (all but the input
    /// generator's), least stable first.
    pub fn loop_modes(&self) -> Vec<ModeInfo> {
        let rest: Vec<usize> = (0..self.model.states.len())
            .filter(|i| !self.inputs.contains(i))
            .collect();
        modes_of(
            &submatrix(&self.model.a, &rest),
            self.model.problem_per_macsec,
        )
    }

    /// The input generator's own modes (see [`Stability::inputs`]), least
    /// stable first.
    pub fn input_modes(&self) -> Vec<ModeInfo> {
        modes_of(
            &submatrix(&self.model.a, &self.inputs),
            self.model.problem_per_macsec,
        )
    }

    /// The decaying mode that RK4 at `step` (macsecs) amplifies most, if it
    /// amplifies one: the dynamics are stable but the step is too long.
    pub fn step_too_long(&self, step: f64) -> Option<StepTooLong> {
        let k = self.model.problem_per_macsec;
        let decaying: Vec<(ModeInfo, f64, f64)> = self
            .model
            .modes()
            .into_iter()
            .filter(ModeInfo::is_stable)
            .map(|m| {
                let per_macsec = m.lambda * k;
                (m, per_macsec.norm(), rk4_reach(per_macsec))
            })
            .collect();
        let longest = decaying
            .iter()
            .map(|&(_, size, reach)| reach / size)
            .fold(f64::INFINITY, f64::min);
        decaying
            .into_iter()
            .filter(|&(m, _, _)| rk4_amplification(m.lambda * k * step) > 1.0)
            .max_by(|a, b| (a.1 / a.2).total_cmp(&(b.1 / b.2)))
            .map(|(mode, size, reach)| StepTooLong {
                mode,
                lambda_h: size * step,
                reach,
                longest,
            })
    }

    /// The least stable mode if any mode fails to decay.
    pub fn unstable_mode(&self) -> Option<ModeInfo> {
        self.model.unstable_mode()
    }

    /// `""`, or a note that the modes are those of the linearisation.
    pub fn qualifier(&self) -> &'static str {
        if self.linearised {
            " (linearised about the initial operating point, τ = 0)"
        } else {
            ""
        }
    }
}

/// The board as a plant driven by its exponential generator: the
/// frequency-domain view of the second source.
#[derive(Debug, Clone)]
pub struct FrequencyModel {
    /// Plant dynamics (generator removed), per macsec.
    a: DMatrix<f64>,
    /// Generator → plant column.
    b: DVector<f64>,
    /// Per meter: squarer input row over the plant, feedthrough from the
    /// generator, and volts-to-physical factor of the metered variable.
    outputs: Vec<(DVector<f64>, f64, f64)>,
    /// Generator decay rate, per macsec.
    pub rate: f64,
    /// Generator initial voltage.
    pub amplitude_volts: f64,
    /// Generator volts per physical unit of the input (gust angle).
    pub input_scale: f64,
    /// Name of the input variable.
    pub input_name: String,
    /// Problem-time units per macsec.
    pub k: f64,
}

impl FrequencyModel {
    /// Splits the board into generator and plant.
    pub fn new(p: &Program, lin: &LinearModel) -> Result<Self, LinearError> {
        let m = lin.states.len();
        let g = (0..m)
            .find(|&i| {
                let row = lin.a.row(i);
                row[i] < 0.0
                    && (0..m).all(|j| j == i || row[j] == 0.0)
                    && (0..m).any(|r| r != i && lin.a[(r, i)] != 0.0)
            })
            .ok_or(LinearError::NoGenerator)?;
        for i in (0..m).filter(|&i| i != g) {
            if lin.z0[i] != 0.0 {
                let name = p.components[p.state_owner[lin.states[i]]].name.clone();
                return Err(LinearError::NotAtRest(name, lin.z0[i]));
            }
        }
        let plant: Vec<usize> = (0..m).filter(|&i| i != g).collect();
        let a = DMatrix::from_fn(plant.len(), plant.len(), |r, c| lin.a[(plant[r], plant[c])]);
        let b = DVector::from_iterator(plant.len(), plant.iter().map(|&r| lin.a[(r, g)]));
        let gen_component = p.state_owner[lin.states[g]];
        let (input_scale, input_name) = p
            .variable_at(gen_component)
            .map_or((1.0, p.components[gen_component].name.clone()), |v| {
                (v.volts_per_unit, v.name.clone())
            });
        let mut outputs = Vec::new();
        for meter in &p.meters {
            let Some(b) = p.components[meter.squarer_component].term else {
                return Err(LinearError::NotAMeter(meter.name.clone()));
            };
            let row = lin_row(p, lin, b);
            let l = DVector::from_iterator(plant.len(), plant.iter().map(|&i| row[i]));
            let var = &p.variables[meter.variable];
            let mut gain = var.volts_per_unit;
            for link in &meter.before_squarer {
                match link {
                    Link::Pot { setting, .. } => gain *= setting,
                    Link::Inverter(_) => gain = -gain,
                    _ => {}
                }
            }
            outputs.push((l, row[g], 1.0 / gain));
        }
        Ok(Self {
            a,
            b,
            outputs,
            rate: -lin.a[(g, g)],
            amplitude_volts: lin.z0[g],
            input_scale,
            input_name,
            k: p.time.problem_per_macsec,
        })
    }

    /// Transfer function from the input variable to meter `i`'s variable,
    /// both physical, at `ω` rad per unit problem time.
    pub fn transfer(&self, i: usize, omega: f64) -> Complex<f64> {
        let (l, d, to_phys) = &self.outputs[i];
        let s = Complex::new(0.0, omega * self.k);
        let n = self.a.nrows();
        let m = DMatrix::from_fn(n, n, |r, c| {
            let diag = if r == c { s } else { Complex::new(0.0, 0.0) };
            diag - Complex::new(self.a[(r, c)], 0.0)
        });
        let b = self.b.map(|v| Complex::new(v, 0.0));
        let x = m
            .lu()
            .solve(&b)
            .unwrap_or_else(|| DVector::from_element(n, Complex::new(f64::NAN, 0.0)));
        let g: Complex<f64> = l
            .iter()
            .zip(x.iter())
            .map(|(li, xi)| xi * *li)
            .sum::<Complex<f64>>()
            + d;
        g * self.input_scale * to_phys
    }

    /// The high-frequency limit of [`FrequencyModel::transfer`] (feedthrough).
    pub fn feedthrough(&self, i: usize) -> f64 {
        let (_, d, to_phys) = &self.outputs[i];
        d * self.input_scale * to_phys
    }

    /// The one-sided spectrum equivalent (Etkin, `|F|² = 2πΦ`) to the board's
    /// own exponential input.
    pub fn exponential_spectrum(&self) -> Spectrum {
        Spectrum::Exponential {
            amplitude: self.amplitude_volts / self.input_scale,
            rate: self.rate / self.k,
        }
    }

    /// Mean square of meter `i`'s variable in turbulence of spectrum `phi`:
    /// `∫₀^∞ |G|² Φ dω` (second source Eq. 8, one-sided).
    pub fn mean_square(&self, i: usize, phi: &Spectrum) -> f64 {
        let (lo, hi) = self.scales();
        quadrature::integrate_0_inf(&|w| self.transfer(i, w).norm_sqr() * phi.density(w), lo, hi)
    }

    /// Zero crossings with positive slope per unit problem time (second
    /// source Eq. 9); `None` when `∫ω²Φ_rr dω` diverges (the response
    /// spectrum falls off no faster than `ω⁻³`).
    pub fn zero_crossings(&self, i: usize, phi: &Spectrum) -> Option<f64> {
        let rr = |w: f64| self.transfer(i, w).norm_sqr() * phi.density(w);
        let (lo, hi) = self.scales();
        let big = 1e4 * hi;
        let slope = (rr(2.0 * big) / rr(big)).log2();
        if slope.is_nan() || slope >= -3.4 {
            return None;
        }
        let m2 = quadrature::integrate_0_inf(&|w| w * w * rr(w), lo, hi);
        let s2 = self.mean_square(i, phi);
        Some(m2.sqrt() / (2.0 * std::f64::consts::PI * s2.sqrt()))
    }

    /// The smallest and largest characteristic frequencies (rad per unit
    /// problem time): the generator's rate and the plant's modes.
    fn scales(&self) -> (f64, f64) {
        let b = self.rate / self.k;
        let (mut lo, mut hi) = (b, b);
        if self.a.nrows() > 0 {
            for l in eigenvalues(&self.a).iter() {
                let w = l.norm() / self.k;
                if w > 0.0 {
                    lo = lo.min(w);
                    hi = hi.max(w);
                }
            }
        }
        (lo, hi)
    }

    /// Response of meter `i`'s variable to a unit step of the input, by the
    /// Fourier sine integral (second source Eq. A8):
    /// `r₁(t) = (2/π) ∫₀^∞ Re T(ω) sin(ωt)/ω dω`.
    ///
    /// To make the integral converge fast, the part of `Re T` that decays
    /// slowly is taken out in closed form: with `D = T(∞)`, `c = T(0) − D`
    /// and a corner `ω_c`, `Re T − D − c/(1 + (ω/ω_c)²)` vanishes at 0 and
    /// falls as `ω⁻²`, and the part taken out integrates to
    /// `D + c (1 − e^(−ω_c t))`. The rest is integrated by Filon's method
    /// (piecewise-linear in `ω`, exact in `sin ωt`) on a logarithmic grid of
    /// 200 points per decade, so the accuracy does not depend on `t`.
    pub fn step_response(&self, i: usize, times: &[f64]) -> Vec<f64> {
        let d = self.feedthrough(i);
        let c = self.transfer(i, 0.0).re - d;
        let (lo, hi) = self.scales();
        let wc = hi;
        let (w_min, w_max) = (lo / 1000.0, hi * 1000.0);
        let decades = (w_max / w_min).log10();
        let n = (200.0 * decades).ceil() as usize;
        let mut grid = vec![0.0];
        grid.extend((0..=n).map(|k| w_min * 10f64.powf(decades * k as f64 / n as f64)));
        let g: Vec<f64> = grid
            .iter()
            .map(|&w| {
                if w == 0.0 {
                    0.0
                } else {
                    (self.transfer(i, w).re - d - c / (1.0 + (w / wc).powi(2))) / w
                }
            })
            .collect();
        times
            .iter()
            .map(|&t| {
                if t <= 0.0 {
                    return d;
                }
                let mut s = 0.0;
                for k in 0..grid.len() - 1 {
                    let (a, b) = (grid[k], grid[k + 1]);
                    let (ga, gb) = (g[k], g[k + 1]);
                    let slope = (gb - ga) / (b - a);
                    let (sa, ca) = (a * t).sin_cos();
                    let (sb, cb) = (b * t).sin_cos();
                    s += -(gb * cb - ga * ca) / t + slope * (sb - sa) / (t * t);
                }
                d + c * (1.0 - (-wc * t).exp()) + 2.0 / std::f64::consts::PI * s
            })
            .collect()
    }

    /// Response to the board's own exponential input by Duhamel's integral
    /// (second source Eq. 10), `r(t) = r₁(t) w(0) + ∫₀^t r₁(t − τ) w'(τ) dτ`,
    /// by the trapezoid rule on the uniform grid `times` (problem time, from
    /// 0) refined twice.
    pub fn exponential_response(&self, i: usize, times: &[f64]) -> Vec<f64> {
        const REFINE: usize = 2;
        let dt = if times.len() > 1 {
            (times[1] - times[0]) / REFINE as f64
        } else {
            0.0
        };
        let fine: Vec<f64> = (0..(times.len().max(1) - 1) * REFINE + 1)
            .map(|k| k as f64 * dt)
            .collect();
        let r1 = self.step_response(i, &fine);
        let w0 = self.amplitude_volts / self.input_scale;
        let b = self.rate / self.k;
        let dw: Vec<f64> = fine.iter().map(|&t| -b * w0 * (-b * t).exp()).collect();
        (0..times.len())
            .map(|j| {
                let jf = j * REFINE;
                let mut s = 0.0;
                for m in 0..=jf {
                    let c = if m == 0 || m == jf { 0.5 } else { 1.0 };
                    s += c * r1[jf - m] * dw[m];
                }
                r1[jf] * w0 + s * dt
            })
            .collect()
    }
}

/// The (first) input row of the nonlinear term at basis entry `b` over the
/// model's states.
fn lin_row(p: &Program, lin: &LinearModel, b: usize) -> DVector<f64> {
    let mut v = DVector::zeros(lin.states.len());
    if let Some(Term::Nonlinear { inputs, .. }) = p.basis.get(b) {
        for &(e, c) in &inputs[0].0 {
            if let Some(i) = lin.states.iter().position(|&j| j == e) {
                v[i] += c;
            }
        }
    }
    v
}

/// Physical integral squares (bookkeeping applied) from exact meter volts.
pub fn exact_physical(p: &Program, lin: &LinearModel) -> Option<Vec<f64>> {
    let volts = lin.exact_meters()?;
    Some(
        bookkeeping::readings(p, &volts)
            .iter()
            .map(|r| r.integral_square.unwrap_or(f64::NAN))
            .collect(),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `A X + X Aᵀ + Q = 0` as the Kronecker-product system of order n²
    /// (the solve Bartels–Stewart replaced), an independent check.
    fn kronecker(a: &DMatrix<f64>, q: &DMatrix<f64>) -> DMatrix<f64> {
        let n = a.nrows();
        let id = DMatrix::<f64>::identity(n, n);
        let k = id.kronecker(a) + a.kronecker(&id);
        let x = k
            .lu()
            .solve(&-DVector::from_column_slice(q.as_slice()))
            .expect("regular");
        DMatrix::from_column_slice(n, n, x.as_slice())
    }

    /// A stable matrix of order `n` with complex pairs and real modes,
    /// neither symmetric nor normal: a fixed pseudo-random mixture.
    fn stable(n: usize, seed: u64) -> DMatrix<f64> {
        let mut z = seed;
        let mut next = || {
            z = z
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (z >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        let m = DMatrix::from_fn(n, n, |_, _| 2.0 * next());
        // Shifted left past its spectral radius bound: every eigenvalue
        // of m − sI has a real part below −(s − ‖m‖).
        let s = m.norm() + 0.1;
        m - DMatrix::identity(n, n) * s
    }

    #[test]
    fn bartels_stewart_agrees_with_the_kronecker_system() {
        for (n, seed) in [(1, 1), (2, 2), (3, 3), (6, 4), (9, 5), (12, 6)] {
            let a = stable(n, seed);
            let z = DVector::from_fn(n, |i, _| 1.0 + i as f64);
            let q = &z * z.transpose() + DMatrix::identity(n, n);
            let lyap = Lyapunov::new(&a).expect("schur");
            assert!(lyap.stable());
            let x = lyap.solve(&q);
            let k = kronecker(&a, &q);
            let scale = k.amax();
            assert!(
                (&x - &k).amax() <= 1e-10 * scale,
                "n = {n}: {}",
                (&x - &k).amax()
            );
            // And the residual of the equation itself.
            let r = &a * &x + &x * a.transpose() + &q;
            assert!(r.amax() <= 1e-10 * scale * a.norm(), "n = {n}");
        }
    }

    #[test]
    fn bartels_stewart_meets_the_closed_forms() {
        // A decay: X = q / 2a.
        let a = DMatrix::from_element(1, 1, -0.7);
        let x = Lyapunov::new(&a)
            .expect("schur")
            .solve(&DMatrix::from_element(1, 1, 3.0));
        assert!((x[(0, 0)] - 3.0 / 1.4).abs() < 1e-14);
        // A damped oscillator ẍ + 2ζω ẋ + ω² x = 0 from (x, ẋ) = (1, 0):
        // ∫x² dτ = (1 + 4ζ²)/(4ζω) = 1/(4ζω) + ζ/ω.
        let (w, zeta) = (2.0, 0.3);
        let a = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, -w * w, -2.0 * zeta * w]);
        let lin = LinearModel {
            states: vec![0, 1],
            a,
            z0: DVector::from_row_slice(&[1.0, 0.0]),
            meters: Vec::new(),
            problem_per_macsec: 1.0,
        };
        let ix2 = lin
            .integral_square(&DVector::from_row_slice(&[1.0, 0.0]))
            .expect("stable");
        let want = 1.0 / (4.0 * zeta * w) + zeta / w;
        assert!((ix2 / want - 1.0).abs() < 1e-12, "{ix2} vs {want}");
    }

    #[test]
    fn an_unstable_matrix_is_told_apart_by_its_schur_form() {
        let a = DMatrix::from_row_slice(2, 2, &[0.1, 1.0, -1.0, 0.1]);
        assert!(!Lyapunov::new(&a).expect("schur").stable());
        let a = DMatrix::from_row_slice(2, 2, &[-1.0, 0.0, 0.0, 0.5]);
        assert!(!Lyapunov::new(&a).expect("schur").stable());
    }
}
