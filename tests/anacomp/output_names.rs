//! Output names never collide: two commands that used to write the same
//! file (other sheets, other settings, another time axis, a pot named in
//! other case) now write two files, each what its command made; `scale`
//! writes under `--out`, not beside the sheet.

use std::path::Path;

use assert_cmd::Command;

use crate::helpers::{fig3_path, root};

fn anacomp() -> Command {
    Command::cargo_bin("anacomp").unwrap()
}

fn path(p: &Path) -> String {
    p.display().to_string()
}

/// Runs `args` with `--out dir`, which must succeed.
fn into(dir: &Path, args: &[&str]) {
    anacomp()
        .current_dir(root())
        .args(args)
        .args(["--out", &path(dir)])
        .assert()
        .success();
}

/// The files of `dir`, sorted.
fn files(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    names
}

/// Both files exist and their contents differ.
fn both_differ(dir: &Path, a: &str, b: &str) {
    let read = |n: &str| {
        std::fs::read(dir.join(n)).unwrap_or_else(|e| panic!("{n}: {e}; files: {:?}", files(dir)))
    };
    assert_ne!(read(a), read(b), "{a} and {b} are the same");
}

#[test]
fn sweeps_of_two_sheets_write_two_csvs_each_with_its_own_readings() {
    let dir = tempfile::tempdir().unwrap();
    for sheet in ["cruise", "landing"] {
        into(
            dir.path(),
            &[
                "sweep",
                "patchboards/airplane.ron",
                "--pots",
                &format!("patchboards/{sheet}.ron"),
                "--vary",
                "K3=0:1000:1000",
            ],
        );
    }
    both_differ(
        dir.path(),
        "airplane-cruise-sweep-K3=0..1000..1000.csv",
        "airplane-landing-sweep-K3=0..1000..1000.csv",
    );
    both_differ(
        dir.path(),
        "airplane-cruise-sweep-K3=0..1000..1000.png",
        "airplane-landing-sweep-K3=0..1000..1000.png",
    );
}

#[test]
fn transients_of_two_sheets_write_two_charts() {
    let dir = tempfile::tempdir().unwrap();
    for sheet in ["cruise", "landing"] {
        into(
            dir.path(),
            &[
                "transient",
                "patchboards/airplane.ron",
                "--pots",
                &format!("patchboards/{sheet}.ron"),
                "--vary",
                "K3=0,1000",
                "--time",
                "10",
            ],
        );
    }
    both_differ(
        dir.path(),
        "airplane-cruise-transient-K3=0,1000-time=10.png",
        "airplane-landing-transient-K3=0,1000-time=10.png",
    );
}

#[test]
fn checks_at_two_settings_write_two_sets_of_charts() {
    let dir = tempfile::tempdir().unwrap();
    let board = path(&fig3_path());
    into(dir.path(), &["check", &board]);
    into(dir.path(), &["check", &board, "--pot", "P_DAMP=0.2"]);
    for chart in ["spectrum", "response"] {
        both_differ(
            dir.path(),
            &format!("fig3_etkin-check_{chart}.png"),
            &format!("fig3_etkin-check-P_DAMP=0.2_{chart}.png"),
        );
    }
}

#[test]
fn a_chart_on_another_time_axis_does_not_replace_the_machine_time_chart() {
    let dir = tempfile::tempdir().unwrap();
    let board = path(&fig3_path());
    into(dir.path(), &["run", &board]);
    into(dir.path(), &["run", &board, "--time-axis", "problem"]);
    both_differ(
        dir.path(),
        "fig3_etkin.png",
        "fig3_etkin-time_axis=problem.png",
    );
}

#[test]
fn a_pot_named_in_other_case_gives_the_one_name_the_board_spells() {
    let dir = tempfile::tempdir().unwrap();
    let board = path(&fig3_path());
    into(dir.path(), &["run", &board, "--pot", "p_damp=0.2", "--csv"]);
    let first = std::fs::read(dir.path().join("fig3_etkin-P_DAMP=0.2.readings.csv")).unwrap();
    into(dir.path(), &["run", &board, "--pot", "P_DAMP=0.2", "--csv"]);
    assert_eq!(
        files(dir.path()),
        [
            "fig3_etkin-P_DAMP=0.2.csv",
            "fig3_etkin-P_DAMP=0.2.png",
            "fig3_etkin-P_DAMP=0.2.readings.csv"
        ]
    );
    assert_eq!(
        std::fs::read(dir.path().join("fig3_etkin-P_DAMP=0.2.readings.csv")).unwrap(),
        first,
        "the same setting, the same readings"
    );
    into(
        dir.path(),
        &["sweep", &board, "--vary", "p_damp=0.1:0.2:0.1"],
    );
    assert!(
        files(dir.path()).contains(&"fig3_etkin-sweep-P_DAMP=0.1..0.2..0.1.csv".to_string()),
        "{:?}",
        files(dir.path())
    );
}

#[test]
fn turbulence_studies_of_other_lengths_write_their_own_charts() {
    let dir = tempfile::tempdir().unwrap();
    for runs in ["2", "3"] {
        into(
            dir.path(),
            &[
                "turbulence",
                "patchboards/fig3_turbulence.ron",
                "--duration",
                "200",
                "--runs",
                runs,
            ],
        );
    }
    both_differ(
        dir.path(),
        "fig3_turbulence-turbulence-duration=200-runs=2_convergence.png",
        "fig3_turbulence-turbulence-duration=200-runs=3_convergence.png",
    );
}

#[test]
fn scale_writes_its_sheet_under_out_and_leaves_the_sheets_folder_alone() {
    let dir = tempfile::tempdir().unwrap();
    let sheets = tempfile::tempdir().unwrap();
    let cruise = sheets.path().join("cruise.ron");
    std::fs::copy(root().join("patchboards/cruise.ron"), &cruise).unwrap();
    into(
        dir.path(),
        &[
            "scale",
            "patchboards/airplane.ron",
            "--pots",
            &path(&cruise),
            "--set",
            "K4=99855",
        ],
    );
    assert_eq!(files(dir.path()), ["airplane-cruise-K4=99855-scaled.ron"]);
    assert_eq!(files(sheets.path()), ["cruise.ron"]);
}
