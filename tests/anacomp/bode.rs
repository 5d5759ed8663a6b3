//! `anacomp bode` and `analysis::transfer`: the frequency response between
//! two jacks against the frequency-domain model of the linear analysis
//! (Fig. 3, the airplane) and against transfer functions in closed form
//! (a first-order lag driven by a noise generator, the second-order filter
//! example driven by its reference).

use std::path::Path;

use assert_cmd::Command;
use nalgebra::Complex;

use anacomp::analysis::linear::{FrequencyModel, LinearModel};
use anacomp::analysis::transfer::{Transfer, TransferError, peak, sweep};
use anacomp::present::table;

use crate::helpers::{airplane, assert_rel, compile_with, fig3_path, load, root};

/// The frequencies of a test: 0.01 to 100 in 61 steps.
fn omegas() -> Vec<f64> {
    (0..=60)
        .map(|i| 10f64.powf(-2.0 + i as f64 / 15.0))
        .collect()
}

/// `(ω, gain, phase in degrees)` of every row of a `bode` CSV written by
/// the binary for `args`.
fn bode_csv(board: &Path, args: &[&str]) -> Vec<(f64, f64, f64)> {
    let dir = tempfile::tempdir().unwrap();
    Command::cargo_bin("anacomp")
        .unwrap()
        .arg("bode")
        .arg(board)
        .args(args)
        .args(["--out", dir.path().to_str().unwrap(), "--name", "r"])
        .assert()
        .success();
    let text = std::fs::read_to_string(dir.path().join("r.csv")).unwrap();
    table::read(&text)
        .into_iter()
        .skip(1)
        .map(|(_, row)| {
            let v = |i: usize| row[i].parse::<f64>().unwrap();
            (v(0), v(2), v(4))
        })
        .collect()
}

/// `a` and `b` in degrees agree to `tol` modulo 360°.
fn assert_phase(a: f64, b: f64, tol: f64, what: &str) {
    let d = (a - b) - 360.0 * ((a - b) / 360.0).round();
    assert!(d.abs() <= tol, "{what}: phase {a} vs {b}");
}

#[test]
fn bode_on_fig3_agrees_with_the_frequency_model_to_1e_9() {
    let p = compile_with(&load(&fig3_path()), &[]).unwrap();
    let lin = LinearModel::extract(&p).unwrap();
    let fd = FrequencyModel::new(&p, &lin).unwrap();
    let t = Transfer::between(&p, "F", "X").unwrap();
    for w in omegas() {
        let (g, want) = (t.response(w), fd.transfer(0, w));
        assert!(
            (g - want).norm() <= 1e-12 * want.norm(),
            "G(i{w}): {g} vs {want}"
        );
    }
    let rows = bode_csv(
        &fig3_path(),
        &["--from", "F", "--to", "X", "--points", "81"],
    );
    assert_eq!(rows.len(), 81);
    for (w, gain, phase) in rows {
        let want = fd.transfer(0, w);
        assert_rel(gain, want.norm(), 1e-9, &format!("|G(i{w})|"));
        assert_phase(
            phase,
            want.arg().to_degrees(),
            1e-7,
            &format!("arg G(i{w})"),
        );
    }
}

#[test]
fn every_airplane_meter_agrees_with_the_frequency_model_in_problem_time() {
    // The airplane's time scale is not 1: ω is in rad per airsec.
    let p = airplane("cruise", [0.3, 0.0, 300.0, 0.0]);
    assert_ne!(p.time.problem_per_macsec, 1.0);
    let lin = LinearModel::extract(&p).unwrap();
    let fd = FrequencyModel::new(&p, &lin).unwrap();
    let gust = p
        .variables
        .iter()
        .find(|v| v.name == fd.input_name)
        .unwrap();
    let gust = &p.components[gust.at].name;
    for (i, m) in p.meters.iter().enumerate() {
        let at = &p.components[p.variables[m.variable].at].name;
        let t = Transfer::between(&p, gust, at).unwrap();
        for w in omegas() {
            let (g, want) = (t.response(w), fd.transfer(i, w));
            assert!(
                (g - want).norm() <= 1e-9 * want.norm(),
                "{}: G(i{w}) {g} vs {want}",
                m.name
            );
        }
    }
}

#[test]
fn a_lag_driven_by_a_noise_generator_is_one_over_one_plus_s_t() {
    // y' = (u − y)/T, T = 1 s: G = 1/(1 + iωT).
    let board = root().join("patchboards/examples/noise_filter.ron");
    for (w, gain, phase) in bode_csv(&board, &["--from", "N", "--to", "Y", "--omega", "0.01:100"]) {
        let want = Complex::new(1.0, 0.0) / Complex::new(1.0, w);
        assert_rel(gain, want.norm(), 1e-9, &format!("|G(i{w})|"));
        assert_phase(
            phase,
            want.arg().to_degrees(),
            1e-7,
            &format!("arg G(i{w})"),
        );
    }
}

