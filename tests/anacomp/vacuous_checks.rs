//! Checks that test nothing are not shown as results: `anacomp check` says
//! "not tested" for a meter whose variable is identically 0 (no counts of
//! zero crossings, no Duhamel difference, no agreement of zeros) and does
//! not judge a board on which every metered variable is 0; `anacomp
//! turbulence` does not call an interval `[0, 0]` (or any interval of no
//! width) "inside"; and the console gives no stability verdict to a board
//! that does not start at an equilibrium, wording the line as `anacomp
//! run` does; its sweep gives the one least `anacomp sweep` gives, flagged
//! on the end of its range.

use crate::helpers::LOTKA_VOLTERRA;
use std::path::Path;

use anacomp::analysis::linear::LinearModel;
use anacomp::machine::board;
use anacomp::machine::compiler::{self, Settings};
use anacomp::machine::engine;
use anacomp::present::turbulence::interval_verdict;
use anacomp::study::turbulence::{self, MeterResult, mean_and_error, student_t_quantile};
use nalgebra::{DMatrix, DVector, dmatrix, dvector};

use crate::helpers::{compile_with, fig3_path, load, root};

/// Runs the binary in the repository root with `stdin`; (exit code,
/// stdout, stderr).
fn anacomp(args: &[&str], stdin: &str) -> (i32, String, String) {
    use std::io::Write;
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_anacomp"))
        .args(args)
        .current_dir(root())
        .stdin(std::process::Stdio::piped())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    child
        .stdin
        .take()
        .unwrap()
        .write_all(stdin.as_bytes())
        .unwrap();
    let out = child.wait_with_output().unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8(out.stdout).unwrap(),
        String::from_utf8(out.stderr).unwrap(),
    )
}

/// The lines of `text` that start with `prefix`.
fn lines_of<'t>(text: &'t str, prefix: &str) -> Vec<&'t str> {
    text.lines().filter(|l| l.starts_with(prefix)).collect()
}

/// The RK4 meter readings (volts) of a compiled board.
fn meter_volts(p: &anacomp::machine::setup::Compiled) -> Vec<f64> {
    let run = engine::run(p);
    assert!(run.is_valid(), "{:?}", run.stop);
    run.meters
}

#[test]
fn a_variable_is_identically_zero_exactly_when_no_power_of_a_reaches_it() {
    // ż = diag(−1, −2) z from (1, 0): z₂(t) = 0, z₁(t) = e^(−t).
    let model = |a: DMatrix<f64>, z0: DVector<f64>| LinearModel {
        states: vec![0, 1],
        a,
        z0,
        meters: Vec::new(),
        problem_per_macsec: 1.0,
    };
    let apart = model(dmatrix![-1.0, 0.0; 0.0, -2.0], dvector![1.0, 0.0]);
    assert!(apart.identically_zero(&dvector![0.0, 1.0]));
    assert!(!apart.identically_zero(&dvector![1.0, 0.0]));
    // Coupled, ż₂ = z₁ − 2 z₂: z₂(t) = e^(−t) − e^(−2t), zero only at t = 0.
    let coupled = model(dmatrix![-1.0, 0.0; 1.0, -2.0], dvector![1.0, 0.0]);
    assert!(!coupled.identically_zero(&dvector![0.0, 1.0]));
    // z₁ − z₂ from (1, 1) under ż = −z: e^(−t) − e^(−t) = 0.
    let equal = model(dmatrix![-1.0, 0.0; 0.0, -1.0], dvector![1.0, 1.0]);
    assert!(equal.identically_zero(&dvector![1.0, -1.0]));
    assert!(!equal.identically_zero(&dvector![1.0, 1.0]));
    // At rest everything is 0.
    let rest = model(dmatrix![-1.0, 0.0; 1.0, -2.0], dvector![0.0, 0.0]);
    assert!(rest.identically_zero(&dvector![1.0, 1.0]));
}

