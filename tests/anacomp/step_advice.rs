//! Step advice: the error RK4 makes on each mode over its life, against the
//! RK4 factor raised to the run's steps and against a run of the machine;
//! the step it names, checked by running at it; `run --step-check` against
//! two runs made here.

use std::f64::consts::PI;

use assert_cmd::Command;
use nalgebra::Complex;

use anacomp::analysis::linear::Stability;
use anacomp::analysis::step_advice::{self, ACCURACY};
use anacomp::machine::engine::{self, RunRequest};

use crate::helpers::{compile_text, root};

fn anacomp() -> Command {
    Command::cargo_bin("anacomp").unwrap()
}

/// x'' = −x at 50 V per unit, 100 cycles: X = 50 cos τ, V = 50 sin τ
/// (V = −∫ −X: the inverter's output feeds V's inverting input).
fn oscillator(step: f64) -> String {
    format!(
        r#"Board(
    title: "Harmonic oscillator",
    machine: (step: {step}, max_time: {}, record_interval: {step}),
    time: (problem_per_macsec: 1.0, problem_unit: "s", real_seconds_per_macsec: 1.0),
    components: [
        Integrator(name: "X", inputs: [1], ic: Volts(50.0)),
        Integrator(name: "V", inputs: [1]),
        Inverter(name: "NX"),
    ],
    wires: [("V", "X.in1"), ("X", "NX.in"), ("NX", "V.in1")],
    pots: {{}},
    variables: [(name: "x", unit: "", at: "X", volts_per_unit: 50.0)],
    recorder: ["X", "V"],
)"#,
        200.0 * PI
    )
}

/// RK4's factor over one step of y' = λy.
fn factor(z: Complex<f64>) -> Complex<f64> {
    1.0 + z + z * z / 2.0 + z * z * z / 6.0 + z * z * z * z / 24.0
}

#[test]
fn the_life_error_of_an_undamped_mode_is_rk4_raised_to_the_run() {
    for h in [0.5, 0.1, 0.02] {
        let n = (200.0 * PI / h).round();
        let z = Complex::new(0.0, h);
        // (R(z)·e^{−z})^N − 1: the mode's complex amplitude error.
        let direct = ((factor(z) * (-z).exp()).powf(n) - 1.0).norm();
        let predicted = step_advice::life_error(Complex::new(0.0, 1.0), h, n);
        assert!(
            (predicted - direct).abs() <= 1e-6 * direct,
            "h = {h}: {predicted} vs {direct}"
        );
    }
}

#[test]
fn the_life_error_of_a_decaying_mode_peaks_at_one_time_constant() {
    // y' = −y at h = 0.2: the error |R^n − e^{−nh}| over n, its largest
    // against the prediction |e^{nΔ} − 1|·e^{−1} at n = 1/(ah).
    let (lambda, h) = (Complex::new(-1.0, 0.0), 0.2);
    let r = factor(lambda * h).re;
    let largest = (0..200)
        .map(|n| (r.powi(n) - (-(n as f64) * h).exp()).abs())
        .fold(0.0, f64::max);
    let predicted = step_advice::life_error(lambda, h, 1e6);
    assert!(
        (predicted / largest - 1.0).abs() < 0.1,
        "{predicted} vs {largest}"
    );
}

