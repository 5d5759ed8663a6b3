//! The operator's console, driven from stdin as a script: settings, runs,
//! the change from the last run, `diff`, `undo`, a saved pot sheet that
//! loads and gives the same pots, and bad lines that are errors while the
//! session goes on; and the names it completes and suggests.

use assert_cmd::Command;

use anacomp::console::session::{ConsoleError, Session, nearest};
use anacomp::machine::board;
use anacomp::machine::bookkeeping;
use anacomp::machine::compiler::{self, Settings};
use anacomp::machine::engine;

use crate::helpers::{airplane, assert_rel, root};

fn anacomp() -> Command {
    Command::cargo_bin("anacomp").unwrap()
}

/// The airplane board and the cruise sheet.
fn cruise() -> (std::path::PathBuf, std::path::PathBuf) {
    (
        root().join("patchboards/airplane.ron"),
        root().join("patchboards/cruise.ron"),
    )
}

/// The criterion R of the cruise board at gains `k`, from the library.
fn criterion_r(k: [f64; 4]) -> f64 {
    let p = airplane("cruise", k);
    let run = engine::run(&p);
    assert!(run.is_valid());
    let squares: Vec<f64> = bookkeeping::readings(&p, &run.meters)
        .iter()
        .map(|r| r.integral_square.unwrap())
        .collect();
    let machine = bookkeeping::machine_readings(&p, &squares);
    bookkeeping::criteria(&p, &machine, &squares)[0].machine
}

/// The number in the column `column` (0-based, after the label words
/// `label` takes) of the first line starting with `label` after `after`.
fn field(text: &str, after: &str, label: &str, column: usize) -> f64 {
    let from = text
        .find(after)
        .unwrap_or_else(|| panic!("no `{after}` in\n{text}"));
    let line = text[from..]
        .lines()
        .find(|l| l.starts_with(label))
        .unwrap_or_else(|| panic!("no line `{label}` after `{after}` in\n{text}"));
    let words = label.split_whitespace().count();
    let cell = line.split_whitespace().nth(words + column).unwrap();
    cell.trim_end_matches('%')
        .parse()
        .unwrap_or_else(|_| panic!("`{cell}` in `{line}`"))
}

