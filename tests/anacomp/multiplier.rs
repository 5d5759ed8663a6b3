//! The multiplier against closed forms: in a meter chain, feeding an
//! integrator directly (the folded stepper's product path), and in the
//! dynamics (where the stability test linearises and the exact analysis
//! refuses).

use anacomp::analysis::linear::{LinearModel, Stability};
use anacomp::machine::engine::{self, Folded, Method, RunRequest};

use crate::helpers::{assert_rel, compile_text, root, run_text};

/// The decaying rotation x = e^(−0.1τ) cos τ, y = e^(−0.1τ) sin τ at 90 V
/// per unit, with `extra` components and wires.
fn rotation(extra: &str, extra_wires: &str, meters: &str) -> String {
    format!(
        r#"Board(
    title: "rotation",
    machine: (step: 0.01, max_time: 200.0, settle_tolerance: 1e-11),
    components: [
        Integrator(name: "X", inputs: [1, 1], ic: Volts(90.0)),
        Integrator(name: "Y", inputs: [1, 1]),
        Inverter(name: "NX"), Pot(name: "P_DX"), Pot(name: "P_DY"),
        Multiplier(name: "MUL"),
        {extra}
    ],
    wires: [
        ("Y", "X.in1"), ("X", "P_DX.in"), ("P_DX", "X.in2"),
        ("X", "NX.in"), ("NX", "Y.in1"), ("Y", "P_DY.in"), ("P_DY", "Y.in2"),
        ("X", "MUL.in1"), ("Y", "MUL.in2"),
        {extra_wires}
    ],
    pots: {{ "P_DX": 0.1, "P_DY": 0.1 }},
    variables: [(name: "xy", unit: "", at: "MUL", volts_per_unit: 81.0)],
    meters: [{meters}],
)"#
    )
}

#[test]
fn multiplier_product_metered_matches_the_closed_form() {
    // ∫₀^∞ (x y)² dτ = ∫ e^(−0.4τ) sin²(2τ)/4 dτ = 2·2²/(0.4·(0.4² + 4·2²))/4.
    let exact = 2.0 * 4.0 / (0.4 * (0.16 + 16.0)) / 4.0;
    let text = rotation(
        r#"Squarer(name: "SQ"), Integrator(name: "M", inputs: [1]),"#,
        r#"("MUL", "SQ.in"), ("SQ", "M.in1"),"#,
        r#"(name: "xy2", integrator: "M")"#,
    );
    let (p, run) = run_text(&text);
    assert!(run.is_valid(), "{:?}", run.stop);
    let r = anacomp::machine::bookkeeping::readings(&p, &run.meters);
    assert_rel(r[0].integral_square.unwrap(), exact, 1e-8, "∫(xy)² dτ");
    assert!(
        LinearModel::extract(&p).is_err(),
        "a squared product is not a quadratic form: no exact analysis"
    );
}

#[test]
fn the_shipped_multiplier_example_reads_its_documented_value() {
    let b = crate::helpers::load(&root().join("patchboards/examples/multiplier.ron"));
    let p = crate::helpers::compile_with(&b, &[]).unwrap();
    let run = engine::run(&p);
    let r = anacomp::machine::bookkeeping::readings(&p, &run.meters);
    assert_rel(
        r[0].integral_square.unwrap(),
        0.309405940594,
        1e-8,
        "example",
    );
}

#[test]
fn a_product_feeding_an_integrator_is_folded_and_matches_the_closed_form() {
    // I' = −e_MUL = −81 x y, so I(∞) = −81 ∫ e^(−0.2τ) sin τ cos τ dτ = −81/4.04.
    let text = rotation(
        r#"Integrator(name: "I", inputs: [1]),"#,
        r#"("MUL", "I.in1"),"#,
        "",
    );
    let p = compile_text(&text).unwrap();
    assert!(
        Folded::new(&p, 0.01).is_some(),
        "a product of linear rows that feeds only a passive state folds"
    );
    let mut request = RunRequest::new(&p);
    request.options.max_time = 150.0;
    let folded = engine::run_with(&p, &request);
    request.method = Method::StageWise;
    let staged = engine::run_with(&p, &request);
    let i = p.components[p.find("I").unwrap()].state.unwrap();
    for (a, b) in folded.states.iter().zip(&staged.states) {
        assert!((a - b).abs() <= 1e-10 * (1.0 + b.abs()), "{a} vs {b}");
    }
    assert_rel(folded.states[i], -81.0 / 4.04, 1e-8, "∫ e_MUL dτ");
}

#[test]
fn a_multiplier_in_the_dynamics_runs_and_is_linearised_not_analysed_exactly() {
    // X' = −X·X/100 from 50 V: X(τ) = 50/(1 + τ/2).
    let text = r#"Board(
    title: "quadratic decay",
    machine: (step: 0.01, max_time: 10.0, settle_window: 1000.0),
    components: [
        Integrator(name: "X", inputs: [1], ic: Volts(50.0)),
        Multiplier(name: "MUL"),
    ],
    wires: [("X", "MUL.in1"), ("X", "MUL.in2"), ("MUL", "X.in1")],
)"#;
    let (p, run) = run_text(text);
    assert_rel(run.states[0], 50.0 / 6.0, 1e-9, "X(10)");
    let err = LinearModel::extract(&p).unwrap_err().to_string();
    assert!(err.contains("through a multiplier (`MUL`)"), "{err}");
    let st = Stability::of(&p);
    assert!(st.linearised);
    // About X = 50 V: d/dX (−X²/100) = −1.
    let modes = st.model.modes();
    assert_rel(modes[0].lambda.re, -1.0, 1e-12, "linearised eigenvalue");
    assert!(st.qualifier().contains("linearised"));
}
