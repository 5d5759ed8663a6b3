//! RK4 folded for linear dynamics whose nonlinear terms are products
//! (squarers, multipliers) that feed only meters.
//!
//! For `ż = A z` one RK4 step is exactly `z ← (I + hA + (hA)²/2 + (hA)³/6 +
//! (hA)⁴/24) z`, and a meter's increment `h/6 Σ ωᵢ f(zᵢ)` is a sum of
//! products of precomputed rows times `z` at the stage states `zᵢ = Sᵢ z`.
//! So all the work of a step is one product of a precomputed matrix with
//! the augmented active state `z = [active states…, 1]`: its rows are the
//! step matrix `Φ` (next `z`, without the constant's own row), each
//! product factor's row now (for the overload check), the summer and
//! inverter outputs, the factor rows at stages 2–4, and each passive
//! state's linear increment. Same arithmetic as the stage-wise stepper,
//! folded at compile time; the tests check the two agree to rounding.
//!
//! **Held sources.** A source held over each step ([`Op::held_over_step`]:
//! a noise generator's sample) is constant through the four stages, so it
//! is one more column of `z` whose derivative is 0, like the constant:
//! `z = [active states…, 1, held sources…]`, each source's column set at
//! the start of every step. A noise-driven linear board then steps at the
//! cost of a gust-driven one, with the same samples.

use std::sync::Arc;

use nalgebra::{DMatrix, RowDVector};

use super::Stepper;
use super::kernel::{Kernel, blocked};
use crate::machine::program::{Clock, Op, Program, Row};

/// Weights of the four RK4 stages.
const RK4_WEIGHTS: [f64; 4] = [1.0, 2.0, 2.0, 1.0];

