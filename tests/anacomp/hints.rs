//! What the program tells the operator is true: a repatch hint's pots are
//! settable and its arithmetic gives the gain back, a run that diverges
//! only because the step is too long says so with a step that runs, the
//! stability line names the mode the gains change and judges no start that
//! is not an equilibrium, and the Etkin wording appears only with an
//! exponential gust.

use crate::helpers::LOTKA_VOLTERRA;
use std::path::Path;

use crate::helpers::{fig3_path, root};

/// Runs the binary in the repository root; (exit code, stdout, stderr).
fn anacomp(args: &[&str]) -> (i32, String, String) {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_anacomp"))
        .args(args)
        .current_dir(root())
        .output()
        .unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8(out.stdout).unwrap(),
        String::from_utf8(out.stderr).unwrap(),
    )
}

/// The number right after the first `prefix` in `text`.
fn number_after(text: &str, prefix: &str) -> f64 {
    let at = text
        .find(prefix)
        .unwrap_or_else(|| panic!("no {prefix:?} in {text}"))
        + prefix.len();
    let digits: String = text[at..]
        .chars()
        .take_while(|c| c.is_ascii_digit() || *c == '.' || *c == '-')
        .collect();
    digits
        .parse()
        .unwrap_or_else(|_| panic!("no number after {prefix:?} in {text}"))
}

/// The coefficient a hint's arithmetic gives, `pot p × 10 (summer) … × 10
/// (input)`, with every pot it names; checks that every pot is ≤ 1.
fn hinted_coefficient(hint: &str) -> f64 {
    let pot = number_after(hint, ": pot ");
    assert!(pot <= 1.0, "the hint proposes a pot above 1: {hint}");
    let factors = hint.matches(" × 10 (").count() as i32;
    pot * 10f64.powi(factors)
}

/// A first-order lag `x' = −a x` whose rate `a` is a parameter on a pot
/// fed into a gain-1 input; x from 50 V, metered.
const LAG: &str = r#"Board(
    title: "lag",
    machine: (step: 0.01, max_time: 200.0),
    time: (problem_per_macsec: 1.0, problem_unit: "s", real_seconds_per_macsec: 1.0),
    components: [
        Integrator(name: "X", inputs: [1], ic: Volts(50.0)),
        Pot(name: "P_A"),
        Squarer(name: "SQ"),
        Integrator(name: "M", inputs: [1]),
    ],
    wires: [("X", "P_A.in"), ("P_A", "X.in1"), ("X", "SQ.in"), ("SQ", "M.in1")],
    pots: { "P_A": 0.5 },
    parameters: [(name: "A", unit: "1/s", doc: "decay rate", pot: "P_A", value: 0.5, pot_per_unit: 1.0)],
    variables: [(name: "x", unit: "", at: "X", volts_per_unit: 50.0)],
    recorder: ["X"],
    meters: [(name: "x2", integrator: "M")],
)"#;

fn write(dir: &Path, name: &str, text: &str) -> String {
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path.to_str().unwrap().to_string()
}

#[test]
fn a_gain_that_needs_a_pot_of_25_gets_a_hint_whose_pots_are_at_most_1() {
    // K1 = 50 rad/g: P_K1 = 0.5 per rad/g, already on a gain-10 input, so
    // the coefficient is 25 × 10 = 250: two gain-10 summers after the pot,
    // whose inversions cancel.
    let board = root().join("patchboards/airplane.ron");
    let (code, _, err) = anacomp(&[
        "run",
        board.to_str().unwrap(),
        "--set",
        "K1=50",
        "--no-plot",
    ]);
    assert_eq!(code, 2, "{err}");
    let needed = number_after(&err, "needs pot P_K1 at ");
    assert_eq!(needed, 25.0);
    assert!(err.contains("at gain 10"), "{err}");
    let hint = &err[err.find("hint:").expect("a hint")..];
    assert!(
        (hinted_coefficient(hint) - needed * 10.0).abs() < 1e-9,
        "{hint}"
    );
    assert!(hint.contains("inversions cancel"), "{hint}");

    // K1 = 3: one summer, which inverts, and the hint says so.
    let (_, _, err) = anacomp(&["run", board.to_str().unwrap(), "--set", "K1=3", "--no-plot"]);
    let needed = number_after(&err, "needs pot P_K1 at ");
    let hint = &err[err.find("hint:").expect("a hint")..];
    assert!(
        (hinted_coefficient(hint) - needed * 10.0).abs() < 1e-9,
        "{hint}"
    );
    assert!(hint.contains("inverts the signal"), "{hint}");
}

#[test]
fn a_pot_on_a_gain_1_input_past_10_gets_the_gain_10_input_and_a_summer() {
    let dir = tempfile::tempdir().unwrap();
    let lag = write(dir.path(), "lag.ron", LAG);
    // A = 25 per s: P_A at 25 on a gain-1 input.
    let (code, _, err) = anacomp(&["run", &lag, "--set", "A=25", "--no-plot"]);
    assert_eq!(code, 2, "{err}");
    let hint = &err[err.find("hint:").expect("a hint")..];
    assert!(hint.contains("move its cord to a gain-10 input"), "{hint}");
    assert!((hinted_coefficient(hint) - 25.0).abs() < 1e-9, "{hint}");
    assert!(hint.contains("inverts the signal"), "{hint}");
    // A = 5: the gain-10 input alone serves, with no summer to invert.
    let (_, _, err) = anacomp(&["run", &lag, "--set", "A=5", "--no-plot"]);
    assert!(err.contains("the pot would then read 0.5000"), "{err}");
    assert!(!err.contains("invert"), "{err}");
}