#[test]
fn a_script_sets_runs_compares_undoes_saves_and_survives_bad_lines() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let saved = dir.path().join("k3-250.ron");
    let (board_path, sheet_path) = cruise();
    let script = format!(
        "# a comment, then a session\n\
         set K3 250\n\
         run\n\
         set K3 500\n\
         run\n\
         diff\n\
         rn\n\
         pot P_K3 0.1\n\
         set K3 1e9\n\
         undo\n\
         pot P_QQ 0.12\n\
         show\n\
         save {saved}\n\
         save {saved}\n\
         quit\n\
         run\n",
        saved = saved.display()
    );
    let assert = anacomp()
        .arg("console")
        .arg(&board_path)
        .arg("--pots")
        .arg(&sheet_path)
        .arg("--out")
        .arg(&out)
        .write_stdin(script)
        .assert()
        // Refused lines make a script exit 1, after the rest has run.
        .code(1);
    let stdout = String::from_utf8(assert.get_output().stdout.clone()).unwrap();
    let stderr = String::from_utf8(assert.get_output().stderr.clone()).unwrap();

    // Each command is echoed, then answered.
    assert!(stdout.contains("> set K3 250\nK3 0 → 250\n"), "{stdout}");
    // Each run: its setting, status, the readings, the change from the last.
    let r1 = criterion_r([0.0, 0.0, 250.0, 0.0]);
    let r2 = criterion_r([0.0, 0.0, 500.0, 0.0]);
    assert!(stdout.contains("run 1     K3 = 250\n"), "{stdout}");
    assert!(
        stdout.contains("run 2     changed since run 1: K3 250 → 500\n"),
        "{stdout}"
    );
    assert!(stdout.contains("status    settled at τ ="), "{stdout}");
    assert_rel(field(&stdout, "run 1 ", "R ", 0), r1, 1e-9, "R of run 1");
    assert_rel(field(&stdout, "run 2 ", "R ", 0), r2, 1e-9, "R of run 2");
    let change = field(&stdout, "run 2 ", "R ", 2);
    assert_rel(change, 100.0 * (r2 - r1) / r1, 1e-3, "R's change in %");
    // The chart is one file, redrawn by every run; it decodes.
    let chart = out.join("airplane-cruise-console.png");
    assert!(stdout.contains(&format!("chart     {}\n", chart.display())));
    image::open(&chart).expect("the console's chart decodes");

    // diff: run 2 against run 1, values and their difference.
    assert!(stdout.contains("run 2 against run 1\n"), "{stdout}");
    assert!(stdout.contains("setting   K3 250 → 500 (from run 1 to run 2)"));
    assert_rel(field(&stdout, "run 2 against", "R ", 0), r2, 1e-9, "diff R");
    assert_rel(field(&stdout, "run 2 against", "R ", 1), r1, 1e-9, "diff R");
    assert_rel(
        field(&stdout, "run 2 against", "R ", 2),
        r2 - r1,
        1e-5,
        "diff R change",
    );

    // Bad lines are errors with their line, and the session goes on.
    assert!(
        stderr.contains("error: line 7: no command `rn`; did you mean `run`?"),
        "{stderr}"
    );
    assert!(
        stderr.contains("error: line 8: P_K3 is set by the parameter K3"),
        "{stderr}"
    );
    assert!(stderr.contains("error: line 9: "), "{stderr}");
    // The refused setting left the session as it was: undo takes back 500.
    assert!(
        stdout.contains("> undo\nundone: K3 500 → 250\n"),
        "{stdout}"
    );
    assert!(stdout.contains("*K3 "), "{stdout}");
    assert!(stdout.contains("*P_QQ "), "{stdout}");
    assert!(stdout.contains("changed in this session (*): K3 = 250, P_QQ = 0.12"));
    // The second save would overwrite: refused.
    assert!(
        stderr.contains("exists: `save") && stderr.contains("--force"),
        "{stderr}"
    );
    assert_eq!(
        stderr.lines().filter(|l| l.starts_with("error:")).count(),
        4,
        "{stderr}"
    );
    // `quit` ends the session: the run after it is not read.
    assert!(!stdout.contains("run 3"), "{stdout}");

    // The saved sheet loads and gives the pots the session ran with.
    let loaded = board::load_sheet(&saved).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(loaded.sheet.parameters["K3"].value, 250.0);
    let b = board::load_board(&board_path).unwrap();
    let from_saved = compiler::compile(
        &b,
        &Settings {
            sheet: Some(&loaded),
            ..Settings::default()
        },
    )
    .unwrap_or_else(|e| panic!("{e}"));
    let cruise = board::load_sheet(&sheet_path).unwrap();
    let in_session = compiler::compile(
        &b,
        &Settings {
            sheet: Some(&cruise),
            overrides: vec![("P_QQ".into(), 0.12)],
            sets: vec![("K3".into(), 250.0)],
            profile: None,
            seed: None,
        },
    )
    .unwrap();
    let pots = |p: &anacomp::machine::setup::Compiled| -> Vec<(String, f64)> {
        p.setup
            .pots
            .iter()
            .map(|(n, v, _)| (n.clone(), *v))
            .collect()
    };
    assert_eq!(pots(&from_saved), pots(&in_session));
    // And keeps the rest of the flight condition.
    assert_eq!(from_saved.setup.criteria, in_session.setup.criteria);
    assert_eq!(
        loaded.sheet.search.len(),
        cruise.sheet.search.len(),
        "search ranges kept"
    );
}

