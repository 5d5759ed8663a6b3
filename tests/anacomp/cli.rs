//! The command line as a user drives it.

use assert_cmd::Command;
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
    assert_eq!((img.width(), img.height()), (1200, 80 + 4 * 300));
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
    let mut lines = csv.lines();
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
        .failure()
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
        .failure()
        .stderr(contains("is not NAME=VALUE"));
}

#[test]
fn missing_board_file_names_the_path() {
    anacomp()
        .args(["run", "no/such/board.ron"])
        .assert()
        .failure()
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
        .failure()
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
        .failure()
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
fn no_arguments_runs_the_shipped_default_and_says_where_it_wrote() {
    let dir = tempfile::tempdir().unwrap();
    anacomp()
        .current_dir(dir.path())
        .assert()
        .success()
        .stdout(contains("wrote     out/fig3_etkin.png"));
    assert!(dir.path().join("out/fig3_etkin.png").exists());
    let _ = root();
}
