//! The open (high-gain) amplifier against closed forms: the shipped divider
//! and square-rooter on every recorded sample, loops refused at compile
//! time, and the run stopped where a divider's loop becomes singular or a
//! square-rooter's has no solution, with what the loop was left at.

use anacomp::machine::engine::{self, Stop};
use anacomp::study::outcome::{Detail, Outcome};

use crate::helpers::{channel, compile_text, compile_with, load, root};

/// Asserts every sample of `got` is within 1e-8 of `want` relative (with a
/// floor of 1e-12 of the 100 V reference where the closed form crosses 0).
fn assert_samples(times: &[f64], got: &[f64], want: impl Fn(f64) -> f64, what: &str) {
    assert!(times.len() > 900, "{what}: {} samples", times.len());
    for (&t, &g) in times.iter().zip(got) {
        let w = want(t);
        assert!(
            (g - w).abs() <= 1e-8 * w.abs() + 1e-10,
            "{what} at τ = {t}: {g} vs {w}"
        );
    }
}

#[test]
fn the_divider_example_gives_minus_the_quotient_on_every_sample() {
    let p = compile_with(&load(&root().join("patchboards/examples/divider.ron")), &[]).unwrap();
    let run = engine::run(&p);
    assert!(run.is_valid(), "{:?}", run.stop);
    // e_X = 15 − 3τ, e_Y = 80 − 6τ (constant rates: RK4 is exact), and the
    // open amplifier holds e_X + e_DIV·e_Y/100 at 0.
    let quotient = |t: f64| -100.0 * (15.0 - 3.0 * t) / (80.0 - 6.0 * t);
    assert_samples(&run.trace.times, channel(&p, &run, "DIV"), quotient, "DIV");
    let last = *run.trace.times.last().unwrap();
    assert!((last - 10.0).abs() < 1e-9, "swept to τ = {last}");
}

#[test]
fn the_square_root_example_gives_the_positive_root_on_every_sample() {
    let b = load(&root().join("patchboards/examples/square_root.ron"));
    let p = compile_with(&b, &[]).unwrap();
    let run = engine::run(&p);
    assert!(run.is_valid(), "{:?}", run.stop);
    // x = 1 + 8τ; the open amplifier holds e_ROOT²/100 − x at 0.
    let root = |t: f64| (100.0 * (1.0 + 8.0 * t)).sqrt();
    assert_samples(&run.trace.times, channel(&p, &run, "ROOT"), root, "ROOT");
}

/// A divider of the constant 1 V by `e_Y = y0 − 6τ`, with the open
/// amplifier starting from `start`.
fn divider(y0: f64, start: f64, feedback: &str) -> String {
    format!(
        r#"Board(
    title: "divider",
    machine: (reference: 100.0, step: 0.01, max_time: 10.0, record_interval: 0.01),
    components: [
        OpenAmplifier(name: "DIV", inputs: [1, 1], start: {start}),
        Reference(name: "REF+", polarity: Plus),
        Pot(name: "P_X"), Pot(name: "P_Y"),
        Integrator(name: "Y", inputs: [1], ic: Volts({y0})),
        Multiplier(name: "MUL"),
        Pot(name: "P_F"),
    ],
    wires: [
        ("REF+", "P_X.in"), ("P_X", "DIV.in1"),
        ("REF+", "P_Y.in"), ("P_Y", "Y.in1"),
        ("DIV", "MUL.in1"), ("Y", "MUL.in2"),
        ("MUL", "P_F.in"), ({feedback}, "DIV.in2"),
    ],
    pots: {{ "P_X": 0.01, "P_Y": 0.06, "P_F": 1.0 }},
    recorder: ["DIV", "Y"],
)"#
    )
}

