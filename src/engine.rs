//! The engine: runs a compiled [`Program`] through the machine's modes
//! IC → OP → HOLD with fixed-step classical RK4, until every integral-square
//! meter settles, the longest run is reached, or the board diverges.
//!
//! **Settle rule.** At the end of every window of `settle_window` macsecs the
//! meter voltages are compared with their values one window earlier; the run
//! has settled when, for every meter, `|Δm| ≤ settle_tolerance · |m|`
//! (plus 1e-12 of the reference, so a meter that reads exactly 0 settles).
//!
//! **Overload.** After every step each amplifier output (integrators, summers,
//! inverters, squarers) is compared with ± reference; the first overload of
//! each amplifier (when, value) and its peak are kept. A voltage beyond the
//! divergence limit, or not finite, ends the run as diverged: no NaN reaches
//! a reading.
//!
//! **Two steppers, one method.** The general stepper evaluates the four RK4
//! stages from the program's sparse rows. When the board's dynamics are
//! linear and its squarers only feed meters (every board in this project),
//! the [`Folded`] stepper applies the same RK4 step in closed form: for
//! `ż = A z` one RK4 step is exactly `z ← (I + hA + (hA)²/2 + (hA)³/6 +
//! (hA)⁴/24) z`, and each meter's increment `h/6 Σ ωᵢ f(zᵢ)` is a sum of squares
//! of precomputed rows times `z`. Same arithmetic, folded at compile time;
//! the tests check the two agree to rounding. The inner loop allocates
//! nothing and looks nothing up by name.

use nalgebra::{DMatrix, RowDVector};

use crate::compiler::{Program, RunOptions};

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
        /// Its last finite value, volts.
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
    /// Whether the readings can be trusted: settled, nothing overloaded.
    pub fn is_valid(&self) -> bool {
        matches!(self.stop, Stop::Settled { .. }) && self.overloads.is_empty()
    }
}

/// Which stepper to use.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Method {
    /// Folded RK4 where the board allows it, else stage-wise.
    #[default]
    Auto,
    /// Always evaluate the four stages from the sparse rows.
    StageWise,
}

/// Runs a program IC → OP → HOLD with its own options.
pub fn run(program: &Program) -> Run {
    run_with(program, &program.options, Method::Auto)
}

/// Board runs made by this process so far (for reporting how much work a
/// study did).
static RUNS: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);

/// How many board runs this process has made.
pub fn runs_so_far() -> u64 {
    RUNS.load(std::sync::atomic::Ordering::Relaxed)
}

/// Runs a program with given options and stepper.
pub fn run_with(program: &Program, options: &RunOptions, method: Method) -> Run {
    RUNS.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let mut machine = Machine::new(program, options, method);
    machine.operate();
    machine.finish()
}

/// The stage-wise RK4 stepper over the program's rows.
struct StageWise {
    k: [Vec<f64>; 4],
    tmp: Vec<f64>,
    basis: Vec<f64>,
}

impl StageWise {
    fn new(p: &Program) -> Self {
        let n = p.n_states();
        Self {
            k: [vec![0.0; n], vec![0.0; n], vec![0.0; n], vec![0.0; n]],
            tmp: vec![0.0; n],
            basis: vec![0.0; p.basis_len()],
        }
    }

