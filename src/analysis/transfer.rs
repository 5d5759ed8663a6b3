//! The frequency response between two jacks of a linear board: the
//! transfer function `G(s) = c(sI − A)⁻¹b + d` from an injection point to
//! any component's output, from the compiled rows (`anacomp bode`).
//!
//! **What "from" means.** The input jack is *broken open and driven*: the
//! output of component FROM is replaced by an external signal `u`, so every
//! jack it fed reads `u` instead of what FROM computes. Which outputs can be
//! driven follows from what the compiled board keeps apart (every row is
//! over the basis of states, the constant and the nonlinear terms):
//!
//! - an **integrator**: its own inputs are cut and its output carries `u`
//!   (Fig. 3's gust generator `F` becomes the gust itself, as in the
//!   frequency-domain method of [`crate::analysis::linear::FrequencyModel`];
//!   an integrator inside a loop opens the loop there);
//! - a **source or nonlinear unit** with a term of its own (noise
//!   generator, ramp, function generator, limiter, …): its output is
//!   replaced by `u`;
//! - a **reference** (a constant with no inputs): replaced by `u`, when it
//!   is the board's only one (the compiled rows hold one constant for all
//!   references).
//!
//! Linear algebraic elements (pots, summers, inverters) are solved into
//! their neighbours' rows at compile time and cannot be driven alone; they
//! are refused with that reason. The output TO may be any component. Only
//! the states TO depends on enter the model (a meter's integrator is left
//! out unless TO reads it); a nonlinear element among them is refused by
//! name. Constant inputs other than a driven reference set the operating
//! point, not the small-signal response, and are left out.
//!
//! Frequencies are in rad per unit of problem time (`s = iω·k` over the
//! machine's per-macsec dynamics, `k` problem units per macsec); the gain
//! is in the variables' physical units where both jacks carry a declared
//! variable, else in volts per volt.

use nalgebra::{Complex, DMatrix, DVector};

use crate::analysis::eigen::eigenvalues;
use crate::machine::compiler::settings::resolve_name;
use crate::machine::program::{Program, Row};
use crate::machine::units;

/// Why a transfer between two jacks cannot be formed.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum TransferError {
    /// No component of this name: the role (`--from`, `--to`), the name
    /// given and the one it most likely means.
    #[error("{}", unknown_text(.role, .given, .guess.as_deref()))]
    Unknown {
        /// `--from` or `--to`.
        role: &'static str,
        /// The name given.
        given: String,
        /// The component name it most likely means.
        guess: Option<String>,
    },
    /// The input is a linear algebraic element, solved into its
    /// neighbours' rows at compile time: its name and kind.
    #[error(
        "--from {0}: a {1}'s output is solved into the rows of what it feeds when the board is compiled, so it cannot be driven alone\n    hint: drive the integrator, source or reference that feeds it"
    )]
    NotDrivable(String, &'static str),
    /// The input is a reference, but the board has others (named).
    #[error(
        "--from {0}: the board has other references ({1}), and the compiled rows hold one constant for them all\n    hint: drive an integrator or source instead"
    )]
    OtherReferences(String, String),
    /// A nonlinear element lies between the jacks: the component reading
    /// it, its kind and its name.
    #[error(
        "`{0}` reads a {1} (`{2}`) on the way to --to: the board is not linear between these jacks, so it has no frequency response"
    )]
    Nonlinear(String, &'static str, String),
}

/// The message of [`TransferError::Unknown`].
fn unknown_text(role: &str, given: &str, guess: Option<&str>) -> String {
    match guess {
        Some(g) => format!("{role} {given}: no such component; did you mean {g}?"),
        None => format!("{role} {given}: no such component on this board"),
    }
}

/// The transfer function between two jacks of a board, as a state-space
/// model over the machine's per-macsec dynamics.
#[derive(Debug, Clone)]
pub struct Transfer {
    /// The input component's name, as the board spells it.
    pub from: String,
    /// The output component's name.
    pub to: String,
    /// Dynamics of the states TO depends on, per macsec.
    a: DMatrix<f64>,
    /// Feedthrough, volts per volt.
    d: f64,
    /// `a` in Hessenberg form `Qᵀ a Q`, with `Qᵀ b` (`b` the input column)
    /// and `Qᵀ c` (`c` the output row): each frequency's solve then costs
    /// the square of the states, not the cube.
    hessenberg: (DMatrix<f64>, DVector<f64>, DVector<f64>),
    /// Output per input in the reported units for one volt per volt.
    factor: f64,
    /// The gain's unit (`V/V`, or the variables' quotient).
    pub unit: String,
    /// The input's and output's variables, if both are declared.
    pub variables: Option<(String, String)>,
    /// Problem-time units per macsec.
    pub k: f64,
    /// The problem's time unit (may be empty).
    pub problem_unit: String,
}