#[test]
fn check_says_not_tested_for_a_meter_whose_variable_is_identically_zero() {
    // In cruise with every gain 0 the elevator never moves: its RK4 meter
    // reads exactly 0 V (η² was 0 at every stage of every step), while n
    // and q respond to the gust.
    let b = load(&root().join("patchboards/airplane.ron"));
    let sheet = board::load_sheet(&root().join("patchboards/cruise.ron")).unwrap();
    let settings = Settings {
        sheet: Some(&sheet),
        ..Settings::default()
    };
    let p = compiler::compile(&b, &settings).unwrap();
    let volts = meter_volts(&p);
    let names: Vec<&str> = p.meters.iter().map(|m| m.name.as_str()).collect();
    assert_eq!(names, ["n2", "q2", "eta2"]);
    assert_eq!(volts[2], 0.0);
    assert!(volts[0] != 0.0 && volts[1] != 0.0, "{volts:?}");

    let (code, out, err) = anacomp(
        &[
            "check",
            "patchboards/airplane.ron",
            "--pots",
            "patchboards/cruise.ron",
            "--no-plot",
        ],
        "",
    );
    assert_eq!(code, 0, "{out}{err}");
    let not_tested = "not tested: eta is identically 0 on this board";
    // The methods table, the spectra table and the Duhamel line: for eta2
    // only the reason, no numbers, no ∞ for its zero crossings.
    let eta = lines_of(&out, "eta2 ");
    assert_eq!(eta.len(), 2, "{out}");
    for line in eta {
        assert!(line.ends_with(not_tested), "{line}");
        assert!(!line.contains('∞') && !line.contains('%'), "{line}");
    }
    assert_eq!(
        lines_of(&out, "duhamel   eta2"),
        [format!("duhamel   eta2: {not_tested}")],
        "{out}"
    );
    // n2 and q2 are still compared, and agree.
    for meter in ["n2 ", "q2 "] {
        for line in lines_of(&out, meter) {
            assert!(!line.contains("not tested"), "{line}");
        }
    }
    assert!(out.contains("agreement OK"), "{out}");
    // The JSON view says the same: eta2 not tested, its comparisons null.
    let (_, json, _) = anacomp(
        &[
            "check",
            "patchboards/airplane.ron",
            "--pots",
            "patchboards/cruise.ron",
            "--no-plot",
            "--json",
        ],
        "",
    );
    let v: serde_json::Value = serde_json::from_str(json.trim()).unwrap();
    let meters = v["meters"].as_array().unwrap();
    assert_eq!(meters[2]["tested"], false, "{}", meters[2]);
    assert!(meters[2]["rk4_vs_lyapunov"].is_null(), "{}", meters[2]);
    assert!(meters[2]["n0_exponential"].is_null(), "{}", meters[2]);
    assert_eq!(meters[0]["tested"], true, "{}", meters[0]);
    assert!(meters[0]["rk4_vs_lyapunov"].is_f64(), "{}", meters[0]);
}

#[test]
fn check_does_not_judge_a_board_on_which_every_metered_variable_is_zero() {
    // Fig. 3 with its gust generator's IC at 0 stays at rest: x ≡ 0, and
    // the RK4 meter reads exactly 0 V.
    let b = load(&fig3_path());
    let p = compile_with(&b, &[("P_IC", 0.0)]).unwrap();
    assert_eq!(meter_volts(&p), [0.0]);
    let (code, out, err) = anacomp(
        &[
            "check",
            "patchboards/fig3_etkin.ron",
            "--pot",
            "P_IC=0",
            "--no-plot",
        ],
        "",
    );
    assert_eq!(code, 4, "{out}{err}");
    assert!(!out.contains("agreement OK"), "{out}");
    assert!(
        out.contains("agreement not judged: every metered variable is identically 0 on this board"),
        "{out}"
    );
    assert!(
        out.contains("duhamel   x2: not tested: x is identically 0 on this board"),
        "{out}"
    );
    assert!(err.contains("the check failed"), "{err}");

    // The same board with its gust checks, and passes.
    let (code, out, err) = anacomp(&["check", "patchboards/fig3_etkin.ron", "--no-plot"], "");
    assert_eq!(code, 0, "{out}{err}");
    assert!(
        out.contains("agreement OK") && !out.contains("not tested"),
        "{out}"
    );
}