    /// One RK4 step of size `h` in place.
    fn step(&mut self, p: &Program, x: &mut [f64], h: f64) {
        let [k1, k2, k3, k4] = &mut self.k;
        derivative(p, x, &mut self.basis, k1);
        for (t, (xi, ki)) in self.tmp.iter_mut().zip(x.iter().zip(k1.iter())) {
            *t = xi + 0.5 * h * ki;
        }
        derivative(p, &self.tmp, &mut self.basis, k2);
        for (t, (xi, ki)) in self.tmp.iter_mut().zip(x.iter().zip(k2.iter())) {
            *t = xi + 0.5 * h * ki;
        }
        derivative(p, &self.tmp, &mut self.basis, k3);
        for (t, (xi, ki)) in self.tmp.iter_mut().zip(x.iter().zip(k3.iter())) {
            *t = xi + h * ki;
        }
        derivative(p, &self.tmp, &mut self.basis, k4);
        for (i, xi) in x.iter_mut().enumerate() {
            *xi += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
    }
}

/// Fills `basis` from states `x` (squarers in order) and writes `dx/dτ`.
fn derivative(p: &Program, x: &[f64], basis: &mut [f64], out: &mut [f64]) {
    fill_basis(p, x, basis);
    for (o, row) in out.iter_mut().zip(&p.derivatives) {
        *o = row.eval(basis);
    }
}

/// Every component's output voltage at states `x` (e.g. the initial
/// conditions: the values at τ = 0+).
pub fn outputs_at(p: &Program, x: &[f64]) -> Vec<f64> {
    let mut basis = vec![0.0; p.basis_len()];
    fill_basis(p, x, &mut basis);
    p.components.iter().map(|c| c.output.eval(&basis)).collect()
}

/// `[states…, 1, squarer outputs…]` for states `x`.
fn fill_basis(p: &Program, x: &[f64], basis: &mut [f64]) {
    let n = x.len();
    basis[..n].copy_from_slice(x);
    basis[n] = 1.0;
    for (k, row) in p.squarer_inputs.iter().enumerate() {
        let e = row.eval(basis);
        basis[n + 1 + k] = e * e / p.reference;
    }
}

/// RK4 folded for linear dynamics with squarers that feed only meters.
///
/// All the work of a step is one product of a precomputed matrix with the
/// augmented active state `z = [active states…, 1]`: its rows are the step
/// matrix `Φ` (next `z`, without the constant's own row), each squarer's
/// input row times the stage matrices `S1…S4` (the squarer inputs at the four
/// RK4 stages), each passive state's linear increment, and the outputs of the
/// summers and inverters (for the overload check). The stepper holds the
/// state while it runs; [`Folded::store`] hands it back.
pub struct Folded {
    /// States that the dynamics use (augmented with the constant last).
    active: Vec<usize>,
    /// States nothing reads (meters and other end-of-chain integrators).
    passive: Vec<usize>,
    /// The matrix in [`blocked`] layout, rows of length `na = active.len() + 1`.
    matrix: Vec<f64>,
    /// `out = matrix · z` for this `na`, unrolled for small sizes.
    kernel: Kernel,
    /// `out[.. checked_end]`: the next active state, then the squarer
    /// inputs and summer and inverter outputs now.
    checked_end: usize,
    /// Whether the quick range check covers every amplifier (false if some
    /// summer reads a passive state).
    quick: bool,
    /// Number of squarers.
    squarers: usize,
    /// `(passive position, squarer, h/6 · weight / reference)`.
    terms: Vec<(usize, usize, f64)>,
    /// `(passive position, row of out)` of non-zero linear increments.
    linear: Vec<(usize, usize)>,
    /// Augmented active state.
    z: Vec<f64>,
    /// Passive states.
    p: Vec<f64>,
    /// `matrix · z`.
    out: Vec<f64>,
    /// Blocks of 4 rows of `out` the product checks: those holding rows
    /// below `checked_end`.
    checked_blocks: usize,
    /// Whether those rows were all within range at the last product.
    within: bool,
    /// `(component, row of out)` of each summer and inverter.
    summer_rows: Vec<(usize, usize)>,
}

/// Where the folded stepper holds a recorder channel's value at the start
/// of a step.
#[derive(Debug, Clone, Copy)]
enum Source {
    /// Active state `i`.
    Active(usize),
    /// Passive state `i`.
    Passive(usize),
    /// Row `i` of the product (a summer or inverter).
    Row(usize),
    /// Squarer `k`: its input now, squared over the reference.
    Square(usize),
    /// A reference supply.
    Constant(f64),
}

impl Folded {
    /// Builds the folded stepper for step `h`, or `None` if the board's
    /// dynamics are not linear with meter-only squarers.
    pub fn new(p: &Program, h: f64) -> Option<Self> {
        let n = p.n_states();
        let used = |j: usize| {
            p.derivatives.iter().any(|r| r.coef(j) != 0.0)
                || p.squarer_inputs.iter().any(|r| r.coef(j) != 0.0)
        };
        let active: Vec<usize> = (0..n).filter(|&j| used(j)).collect();
        let passive: Vec<usize> = (0..n).filter(|&j| !used(j)).collect();
        let is_sq = |b: usize| b > n;
        if active
            .iter()
            .any(|&j| p.derivatives[j].0.iter().any(|&(b, _)| is_sq(b)))
        {
            return None;
        }
        if p.squarer_inputs
            .iter()
            .any(|r| r.0.iter().any(|&(b, _)| is_sq(b)))
        {
            return None;
        }
        let na = active.len() + 1;
        let to_aug = |row: &crate::compiler::Row| -> RowDVector<f64> {
            let mut v = RowDVector::zeros(na);
            for &(b, c) in &row.0 {
                if b == n {
                    v[na - 1] += c;
                } else if let Some(i) = active.iter().position(|&j| j == b) {
                    v[i] += c;
                }
            }
            v
        };
        let mut a = DMatrix::<f64>::zeros(na, na);
        for (r, &j) in active.iter().enumerate() {
            a.set_row(r, &to_aug(&p.derivatives[j]));
        }
        let id = DMatrix::<f64>::identity(na, na);
        let ha = &a * h;
        let ha2 = &ha * &ha;
        let ha3 = &ha2 * &ha;
        let ha4 = &ha3 * &ha;
        let phi = &id + &ha + &ha2 / 2.0 + &ha3 / 6.0 + &ha4 / 24.0;
        let s2 = &id + &a * (h / 2.0);
        let s3 = &id + &a * (h / 2.0) * &s2;
        let s4 = &id + &a * h * &s3;
        let stages = [id.clone(), s2, s3, s4];
        // Row blocks: Φ without the constant's row; what the overload check
        // reads (each squarer's input now, each summer's output); the
        // squarer inputs at stages 2–4; the non-zero passive increments.
        let mut matrix: Vec<f64> = Vec::new();
        for r in 0..na - 1 {
            matrix.extend(phi.row(r).iter());
        }
        let squarer_rows: Vec<RowDVector<f64>> = p.squarer_inputs.iter().map(to_aug).collect();
        for l in &squarer_rows {
            matrix.extend(l.iter());
        }
        let mut quick = true;
        let mut summer_rows = Vec::new();
        for (ci, c) in p.components.iter().enumerate() {
            if matches!(
                c.kind,
                crate::compiler::Kind::Summer | crate::compiler::Kind::Inverter
            ) {
                quick &= c
                    .output
                    .0
                    .iter()
                    .all(|&(b, _)| b == n || active.contains(&b));
                summer_rows.push((ci, matrix.len() / na));
                matrix.extend(to_aug(&c.output).iter());
            }
        }
        let checked_end = matrix.len() / na;
        for l in &squarer_rows {
            for s in &stages[1..] {
                matrix.extend((l * s).iter());
            }
        }
        let mut terms = Vec::new();
        let mut linear = Vec::new();
        for (k, &j) in passive.iter().enumerate() {
            let row = &p.derivatives[j];
            let c = to_aug(row);
            if c.iter().any(|v| *v != 0.0) {
                let mut acc = RowDVector::<f64>::zeros(na);
                for (s, w) in stages.iter().zip(RK4_WEIGHTS) {
                    acc += &c * s * (w * h / 6.0);
                }
                linear.push((k, matrix.len() / na));
                matrix.extend(acc.iter());
            }
            terms.extend(
                row.0
                    .iter()
                    .filter(|&&(b, _)| is_sq(b))
                    .map(|&(b, w)| (k, b - n - 1, w * h / 6.0 / p.reference)),
            );
        }
        let rows = (matrix.len() / na).div_ceil(4) * 4;
        let matrix = blocked(&matrix, na);
        Some(Self {
            kernel: kernel_for(na),
            checked_end,
            quick,
            squarers: p.squarer_inputs.len(),
            terms,
            linear,
            z: vec![0.0; na],
            p: vec![0.0; passive.len()],
            out: vec![0.0; rows],
            checked_blocks: checked_end.div_ceil(4),
            within: false,
            summer_rows,
            active,
            passive,
            matrix,
        })
    }

