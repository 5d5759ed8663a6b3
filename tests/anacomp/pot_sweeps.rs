//! Any pot can be swept, on the command line and in the console: each
//! point reads as a separate `run --pot` at that setting does, and as the
//! closed form of Fig. 3's equation; a range that leaves 0…1 is refused
//! naming the pot and the limit.

use assert_cmd::Command;

use crate::exact::second_order_integral_square;
use crate::helpers::fig3_path;

fn anacomp() -> Command {
    Command::cargo_bin("anacomp").unwrap()
}

/// The cells of a CSV line (no quoting in these files).
fn cells(line: &str) -> Vec<String> {
    line.split(',').map(str::to_string).collect()
}

#[test]
fn a_pot_sweep_reads_as_separate_runs_and_as_the_closed_form() {
    let dir = tempfile::tempdir().unwrap();
    let board = fig3_path();
    anacomp()
        .arg("sweep")
        .arg(&board)
        .args(["--vary", "P_DAMP=0.1:0.2:0.05", "--out"])
        .arg(dir.path())
        .assert()
        .success();
    let csv = std::fs::read_to_string(
        dir.path()
            .join("fig3_etkin-sweep-P_DAMP=0.1..0.2..0.05.csv"),
    )
    .unwrap();
    let mut lines = csv.lines();
    let head = cells(lines.next().unwrap());
    assert_eq!(head[0], "P_DAMP");
    let col = head
        .iter()
        .position(|h| h.starts_with("x_mean_square"))
        .expect("x's mean square");
    let rows: Vec<Vec<String>> = lines.map(cells).collect();
    assert_eq!(rows.len(), 3);
    for (row, damp) in rows.iter().zip([0.1, 0.15, 0.2]) {
        assert_eq!(row[0].parse::<f64>().unwrap(), damp);
        assert_eq!(row[1], "settled");
        let swept: f64 = row[col].parse().unwrap();
        // P_DAMP feeds a gain-10 input: x'' + 10k·x' + x = 10e^(−0.1t)
        // (the closed form is the underdamped one: k < 0.2).
        if damp < 0.2 {
            let exact = second_order_integral_square(10.0 * damp, 10.0, 0.1);
            assert!(
                (swept / exact - 1.0).abs() < 1e-6,
                "P_DAMP = {damp}: {swept} against {exact}"
            );
        }
        // A separate run at that pot setting reads the same.
        let out = anacomp()
            .arg("run")
            .arg(&board)
            .args(["--pot", &format!("P_DAMP={damp}"), "--csv", "--name", "one"])
            .arg("--out")
            .arg(dir.path())
            .assert()
            .success();
        drop(out);
        let readings = std::fs::read_to_string(dir.path().join("one.readings.csv")).unwrap();
        let run: f64 = readings
            .lines()
            .map(cells)
            .find(|c| c[0] == "integral_square")
            .expect("the meter's integral square")[2]
            .parse()
            .unwrap();
        assert!(
            (swept / run - 1.0).abs() < 1e-12,
            "P_DAMP = {damp}: sweep {swept}, run {run}"
        );
    }
}

#[test]
fn a_pot_range_outside_0_to_1_is_refused_naming_the_pot_and_the_limit() {
    let dir = tempfile::tempdir().unwrap();
    for (range, limit) in [
        ("0.5:1.5:0.5", "up to 1.5 (above 1)"),
        ("-0.1:0.5:0.1", "down to -0.1 (below 0)"),
    ] {
        let out = anacomp()
            .arg("sweep")
            .arg(fig3_path())
            .args(["--vary", &format!("p_damp={range}"), "--out"])
            .arg(dir.path())
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(2));
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            err.contains("pot P_DAMP") && err.contains("0…1") && err.contains(limit),
            "{err}"
        );
    }
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
}

#[test]
fn the_console_sweeps_a_pot_and_refuses_one_past_1() {
    let dir = tempfile::tempdir().unwrap();
    let out = anacomp()
        .arg("console")
        .arg(fig3_path())
        .arg("--out")
        .arg(dir.path())
        .write_stdin("sweep p_damp 0.1:0.15:0.05\nsweep P_DAMP 0.5:1.5:0.5\nquit\n")
        .output()
        .unwrap();
    let text =
        String::from_utf8_lossy(&out.stdout).into_owned() + &String::from_utf8_lossy(&out.stderr);
    // The table's rows: the setting, `settled`, then x's ∫y²dt.
    for damp in [0.1, 0.15] {
        let exact = second_order_integral_square(10.0 * damp, 10.0, 0.1);
        let row = text
            .lines()
            .find(|l| l.split_whitespace().next() == Some(&format!("{damp}")))
            .unwrap_or_else(|| panic!("no row for {damp}:\n{text}"));
        let cells: Vec<&str> = row.split_whitespace().collect();
        assert_eq!(cells[1], "settled", "{row}");
        let shown: f64 = cells[2].parse().unwrap();
        assert!((shown / exact - 1.0).abs() < 1e-6, "{row}: {exact}");
    }
    assert!(
        text.contains("pot P_DAMP is set within 0…1") && text.contains("up to 1.5 (above 1)"),
        "{text}"
    );
}
