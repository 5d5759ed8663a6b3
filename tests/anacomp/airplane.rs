//! The airplane board (Figs. 6–9) against an exact solution of the paper's
//! *physical* equations, computed in `exact.rs` without the board.

use anacomp::machine::board::{self, LoadedSheet};
use anacomp::machine::bookkeeping;
use anacomp::machine::engine::{self, Stop};

use crate::exact::{CRUISE, Flight, LANDING, airplane_exact};
use crate::helpers::{airplane, assert_rel, load, root};

fn sheet(name: &str) -> LoadedSheet {
    board::load_sheet(&root().join(format!("patchboards/{name}.ron"))).unwrap()
}

/// Runs the board and checks its physical mean squares against the exact
/// physical solution to 1e-6.
fn check(sheet_name: &str, flight: Flight, k: [f64; 4]) {
    let p = airplane(sheet_name, k);
    let run = engine::run(&p);
    assert!(
        run.is_valid(),
        "{sheet_name} {k:?}: {:?} {:?}",
        run.stop,
        run.overloads
    );
    let r = bookkeeping::readings(&p, &run.meters);
    let exact = airplane_exact(flight, k);
    let what = format!("{sheet_name} K = {k:?}");
    assert_rel(
        r[0].integral_square.unwrap(),
        exact.n2,
        1e-6,
        &format!("n² {what}"),
    );
    assert_rel(
        r[1].integral_square.unwrap(),
        exact.q2,
        1e-6,
        &format!("q² {what}"),
    );
    if k == [0.0; 4] {
        assert!(
            r[2].integral_square.unwrap().abs() < 1e-15,
            "no autopilot, no elevator"
        );
    } else {
        assert_rel(
            r[2].integral_square.unwrap(),
            exact.eta2,
            1e-6,
            &format!("η² {what}"),
        );
    }
}

#[test]
fn cruise_board_matches_the_physical_equations() {
    for k in [
        [0.0; 4],
        [0.44, 0.40, 250.0, 0.0],
        [0.0, 0.68, 0.0, 0.0],
        [0.04, 0.0, 0.0, 0.0],
        [0.0, 0.0, 0.0, 5000.0],
    ] {
        check("cruise", CRUISE, k);
    }
}

#[test]
fn landing_board_matches_the_physical_equations() {
    for k in [
        [0.0; 4],
        [0.30, 0.25, 170.0, 0.0],
        [0.0, 0.11, 0.0, 0.0],
        [0.25, 0.0, 0.0, 0.0],
    ] {
        check("landing", LANDING, k);
    }
}

#[test]
fn large_negative_k1_is_reported_as_diverged_not_as_a_number() {
    // K1 < −0.07 makes the airplane statically unstable (Sec. 3.3(a)).
    let p = airplane("cruise", [-0.5, 0.0, 0.0, 0.0]);
    let run = engine::run(&p);
    assert!(!run.is_valid());
    assert!(matches!(run.stop, Stop::Diverged { .. }), "{:?}", run.stop);
    assert!(run.meters.iter().all(|v| v.is_finite()));
}

#[test]
fn initial_responses_match_the_physical_equations() {
    // The paper quotes n(0+) ≈ 0.039 and q̂(0+) ≈ 2.02e-5 (cruise); the
    // physical equations give the values checked here. The landing sheet's
    // gust has the opposite sign to the paper's (see landing.ron).
    for (name, flight, sign) in [("cruise", CRUISE, 1.0), ("landing", LANDING, -1.0)] {
        let p = airplane(name, [0.0; 4]);
        let init = bookkeeping::initial_values(&p);
        let value = |v: &str| init.iter().find(|(n, _, _)| n == v).unwrap().2;
        let exact = airplane_exact(flight, [0.0; 4]);
        assert_rel(sign * value("n"), exact.n0, 1e-9, &format!("{name} n(0+)"));
        assert_rel(
            sign * value("q_hat"),
            exact.q0,
            1e-9,
            &format!("{name} q̂(0+)"),
        );
    }
    let cruise = airplane_exact(CRUISE, [0.0; 4]);
    assert!(
        (cruise.n0 - 0.0405).abs() < 5e-4 && (cruise.q0 - 2.047e-5).abs() < 1e-8,
        "{cruise:?}"
    );
}

#[test]
fn the_optimiser_finds_the_optimum_of_the_exact_solution() {
    // Landing, K3 alone: R' = ∫e_n² dτ + ∫e_η² dτ = 1000 (n̄² + η̄²) with
    // s_n = s_η = 100 V per unit and 10 airsecs per macsec. The exact
    // physical solution, scanned finely, gives the optimum independently.
    let exact = |k3: f64| {
        let e = airplane_exact(LANDING, [0.0, 0.0, k3, 0.0]);
        1000.0 * (e.n2 + e.eta2)
    };
    let (mut best_k, mut best) = (0.0, f64::INFINITY);
    for i in 0..=2000 {
        let k = 0.5 * i as f64;
        if exact(k) < best {
            (best_k, best) = (k, exact(k));
        }
    }
    let b = load(&root().join("patchboards/airplane.ron"));
    let s = sheet("landing");
    let st = anacomp::study::Study::new(&b, Some(&s), Some("R'")).unwrap();
    let (k3, r) = st.minimize_gain(&[0.0; 4], 2, (0.0, 1000.0)).unwrap();
    assert!(
        (k3 - best_k).abs() < 2.0,
        "optimum K3 {k3} vs exact {best_k}"
    );
    assert_rel(r, best, 1e-5, "R' at the optimum");
}
