//! Operator rescaling (`anacomp::study::scale`, `anacomp scale`): the rescaled
//! sheet gives the same physical results as the original (and as the exact
//! Lyapunov values), every pot fits 0…1 and every amplifier peaks inside
//! ±100 V; a small board gets the factors computed by hand; a board that
//! cannot be rescaled says what to repatch; the command writes a new sheet
//! and never overwrites one without `--force`.

use std::path::{Path, PathBuf};

use assert_cmd::Command;

use anacomp::analysis::linear::{LinearModel, exact_physical};
use anacomp::machine::board::{self, LoadedBoard, LoadedSheet};
use anacomp::machine::bookkeeping;
use anacomp::machine::engine::{self, RunRequest, Stop};
use anacomp::machine::setup::Compiled;
use anacomp::present::outcome::phrase;
use anacomp::study::scale::{self, Item, Rescaled, ScaleError};
use anacomp::study::{Evaluation, Status, Study};

use crate::helpers::{assert_rel, load, root};

fn airplane() -> LoadedBoard {
    load(&root().join("patchboards/airplane.ron"))
}

fn sheet(name: &str) -> LoadedSheet {
    board::load_sheet(&root().join(format!("patchboards/{name}.ron"))).unwrap()
}

fn gains(k: [f64; 4]) -> Vec<(String, f64)> {
    ["K1", "K2", "K3", "K4"]
        .iter()
        .zip(k)
        .map(|(n, v)| (n.to_string(), v))
        .collect()
}

fn evaluate(b: &LoadedBoard, s: &LoadedSheet, sets: &[(String, f64)]) -> Evaluation {
    Study::new(b, Some(s), None)
        .unwrap_or_else(|e| panic!("{e}"))
        .evaluate(sets)
}

fn program(b: &LoadedBoard, s: &LoadedSheet, sets: &[(String, f64)]) -> Compiled {
    Study::new(b, Some(s), None)
        .unwrap_or_else(|e| panic!("{e}"))
        .program(sets)
        .unwrap_or_else(|e| panic!("{e}"))
}

/// `a` equals `b` to `rel` (both zero: a meter of a loop that carries
/// nothing at this setting).
fn assert_same(a: f64, b: f64, rel: f64, what: &str) {
    if a != b {
        assert_rel(a, b, rel, what);
    }
}

/// Every pot of the rescaled setting within 0…1 and every amplifier's peak
/// in the rescaled run inside ±reference.
fn assert_fits(b: &LoadedBoard, r: &Rescaled, sets: &[(String, f64)], what: &str) {
    let p = program(b, &r.sheet, sets);
    for (name, v, _) in &p.setup.pots {
        assert!((0.0..=1.0).contains(v), "{what}: pot {name} at {v}");
    }
    assert!(!r.peaks.is_empty());
    for peak in &r.peaks {
        assert!(
            peak.after <= p.reference,
            "{what}: {} peaks at {} V after rescaling",
            peak.component,
            peak.after
        );
    }
}

#[test]
fn rescaled_sheets_keep_the_physical_mean_squares_and_criteria() {
    let b = airplane();
    for condition in ["cruise", "landing"] {
        let s = sheet(condition);
        for k in [[0.0; 4], [0.44, 0.40, 250.0, 0.0]] {
            let sets = gains(k);
            let what = format!("{condition} {k:?}");
            let r = scale::rescale(&b, &s, &sets).unwrap_or_else(|e| panic!("{what}: {e}"));
            assert!(!r.changes.is_empty(), "{what}: nothing rescaled");
            assert_fits(&b, &r, &sets, &what);
            let before = evaluate(&b, &s, &sets);
            // The new sheet carries the setting: with or without the sets.
            for again in [sets.clone(), Vec::new()] {
                let after = evaluate(&b, &r.sheet, &again);
                assert_eq!(after.outcome.status, Status::Settled, "{what}");
                for (m, (x, y)) in after
                    .mean_squares
                    .iter()
                    .zip(&before.mean_squares)
                    .enumerate()
                {
                    assert_same(*x, *y, 1e-9, &format!("{what}: meter {m}"));
                }
                for (c, d) in after.criteria.iter().zip(&before.criteria) {
                    assert_same(
                        c.machine,
                        d.machine,
                        1e-9,
                        &format!("{what}: {} machine", c.name),
                    );
                    assert_same(
                        c.physical,
                        d.physical,
                        1e-9,
                        &format!("{what}: {} physical", c.name),
                    );
                }
            }
        }
    }
}