    /// Takes the state over from `x`.
    fn start(&mut self, x: &[f64]) {
        let na = self.z.len();
        for (zi, &j) in self.z.iter_mut().zip(&self.active) {
            *zi = x[j];
        }
        self.z[na - 1] = 1.0;
        for (pi, &j) in self.p.iter_mut().zip(&self.passive) {
            *pi = x[j];
        }
    }

    /// Writes the state back into `x`.
    fn store(&self, x: &mut [f64]) {
        for (zi, &j) in self.z.iter().zip(&self.active) {
            x[j] = *zi;
        }
        for (pi, &j) in self.p.iter().zip(&self.passive) {
            x[j] = *pi;
        }
    }

    /// Forms `matrix · z` for the coming step, checking the amplifier rows
    /// on the way.
    #[inline]
    fn product(&mut self, reference: f64) {
        self.within = (self.kernel)(
            &self.matrix,
            &self.z,
            &mut self.out,
            self.checked_blocks,
            reference,
        );
    }

    /// Whether every amplifier is surely within ±`reference` at the start of
    /// the step (after [`Folded::product`]); `false` means "look closer".
    ///
    /// The product checked its first blocks of rows: the next active state
    /// (the current one was checked as "next" a step ago), the squarer inputs
    /// and summer outputs now, and, sharing their blocks, some stage rows
    /// (a false alarm there only sends the step to the exact check).
    #[inline]
    fn in_range(&self, reference: f64) -> bool {
        let mut ok = self.quick & self.within;
        for v in &self.p {
            ok &= v.abs() <= reference;
        }
        ok
    }

