//! Linear analysis checked method by method against closed forms, and
//! against the RK4 runs of the shipped boards.

use anacomp::analysis::linear::{FrequencyModel, LinearModel, exact_physical};
use anacomp::analysis::quadrature;
use anacomp::analysis::spectrum::Spectrum;
use anacomp::machine::bookkeeping;
use anacomp::machine::engine::{self, Stop};

use crate::exact::second_order_integral_square;
use crate::helpers::{airplane, assert_rel, compile_with, fig3_path, load, run_text, small_board};

/// `y' = −y + u`, `u = u0 e^(−a t)` with `a = 0.5`, `u0 = 50` (both at 1 V
/// per unit), so `G(s) = 1/(1 + s)`. Closed forms (derived by hand):
/// - `|G(iω)|² = 1/(1 + ω²)`;
/// - with the exponential spectrum `Φ = u0²/(π(a² + ω²))`,
///   `σ² = (u0²/π) ∫₀^∞ dω/((1+ω²)(a²+ω²)) = u0²/(2a(1+a))`, which is also
///   `∫y² dt` from the Lyapunov equation of `[y, u]`;
/// - `∫₀^∞ ω²Φ_yy dω = (u0²/π)·π/(2(1+a)) = u0²/(2(1+a))`, so
///   `N0 = √(u0²/(2(1+a))) / (2πσ) = √a / (2π)`;
/// - step response `r₁(t) = 1 − e^(−t)`; response to the exponential
///   `y(t) = u0 (e^(−at) − e^(−t)) / (1 − a)`.
fn first_order_board() -> String {
    small_board(
        r#"Reference(name: "RM", polarity: Minus), Pot(name: "PIC"),
           Integrator(name: "U", inputs: [1], ic: Wired), Pot(name: "PA"), Inverter(name: "NU"),
           Integrator(name: "Y", inputs: [1, 1]),
           Squarer(name: "SQ"), Pot(name: "PM"), Integrator(name: "M", inputs: [1])"#,
        r#"("RM", "PIC.in"), ("PIC", "U.ic"), ("U", "PA.in"), ("PA", "U.in1"), ("U", "NU.in"),
           ("Y", "Y.in1"), ("NU", "Y.in2"), ("Y", "SQ.in"), ("SQ", "PM.in"), ("PM", "M.in1")"#,
        r#""PIC": 0.5, "PA": 0.5, "PM": 0.05"#,
        r#""Y""#,
        200.0,
    )
    .replace("recorder:", r#"variables: [(name: "y", at: "Y", volts_per_unit: 1.0), (name: "u", at: "U", volts_per_unit: 1.0)], meters: [(name: "y2", integrator: "M")], recorder:"#)
    .replace("max_time: 200", "max_time: 400, settle_tolerance: 1e-12")
}

const A: f64 = 0.5;
const U0: f64 = 50.0;

#[test]
fn each_method_against_the_closed_forms_of_a_first_order_lag() {
    let (p, run) = run_text(&first_order_board());
    let lin = LinearModel::extract(&p).unwrap();
    let fd = FrequencyModel::new(&p, &lin).unwrap();
    let sigma2 = U0 * U0 / (2.0 * A * (1.0 + A));
    // Modes: the lag (−1) and the generator (−a).
    let mut re: Vec<f64> = lin.eigenvalues().iter().map(|l| l.re).collect();
    re.sort_by(f64::total_cmp);
    assert!(
        (re[0] + 1.0).abs() < 1e-12 && (re[1] + A).abs() < 1e-12,
        "{re:?}"
    );
    // Transfer function.
    for w in [0.0, 0.3, 1.0, 7.0] {
        assert_rel(
            fd.transfer(0, w).norm_sqr(),
            1.0 / (1.0 + w * w),
            1e-12,
            "|G|²",
        );
    }
    // Lyapunov, frequency domain and RK4.
    assert_rel(
        exact_physical(&p, &lin).unwrap()[0],
        sigma2,
        1e-12,
        "Lyapunov",
    );
    assert_rel(
        fd.mean_square(0, &fd.exponential_spectrum()),
        sigma2,
        1e-9,
        "∫|G|²Φ",
    );
    let rk4 = bookkeeping::readings(&p, &run.meters)[0]
        .integral_square
        .unwrap();
    assert_rel(rk4, sigma2, 1e-6, "RK4");
    // Zero crossings.
    let n0 = fd.zero_crossings(0, &fd.exponential_spectrum()).unwrap();
    assert_rel(n0, A.sqrt() / (2.0 * std::f64::consts::PI), 1e-8, "N0");
    // Step response (Eq. A8) and Duhamel (Eq. 10).
    let times: Vec<f64> = (0..=200).map(|k| k as f64 * 0.05).collect();
    for (t, r) in times.iter().zip(fd.step_response(0, &times)).skip(1) {
        assert!((r - (1.0 - (-t).exp())).abs() < 1e-5, "r1({t}) = {r}");
    }
    for (t, y) in times.iter().zip(fd.exponential_response(0, &times)) {
        let exact = U0 * ((-A * t).exp() - (-t).exp()) / (1.0 - A);
        assert!((y - exact).abs() < 1e-4 * U0, "y({t}) = {y} vs {exact}");
    }
}

#[test]
fn fig3_rk4_lyapunov_and_frequency_domain_agree() {
    let b = load(&fig3_path());
    let p = compile_with(&b, &[]).unwrap();
    let run = engine::run(&p);
    let rk4 = bookkeeping::readings(&p, &run.meters)[0]
        .integral_square
        .unwrap();
    let lin = LinearModel::extract(&p).unwrap();
    let lyap = exact_physical(&p, &lin).unwrap()[0];
    let fd = FrequencyModel::new(&p, &lin).unwrap();
    let phi = fd.exponential_spectrum();
    let freq = fd.mean_square(0, &phi);
    assert_rel(rk4, lyap, 1e-6, "RK4 vs Lyapunov");
    assert_rel(freq, lyap, 1e-6, "frequency domain vs Lyapunov");
    assert_rel(
        lyap,
        second_order_integral_square(1.2, 10.0, 0.1),
        1e-10,
        "Lyapunov vs closed form",
    );
    // The paper plots the two-sided Φ = 15.9/(0.01 + ω²) (half the one-sided
    // density): the area under |G|²Φ over 0…∞ is half the mean square,
    // 239.68 beside the paper's 235.
    let half = quadrature::integrate_0_inf(
        &|w| fd.transfer(0, w).norm_sqr() * phi.density(w) / 2.0,
        0.1,
        1.0,
    );
    assert_rel(half, lyap / 2.0, 1e-8, "half area");
    assert!((phi.density(0.0) / 2.0 - 100.0 / (2.0 * std::f64::consts::PI * 0.01)).abs() < 1e-9);
}

#[test]
fn spectra_integrate_to_their_variance() {
    let exp = Spectrum::Exponential {
        amplitude: 0.00208,
        rate: 0.0115,
    };
    let dryden = Spectrum::dryden_of(&exp).unwrap();
    let vk = Spectrum::von_karman_of(&dryden).unwrap();
    // The von Kármán constant 1.339 of Eq. 11 is rounded (the exact one,
    // Γ(1/3)/(√π Γ(5/6)), is 1.33898…), so that spectrum integrates to σ²
    // only to 1.1e-5.
    for (s, tol) in [(exp, 1e-9), (dryden, 1e-9), (vk, 2e-5)] {
        let v = quadrature::integrate_0_inf(&|w| s.density(w), 0.005, 0.02);
        assert_rel(v, s.variance(), tol, s.label());
    }
    // McClean Eq. 2.18 with σ = 10 ft/s, u0 = 733 ft/s, L = 1000 ft,
    // c = 15.33 ft: λ = 2L/c = 130.4 airsecs.
    let Spectrum::Dryden { variance, scale } = dryden else {
        unreachable!()
    };
    assert!((scale - 130.43).abs() < 0.01, "{scale}");
    assert!(
        (variance.sqrt() - 10.0 / 733.0).abs() < 1e-4,
        "{}",
        variance.sqrt()
    );
}

#[test]
fn airplane_rk4_matches_lyapunov_at_the_default_step() {
    for (sheet, k) in [
        ("cruise", [0.0; 4]),
        ("cruise", [0.44, 0.40, 250.0, 0.0]),
        ("landing", [0.30, 0.25, 170.0, 0.0]),
    ] {
        let p = airplane(sheet, k);
        let run = engine::run(&p);
        let lin = LinearModel::extract(&p).unwrap();
        let exact = lin.exact_meters().unwrap();
        for (m, (v, e)) in run.meters.iter().zip(&exact).enumerate() {
            if e.abs() > 1e-12 {
                assert_rel(*v, *e, 1e-6, &format!("{sheet} {k:?} meter {m}"));
            }
        }
        // And the frequency domain with the board's exponential spectrum.
        let fd = FrequencyModel::new(&p, &lin).unwrap();
        let phys = exact_physical(&p, &lin).unwrap();
        assert_rel(
            fd.mean_square(0, &fd.exponential_spectrum()),
            phys[0],
            1e-6,
            "n² by ∫|G|²Φ",
        );
    }
}

#[test]
fn eigenvalue_unstable_settings_are_exactly_the_diverged_runs() {
    // K1 alone crosses the static-stability boundary near −0.07 (Sec. 3.3(a)).
    let mut seen = (0, 0);
    for k1 in [-0.3, -0.2, -0.15, -0.1, -0.05, 0.0, 0.2, 0.5] {
        let p = airplane("cruise", [k1, 0.0, 0.0, 0.0]);
        let unstable = LinearModel::extract(&p).unwrap().unstable_mode().is_some();
        let run = engine::run(&p);
        let diverged = matches!(run.stop, Stop::Diverged { .. });
        assert_eq!(
            unstable, diverged,
            "K1 = {k1}: unstable {unstable}, run {:?}",
            run.stop
        );
        if unstable { seen.0 += 1 } else { seen.1 += 1 }
    }
    assert!(
        seen.0 >= 2 && seen.1 >= 2,
        "the sweep crosses the boundary: {seen:?}"
    );
}

#[test]
fn a_board_with_a_squarer_in_its_dynamics_is_refused_with_its_name() {
    // x' = −x²/100: the squarer feeds the integrator, not a meter.
    let text = small_board(
        r#"Integrator(name: "X", inputs: [1], ic: Volts(50.0)), Squarer(name: "SQ")"#,
        r#"("X", "SQ.in"), ("SQ", "X.in1")"#,
        "",
        r#""X""#,
        1.0,
    );
    let (p, run) = run_text(&text);
    assert!(run.states[0] > 0.0, "the machine still runs it");
    let err = LinearModel::extract(&p).unwrap_err().to_string();
    assert!(
        err.contains("`X` feeds the board's dynamics through a squarer"),
        "{err}"
    );
}
