//! The command line as a user drives it.

use assert_cmd::Command;
use predicates::prelude::PredicateBooleanExt;
use predicates::str::contains;

use crate::exact::second_order_integral_square;
use crate::helpers::{fig3_path, root};

/// The reading (volts) and ∫x² dt printed on the `x2` meter line.
fn meter_line(text: &str) -> (f64, f64) {
    let line = text
        .lines()
        .find(|l| l.starts_with("x2 "))
        .expect("meter line");
    let fields: Vec<&str> = line.split_whitespace().collect();
    (fields[1].parse().unwrap(), fields[3].parse().unwrap())
}

fn anacomp() -> Command {
    Command::cargo_bin("anacomp").unwrap()
}

#[test]
fn run_fig3_prints_the_reading_and_writes_a_png_of_the_stated_size() {
    let dir = tempfile::tempdir().unwrap();
    let out = anacomp()
        .args([
            "run",
            fig3_path().to_str().unwrap(),
            "--out",
            dir.path().to_str().unwrap(),
        ])
        .assert()
        .success()
        .get_output()
        .stdout
        .clone();
    let text = String::from_utf8(out).unwrap();
    let exact = second_order_integral_square(1.2, 10.0, 0.1);
    let (volts, physical) = meter_line(&text);
    assert!(((physical - exact) / exact).abs() < 1e-6, "{text}");
    assert!(((volts + 0.125 * exact) / exact).abs() < 1e-6, "{text}");
    assert!(text.contains("settled at"), "{text}");
    let png = dir.path().join("fig3_etkin.png");
    let img = image::open(&png).expect("PNG decodes");
    assert_eq!(
        (img.width(), img.height()),
        (1200, anacomp::present::render::chart_height(4))
    );
    // Nothing but the PNG: no temporary files left behind.
    let names: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(names.len(), 1, "{names:?}");
}

#[test]
fn pot_override_on_the_command_line_reruns_with_the_new_setting() {
    // Meter pot 0.5 → 0.25: the voltmeter reads half, the physics is unchanged.
    let dir = tempfile::tempdir().unwrap();
    let exact = second_order_integral_square(1.2, 10.0, 0.1);
    let out = anacomp()
        .args([
            "run",
            fig3_path().to_str().unwrap(),
            "--pot",
            "P_METER=0.25",
            "--no-plot",
            "--out",
        ])
        .arg(dir.path())
        .assert()
        .success()
        .get_output()
        .stdout
        .clone();
    let text = String::from_utf8(out).unwrap();
    let (volts, _) = meter_line(&text);
    assert!(((volts + 0.0625 * exact) / exact).abs() < 1e-6, "{text}");
    assert!(text.contains("P_METER=0.2500"), "{text}");
}

#[test]
fn explain_shows_the_chain_of_factors() {
    anacomp()
        .args([
            "run",
            fig3_path().to_str().unwrap(),
            "--no-plot",
            "--explain",
        ])
        .assert()
        .success()
        .stdout(contains("pot P_METER at 0.5000 between squarer and meter"))
        .stdout(contains("scale factor 5 V/unit on x (squared)"))
        .stdout(contains("time scale: 1 macsec = 1 s"));
}

#[test]
fn csv_has_a_header_and_one_row_per_sample() {
    let dir = tempfile::tempdir().unwrap();
    anacomp()
        .args([
            "run",
            fig3_path().to_str().unwrap(),
            "--csv",
            "--no-plot",
            "--out",
        ])
        .arg(dir.path())
        .assert()
        .success();
    let csv = std::fs::read_to_string(dir.path().join("fig3_etkin.csv")).unwrap();
    // The provenance comments first, then the table.
    let mut lines = csv.lines().skip_while(|l| l.starts_with('#'));
    assert_eq!(lines.next().unwrap(), "time_macsec,F_V,X_V,V_V,M_V");
    let first: Vec<f64> = lines
        .next()
        .unwrap()
        .split(',')
        .map(|v| v.parse().unwrap())
        .collect();
    assert_eq!(first, vec![0.0, 50.0, 0.0, 0.0, 0.0], "IC: e_F = 5 · 10 V");
}