#[test]
fn the_second_order_filter_example_is_its_closed_form() {
    // H(s) = 4/(s² + 1.2s + 4), driven at its one reference.
    let board = root().join("patchboards/examples/second_order_filter.ron");
    let p = compile_with(&load(&board), &[]).unwrap();
    let t = Transfer::between(&p, "IN", "X").unwrap();
    let points = sweep(&t, (0.01, 100.0), 201);
    let mut previous = 0.0;
    for q in &points {
        let w = q.omega;
        let want = Complex::new(4.0, 0.0) / Complex::new(4.0 - w * w, 1.2 * w);
        assert_rel(q.gain, want.norm(), 1e-12, &format!("|H(i{w})|"));
        // Unwrapped: falls continuously from 0 towards −180°.
        assert!(q.phase <= previous + 1e-12 && q.phase > -180.0, "{q:?}");
        assert_phase(
            q.phase,
            want.arg().to_degrees(),
            1e-9,
            &format!("arg H(i{w})"),
        );
        previous = q.phase;
    }
    // The resonance: |H| = 1/(2ζ√(1−ζ²)) at ω0√(1−2ζ²).
    let top = peak(&t, &points).unwrap();
    let zeta: f64 = 0.3;
    assert_rel(
        top.omega,
        2.0 * (1.0 - 2.0 * zeta * zeta).sqrt(),
        1e-6,
        "peak ω",
    );
    assert_rel(
        top.gain,
        1.0 / (2.0 * zeta * (1.0 - zeta * zeta).sqrt()),
        1e-12,
        "peak |H|",
    );
}

#[test]
fn bode_refuses_a_nonlinear_path_by_name_and_an_unknown_jack_with_a_guess() {
    let p = compile_with(&load(&fig3_path()), &[]).unwrap();
    let e = Transfer::between(&p, "F", "M").unwrap_err();
    assert!(
        matches!(&e, TransferError::Nonlinear(_, "squarer", n) if n == "SQ"),
        "{e}"
    );
    let e = Transfer::between(&p, "F", "Xx").unwrap_err();
    assert!(e.to_string().contains("did you mean X?"), "{e}");
    let e = Transfer::between(&p, "P_DAMP", "X").unwrap_err();
    assert!(matches!(e, TransferError::NotDrivable(_, "pot")), "{e}");
    let run = |to: &str| {
        Command::cargo_bin("anacomp")
            .unwrap()
            .args([
                "bode",
                fig3_path().to_str().unwrap(),
                "--from",
                "F",
                "--to",
                to,
            ])
            .assert()
    };
    run("M")
        .code(1)
        .stderr(predicates::str::contains("squarer (`SQ`)"));
    run("Xx")
        .code(2)
        .stderr(predicates::str::contains("did you mean X?"));
}

#[test]
fn a_transfer_through_no_dynamics_is_its_wiring_alone() {
    // In the harmonic oscillator NX inverts X: from X to X is 1 at 0°, from X
    // to NX is 1 at 180°, at every frequency (a transfer with no states; it
    // used to panic inside the LU of an empty matrix).
    let board = root().join("patchboards/examples/harmonic_oscillator.ron");
    for (to, phase) in [("X", 0.0), ("NX", 180.0)] {
        let rows = bode_csv(&board, &["--from", "X", "--to", to]);
        assert!(!rows.is_empty());
        for (w, gain, ph) in rows {
            assert!((gain - 1.0).abs() < 1e-12, "X→{to} at ω {w}: gain {gain}");
            assert_phase(ph, phase, 1e-9, &format!("X→{to} at ω {w}"));
        }
    }
}

#[test]
fn the_poles_line_and_the_banner_tell_an_integrator_from_an_unstable_loop() {
    // X → V of the harmonic oscillator is V = ∫X: one pole at exactly 0.
    // D → U with U' = U − D (U reading its own inverse) has a pole at +1.
    // The filter's poles are −0.6 ± 1.908i. The text's poles line and the
    // chart's banner say each in one phrase, or nothing where it is stable.
    let dir = tempfile::tempdir().unwrap();
    let unstable = dir.path().join("unstable.ron");
    std::fs::write(
        &unstable,
        r#"Board(
    title: "U' = U - D",
    machine: (step: 0.01, max_time: 1.0),
    components: [
        Integrator(name: "D", inputs: [1]),
        Integrator(name: "U", inputs: [1, 1]),
        Inverter(name: "NU"),
    ],
    wires: [("U", "D.in1"), ("NU", "U.in1"), ("D", "U.in2"), ("U", "NU.in")],
)"#,
    )
    .unwrap();
    let examples = root().join("patchboards/examples");
    let cases = [
        (
            examples.join("harmonic_oscillator.ron"),
            "X",
            "V",
            vec![0.0],
            Some("a pole on the imaginary axis"),
        ),
        (
            unstable,
            "D",
            "U",
            vec![1.0],
            Some("unstable between these jacks"),
        ),
        (
            examples.join("second_order_filter.ron"),
            "IN",
            "X",
            vec![-0.6, -0.6],
            None,
        ),
    ];
    for (board, from, to, re, phrase) in cases {
        let p = compile_with(&load(&board), &[]).unwrap();
        let t = Transfer::between(&p, from, to).unwrap();
        let poles: Vec<f64> = t.poles().iter().map(|l| l.re).collect();
        assert_eq!(poles.len(), re.len(), "{from} → {to}: {poles:?}");
        for (got, want) in poles.iter().zip(&re) {
            assert!((got - want).abs() < 1e-9, "{from} → {to}: poles {poles:?}");
        }
        let why = anacomp::present::bode::no_steady_response(&t);
        assert_eq!(why.is_some(), phrase.is_some(), "{from} → {to}: {why:?}");
        let points = sweep(&t, (0.1, 10.0), 11);
        let line = anacomp::present::bode::text(&t, &points)
            .lines()
            .find(|l| l.starts_with("poles"))
            .unwrap()
            .to_string();
        let chart = anacomp::present::bode::chart(&t, &points, String::new(), String::new());
        match (phrase, why) {
            (Some(phrase), Some(why)) => {
                assert!(why.starts_with(phrase), "{why}");
                assert!(line.ends_with(&format!("({why})")), "{line}");
                assert_eq!(chart.banner.unwrap().0, why);
            }
            _ => {
                assert!(!line.contains('('), "{line}");
                assert!(chart.banner.is_none());
            }
        }
    }
}
