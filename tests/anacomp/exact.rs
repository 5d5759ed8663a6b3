//! Reference solutions computed independently of the emulator: closed forms
//! and a Lyapunov solve by Kronecker products. Nothing here touches a board.

use nalgebra::{Complex, DMatrix, DVector};

/// `x'' + c x' + x = amp · e^(−decay·t)`, `x(0) = x'(0) = 0`, `0 < c < 2`:
/// the response as a sum of complex exponentials `Σ cₖ e^(λₖ t)`.
///
/// Particular part `P e^(−a t)` with `P = amp / (a² − c a + 1)`; homogeneous
/// roots `λ = −c/2 ± iω`, `ω = √(1 − c²/4)`; the coefficient `D = p + iq` of
/// `e^(λt)` (and its conjugate) follows from `x(0) = 0`: `p = −P/2`, and
/// `x'(0) = 0`: `−aP + 2 Re(Dλ) = 0`, so `q = (P c/4 − a P/2)/ω`.
pub fn second_order_terms(c: f64, amp: f64, decay: f64) -> Vec<(Complex<f64>, Complex<f64>)> {
    assert!(
        c > 0.0 && c < 2.0,
        "closed form written for the underdamped case"
    );
    let p_amp = amp / (decay * decay - c * decay + 1.0);
    let w = (1.0 - c * c / 4.0).sqrt();
    let lam = Complex::new(-c / 2.0, w);
    let d = Complex::new(-p_amp / 2.0, (p_amp * c / 4.0 - decay * p_amp / 2.0) / w);
    vec![
        (Complex::new(p_amp, 0.0), Complex::new(-decay, 0.0)),
        (d, lam),
        (d.conj(), lam.conj()),
    ]
}

/// `x(t)` from the closed form.
pub fn second_order_x(c: f64, amp: f64, decay: f64, t: f64) -> f64 {
    second_order_terms(c, amp, decay)
        .iter()
        .map(|(k, l)| k * (l * t).exp())
        .sum::<Complex<f64>>()
        .re
}

/// `∫₀^∞ x² dt` in closed form: `Σⱼₖ cⱼ cₖ / (−(λⱼ + λₖ))`.
pub fn second_order_integral_square(c: f64, amp: f64, decay: f64) -> f64 {
    let terms = second_order_terms(c, amp, decay);
    let mut s = Complex::new(0.0, 0.0);
    for (cj, lj) in &terms {
        for (ck, lk) in &terms {
            s += cj * ck / (-(lj + lk));
        }
    }
    s.re
}

/// `∫₀^∞ (c·z)² dt` for `ż = A z`, `z(0) = z0`, by the Lyapunov equation
/// `Aᵀ P + P A = −cᵀc` solved as `(I⊗Aᵀ + Aᵀ⊗I) vec(P) = −vec(cᵀc)`.
pub fn lyapunov_integral_square(a: &DMatrix<f64>, z0: &DVector<f64>, c: &DVector<f64>) -> f64 {
    let n = a.nrows();
    let id = DMatrix::<f64>::identity(n, n);
    let at = a.transpose();
    let k = id.kronecker(&at) + at.kronecker(&id);
    let q = c * c.transpose();
    let rhs = -DVector::from_column_slice(q.as_slice());
    let p = k.lu().solve(&rhs).expect("stable system");
    let p = DMatrix::from_column_slice(n, n, p.as_slice());
    (z0.transpose() * p * z0)[(0, 0)]
}

/// The Fig. 3 system in physical form: state `(x, x', f)`.
pub fn fig3_physical(c: f64) -> (DMatrix<f64>, DVector<f64>) {
    let a = DMatrix::from_row_slice(3, 3, &[0.0, 1.0, 0.0, -1.0, -c, 1.0, 0.0, 0.0, -0.1]);
    (a, DVector::from_vec(vec![0.0, 0.0, 10.0]))
}

#[test]
fn closed_form_and_lyapunov_agree_on_fig3() {
    let closed = second_order_integral_square(1.2, 10.0, 0.1);
    let (a, z0) = fig3_physical(1.2);
    let lyap = lyapunov_integral_square(&a, &z0, &DVector::from_vec(vec![1.0, 0.0, 0.0]));
    assert!((closed - lyap).abs() < 1e-9 * closed, "{closed} vs {lyap}");
    // The closed form satisfies its own initial conditions.
    assert!(second_order_x(1.2, 10.0, 0.1, 0.0).abs() < 1e-12);
}