/// The folded RK4 stepper for one program and step.
pub struct Folded {
    /// States that the dynamics use (augmented with the constant, then the
    /// held sources).
    active: Vec<usize>,
    /// `(basis index, op)` of each source held over a step, in basis order.
    held: Vec<(usize, Arc<dyn Op>)>,
    /// Each held source's coming samples, where it has indexed samples.
    ahead: Vec<Ahead>,
    /// States nothing reads (meters and other end-of-chain integrators).
    passive: Vec<usize>,
    /// The matrix in [`blocked`] layout, rows of length `na = active.len()
    /// + 1 + held.len()`.
    matrix: Vec<f64>,
    /// `out = matrix · z` for this `na`.
    kernel: Kernel,
    /// `out[.. checked_end]`: the next active state, then the factor rows
    /// and summer and inverter outputs now.
    checked_end: usize,
    /// Whether the quick range check covers every amplifier (false if some
    /// summer reads a passive state or a nonlinear term).
    quick: bool,
    /// Number of distinct factor rows.
    factors: usize,
    /// `(passive position, factor a, factor b, h/6 · weight · scale)`.
    terms: Vec<ProductTerm>,
    /// `(basis index, factor a, factor b, scale)` of each product term.
    products: Vec<ProductTerm>,
    /// `(passive position, row of out)` of non-zero linear increments.
    linear: Vec<(usize, usize)>,
    /// Augmented active state.
    z: Vec<f64>,
    /// Passive states.
    p: Vec<f64>,
    /// `matrix · z`.
    out: Vec<f64>,
    /// Rows of the product (before padding to blocks of 4).
    rows: usize,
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
pub enum Source {
    /// Active state `i`.
    Active(usize),
    /// Passive state `i`.
    Passive(usize),
    /// Row `i` of the product (a summer or inverter).
    Row(usize),
    /// Product term `k` (its factors now, multiplied).
    Product(usize),
    /// Held source `k` (its sample for the step).
    Held(usize),
    /// A constant voltage (a reference supply).
    Constant(f64),
}

/// A product of two factor rows: `(basis index or passive position,
/// factor a, factor b, coefficient)`.
type ProductTerm = (usize, usize, usize, f64);

impl Folded {
    /// Builds the folded stepper for step `h`, or `None` if the board's
    /// dynamics are not linear with product terms feeding only meters.
    pub fn new(p: &Program, h: f64) -> Option<Self> {
        let n = p.n_states();
        let passive = p.passive_states();
        let active: Vec<usize> = (0..n).filter(|j| !passive.contains(j)).collect();
        let held = held_sources(p);
        let held_at: Vec<usize> = held.iter().map(|(b, _)| *b).collect();
        let aug = Augmented {
            active: &active,
            n,
            held: &held_at,
        };
        if active
            .iter()
            .any(|&j| !aug.reads_only_columns(&p.derivatives[j]))
        {
            return None;
        }
        let (factor_rows, products) = product_terms(p, &aug)?;
        let na = aug.len();
        let mut a = DMatrix::<f64>::zeros(na, na);
        for (r, &j) in active.iter().enumerate() {
            a.set_row(r, &aug.row(&p.derivatives[j]));
        }
        let (phi, stages) = rk4_maps(&a, h);
        // Row blocks: Φ without the rows of the constant and the held
        // sources; what the overload check reads (each factor row now, each
        // summer's output); the factor rows at stages 2–4; the non-zero
        // passive increments.
        let mut matrix: Vec<f64> = Vec::new();
        for r in 0..active.len() {
            matrix.extend(phi.row(r).iter());
        }
        let factor_aug: Vec<RowDVector<f64>> = factor_rows.iter().map(|r| aug.row(r)).collect();
        for l in &factor_aug {
            matrix.extend(l.iter());
        }
        let (quick, summer_rows) = summer_rows(p, &aug, &mut matrix);
        let checked_end = matrix.len() / na;
        for l in &factor_aug {
            for s in &stages[1..] {
                matrix.extend((l * s).iter());
            }
        }
        let (linear, terms) = passive_rows(p, &passive, &aug, &stages, &products, h, &mut matrix)?;
        let rows = matrix.len() / na;
        let matrix = blocked(&matrix, na);
        Some(Self {
            kernel: Kernel::best(na),
            checked_end,
            quick,
            factors: factor_rows.len(),
            terms,
            products,
            linear,
            z: vec![0.0; na],
            p: vec![0.0; passive.len()],
            out: vec![0.0; rows.div_ceil(4) * 4],
            rows,
            checked_blocks: checked_end.div_ceil(4),
            within: false,
            summer_rows,
            ahead: held.iter().map(|_| Ahead::default()).collect(),
            active,
            held,
            passive,
            matrix,
        })
    }

    /// Factor `k`'s value at the start of the step (after a product).
    #[inline]
    fn factor(&self, k: usize) -> f64 {
        self.out[self.active.len() + k]
    }

    /// The column of `z` that holds held source `k`.
    #[inline]
    fn held_column(&self, k: usize) -> usize {
        self.active.len() + 1 + k
    }

    /// Sets each held source's column to its value for the step starting
    /// at `time`.
    #[inline]
    fn hold_sources(&mut self, time: f64) {
        let first = self.active.len() + 1;
        let clock = Clock {
            time,
            step_start: time,
        };
        let sources = self.z[first..].iter_mut().zip(&self.held);
        for ((z, (_, op)), ahead) in sources.zip(&mut self.ahead) {
            *z = match op.held_index(time) {
                Some(k) => ahead.sample(&**op, k),
                None => op.eval(&[], clock),
            };
        }
    }

    /// After the product: whether the quick range check clears the step.
    #[inline]
    fn cleared(&self, reference: f64) -> bool {
        let mut ok = self.quick & self.within;
        for v in &self.p {
            ok &= v.abs() <= reference;
        }
        ok
    }

    /// The product `matrix · z` and the quick range check, the held
    /// sources' columns as they are.
    #[inline]
    fn product(&mut self, reference: f64) -> bool {
        self.within = self.kernel.product(
            &self.matrix,
            &self.z,
            &mut self.out,
            self.checked_blocks,
            reference,
        );
        self.cleared(reference)
    }

