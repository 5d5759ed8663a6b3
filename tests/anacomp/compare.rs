//! Runs that can be compared: output names that carry the setting (two runs
//! with different settings leave two PNGs), the readings CSV written beside
//! the trace CSV and read back, and `run --compare` printing the reading
//! differences, checked against differences computed here from the two
//! runs' own printed readings.

use assert_cmd::Command;

use anacomp::machine::engine;
use anacomp::present::record::{self, Kind, Record};
use anacomp::study::outcome::{Detail, Outcome, Status};

use crate::helpers::{airplane, assert_rel, fig3_path, root};

fn anacomp() -> Command {
    Command::cargo_bin("anacomp").unwrap()
}

/// Runs `anacomp` with `args` and returns its stdout (it must succeed).
fn stdout_of(args: &[&str]) -> String {
    let out = anacomp()
        .args(args)
        .assert()
        .success()
        .get_output()
        .stdout
        .clone();
    String::from_utf8(out).unwrap()
}

/// The meter lines `run` prints: meter → (reading V, ∫ y² dt).
fn meter_lines(text: &str, meters: &[&str]) -> Vec<(f64, f64)> {
    meters
        .iter()
        .map(|m| {
            let line = text
                .lines()
                .find(|l| l.split_whitespace().next() == Some(m))
                .unwrap_or_else(|| panic!("no meter line {m} in\n{text}"));
            let f: Vec<&str> = line.split_whitespace().collect();
            (f[1].parse().unwrap(), f[3].parse().unwrap())
        })
        .collect()
}

/// The criterion R `run` prints.
fn criterion_line(text: &str) -> f64 {
    let line = text
        .lines()
        .find(|l| l.starts_with("criterion R "))
        .unwrap_or_else(|| panic!("no criterion in\n{text}"));
    line.split(" = ")
        .nth(1)
        .unwrap()
        .split_whitespace()
        .next()
        .unwrap()
        .parse()
        .unwrap()
}

/// The comparison row `label` prints: (this, other, change).
fn compared_row(text: &str, label: &str) -> (f64, f64, f64) {
    let from = text.find("compared  with").expect("a comparison");
    let line = text[from..]
        .lines()
        .find(|l| l.starts_with(label))
        .unwrap_or_else(|| panic!("no row {label} in\n{text}"));
    let f: Vec<&str> = line[label.len()..].split_whitespace().collect();
    (
        f[0].parse().unwrap(),
        f[1].parse().unwrap(),
        f[2].parse().unwrap(),
    )
}

#[test]
fn two_runs_with_different_settings_leave_two_pngs() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().to_str().unwrap();
    let fig3 = fig3_path();
    let board = fig3.to_str().unwrap();
    for damp in ["0.16", "0.2"] {
        let text = stdout_of(&[
            "run",
            board,
            "--pot",
            &format!("P_DAMP={damp}"),
            "--out",
            out,
        ]);
        assert!(
            text.contains(&format!("fig3_etkin-P_DAMP={damp}.png")),
            "{text}"
        );
    }
    stdout_of(&["run", board, "--out", out, "--name", "mine"]);
    let mut names: Vec<String> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(
        names,
        [
            "fig3_etkin-P_DAMP=0.16.png",
            "fig3_etkin-P_DAMP=0.2.png",
            "mine.png"
        ]
    );
    for n in &names {
        image::open(dir.path().join(n)).expect("PNG decodes");
    }
    // The two settings drew two different charts.
    assert_ne!(
        std::fs::read(dir.path().join(&names[0])).unwrap(),
        std::fs::read(dir.path().join(&names[1])).unwrap()
    );
    // The sheet's stem and every --set are in the name, each parameter once.
    let board = root().join("patchboards/airplane.ron");
    let sheet = root().join("patchboards/cruise.ron");
    let text = stdout_of(&[
        "run",
        board.to_str().unwrap(),
        "--pots",
        sheet.to_str().unwrap(),
        "--set",
        "K3=100",
        "--set",
        "K3=250",
        "--set",
        "K1=-0.05",
        "--no-plot",
        "--csv",
        "--out",
        out,
    ]);
    assert!(
        text.contains("airplane-cruise-K3=250-K1=-0.05.csv"),
        "{text}"
    );
}