#[test]
fn keep_then_diff_by_name_and_against_a_file_written_by_run() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let (board_path, sheet_path) = cruise();
    // A run on the command line, written with --csv, to compare against.
    anacomp()
        .arg("run")
        .arg(&board_path)
        .arg("--pots")
        .arg(&sheet_path)
        .args(["--csv", "--no-plot", "--out"])
        .arg(&out)
        .assert()
        .success();
    let file = out.join("airplane-cruise.csv");
    let script = format!(
        "run\nkeep base\nset K1 0.2\nrun\ndiff base\ndiff bse\ndiff {}\nplot S_N\n",
        file.display()
    );
    let assert = anacomp()
        .arg("console")
        .arg(&board_path)
        .arg("--pots")
        .arg(&sheet_path)
        .arg("--out")
        .arg(&out)
        .write_stdin(script)
        .assert()
        .code(1);
    let stdout = String::from_utf8(assert.get_output().stdout.clone()).unwrap();
    let stderr = String::from_utf8(assert.get_output().stderr.clone()).unwrap();
    let r0 = criterion_r([0.0; 4]);
    let r1 = criterion_r([0.2, 0.0, 0.0, 0.0]);
    assert!(out.join("base.csv").exists() && out.join("base.readings.csv").exists());
    assert!(stdout.contains("run 2 against base\n"), "{stdout}");
    assert_rel(
        field(&stdout, "run 2 against base", "R ", 1),
        r0,
        1e-9,
        "kept R",
    );
    assert!(
        stderr.contains("no kept run `bse`; did you mean `base`?"),
        "{stderr}"
    );
    // The file written by `anacomp run --csv` is the same K = 0 run.
    assert!(
        stdout.contains("run 2 against airplane-cruise\n"),
        "{stdout}"
    );
    let against_file = &stdout[stdout.find("run 2 against airplane-cruise").unwrap()..];
    assert_rel(field(against_file, "", "R ", 0), r1, 1e-9, "this R");
    assert_rel(field(against_file, "", "R ", 1), r0, 1e-9, "file's R");
    assert!(stdout.contains("channels  S_N\n"), "{stdout}");
    let img = image::open(out.join("airplane-cruise-console.png")).unwrap();
    // One panel charted after `plot S_N`.
    assert_eq!(img.height(), anacomp::present::render::chart_height(1));
}

#[test]
fn the_session_completes_names_and_suggests_the_nearest() {
    let dir = tempfile::tempdir().unwrap();
    let (board_path, sheet_path) = cruise();
    let s = Session::open(&board_path, Some(&sheet_path), dir.path()).unwrap();
    let c = s.completer();
    let words = |v: &[&str]| v.iter().map(|w| w.to_string()).collect::<Vec<_>>();
    assert_eq!(c.complete("ru", 2), (0, words(&["run"])));
    assert_eq!(
        c.complete("s", 1),
        (0, words(&["save", "seed", "set", "show", "sweep"]))
    );
    assert_eq!(
        c.complete("set k", 5),
        (4, words(&["K1", "K2", "K3", "K4"]))
    );
    // Only the pots no parameter sets complete after `pot`.
    assert_eq!(
        c.complete("pot P_Q", 7),
        (4, words(&["P_QA", "P_QE", "P_QG", "P_QQ"]))
    );
    assert_eq!(c.complete("pot P_K", 7), (4, vec![]));
    assert_eq!(c.complete("plot S_N I", 10), (9, words(&["INV_Q", "I_A"])));
    let names = ["K1", "K2", "K3", "K4", "T"];
    assert_eq!(nearest("K33", names.into_iter()), Some("K3"));
    assert_eq!(nearest("k3", names.into_iter()), Some("K3"));
    assert_eq!(nearest("Q", names.into_iter()), None);
    assert_eq!(
        nearest("sweeep", ["save", "set", "sweep"].into_iter()),
        Some("sweep")
    );
}

#[test]
fn a_board_without_a_sheet_saves_a_sheet_that_sets_its_pot() {
    let dir = tempfile::tempdir().unwrap();
    let board_path = crate::helpers::fig3_path();
    let mut s = Session::open(&board_path, None, dir.path()).unwrap();
    let saved = dir.path().join("damp");
    assert!(
        matches!(s.execute("set K3 1"), Err(ConsoleError::Command(_))),
        "fig3 has no parameters"
    );
    // A setting the compiler refuses leaves the session as it was.
    assert!(matches!(
        s.execute("pot p_damp 1.5"),
        Err(ConsoleError::Compile(_))
    ));
    s.execute("pot p_damp 0.16").unwrap();
    s.execute(&format!("save {}", saved.display())).unwrap();
    let loaded = board::load_sheet(&saved.with_extension("ron")).unwrap();
    assert_eq!(loaded.sheet.pots.get("P_DAMP"), Some(&0.16));
    assert_eq!(loaded.sheet.pots.len(), 1);
    // Written again only with --force.
    let again = format!("save {}", saved.display());
    let refused = s.execute(&again).unwrap_err();
    assert!(matches!(refused, ConsoleError::Exists { .. }));
    assert!(refused.to_string().contains("--force"), "{refused}");
    s.execute(&format!("{again} --force")).unwrap();
}