#[test]
fn bad_pot_is_refused_with_a_hint_and_nothing_written() {
    let dir = tempfile::tempdir().unwrap();
    anacomp()
        .args([
            "run",
            fig3_path().to_str().unwrap(),
            "--pot",
            "P_DAMP=1.2",
            "--out",
        ])
        .arg(dir.path())
        .assert()
        .code(2)
        .stderr(contains(
            "`P_DAMP`: pot setting 1.2 is outside 0.0000…1.0000",
        ))
        .stderr(contains("hint:"));
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
}

#[test]
fn malformed_assignment_is_a_usage_error() {
    anacomp()
        .args(["run", fig3_path().to_str().unwrap(), "--pot", "P_DAMP"])
        .assert()
        .code(2)
        .stderr(contains("is not NAME=VALUE"));
}

#[test]
fn missing_board_file_names_the_path() {
    anacomp()
        .args(["run", "no/such/board.ron"])
        .assert()
        .code(1)
        .stderr(contains("cannot read no/such/board.ron"));
}

#[test]
fn unwritable_output_directory_fails_cleanly() {
    let dir = tempfile::tempdir().unwrap();
    let blocker = dir.path().join("blocker");
    std::fs::write(&blocker, "a file where a directory should be").unwrap();
    anacomp()
        .args(["run", fig3_path().to_str().unwrap(), "--out"])
        .arg(blocker.join("sub"))
        .assert()
        .code(2)
        .stderr(contains("cannot write"))
        .stderr(contains("blocker"));
    assert_eq!(
        std::fs::read_dir(dir.path()).unwrap().count(),
        1,
        "only the blocker"
    );
}

#[test]
fn overload_exits_non_zero_naming_the_amplifier() {
    anacomp()
        .args([
            "run",
            fig3_path().to_str().unwrap(),
            "--pot",
            "P_METER=1",
            "--no-plot",
        ])
        .assert()
        .code(3)
        .stdout(contains("OVERLOAD  M first at"))
        .stderr(contains("`M`: overloaded"));
}

#[test]
fn pot_sheet_file_overrides_the_board() {
    let dir = tempfile::tempdir().unwrap();
    let sheet = dir.path().join("sheet.ron");
    std::fs::write(
        &sheet,
        "PotSheet(title: \"more damping\", pots: { \"P_DAMP\": 0.16 })",
    )
    .unwrap();
    let expect = second_order_integral_square(1.6, 10.0, 0.1);
    let out = anacomp()
        .args(["run", fig3_path().to_str().unwrap(), "--no-plot", "--pots"])
        .arg(&sheet)
        .assert()
        .success()
        .get_output()
        .stdout
        .clone();
    let text = String::from_utf8(out).unwrap();
    let (_, physical) = meter_line(&text);
    assert!(
        ((physical - expect) / expect).abs() < 1e-6,
        "{expect}: {text}"
    );
}

#[test]
fn bad_pot_sheet_points_at_its_line() {
    let dir = tempfile::tempdir().unwrap();
    let sheet = dir.path().join("sheet.ron");
    std::fs::write(
        &sheet,
        "PotSheet(\n  title: \"x\",\n  pots: { \"P_DAMP\": 3.0 },\n)",
    )
    .unwrap();
    anacomp()
        .args(["run", fig3_path().to_str().unwrap(), "--no-plot", "--pots"])
        .arg(&sheet)
        .assert()
        .code(1)
        .stderr(contains(
            "sheet.ron:3:11: `P_DAMP`: pot setting 3 is outside",
        ));
}

#[test]
fn show_prints_the_setting_sheet() {
    anacomp()
        .args(["show", fig3_path().to_str().unwrap()])
        .assert()
        .success()
        .stdout(contains("P_DAMP   0.1200  (board)"))
        .stdout(contains("V        integrator"))
        .stdout(contains("x          on X        5 V/unit"))
        .stdout(contains("OPEN JACKS     none"));
}