/// The component `given` names (exactly, else regardless of case), or the
/// refusal with the name it most likely means.
fn component(p: &Program, given: &str, role: &'static str) -> Result<usize, TransferError> {
    let names: Vec<&str> = p.components.iter().map(|c| c.name.as_str()).collect();
    let found = resolve_name(given, &names).map_err(|guess| TransferError::Unknown {
        role,
        given: given.to_string(),
        guess: guess.map(str::to_string),
    })?;
    Ok(names
        .iter()
        .position(|n| *n == found)
        .expect("a name it resolved"))
}

/// A reference: a component whose output is a non-zero constant and that
/// reads no jack.
fn is_reference(p: &Program, c: usize) -> bool {
    let comp = &p.components[c];
    comp.feeds.is_empty()
        && !comp.output.0.is_empty()
        && comp
            .output
            .0
            .iter()
            .all(|&(b, v)| b == p.constant() && v != 0.0)
}

/// The basis entry driven by `u` for input component `c`, with the factor
/// from `u` to that entry's value.
fn injection(p: &Program, c: usize) -> Result<(usize, f64), TransferError> {
    let comp = &p.components[c];
    if let Some(j) = comp.state {
        return Ok((j, 1.0));
    }
    if let Some(b) = comp.term {
        return Ok((b, 1.0));
    }
    if is_reference(p, c) {
        let others: Vec<&str> = (0..p.components.len())
            .filter(|&o| o != c && is_reference(p, o))
            .map(|o| p.components[o].name.as_str())
            .collect();
        if !others.is_empty() {
            return Err(TransferError::OtherReferences(
                comp.name.clone(),
                others.join(", "),
            ));
        }
        return Ok((p.constant(), 1.0 / comp.output.coef(p.constant())));
    }
    Err(TransferError::NotDrivable(comp.name.clone(), comp.kind))
}

/// The states `row` depends on through the dynamics (the states it reads,
/// and theirs, and so on), in order; the driven state `cut` is an input,
/// not a state. A nonlinear term other than the driven one is refused.
fn cone(
    p: &Program,
    row: &Row,
    (entry, cut): (usize, Option<usize>),
) -> Result<Vec<usize>, TransferError> {
    let n = p.n_states();
    let mut seen = vec![false; n];
    let mut todo: Vec<(usize, &Row)> = vec![(usize::MAX, row)];
    while let Some((reader, r)) = todo.pop() {
        for &(b, _) in &r.0 {
            if b == entry || b == p.constant() {
                continue;
            }
            if b > n {
                let owner = p.owner_of(b);
                let reader = if reader == usize::MAX {
                    "--to".to_string()
                } else {
                    p.components[p.state_owner[reader]].name.clone()
                };
                let c = owner.map(|o| &p.components[o]);
                return Err(TransferError::Nonlinear(
                    reader,
                    c.map_or("nonlinear element", |c| c.kind),
                    c.map_or(String::new(), |c| c.name.clone()),
                ));
            }
            if Some(b) != cut && !seen[b] {
                seen[b] = true;
                todo.push((b, &p.derivatives[b]));
            }
        }
    }
    Ok((0..n).filter(|&j| seen[j]).collect())
}

/// The solution `y` of `(s I − h) y = b` for an upper Hessenberg `h`, by
/// Gaussian elimination with partial pivoting between each pair of rows
/// the subdiagonal joins (O(n²)), or `None` where a pivot is 0 or the
/// solution is not finite (`s` an eigenvalue of `h`).
fn hessenberg_solve(
    h: &DMatrix<f64>,
    s: Complex<f64>,
    b: &DVector<f64>,
) -> Option<Vec<Complex<f64>>> {
    let n = h.nrows();
    let mut m: Vec<Vec<Complex<f64>>> = (0..n)
        .map(|r| {
            (0..n)
                .map(|c| {
                    let diag = if r == c { s } else { Complex::new(0.0, 0.0) };
                    diag - Complex::new(h[(r, c)], 0.0)
                })
                .collect()
        })
        .collect();
    let mut y: Vec<Complex<f64>> = b.iter().map(|&v| Complex::new(v, 0.0)).collect();
    for k in 0..n.saturating_sub(1) {
        if m[k + 1][k].norm() > m[k][k].norm() {
            m.swap(k, k + 1);
            y.swap(k, k + 1);
        }
        if m[k][k].norm() == 0.0 {
            return None;
        }
        let f = m[k + 1][k] / m[k][k];
        let (upper, lower) = m.split_at_mut(k + 1);
        for (l, u) in lower[0][k..].iter_mut().zip(&upper[k][k..]) {
            *l -= f * u;
        }
        y[k + 1] = y[k + 1] - f * y[k];
    }
    for k in (0..n).rev() {
        let tail: Complex<f64> = (k + 1..n).map(|c| m[k][c] * y[c]).sum();
        y[k] = (y[k] - tail) / m[k][k];
    }
    y.iter().all(|v| v.is_finite()).then_some(y)
}

