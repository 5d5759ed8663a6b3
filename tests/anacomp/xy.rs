//! The X–Y plotter and the peak-keeping recorder: a thinned trace keeps
//! every peak (against a closed form and against a run recorded on every
//! step), and the Van der Pol limit cycle's amplitude read from the X–Y
//! plot's data is 2 for small μ.

use anacomp::machine::engine::{self, RunPlan, RunRequest};
use anacomp::machine::program::Program;
use anacomp::present::plots::{self, XyUnits};
use anacomp::study::Outcome;

use crate::helpers::{compile_text, compile_with, load, root, small_board};

/// A harmonic oscillator `x = 90 sin(ω τ)` V with ω = 2π/(4·251·h): its
/// crests fall on steps 251, 1255, 2259, … — every one an odd sample when the
/// recorder looks at every step, so plain thinning by two drops them all.
fn oscillator() -> (String, f64) {
    let h = 0.01;
    let omega = std::f64::consts::TAU / (1004.0 * h);
    let board = small_board(
        r#"Integrator(name: "X", inputs: [1]), Integrator(name: "Y", inputs: [1], ic: Volts(-90.0)),
           Inverter(name: "NX"), Pot(name: "W1"), Pot(name: "W2"), Pot(name: "W3"), Pot(name: "W4")"#,
        r#"("Y", "W1.in"), ("W1", "W2.in"), ("W2", "X.in1"),
           ("X", "NX.in"), ("NX", "W3.in"), ("W3", "W4.in"), ("W4", "Y.in1")"#,
        &format!(
            r#""W1": {s}, "W2": {s}, "W3": {s}, "W4": {s}"#,
            s = omega.sqrt()
        ),
        r#""X", "Y""#,
        400.0,
    );
    (board, omega)
}

/// The recorded peak of channel `name` with at most `max_samples` kept.
fn peak(p: &Program, max_samples: usize, name: &str) -> (f64, usize) {
    let mut request = RunRequest::new(p);
    request.plan = RunPlan::FullLength;
    request.max_samples = max_samples;
    let run = engine::run_with(p, &request);
    let c = p.find(name).unwrap();
    let k = run.trace.channels.iter().position(|&x| x == c).unwrap();
    (run.trace.peak(k).unwrap().0, run.trace.times.len())
}

#[test]
fn a_thinned_recording_keeps_the_true_peak() {
    let (board, omega) = oscillator();
    let p = compile_text(&board).unwrap();
    // √ω through two pots each way: e_X' = −ω e_Y, e_Y' = ω e_X with
    // e_Y(0) = −90 V give e_X = 90 sin ωτ; RK4 at ωh = 0.0063 keeps the
    // amplitude to (ωh)⁶/144 per step, far below 1e-9 V over the run.
    let (every_step, kept) = peak(&p, 1_000_000, "X");
    assert_eq!(kept, 40_001, "the reference run keeps every step");
    assert!((every_step - 90.0).abs() < 1e-7, "{every_step} vs 90");
    for max in [1000, 777, 64, 10] {
        let (thinned, kept) = peak(&p, max, "X");
        assert!(kept <= max + 1, "{kept} samples kept of at most {max}");
        assert!(
            (thinned - every_step).abs() <= 1e-9,
            "{max} samples: peak {thinned} against {every_step} recorded on every step"
        );
    }
    // Plain thinning would have lost it: the nearest off-crest sample.
    let off_crest = 90.0 * (omega * 0.01).cos();
    assert!(every_step - off_crest > 1e-3, "the test can fail");
}

/// The Van der Pol board, with μ set through its two pots.
fn van_der_pol(mu: f64) -> anacomp::machine::setup::Compiled {
    let b = load(&root().join("patchboards/examples/van_der_pol.ron"));
    compile_with(&b, &[("P_MU", mu), ("P_MUX2", 0.625 * mu)]).unwrap()
}

