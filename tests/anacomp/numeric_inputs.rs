//! Issue 8's numeric classes, each with its message checked: every number
//! that enters from a board or a sheet is validated for finiteness and
//! range where it enters, with its file and line:column, and nothing
//! non-finite comes out of a run.

use std::path::Path;

use anacomp::machine::board;
use anacomp::machine::compiler::{self, Settings};
use anacomp::machine::engine::{self, Stop};

use crate::helpers::{compile_text, root};

/// Compiles the shipped airplane with the cruise sheet edited by `edit`.
fn cruise_with(edit: impl Fn(String) -> String) -> String {
    let b = board::load_board(&root().join("patchboards/airplane.ron")).unwrap();
    let text = std::fs::read_to_string(root().join("patchboards/cruise.ron")).unwrap();
    let s = board::parse_sheet(&edit(text), Path::new("edited.ron")).unwrap();
    let settings = Settings {
        sheet: Some(&s),
        ..Settings::default()
    };
    compiler::compile(&b, &settings)
        .expect_err("should be refused")
        .to_string()
}

/// The documented x' = −x board with a replacement.
fn small(from: &str, to: &str) -> String {
    let text = r#"Board(
    title: "x' = -x",
    machine: (reference: 100.0, step: 0.01, max_time: 200.0),
    time: (problem_per_macsec: 1.0, problem_unit: "s", real_seconds_per_macsec: 1.0),
    components: [
        Integrator(name: "X", inputs: [1], ic: Volts(50.0)),
        Pot(name: "P_FB"),
        Squarer(name: "SQ"),
        Integrator(name: "M", inputs: [1]),
    ],
    wires: [("X", "P_FB.in"), ("P_FB", "X.in1"), ("X", "SQ.in"), ("SQ", "M.in1")],
    pots: { "P_FB": 1.0 },
    variables: [(name: "x", unit: "", at: "X", volts_per_unit: 50.0)],
    meters: [(name: "x2", integrator: "M")],
)"#;
    assert!(text.contains(from), "{from}");
    text.replace(from, to)
}

fn refused(text: &str) -> String {
    compile_text(text)
        .expect_err("should be refused")
        .to_string()
}

#[test]
fn parameter_problems_carry_the_sheet_position() {
    let e = cruise_with(|t| t.replace("\"T\": (value: 10.0", "\"T\": (value: 0.0"));
    assert!(e.contains("edited.ron:"), "{e}");
    assert!(e.contains("T = 0 airsec is not a usable value"), "{e}");
}

#[test]
fn a_negative_or_absurd_pot_per_unit_is_refused_where_it_stands() {
    let e = cruise_with(|t| {
        t.replace(
            "\"T\": (value: 10.0, pot_per_unit: ",
            "\"T\": (value: 10.0, pot_per_unit: -",
        )
    });
    assert!(e.contains("edited.ron:"), "{e}");
    assert!(e.contains("pot_per_unit = -"), "{e}");
    assert!(e.contains("is not usable"), "{e}");
}

#[test]
fn a_criterion_weight_must_name_a_meter_and_be_a_sane_number() {
    let e =
        cruise_with(|t| t.replacen("machine_weights: {", "machine_weights: { \"nope\": 1.0,", 1));
    assert!(e.contains("edited.ron:"), "{e}");
    assert!(
        e.contains("weighs `nope`, which is not a meter of this board"),
        "{e}"
    );
    let e = cruise_with(|t| {
        t.replacen(
            "machine_weights: { \"n2\": 1.0",
            "machine_weights: { \"n2\": 1e308",
            1,
        )
    });
    assert!(e.contains("gives `n2` the weight 1e308"), "{e}");
}

#[test]
fn subnormal_and_absurd_references_are_refused() {
    for r in ["5e-324", "1e300", "0.0"] {
        let e = refused(&small("reference: 100.0", &format!("reference: {r}")));
        assert!(e.contains("must be between 1 and 1000 V"), "{r}: {e}");
        assert!(e.contains("test.ron:3:"), "{r}: {e}");
    }
}