#[test]
fn no_arguments_reproduces_the_paper_into_out() {
    // The main job: `cargo run --release` with no arguments.
    let dir = tempfile::tempdir().unwrap();
    anacomp()
        .current_dir(dir.path())
        .assert()
        .success()
        .stdout(contains("wrote     out/report.md"));
    let report = std::fs::read_to_string(dir.path().join("out/report.md")).unwrap();
    // The set is whole by its manifest, written last, and no staging
    // directory is left.
    let set = anacomp::output::verify_set(&dir.path().join("out"), "report").expect("whole");
    assert!(set.iter().any(|f| f.ends_with("report.md")), "{set:?}");
    assert!(
        std::fs::read_dir(dir.path().join("out"))
            .unwrap()
            .all(|e| !e.unwrap().file_name().to_string_lossy().starts_with('.')),
        "a temporary left"
    );
    for section in [
        "Fig. 3",
        "Cruise (Sec. 3.3)",
        "Landing approach (Sec. 4.2)",
        "Every number the paper reports",
        "What the 1960 machine computed",
        "Linear analysis",
        "Dryden",
    ] {
        assert!(report.contains(section), "report lacks {section}");
    }
    // Every PNG the report links exists and decodes.
    for link in report.split("](").skip(1) {
        let name = &link[..link.find(')').unwrap()];
        if name.ends_with(".png") {
            let img = image::open(dir.path().join("out").join(name))
                .unwrap_or_else(|e| panic!("{name}: {e}"));
            assert!(img.width() == 1200 && img.height() >= 380, "{name}");
        }
    }
    let _ = root();
}

#[test]
fn sweep_writes_csv_and_png_and_marks_unstable_points() {
    let dir = tempfile::tempdir().unwrap();
    let board = root().join("patchboards/airplane.ron");
    let sheet = root().join("patchboards/cruise.ron");
    anacomp()
        .args([
            "sweep",
            board.to_str().unwrap(),
            "--pots",
            sheet.to_str().unwrap(),
            "--vary",
            "K1=-0.2:0.1:0.1",
            "--out",
        ])
        .arg(dir.path())
        .assert()
        .success()
        .stdout(contains("unstable"));
    let csv = std::fs::read_to_string(
        dir.path()
            .join("airplane-cruise-sweep-K1=-0.2..0.1..0.1.csv"),
    )
    .unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(lines.len(), 1 + 4, "{csv}");
    assert!(
        lines[0].starts_with("K1,status,n_mean_square_g²"),
        "{}",
        lines[0]
    );
    assert!(lines[1].starts_with("-0.2,unstable,"), "{}", lines[1]);
    assert!(lines[3].starts_with("0,settled,0.0558"), "{}", lines[3]);
    image::open(
        dir.path()
            .join("airplane-cruise-sweep-K1=-0.2..0.1..0.1.png"),
    )
    .unwrap();
}

#[test]
fn bad_sweep_ranges_are_refused_up_front() {
    let board = root().join("patchboards/airplane.ron");
    for (range, msg) in [
        ("K1=0:1", "is not FROM:TO:STEP"),
        ("K1=1:0:0.1", "runs backwards"),
        ("K1=0:1:0", "must be positive"),
        ("K1=0:1:0.3", "whole number of steps"),
        ("K9=0:1:0.5", "neither a parameter nor a pot"),
    ] {
        anacomp()
            .args(["sweep", board.to_str().unwrap(), "--vary", range])
            .assert()
            .code(2)
            .stderr(contains(msg));
    }
}

#[test]
fn a_gain_whose_pot_would_exceed_one_is_refused_with_the_repatch() {
    let board = root().join("patchboards/airplane.ron");
    anacomp()
        .args(["run", board.to_str().unwrap(), "--set", "K1=3", "--no-plot"])
        .assert()
        .code(2)
        .stderr(contains(
            "`K1`: K1 = 3 rad/g needs pot P_K1 at 1.5000, above 1.0000",
        ))
        .stderr(contains("already feeds I_E.in1 at gain 10"));
}

#[test]
fn check_agrees_on_fig3_and_names_the_methods() {
    anacomp()
        .args(["check", fig3_path().to_str().unwrap(), "--no-plot"])
        .assert()
        .success()
        .stdout(contains("agreement OK"))
        .stdout(contains("Lyapunov"))
        .stdout(contains("von Kármán"));
}

#[test]
fn check_exits_non_zero_when_the_methods_disagree() {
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
        .stdout(contains("agreement FAILED"));
}