#[test]
fn compare_prints_the_differences_of_the_two_runs_readings() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().to_str().unwrap();
    let board = root().join("patchboards/airplane.ron");
    let sheet = root().join("patchboards/cruise.ron");
    let (board, sheet) = (board.to_str().unwrap(), sheet.to_str().unwrap());
    let base = stdout_of(&["run", board, "--pots", sheet, "--csv", "--out", out]);
    let other = dir.path().join("airplane-cruise.csv");
    let other = other.to_str().unwrap();
    let this = stdout_of(&[
        "run",
        board,
        "--pots",
        sheet,
        "--set",
        "K3=1000",
        "--set",
        "K1=0.2",
        "--compare",
        other,
        "--out",
        out,
    ]);
    let meters = ["n2", "q2", "eta2"];
    let a = meter_lines(&base, &meters);
    let b = meter_lines(&this, &meters);
    for (m, ((va, ya), (vb, yb))) in meters.iter().zip(a.iter().zip(&b)) {
        let (t, o, d) = compared_row(&this, &format!("{m} reading"));
        assert_eq!((t, o), (*vb, *va), "{m} volts");
        assert_rel(d, vb - va, 1e-5, "volts change");
        let (t, o, d) = compared_row(&this, &format!("{m} ∫y²dt"));
        assert_eq!((t, o), (*yb, *ya), "{m} ∫y²dt");
        if ya != yb {
            assert_rel(d, yb - ya, 1e-5, "∫y²dt change");
        }
    }
    let (ra, rb) = (criterion_line(&base), criterion_line(&this));
    let (t, o, d) = compared_row(&this, "R ");
    assert_eq!((t, o), (rb, ra));
    assert_rel(d, rb - ra, 1e-5, "R change");
    assert!(rb < ra, "the gains lower R");
    // The chart with the other run overlaid was written and decodes.
    image::open(dir.path().join("airplane-cruise-K3=1000-K1=0.2.png")).unwrap();
}

#[test]
fn compare_without_the_readings_file_says_how_to_get_it() {
    let dir = tempfile::tempdir().unwrap();
    let trace = dir.path().join("old.csv");
    std::fs::write(&trace, "time_macsec,X_V\n0,1\n").unwrap();
    anacomp()
        .args([
            "run",
            fig3_path().to_str().unwrap(),
            "--no-plot",
            "--compare",
        ])
        .arg(&trace)
        .assert()
        .code(1)
        .stderr(predicates::str::contains("old.readings.csv"))
        .stderr(predicates::str::contains("--csv"));
}

#[test]
fn a_record_reads_back_from_its_csvs() {
    let p = airplane("cruise", [0.1, 0.0, 500.0, 0.0]);
    let run = engine::run(&p);
    let rec = Record::of_run("a", &p, &run);
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("a.csv");
    std::fs::write(
        &csv,
        anacomp::present::render::trace_csv(&p, &run.trace, None),
    )
    .unwrap();
    std::fs::write(record::readings_path(&csv), rec.readings_csv()).unwrap();
    assert_eq!(
        record::readings_path(&csv),
        dir.path().join("a.readings.csv")
    );
    let back = Record::load(&csv).unwrap();
    assert_eq!(back, rec);
    // A criterion's machine value: the weighted sum of the machine readings.
    let r = back.value(Kind::Criterion, "R").unwrap();
    assert!(r > 0.0);
    // No difference from itself.
    for d in record::differences(&rec, &back) {
        assert!(d.change().is_none_or(|c| c == 0.0), "{d:?}");
    }
}