    /// Whether the board has sources held over a step (then each step
    /// sets their columns first).
    pub(super) fn holds_sources(&self) -> bool {
        !self.held.is_empty()
    }

    /// What lanes stepped together must share (all but the numbers).
    pub(super) fn lane_shape(&self) -> LaneShape {
        LaneShape {
            width: self.z.len(),
            rows: self.rows,
            active: self.active.len(),
            passive: self.p.len(),
            held: self.held.len(),
            checked_rows: (4 * self.checked_blocks).min(self.rows),
            quick: self.quick,
            factors: self.factors,
            checked_end: self.checked_end,
            linear: self.linear.clone(),
            terms: self.terms.iter().map(|&(j, a, b, _)| (j, a, b)).collect(),
        }
    }

    /// Entry `(r, i)` of the matrix (row `r < rows`, column `i < width`).
    pub(super) fn entry(&self, r: usize, i: usize) -> f64 {
        let na = self.z.len();
        self.matrix[(r / 4) * 4 * na + 4 * i + r % 4]
    }

    /// Each product term's coefficient, in [`LaneShape::terms`] order.
    pub(super) fn term_weights(&self) -> impl Iterator<Item = f64> + '_ {
        self.terms.iter().map(|t| t.3)
    }

    /// The active states (without the constant and the held sources) and
    /// the passive states, as loaded.
    pub(super) fn lane_state(&self) -> (&[f64], &[f64]) {
        (&self.z[..self.active.len()], &self.p)
    }

    /// [`Folded::lane_state`], to be written.
    pub(super) fn lane_state_mut(&mut self) -> (&mut [f64], &mut [f64]) {
        let nz = self.active.len();
        (&mut self.z[..nz], &mut self.p)
    }

    /// The held sources' values for the step starting at `time`.
    #[inline]
    pub(super) fn held_at(&mut self, time: f64) -> &[f64] {
        self.hold_sources(time);
        &self.z[self.active.len() + 1..]
    }
}

/// The structure of a folded step, all but its numbers: lanes of one
/// shape step together ([`super::lanes`]).
#[derive(Debug, Clone, PartialEq, Eq)]
pub(super) struct LaneShape {
    /// Columns of `z`: active states, the constant, held sources.
    pub width: usize,
    /// Rows of the product.
    pub rows: usize,
    /// Active states.
    pub active: usize,
    /// Passive states.
    pub passive: usize,
    /// Held sources.
    pub held: usize,
    /// The rows the quick range check reads.
    pub checked_rows: usize,
    /// Whether the quick range check covers every amplifier.
    pub quick: bool,
    /// Distinct factor rows.
    pub factors: usize,
    /// The first row of the factor rows at stages 2–4.
    pub checked_end: usize,
    /// `(passive position, row)` of each linear increment.
    pub linear: Vec<(usize, usize)>,
    /// `(passive position, factor a, factor b)` of each product term.
    pub terms: Vec<(usize, usize, usize)>,
}

/// The folded stepper of a board without held sources: the step without
/// setting their columns (chosen once, when the run starts).
pub(super) struct Unheld<'a>(pub(super) &'a mut Folded);

impl Stepper for Unheld<'_> {
    #[inline]
    fn load(&mut self, x: &[f64]) {
        self.0.load(x);
    }

    #[inline]
    fn store(&self, x: &mut [f64]) {
        self.0.store(x);
    }

    #[inline]
    fn begin(&mut self, reference: f64, _time: f64) -> bool {
        self.0.product(reference)
    }

    fn basis(&mut self, p: &Program, x: &[f64], time: f64, basis: &mut [f64]) {
        self.0.basis(p, x, time, basis);
    }

    #[inline]
    fn advance(&mut self, p: &Program, time: f64, h: f64) {
        self.0.advance(p, time, h);
    }

    fn sources(&self, p: &Program, channels: &[usize]) -> Option<Vec<Source>> {
        self.0.sources(p, channels)
    }

    #[inline]
    fn value(&self, source: Source) -> f64 {
        self.0.value(source)
    }
}