#[test]
fn at_the_papers_k4_the_shipped_sheet_overloads_and_the_rescaled_one_reads_the_lyapunov_values() {
    let b = airplane();
    let s = sheet("cruise");
    let sets = gains([0.0, 0.0, 0.0, 99_855.0]);
    let before = evaluate(&b, &s, &sets);
    assert!(
        before.outcome.status == Status::Overloaded,
        "{:?}",
        before.outcome
    );
    let r = scale::rescale(&b, &s, &sets).unwrap();
    assert_fits(&b, &r, &sets, "cruise K4 = 99855");
    let after = evaluate(&b, &r.sheet, &sets);
    assert_eq!(after.outcome.status, Status::Settled);
    assert_eq!(r.after.status, Status::Settled, "{:?}", r.after);
    assert!(phrase(&r.before).starts_with("OVERLOAD"), "{:?}", r.before);
    // The exact values of the original sheet: scaling does not enter
    // them, so the rescaled sheet's are the same.
    let p = program(&b, &s, &sets);
    let exact = exact_physical(&p, &LinearModel::extract(&p).unwrap()).unwrap();
    let q = program(&b, &r.sheet, &sets);
    let rescaled = exact_physical(&q, &LinearModel::extract(&q).unwrap()).unwrap();
    for (m, (x, e)) in rescaled.iter().zip(&exact).enumerate() {
        assert_rel(
            *x,
            *e,
            1e-12,
            &format!("meter {m}: Lyapunov of both sheets"),
        );
    }
    // At the board's step of 0.01 macsec the fast mode (hλ ≈ −0.39) leaves
    // RK4 6e-4 from them, and at K4 = 99855 the q meter reads only 0.19 V
    // (P_QE holds I_Q's group at ÷2 and PM_Q is at 1), so the settle rule's
    // 1e-12 × reference floor stops the run 2e-9 early. A run of the
    // rescaled sheet at 1/32 of the step for the board's whole 2000 macsecs
    // reaches them to 1e-9 — with nothing overloaded.
    let mut request = RunRequest::unrecorded(&q);
    request.options.step /= 32.0;
    request.options.settle_window = 2.0 * request.options.max_time;
    let run = engine::run_with(&q, &request);
    assert!(matches!(run.stop, Stop::TimeLimit { .. }) && run.overloads.is_empty());
    for (m, (x, e)) in bookkeeping::readings(&q, &run.meters)
        .iter()
        .zip(&exact)
        .enumerate()
    {
        assert_rel(
            x.integral_square.unwrap(),
            *e,
            1e-9,
            &format!("meter {m} against Lyapunov"),
        );
    }
    // The overloaded group is divided, and the change list says why.
    let eta = r
        .groups
        .iter()
        .find(|g| g.members.contains(&"S_Z".to_string()))
        .unwrap();
    assert!(eta.factor < 1.0 && eta.peak > 100.0, "{eta:?}");
    assert!(
        eta.why.contains("peaked at") && eta.why.contains("divided by"),
        "{}",
        eta.why
    );
    let scale_eta = r
        .changes
        .iter()
        .find(|c| {
            c.item
                == Item::Scale {
                    variable: "eta".into(),
                }
        })
        .unwrap();
    assert_rel(
        scale_eta.to / scale_eta.from,
        eta.factor,
        1e-12,
        "eta's scale",
    );
    assert!(
        scale_eta.line().contains("divided by"),
        "{}",
        scale_eta.line()
    );
    // The header says where the sheet came from and at which setting.
    let text = &r.sheet.source.text;
    assert!(text.starts_with("// Rescaled by anacomp"), "{text}");
    assert!(
        text.contains("cruise.ron") && text.contains("K4 = 99855"),
        "{text}"
    );
}

