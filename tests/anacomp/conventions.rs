//! Every component's sign and gain convention against hand-computed values.

use anacomp::machine::engine::Stop;

use crate::helpers::{at_end, at_start, compile_text, run_text, small_board};

const REFS: &str =
    r#"Reference(name: "P100", polarity: Plus), Reference(name: "M100", polarity: Minus),"#;

#[test]
fn integrator_inverts_and_applies_gain_1_and_10() {
    // dI/dτ = −g · (0.1 · 100 V): after 0.5 macsec, −g · 5 V.
    let text = small_board(
        &format!(
            r#"{REFS} Pot(name: "K"), Integrator(name: "I1", inputs: [1]), Integrator(name: "I10", inputs: [10])"#
        ),
        r#"("P100", "K.in"), ("K", "I1.in1"), ("K", "I10.in1")"#,
        r#""K": 0.1"#,
        r#""I1", "I10""#,
        0.5,
    );
    let (p, r) = run_text(&text);
    assert!(
        (at_end(&p, &r, "I1") + 5.0).abs() < 1e-9,
        "{}",
        at_end(&p, &r, "I1")
    );
    assert!(
        (at_end(&p, &r, "I10") + 50.0).abs() < 1e-9,
        "{}",
        at_end(&p, &r, "I10")
    );
    assert!(
        matches!(r.stop, Stop::TimeLimit { .. }),
        "no meters: runs to the end"
    );
}

#[test]
fn summer_inverter_pot_squarer_and_reference_conventions() {
    // A = 0.3 · 100 = 30 V; B = 0.02 · (−100) = −2 V;
    // S = −(1·A + 10·B) = −(30 − 20) = −10 V; N = +10 V;
    // Q = S²/100 = 1 V (a squarer's output is positive for either sign);
    // H = 0.5 · 100 = 50 V, QH = 2500/100 = 25 V.
    let text = small_board(
        &format!(
            r#"{REFS} Pot(name: "A"), Pot(name: "B"), Pot(name: "H"), Summer(name: "S", inputs: [1, 10]),
               Inverter(name: "N"), Squarer(name: "Q"), Squarer(name: "QH")"#
        ),
        r#"("P100", "A.in"), ("M100", "B.in"), ("P100", "H.in"), ("A", "S.in1"), ("B", "S.in2"),
           ("S", "N.in"), ("S", "Q.in"), ("H", "QH.in")"#,
        r#""A": 0.3, "B": 0.02, "H": 0.5"#,
        r#""P100", "M100", "A", "B", "S", "N", "Q", "QH""#,
        0.1,
    );
    let (p, r) = run_text(&text);
    for (name, volts) in [
        ("P100", 100.0),
        ("M100", -100.0),
        ("A", 30.0),
        ("B", -2.0),
        ("S", -10.0),
        ("N", 10.0),
        ("Q", 1.0),
        ("QH", 25.0),
    ] {
        let v = at_start(&p, &r, name);
        assert!(
            (v - volts).abs() < 1e-12,
            "{name}: {v} V, expected {volts} V"
        );
    }
}

#[test]
fn initial_conditions_in_volts_and_from_the_reference() {
    // Volts(42): held output 42 V. Wired: the IC network inverts, so
    // 0.3 · (−100 V) into the jack gives +30 V. Inputs through a pot at 0.
    let text = small_board(
        &format!(
            r#"{REFS} Pot(name: "ZERO"), Pot(name: "PIC"),
               Integrator(name: "IV", inputs: [1], ic: Volts(42.0)),
               Integrator(name: "IW", inputs: [1], ic: Wired)"#
        ),
        r#"("P100", "ZERO.in"), ("ZERO", "IV.in1"), ("ZERO", "IW.in1"), ("M100", "PIC.in"), ("PIC", "IW.ic")"#,
        r#""ZERO": 0.0, "PIC": 0.3"#,
        r#""IV", "IW""#,
        1.0,
    );
    let (p, r) = run_text(&text);
    assert_eq!(at_start(&p, &r, "IV"), 42.0);
    assert!((at_start(&p, &r, "IW") - 30.0).abs() < 1e-12);
    assert!(
        (at_end(&p, &r, "IW") - 30.0).abs() < 1e-12,
        "input 0: output held"
    );
}

#[test]
fn algebraic_loop_through_summer_and_pot_is_solved_exactly() {
    // S = −(U + N·k) with N = −S: S = −U + kS, so S = −U/(1 − k).
    // U = 0.5 · 100 = 50 V, k = 0.2: S = −62.5 V, N = 62.5 V.
    let text = small_board(
        &format!(
            r#"{REFS} Pot(name: "U"), Pot(name: "K"), Summer(name: "S", inputs: [1, 1]), Inverter(name: "N")"#
        ),
        r#"("P100", "U.in"), ("U", "S.in1"), ("N", "K.in"), ("K", "S.in2"), ("S", "N.in")"#,
        r#""U": 0.5, "K": 0.2"#,
        r#""S", "N""#,
        0.1,
    );
    let (p, r) = run_text(&text);
    assert!(
        (at_start(&p, &r, "S") + 62.5).abs() < 1e-12,
        "{}",
        at_start(&p, &r, "S")
    );
    assert!((at_start(&p, &r, "N") - 62.5).abs() < 1e-12);
}