/// Samples computed ahead.
const AHEAD: usize = 32;

/// A held source's next [`AHEAD`] samples, computed together (their
/// evaluations are independent, so the processor overlaps them), from
/// index `first`; each the value [`Op::held_value`] gives it alone.
#[derive(Debug, Clone)]
struct Ahead {
    first: u64,
    len: usize,
    values: [f64; AHEAD],
}

impl Default for Ahead {
    fn default() -> Self {
        Self {
            first: 0,
            len: 0,
            values: [0.0; AHEAD],
        }
    }
}

impl Ahead {
    /// Sample `k` of `op`, computing the next ones when `k` is not held.
    #[inline]
    fn sample(&mut self, op: &dyn Op, k: u64) -> f64 {
        let at = k.wrapping_sub(self.first);
        if at < self.len as u64 {
            return self.values[at as usize];
        }
        self.first = k;
        self.len = AHEAD;
        for (j, v) in self.values.iter_mut().enumerate() {
            *v = op.held_value(k.wrapping_add(j as u64));
        }
        self.values[0]
    }
}

/// The sources held over a step ([`Op::held_over_step`]), with their basis
/// indices.
fn held_sources(p: &Program) -> Vec<(usize, Arc<dyn Op>)> {
    p.nonlinear()
        .filter(|(_, op, inputs)| op.held_over_step() && inputs.is_empty())
        .map(|(b, op, _)| (b, Arc::clone(op)))
        .collect()
}

/// Rows over the basis read as rows over the augmented active state
/// `[active states…, 1, held sources…]` (what they read of other entries
/// dropped).
struct Augmented<'a> {
    active: &'a [usize],
    /// The constant's basis index.
    n: usize,
    /// The held sources' basis indices.
    held: &'a [usize],
}

impl Augmented<'_> {
    /// The augmented state's length.
    fn len(&self) -> usize {
        self.active.len() + 1 + self.held.len()
    }

    /// The column of basis entry `b`, if it is one.
    fn column(&self, b: usize) -> Option<usize> {
        let a = self.active.len();
        if b == self.n {
            return Some(a);
        }
        if b < self.n {
            return self.active.iter().position(|&j| j == b);
        }
        self.held.iter().position(|&h| h == b).map(|k| a + 1 + k)
    }

    /// Whether the row reads only states, the constant and held sources.
    fn reads_only_columns(&self, row: &Row) -> bool {
        row.0
            .iter()
            .all(|&(b, _)| b <= self.n || self.held.contains(&b))
    }

    fn row(&self, row: &Row) -> RowDVector<f64> {
        let mut v = RowDVector::zeros(self.len());
        for &(b, c) in &row.0 {
            if let Some(i) = self.column(b) {
                v[i] += c;
            }
        }
        v
    }
}

/// Every nonlinear term but the held sources as a product of two linear
/// rows (over states, the constant and held sources): the distinct factor
/// rows and each term's factors; `None` if a term is not such a product,
/// or depends on time.
fn product_terms<'p>(p: &'p Program, aug: &Augmented) -> Option<(Vec<&'p Row>, Vec<ProductTerm>)> {
    let linear_row = |r: &Row| aug.reads_only_columns(r);
    let mut factor_rows: Vec<&Row> = Vec::new();
    let mut products = Vec::new();
    for (b, op, inputs) in p.nonlinear() {
        if aug.held.contains(&b) {
            continue;
        }
        let prod = op.product()?;
        if op.depends_on_time() || !inputs.iter().all(linear_row) {
            return None;
        }
        let fa = factor_index(&mut factor_rows, &inputs[prod.a]);
        let fb = factor_index(&mut factor_rows, &inputs[prod.b]);
        products.push((b, fa, fb, prod.scale));
    }
    Some((factor_rows, products))
}