#[test]
fn show_lists_parameters_and_a_lone_figure_shows_its_open_jacks() {
    let board = root().join("patchboards/airplane.ron");
    anacomp()
        .args(["show", board.to_str().unwrap(), "--set", "K3=250"])
        .assert()
        .success()
        .stdout(contains("K3   = 250"))
        .stdout(contains("sets P_K3 = 0.0250"))
        .stdout(contains("OPEN JACKS     none"));
    let fig6 = root().join("patchboards/fig6_z_force.ron");
    anacomp()
        .args(["show", fig6.to_str().unwrap()])
        .assert()
        .success()
        .stdout(contains("OPEN JACKS     P_AQ.in, P_AE.in"))
        .stdout(contains("PART OF        ").and(contains("airplane.ron, ")));
    // Run, the figure is one problem that names the board to run.
    anacomp()
        .args(["run", fig6.to_str().unwrap(), "--out"])
        .arg(tempfile::tempdir().unwrap().path())
        .assert()
        .code(1)
        .stderr(contains("this is a part file of airplane.ron, "))
        .stderr(contains("(2 problems)").not());
}

// --- Issue 8: every command-line value checked where it enters ----------

/// No number on stdout or stderr is NaN or infinite.
fn assert_all_finite(text: &str) {
    for word in text.split(|c: char| c.is_whitespace() || c == ',' || c == '(' || c == ')') {
        let w = word.to_ascii_lowercase();
        assert!(
            !(w == "nan" || w == "inf" || w == "-inf" || w == "infinity"),
            "non-finite number printed: {text}"
        );
    }
}

/// Runs `anacomp` and returns its exit code, stdout and stderr.
fn outcome(args: &[&str]) -> (i32, String, String) {
    let out = anacomp().args(args).output().unwrap();
    (
        out.status.code().unwrap(),
        String::from_utf8(out.stdout).unwrap(),
        String::from_utf8(out.stderr).unwrap(),
    )
}

#[test]
fn numeric_arguments_are_refused_with_their_reason_and_exit_2() {
    let fig3 = fig3_path();
    let fig3 = fig3.to_str().unwrap();
    let board = root().join("patchboards/airplane.ron");
    let board = board.to_str().unwrap();
    let cruise = root().join("patchboards/cruise.ron");
    let cruise = cruise.to_str().unwrap();
    let cases: &[(&[&str], &str)] = &[
        (
            &["run", fig3, "--step", "-0.01"],
            "-0.01 macsecs: a length of machine time must be positive",
        ),
        (
            &["run", fig3, "--step", "1e-320"],
            "it must be a finite number of at least 1e-6 macsec",
        ),
        (
            &["run", fig3, "--step", "inf"],
            "inf is not a finite number",
        ),
        (
            &["run", fig3, "--step", "1000"],
            "--step 1000: max_time 400 macsecs must be finite and at least one step",
        ),
        (
            &["run", fig3, "--max-time", "1e12"],
            "more than max_steps = 10000000",
        ),
        (
            &["run", fig3, "--max-time", "nan"],
            "NaN is not a finite number",
        ),
        (
            &["check", fig3, "--tolerance", "-1"],
            "-1: a tolerance cannot be negative",
        ),
        (
            &["check", fig3, "--tolerance", "nan"],
            "NaN is not a finite number",
        ),
        (
            &["run", board, "--set", "K3=nan"],
            "`K3=nan`: NaN is not a finite number",
        ),
        (
            &["run", board, "--set", "K3=inf"],
            "`K3=inf`: inf is not a finite number",
        ),
        (
            &["run", fig3, "--pot", "P_DAMP=nan"],
            "`P_DAMP=nan`: NaN is not a finite number",
        ),
        (
            &["show", fig3, "--pot", "P_DAMP=7"],
            "`P_DAMP`: pot setting 7 is outside 0.0000…1.0000",
        ),
        (
            &["show", board, "--pots", cruise, "--set", "T=0"],
            "`T`: T = 0 airsec is not a usable value",
        ),
        (
            &["show", board, "--set", "K1=3"],
            "K1 = 3 rad/g needs pot P_K1 at 1.5000, above 1.0000",
        ),
        (
            &[
                "transient",
                board,
                "--pots",
                cruise,
                "--vary",
                "K3=0",
                "--time",
                "0",
            ],
            "0 macsecs: a length of machine time must be positive",
        ),
        (
            &[
                "transient",
                board,
                "--pots",
                cruise,
                "--vary",
                "K3=0",
                "--time",
                "-5",
            ],
            "-5 macsecs: a length of machine time must be positive",
        ),
        (
            &[
                "transient",
                board,
                "--pots",
                cruise,
                "--vary",
                "K3=0",
                "--time",
                "1e9",
            ],
            "--time 1e9: a run of ",
        ),
        (
            &["transient", board, "--pots", cruise, "--vary", "K3=0,nan"],
            "--vary: `nan` in `0,nan`: NaN is not a finite number",
        ),
        (
            &["reproduce", "--threads", "0"],
            "at least one worker thread is needed",
        ),
        (
            &["reproduce", "--threads", "100000"],
            "100000 threads is more than the",
        ),
    ];
    for (args, message) in cases {
        let (code, stdout, stderr) = outcome(args);
        assert_eq!(code, 2, "{args:?}: {stderr}");
        assert!(stderr.contains(message), "{args:?}: {stderr}");
        assert_eq!(stdout, "", "{args:?}: nothing done");
    }
}

