//! Measures of a channel (`study::measure`), each against a closed form on
//! a harmonic oscillator `e_X = 90 sin ωτ`, their parsing errors, and a
//! sweep over a pot of a board with no meters, by a measure.

use anacomp::machine::board;
use anacomp::machine::engine::RunRequest;
use anacomp::machine::setup::Compiled;
use anacomp::study::measure::{self, Measure, MeasureError};
use anacomp::study::{Objective, Study};

use crate::helpers::compile_text;

/// ω = √(W1·W2) rad/macsec.
const OSCILLATOR: &str = r#"Board(
    title: "oscillator",
    machine: (step: 0.001, max_time: 30.0, record_interval: 0.1),
    components: [
        Integrator(name: "X", inputs: [1]), Integrator(name: "Y", inputs: [1], ic: Volts(-90.0)),
        Inverter(name: "NX"), Pot(name: "W1"), Pot(name: "W2"),
    ],
    wires: [("Y", "W1.in"), ("W1", "X.in1"), ("X", "NX.in"), ("NX", "W2.in"), ("W2", "Y.in1")],
    pots: { "W1": 0.5, "W2": 0.5 },
    variables: [(name: "x", unit: "m", at: "X", volts_per_unit: 90.0)],
    recorder: ["X"],
)"#;

const OMEGA: f64 = 0.5;

/// The value of measure `text` on the oscillator.
fn measured(text: &str) -> f64 {
    let p = compile_text(OSCILLATOR).unwrap();
    let m = Measure::parse(&p, text).unwrap_or_else(|e| panic!("{e}"));
    measure::measure(&p, &RunRequest::new(&p), &[m])[0].expect("a value")
}

fn close(a: f64, b: f64, tol: f64, what: &str) {
    assert!(
        (a - b).abs() <= tol * b.abs().max(1.0),
        "{what}: {a} vs {b}"
    );
}

#[test]
fn peak_is_the_amplitude() {
    // The crest at τ = π/(2ω) falls between steps; the parabola through
    // the three samples there is off by O((ωh)⁴).
    close(measured("peak(X)"), 90.0, 1e-9, "peak(X) in volts");
    close(measured("peak(x)"), 1.0, 1e-9, "peak(x) in metres");
}

#[test]
fn at_reads_between_the_steps() {
    let t: f64 = 1.2345678;
    close(
        measured("at(X, 1.2345678)"),
        90.0 * (OMEGA * t).sin(),
        1e-9,
        "at",
    );
}

#[test]
fn final_is_the_last_value() {
    close(measured("final(x)"), (OMEGA * 30.0).sin(), 1e-8, "final");
}

#[test]
fn rms_over_a_window() {
    // ∫ sin² ωτ dτ = τ/2 − sin 2ωτ/(4ω).
    let (t0, t1): (f64, f64) = (1.3, 7.9);
    let f = |t: f64| t / 2.0 - (2.0 * OMEGA * t).sin() / (4.0 * OMEGA);
    let exact = 90.0 * ((f(t1) - f(t0)) / (t1 - t0)).sqrt();
    close(measured("rms(X, 1.3, 7.9)"), exact, 1e-6, "rms");
}

#[test]
fn cross_is_the_first_crossing() {
    // 90 sin ωτ = 45 first at ωτ = π/6.
    let exact = std::f64::consts::FRAC_PI_6 / OMEGA;
    close(measured("cross(X, 45)"), exact, 1e-9, "cross");
    // Downward too: 90 sin ωτ = −45 first at ωτ = 7π/6.
    close(measured("cross(X, -45)"), 7.0 * exact, 1e-9, "cross down");
}

#[test]
fn period_between_upward_crossings() {
    close(
        measured("period(X, 30)"),
        std::f64::consts::TAU / OMEGA,
        1e-9,
        "period",
    );
    close(
        measured("period(x)"),
        std::f64::consts::TAU / OMEGA,
        1e-9,
        "period at 0",
    );
}

#[test]
fn a_measure_that_the_run_does_not_reach_has_no_value() {
    let p = compile_text(OSCILLATOR).unwrap();
    let texts = ["at(X, 31)", "cross(X, 95)", "rms(X, 20, 40)"];
    let ms: Vec<Measure> = texts
        .iter()
        .map(|t| Measure::parse(&p, t).unwrap())
        .collect();
    let values = measure::measure(&p, &RunRequest::new(&p), &ms);
    assert_eq!(values, vec![None, None, None]);
}

#[test]
fn measures_are_refused_with_the_reason() {
    let p = compile_text(OSCILLATOR).unwrap();
    let err = |t: &str| Measure::parse(&p, t).unwrap_err();
    assert_eq!(
        err("peak(XX)"),
        MeasureError::UnknownChannel {
            name: "XX".into(),
            guess: Some("x".into())
        }
    );
    assert!(err("peak(XX)").to_string().contains("did you mean x?"));
    for (text, why) in [
        ("peek(X)", "`peek` is not a kind of measure"),
        ("peak(X", "it must end in `)`"),
        ("peak X", "no `(`"),
        ("at(X)", "at takes 1 number after the channel, not 0"),
        (
            "rms(X, 5, 2)",
            "must start at 0 or later and end after it starts",
        ),
        ("at(X, inf)", "`inf` is not a finite number"),
        ("final()", "no channel named"),
    ] {
        let e = err(text).to_string();
        assert!(e.contains(why), "{text}: {e}");
        assert!(e.contains("a measure is one of peak(X)"), "{text}: {e}");
    }
}