/// RK4's step matrix for `ż = A z`, `Φ = I + hA + (hA)²/2 + (hA)³/6 +
/// (hA)⁴/24`, and its four stage maps `zᵢ = Sᵢ z`.
fn rk4_maps(a: &DMatrix<f64>, h: f64) -> (DMatrix<f64>, [DMatrix<f64>; 4]) {
    let na = a.nrows();
    let id = DMatrix::<f64>::identity(na, na);
    let ha = a * h;
    let ha2 = &ha * &ha;
    let ha3 = &ha2 * &ha;
    let ha4 = &ha3 * &ha;
    let phi = &id + &ha + &ha2 / 2.0 + &ha3 / 6.0 + &ha4 / 24.0;
    let s2 = &id + a * (h / 2.0);
    let s3 = &id + a * (h / 2.0) * &s2;
    let s4 = &id + a * h * &s3;
    (phi, [id, s2, s3, s4])
}

/// Appends each summer's and inverter's output row to `matrix`; returns
/// whether they all read only the augmented state (so the quick range
/// check covers every amplifier) and `(component, row)` of each.
fn summer_rows(p: &Program, aug: &Augmented, matrix: &mut Vec<f64>) -> (bool, Vec<(usize, usize)>) {
    let na = aug.len();
    let mut quick = true;
    let mut rows = Vec::new();
    for (ci, c) in p.components.iter().enumerate() {
        if c.amplifier && c.state.is_none() && c.term.is_none() {
            quick &= c.output.0.iter().all(|&(b, _)| aug.column(b).is_some());
            rows.push((ci, matrix.len() / na));
            matrix.extend(aug.row(&c.output).iter());
        }
    }
    (quick, rows)
}

/// `(passive position, row)` of each non-zero linear increment, and the
/// products each passive state integrates.
type PassiveRows = (Vec<(usize, usize)>, Vec<ProductTerm>);

/// Appends each passive state's non-zero linear increment over a step to
/// `matrix`; returns `(passive position, row)` of those and `(passive
/// position, factor a, factor b, h/6 · weight · scale)` of each product
/// it integrates (`None` if it reads a term that is not a product).
fn passive_rows(
    p: &Program,
    passive: &[usize],
    aug: &Augmented,
    stages: &[DMatrix<f64>; 4],
    products: &[ProductTerm],
    h: f64,
    matrix: &mut Vec<f64>,
) -> Option<PassiveRows> {
    let (na, n) = (aug.len(), aug.n);
    let mut terms = Vec::new();
    let mut linear = Vec::new();
    for (k, &j) in passive.iter().enumerate() {
        let row = &p.derivatives[j];
        let c = aug.row(row);
        if c.iter().any(|v| *v != 0.0) {
            let mut acc = RowDVector::<f64>::zeros(na);
            for (s, w) in stages.iter().zip(RK4_WEIGHTS) {
                acc += &c * s * (w * h / 6.0);
            }
            linear.push((k, matrix.len() / na));
            matrix.extend(acc.iter());
        }
        for &(b, w) in &row.0 {
            if b > n && !aug.held.contains(&b) {
                let &(_, fa, fb, scale) = products.iter().find(|t| t.0 == b)?;
                terms.push((k, fa, fb, w * h / 6.0 * scale));
            }
        }
    }
    Some((linear, terms))
}

/// The index of `row` among the distinct factor rows, adding it if new.
fn factor_index<'a>(rows: &mut Vec<&'a Row>, row: &'a Row) -> usize {
    match rows.iter().position(|r| *r == row) {
        Some(k) => k,
        None => {
            rows.push(row);
            rows.len() - 1
        }
    }
}

impl Stepper for Folded {
    fn load(&mut self, x: &[f64]) {
        for (zi, &j) in self.z.iter_mut().zip(&self.active) {
            *zi = x[j];
        }
        self.z[self.active.len()] = 1.0;
        for (pi, &j) in self.p.iter_mut().zip(&self.passive) {
            *pi = x[j];
        }
    }

