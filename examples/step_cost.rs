//! Cost per RK4 step of boards on both steppers:
//! `cargo run --release --example step_cost`. The airplane (cruise sheet,
//! K3 = 250) on the folded and the stage-wise stepper, and a nonlinear
//! oscillator with two multipliers and a limiter in its dynamics (stage-wise
//! only: it has no folded form).

use std::path::Path;
use std::time::Instant;

use anacomp::machine::board;
use anacomp::machine::compiler::{self, Settings};
use anacomp::machine::engine::{self, Method, RunRequest};
use anacomp::machine::program::Program;

/// `x' = sat(v)`, `v' = −x − 0.5·(x²/100)·v/100·… ` on the machine: two
/// multipliers and a limiter in the loop.
const NONLINEAR: &str = r#"Board(
    title: "nonlinear oscillator: multipliers and a limiter in the dynamics",
    machine: (step: 0.01, max_time: 100.0, settle_window: 1000.0),
    components: [
        Integrator(name: "X", inputs: [1], ic: Volts(40.0)),
        Integrator(name: "V", inputs: [1, 1, 1]),
        Limiter(name: "L", inputs: [1], lower: -60.0, upper: 60.0),
        Multiplier(name: "M1"),
        Multiplier(name: "M2"),
        Pot(name: "P_NL"),
        Pot(name: "P_D"),
        Inverter(name: "NX"),
    ],
    wires: [
        ("V", "L.in1"), ("L", "X.in1"),
        ("NX", "V.in1"), ("X", "NX.in"),
        ("X", "M1.in1"), ("X", "M1.in2"), ("M1", "M2.in1"), ("V", "M2.in2"),
        ("M2", "P_NL.in"), ("P_NL", "V.in2"),
        ("V", "P_D.in"), ("P_D", "V.in3"),
    ],
    pots: { "P_NL": 0.5, "P_D": 0.05 },
    recorder: ["X", "V"],
)"#;

/// Median ns per step of `rounds` runs of `p` as `request` asks.
fn ns_per_step(p: &Program, request: &RunRequest, rounds: usize) -> (f64, u64) {
    let mut times = Vec::new();
    let mut steps = 0;
    for _ in 0..rounds {
        let t = Instant::now();
        let run = engine::run_with(p, request);
        times.push(t.elapsed().as_secs_f64());
        steps = run.stats.steps;
    }
    times.sort_by(f64::total_cmp);
    (times[rounds / 2] * 1e9 / steps as f64, steps)
}

fn main() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("patchboards");
    let b = board::load_board(&dir.join("airplane.ron")).expect("board");
    let s = board::load_sheet(&dir.join("cruise.ron")).expect("sheet");
    let settings = Settings {
        sheet: Some(&s),
        overrides: vec![],
        sets: vec![("K3".into(), 250.0)],
        profile: None,
        seed: None,
    };
    let airplane = compiler::compile(&b, &settings).expect("compiles");
    let text = board::parse_board(NONLINEAR, Path::new("nonlinear.ron")).expect("parses");
    let nonlinear = compiler::compile(&text, &Settings::default()).expect("compiles");
    let rows = [
        (
            "airplane, folded, recorded",
            &airplane,
            RunRequest::new(&airplane),
        ),
        (
            "airplane, folded, unrecorded",
            &airplane,
            RunRequest::unrecorded(&airplane),
        ),
        (
            "airplane, stage-wise, unrecorded",
            &airplane,
            RunRequest {
                method: Method::StageWise,
                ..RunRequest::unrecorded(&airplane)
            },
        ),
        (
            "multipliers + limiter in the dynamics, unrecorded",
            &nonlinear,
            RunRequest::unrecorded(&nonlinear),
        ),
    ];
    for (what, p, request) in rows {
        let (ns, steps) = ns_per_step(p, &request, 41);
        println!("{what:<52} {ns:7.1} ns/step  ({steps} steps)");
    }
}
