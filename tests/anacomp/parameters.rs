//! Parameters that drive several pots (a law per pot), and `--seed`
//! reseeding every noise generator: each against a closed form or the
//! same board written out by hand.

use std::path::Path;

use assert_cmd::Command;

use anacomp::machine::board::{self, LoadedBoard};
use anacomp::machine::compiler::{self, Settings};
use anacomp::machine::engine;
use anacomp::machine::setup::Compiled;
use anacomp::study::Study;

use crate::helpers::{assert_rel, root};

fn anacomp() -> Command {
    Command::cargo_bin("anacomp").unwrap()
}

fn two_pot_path() -> std::path::PathBuf {
    root().join("patchboards/examples/two_pot_parameter.ron")
}

/// The decay rate the example's parameter A gives: P_1 = 0.1·A and
/// P_2 = 0.2/A on the two inputs of the one integrator.
fn rate(a: f64) -> f64 {
    0.1 * a + 0.2 / a
}

fn compile_sets(b: &LoadedBoard, sets: &[(&str, f64)]) -> Result<Compiled, String> {
    let settings = Settings {
        sets: sets.iter().map(|(k, v)| (k.to_string(), *v)).collect(),
        ..Settings::default()
    };
    compiler::compile(b, &settings).map_err(|e| e.to_string())
}

fn pot(p: &Compiled, name: &str) -> f64 {
    p.setup
        .pots
        .iter()
        .find(|(n, _, _)| n == name)
        .map(|(_, v, _)| *v)
        .unwrap_or_else(|| panic!("pot {name}"))
}

#[test]
fn one_parameter_sets_each_of_its_pots_through_its_own_law() {
    let b = board::load_board(&two_pot_path()).unwrap();
    for a in [0.5, 2.0, 4.0] {
        let p = compile_sets(&b, &[("A", a)]).unwrap();
        assert_rel(pot(&p, "P_1"), 0.1 * a, 1e-15, "P_1 = 0.1·A");
        assert_rel(pot(&p, "P_2"), 0.2 / a, 1e-15, "P_2 = 0.2/A");
        let run = engine::run(&p);
        assert!(run.is_valid(), "A = {a}: {:?}", run.stop);
        let reading = anacomp::machine::bookkeeping::readings(&p, &run.meters);
        // ∫ x² dt = x0² / (2k), x0 = 1.
        assert_rel(
            reading[0].integral_square.unwrap(),
            1.0 / (2.0 * rate(a)),
            1e-8,
            "∫ x² dt against 1/(2k)",
        );
    }
}

#[test]
fn a_sweep_of_the_parameter_turns_both_pots() {
    let b = board::load_board(&two_pot_path()).unwrap();
    let st = Study::new(&b, None, None).unwrap();
    let values = [1.0, 1.5, 3.0];
    let evals = st.sweep("A", &values, &[], &|| {});
    for (a, ev) in values.iter().zip(&evals) {
        assert!(ev.outcome.status.valid(), "A = {a}");
        assert_rel(
            ev.mean_squares[0],
            1.0 / (2.0 * rate(*a)),
            1e-8,
            "sweep point",
        );
    }
}

#[test]
fn each_driven_pot_is_checked_and_refused_with_its_own_name() {
    let b = board::load_board(&two_pot_path()).unwrap();
    // A = 0.1 puts P_2 at 2: refused with the repatch that serves.
    let e = compile_sets(&b, &[("A", 0.1)]).unwrap_err();
    assert!(e.contains("needs pot P_2 at 2.0000, above 1.0000"), "{e}");
    assert!(e.contains("gain-10 input"), "{e}");
    // A reciprocal law takes no value ≤ 0.
    let e = compile_sets(&b, &[("A", -1.0)]).unwrap_err();
    assert!(e.contains("A = -1 is not a usable value"), "{e}");
    // Neither pot can be dialled past the parameter.
    let settings = Settings {
        overrides: vec![("P_2".into(), 0.3)],
        ..Settings::default()
    };
    let e = compiler::compile(&b, &settings).unwrap_err().to_string();
    assert!(
        e.contains("sets pot P_2, which the parameter A drives"),
        "{e}"
    );
}