#[test]
fn a_divider_whose_divisor_passes_through_zero_stops_at_the_open_amplifier() {
    // e_DIV = −100/e_Y with e_Y = 30 − 6τ: the loop's slope e_Y/100 reaches
    // 0 at τ = 5, where the amplifier saturates.
    let p = compile_text(&divider(30.0, -3.0, r#""P_F""#)).unwrap();
    let run = engine::run(&p);
    match run.stop {
        Stop::Diverged { at, component, .. } => {
            assert_eq!(p.components[component].name, "DIV");
            assert!((4.9..=5.01).contains(&at), "stopped at τ = {at}");
        }
        other => panic!("ran on: {other:?}"),
    }
    assert!(!run.is_valid());
    // Before the divisor nears 0, the quotient is exact.
    let times = &run.trace.times;
    for (&t, &v) in times.iter().zip(channel(&p, &run, "DIV")) {
        if t < 4.0 {
            let w = -100.0 / (30.0 - 6.0 * t);
            assert!((v - w).abs() <= 1e-8 * w.abs(), "τ = {t}: {v} vs {w}");
        }
    }
}

#[test]
fn the_divider_stop_gives_the_loop_slope_of_the_divisor() {
    // The loop's slope ∂Σ/∂e_DIV is e_Y/100 = (30 − 6τ)/100: near 0 where
    // the run stopped, and the residual there is 0 (the loop was solved).
    let p = compile_text(&divider(30.0, -3.0, r#""P_F""#)).unwrap();
    let run = engine::run(&p);
    let Detail::Diverged { open: Some(o), .. } = Outcome::of(&p, &run).detail else {
        panic!("no open-loop detail: {:?}", run.stop);
    };
    let e_y = run.states[p.find("Y").and_then(|c| p.components[c].state).unwrap()];
    assert!(
        (o.slope - e_y / 100.0).abs() <= 1e-9,
        "{} vs {}",
        o.slope,
        e_y / 100.0
    );
    assert!(o.slope.abs() < 1e-3, "slope {}", o.slope);
    assert!(o.sum.abs() <= 1e-9, "residual {}", o.sum);
}

#[test]
fn a_square_root_of_a_negative_number_stops_with_its_least_residual() {
    // x = 20 − 8τ falls through 0 at τ = 2.5; then e_ROOT²/100 − x = 0 has
    // no root and the least the sum reaches is −x (at e_ROOT = 0).
    let board = std::fs::read_to_string(root().join("patchboards/examples/square_root.ron"))
        .unwrap()
        .replace(r#"polarity: Plus"#, r#"polarity: Minus"#)
        .replace("Volts(-1.0)", "Volts(-20.0)");
    let p = compile_text(&board).unwrap();
    let run = engine::run(&p);
    let Stop::Diverged { at, component, .. } = run.stop else {
        panic!("ran on: {:?}", run.stop);
    };
    assert_eq!(p.components[component].name, "ROOT");
    assert!((2.5..=2.52).contains(&at), "stopped at τ = {at}");
    let Detail::Diverged { open: Some(o), .. } = Outcome::of(&p, &run).detail else {
        panic!("no open-loop detail");
    };
    let x = 20.0 - 8.0 * run.time;
    assert!(
        (o.sum + x).abs() <= 1e-4,
        "least sum {} vs −x = {}",
        o.sum,
        -x
    );
    // The amplifier that diverged is among the overloads.
    assert!(run.overloads.iter().any(|r| r.component == component));
}

#[test]
fn the_inverse_function_example_inverts_its_table_on_every_sample() {
    // e_FG + e_NX = 0 with e_NX = −x, x = 5 + 9τ (5 V to 95 V over 10
    // macsecs): e_INV = f⁻¹(x), through corners, by inverting the chords of
    // the monotone table f = (0,0) (20,10) (50,40) (80,90) (100,100) (each
    // segment's own line, so the inverse is exact).
    let table = [
        (0.0, 0.0),
        (20.0, 10.0),
        (50.0, 40.0),
        (80.0, 90.0),
        (100.0, 100.0),
    ];
    let b = load(&root().join("patchboards/examples/inverse_function.ron"));
    let p = compile_with(&b, &[]).unwrap();
    let run = engine::run(&p);
    assert!(run.is_valid(), "{:?}", run.stop);
    let inverse = |t: f64| {
        let x = 5.0 + 9.0 * t;
        let w = table
            .windows(2)
            .find(|w| x <= w[1].1)
            .unwrap_or(&table[3..]);
        let ((x0, y0), (x1, y1)) = (w[0], w[1]);
        x0 + (x - y0) * (x1 - x0) / (y1 - y0)
    };
    assert_samples(&run.trace.times, channel(&p, &run, "INV"), inverse, "INV");
}

#[test]
fn an_open_amplifier_with_no_feedback_is_refused() {
    // Its second input from the Y integrator, not from its own output.
    let e = compile_text(&divider(30.0, -3.0, r#""Y""#)).unwrap_err();
    let text = e.to_string();
    assert!(
        text.contains("open amplifier `DIV` has no feedback"),
        "{text}"
    );
}

#[test]
fn an_open_amplifier_whose_feedback_pot_is_zero_is_refused() {
    let text = divider(30.0, -3.0, r#""P_F""#).replace(r#""P_F": 1.0"#, r#""P_F": 0.0"#);
    let e = compile_text(&text).unwrap_err().to_string();
    assert!(e.contains("open amplifier `DIV` has no feedback"), "{e}");
}

#[test]
fn a_loop_with_no_solution_at_the_start_is_refused() {
    // e_Y = 0 V at τ = 0: the loop's slope e_Y/100 is 0 there.
    let e = compile_text(&divider(0.0, -3.0, r#""P_F""#))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("open amplifier `DIV` has no unique solution at the initial conditions"),
        "{e}"
    );
}

#[test]
fn a_loop_through_a_multiplier_without_an_open_amplifier_is_still_refused() {
    let text = divider(30.0, -3.0, r#""P_F""#).replace(
        r#"OpenAmplifier(name: "DIV", inputs: [1, 1], start: -3)"#,
        r#"Summer(name: "DIV", inputs: [1, 1])"#,
    );
    let e = compile_text(&text).unwrap_err().to_string();
    assert!(e.contains("with no integrator in it"), "{e}");
}

#[test]
fn the_linearised_divider_follows_the_implicit_function_theorem() {
    // e_DIV = −100·1/e_Y, so ∂e_DIV/∂e_Y = 100/e_Y² at e_Y = 30 V.
    let p = compile_text(&divider(30.0, -3.0, r#""P_F""#)).unwrap();
    let jac = p.basis_jacobian(&p.ic);
    let b = p.components[p.find("DIV").unwrap()].term.unwrap();
    crate::helpers::assert_rel(jac[b][0], 100.0 / 900.0, 1e-12, "∂DIV/∂Y");
    let m = p.components[p.find("MUL").unwrap()].term.unwrap();
    // MUL = e_DIV·e_Y/100 = −1 V whatever e_Y: its slope is 0.
    assert!(jac[m][0].abs() < 1e-15, "∂MUL/∂Y = {}", jac[m][0]);
}

#[test]
fn run_json_gives_the_loop_a_diverged_open_amplifier_was_left_at() {
    // The square root of x = 20 − 8τ, stopped once x < 0: the JSON's stop
    // names ROOT and gives the least residual, −x at the stop, as the text
    // does (the same Outcome).
    let board = std::fs::read_to_string(root().join("patchboards/examples/square_root.ron"))
        .unwrap()
        .replace(r#"polarity: Plus"#, r#"polarity: Minus"#)
        .replace("Volts(-1.0)", "Volts(-20.0)");
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("negative_root.ron");
    std::fs::write(&file, board).unwrap();
    let out = assert_cmd::Command::cargo_bin("anacomp")
        .unwrap()
        .arg("run")
        .arg(&file)
        .args(["--json", "--out", dir.path().to_str().unwrap()])
        .output()
        .unwrap();
    assert_eq!(
        out.status.code(),
        Some(3),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let stop = &v["stop"];
    assert_eq!(stop["kind"], "diverged", "{stop}");
    assert_eq!(stop["component"], "ROOT", "{stop}");
    let at = stop["at_macsecs"].as_f64().unwrap();
    let x = 20.0 - 8.0 * at;
    let residual = stop["open_loop"]["residual_volts"].as_f64().unwrap();
    assert!(
        (residual + x).abs() <= 1e-4,
        "residual {residual} vs −x = {}",
        -x
    );
    assert!(stop["open_loop"]["slope"].as_f64().is_some(), "{stop}");
    assert_eq!(v["valid"], false);
}

#[test]
fn a_loop_through_a_limiter_is_solved_from_the_first_instant() {
    // A's sum is 100·0.05 + e_L with e_L = −clamp(e_A, −50, 30): zero at
    // e_A = 5 V, inside the limiter's range. Every piece starts at 0, and
    // the limiter held there left the loop no solution: the run stopped at
    // τ = 0 as diverged, though its own analysis found the loop solved at
    // 5 V (a fuzz finding, seed 19, case 170594).
    let p = compile_text(
        r#"Board(
    title: "open amplifier through a limiter",
    machine: (step: 0.01, max_time: 1.0, record_interval: 0.1),
    components: [
        Reference(name: "REF+", polarity: Plus),
        Pot(name: "P"),
        OpenAmplifier(name: "A", inputs: [1, 1], start: 0.0),
        Limiter(name: "L", inputs: [1], lower: -50.0, upper: 30.0),
    ],
    wires: [("REF+", "P.in"), ("P", "A.in1"), ("L", "A.in2"), ("A", "L.in1")],
    pots: { "P": 0.05 },
    variables: [(name: "a", unit: "", at: "A", volts_per_unit: 1.0)],
    recorder: ["A", "L"],
)"#,
    )
    .unwrap();
    let run = engine::run(&p);
    assert!(matches!(run.stop, Stop::TimeLimit { .. }), "{:?}", run.stop);
    let a = p.find("A").unwrap();
    assert!((p.outputs_at(&p.ic)[a] - 5.0).abs() <= 1e-9);
    for (name, want) in [("A", 5.0), ("L", -5.0)] {
        let samples = channel(&p, &run, name);
        assert!(!samples.is_empty());
        for v in samples {
            assert!((v - want).abs() <= 1e-9, "{name}: {v} vs {want}");
        }
    }
}