    fn store(&self, x: &mut [f64]) {
        for (zi, &j) in self.z.iter().zip(&self.active) {
            x[j] = *zi;
        }
        for (pi, &j) in self.p.iter().zip(&self.passive) {
            x[j] = *pi;
        }
    }

    /// Forms `matrix · z` for the coming step, checking the amplifier rows
    /// on the way. The product checked its first blocks of rows: the next
    /// active state (the current one was checked as "next" a step ago), the
    /// factor rows and summer outputs now, and, sharing their blocks, some
    /// stage rows (a false alarm there only sends the step to the exact
    /// check).
    #[inline]
    fn begin(&mut self, reference: f64, time: f64) -> bool {
        self.hold_sources(time);
        self.product(reference)
    }

    fn basis(&mut self, _p: &Program, x: &[f64], _time: f64, basis: &mut [f64]) {
        let n = x.len();
        basis[..n].copy_from_slice(x);
        basis[n] = 1.0;
        for (k, (b, _)) in self.held.iter().enumerate() {
            basis[*b] = self.z[self.held_column(k)];
        }
        for &(b, fa, fb, scale) in &self.products {
            basis[b] = scale * self.factor(fa) * self.factor(fb);
        }
    }

    /// One folded RK4 step (after [`Stepper::begin`]).
    #[inline]
    fn advance(&mut self, _p: &Program, _time: f64, _h: f64) {
        let nz = self.active.len();
        let now = &self.out[nz..nz + self.factors];
        let later = &self.out[self.checked_end..];
        for &(j, row) in &self.linear {
            self.p[j] += self.out[row];
        }
        for &(j, a, b, w) in &self.terms {
            let (ua, ub) = (&later[3 * a..3 * a + 3], &later[3 * b..3 * b + 3]);
            self.p[j] +=
                w * (now[a] * now[b] + 2.0 * (ua[0] * ub[0] + ua[1] * ub[1]) + ua[2] * ub[2]);
        }
        for (z, o) in self.z[..nz].iter_mut().zip(&self.out[..nz]) {
            *z = *o;
        }
    }

    fn sources(&self, p: &Program, channels: &[usize]) -> Option<Vec<Source>> {
        channels
            .iter()
            .map(|&c| {
                let comp = &p.components[c];
                if let Some(state) = comp.state {
                    return self
                        .active
                        .iter()
                        .position(|&j| j == state)
                        .map(Source::Active)
                        .or_else(|| {
                            self.passive
                                .iter()
                                .position(|&j| j == state)
                                .map(Source::Passive)
                        });
                }
                if let Some(b) = comp.term {
                    if let Some(k) = self.held.iter().position(|(h, _)| *h == b) {
                        return Some(Source::Held(k));
                    }
                    return self
                        .products
                        .iter()
                        .position(|t| t.0 == b)
                        .map(Source::Product);
                }
                if let Some(&(_, r)) = self.summer_rows.iter().find(|(ci, _)| *ci == c) {
                    return Some(Source::Row(r));
                }
                // A constant (reference supply); pots are not held.
                match (comp.amplifier, comp.output.0.as_slice()) {
                    (false, [(b, v)]) if *b == p.constant() => Some(Source::Constant(*v)),
                    _ => None,
                }
            })
            .collect()
    }

    #[inline]
    fn value(&self, source: Source) -> f64 {
        match source {
            Source::Active(i) => self.z[i],
            Source::Passive(i) => self.p[i],
            Source::Row(r) => self.out[r],
            Source::Product(k) => {
                let (_, fa, fb, scale) = self.products[k];
                scale * self.factor(fa) * self.factor(fb)
            }
            Source::Held(k) => self.z[self.held_column(k)],
            Source::Constant(v) => v,
        }
    }
}
