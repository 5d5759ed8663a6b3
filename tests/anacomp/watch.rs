//! `anacomp run --watch` reruns when the board changes on disk. The test
//! waits (with a generous bound, so a broken watcher fails instead of
//! hanging) for the first run, edits the board, and reads the rerun; it
//! asserts nothing about how long anything took.

use std::io::{BufRead, BufReader};
use std::process::{Command, Stdio};
use std::sync::mpsc;
use std::time::Duration;

use crate::helpers::fig3_path;

/// How long the test waits for the next line of output before it gives up.
const BOUND: Duration = Duration::from_secs(300);

#[test]
fn watch_reruns_after_the_board_changes() {
    let dir = tempfile::tempdir().unwrap();
    let board = dir.path().join("fig3.ron");
    let text = std::fs::read_to_string(fig3_path()).unwrap();
    assert!(text.contains("\"P_METER\": 0.5000"));
    std::fs::write(&board, &text).unwrap();
    let mut child = Command::new(assert_cmd::cargo::cargo_bin("anacomp"))
        .arg("run")
        .arg(&board)
        .args(["--no-plot", "--watch", "--watch-max", "1"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let stdout = child.stdout.take().unwrap();
    let (tx, rx) = mpsc::channel();
    std::thread::spawn(move || {
        for line in BufReader::new(stdout).lines() {
            if tx.send(line.unwrap()).is_err() {
                break;
            }
        }
    });
    let mut lines = Vec::new();
    let mut next = |lines: &mut Vec<String>| -> Option<String> {
        match rx.recv_timeout(BOUND) {
            Ok(l) => {
                lines.push(l.clone());
                Some(l)
            }
            Err(mpsc::RecvTimeoutError::Disconnected) => None,
            Err(mpsc::RecvTimeoutError::Timeout) => {
                let _ = child.kill();
                panic!("no output within the bound; so far:\n{}", lines.join("\n"));
            }
        }
    };
    // The first run, then the watcher is waiting.
    while let Some(l) = next(&mut lines) {
        if l.starts_with("watching") {
            break;
        }
    }
    assert!(
        lines.iter().any(|l| l.starts_with("watching  fig3.ron")),
        "{lines:?}"
    );
    // Halve the meter pot, as an editor saving the file would.
    std::fs::write(
        &board,
        text.replace("\"P_METER\": 0.5000", "\"P_METER\": 0.2500"),
    )
    .unwrap();
    while next(&mut lines).is_some() {}
    let status = child.wait().unwrap();
    let all = lines.join("\n");
    assert!(status.success(), "{all}");
    assert!(all.contains("fig3.ron: rerun 1"), "{all}");
    let readings: Vec<f64> = lines
        .iter()
        .filter(|l| l.starts_with("x2 "))
        .map(|l| l.split_whitespace().nth(1).unwrap().parse().unwrap())
        .collect();
    assert_eq!(readings.len(), 2, "{all}");
    // The meter pot halved: the voltmeter reads half.
    assert!(
        (readings[1] - readings[0] / 2.0).abs() < 1e-9 * readings[0].abs(),
        "{readings:?}"
    );
}

#[test]
fn watch_survives_its_directory_removed_and_recreated() {
    let top = tempfile::tempdir().unwrap();
    let dir = top.path().join("boards");
    std::fs::create_dir(&dir).unwrap();
    let board = dir.join("fig3.ron");
    let text = std::fs::read_to_string(fig3_path()).unwrap();
    std::fs::write(&board, &text).unwrap();
    let mut child = Command::new(assert_cmd::cargo::cargo_bin("anacomp"))
        .current_dir(top.path())
        .arg("run")
        .arg("boards/fig3.ron")
        .args(["--no-plot", "--out", "out", "--watch", "--watch-max", "1"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let stdout = child.stdout.take().unwrap();
    let (tx, rx) = mpsc::channel();
    std::thread::spawn(move || {
        for line in BufReader::new(stdout).lines() {
            if tx.send(line.unwrap()).is_err() {
                break;
            }
        }
    });
    let mut lines: Vec<String> = Vec::new();
    let mut wait_for = |prefix: &str, lines: &mut Vec<String>| loop {
        match rx.recv_timeout(BOUND) {
            Ok(l) => {
                lines.push(l.clone());
                if l.starts_with(prefix) {
                    return;
                }
            }
            Err(_) => {
                let _ = child.kill();
                panic!("no `{prefix}` line; so far:\n{}", lines.join("\n"));
            }
        }
    };
    wait_for("watching", &mut lines);
    // The directory goes (an `rm -r`, a checkout switching branches) ...
    std::fs::remove_dir_all(&dir).unwrap();
    wait_for("lost", &mut lines);
    // ... and comes back, with the meter pot halved.
    std::fs::create_dir(&dir).unwrap();
    std::fs::write(
        &board,
        text.replace("\"P_METER\": 0.5000", "\"P_METER\": 0.2500"),
    )
    .unwrap();
    wait_for("regained", &mut lines);
    while let Ok(l) = rx.recv_timeout(BOUND) {
        lines.push(l);
    }
    let status = child.wait().unwrap();
    let all = lines.join("\n");
    assert!(status.success(), "{all}");
    assert!(
        all.contains("lost      fig3.ron (its directory boards was removed)"),
        "{all}"
    );
    assert!(all.contains("regained  fig3.ron: rerun 1"), "{all}");
    let readings: Vec<f64> = lines
        .iter()
        .filter(|l| l.starts_with("x2 "))
        .map(|l| l.split_whitespace().nth(1).unwrap().parse().unwrap())
        .collect();
    assert_eq!(readings.len(), 2, "{all}");
    // Watched again, and reread: the halved pot reads half.
    assert!(
        (readings[1] - readings[0] / 2.0).abs() < 1e-9 * readings[0].abs(),
        "{readings:?}"
    );
}
