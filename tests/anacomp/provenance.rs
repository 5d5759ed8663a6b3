//! Provenance, as a user meets it: every file a run leaves says which board
//! and sheet, which parameters and pots, which machine and seed and which
//! version made it, and `--compare` says so when two runs are not of one
//! board and criterion.

use assert_cmd::Command;

fn anacomp() -> Command {
    let mut c = Command::cargo_bin("anacomp").unwrap();
    c.current_dir(env!("CARGO_MANIFEST_DIR"));
    c
}

/// Runs `args` and returns stdout, asserting success.
fn ok(args: &[&str]) -> String {
    let out = anacomp().args(args).output().unwrap();
    let text = String::from_utf8_lossy(&out.stdout).into_owned();
    assert!(
        out.status.success(),
        "{args:?}: {text}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    text
}

/// The rows of a readings CSV as `(kind, name, value)`.
fn rows(path: &std::path::Path) -> Vec<(String, String, String)> {
    let text = std::fs::read_to_string(path).unwrap();
    anacomp::present::table::read(&text)
        .into_iter()
        .map(|(_, c)| (c[0].clone(), c[1].clone(), c[2].clone()))
        .collect()
}

#[test]
fn the_readings_and_trace_csv_name_the_files_settings_machine_and_version() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().to_str().unwrap();
    ok(&[
        "run",
        "patchboards/airplane.ron",
        "--pots",
        "patchboards/cruise.ron",
        "--set",
        "K3=250",
        "--machine",
        "1960",
        "--seed",
        "7",
        "--csv",
        "--no-plot",
        "--out",
        out,
        "--name",
        "r",
    ]);
    let readings = rows(&dir.path().join("r.readings.csv"));
    let has = |kind: &str, name: &str| readings.iter().find(|r| r.0 == kind && r.1 == name);
    assert!(
        has("board", "patchboards/airplane.ron").is_some(),
        "{readings:?}"
    );
    assert!(
        has("sheet", "patchboards/cruise.ron").is_some(),
        "{readings:?}"
    );
    assert_eq!(has("parameter", "K3").unwrap().2, "250", "{readings:?}");
    assert_eq!(has("seed", "").unwrap().2, "7", "{readings:?}");
    assert!(
        has("version", env!("CARGO_PKG_VERSION")).is_some(),
        "{readings:?}"
    );
    let profile = readings.iter().find(|r| r.0 == "profile").unwrap();
    assert!(profile.1.contains("meter_resolution"), "{profile:?}");
    // The criterion's weights as the sheet gives them.
    let weight: f64 = has("weight", "R.q2").unwrap().2.parse().unwrap();
    assert_eq!(weight, 0.00004, "{readings:?}");
    // The pot a parameter drives reads as the sheet's law sets it.
    assert!(readings.iter().any(|r| r.0 == "pot"), "{readings:?}");
    // The trace CSV opens with the same facts as comments…
    let trace = std::fs::read_to_string(dir.path().join("r.csv")).unwrap();
    assert!(
        trace.starts_with("# board: patchboards/airplane.ron\n"),
        "{trace:.300}"
    );
    assert!(
        trace.contains("# parameter: K3 250 rad/(rad/s)\n")
            || trace.contains("# parameter: K3 250")
    );
    // … and still reads back as a run to compare with.
    let compared = ok(&[
        "run",
        "patchboards/airplane.ron",
        "--pots",
        "patchboards/cruise.ron",
        "--no-plot",
        "--compare",
        dir.path().join("r.csv").to_str().unwrap(),
    ]);
    assert!(compared.contains("compared  with"), "{compared}");
    assert!(!compared.contains("warning"), "{compared}");
}

#[test]
fn every_json_view_of_a_run_carries_its_provenance() {
    let text = ok(&[
        "run",
        "patchboards/airplane.ron",
        "--set",
        "K1=0.1",
        "--json",
        "--no-plot",
    ]);
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    let p = &v["provenance"];
    assert_eq!(p["board"], "patchboards/airplane.ron", "{p}");
    assert_eq!(p["profile"], "ideal", "{p}");
    assert_eq!(p["version"], env!("CARGO_PKG_VERSION"), "{p}");
    let t = p["parameters"]
        .as_array()
        .unwrap()
        .iter()
        .find(|q| q["name"] == "K1")
        .unwrap_or_else(|| panic!("{p}"));
    assert_eq!(t["value"], 0.1, "{p}");
}

#[test]
fn compare_warns_across_boards_and_leaves_out_criteria_weighted_otherwise() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().to_str().unwrap();
    let base = ["--csv", "--no-plot", "--out", out, "--name"];
    ok(&[
        &[
            "run",
            "patchboards/airplane.ron",
            "--pots",
            "patchboards/cruise.ron",
        ][..],
        &base,
        &["cruise"],
    ]
    .concat());
    let cruise = dir.path().join("cruise.csv");
    let cruise = cruise.to_str().unwrap();
    // Another sheet whose criterion R weighs the meters otherwise: R is not
    // compared, and the output says why; the meters still are.
    let landing = ok(&[
        "run",
        "patchboards/airplane.ron",
        "--pots",
        "patchboards/landing.ron",
        "--no-plot",
        "--compare",
        cruise,
    ]);
    assert!(
        landing.contains("warning   criteria R weigh the meters differently"),
        "{landing}"
    );
    let table = &landing[landing.find("quantity").expect("a table")..];
    assert!(
        !table
            .lines()
            .any(|l| l.starts_with("R ") || l.starts_with("R (")),
        "{table}"
    );
    assert!(table.contains("n2"), "{table}");
    // Another board: compared, with a warning naming both.
    let other = ok(&[
        "run",
        "patchboards/fig3_etkin.ron",
        "--no-plot",
        "--compare",
        cruise,
    ]);
    assert!(
        other.contains("warning   the other run is of another board (patchboards/airplane.ron"),
        "{other}"
    );
}

#[test]
fn sweep_optimize_and_check_json_name_their_files_and_version_too() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().to_str().unwrap();
    let views = [
        ok(&[
            "sweep",
            "patchboards/airplane.ron",
            "--pots",
            "patchboards/cruise.ron",
            "--vary",
            "K1=0:0.1:0.1",
            "--out",
            out,
            "--json",
        ]),
        ok(&[
            "check",
            "patchboards/airplane.ron",
            "--pots",
            "patchboards/cruise.ron",
            "--no-plot",
            "--json",
        ]),
    ];
    for text in views {
        let v: serde_json::Value = serde_json::from_str(text.lines().last().unwrap()).unwrap();
        let p = &v["provenance"];
        assert_eq!(p["board"], "patchboards/airplane.ron", "{p}");
        assert_eq!(p["sheet"], "patchboards/cruise.ron", "{p}");
        assert_eq!(p["version"], env!("CARGO_PKG_VERSION"), "{p}");
        assert!(
            p["weights"].as_array().is_some_and(|w| !w.is_empty()),
            "{p}"
        );
    }
}