    /// Where each of `channels` is held, if every one is (pots are not).
    fn sources(&self, p: &Program, channels: &[usize]) -> Option<Vec<Source>> {
        use crate::compiler::Kind;
        channels
            .iter()
            .map(|&c| match p.components[c].kind {
                Kind::Integrator { state } => self
                    .active
                    .iter()
                    .position(|&j| j == state)
                    .map(Source::Active)
                    .or_else(|| {
                        self.passive
                            .iter()
                            .position(|&j| j == state)
                            .map(Source::Passive)
                    }),
                Kind::Summer | Kind::Inverter => self
                    .summer_rows
                    .iter()
                    .find(|(ci, _)| *ci == c)
                    .map(|&(_, r)| Source::Row(r)),
                Kind::Squarer { order } => Some(Source::Square(order)),
                Kind::Reference => {
                    Some(Source::Constant(p.components[c].output.coef(p.n_states())))
                }
                Kind::Pot => None,
            })
            .collect()
    }

    /// A channel's value at the start of the step (after [`Folded::product`]).
    #[inline]
    fn value(&self, source: Source, reference: f64) -> f64 {
        match source {
            Source::Active(i) => self.z[i],
            Source::Passive(i) => self.p[i],
            Source::Row(r) => self.out[r],
            Source::Square(k) => {
                let u = self.squarer_input(k);
                u * u / reference
            }
            Source::Constant(v) => v,
        }
    }

    /// Squarer `k`'s input at the start of the step (after [`Folded::product`]).
    #[inline]
    fn squarer_input(&self, k: usize) -> f64 {
        self.out[self.z.len() - 1 + k]
    }