#[test]
fn show_refuses_what_run_refuses_but_shows_a_lone_figure() {
    let fig6 = root().join("patchboards/fig6_z_force.ron");
    let fig6 = fig6.to_str().unwrap();
    // The figure's own unset pots do not stop the sheet; a bad --pot does.
    anacomp()
        .args(["show", fig6, "--pot", "P_AA=0.5"])
        .assert()
        .code(0)
        .stdout(contains("P_AA"));
    anacomp()
        .args(["show", fig6, "--pot", "P_AA=7"])
        .assert()
        .code(2)
        .stderr(contains("`P_AA`: pot setting 7 is outside 0.0000…1.0000"));
}

#[test]
fn sweep_ranges_are_checked_for_finiteness_size_and_step() {
    let board = root().join("patchboards/airplane.ron");
    for (range, msg) in [
        (
            "K3=0:1:1e-320",
            "the step 1e-320 in `0:1:1e-320` is subnormal",
        ),
        ("K3=0:1e6:1", "`0:1e6:1` has 1000001 points; at most 10001"),
        ("K3=0:inf:1", "`inf` in `0:inf:1` is not a finite number"),
        ("K3=nan:1:1", "`nan` in `nan:1:1` is not a finite number"),
        (
            "K3=0:1:-0.5",
            "the step -0.5 in `0:1:-0.5` must be positive",
        ),
        ("K3=1:0:0.5", "`1:0:0.5` runs backwards"),
        ("K3=1:1.0000000000001:1e-13", "too small for its bounds"),
    ] {
        anacomp()
            .args(["sweep", board.to_str().unwrap(), "--vary", range])
            .assert()
            .code(2)
            .stderr(contains(msg))
            .stdout("");
    }
}