#[test]
fn names_with_commas_and_quotes_survive_the_readings_csv() {
    let rec = Record {
        label: "x".into(),
        outcome: Outcome {
            status: Status::Overloaded,
            at: 12.5,
            detail: Detail::None,
        },
        quantities: vec![
            record::Quantity {
                kind: Kind::Reading,
                name: "a,\"b\"".into(),
                value: Some(-1.25),
                unit: "V".into(),
            },
            record::Quantity {
                kind: Kind::IntegralSquare,
                name: "a,\"b\"".into(),
                value: None,
                unit: "m, s".into(),
            },
        ],
        traces: record::Traces::default(),
        provenance: None,
    };
    let (outcome, quantities, _) = record::parse_readings_csv(&rec.readings_csv()).unwrap();
    assert_eq!(outcome, rec.outcome);
    assert_eq!(quantities, rec.quantities);
    assert_eq!(
        record::parse_readings_csv("kind,name,value,unit\nreading,a,1,V\n").unwrap_err(),
        record::CsvError::NoStatus
    );
    assert_eq!(
        record::parse_readings_csv("kind,name\n").unwrap_err(),
        record::CsvError::ReadingsHeader
    );
    let bad = record::parse_readings_csv("kind,name,value,unit\nreading,a,x,V\n").unwrap_err();
    assert_eq!(
        bad,
        record::CsvError::Reading {
            line: 2,
            fault: record::RowFault::NotFinite("x".into())
        }
    );
    assert_eq!(bad.to_string(), "line 2: `x` is not a finite number");
}

#[test]
fn a_component_named_with_a_comma_and_a_quote_gives_a_trace_csv_of_even_rows() {
    // K = 0.1 · 100 V = 10 V into an integrator of gain 1: its output is
    // −10 V per macsec of machine time, so −10·τ V at every sample.
    let name = r#"N,"X""#;
    let board = crate::helpers::small_board(
        r#"Reference(name: "P100", polarity: Plus), Pot(name: "K"),
           Integrator(name: "N,\"X\"", inputs: [1])"#,
        r#"("P100", "K.in"), ("K", "N,\"X\".in1")"#,
        r#""K": 0.1"#,
        r#""N,\"X\"", "K""#,
        0.5,
    );
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("quoted.ron");
    std::fs::write(&path, board).unwrap();
    anacomp()
        .args(["run", path.to_str().unwrap(), "--csv", "--no-plot", "--out"])
        .arg(dir.path())
        .assert()
        .success();
    let trace = dir.path().join("quoted.csv");
    let mut reader = csv::ReaderBuilder::new()
        .has_headers(false)
        .flexible(true)
        .comment(Some(b'#'))
        .from_path(&trace)
        .unwrap();
    let rows: Vec<csv::StringRecord> = reader.records().map(Result::unwrap).collect();
    assert_eq!(
        rows[0].iter().collect::<Vec<_>>(),
        ["time_macsec", &format!("{name}_V"), "K_V"]
    );
    assert!(rows.len() > 10, "{} rows", rows.len());
    for row in &rows {
        assert_eq!(row.len(), 3, "{row:?}");
    }
    for row in &rows[1..] {
        let t: f64 = row[0].parse().unwrap();
        let x: f64 = row[1].parse().unwrap();
        let k: f64 = row[2].parse().unwrap();
        assert!((x + 10.0 * t).abs() < 1e-9, "τ = {t}: {x} V");
        assert!((k - 10.0).abs() < 1e-12, "K = {k} V");
    }
    // `--compare` reads it back through the same reader.
    let back = Record::load(&trace).unwrap();
    let column = back.traces.names.iter().position(|n| n == name).unwrap();
    let last = back.traces.times.len() - 1;
    assert_rel(
        back.traces.values[column][last],
        -10.0 * back.traces.times[last],
        1e-9,
        "the last sample read back",
    );
}