    /// One folded RK4 step (after [`Folded::product`]).
    #[inline]
    fn advance(&mut self) {
        let na = self.z.len();
        let now = &self.out[na - 1..na - 1 + self.squarers];
        let later = &self.out[self.checked_end..];
        for &(j, row) in &self.linear {
            self.p[j] += self.out[row];
        }
        for &(j, k, w) in &self.terms {
            let (u1, u) = (now[k], &later[3 * k..3 * k + 3]);
            self.p[j] += w * (u1 * u1 + 2.0 * (u[0] * u[0] + u[1] * u[1]) + u[2] * u[2]);
        }
        for (z, o) in self.z.iter_mut().zip(&self.out[..na - 1]) {
            *z = *o;
        }
    }
}

/// `out = matrix · z` over a [`blocked`] matrix (rows padded to a multiple
/// of 4, `z` of length `na`); also tells whether every row of the first
/// `checked` blocks is within `±reference` (false for NaN).
type Kernel = fn(&[f64], &[f64], &mut [f64], usize, f64) -> bool;

/// Lays a row-major `rows × na` matrix out in blocks of 4 rows, each block
/// column by column, so one column of a block is 4 contiguous values that
/// multiply one `z[i]`: a vector operation on any x86-64.
fn blocked(row_major: &[f64], na: usize) -> Vec<f64> {
    let rows = row_major.len() / na;
    let padded = rows.div_ceil(4) * 4;
    let mut out = vec![0.0; padded * na];
    for r in 0..rows {
        for i in 0..na {
            out[(r / 4) * 4 * na + 4 * i + r % 4] = row_major[r * na + i];
        }
    }
    out
}

/// The blocked product: four independent sums per block, plain multiplies
/// and adds (no fused multiply-add, so results are the same on every
/// machine), and the range check of the first `checked` blocks.
#[inline(always)]
fn blocked_body(
    matrix: &[f64],
    z: &[f64],
    out: &mut [f64],
    checked: usize,
    reference: f64,
) -> bool {
    let na = z.len();
    let mut ok = true;
    for (b, (o, block)) in out
        .chunks_exact_mut(4)
        .zip(matrix.chunks_exact(4 * na))
        .enumerate()
    {
        let mut acc = [0.0f64; 4];
        for (i, zi) in z.iter().enumerate() {
            let col = &block[4 * i..4 * i + 4];
            for r in 0..4 {
                acc[r] += col[r] * zi;
            }
        }
        if b < checked {
            for a in acc {
                ok &= a.abs() <= reference;
            }
        }
        o.copy_from_slice(&acc);
    }
    ok
}

/// [`blocked_body`] for `na = N`, known at compile time so the loops unroll.
#[inline(always)]
fn blocked_product<const N: usize>(
    matrix: &[f64],
    z: &[f64],
    out: &mut [f64],
    checked: usize,
    reference: f64,
) -> bool {
    let z: &[f64; N] = z.try_into().expect("z has N entries");
    blocked_body(matrix, z.as_slice(), out, checked, reference)
}

/// [`blocked_body`] for any `na`.
fn blocked_product_any(
    matrix: &[f64],
    z: &[f64],
    out: &mut [f64],
    checked: usize,
    reference: f64,
) -> bool {
    blocked_body(matrix, z, out, checked, reference)
}

/// [`blocked_product`] compiled for AVX2 (4-wide vectors).
///
/// # Safety
/// The CPU must support AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn blocked_product_avx2<const N: usize>(
    matrix: &[f64],
    z: &[f64],
    out: &mut [f64],
    checked: usize,
    reference: f64,
) -> bool {
    blocked_product::<N>(matrix, z, out, checked, reference)
}

/// Safe entry to [`blocked_product_avx2`]; only handed out by
/// [`kernel_for`] after AVX2 was detected.
#[cfg(target_arch = "x86_64")]
fn blocked_product_avx2_checked<const N: usize>(
    matrix: &[f64],
    z: &[f64],
    out: &mut [f64],
    checked: usize,
    reference: f64,
) -> bool {
    // SAFETY: `kernel_for` returns this function only when the running CPU
    // reports AVX2.
    unsafe { blocked_product_avx2::<N>(matrix, z, out, checked, reference) }
}