#[test]
fn a_sweep_of_tiny_values_prints_them_in_exponent_form_and_no_nan() {
    let dir = tempfile::tempdir().unwrap();
    let board = root().join("patchboards/airplane.ron");
    let sheet = root().join("patchboards/cruise.ron");
    let (code, stdout, stderr) = outcome(&[
        "sweep",
        board.to_str().unwrap(),
        "--pots",
        sheet.to_str().unwrap(),
        "--vary",
        "K3=0:1e-300:1e-301",
        "--out",
        dir.path().to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{stderr}");
    assert_all_finite(&stdout);
    // Sweep points are settings, printed exactly as given.
    assert!(stdout.contains("5e-301 settled"), "{stdout}");
    assert!(stdout.contains("1e-300 settled"), "{stdout}");
    let csv = std::fs::read_to_string(
        dir.path()
            .join("airplane-cruise-sweep-K3=0..1e-300..1e-301.csv"),
    )
    .unwrap();
    assert_all_finite(&csv);
    let rows: Vec<&str> = csv.lines().skip(1).collect();
    assert_eq!(rows.len(), 11, "{csv}");
    for (i, row) in rows.iter().enumerate() {
        let v: f64 = row.split(',').next().unwrap().parse().unwrap();
        // Exact decimals: i·10⁻³⁰¹ as written.
        assert_eq!(v, format!("{i}e-301").parse::<f64>().unwrap(), "{row}");
        assert!(row.contains(",settled,"), "{row}");
    }
}

#[test]
fn output_names_are_plain_file_names_and_nothing_is_written_otherwise() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let board = root().join("patchboards/airplane.ron");
    let sheet = root().join("patchboards/cruise.ron");
    for (command, vary) in [("sweep", "K3=0:1000:1000"), ("transient", "K3=0")] {
        for (name, reason) in [
            ("../x", "it contains a path separator"),
            ("/abs", "it contains a path separator"),
            ("", "it is empty"),
            (".hidden", "it starts with `.`"),
        ] {
            let (code, stdout, stderr) = outcome(&[
                command,
                board.to_str().unwrap(),
                "--pots",
                sheet.to_str().unwrap(),
                "--vary",
                vary,
                "--out",
                out.to_str().unwrap(),
                "--name",
                name,
            ]);
            assert_eq!(code, 2, "{command} --name {name:?}: {stderr}");
            assert!(
                stderr.contains(&format!(
                    "--name {name:?} is not a plain file name: {reason}"
                )),
                "{stderr}"
            );
            assert_eq!(stdout, "", "no work done");
        }
    }
    // Nothing anywhere: not the out directory, not beside it.
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
}

#[test]
fn an_out_that_is_a_file_is_refused_before_any_work() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("report");
    std::fs::write(&file, "a file").unwrap();
    let file = file.to_str().unwrap();
    let board = root().join("patchboards/airplane.ron");
    let sheet = root().join("patchboards/cruise.ron");
    for args in [
        vec!["reproduce", "--out", file],
        vec!["run", fig3_path().to_str().unwrap(), "--out", file],
        vec!["check", fig3_path().to_str().unwrap(), "--out", file],
        vec![
            "sweep",
            board.to_str().unwrap(),
            "--pots",
            sheet.to_str().unwrap(),
            "--vary",
            "K3=0:1000:1000",
            "--out",
            file,
        ],
    ] {
        let (code, stdout, stderr) = outcome(&args);
        assert_eq!(code, 2, "{args:?}: {stderr}");
        assert!(
            stderr.contains(&format!(
                "--out: cannot write {file}: it exists and is not a directory"
            )),
            "{stderr}"
        );
        // No work: no report summary, no readings, no sweep table.
        assert_eq!(stdout, "", "{args:?}");
    }
    assert_eq!(std::fs::read_to_string(file).unwrap(), "a file");
}

#[test]
fn check_on_a_board_without_meters_says_there_is_nothing_to_check() {
    let board = root().join("patchboards/examples/relay_oscillator.ron");
    let (code, stdout, stderr) = outcome(&["check", board.to_str().unwrap(), "--no-plot"]);
    assert_eq!(code, 1, "{stderr}");
    // Placed as the compiler places a problem: file:line:column, `board`.
    assert!(stderr.contains("relay_oscillator.ron:"), "{stderr}");
    assert!(
        stderr.contains("`board`: the board has no meters, so there is nothing to check"),
        "{stderr}"
    );
    assert!(stderr.contains("hint:"), "{stderr}");
    assert!(!stderr.contains("disagree"), "{stderr}");
    assert_all_finite(&(stdout + &stderr));
}

#[test]
fn a_reversed_search_range_is_refused_at_its_place_in_the_sheet() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(root().join("patchboards/cruise.ron"))
        .unwrap()
        .replace("\"K1\": (-0.06, 1.0)", "\"K1\": (1.0, -0.1)");
    let sheet = dir.path().join("reversed.ron");
    std::fs::write(&sheet, &text).unwrap();
    // Where the key is, found independently of the program.
    let (line, col) = text
        .lines()
        .enumerate()
        .find_map(|(i, l)| {
            l.trim_start()
                .starts_with("search:")
                .then(|| (i + 1, l.find("\"K1\"").unwrap() + 1))
        })
        .unwrap();
    let board = root().join("patchboards/airplane.ron");
    anacomp()
        .args(["optimize", board.to_str().unwrap(), "--pots"])
        .arg(&sheet)
        .assert()
        .code(1)
        .stderr(contains(format!(
            "reversed.ron:{line}:{col}: `K1`: search range (1, -0.1): it runs backwards: LOW must be below HIGH"
        )))
        .stderr(contains("hint:"))
        .stdout("");
}

