//! Eigenvalues of a real matrix with bounded work. nalgebra's Schur
//! decomposition, asked for no limit, iterates for ever on an exactly
//! defective matrix such as a chain of integrators (a nilpotent Jordan
//! block: its QR shift is 0 and each sweep only permutes the matrix). Here
//! the iteration is bounded and, where it stalls, repeated on the matrix
//! turned by a fixed orthogonal similarity (same eigenvalues, no exact
//! structure to stall on).

use nalgebra::{Complex, DMatrix, DVector, Schur};

/// QR sweeps allowed per row of the matrix, on each attempt.
pub const SWEEPS_PER_ROW: usize = 100;

/// The eigenvalues of `a` (empty for a 0×0 matrix). Where both attempts
/// stall, every eigenvalue is NaN; the callers' tests for growth and decay
/// are false on NaN, so such a matrix is reported neither stable nor
/// unstable.
pub fn eigenvalues(a: &DMatrix<f64>) -> Vec<Complex<f64>> {
    let n = a.nrows();
    if n == 0 {
        return Vec::new();
    }
    let limit = SWEEPS_PER_ROW * n;
    let schur = |m: DMatrix<f64>| Schur::try_new(m, f64::EPSILON, limit);
    if let Some(s) = schur(a.clone()) {
        return s.complex_eigenvalues().iter().copied().collect();
    }
    let h = reflection(n);
    match schur(&h * a * &h) {
        Some(s) => s.complex_eigenvalues().iter().copied().collect(),
        None => vec![Complex::new(f64::NAN, f64::NAN); n],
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
}
