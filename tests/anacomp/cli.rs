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
fn no_arguments_reproduces_the_paper_into_out() {
    // The main job: `cargo run --release` with no arguments.
    let dir = tempfile::tempdir().unwrap();
    anacomp()
        .current_dir(dir.path())
        .assert()
        .success()
        .stdout(contains("wrote     out/report.md"));
    let report = std::fs::read_to_string(dir.path().join("out/report.md")).unwrap();
    for section in [
        "Fig. 3",
        "Cruise (Sec. 3.3)",
        "Landing approach (Sec. 4.2)",
        "Every number the paper reports",
        "single setting",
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
    let csv = std::fs::read_to_string(dir.path().join("sweep_K1.csv")).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(lines.len(), 1 + 4, "{csv}");
    assert!(
        lines[0].starts_with("K1,status,n_mean_square_g²"),
        "{}",
        lines[0]
    );
    assert!(lines[1].starts_with("-0.2,unstable,"), "{}", lines[1]);
    assert!(lines[3].starts_with("0,ok,0.0558"), "{}", lines[3]);
    image::open(dir.path().join("sweep_K1.png")).unwrap();
}

#[test]
fn bad_sweep_ranges_are_refused_up_front() {
    let board = root().join("patchboards/airplane.ron");
    for (range, msg) in [
        ("K1=0:1", "is not FROM:TO:STEP"),
        ("K1=1:0:0.1", "runs backwards"),
        ("K1=0:1:0", "must be positive"),
        ("K1=0:1:0.3", "whole number of steps"),
        ("K9=0:1:0.5", "not a parameter"),
    ] {
        anacomp()
            .args(["sweep", board.to_str().unwrap(), "--vary", range])
            .assert()
            .failure()
            .stderr(contains(msg));
    }
}

#[test]
fn a_gain_whose_pot_would_exceed_one_is_refused_with_the_repatch() {
    let board = root().join("patchboards/airplane.ron");
    anacomp()
        .args(["run", board.to_str().unwrap(), "--set", "K1=3", "--no-plot"])
        .assert()
        .failure()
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
        .stdout(contains("OPEN JACKS     P_AQ.in, P_AE.in"));
}