/// The kernel for `na = n` on this CPU.
fn kernel_for(n: usize) -> Kernel {
    macro_rules! pick {
        ($($k:literal)*) => {{
            #[cfg(target_arch = "x86_64")]
            if std::arch::is_x86_feature_detected!("avx2") {
                match n {
                    $($k => return blocked_product_avx2_checked::<$k>,)*
                    _ => {}
                }
            }
            match n {
                $($k => blocked_product::<$k>,)*
                _ => blocked_product_any,
            }
        }};
    }
    pick!(1 2 3 4 5 6 7 8 9 10 11 12)
}

/// Weights of the four RK4 stages.
const RK4_WEIGHTS: [f64; 4] = [1.0, 2.0, 2.0, 1.0];

/// Rows over the basis, flattened into two arrays.
struct FlatRows {
    /// `(start, end)` into `index`/`coef` of each row.
    spans: Vec<(usize, usize)>,
    index: Vec<usize>,
    coef: Vec<f64>,
}

impl FlatRows {
    fn new<'a>(rows: impl Iterator<Item = &'a crate::compiler::Row>) -> Self {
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
            match c.kind {
                crate::compiler::Kind::Integrator { state } => states.push((i, state)),
                k if k.is_amplifier() => components.push(i),
                _ => {}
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

/// The machine: a program, its state and mode.
pub struct Machine<'p> {
    program: &'p Program,
    options: RunOptions,
    mode: Mode,
    time: f64,
    x: Vec<f64>,
    basis: Vec<f64>,
    general: StageWise,
    folded: Option<Folded>,
    overloads: Vec<Overload>,
    overload_of: Vec<Option<usize>>,
    watch: Watch,
    channel_rows: FlatRows,
    /// Recorder channels read straight from the folded stepper, if it can.
    channel_sources: Option<Vec<Source>>,
    trace: Trace,
    stats: Stats,
    stop: Option<Stop>,
}

impl<'p> Machine<'p> {
    /// A machine in IC mode with the program patched in.
    pub fn new(program: &'p Program, options: &RunOptions, method: Method) -> Self {
        let folded = match method {
            Method::Auto => Folded::new(program, options.step),
            Method::StageWise => None,
        };
        let steps_est = (options.max_time / options.record_interval).ceil() as usize + 2;
        let channels = program.recorder.clone();
        let channel_sources = folded
            .as_ref()
            .and_then(|f| f.sources(program, &program.recorder));
        Self {
            channel_sources,
            program,
            options: options.clone(),
            mode: Mode::Ic,
            time: 0.0,
            x: program.ic.clone(),
            basis: vec![0.0; program.basis_len()],
            general: StageWise::new(program),
            folded,
            overloads: Vec::new(),
            overload_of: vec![None; program.components.len()],
            watch: Watch::new(program),
            channel_rows: FlatRows::new(
                program
                    .recorder
                    .iter()
                    .map(|&c| &program.components[c].output),
            ),
            trace: Trace {
                values: vec![Vec::with_capacity(steps_est); channels.len()],
                times: Vec::with_capacity(steps_est),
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

    /// IC mode: integrators back to their initial conditions.
    pub fn reset(&mut self) {
        self.mode = Mode::Ic;
        self.time = 0.0;
        self.x.copy_from_slice(&self.program.ic);
    }

    /// OP mode until the meters settle, the longest run ends or the board
    /// diverges; then HOLD.
    pub fn operate(&mut self) {
        self.mode = Mode::Op;
        let p = self.program;
        let h = self.options.step;
        let full_steps = ((self.options.max_time / h) * (1.0 + 1e-12)).floor() as u64;
        let remainder = self.options.max_time - full_steps as f64 * h;
        let record_every = ((self.options.record_interval / h).round() as u64).max(1);
        let window = ((self.options.settle_window / h).round() as u64).max(1);
        let can_settle = !p.meters.is_empty();
        let mut previous = vec![0.0; p.meters.len()];
        let mut current = vec![0.0; p.meters.len()];
        let mut windows_seen = 0u32;
        // Countdowns instead of `step % k`: no division in the inner loop.
        let mut to_record = 0u64;
        let mut to_window = window;
        if let Some(f) = &mut self.folded {
            f.start(&self.x);
        }
        let mut steps_done = 0.0;
        let mut step = 0u64;
        while step < full_steps {
            // The quiet steps before the next record or window end: with the
            // folded stepper, nothing but the product, the range check and
            // the update, in a tight loop. A step out of range drops to the
            // full step below, which looks closer.
            if let Some(f) = &mut self.folded {
                let quiet = to_record.min(to_window).min(full_steps - step);
                let mut done = 0;
                while done < quiet {
                    f.product(p.reference);
                    if !f.in_range(p.reference) {
                        break;
                    }
                    f.advance();
                    done += 1;
                }
                step += done;
                to_record -= done;
                to_window -= done;
                self.stats.steps += done;
                steps_done += done as f64;
                if step == full_steps {
                    break;
                }
            }
            step += 1;
            let record = to_record == 0;
            to_record = if record {
                record_every - 1
            } else {
                to_record - 1
            };
            let window_end = to_window == 0;
            if record || window_end {
                self.time = steps_done * h;
            }
            let fast_record = self.channel_sources.is_some();
            let quick = match &mut self.folded {
                Some(f) => {
                    f.product(p.reference);
                    let ok = f.in_range(p.reference);
                    if ok && record && fast_record {
                        // Record straight from the stepper.
                        self.trace.times.push(steps_done * h);
                        for (values, &src) in self
                            .trace
                            .values
                            .iter_mut()
                            .zip(self.channel_sources.iter().flatten())
                        {
                            values.push(f.value(src, p.reference));
                        }
                    }
                    if !ok || (record && !fast_record) || window_end {
                        self.time = steps_done * h;
                        f.store(&mut self.x);
                        fill_basis_from(p, &self.x, f, &mut self.basis);
                    }
                    ok
                }
                None => {
                    self.time = steps_done * h;
                    fill_basis(p, &self.x, &mut self.basis);
                    false
                }
            };
            let record_slowly = record && !(quick && fast_record);
            if (!quick || record_slowly) && !self.watch(!quick, record_slowly) {
                return self.hold();
            }
            if window_end {
                to_window = window;
                for (m, meter) in current.iter_mut().zip(&p.meters) {
                    *m = self.x[meter.state];
                }
                windows_seen += 1;
                if can_settle
                    && windows_seen > 1
                    && settled(
                        &previous,
                        &current,
                        self.options.settle_tolerance,
                        p.reference,
                    )
                {
                    self.stop = Some(Stop::Settled { at: self.time });
                    return self.hold();
                }
                std::mem::swap(&mut previous, &mut current);
            }
            to_window -= 1;
            match &mut self.folded {
                Some(f) => f.advance(),
                None => self.general.step(p, &mut self.x, h),
            }
            self.stats.steps += 1;
            steps_done += 1.0;
        }
        self.time = steps_done * h;
        if let Some(f) = &self.folded {
            f.store(&mut self.x);
        }
        if remainder > 1e-9 * h {
            self.general.step(p, &mut self.x, remainder);
            self.stats.steps += 1;
            self.time = self.options.max_time;
        }
        fill_basis(p, &self.x, &mut self.basis);
        if self.watch(true, true) {
            self.stop = Some(Stop::TimeLimit { at: self.time });
        }
        self.hold();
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
        if !v.is_finite() || v.abs() > self.options.divergence_limit {
            if self.stop.is_none() {
                let value = if v.is_finite() { v } else { f64::NAN };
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

    /// After divergence: keep states finite so no NaN reaches a reading.
    fn sanitize(&mut self) {
        for v in &mut self.x {
            if !v.is_finite() {
                *v = v.signum() * f64::MAX;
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

/// Basis from states and the folded stepper's squarer inputs.
#[inline]
fn fill_basis_from(p: &Program, x: &[f64], folded: &Folded, basis: &mut [f64]) {
    let n = x.len();
    basis[..n].copy_from_slice(x);
    basis[n] = 1.0;
    for (k, b) in basis[n + 1..].iter_mut().enumerate() {
        let e = folded.squarer_input(k);
        *b = e * e / p.reference;
    }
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