#[test]
fn check_prints_a_real_mode_without_an_imaginary_part() {
    // Fig. 3's modes: the gust generator's −0.1 (real) and the plant's
    // −0.6 ± 0.8i.
    let (_, out, _) = anacomp(&["check", "patchboards/fig3_etkin.ron", "--no-plot"], "");
    let modes = lines_of(&out, "          λ =");
    assert_eq!(modes.len(), 2, "{out}");
    assert!(
        modes[0].contains("-0.100000") && !modes[0].contains('i'),
        "{}",
        modes[0]
    );
    assert!(modes[1].contains("+0.800000i"), "{}", modes[1]);
}

#[test]
fn turbulence_does_not_count_a_zero_interval_as_inside() {
    // The cruise sheet's gains are 0: η is 0 in turbulence too. The exact
    // (discrete Lyapunov) mean square of the held noise says so without
    // running the board.
    let b = load(&root().join("patchboards/airplane_turbulence.ron"));
    let sheet = board::load_sheet(&root().join("patchboards/cruise_turbulence.ron")).unwrap();
    let settings = Settings {
        sheet: Some(&sheet),
        ..Settings::default()
    };
    let p = compiler::compile(&b, &settings).unwrap();
    let held = turbulence::exact(&p).unwrap().held;
    assert_eq!(p.meters[2].name, "eta2");
    assert_eq!(held[2], 0.0);
    assert!(held[0] > 0.0 && held[1] > 0.0, "{held:?}");

    let dir = tempfile::tempdir().unwrap();
    let out_dir = dir.path().to_str().unwrap();
    let (code, out, err) = anacomp(
        &[
            "turbulence",
            "patchboards/airplane_turbulence.ron",
            "--pots",
            "patchboards/cruise_turbulence.ron",
            "--runs",
            "2",
            "--duration",
            "300",
            "--out",
            out_dir,
        ],
        "",
    );
    assert_eq!(code, 0, "{out}{err}");
    assert_eq!(
        lines_of(&out, "eta2 "),
        ["eta2     not tested: eta is identically 0 on this board"],
        "{out}"
    );
    for meter in ["n2 ", "q2 "] {
        let line = lines_of(&out, meter)[0];
        assert!(line.ends_with("the interval"), "{line}");
    }
}

/// A meter's statistics over runs that gave `per_run`, as the study makes
/// them.
fn meter(per_run: &[f64]) -> MeterResult {
    let (mean, se) = mean_and_error(per_run);
    let t = student_t_quantile(0.95, per_run.len() as f64 - 1.0);
    MeterResult {
        name: "y2".into(),
        variable: "y".into(),
        unit: "m".into(),
        per_run: per_run.to_vec(),
        mean,
        standard_error: se,
        ci95: se.map(|s| (mean - t * s, mean + t * s)),
    }
}

#[test]
fn an_interval_of_no_width_tests_nothing() {
    // Runs 1 and 3: mean 2, s = √2, standard error 1, t₀.₉₇₅(1) = 12.706:
    // the interval 2 ± 12.706 holds 2 and not 20.
    let scattered = meter(&[1.0, 3.0]);
    assert_eq!(
        interval_verdict(&scattered, Some(2.0)),
        "inside the interval"
    );
    assert_eq!(
        interval_verdict(&scattered, Some(20.0)),
        "OUTSIDE the interval"
    );
    // Runs that agree exactly (noise that does not reach the meter): the
    // interval [2, 2] holds 2, but tests nothing.
    let agreed = meter(&[2.0, 2.0, 2.0]);
    assert_eq!(agreed.ci95, Some((2.0, 2.0)));
    let verdict = interval_verdict(&agreed, Some(2.0));
    assert!(verdict.starts_with("not tested"), "{verdict}");
    // A variable that is 0 in every run.
    let zero = meter(&[0.0, 0.0]);
    assert_eq!(
        interval_verdict(&zero, Some(0.0)),
        "not tested: y is identically 0 on this board"
    );
}

