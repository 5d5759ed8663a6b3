//! Eigenvalues of a real matrix with bounded work: the matrix is reduced
//! to Hessenberg form and its eigenvalues found by the Francis
//! double-shift QR iteration (EISPACK's `hqr`), working only on the rows
//! and columns not yet deflated and forming no Schur vectors. That is tens
//! of times cheaper than nalgebra's Schur decomposition, which accumulates
//! its transformations (a 250-integrator board: some ms, not a second).
//! The iteration is bounded; where it stalls it is repeated on the matrix
//! turned by a fixed orthogonal similarity (same eigenvalues, no exact
//! structure to stall on), as is nalgebra's Schur form in [`real_schur`].
//! An exactly defective matrix such as a chain of integrators (a nilpotent
//! Jordan block, whose QR shift is 0) needs its exceptional shifts.

use nalgebra::{Complex, DMatrix, DVector, Schur};

/// QR sweeps allowed per row of the matrix, on each attempt of
/// [`real_schur`].
pub const SWEEPS_PER_ROW: usize = 100;

/// QR sweeps allowed per eigenvalue in [`eigenvalues`] (EISPACK's 30),
/// with exceptional shifts after 10 and 20.
const SWEEPS_PER_EIGENVALUE: usize = 30;

/// The eigenvalues of `a` (empty for a 0×0 matrix). Where both attempts
/// stall, every eigenvalue is NaN; the callers' tests for growth and decay
/// are false on NaN, so such a matrix is reported neither stable nor
/// unstable.
pub fn eigenvalues(a: &DMatrix<f64>) -> Vec<Complex<f64>> {
    let n = a.nrows();
    if n == 0 {
        return Vec::new();
    }
    if let Some(l) = hessenberg_eigenvalues(nalgebra::linalg::Hessenberg::new(a.clone()).h()) {
        return l;
    }
    let h = reflection(n);
    let turned = nalgebra::linalg::Hessenberg::new(&h * a * &h).h();
    hessenberg_eigenvalues(turned).unwrap_or_else(|| vec![Complex::new(f64::NAN, f64::NAN); n])
}

/// The eigenvalues of the upper Hessenberg matrix `h` by the Francis
/// double-shift QR iteration, or `None` if an eigenvalue takes more than
/// [`SWEEPS_PER_EIGENVALUE`] sweeps.
fn hessenberg_eigenvalues(mut h: DMatrix<f64>) -> Option<Vec<Complex<f64>>> {
    let n = h.nrows();
    let norm: f64 = (0..n)
        .flat_map(|i| (i.saturating_sub(1)..n).map(move |j| (i, j)))
        .map(|(i, j)| h[(i, j)].abs())
        .sum();
    if !norm.is_finite() {
        return None;
    }
    let mut roots = Vec::with_capacity(n);
    let mut shift = 0.0;
    let mut hi = n;
    let mut sweeps = 0;
    while hi > 0 {
        let top = hi - 1;
        let lo = split_point(&h, top, norm);
        if lo == top {
            roots.push(Complex::new(h[(top, top)] + shift, 0.0));
            hi -= 1;
            sweeps = 0;
        } else if lo + 1 == top {
            roots.extend(two_by_two(&h, top, shift));
            hi -= 2;
            sweeps = 0;
        } else {
            if sweeps == SWEEPS_PER_EIGENVALUE {
                return None;
            }
            let mut shifts = Shifts::of(&h, top);
            if sweeps == 10 || sweeps == 20 {
                shift += shifts.exceptional(&mut h, top);
            }
            sweeps += 1;
            francis_sweep(&mut h, lo, top, shifts);
        }
    }
    Some(roots)
}

/// The first row of the active block ending at `top`: past the last
/// subdiagonal entry negligible beside its neighbours (set to 0).
fn split_point(h: &DMatrix<f64>, top: usize, norm: f64) -> usize {
    let mut l = top;
    while l > 0 {
        let mut s = h[(l - 1, l - 1)].abs() + h[(l, l)].abs();
        if s == 0.0 {
            s = norm;
        }
        if h[(l, l - 1)].abs() + s == s {
            break;
        }
        l -= 1;
    }
    l
}

/// The two eigenvalues of the trailing 2×2 block at rows `top − 1, top`,
/// plus the accumulated exceptional shift.
fn two_by_two(h: &DMatrix<f64>, top: usize, shift: f64) -> [Complex<f64>; 2] {
    let (x, y) = (h[(top, top)], h[(top - 1, top - 1)]);
    let w = h[(top, top - 1)] * h[(top - 1, top)];
    let p = 0.5 * (y - x);
    let q = p * p + w;
    let z = q.abs().sqrt();
    let x = x + shift;
    if q >= 0.0 {
        let z = p + z.copysign(p);
        let second = if z != 0.0 { x - w / z } else { x + z };
        [Complex::new(x + z, 0.0), Complex::new(second, 0.0)]
    } else {
        [Complex::new(x + p, z), Complex::new(x + p, -z)]
    }
}

