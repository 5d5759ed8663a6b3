//! The exit codes exactly as README's table gives them, one test per code:
//! 0 good; 1 bad input in a file (file, line:column, component, hint);
//! 2 bad command line (clap's own errors and every value error in an
//! argument); 3 a run overloaded, diverged or did not settle; 4 `check`
//! failed.

use assert_cmd::Command;
use predicates::prelude::PredicateBooleanExt;
use predicates::str::contains;

use crate::helpers::{fig3_path, root};

fn anacomp() -> Command {
    Command::cargo_bin("anacomp").unwrap()
}

fn fig3() -> String {
    fig3_path().to_str().unwrap().to_string()
}

#[test]
fn exit_0_a_good_run() {
    anacomp()
        .args(["run", &fig3(), "--no-plot"])
        .assert()
        .code(0)
        .stdout(contains("settled at"))
        .stderr("");
}

#[test]
fn exit_1_bad_input_in_a_file_names_file_line_column_component_and_hint() {
    let dir = tempfile::tempdir().unwrap();
    let sheet = dir.path().join("sheet.ron");
    std::fs::write(
        &sheet,
        "PotSheet(\n  title: \"x\",\n  pots: { \"P_DAMP\": 3.0 },\n)",
    )
    .unwrap();
    anacomp()
        .args(["run", &fig3(), "--no-plot", "--pots"])
        .arg(&sheet)
        .assert()
        .code(1)
        .stderr(contains(
            "sheet.ron:3:11: `P_DAMP`: pot setting 3 is outside 0.0000…1.0000",
        ))
        .stderr(contains("    hint: "));
    // A board file that cannot be read is bad input too.
    anacomp()
        .args(["run", "no/such/board.ron"])
        .assert()
        .code(1)
        .stderr(contains("cannot read no/such/board.ron"));
}

#[test]
fn exit_2_bad_command_line_for_clap_errors_and_every_value_error() {
    let airplane = root().join("patchboards/airplane.ron");
    let airplane = airplane.to_str().unwrap();
    let cases: &[(&[&str], &str)] = &[
        // clap's own.
        (
            &["run", "--no-such-flag"],
            "unexpected argument '--no-such-flag'",
        ),
        // Values, each with its reason.
        (
            &["run", &fig3(), "--step", "0"],
            "0 macsecs: a length of machine time must be positive",
        ),
        (
            &["run", &fig3(), "--max-time", "-1"],
            "-1 macsecs: a length of machine time must be positive",
        ),
        (
            &["check", &fig3(), "--tolerance", "nan"],
            "NaN is not a finite number",
        ),
        (
            &["sweep", airplane, "--vary", "K1"],
            "--vary `K1` is not NAME=…",
        ),
        (
            &["run", &fig3(), "--pot", "P_DAMP=1.2"],
            "`P_DAMP`: pot setting 1.2 is outside 0.0000…1.0000",
        ),
        (
            &["sweep", airplane, "--vary", "K1=0:1:0.1", "--name", "../x"],
            "--name \"../x\" is not a plain file name",
        ),
    ];
    for (args, message) in cases {
        anacomp()
            .args(*args)
            .assert()
            .code(2)
            .stderr(contains(*message))
            .stdout("");
    }
}

#[test]
fn exit_3_a_run_that_overloaded_diverged_or_did_not_settle() {
    // Overloaded: the meter amplifier past the reference.
    anacomp()
        .args(["run", &fig3(), "--pot", "P_METER=1", "--no-plot"])
        .assert()
        .code(3)
        .stderr(contains("`M`: overloaded").and(contains("hint:")));
    // A board that runs its full length (no meters) and overloads says so,
    // not that it did not settle: x0 = 2 units, A = 100 V/macsec².
    let relay = root().join("patchboards/examples/relay_oscillator.ron");
    anacomp()
        .args(["run", relay.to_str().unwrap(), "--no-plot"])
        .args(["--pot", "P_X0=1", "--pot", "P_AN=1", "--pot", "P_AP=1"])
        .assert()
        .code(3)
        .stderr(contains("`V`: overloaded").and(contains("did not settle").not()));
    // Not settled: too short a run for the meter.
    anacomp()
        .args(["run", &fig3(), "--max-time", "5", "--no-plot"])
        .assert()
        .code(3)
        .stderr(contains("the meters did not settle within 5 macsecs"));
    // Diverged: the airplane unstable at K1 = −0.2.
    let board = root().join("patchboards/airplane.ron");
    let sheet = root().join("patchboards/cruise.ron");
    anacomp()
        .args(["run", board.to_str().unwrap(), "--pots"])
        .arg(&sheet)
        .args(["--set", "K1=-0.2", "--no-plot"])
        .assert()
        .code(3)
        .stderr(contains("the board diverged"));
}