#[test]
fn a_board_with_no_meters_is_swept_by_a_measure() {
    // The study refuses the undamped oscillator (its modes do not decay);
    // the damped one of the example: x − 1 = A e^(−ζτ) cos(ω_d τ + φ)
    // crosses 1 every π/ω_d exactly, ω_d = √(1 − ζ²), ζ = P_Z/2.
    let path = crate::helpers::root().join("patchboards/examples/measures.ron");
    let b = crate::helpers::load(&path);
    let p: Compiled = crate::helpers::compile_with(&b, &[]).unwrap();
    assert!(p.meters.is_empty());
    let st = Study {
        board: &b,
        sheet: None,
        objective: Objective::resolve(&p, "period(x, 1)").unwrap(),
        seed: None,
    };
    let values = [0.05, 0.1, 0.15, 0.2];
    let evals = st.sweep_pot("P_Z", &values, &[], &|| {});
    let period = |pz: f64| std::f64::consts::TAU / (1.0 - pz * pz / 4.0).sqrt();
    for (&pz, e) in values.iter().zip(&evals) {
        let got = e.value(&st.objective).expect("a valid measured point");
        close(got, period(pz), 1e-8, &format!("period at P_Z = {pz}"));
    }
    let objectives: Vec<Option<f64>> = evals.iter().map(|e| e.value(&st.objective)).collect();
    let least = anacomp::study::least(&values, &objectives);
    assert_eq!(
        least.map(|l| l.value),
        Some(0.05),
        "the lightest damping rings fastest"
    );
}

#[test]
fn the_example_boards_declared_overshoot_follows_the_damping() {
    // x'' + 2ζx' + x = 1 from rest overshoots to 1 + exp(−πζ/√(1−ζ²)).
    let b = crate::helpers::load(&crate::helpers::root().join("patchboards/examples/measures.ron"));
    let st = Study::new(&b, None, Some("Overshoot")).unwrap();
    assert_eq!(st.objective.name(), "overshoot");
    let settings = [0.2, 0.4, 0.8, 1.0];
    let evals = st.sweep_pot("P_Z", &settings, &[], &|| {});
    for (pz, e) in settings.iter().zip(&evals) {
        let zeta = pz / 2.0;
        let exact = 1.0 + (-std::f64::consts::PI * zeta / (1.0 - zeta * zeta).sqrt()).exp();
        let got = e.value(&st.objective).expect("valid");
        // RK4 at h = 0.01 and the parabola through the crest's samples
        // (off by O(h³) there): well inside 1e-7, where the crest sample
        // alone would be off by about 1e-5.
        close(got, exact, 1e-7, &format!("overshoot at ζ = {zeta}"));
    }
}

#[test]
fn a_declared_measure_that_cannot_be_read_is_placed_in_its_file() {
    let text =
        std::fs::read_to_string(crate::helpers::root().join("patchboards/examples/measures.ron"))
            .unwrap()
            .replace("\"rms(v, 10, 40)\"", "\"rms(w, 10, 40)\"");
    let b = board::parse_board(&text, std::path::Path::new("bad.ron")).unwrap();
    let p = crate::helpers::compile_with(&b, &[]).unwrap();
    let e = measure::declared(&p, &b, None).unwrap_err().to_string();
    let line = text.lines().position(|l| l.contains("\"wobble\"")).unwrap() + 1;
    assert!(e.starts_with(&format!("bad.ron:{line}:")), "{e}");
    assert!(
        e.contains("measure `wobble`") && e.contains("`w` is neither"),
        "{e}"
    );
}

#[test]
fn run_json_gives_the_declared_measures_and_every_amplifier_peak() {
    // The example at ζ = 0.2: x peaks at 1 + exp(−πζ/√(1−ζ²)) and rings
    // with period 2π/√(1−ζ²); e_X = 50 x, so X's peak is 50 times the
    // overshoot, with 100 V less that as its headroom.
    let board = crate::helpers::root().join("patchboards/examples/measures.ron");
    let out = assert_cmd::Command::cargo_bin("anacomp")
        .unwrap()
        .arg("run")
        .arg(&board)
        .args(["--json", "--no-plot"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let zeta: f64 = 0.2;
    let root = (1.0 - zeta * zeta).sqrt();
    let overshoot = 1.0 + (-std::f64::consts::PI * zeta / root).exp();
    let measure = |name: &str| {
        let m = v["measures"]
            .as_array()
            .unwrap()
            .iter()
            .find(|m| m["name"] == name);
        m.unwrap_or_else(|| panic!("no measure {name}: {}", v["measures"]))
            .clone()
    };
    close(
        measure("overshoot")["value"].as_f64().unwrap(),
        overshoot,
        1e-7,
        "overshoot",
    );
    assert_eq!(measure("overshoot")["definition"], "peak(x)");
    let ringing = measure("ringing");
    close(
        ringing["value"].as_f64().unwrap(),
        2.0 * std::f64::consts::PI / root,
        1e-5,
        "ringing",
    );
    assert_eq!(ringing["unit"], "macsec");
    let peaks = v["peaks"].as_array().unwrap();
    let names: Vec<&str> = peaks
        .iter()
        .map(|p| p["component"].as_str().unwrap())
        .collect();
    assert_eq!(names, ["X", "V", "NV"]);
    // The recorder keeps each interval's extreme sample; the crest falls
    // between steps of 0.01, where x is flat to O(h²).
    let x = &peaks[0];
    let peak = x["peak_volts"].as_f64().unwrap();
    close(peak, 50.0 * overshoot, 1e-4, "X's peak");
    close(
        x["headroom_volts"].as_f64().unwrap(),
        100.0 - peak,
        1e-12,
        "X's headroom",
    );
    // NV inverts V: the same magnitude, the other sign.
    close(
        peaks[2]["peak_volts"].as_f64().unwrap(),
        -peaks[1]["peak_volts"].as_f64().unwrap(),
        1e-12,
        "NV",
    );
}