#[test]
fn a_coarse_step_is_warned_of_and_the_step_it_names_serves() {
    let text = oscillator(0.5);
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("oscillator.ron");
    std::fs::write(&path, &text).unwrap();
    let out = anacomp()
        .arg("run")
        .arg(&path)
        .arg("--no-plot")
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout).to_string();
    let p = compile_text(&text).unwrap();
    let advice = step_advice::advise(&Stability::of(&p), 0.5, 200.0 * PI).expect("a warning");
    assert!(
        stdout.contains(&format!(
            "step      warning: at a step of 0.5 macsec RK4 misses mode λ = 0 ± 1.00000i per s (|λh| = 0.5000) by {} of its amplitude",
            anacomp::present::show(advice.error, anacomp::present::Quantity::Tolerance)
        )) && stdout.contains(&format!("--step {} follows every mode", advice.serving)),
        "{stdout}"
    );
    // The machine's own error at 0.5: (X, V) against 50(cos τ, sin τ).
    let error_at = |h: f64| {
        let p = compile_text(&oscillator(h)).unwrap();
        let r = engine::run_with(&p, &RunRequest::new(&p));
        let (x, v) = (
            *r.trace.values[0].last().unwrap(),
            *r.trace.values[1].last().unwrap(),
        );
        let t = *r.trace.times.last().unwrap();
        ((x - 50.0 * t.cos()).powi(2) + (v - 50.0 * t.sin()).powi(2)).sqrt() / 50.0
    };
    let measured = error_at(0.5);
    assert!(
        (measured / advice.error - 1.0).abs() < 1e-3,
        "measured {measured} vs predicted {}",
        advice.error
    );
    assert!(advice.serving < 0.5);
    assert!(
        error_at(advice.serving) <= ACCURACY,
        "the named step {} serves",
        advice.serving
    );
    assert!(step_advice::advise(&Stability::of(&p), advice.serving, 200.0 * PI).is_none());
}

#[test]
fn the_shipped_boards_are_not_warned_of_at_their_steps() {
    for (board, sheet) in [
        ("airplane.ron", Some("cruise.ron")),
        ("airplane.ron", Some("landing.ron")),
        ("fig3_etkin.ron", None),
        ("examples/limiter.ron", None),
        ("examples/noise_filter.ron", None),
    ] {
        let mut c = anacomp();
        c.arg("run")
            .arg(root().join("patchboards").join(board))
            .arg("--no-plot");
        if let Some(s) = sheet {
            c.arg("--pots").arg(root().join("patchboards").join(s));
        }
        let out = c.output().unwrap();
        let text = String::from_utf8_lossy(&out.stdout);
        assert!(!text.contains("warning"), "{board}: {text}");
    }
}

#[test]
fn step_check_prints_how_far_each_reading_moved_at_half_the_step() {
    let board = root().join("patchboards/airplane.ron");
    let sheet = root().join("patchboards/cruise.ron");
    let out = anacomp()
        .arg("run")
        .arg(&board)
        .arg("--pots")
        .arg(&sheet)
        .args(["--no-plot", "--step", "0.04", "--step-check"])
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout).to_string();
    assert!(out.status.success(), "{text}");
    assert!(
        text.contains("rerun at 0.02 macsec (half the step)"),
        "{text}"
    );
    // The two runs made here.
    let b = anacomp::machine::board::load_board(&board).unwrap();
    let s = anacomp::machine::board::load_sheet(&sheet).unwrap();
    let settings = anacomp::machine::compiler::Settings {
        sheet: Some(&s),
        ..Default::default()
    };
    let p = anacomp::machine::compiler::compile(&b, &settings).unwrap();
    let at = |h: f64| {
        let mut r = RunRequest::new(&p);
        r.options.step = h;
        engine::run_with(&p, &r).meters
    };
    let (coarse, fine) = (at(0.04), at(0.02));
    let check = &text[text.find("step check").unwrap()..];
    let row = check
        .lines()
        .find(|l| l.trim_start().starts_with("n2 "))
        .unwrap_or_else(|| panic!("{text}"));
    let moved: f64 = row.split_whitespace().last().unwrap().parse().unwrap();
    let expected = (fine[0] - coarse[0]).abs() / coarse[0].abs();
    assert!(
        (moved / expected - 1.0).abs() < 0.05,
        "printed {moved}, computed {expected}"
    );
}

#[test]
fn a_step_past_rk4s_limit_is_warned_of_in_words_not_as_infinity() {
    let p = compile_text(&oscillator(0.01)).unwrap();
    let st = Stability::of(&p);
    // |λh| = 3 on the imaginary axis is past RK4's reach of 2.83.
    let advice = step_advice::advise(&st, 3.0, 200.0 * PI).expect("a warning");
    assert!(advice.error.is_infinite());
    let text = anacomp::present::readout::step_warning(
        &p,
        &{
            let mut o = RunRequest::new(&p).options;
            o.step = 3.0;
            o
        },
        &advice,
    );
    assert!(text.contains("does not decay mode"), "{text}");
    assert!(!text.contains("inf"), "{text}");
}