/// The example board with its parameter's `also` list replaced.
fn with_also(also: &str) -> String {
    let text = std::fs::read_to_string(two_pot_path()).unwrap();
    let from = "also: [(pot: \"P_2\", law: Reciprocal, pot_per_unit: 0.2)]";
    assert!(text.contains(from));
    text.replace(from, also)
}

#[test]
fn a_bad_drive_is_refused_at_its_place() {
    let parse = |t: &str| board::parse_board(t, Path::new("t.ron")).unwrap();
    let e = compile_sets(
        &parse(&with_also("also: [(pot: \"P_9\", pot_per_unit: 0.2)]")),
        &[],
    )
    .unwrap_err();
    assert!(
        e.contains("t.ron:") && e.contains("sets `P_9`, which is not a pot on this board"),
        "{e}"
    );
    let e = compile_sets(
        &parse(&with_also("also: [(pot: \"P_1\", pot_per_unit: 0.2)]")),
        &[],
    )
    .unwrap_err();
    assert!(e.contains("names pot `P_1` twice"), "{e}");
    let e = compile_sets(
        &parse(&with_also("also: [(pot: \"P_2\", pot_per_unit: -0.2)]")),
        &[],
    )
    .unwrap_err();
    assert!(
        e.contains("pot_per_unit = -0.2 (pot P_2) is not usable"),
        "{e}"
    );
    // A proportional drive without an inverted feed takes no negative value.
    let e = compile_sets(
        &parse(&with_also("also: [(pot: \"P_2\", pot_per_unit: 0.2)]")),
        &[("A", -1.0)],
    )
    .unwrap_err();
    assert!(e.contains("no inverted feed for pot P_1 of A"), "{e}");
}

#[test]
fn the_command_line_sets_both_pots_and_shows_them() {
    let out = anacomp()
        .arg("show")
        .arg(two_pot_path())
        .args(["--set", "A=4"])
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{text}");
    assert!(
        text.contains("P_1 = 0.4000") && text.contains("P_2 = 0.0500"),
        "{text}"
    );
}

/// A board of two noise generators through two filters, seeds written out.
fn two_noises(seed_a: u64, seed_b: u64) -> String {
    format!(
        r#"Board(
    title: "two noises",
    machine: (step: 0.01, max_time: 50.0, record_interval: 0.05),
    time: (problem_per_macsec: 1.0, problem_unit: "s", real_seconds_per_macsec: 1.0),
    components: [
        Noise(name: "NA", rms: 20.0, interval: 0.05, seed: {seed_a}),
        Noise(name: "NB", rms: 20.0, interval: 0.05, seed: {seed_b}),
        Integrator(name: "Y", inputs: [1, 1, 1]),
        Pot(name: "P_T"),
        Squarer(name: "SQ"), Pot(name: "P_M"),
        Integrator(name: "M", inputs: [1]),
    ],
    wires: [
        ("NA", "Y.in1"), ("NB", "Y.in2"), ("Y", "P_T.in"), ("P_T", "Y.in3"),
        ("Y", "SQ.in"), ("SQ", "P_M.in"), ("P_M", "M.in1"),
    ],
    pots: {{ "P_T": 1.0, "P_M": 0.1 }},
    variables: [(name: "y", unit: "", at: "Y", volts_per_unit: 20.0)],
    recorder: ["Y"],
    meters: [(name: "y2", integrator: "M")],
)"#
    )
}

fn final_meter(text: &str, seed: Option<u64>) -> f64 {
    let b = board::parse_board(text, Path::new("t.ron")).unwrap();
    let settings = Settings {
        seed,
        ..Settings::default()
    };
    let p = compiler::compile(&b, &settings).unwrap();
    assert_eq!(p.setup.seed, seed);
    let run = engine::run(&p);
    anacomp::machine::bookkeeping::readings(&p, &run.meters)[0]
        .integral_square
        .unwrap()
}