#[test]
fn algebraic_loop_with_unit_gain_is_rejected() {
    let text = small_board(
        &format!(
            r#"{REFS} Pot(name: "U"), Pot(name: "K"), Summer(name: "S", inputs: [1, 1]), Inverter(name: "N")"#
        ),
        r#"("P100", "U.in"), ("U", "S.in1"), ("N", "K.in"), ("K", "S.in2"), ("S", "N.in")"#,
        r#""U": 0.5, "K": 1.0"#,
        r#""S""#,
        0.1,
    );
    let err = compile_text(&text).unwrap_err().to_string();
    assert!(err.contains("no unique solution"), "{err}");
}

#[test]
fn exponential_growth_is_reported_as_diverged_without_nan() {
    // I = −∫N, N = −I: dI/dτ = I, from 1 V: e^τ passes 10⁶ V at τ ≈ 13.8.
    let text = small_board(
        r#"Integrator(name: "I", inputs: [1], ic: Volts(1.0)), Inverter(name: "N")"#,
        r#"("I", "N.in"), ("N", "I.in1")"#,
        "",
        r#""I""#,
        100.0,
    );
    let (p, r) = run_text(&text);
    match r.stop {
        Stop::Diverged {
            at,
            component,
            value,
        } => {
            assert!((13.0..14.5).contains(&at), "{at}");
            assert!(value.is_finite());
            assert!(p.components[component].name == "I" || p.components[component].name == "N");
        }
        other => panic!("expected divergence, got {other:?}"),
    }
    assert!(r.states.iter().all(|v| v.is_finite()));
    assert!(r.trace.values.iter().flatten().all(|v| v.is_finite()));
    let o = r.overloads.first().expect("overload before divergence");
    // e^τ = 100 at τ = ln 100 = 4.605.
    assert!((o.first_at - 100f64.ln()).abs() < 0.02, "{}", o.first_at);
}

#[test]
fn the_documented_example_board_gives_one_half() {
    // docs/patchboard.md: x' = −x, x(0) = 1, so ∫x² dt = 1/2 and the meter
    // reads −(50²/100)·½ = −12.5 V.
    let doc = std::fs::read_to_string(crate::helpers::root().join("docs/patchboard.md")).unwrap();
    let start = doc.find("```ron\nBoard(").expect("example") + "```ron\n".len();
    let end = start + doc[start..].find("```").unwrap();
    let (p, r) = run_text(&doc[start..end]);
    assert!(matches!(r.stop, Stop::Settled { .. }), "{:?}", r.stop);
    let reading = &anacomp::machine::bookkeeping::readings(&p, &r.meters)[0];
    assert!(
        (reading.integral_square.unwrap() - 0.5).abs() < 1e-8,
        "{reading:?}"
    );
    assert!((r.meters[0] + 12.5).abs() < 1e-6);
}

#[test]
fn sweep_ranges_are_exact_decimals() {
    let v = anacomp::study::parse_range("0:1:0.1").unwrap();
    assert_eq!(v.len(), 11);
    assert_eq!(v[3], 0.3, "no 0.30000000000000004");
    assert_eq!(
        anacomp::study::parse_range("-0.1:0.3:0.01").unwrap()[17],
        0.07
    );
    use anacomp::study::RangeError;
    let refused = anacomp::study::parse_range("0:1:0.3").unwrap_err();
    assert_eq!(refused, RangeError::NotWhole("0:1:0.3".into()));
    assert_eq!(
        refused.to_string(),
        "`0:1:0.3`: TO − FROM is not a whole number of steps"
    );
    // Each refusal carries the input at fault.
    assert_eq!(
        anacomp::study::parse_range("0:x:0.1"),
        Err(RangeError::NotNumber {
            part: "x".into(),
            range: "0:x:0.1".into()
        })
    );
    assert_eq!(
        anacomp::study::parse_range("1:0:0.1"),
        Err(RangeError::Backwards("1:0:0.1".into()))
    );
    let many = anacomp::study::parse_range("0:1:1e-9").unwrap_err();
    assert!(
        matches!(&many, RangeError::TooMany { points, range } if *points > 1e9 && range == "0:1:1e-9"),
        "{many:?}"
    );
    assert_eq!(
        many.to_string(),
        "`0:1:1e-9` has 1.000e9 points; at most 10001"
    );
}

#[test]
fn a_transient_too_long_for_the_step_is_refused_with_the_values_at_fault() {
    use anacomp::machine::program::OptionsError;
    let p = crate::helpers::airplane("cruise", [0.0; 4]);
    let refused = anacomp::study::transient_request(&p, 0.001).unwrap_err();
    assert_eq!(
        refused,
        OptionsError::MaxTime {
            max_time: 0.001,
            step: p.defaults.step
        }
    );
    // The command line's share: exit 2 with the option named.
    assert_cmd::Command::cargo_bin("anacomp")
        .unwrap()
        .current_dir(crate::helpers::root())
        .args(["transient", "patchboards/airplane.ron", "--pots"])
        .args([
            "patchboards/cruise.ron",
            "--vary",
            "K3=0",
            "--time",
            "0.001",
        ])
        .assert()
        .code(2)
        .stderr(predicates::str::contains(format!(
            "--time 0.001: {refused}"
        )));
}
