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

/// A flight condition of McClean (1960) in its *physical* nondimensional
/// form (Eqs. 3.1 and 4.1), coefficients copied from the paper:
/// `(m_a D + z_a) α − m_a q̂ + 0.24 η = −z_a α_g`,
/// `(4.2 D + c_a) α + (i_q D + 22.9) q̂ + 0.72 η = (18.7 D − c_a) α_g`,
/// `n = n_q (q̂ − Dα)`, `(K1 + K2 D) n + (K3 + K4 D) q̂ − (1 + T D) η = 0`,
/// `α_g = a_g0 e^(−0.0115 t̂)`; `t̂ = airsec_per_s · t`.
#[derive(Debug, Clone, Copy)]
pub struct Flight {
    pub m_a: f64,
    pub z_a: f64,
    pub c_a: f64,
    pub i_q: f64,
    pub n_q: f64,
    pub t_lag: f64,
    pub a_g0: f64,
    pub airsec_per_s: f64,
}

/// Cruise, Eq. 3.1.
pub const CRUISE: Flight = Flight {
    m_a: 544.0,
    z_a: 4.90,
    c_a: 0.488,
    i_q: 1900.0,
    n_q: 2160.0,
    t_lag: 10.0,
    a_g0: 0.00208,
    airsec_per_s: 95.3,
};
/// Landing approach, Eq. 4.1.
pub const LANDING: Flight = Flight {
    m_a: 204.0,
    z_a: 4.8,
    c_a: 0.478,
    i_q: 710.0,
    n_q: 348.0,
    t_lag: 4.0,
    a_g0: -0.00517,
    airsec_per_s: 38.2,
};

/// Mean squares by Etkin's theorem, from the physical equations.
#[derive(Debug, Clone, Copy)]
pub struct PhysicalMeanSquares {
    /// `∫ n² dt̂`, g².
    pub n2: f64,
    /// `∫ q² dt̂` with q in rad/s real time, (rad/s)².
    pub q2: f64,
    /// `∫ η² dt̂`, rad².
    pub eta2: f64,
    /// `n(0+)`, g.
    pub n0: f64,
    /// `q̂(0+)`, rad/airsec.
    pub q0: f64,
}

/// The physical equations as a linear system over the state `(α, w, y,
/// α_g)`, with `i_q q̂ = w + 18.7 α_g − 4.2 α` (the moment equation
/// integrated once, so a gust step gives the jump in q̂) and `T η = K2 n +
/// K4 q̂ + y` (the autopilot integrated once). `Dα`, `n`, `η` solve a 3×3
/// linear system at every state. Returns the derivatives of `(α, w, y)` as
/// the rows of a 3×4 matrix, and the rows of `n`, `q̂`, `η`: all linear in
/// the state, `α_g` included, whatever drives `α_g`.
pub fn airplane_rows(f: Flight, k: [f64; 4]) -> (DMatrix<f64>, [DVector<f64>; 3]) {
    let [k1, k2, k3, k4] = k;
    // q̂ as a row over the state (α, w, y, α_g).
    let qrow = DVector::from_vec(vec![-4.2 / f.i_q, 1.0 / f.i_q, 0.0, 18.7 / f.i_q]);
    // Unknowns u = (Dα, n, η): M u = N x.
    let m = DMatrix::from_row_slice(
        3,
        3,
        &[f.m_a, 0.0, 0.24, f.n_q, 1.0, 0.0, 0.0, -k2, f.t_lag],
    );
    let mut nmat = DMatrix::<f64>::zeros(3, 4);
    for j in 0..4 {
        let e_a = if j == 0 { 1.0 } else { 0.0 };
        let e_y = if j == 2 { 1.0 } else { 0.0 };
        let e_g = if j == 3 { 1.0 } else { 0.0 };
        nmat[(0, j)] = -f.z_a * e_a + f.m_a * qrow[j] - f.z_a * e_g;
        nmat[(1, j)] = f.n_q * qrow[j];
        nmat[(2, j)] = k4 * qrow[j] + e_y;
    }
    let u = m.lu().solve(&nmat).expect("solvable");
    let (da, n, eta) = (
        u.row(0).transpose(),
        u.row(1).transpose(),
        u.row(2).transpose(),
    );
    let e = |j: usize| DVector::from_fn(4, |i, _| if i == j { 1.0 } else { 0.0 });
    let dw = -(e(0) * f.c_a + &qrow * 22.9 + &eta * 0.72 + e(3) * f.c_a);
    let dy = &n * k1 + &qrow * k3 - &eta;
    let mut a = DMatrix::<f64>::zeros(3, 4);
    for (r, row) in [da, dw, dy].iter().enumerate() {
        for c in 0..4 {
            a[(r, c)] = row[c];
        }
    }
    (a, [n, qrow, eta])
}

/// Solves the physical equations exactly for the exponential gust
/// (`Dα_g = −0.0115 α_g`, [`airplane_rows`] for the rest); the integral
/// squares come from the Lyapunov equation.
pub fn airplane_exact(f: Flight, k: [f64; 4]) -> PhysicalMeanSquares {
    let (rows, [n, qrow, eta]) = airplane_rows(f, k);
    let mut a = DMatrix::<f64>::zeros(4, 4);
    a.view_mut((0, 0), (3, 4)).copy_from(&rows);
    a[(3, 3)] = -0.0115;
    let x0 = DVector::from_vec(vec![0.0, 0.0, 0.0, f.a_g0]);
    PhysicalMeanSquares {
        n2: lyapunov_integral_square(&a, &x0, &n),
        q2: lyapunov_integral_square(&a, &x0, &qrow) * f.airsec_per_s * f.airsec_per_s,
        eta2: lyapunov_integral_square(&a, &x0, &eta),
        n0: n.dot(&x0),
        q0: qrow.dot(&x0),
    }
}
