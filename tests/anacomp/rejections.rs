//! Every rejection the compiler promises, with its message checked: file,
//! line:column, component and what to do.

use crate::helpers::{compile_text, compile_with, fig3_path, load};

/// A valid little board to break in each test.
fn base() -> String {
    r#"Board(
    title: "reject",
    time: (problem_per_macsec: 1.0, problem_unit: "s", real_seconds_per_macsec: 1.0),
    components: [
        Reference(name: "R", polarity: Plus),
        Pot(name: "K"),
        Integrator(name: "I", inputs: [1]),
        Squarer(name: "Q"),
    ],
    wires: [
        ("R", "K.in"),
        ("K", "I.in1"),
        ("I", "Q.in"),
    ],
    pots: { "K": 0.5 },
)"#
    .to_string()
}

fn err(text: &str) -> String {
    compile_text(text)
        .expect_err("should be rejected")
        .to_string()
}

#[test]
fn base_board_compiles() {
    compile_text(&base()).unwrap();
}

#[test]
fn unknown_component_in_a_wire() {
    let e = err(&base().replace(r#"("I", "Q.in")"#, r#"("J", "Q.in")"#));
    assert!(
        e.contains("test.ron:13:10: `J`: wire from unknown component `J`"),
        "{e}"
    );
}

#[test]
fn unknown_jack_names_the_jacks_there_are() {
    let e = err(&base().replace(r#""Q.in""#, r#""Q.in2""#));
    assert!(
        e.contains("test.ron:13:15: `Q.in2`: squarer `Q` has no jack `in2`"),
        "{e}"
    );
    assert!(e.contains("its jacks are: in"), "{e}");
}

#[test]
fn duplicate_names() {
    let e = err(&base().replace(r#"Squarer(name: "Q")"#, r#"Squarer(name: "K")"#));
    assert!(
        e.contains("test.ron:8:23: `K`: duplicate component name `K`"),
        "{e}"
    );
}

#[test]
fn input_wired_to_nothing() {
    let e = err(&base().replace(r#"inputs: [1]"#, r#"inputs: [1, 10]"#));
    assert!(
        e.contains("test.ron:7:26: `I`: input `I.in2` is wired to nothing"),
        "{e}"
    );
    assert!(e.contains("hint: patch a cord to it"), "{e}");
}

#[test]
fn two_outputs_driving_one_input() {
    let e = err(&base().replace(r#"("I", "Q.in"),"#, r#"("I", "Q.in"), ("K", "Q.in"),"#));
    assert!(
        e.contains(
            "test.ron:13:30: `Q.in`: two outputs drive one input: `I` and `K` both wired to `Q.in`"
        ),
        "{e}"
    );
}

#[test]
fn gain_other_than_1_or_10() {
    let e = err(&base().replace(r#"inputs: [1]"#, r#"inputs: [5]"#));
    assert!(
        e.contains(
            "test.ron:7:26: `I`: input in1 has gain 5; the machine's inputs have gain 1 or 10"
        ),
        "{e}"
    );
    assert!(
        e.contains("hint: realise other coefficients as a pot"),
        "{e}"
    );
}

#[test]
fn pot_above_one_in_the_board() {
    let e = err(&base().replace(r#""K": 0.5"#, r#""K": 1.2"#));
    assert!(
        e.contains("test.ron:15:13: `K`: pot setting 1.2 is outside 0.0000…1.0000"),
        "{e}"
    );
    assert!(e.contains("gain-10 input or another amplifier"), "{e}");
}

#[test]
fn pot_above_one_on_the_command_line() {
    let b = load(&fig3_path());
    let e = compile_with(&b, &[("P_DAMP", 1.5)])
        .unwrap_err()
        .to_string();
    assert!(e.contains("`P_DAMP`: pot setting 1.5 is outside"), "{e}");
}

#[test]
fn negative_pot_and_unknown_pot() {
    let b = load(&fig3_path());
    let e = compile_with(&b, &[("P_DAMP", -0.1), ("P_NOPE", 0.5)])
        .unwrap_err()
        .to_string();
    assert!(e.contains("`P_DAMP`: pot setting -0.1 is outside"), "{e}");
    assert!(
        e.contains("`P_NOPE`: `P_NOPE` is not a pot on this board"),
        "{e}"
    );
    assert!(e.contains("(2 problems)"), "all problems at once: {e}");
}

#[test]
fn loop_through_a_squarer_with_no_integrator() {
    // Q feeds K feeds Q: Q = (k·Q)²/100 has no integrator to break it.
    let text = base()
        .replace(r#"("R", "K.in"),"#, r#"("Q", "K.in"),"#)
        .replace(r#"("I", "Q.in")"#, r#"("K", "Q.in")"#)
        .replace(r#"("K", "I.in1"),"#, r#"("R", "I.in1"),"#);
    let e = err(&text);
    assert!(
        e.contains("test.ron:8:23: `Q`: loop through squarer with no integrator in it: Q → K → Q"),
        "{e}"
    );
}

#[test]
fn all_problems_are_reported_together() {
    let text = base()
        .replace(r#"inputs: [1]"#, r#"inputs: [3, 1]"#)
        .replace(r#""K": 0.5"#, r#""K": 2.0"#);
    let e = err(&text);
    assert!(
        e.contains("gain 3")
            && e.contains("I.in2` is wired to nothing")
            && e.contains("pot setting 2"),
        "{e}"
    );
}

#[test]
fn malformed_ron_and_unknown_fields_carry_line_and_column() {
    let e = err(&base().replace("inputs: [1]", "inputz: [1]"));
    assert!(
        e.starts_with("test.ron:7:31: not a valid patchboard"),
        "{e}"
    );
    assert!(e.contains("inputz"), "{e}");
    let e = err(&base().replace(r#"("K", "I.in1"),"#, r#"("K" "I.in1"),"#));
    assert!(
        e.starts_with("test.ron:12:14: not a valid patchboard"),
        "{e}"
    );
}

#[test]
fn a_run_longer_than_max_steps_is_refused_with_the_way_to_raise_it() {
    let board = base().replace(
        r#"title: "reject","#,
        r#"title: "reject", machine: (step: 0.01, max_time: 1e12),"#,
    );
    let e = err(&board);
    assert!(e.contains("test.ron:2:32: `machine`"), "{e}");
    assert!(
        e.contains("takes 1e14 steps, more than max_steps = 10000000"),
        "{e}"
    );
    assert!(e.contains("raise machine.max_steps"), "{e}");
}

#[test]
fn subnormal_and_tiny_steps_are_refused() {
    for step in ["1e-320", "1e-9"] {
        let board = base().replace(
            r#"title: "reject","#,
            &format!(r#"title: "reject", machine: (step: {step}, max_time: 1.0),"#),
        );
        let e = err(&board);
        assert!(
            e.contains("is not usable: it must be a finite number of at least 1e-6 macsec"),
            "{step}: {e}"
        );
    }
}

#[test]
fn a_meter_chain_through_a_pot_that_feeds_itself_names_the_loop() {
    let board = r#"Board(
    title: "self-fed pot",
    components: [Pot(name: "P"), Integrator(name: "M", inputs: [1])],
    wires: [("P", "P.in"), ("P", "M.in1")],
    pots: { "P": 0.5 },
    variables: [],
    meters: [(name: "m", integrator: "M")],
)"#;
    let e = err(board);
    assert!(e.contains("the meter's chain runs in a loop: P ← P"), "{e}");
}

mod names {
    use anacomp::machine::board;
    use anacomp::machine::compiler::{self, Settings};

    use crate::helpers::root;

    fn airplane_with(sets: &[(&str, f64)], pots: &[(&str, f64)]) -> Result<(), String> {
        let b = board::load_board(&root().join("patchboards/airplane.ron")).unwrap();
        let s = board::load_sheet(&root().join("patchboards/cruise.ron")).unwrap();
        let settings = Settings {
            sheet: Some(&s),
            sets: sets.iter().map(|(k, v)| (k.to_string(), *v)).collect(),
            overrides: pots.iter().map(|(k, v)| (k.to_string(), *v)).collect(),
            ..Settings::default()
        };
        compiler::compile(&b, &settings)
            .map(|_| ())
            .map_err(|e| e.to_string())
    }

    #[test]
    fn misspelt_pot_and_parameter_names_get_did_you_mean() {
        let e = airplane_with(&[("K33", 250.0)], &[]).unwrap_err();
        assert!(
            e.contains("`K33` is not a parameter") && e.contains("did you mean K3?"),
            "{e}"
        );
        let e = airplane_with(&[], &[("P_QQQ", 0.1)]).unwrap_err();
        assert!(e.contains("did you mean P_QQ?"), "{e}");
    }

    #[test]
    fn parameter_and_pot_names_match_regardless_of_case() {
        airplane_with(&[("k3", 250.0)], &[("p_qq", 0.12)]).unwrap();
    }

    #[test]
    fn a_pot_set_both_directly_and_through_its_parameter_is_refused_naming_both() {
        let e = airplane_with(&[("K3", 250.0)], &[("P_K3", 0.05)]).unwrap_err();
        assert!(
            e.contains("--pot P_K3=0.05 and --set K3=250 both set pot P_K3"),
            "{e}"
        );
    }

    #[test]
    fn a_pot_that_a_parameter_drives_takes_the_parameter_not_a_pot() {
        let e = airplane_with(&[], &[("P_K3", 0.025)]).unwrap_err();
        assert!(
            e.contains("--pot P_K3=0.025 sets pot P_K3, which the parameter K3 drives"),
            "{e}"
        );
        assert!(e.contains("give --set K3=VALUE instead"), "{e}");
    }

    #[test]
    fn a_sheet_for_another_board_is_one_problem_that_says_so() {
        let b = board::load_board(&root().join("patchboards/fig3_etkin.ron")).unwrap();
        let s = board::load_sheet(&root().join("patchboards/cruise.ron")).unwrap();
        let e = compiler::compile(
            &b,
            &Settings {
                sheet: Some(&s),
                ..Settings::default()
            },
        )
        .unwrap_err();
        assert_eq!(e.0.len(), 1, "{e}");
        assert!(
            e.to_string()
                .contains("this sheet belongs to another board"),
            "{e}"
        );
        assert!(e.to_string().contains("cruise.ron:"), "{e}");
    }
}

/// A part file run alone (issue 10): one problem that says it is a part of
/// the boards that include it and which to run, instead of its open inputs
/// and unset pots one by one.
mod part_files {
    use std::path::Path;

    use anacomp::machine::board::{self, LoadedSheet};
    use anacomp::machine::compiler::{self, Settings};
    use anacomp::machine::diagnostics::Problems;

    use crate::helpers::root;

    fn compile_part(part: &Path, sheet: Option<&LoadedSheet>) -> Problems {
        let b = board::load_board(part).unwrap();
        compiler::compile(
            &b,
            &Settings {
                sheet,
                ..Settings::default()
            },
        )
        .unwrap_err()
    }

    #[test]
    fn a_figure_with_the_whole_boards_sheet_names_its_boards_and_the_command() {
        let part = root().join("patchboards/fig7_moment.ron");
        let cruise = root().join("patchboards/cruise.ron");
        let s = board::load_sheet(&cruise).unwrap();
        let e = compile_part(&part, Some(&s));
        assert_eq!(e.0.len(), 1, "{e}");
        let p = &e.0[0];
        assert_eq!(p.file.as_deref(), Some(part.as_path()), "{e}");
        assert!(
            p.message.starts_with(
                "this is a part file of airplane.ron, airplane_dryden.ron, \
                 airplane_ramp.ron and airplane_turbulence.ron, not a board to run alone"
            ),
            "{e}"
        );
        let whole = root().join("patchboards/airplane.ron");
        let hint = format!(
            "run the whole board: `anacomp run {} --pots {}`",
            whole.display(),
            cruise.display()
        );
        assert_eq!(p.hint.as_deref(), Some(hint.as_str()), "{e}");
    }

    #[test]
    fn a_figure_alone_is_one_problem_not_its_open_inputs_and_unset_pots() {
        let e = compile_part(&root().join("patchboards/fig7_moment.ron"), None);
        assert_eq!(e.0.len(), 1, "{e}");
        assert!(
            e.0[0].message.ends_with(
                "its inputs from the rest of the board are open and pots have no setting"
            ),
            "{e}"
        );
        let whole = root().join("patchboards/airplane.ron");
        assert_eq!(
            e.0[0].hint.as_deref(),
            Some(format!("run the whole board: `anacomp run {}`", whole.display()).as_str())
        );
    }

    #[test]
    fn the_suggested_board_is_one_the_sheet_fits() {
        // cruise_turbulence.ron sets P_GN, a pot of the turbulence boards only.
        let s = board::load_sheet(&root().join("patchboards/cruise_turbulence.ron")).unwrap();
        let e = compile_part(&root().join("patchboards/fig9_meters.ron"), Some(&s));
        let hint = e.0[0].hint.clone().unwrap();
        assert!(
            hint.contains("airplane_dryden.ron --pots")
                || hint.contains("airplane_turbulence.ron --pots"),
            "{hint}"
        );
    }

    /// A board `whole.ron` with the part `part.ron` in a scratch directory.
    fn scratch(part: &str) -> tempfile::TempDir {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(
            dir.path().join("whole.ron"),
            r#"Board(title: "whole", include: ["part.ron"],
                components: [Reference(name: "R", polarity: Plus)],
                wires: [("R", "K.in")])"#,
        )
        .unwrap();
        std::fs::write(dir.path().join("part.ron"), part).unwrap();
        dir
    }

    #[test]
    fn a_parts_own_mistakes_follow_the_one_problem() {
        let dir = scratch(
            r#"Board(title: "part",
                components: [Pot(name: "K"), Integrator(name: "I", inputs: [1]), Squarer(name: "Q")],
                wires: [("K", "I.in1"), ("J", "Q.in")],
                pots: { "K": 0.5 })"#,
        );
        let e = compile_part(&dir.path().join("part.ron"), None);
        assert_eq!(e.0.len(), 2, "{e}");
        assert!(
            e.0[0]
                .message
                .starts_with("this is a part file of whole.ron"),
            "{e}"
        );
        assert!(
            e.0[1].message.contains("wire from unknown component `J`"),
            "{e}"
        );
        // The whole board has the same mistake, and is no part.
        let whole = board::load_board(&dir.path().join("whole.ron")).unwrap();
        let e = compiler::compile(&whole, &Settings::default())
            .unwrap_err()
            .to_string();
        assert!(e.contains("wire from unknown component `J`"), "{e}");
        assert!(!e.contains("part file"), "{e}");
    }

    #[test]
    fn a_part_that_is_complete_alone_runs_and_a_lone_board_keeps_its_list() {
        let complete = r#"Board(title: "part",
                components: [Reference(name: "S", polarity: Plus), Pot(name: "K"),
                             Integrator(name: "I", inputs: [1])],
                wires: [("S", "K.in"), ("K", "I.in1")],
                pots: { "K": 0.5 })"#;
        let dir = scratch(complete);
        let b = board::load_board(&dir.path().join("part.ron")).unwrap();
        compiler::compile(&b, &Settings::default()).unwrap();
        // Not included by any board: each open input is its own problem.
        std::fs::remove_file(dir.path().join("whole.ron")).unwrap();
        let open = complete.replace(r#"("S", "K.in"), "#, "");
        std::fs::write(dir.path().join("part.ron"), open).unwrap();
        let e = compile_part(&dir.path().join("part.ron"), None);
        assert_eq!(e.0.len(), 1, "{e}");
        assert!(
            e.0[0].message.contains("input `K.in` is wired to nothing"),
            "{e}"
        );
    }
}