#[test]
fn a_stable_board_run_with_too_long_a_step_names_lambda_h_and_a_step_that_runs() {
    // Fig. 3 (x'' + 1.2x' + x, |λ| = 1 per macsec) at 4 macsecs a step:
    // |λh| = 4, past RK4's reach.
    let fig3 = fig3_path();
    let (code, _, err) = anacomp(&["run", fig3.to_str().unwrap(), "--step", "4", "--no-plot"]);
    assert_eq!(code, 3, "{err}");
    assert!(err.contains("|λh| = 4.000"), "{err}");
    assert!(!err.contains("check the gains"), "{err}");
    let step = number_after(&err, "--step ");
    assert!(
        step < 2.6,
        "RK4 decays |λh| up to 2.63 in this mode's direction: {err}"
    );
    let (code, out, err) = anacomp(&[
        "run",
        fig3.to_str().unwrap(),
        "--step",
        &step.to_string(),
        "--no-plot",
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("settled at"), "{out}");

    // A real mode: the lag at a = 0.5 per macsec and a 7-macsec step,
    // |λh| = 3.5 past 2.785 on the real axis.
    let dir = tempfile::tempdir().unwrap();
    let lag = write(dir.path(), "lag.ron", LAG);
    let (code, _, err) = anacomp(&["run", &lag, "--step", "7", "--no-plot"]);
    assert_eq!(code, 3, "{err}");
    assert!(
        err.contains("|λh| = 3.500") && err.contains("2.785 on the real axis"),
        "{err}"
    );
    let step = number_after(&err, "--step ");
    assert!(0.5 * step < 2.785, "{err}");
    let (code, out, err) = anacomp(&["run", &lag, "--step", &step.to_string(), "--no-plot"]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("settled at"), "{out}");
}

#[test]
fn a_lotka_volterra_board_off_its_equilibrium_gets_no_stability_verdict() {
    let dir = tempfile::tempdir().unwrap();
    let off = write(
        dir.path(),
        "lv.ron",
        &LOTKA_VOLTERRA.replace("U0", "20.0").replace("V0", "20.0"),
    );
    let (_, out, err) = anacomp(&["run", &off, "--no-plot"]);
    let line = out
        .lines()
        .find(|l| l.starts_with("stability"))
        .unwrap_or_else(|| panic!("{out}{err}"));
    assert!(
        !line.contains("every mode decays") && !line.contains("UNSTABLE"),
        "{line}"
    );
    assert!(line.contains("not an equilibrium"), "{line}");
    // At its equilibrium the linearisation is the whole story near it: a
    // centre, λ = ±i √(ac) = ±0.2i per s, marginal.
    let at = write(
        dir.path(),
        "lv_eq.ron",
        &LOTKA_VOLTERRA.replace("U0", "40.0").replace("V0", "40.0"),
    );
    let (_, out, _) = anacomp(&["run", &at, "--no-plot"]);
    let line = out.lines().find(|l| l.starts_with("stability")).unwrap();
    assert!(
        line.contains("marginal") && line.contains("λ = 0 ± 0.200000i"),
        "{line}"
    );
}

#[test]
fn the_stability_line_names_the_plants_mode_not_the_gust_generators() {
    // Fig. 3: x'' + 1.2x' + x driven by 10 exp(−0.1t): the plant's modes are
    // −0.6 ± 0.8i; the generator's −0.1 is the input's own, beside it.
    let (_, out, _) = anacomp(&["run", fig3_path().to_str().unwrap(), "--no-plot"]);
    let line = out.lines().find(|l| l.starts_with("stability")).unwrap();
    let least = &line[line.find("least damped:").unwrap()..];
    assert!(
        least.starts_with("least damped: λ = -0.600000 ± 0.800000i"),
        "{line}"
    );
    assert!(
        line.contains("input generator's own mode λ = -0.100000"),
        "{line}"
    );
}

#[test]
fn etkins_theorem_is_named_only_with_an_exponential_gust_and_a_ramp_gust_prints_its_peaks() {
    let (_, out, _) = anacomp(&["run", fig3_path().to_str().unwrap(), "--no-plot"]);
    assert!(out.contains("by Etkin's theorem"), "{out}");
    // The ramp gust example: e peaks at t = L = 10 s at
    // U (T/L)(1 − e^(−L/T)) = 20 · 0.2 · (1 − e^(−5)) ft/s.
    let ramp = root().join("patchboards/examples/ramp_gust.ron");
    let (_, out, _) = anacomp(&["run", ramp.to_str().unwrap(), "--no-plot"]);
    assert!(
        !out.contains("Etkin") && !out.contains("mean square"),
        "{out}"
    );
    let peak = 20.0 * 0.2 * (1.0 - (-5.0f64).exp());
    let printed = number_after(&out, "peak      e = ");
    assert!(
        (printed - peak).abs() < 1e-3,
        "{printed} against {peak}: {out}"
    );
    assert!(out.contains("at t = 10 s"), "{out}");
    let airplane_ramp = root().join("patchboards/airplane_ramp.ron");
    let (_, out, _) = anacomp(&["run", airplane_ramp.to_str().unwrap(), "--no-plot"]);
    assert!(
        !out.contains("Etkin") && out.contains("peak      n = "),
        "{out}"
    );
}