/// `row` over `states` and its coefficient of the driven entry.
fn split(row: &Row, states: &[usize], entry: usize) -> (DVector<f64>, f64) {
    let mut v = DVector::zeros(states.len());
    let mut d = 0.0;
    for &(b, c) in &row.0 {
        if b == entry {
            d += c;
        } else if let Some(i) = states.iter().position(|&j| j == b) {
            v[i] += c;
        }
    }
    (v, d)
}

/// Where a transfer's poles lie ([`Transfer::steadiness`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Steadiness {
    /// Every pole left of the imaginary axis: `G(iω)` is the steady response.
    Stable,
    /// A pole on the imaginary axis (an integrator between the jacks, an
    /// undamped loop) and none right of it.
    Marginal,
    /// A pole right of the imaginary axis.
    Unstable,
}

impl Transfer {
    /// The transfer from component `from` (driven, as the module says) to
    /// component `to`'s output, both named as the board spells them
    /// (regardless of case).
    pub fn between(p: &Program, from: &str, to: &str) -> Result<Self, TransferError> {
        let f = component(p, from, "--from")?;
        let t = component(p, to, "--to")?;
        let (entry, scale) = injection(p, f)?;
        let cut = p.components[f].state;
        let out = &p.components[t].output;
        let states = cone(p, out, (entry, cut))?;
        let m = states.len();
        let mut a = DMatrix::zeros(m, m);
        let mut b = DVector::zeros(m);
        for (r, &j) in states.iter().enumerate() {
            let (row, d) = split(&p.derivatives[j], &states, entry);
            a.set_row(r, &row.transpose());
            b[r] = d * scale;
        }
        let (c, d) = split(out, &states, entry);
        let (factor, unit, variables) = match (p.variable_at(f), p.variable_at(t)) {
            (Some(vf), Some(vt)) => (
                vf.volts_per_unit / vt.volts_per_unit,
                units::unit(&[(vt.unit.as_str(), 1), (vf.unit.as_str(), -1)]),
                Some((vf.name.clone(), vt.name.clone())),
            ),
            _ => (1.0, "V/V".to_string(), None),
        };
        // (nalgebra's Hessenberg form of an empty matrix panics.)
        let hessenberg = if m == 0 {
            (a.clone(), b, c)
        } else {
            let (q, h) = nalgebra::linalg::Hessenberg::new(a.clone()).unpack();
            (h, q.tr_mul(&b), q.tr_mul(&c))
        };
        Ok(Self {
            from: p.components[f].name.clone(),
            to: p.components[t].name.clone(),
            a,
            d: d * scale,
            hessenberg,
            factor,
            unit,
            variables,
            k: p.time.problem_per_macsec,
            problem_unit: p.time.problem_unit.clone(),
        })
    }

    /// `G(iω)` at `omega` rad per unit problem time, in [`Transfer::unit`];
    /// NaN where `iω` is an eigenvalue of the dynamics.
    pub fn response(&self, omega: f64) -> Complex<f64> {
        let n = self.a.nrows();
        if n == 0 {
            // The output reads the driven jack through no dynamics (nalgebra's
            // LU of an empty matrix would underflow an index).
            return Complex::new(self.d * self.factor, 0.0);
        }
        let s = Complex::new(0.0, omega * self.k);
        let (h, hb, hc) = &self.hessenberg;
        let Some(y) = hessenberg_solve(h, s, hb) else {
            return Complex::new(f64::NAN, f64::NAN);
        };
        let g: Complex<f64> = hc
            .iter()
            .zip(y.iter())
            .map(|(ci, yi)| yi * *ci)
            .sum::<Complex<f64>>()
            + self.d;
        g * self.factor
    }

    /// The eigenvalues of the dynamics between the jacks, per unit problem
    /// time.
    pub fn poles(&self) -> Vec<Complex<f64>> {
        if self.a.nrows() == 0 {
            return Vec::new();
        }
        eigenvalues(&self.a).iter().map(|l| l / self.k).collect()
    }

    /// Where the poles lie: on or right of the imaginary axis, `G(iω)` is
    /// the transfer function, not a response the board settles into. A
    /// pole counts as on the axis when its real part is within 1e-9 of the
    /// dynamics' norm (an integrator's pole is exactly 0).
    pub fn steadiness(&self) -> Steadiness {
        let tol = 1e-9 * self.a.amax() / self.k;
        let poles = self.poles();
        if poles.iter().any(|l| l.re > tol) {
            Steadiness::Unstable
        } else if poles.iter().any(|l| l.re >= -tol) {
            Steadiness::Marginal
        } else {
            Steadiness::Stable
        }
    }