/// `x' = −0.5 x` from `x(0) = 1` at 2 V per unit (`X(0) = 2 V` from the
/// reference through `P_IC = 0.02`), `S = −0.9 X` through `P_S` into a
/// gain-1 summer (`y = x` at −1.8 V per unit), and `∫X² dτ` metered by a
/// gain-10 integrator through `P_M = 1`.
const SMALL: &str = r#"Board(
    title: "closed form for rescaling",
    machine: (step: 0.01, max_time: 200.0, settle_tolerance: 1e-12, settle_window: 10.0, record_interval: 0.1),
    time: (problem_per_macsec: 1.0, problem_unit: "s", real_seconds_per_macsec: 1.0),
    components: [
        Reference(name: "REF-", polarity: Minus),
        Pot(name: "P_IC"),
        Integrator(name: "X", inputs: [1], ic: Wired),
        Pot(name: "P_FB"),
        Pot(name: "P_S"),
        Summer(name: "S", inputs: [1]),
        Squarer(name: "SQ"),
        Pot(name: "P_M"),
        Integrator(name: "M", inputs: [10]),
    ],
    wires: [
        ("REF-", "P_IC.in"), ("P_IC", "X.ic"),
        ("X", "P_FB.in"), ("P_FB", "X.in1"),
        ("X", "P_S.in"), ("P_S", "S.in1"),
        ("X", "SQ.in"), ("SQ", "P_M.in"), ("P_M", "M.in1"),
    ],
    pots: { "P_IC": 0.02, "P_FB": 0.5, "P_S": 0.9, "P_M": 1.0 },
    variables: [
        (name: "x", at: "X", volts_per_unit: 2.0),
        (name: "y", at: "S", volts_per_unit: -1.8),
    ],
    recorder: ["X", "S", "M"],
    meters: [(name: "x2", integrator: "M")],
)"#;

#[test]
fn a_small_board_gets_the_factors_worked_out_by_hand() {
    let b = board::parse_board(SMALL, Path::new("small.ron")).unwrap();
    let s = board::parse_sheet(
        r#"PotSheet(title: "as patched")"#,
        Path::new("small-sheet.ron"),
    )
    .unwrap();
    let r = scale::rescale(&b, &s, &[]).unwrap();
    let peak = |name: &str| r.peaks.iter().find(|p| p.component == name).unwrap();
    let factor = |name: &str| {
        r.groups
            .iter()
            .find(|g| g.members.contains(&name.to_string()))
            .unwrap()
            .factor
    };
    // X peaks at its IC, 2 V: the largest round factor with 2f ≤ 90 is 20.
    assert_rel(peak("X").before, 2.0, 1e-12, "X before");
    assert_eq!(factor("X"), 20.0);
    assert_rel(peak("X").after, 40.0, 1e-12, "X after");
    // S peaks at 0.9 × 2 = 1.8 V and would take ×50 (90 V), but P_S from
    // X (×20) would need 0.9 × 50/20 = 2.25: the largest round factor
    // with 0.9 f/20 ≤ 1 is 20.
    assert_rel(peak("S").before, 1.8, 1e-12, "S before");
    assert_eq!(factor("S"), 20.0);
    assert_rel(peak("S").after, 36.0, 1e-12, "S after");
    let s_group = r
        .groups
        .iter()
        .find(|g| g.members.contains(&"S".into()))
        .unwrap();
    assert!(
        s_group.why.contains("P_S") && s_group.why.contains("2.2500"),
        "{}",
        s_group.why
    );
    // The meter reads 10 P_M ∫X²/100 dτ = 10 × 4/100 / (2 × 0.5) = 0.4 V;
    // ×200 gives 80 V, so P_M = 1 × 200/20² = 0.5, and it reads
    // 10 × 0.5 × (40²/100) / (2 × 0.5) = 80 V.
    assert_rel(peak("M").before, 0.4, 1e-9, "M before");
    assert_eq!(factor("M"), 200.0);
    assert_rel(peak("M").after, 80.0, 1e-9, "M after");
    let new = &r.sheet.sheet;
    assert_eq!(new.pots.get("P_IC"), Some(&0.4));
    assert_eq!(new.pots.get("P_M"), Some(&0.5));
    assert_eq!(new.pots.get("P_S"), None, "P_S keeps its setting");
    assert_eq!(
        new.pots.get("P_FB"),
        None,
        "P_FB feeds back into its own group"
    );
    assert_eq!(new.scales.get("x"), Some(&40.0));
    assert_eq!(new.scales.get("y"), Some(&-36.0));
    // ∫x² dt = 1/(2 × 0.5) = 1, on both sheets.
    for sh in [&s, &r.sheet] {
        let ev = evaluate(&b, sh, &[]);
        assert_eq!(ev.outcome.status, Status::Settled);
        assert_rel(ev.mean_squares[0], 1.0, 1e-9, "∫x² dt");
    }
}