/// The double shift of one sweep, as the trailing block's entries: `x`,
/// `y` its diagonal and `w` the product of its off-diagonal entries.
#[derive(Clone, Copy)]
struct Shifts {
    x: f64,
    y: f64,
    w: f64,
}

impl Shifts {
    /// The shifts from the trailing 2×2 block ending at `top`.
    fn of(h: &DMatrix<f64>, top: usize) -> Self {
        Shifts {
            x: h[(top, top)],
            y: h[(top - 1, top - 1)],
            w: h[(top, top - 1)] * h[(top - 1, top)],
        }
    }

    /// Replaces the shifts by EISPACK's exceptional ones, subtracting the
    /// current `x` from the diagonal; returns what was subtracted.
    fn exceptional(&mut self, h: &mut DMatrix<f64>, top: usize) -> f64 {
        let subtracted = self.x;
        for i in 0..=top {
            h[(i, i)] -= subtracted;
        }
        let s = h[(top, top - 1)].abs() + h[(top - 1, top - 2)].abs();
        self.x = 0.75 * s;
        self.y = self.x;
        self.w = -0.4375 * s * s;
        subtracted
    }
}

/// One implicit double-shift QR sweep on the active block `lo..=top`
/// (3×3 Householder reflections chased down the subdiagonal).
fn francis_sweep(h: &mut DMatrix<f64>, lo: usize, top: usize, shifts: Shifts) {
    let Shifts { x, y, w } = shifts;
    // The start of the sweep: the lowest row where two small subdiagonal
    // entries leave the bulge's first column decoupled.
    let mut m = top - 2;
    let (mut p, mut q, mut r);
    loop {
        let z = h[(m, m)];
        let (rr, ss) = (x - z, y - z);
        p = (rr * ss - w) / h[(m + 1, m)] + h[(m, m + 1)];
        q = h[(m + 1, m + 1)] - z - rr - ss;
        r = h[(m + 2, m + 1)];
        let s = p.abs() + q.abs() + r.abs();
        (p, q, r) = (p / s, q / s, r / s);
        if m == lo {
            break;
        }
        let u = h[(m, m - 1)].abs() * (q.abs() + r.abs());
        let v = p.abs() * (h[(m - 1, m - 1)].abs() + z.abs() + h[(m + 1, m + 1)].abs());
        if u + v == v {
            break;
        }
        m -= 1;
    }
    for i in m + 2..=top {
        h[(i, i - 2)] = 0.0;
        if i != m + 2 {
            h[(i, i - 3)] = 0.0;
        }
    }
    for k in m..top {
        let last = k + 1 == top;
        let mut scale = 1.0;
        if k != m {
            p = h[(k, k - 1)];
            q = h[(k + 1, k - 1)];
            r = if last { 0.0 } else { h[(k + 2, k - 1)] };
            scale = p.abs() + q.abs() + r.abs();
            if scale != 0.0 {
                (p, q, r) = (p / scale, q / scale, r / scale);
            }
        }
        let s = (p * p + q * q + r * r).sqrt().copysign(p);
        if s == 0.0 {
            continue;
        }
        if k == m {
            if lo != m {
                h[(k, k - 1)] = -h[(k, k - 1)];
            }
        } else {
            h[(k, k - 1)] = -s * scale;
        }
        p += s;
        let (vx, vy, vz) = (p / s, q / s, r / s);
        let (q, r) = (q / p, r / p);
        for j in k..=top {
            let mut t = h[(k, j)] + q * h[(k + 1, j)];
            if !last {
                t += r * h[(k + 2, j)];
                h[(k + 2, j)] -= t * vz;
            }
            h[(k + 1, j)] -= t * vy;
            h[(k, j)] -= t * vx;
        }
        for i in lo..=top.min(k + 3) {
            let mut t = vx * h[(i, k)] + vy * h[(i, k + 1)];
            if !last {
                t += vz * h[(i, k + 2)];
                h[(i, k + 2)] -= t * r;
            }
            h[(i, k + 1)] -= t * q;
            h[(i, k)] -= t;
        }
    }
}

/// The real Schur form `a = U T Uᵀ` (`U` orthogonal, `T` quasi-upper
/// triangular: 1×1 blocks for real eigenvalues, 2×2 for complex pairs),
/// with the same bounded work as [`eigenvalues`]; `None` where both
/// attempts stall.
pub fn real_schur(a: &DMatrix<f64>) -> Option<(DMatrix<f64>, DMatrix<f64>)> {
    let n = a.nrows();
    let limit = SWEEPS_PER_ROW * n.max(1);
    if let Some(s) = Schur::try_new(a.clone(), f64::EPSILON, limit) {
        return Some(s.unpack());
    }
    let h = reflection(n);
    let (q, t) = Schur::try_new(&h * a * &h, f64::EPSILON, limit)?.unpack();
    Some((h * q, t))
}