#[test]
fn values_that_cannot_be_computed_print_as_no_reading_with_the_reason() {
    // A meter pot at 0: the reading carries nothing.
    let (code, stdout, stderr) = outcome(&[
        "run",
        fig3_path().to_str().unwrap(),
        "--pot",
        "P_METER=0",
        "--no-plot",
        "--explain",
    ]);
    assert_eq!(code, 0, "{stderr}");
    assert!(
        stdout.contains("no reading (a pot in its chain is at 0)"),
        "{stdout}"
    );
    assert!(
        stdout.contains("no reading (divides by a pot at 0)"),
        "{stdout}"
    );
    assert_all_finite(&stdout);
    // A criterion that weighs a meter without a reading (its pot at 0).
    let board = root().join("patchboards/airplane.ron");
    let sheet = root().join("patchboards/cruise.ron");
    let (code, stdout, stderr) = outcome(&[
        "run",
        board.to_str().unwrap(),
        "--pots",
        sheet.to_str().unwrap(),
        "--pot",
        "PM_N=0",
        "--no-plot",
    ]);
    assert_eq!(code, 0, "{stderr}");
    assert!(
        stdout.contains("criterion R (Eq. 3.9) = no reading (meter n2 has no reading)"),
        "{stdout}"
    );
    assert_all_finite(&stdout);
}

#[test]
fn check_of_a_run_that_is_not_valid_exits_3_without_a_nan() {
    // Undamped: the meter never settles; the run is not valid.
    let (code, stdout, stderr) = outcome(&[
        "check",
        fig3_path().to_str().unwrap(),
        "--pot",
        "P_DAMP=0",
        "--no-plot",
    ]);
    assert_eq!(code, 3, "{stderr}");
    assert!(
        stdout.contains("agreement not judged: the RK4 run is not valid"),
        "{stdout}"
    );
    assert!(stdout.contains("no reading"), "{stdout}");
    assert!(!stderr.contains("disagree"), "{stderr}");
    assert_all_finite(&(stdout + &stderr));
}

#[test]
fn the_formatter_keeps_significant_digits_and_never_shows_non_finite() {
    use anacomp::present::{exact, reading, reading_because, sig};
    assert_eq!(sig(0.25, 4), "0.2500");
    assert_eq!(sig(250.0, 4), "250.0");
    assert_eq!(sig(123_456.7, 4), "123457");
    assert_eq!(sig(9.9996, 4), "10.00");
    assert_eq!(sig(-0.000_123_44, 4), "-0.0001234");
    assert_eq!(sig(1.234e-5, 4), "1.234e-5");
    assert_eq!(sig(1e300, 4), "1.000e300");
    assert_eq!(sig(12_345_678.0, 4), "1.235e7");
    assert_eq!(sig(-0.0, 4), "0");
    assert_eq!(sig(479.351_032_457, 10), "479.3510325");
    assert_eq!(exact(250.0), "250");
    assert_eq!(exact(-0.2), "-0.2");
    assert_eq!(exact(1e300), "1e300");
    assert_eq!(exact(1e-9), "1e-9");
    assert_eq!(reading(None), "no reading");
    assert_eq!(
        reading_because(None, "a pot is at 0"),
        "no reading (a pot is at 0)"
    );
    assert_eq!(reading(Some(2.0)), "2.000000000");
}

#[test]
#[cfg(debug_assertions)]
#[should_panic(expected = "non-finite value NaN reached formatting")]
fn a_non_finite_value_that_reaches_the_formatter_is_caught_in_tests() {
    let _ = anacomp::present::sig(f64::NAN, 4);
}

#[test]
fn a_negative_zero_on_the_command_line_prints_as_zero() {
    let board = root().join("patchboards/airplane.ron");
    let sheet = root().join("patchboards/cruise.ron");
    let (code, stdout, stderr) = outcome(&[
        "run",
        board.to_str().unwrap(),
        "--pots",
        sheet.to_str().unwrap(),
        "--set",
        "K3=-0",
        "--no-plot",
    ]);
    assert_eq!(code, 0, "{stderr}");
    assert!(stdout.contains("P_K3=0.0000 "), "{stdout}");
    assert!(stdout.contains("K3 = 0 rad/(rad/airsec)"), "{stdout}");
    assert!(
        !stdout.contains("-0.0000") && !stdout.contains("= -0 "),
        "{stdout}"
    );
}