    /// A frequency range for the response, rad per unit problem time: from
    /// a decade below the slowest pole's whole decade to a decade above the
    /// fastest's (0.01 to 100 for poles of size 1, and with no poles).
    pub fn default_range(&self) -> (f64, f64) {
        let sizes: Vec<f64> = self
            .poles()
            .iter()
            .map(|l| l.norm())
            .filter(|m| *m > 0.0 && m.is_finite())
            .collect();
        let lo = sizes.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = sizes.iter().copied().fold(0.0, f64::max);
        if sizes.is_empty() {
            return (0.01, 100.0);
        }
        (
            10f64.powf(lo.log10().floor() - 2.0),
            10f64.powf(hi.log10().ceil() + 2.0),
        )
    }
}

/// One point of a frequency response.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Point {
    /// Frequency, rad per unit problem time.
    pub omega: f64,
    /// `|G(iω)|`, in the transfer's unit.
    pub gain: f64,
    /// `arg G(iω)` in degrees, unwrapped along the frequencies (the first
    /// within ±180°).
    pub phase: f64,
}

/// The response at `points` frequencies spaced evenly in `log ω` over
/// `(low, high)` (both positive, `low < high`, `points ≥ 2`), the phase
/// unwrapped from the lowest frequency.
pub fn sweep(t: &Transfer, (low, high): (f64, f64), points: usize) -> Vec<Point> {
    let (l0, l1) = (low.log10(), high.log10());
    let mut last: Option<f64> = None;
    (0..points)
        .map(|i| {
            let omega = 10f64.powf(l0 + (l1 - l0) * i as f64 / (points - 1) as f64);
            let g = t.response(omega);
            let mut phase = g.arg().to_degrees();
            if let Some(prev) = last.filter(|p| p.is_finite()) {
                phase -= 360.0 * ((phase - prev) / 360.0).round();
            }
            last = Some(phase);
            Point {
                omega,
                gain: g.norm(),
                phase,
            }
        })
        .collect()
}

/// The largest gain of a response: the grid's largest point refined by
/// Brent's method in `log ω` between its neighbours (to 10⁻¹⁰ of a decade),
/// or the grid's point itself where it lies on an end of the grid; the
/// phase there unwrapped against the grid's. `None` if no point has a
/// finite gain.
pub fn peak(t: &Transfer, points: &[Point]) -> Option<Point> {
    let (k, best) = points
        .iter()
        .enumerate()
        .filter(|(_, q)| q.gain.is_finite())
        .max_by(|a, b| a.1.gain.total_cmp(&b.1.gain))?;
    if k == 0 || k + 1 == points.len() {
        return Some(*best);
    }
    let (lo, hi) = (points[k - 1].omega.log10(), points[k + 1].omega.log10());
    let f = |x: f64| Some(-t.response(10f64.powf(x)).norm());
    let m = crate::analysis::minimize::minimize(&f, lo, hi, 5, 1e-10)?;
    let omega = 10f64.powf(m.x);
    let mut phase = t.response(omega).arg().to_degrees();
    phase -= 360.0 * ((phase - best.phase) / 360.0).round();
    Some(Point {
        omega,
        gain: -m.value,
        phase,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_hessenberg_solve_agrees_with_a_dense_solve() {
        // A random 30×30 system against nalgebra's LU of `s I − a` itself,
        // at frequencies from 0.01 to 100.
        let mut next = crate::analysis::uniform_numbers(0x9e37_79b9_7f4a_7c15);
        let n = 30;
        let a = DMatrix::from_fn(n, n, |_, _| next());
        let b = DVector::from_fn(n, |_, _| next());
        let (q, h) = nalgebra::linalg::Hessenberg::new(a.clone()).unpack();
        let qb = q.tr_mul(&b);
        for omega in [0.01, 0.3, 1.0, 7.0, 100.0] {
            let s = Complex::new(0.0, omega);
            let y = hessenberg_solve(&h, s, &qb).expect("regular");
            let x: Vec<Complex<f64>> = (0..n)
                .map(|r| (0..n).map(|k| y[k] * q[(r, k)]).sum())
                .collect();
            let m = DMatrix::from_fn(n, n, |r, c| {
                let diag = if r == c { s } else { Complex::new(0.0, 0.0) };
                diag - Complex::new(a[(r, c)], 0.0)
            });
            let want = m.lu().solve(&b.map(|v| Complex::new(v, 0.0))).unwrap();
            for (g, w) in x.iter().zip(want.iter()) {
                assert!(
                    (g - w).norm() <= 1e-10 * (1.0 + w.norm()),
                    "ω = {omega}: {g} vs {w}"
                );
            }
        }
    }
}