/// The Householder reflection `I − 2 v vᵀ / vᵀv` with `v = (1, 2, …, n)`:
/// symmetric and orthogonal, its own inverse.
fn reflection(n: usize) -> DMatrix<f64> {
    let v = DVector::from_iterator(n, (1..=n).map(|k| k as f64));
    let scale = 2.0 / v.norm_squared();
    DMatrix::identity(n, n) - &v * v.transpose() * scale
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_chain_of_integrators_has_its_eigenvalues_near_zero() {
        // The shift matrix of order 10: every eigenvalue 0, a Jordan block
        // (known only to ε^(1/10) ≈ 0.03 in floating point).
        let n = 10;
        let a = DMatrix::from_fn(n, n, |i, j| if i == j + 1 { 1.0 } else { 0.0 });
        let l = eigenvalues(&a);
        assert_eq!(l.len(), n);
        assert!(l.iter().all(|l| l.norm() < 0.1), "{l:?}");
    }

    #[test]
    fn a_rotation_and_a_decay_are_found_exactly() {
        let a = DMatrix::from_row_slice(3, 3, &[0.0, 2.0, 0.0, -2.0, 0.0, 0.0, 0.0, 0.0, -3.0]);
        let mut l = eigenvalues(&a);
        l.sort_by(|x, y| x.im.total_cmp(&y.im));
        let want = [
            Complex::new(0.0, -2.0),
            Complex::new(-3.0, 0.0),
            Complex::new(0.0, 2.0),
        ];
        for (g, w) in l.iter().zip(want) {
            assert!((g - w).norm() < 1e-12, "{g} vs {w}");
        }
    }

    /// The distance from `w` to the nearest of `got`.
    fn miss(got: &[Complex<f64>], w: Complex<f64>) -> f64 {
        got.iter()
            .map(|g| (g - w).norm())
            .fold(f64::INFINITY, f64::min)
    }

    #[test]
    fn random_matrices_agree_with_nalgebras_schur_form() {
        // An independent computation: the eigenvalues on the diagonal
        // blocks of nalgebra's Schur form, on matrices from 1×1 to 40×40.
        let mut next = crate::analysis::uniform_numbers(0x2545_f491_4f6c_dd1d);
        for n in (1..=40).step_by(3) {
            let a = DMatrix::from_fn(n, n, |_, _| next());
            let got = eigenvalues(&a);
            let want = Schur::new(a.clone()).complex_eigenvalues();
            assert_eq!(got.len(), n);
            for (mine, theirs) in [(&got[..], want.as_slice()), (want.as_slice(), &got[..])] {
                for &w in theirs {
                    let m = miss(mine, w);
                    assert!(m < 1e-9 * (1.0 + w.norm()), "n = {n}: {w} missed by {m}");
                }
            }
        }
    }

    #[test]
    fn a_companion_matrix_gives_its_polynomials_roots() {
        // (s + 1)(s + 2)(s² + 2s + 5): roots −1, −2, −1 ± 2i.
        // s⁴ + 5s³ + 13s² + 19s + 10.
        let c = [10.0, 19.0, 13.0, 5.0];
        let a = DMatrix::from_fn(4, 4, |i, j| match (i, j) {
            (3, j) => -c[j],
            (i, j) if j == i + 1 => 1.0,
            _ => 0.0,
        });
        let got = eigenvalues(&a);
        assert_eq!(got.len(), 4);
        let want = [
            Complex::new(-2.0, 0.0),
            Complex::new(-1.0, -2.0),
            Complex::new(-1.0, 0.0),
            Complex::new(-1.0, 2.0),
        ];
        for w in want {
            assert!(miss(&got, w) < 1e-12, "{w} not among {got:?}");
        }
    }

    #[test]
    fn a_ring_of_250_integrators_has_the_roots_of_its_characteristic_polynomial() {
        // ẋ_k = −x_{k−1} around a ring of n: λⁿ = (−1)ⁿ, so λ = −e^{2πik/n}.
        let n = 250;
        let a = DMatrix::from_fn(n, n, |i, j| if j == (i + n - 1) % n { -1.0 } else { 0.0 });
        let got = eigenvalues(&a);
        assert_eq!(got.len(), n);
        for g in &got {
            assert!((g.norm() - 1.0).abs() < 1e-10, "{g}");
            let phase = (-g).arg() * n as f64 / std::f64::consts::TAU;
            assert!((phase - phase.round()).abs() < 1e-8, "{g}");
        }
    }
}