#[test]
fn the_van_der_pol_limit_cycle_has_amplitude_two() {
    // For small μ the limit cycle of x'' − μ(1 − x²)x' + x = 0 is
    // x ≈ 2 cos t + O(μ), its amplitude 2 + O(μ²) (the averaged
    // amplitude equation a' = μa(1 − a²/4)/2; the first correction is
    // μ²/96·… well below 1e-3 at μ = 0.1).
    let p = van_der_pol(0.1);
    let mut request = RunRequest::new(&p);
    let (x, v) = (p.find("X").unwrap(), p.find("V").unwrap());
    request.channels = vec![x, v];
    let run = engine::run_with(&p, &request);
    let outcome = Outcome::of(&p, &run);
    assert!(outcome.valid(), "{outcome:?}");
    let chart = plots::xy_chart(
        &p,
        (&run, &outcome),
        (x, v),
        XyUnits::Physical,
        ("vdp".into(), String::new()),
    );
    let path = &chart.panels[0].series[0];
    assert_eq!(chart.x_label, "x (at X)");
    // The last 20 % of the run lies on the cycle (the approach decays as
    // e^(−μτ/2): e^(−8) by then).
    let tail = path.xs.len() * 4 / 5;
    let high = path.xs[tail..].iter().cloned().fold(f64::MIN, f64::max);
    let low = path.xs[tail..].iter().cloned().fold(f64::MAX, f64::min);
    assert!((high - 2.0).abs() < 2e-3, "amplitude {high}");
    assert!((low + 2.0).abs() < 2e-3, "amplitude {low}");
    // And v = x' reaches about 2 too (2 + O(μ)).
    let vmax = path.ys[tail..].iter().cloned().fold(f64::MIN, f64::max);
    assert!((vmax - 2.0).abs() < 0.1, "v amplitude {vmax}");
}

#[test]
fn run_xy_writes_a_portrait_prints_peaks_and_measures() {
    let dir = tempfile::tempdir().unwrap();
    let board = root().join("patchboards/examples/van_der_pol.ron");
    let out = assert_cmd::Command::cargo_bin("anacomp")
        .unwrap()
        .args([
            "run",
            board.to_str().unwrap(),
            "--xy",
            "X:V",
            "--units",
            "physical",
        ])
        .args([
            "--measure",
            "period(x)",
            "--out",
            dir.path().to_str().unwrap(),
        ])
        .assert()
        .success()
        .get_output()
        .stdout
        .clone();
    let text = String::from_utf8(out).unwrap();
    let png = dir.path().join("van_der_pol.xy-X-V.png");
    let img = image::open(&png).expect("PNG decodes");
    let height = anacomp::present::render::PORTRAIT_HEIGHT;
    assert_eq!((img.width(), img.height()), (1200, height));
    // X peaks near 80 V (x = 2 at 40 V per unit): 20 V of headroom.
    let x_line = text.lines().find(|l| l.starts_with("X ")).expect(&text);
    let fields: Vec<f64> = x_line
        .split_whitespace()
        .skip(1)
        .map(|f| f.parse().unwrap())
        .collect();
    assert!((fields[0].abs() - 80.0).abs() < 0.1, "{x_line}");
    assert!(
        (fields[0].abs() + fields[2] - 100.0).abs() < 0.02,
        "{x_line}"
    );
    // The period of the cycle, 2π(1 + μ²/16 + O(μ⁴)).
    let line = text
        .lines()
        .find(|l| l.starts_with("measure   period(x)"))
        .expect(&text);
    let period: f64 = line.split_whitespace().nth(3).unwrap().parse().unwrap();
    let expected = std::f64::consts::TAU * (1.0 + 0.01 / 16.0);
    assert!((period - expected).abs() < 1e-3, "{line}");
}

#[test]
fn sweep_by_a_measure_of_a_board_with_no_meters() {
    let dir = tempfile::tempdir().unwrap();
    let board = root().join("patchboards/examples/measures.ron");
    let out = assert_cmd::Command::cargo_bin("anacomp")
        .unwrap()
        .args([
            "sweep",
            board.to_str().unwrap(),
            "--vary",
            "P_Z=0.2:1:0.4",
            "--measure",
            "overshoot",
        ])
        .args(["--out", dir.path().to_str().unwrap()])
        .assert()
        .success()
        .get_output()
        .stdout
        .clone();
    let text = String::from_utf8(out).unwrap();
    let csv =
        std::fs::read_to_string(dir.path().join("measures-sweep-P_Z=0.2..1..0.4.csv")).unwrap();
    let mut rows = csv.lines();
    assert_eq!(rows.next(), Some("P_Z,status,overshoot"), "{csv}");
    for row in rows {
        let cells: Vec<&str> = row.split(',').collect();
        let zeta = cells[0].parse::<f64>().unwrap() / 2.0;
        let exact = 1.0 + (-std::f64::consts::PI * zeta / (1.0 - zeta * zeta).sqrt()).exp();
        let got: f64 = cells[2].parse().unwrap();
        assert!((got - exact).abs() < 1e-7, "{row}: {exact}\n{text}");
    }
}