#[test]
fn a_seed_reseeds_generator_j_with_seed_plus_j_times_two_to_the_32() {
    let given = final_meter(&two_noises(3, 4), None);
    let reseeded = final_meter(&two_noises(3, 4), Some(10));
    let by_hand = final_meter(&two_noises(10, 10 + (1 << 32)), None);
    assert_eq!(reseeded.to_bits(), by_hand.to_bits());
    assert_ne!(given.to_bits(), reseeded.to_bits(), "a new seed, new noise");
}

#[test]
fn run_and_sweep_take_a_seed_and_say_so() {
    let board = root().join("patchboards/examples/noise_filter.ron");
    let dir = tempfile::tempdir().unwrap();
    let run = |seed: Option<&str>| {
        let mut c = anacomp();
        c.arg("run").arg(&board).arg("--out").arg(dir.path());
        if let Some(s) = seed {
            c.args(["--seed", s]);
        }
        let out = c.output().unwrap();
        assert!(out.status.success(), "{out:?}");
        String::from_utf8(out.stdout).unwrap()
    };
    let reading = |text: &str| {
        text.lines()
            .find(|l| l.starts_with("y2"))
            .map(|l| l.split_whitespace().nth(1).unwrap().to_string())
            .unwrap()
    };
    let own = run(None);
    let one = run(Some("1"));
    let two = run(Some("2"));
    // The board's generator has seed 1: --seed 1 changes nothing.
    assert_eq!(reading(&own), reading(&one));
    assert_ne!(reading(&own), reading(&two));
    assert!(two.contains("step 0.01 macsec   seed 2"), "{two}");
    let out = anacomp()
        .arg("sweep")
        .arg(&board)
        .args(["--vary", "P_T=0.5:1:0.5", "--seed", "2", "--json", "--out"])
        .arg(dir.path())
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{text}");
    assert!(text.contains("\"seed\":2"), "{text}");
}

#[test]
fn the_console_reseeds_and_undo_takes_it_back() {
    use anacomp::console::session::{Reply, Session};
    let board = root().join("patchboards/examples/noise_filter.ron");
    let dir = tempfile::tempdir().unwrap();
    let mut s = Session::open(&board, None, dir.path()).unwrap();
    let mut say = |line: &str| match s.execute(line) {
        Ok(Reply::Text(t)) => t,
        Ok(Reply::Quit) => panic!("quit"),
        Err(e) => format!("error: {e}"),
    };
    let y2 = |text: &str| {
        let words: Vec<&str> = text.split_whitespace().collect();
        let at = words
            .iter()
            .position(|w| *w == "y2")
            .unwrap_or_else(|| panic!("{text}"));
        words[at + 1].to_string()
    };
    let own = y2(&say("run"));
    assert_eq!(say("seed 2"), "noise generators reseeded from 2\n");
    let two = y2(&say("run"));
    assert_ne!(own, two);
    assert!(say("show").contains("noise seed 2"));
    assert!(say("seed x").contains("`x` is not a seed"));
    say("undo");
    assert_eq!(y2(&say("run")), own);
    // The same as `anacomp run --seed 2`.
    let b = board::load_board(&board).unwrap();
    let p = compiler::compile(
        &b,
        &Settings {
            seed: Some(2),
            ..Settings::default()
        },
    )
    .unwrap();
    let r = engine::run(&p);
    let volts = r.meters[0];
    assert_eq!(
        two,
        anacomp::present::show(volts, anacomp::present::Quantity::Reading)
    );
    // A board without noise has nothing to reseed.
    let mut plain = Session::open(&two_pot_path(), None, dir.path()).unwrap();
    let e = plain.execute("seed 3").unwrap_err().to_string();
    assert!(e.contains("no noise generator"), "{e}");
}