#[test]
fn subnormal_and_absurd_scale_factors_are_refused() {
    for v in ["1e-320", "1e300"] {
        let e = refused(&small(
            "volts_per_unit: 50.0",
            &format!("volts_per_unit: {v}"),
        ));
        assert!(
            e.contains("scale factor") && e.contains("is not usable"),
            "{v}: {e}"
        );
        assert!(e.contains("of magnitude 1e-12 to 1e12"), "{v}: {e}");
    }
}

#[test]
fn subnormal_and_absurd_time_scales_are_refused() {
    for v in ["4.9e306", "1e-320", "inf"] {
        let e = refused(&small(
            "problem_per_macsec: 1.0",
            &format!("problem_per_macsec: {v}"),
        ));
        assert!(
            e.contains("time scale") && e.contains("is not usable"),
            "{v}: {e}"
        );
    }
}

#[test]
fn two_meters_with_one_name_are_refused() {
    let text = small(
        r#"meters: [(name: "x2", integrator: "M")]"#,
        r#"meters: [(name: "x2", integrator: "M"), (name: "x2", integrator: "M")]"#,
    );
    let e = refused(&text);
    assert!(e.contains("two meters are named `x2`"), "{e}");
}

#[test]
fn a_state_that_overflows_in_one_step_leaves_nothing_non_finite() {
    // X' = X¹⁶/10³⁰ from 100 V (four multipliers squaring in a chain):
    // one step of 1 macsec takes the state past the range of f64.
    let text = r#"Board(
    title: "blow-up",
    machine: (step: 1.0, max_time: 100.0, settle_window: 1000.0),
    components: [
        Integrator(name: "X", inputs: [1], ic: Volts(100.0)),
        Multiplier(name: "M1"), Multiplier(name: "M2"), Multiplier(name: "M3"),
        Multiplier(name: "M4"), Inverter(name: "N"),
        Squarer(name: "SQ"), Integrator(name: "M", inputs: [1]),
    ],
    wires: [("X", "M1.in1"), ("X", "M1.in2"), ("M1", "M2.in1"), ("M1", "M2.in2"),
            ("M2", "M3.in1"), ("M2", "M3.in2"), ("M3", "M4.in1"), ("M3", "M4.in2"),
            ("M4", "N.in"), ("N", "X.in1"), ("X", "SQ.in"), ("SQ", "M.in1")],
    variables: [(name: "x", unit: "", at: "X", volts_per_unit: 1.0)],
    meters: [(name: "x2", integrator: "M")],
)"#;
    let p = compile_text(text).unwrap();
    let run = engine::run(&p);
    let Stop::Diverged { value, .. } = run.stop else {
        panic!("{:?}", run.stop)
    };
    assert!(value.is_finite(), "{value}");
    assert!(run.meters.iter().chain(&run.states).all(|v| v.is_finite()));
}

#[test]
fn the_recorder_keeps_a_bounded_number_of_evenly_spaced_samples() {
    let p = compile_text(&small(
        "max_time: 200.0",
        "max_time: 200.0, record_interval: 0.01",
    ))
    .unwrap();
    let mut request = engine::RunRequest::new(&p);
    request.channels = vec![p.find("X").unwrap()];
    request.options.settle_window = 1e9;
    request.max_samples = 100;
    let run = engine::run_with(&p, &request);
    let t = &run.trace.times;
    assert!(t.len() <= 101, "{} samples", t.len());
    assert!(t.len() >= 50, "{} samples", t.len());
    // Evenly spaced (the last sample, at the end of the run, aside).
    let gaps: Vec<f64> = t.windows(2).map(|w| w[1] - w[0]).collect();
    let first = gaps[0];
    for g in &gaps[..gaps.len() - 1] {
        assert!((g - first).abs() < 1e-9, "gap {g} vs {first}");
    }
    // Each kept sample is the exact solution there: x = e^(−τ) at 50 V.
    let x = &run.trace.values[0];
    for (ti, xi) in t.iter().zip(x) {
        assert!((xi - 50.0 * (-ti).exp()).abs() < 1e-6, "x({ti}) = {xi}");
    }
}
