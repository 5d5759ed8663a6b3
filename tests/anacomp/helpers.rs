//! Small helpers shared by the tests: compile a board from text, run it,
//! read a trace.

use std::path::{Path, PathBuf};

use anacomp::machine::board::{self, LoadedBoard};
use anacomp::machine::compiler::{self, Settings};
use anacomp::machine::diagnostics::Problems;
use anacomp::machine::engine::{self, Run};
use anacomp::machine::program::Program;
use anacomp::machine::setup::Compiled;

/// The repository root.
pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The shipped Fig. 3 board.
pub fn fig3_path() -> PathBuf {
    root().join("patchboards/fig3_etkin.ron")
}

/// Loads a shipped board.
pub fn load(path: &Path) -> LoadedBoard {
    board::load_board(path).unwrap_or_else(|e| panic!("{e}"))
}

/// Compiles a board with pot overrides.
pub fn compile_with(b: &LoadedBoard, overrides: &[(&str, f64)]) -> Result<Compiled, Problems> {
    let settings = Settings {
        sheet: None,
        overrides: overrides.iter().map(|(k, v)| (k.to_string(), *v)).collect(),
        sets: Vec::new(),
        profile: None,
        seed: None,
    };
    compiler::compile(b, &settings)
}

/// Parses and compiles a board written in a test.
pub fn compile_text(text: &str) -> Result<Compiled, Problems> {
    let b = board::parse_board(text, Path::new("test.ron")).map_err(Problems::from)?;
    compile_with(&b, &[])
}

/// Parses, compiles and runs a board written in a test.
pub fn run_text(text: &str) -> (Compiled, Run) {
    let p = compile_text(text).unwrap_or_else(|e| panic!("{e}"));
    let r = engine::run(&p);
    (p, r)
}

/// The recorded samples of a channel.
pub fn channel<'r>(p: &Program, r: &'r Run, name: &str) -> &'r [f64] {
    let c = p.find(name).expect("component");
    let k = r
        .trace
        .channels
        .iter()
        .position(|&x| x == c)
        .expect("recorded");
    &r.trace.values[k]
}

/// The first recorded value of a channel (at τ = 0).
pub fn at_start(p: &Program, r: &Run, name: &str) -> f64 {
    channel(p, r, name)[0]
}

/// The last recorded value of a channel.
pub fn at_end(p: &Program, r: &Run, name: &str) -> f64 {
    *channel(p, r, name).last().expect("sample")
}

/// The airplane board with a flight-condition sheet and gains K1–K4.
pub fn airplane(sheet: &str, k: [f64; 4]) -> Compiled {
    let b = load(&root().join("patchboards/airplane.ron"));
    let s = board::load_sheet(&root().join(format!("patchboards/{sheet}.ron"))).unwrap();
    let sets = ["K1", "K2", "K3", "K4"]
        .iter()
        .zip(k)
        .map(|(n, v)| (n.to_string(), v))
        .collect();
    compiler::compile(
        &b,
        &Settings {
            sheet: Some(&s),
            overrides: vec![],
            sets,
            profile: None,
            seed: None,
        },
    )
    .unwrap_or_else(|e| panic!("{e}"))
}

/// Asserts `a` is within `rel` of `b`, relative.
pub fn assert_rel(a: f64, b: f64, rel: f64, what: &str) {
    let err = ((a - b) / b).abs();
    assert!(
        err <= rel,
        "{what}: {a} vs {b}: relative error {err:e} > {rel:e}"
    );
}

/// A minimal board around the given components, wires and pots, run for
/// `time` macsecs with every listed channel recorded.
pub fn small_board(components: &str, wires: &str, pots: &str, recorder: &str, time: f64) -> String {
    format!(
        r#"Board(
    title: "test",
    machine: (step: 0.01, max_time: {time}, record_interval: 0.01),
    time: (problem_per_macsec: 1.0, problem_unit: "s", real_seconds_per_macsec: 1.0),
    components: [{components}],
    wires: [{wires}],
    pots: {{{pots}}},
    recorder: [{recorder}],
)"#
    )
}

/// Lotka–Volterra, `u' = a u − b u v/100`, `v' = −c v + d u v/100` (volts),
/// a = c = 0.2, b = d = 0.5: the equilibrium is u = v = 40 V; the board
/// starts at `U0`, `V0`.
pub const LOTKA_VOLTERRA: &str = r#"Board(
    title: "Lotka-Volterra",
    machine: (step: 0.01, max_time: 50.0),
    time: (problem_per_macsec: 1.0, problem_unit: "s", real_seconds_per_macsec: 1.0),
    components: [
        Integrator(name: "U", inputs: [1, 1], ic: Volts(U0)),
        Integrator(name: "V", inputs: [1, 1], ic: Volts(V0)),
        Inverter(name: "NU"),
        Multiplier(name: "MUL", realisation: QuarterSquare),
        Inverter(name: "NM"),
        Pot(name: "P_A"), Pot(name: "P_B"), Pot(name: "P_C"), Pot(name: "P_D"),
    ],
    wires: [
        ("U", "NU.in"), ("NU", "P_A.in"), ("P_A", "U.in1"),
        ("U", "MUL.in1"), ("V", "MUL.in2"), ("MUL", "P_B.in"), ("P_B", "U.in2"),
        ("V", "P_C.in"), ("P_C", "V.in1"),
        ("MUL", "NM.in"), ("NM", "P_D.in"), ("P_D", "V.in2"),
    ],
    pots: { "P_A": 0.2, "P_B": 0.5, "P_C": 0.2, "P_D": 0.5 },
    recorder: ["U", "V"],
)"#;