/// `SMALL` with S at gain 10 (150 V: overloads) feeding `what` directly.
fn held(what: &str) -> String {
    SMALL
        .replace(r#"Summer(name: "S", inputs: [1]),"#, &format!(
            r#"Summer(name: "S", inputs: [10]), Limiter(name: "L", inputs: [1], lower: -100.0, upper: 100.0), {what}"#
        ))
        .replace(r#""P_IC": 0.02"#, r#""P_IC": 0.5"#)
        .replace(r#""P_S": 0.9"#, r#""P_S": 0.3"#)
}

#[test]
fn a_board_that_cannot_be_rescaled_says_what_to_repatch() {
    let s = board::parse_sheet(r#"PotSheet(title: "as patched")"#, Path::new("s.ron")).unwrap();
    // S (150 V) feeds the limiter without a pot: the limiter's bounds hold
    // its scale.
    let text = held("").replace(r#"("X", "SQ.in")"#, r#"("S", "L.in1"), ("X", "SQ.in")"#);
    let b = board::parse_board(&text, Path::new("held.ron")).unwrap();
    let e = scale::rescale(&b, &s, &[]).unwrap_err();
    assert!(matches!(e, ScaleError::Board(_)), "{e:?}");
    let msg = e.to_string();
    assert!(
        msg.contains("S peaks at 150") && msg.contains("limiter L") && msg.contains("repatch"),
        "{msg}"
    );
    // S feeds the limiter through P_L at 0.8: halving S would need P_L at
    // 1.6.
    let text = held(r#"Pot(name: "P_L"),"#)
        .replace(
            r#"("X", "SQ.in")"#,
            r#"("S", "P_L.in"), ("P_L", "L.in1"), ("X", "SQ.in")"#,
        )
        .replace(r#""P_M": 1.0"#, r#""P_M": 1.0, "P_L": 0.8"#);
    let b = board::parse_board(&text, Path::new("held.ron")).unwrap();
    let msg = scale::rescale(&b, &s, &[]).unwrap_err().to_string();
    assert!(
        msg.contains("pot P_L") && msg.contains("1.6000") && msg.contains("gain 10"),
        "{msg}"
    );
}

fn anacomp() -> Command {
    Command::cargo_bin("anacomp").unwrap()
}

#[test]
fn the_command_writes_a_new_sheet_and_never_overwrites_one_without_force() {
    let dir = tempfile::tempdir().unwrap();
    let cruise = dir.path().join("cruise.ron");
    std::fs::copy(root().join("patchboards/cruise.ron"), &cruise).unwrap();
    let board_path = root().join("patchboards/airplane.ron");
    let args = |extra: &[&str]| -> Vec<String> {
        let mut a = vec![
            "scale".to_string(),
            board_path.display().to_string(),
            "--pots".into(),
            cruise.display().to_string(),
            "--set".into(),
            "K4=99855".into(),
        ];
        a.extend(["--out".into(), dir.path().display().to_string()]);
        a.extend(extra.iter().map(|s| s.to_string()));
        a
    };
    let written: PathBuf = dir.path().join("airplane-cruise-K4=99855-scaled.ron");
    let out = anacomp().args(args(&[])).assert().success();
    let stdout = String::from_utf8_lossy(&out.get_output().stdout).into_owned();
    for part in [
        "peak before",
        "S_Z",
        "divided by 5",
        "meter pot PM_Q",
        "scale eta",
        "wrote",
    ] {
        assert!(stdout.contains(part), "{part} missing in:\n{stdout}");
    }
    let text = std::fs::read_to_string(&written).unwrap();
    assert!(text.starts_with("// Rescaled by anacomp"), "{text}");
    // It loads, compiles and runs with nothing overloaded.
    let b = airplane();
    let new = board::load_sheet(&written).unwrap();
    assert_eq!(evaluate(&b, &new, &[]).outcome.status, Status::Settled);
    // Again: refused, the file as it was.
    std::fs::write(&written, "// the operator's own\n").unwrap();
    let out = anacomp().args(args(&[])).assert().code(2);
    let stderr = String::from_utf8_lossy(&out.get_output().stderr).into_owned();
    assert!(
        stderr.contains("exists") && stderr.contains("--force"),
        "{stderr}"
    );
    assert_eq!(
        std::fs::read_to_string(&written).unwrap(),
        "// the operator's own\n"
    );
    // With --force it is replaced; --name names another file.
    anacomp().args(args(&["--force"])).assert().success();
    assert_eq!(std::fs::read_to_string(&written).unwrap(), text);
    let other = dir.path().join("mine.ron");
    anacomp().args(args(&["--name", "mine"])).assert().success();
    assert_eq!(std::fs::read_to_string(&other).unwrap(), text);
    // Bad input: a parameter the board lacks (2), a sheet that is not there (1).
    anacomp()
        .args(args(&["--set", "K9=1", "--force"]))
        .assert()
        .code(2);
    anacomp()
        .args([
            "scale",
            &board_path.display().to_string(),
            "--pots",
            &dir.path().join("missing.ron").display().to_string(),
        ])
        .assert()
        .code(1);
}

#[test]
fn the_command_exits_1_for_a_board_it_cannot_rescale_and_3_for_a_setting_that_diverges() {
    let dir = tempfile::tempdir().unwrap();
    let sheet = dir.path().join("s.ron");
    std::fs::write(&sheet, r#"PotSheet(title: "as patched")"#).unwrap();
    let scale = |board: &str, name: &str| {
        let path = dir.path().join(name);
        std::fs::write(&path, board).unwrap();
        let out = anacomp()
            .args(["scale", &path.display().to_string(), "--pots"])
            .arg(&sheet)
            .arg("--out")
            .arg(dir.path())
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
        (out.status.code(), stderr)
    };
    let held = held("").replace(r#"("X", "SQ.in")"#, r#"("S", "L.in1"), ("X", "SQ.in")"#);
    let (code, stderr) = scale(&held, "held.ron");
    assert_eq!(code, Some(1), "{stderr}");
    assert!(
        stderr.contains("cannot rescale") && stderr.contains("repatch"),
        "{stderr}"
    );
    // x' = +0.5 x: the feedback through an inverter.
    let growing = SMALL
        .replace(
            r#"Pot(name: "P_FB"),"#,
            r#"Pot(name: "P_FB"), Inverter(name: "NX"),"#,
        )
        .replace(
            r#"("X", "P_FB.in")"#,
            r#"("X", "NX.in"), ("NX", "P_FB.in")"#,
        );
    let (code, stderr) = scale(&growing, "growing.ron");
    assert_eq!(code, Some(3), "{stderr}");
    assert!(stderr.contains("diverges"), "{stderr}");
    assert!(!dir.path().join("growing-s-scaled.ron").exists());
}

#[test]
fn scale_and_show_spell_a_scale_factors_unit_alike() {
    // The airplane declares q in rad/s and q_hat in rad/airsec: volts per a
    // quotient is written with the divisor in parentheses.
    let dir = tempfile::tempdir().unwrap();
    let text = |args: &[&str]| -> String {
        let out = anacomp()
            .args(args)
            .assert()
            .success()
            .get_output()
            .stdout
            .clone();
        String::from_utf8(out).unwrap()
    };
    let board = root().join("patchboards/airplane.ron");
    let cruise = root().join("patchboards/cruise.ron");
    let scale = text(&[
        "scale",
        board.to_str().unwrap(),
        "--pots",
        cruise.to_str().unwrap(),
        "--set",
        "K4=99855",
        "--out",
        dir.path().to_str().unwrap(),
    ]);
    let show = text(&[
        "show",
        board.to_str().unwrap(),
        "--pots",
        cruise.to_str().unwrap(),
    ]);
    for (variable, unit) in [("q", "V/(rad/s)"), ("q_hat", "V/(rad/airsec)")] {
        let scale_line = scale
            .lines()
            .find(|l| l.trim_start().starts_with(&format!("scale {variable} ")))
            .unwrap_or_else(|| panic!("no scale line for {variable} in\n{scale}"));
        assert!(
            scale_line.contains(&format!(": {unit} on ")),
            "{scale_line}"
        );
        let show_line = show
            .lines()
            .find(|l| l.split_whitespace().next() == Some(variable) && l.contains(" on "))
            .unwrap_or_else(|| panic!("no scale factor line for {variable} in\n{show}"));
        assert!(show_line.contains(&format!(" {unit} ")), "{show_line}");
    }
}