#[test]
fn exit_4_check_failed() {
    // A step so coarse that RK4 misses the exact value by far more than 1e-6.
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(fig3_path())
        .unwrap()
        .replace("step: 0.01", "step: 0.5");
    let coarse = dir.path().join("coarse.ron");
    std::fs::write(&coarse, text).unwrap();
    anacomp()
        .args(["check", coarse.to_str().unwrap(), "--no-plot"])
        .assert()
        .code(4)
        .stdout(contains("agreement FAILED"))
        .stderr(contains("the methods disagree by").and(contains("more than the tolerance 1e-6")));
    // A meter with nothing to compare (its pot at 0) fails too.
    anacomp()
        .args(["check", &fig3(), "--pot", "P_METER=0", "--no-plot"])
        .assert()
        .code(4)
        .stderr(contains(
            "the check failed: meter x2 has no RK4 reading (a pot in its chain is at 0)",
        ));
}

#[test]
fn completions_and_the_manual_page_are_printed() {
    let run = |args: &[&str]| {
        std::process::Command::new(env!("CARGO_BIN_EXE_anacomp"))
            .args(args)
            .output()
            .unwrap()
    };
    let bash = run(&["completions", "bash"]);
    assert_eq!(bash.status.code(), Some(0));
    let text = String::from_utf8_lossy(&bash.stdout);
    assert!(
        text.contains("_anacomp()") && text.contains("turbulence"),
        "{text}"
    );
    let man = run(&["man"]);
    assert_eq!(man.status.code(), Some(0));
    assert!(String::from_utf8_lossy(&man.stdout).contains(".TH anacomp 1"));
}

#[test]
fn run_json_parses_and_carries_the_exact_reading() {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_anacomp"))
        .args(["run", "patchboards/fig3_etkin.ron", "--json", "--no-plot"])
        .current_dir(crate::helpers::root())
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(0));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("one JSON object");
    assert_eq!(v["schema"], "anacomp-run-1");
    assert_eq!(v["valid"], true);
    assert_eq!(v["stop"]["kind"], "settled");
    let x2 = v["meters"][0]["integral_square"].as_f64().unwrap();
    let exact = crate::exact::second_order_integral_square(1.2, 10.0, 0.1);
    assert!((x2 / exact - 1.0).abs() < 1e-6, "{x2} vs {exact}");
}

#[test]
fn exit_3_a_transient_that_overloads_and_its_status_per_run() {
    // K1 = 0.5 alone makes the cruise airplane unstable (its eigenvalues,
    // checked here independently of the run), so its transient must leave
    // the machine's ±100 V; K1 = 0 stays inside.
    let board = root().join("patchboards/airplane.ron");
    let sheet = root().join("patchboards/cruise.ron");
    let b = anacomp::machine::board::load_board(&board).unwrap();
    let s = anacomp::machine::board::load_sheet(&sheet).unwrap();
    let p = anacomp::machine::compiler::compile(
        &b,
        &anacomp::machine::compiler::Settings {
            sheet: Some(&s),
            sets: vec![("K1".into(), 0.5)],
            ..Default::default()
        },
    )
    .unwrap();
    assert!(
        anacomp::analysis::linear::Stability::of(&p)
            .unstable_mode()
            .is_some()
    );
    let dir = tempfile::tempdir().unwrap();
    anacomp()
        .args([
            "transient",
            board.to_str().unwrap(),
            "--pots",
            sheet.to_str().unwrap(),
            "--vary",
            "K1=0,0.5",
            "--out",
            dir.path().to_str().unwrap(),
        ])
        .assert()
        .code(3)
        .stdout(contains(
            "K1 = 0: ran to τ = 30 macsecs, every amplifier inside ±100 V",
        ))
        .stdout(contains("K1 = 0.5: OVERLOAD "))
        .stderr(contains("1 of 2 runs failed"));
    assert!(
        dir.path()
            .join("airplane-cruise-transient-K1=0,0.5.png")
            .exists()
    );
}