/// The `stability` line of `anacomp run` and of one `run` in the console,
/// on the Lotka–Volterra board from (`u0`, `v0`).
fn stability_lines(dir: &Path, u0: &str, v0: &str) -> (Option<String>, Option<String>) {
    let board = dir.join(format!("lv-{u0}-{v0}.ron"));
    std::fs::write(&board, LOTKA_VOLTERRA.replace("U0", u0).replace("V0", v0)).unwrap();
    let board = board.to_str().unwrap();
    let out_dir = dir.to_str().unwrap();
    let stability = |text: &str| lines_of(text, "stability").first().map(|l| l.to_string());
    let (_, run, _) = anacomp(&["run", board, "--no-plot", "--out", out_dir], "");
    let (code, console, err) = anacomp(&["console", board, "--out", out_dir], "run\n");
    assert_eq!(code, 0, "{console}{err}");
    (stability(&run), stability(&console))
}

#[test]
fn the_console_gives_no_stability_verdict_off_an_equilibrium_and_words_it_as_run_does() {
    let dir = tempfile::tempdir().unwrap();
    // From (20, 20) the linearisation is [[0.1, −0.1], [0.1, −0.1]]: both
    // eigenvalues 0, which says nothing of the orbit around (40, 40).
    let (run, console) = stability_lines(dir.path(), "20.0", "20.0");
    let console = console.expect("the console warns of a mode that does not decay");
    assert!(
        !console.contains("UNSTABLE") && !console.contains("every mode decays"),
        "{console}"
    );
    assert!(console.contains("not an equilibrium"), "{console}");
    assert_eq!(Some(console), run);
    // At the equilibrium: a centre, λ = ±i √(ac) = ±0.2i per s, marginal
    // (not UNSTABLE), in both.
    let (run, console) = stability_lines(dir.path(), "40.0", "40.0");
    let console = console.expect("a marginal mode is shown");
    assert!(
        console.contains("marginal") && console.contains("λ = 0 ± 0.200000i"),
        "{console}"
    );
    assert_eq!(Some(console), run);
}

#[test]
fn the_consoles_sweep_gives_its_least_as_sweep_does_flagged_at_the_range_end() {
    // Cruise, K1 over 0…0.2: n2's machine reading ∫e_n² dτ is least at
    // K1 = 0, the lower end of the range.
    let p = crate::helpers::airplane("cruise", [0.0; 4]);
    let run = engine::run(&p);
    assert!(run.is_valid());
    let squares: Vec<f64> = anacomp::machine::bookkeeping::readings(&p, &run.meters)
        .iter()
        .map(|r| r.integral_square.unwrap())
        .collect();
    let n2 = anacomp::machine::bookkeeping::machine_readings(&p, &squares)[0];

    let dir = tempfile::tempdir().unwrap();
    let out_dir = dir.path().to_str().unwrap();
    let least = |text: &str| lines_of(text, "least n2:").first().map(|l| l.to_string());
    let (code, console, err) = anacomp(
        &[
            "console",
            "patchboards/airplane.ron",
            "--pots",
            "patchboards/cruise.ron",
            "--out",
            out_dir,
        ],
        "sweep K1 0:0.2:0.1\n",
    );
    assert_eq!(code, 0, "{console}{err}");
    let (code, sweep, err) = anacomp(
        &[
            "sweep",
            "patchboards/airplane.ron",
            "--pots",
            "patchboards/cruise.ron",
            "--vary",
            "K1=0:0.2:0.1",
            "--out",
            out_dir,
        ],
        "",
    );
    assert_eq!(code, 0, "{sweep}{err}");
    let line = least(&console).unwrap_or_else(|| panic!("{console}"));
    assert_eq!(Some(line.clone()), least(&sweep));
    assert!(
        line.contains("at K1 = 0, at the range's lower end"),
        "{line}"
    );
    let shown: f64 = line["least n2: ".len()..]
        .split_whitespace()
        .next()
        .unwrap()
        .parse()
        .unwrap();
    crate::helpers::assert_rel(shown, n2, 1e-9, "the least n2");
}
