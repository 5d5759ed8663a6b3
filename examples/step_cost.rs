//! Cost per RK4 step of boards on both steppers, beside hand-written RK4 of
//! the same machine equations: `cargo run --release --example step_cost`.
//!
//! One line per case with its median ns per step over the rounds (for
//! lanes, per board-step), in CPU time of the process, then the ratios
//! the speed issue asks about. The rounds interleave the cases, so a load
//! that comes and goes on a shared machine falls on every case alike; each ratio is of medians measured in
//! this one run. The stepper a case ran on is shown in brackets. Cases: the
//! airplane (cruise sheet, K3 = 250) on the folded and the stage-wise
//! stepper, the airplane in random turbulence (a noise generator instead
//! of the gust generator), Van der Pol (`patchboards/examples`) and a
//! machine-scaled Lorenz board on the stage-wise stepper with
//! hand-written RK4 of their machine equations, and an oscillator with two
//! multipliers and a limiter in its dynamics.

use std::path::Path;

use anacomp::machine::board;
use anacomp::machine::compiler::{self, Settings};
use anacomp::machine::engine::{self, Folded, Method, RunRequest};
use anacomp::machine::program::Program;

// The Fig. 3 reference is the other examples'.
#[allow(dead_code)]
#[path = "../tests/support/reference.rs"]
mod reference;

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

/// One case: what it is and how to time one repetition of it, which
/// returns the steps (board-steps) it took.
struct Case<'a> {
    what: String,
    once: Box<dyn FnMut() -> u64 + 'a>,
    times: Vec<f64>,
    steps: u64,
}

impl<'a> Case<'a> {
    fn new(what: impl Into<String>, once: impl FnMut() -> u64 + 'a) -> Self {
        Self {
            what: what.into(),
            once: Box::new(once),
            times: Vec::new(),
            steps: 0,
        }
    }

    /// A board run as `request` asks, labelled with the stepper it takes.
    fn board(what: &str, p: &'a Program, request: RunRequest) -> Self {
        let folded =
            request.method == Method::Auto && Folded::new(p, request.options.step).is_some();
        let label = format!("{what} [{}]", if folded { "folded" } else { "stage-wise" });
        Self::new(label, move || engine::run_with(p, &request).stats.steps)
    }

    /// `lanes` runs of `p` as `request` asks, stepped together
    /// ([`engine::run_lanes`]); its steps are board-steps.
    fn lanes(what: &str, p: &'a [Program], request: RunRequest) -> Self {
        let label = format!("{what} [folded, {} lanes]", p.len());
        Self::new(label, move || {
            let batch: Vec<_> = p.iter().map(|p| (p, &request)).collect();
            let runs = engine::run_lanes(&batch);
            runs.iter().map(|r| r.stats.steps).sum()
        })
    }

    fn time(&mut self) {
        let t = cpu_seconds();
        self.steps = (self.once)();
        self.times.push(cpu_seconds() - t);
    }

    /// Median ns per step.
    fn ns(&self) -> f64 {
        let mut t = self.times.clone();
        t.sort_by(f64::total_cmp);
        t[t.len() / 2] * 1e9 / self.steps as f64
    }
}

/// The CPU time this process has used, seconds: on a shared machine a
/// case that outlasts the scheduler's slice is not charged for the time
/// other processes hold the CPU (wall-clock time would charge the long
/// cases more than the short ones).
fn cpu_seconds() -> f64 {
    let mut t = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `t` is a valid timespec for clock_gettime to fill.
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_PROCESS_CPUTIME_ID, &mut t) };
    assert_eq!(rc, 0, "clock_gettime");
    t.tv_sec as f64 + t.tv_nsec as f64 * 1e-9
}

/// Lanes in the lanes cases.
const LANES: usize = 8;

/// The airplane (cruise, K3 = 250) or its random-turbulence twin.
fn airplane(board_file: &str, sheet_file: &str) -> Program {
    airplane_seeded(board_file, sheet_file, 1)
}

/// [`airplane`] with its noise generators seeded from `seed`.
fn airplane_seeded(board_file: &str, sheet_file: &str, seed: u64) -> Program {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("patchboards");
    let b = board::load_board(&dir.join(board_file)).expect("board");
    let s = board::load_sheet(&dir.join(sheet_file)).expect("sheet");
    let settings = Settings {
        sheet: Some(&s),
        overrides: vec![],
        sets: vec![("K3".into(), 250.0)],
        profile: None,
        seed: Some(seed),
    };
    compiler::compile(&b, &settings).expect("compiles").program
}

/// A board from its text.
fn text_board(text: &str, name: &str) -> Program {
    let b = board::parse_board(text, Path::new(name)).expect("parses");
    compiler::compile(&b, &Settings::default())
        .expect("compiles")
        .program
}

fn stage_wise(p: &Program) -> RunRequest {
    RunRequest {
        method: Method::StageWise,
        ..RunRequest::unrecorded(p)
    }
}

fn main() {
    let rounds: usize = std::env::args()
        .nth(1)
        .map_or(15, |a| a.parse().expect("ROUNDS"));
    let gust = airplane("airplane.ron", "cruise.ron");
    let mut noisy = airplane("airplane_turbulence.ron", "cruise_turbulence.ron");
    noisy.defaults.max_time = 1000.0;
    let gusts = vec![gust.clone(); LANES];
    let seeds: Vec<Program> = (0..LANES as u64)
        .map(|k| airplane_seeded("airplane_turbulence.ron", "cruise_turbulence.ron", 1 + k))
        .map(|mut p| {
            p.defaults.max_time = 1000.0;
            p
        })
        .collect();
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("patchboards/examples");
    let vdp_text = std::fs::read_to_string(dir.join("van_der_pol.ron")).expect("reads");
    let vdp = text_board(&vdp_text, "van_der_pol.ron");
    let lorenz = text_board(reference::LORENZ_BOARD, "lorenz.ron");
    let nonlinear = text_board(NONLINEAR, "nonlinear.ron");
    let (vdp_steps, vdp_h) = (30_000, vdp.defaults.step);
    let (lorenz_steps, lorenz_h) = (1_000_000, lorenz.defaults.step);
    let mut cases = vec![
        Case::board("airplane, folded, recorded", &gust, RunRequest::new(&gust)),
        Case::board(
            "airplane, folded, unrecorded",
            &gust,
            RunRequest::unrecorded(&gust),
        ),
        Case::lanes(
            "airplane, folded, N lanes",
            &gusts,
            RunRequest::unrecorded(&gust),
        ),
        Case::board("airplane, stage-wise", &gust, stage_wise(&gust)),
        Case::board(
            "airplane with noise, folded",
            &noisy,
            RunRequest::unrecorded(&noisy),
        ),
        Case::lanes(
            "airplane with noise, folded, N lanes (seeds)",
            &seeds,
            RunRequest::unrecorded(&noisy),
        ),
        Case::board(
            "airplane with noise, stage-wise",
            &noisy,
            stage_wise(&noisy),
        ),
        Case::board("Van der Pol, stage-wise", &vdp, stage_wise(&vdp)),
        Case::new("Van der Pol, hand-written RK4", move || {
            std::hint::black_box(reference::van_der_pol_hand_written_rk4(vdp_steps, vdp_h));
            vdp_steps as u64
        }),
        Case::board("Lorenz, stage-wise", &lorenz, stage_wise(&lorenz)),
        Case::new("Lorenz, hand-written RK4", move || {
            std::hint::black_box(reference::lorenz_hand_written_rk4(lorenz_steps, lorenz_h));
            lorenz_steps as u64
        }),
        Case::board(
            "multipliers + limiter in the dynamics",
            &nonlinear,
            RunRequest::unrecorded(&nonlinear),
        ),
    ];
    for _ in 0..rounds {
        for c in &mut cases {
            c.time();
        }
    }
    for c in &cases {
        println!("{:<52} {:8.1} ns/step  ({} steps)", c.what, c.ns(), c.steps);
    }
    let ns = |prefix: &str| {
        cases
            .iter()
            .find(|c| c.what.starts_with(prefix))
            .map(Case::ns)
            .expect("a case")
    };
    let folded = ns("airplane, folded, unrecorded");
    println!("ratios (medians of {rounds} interleaved rounds, this run):");
    for (what, a, b) in [
        (
            "airplane stage-wise / folded",
            ns("airplane, stage-wise"),
            folded,
        ),
        (
            "airplane lanes per board-step / one folded run",
            ns("airplane, folded, N"),
            folded,
        ),
        (
            "airplane with noise, lanes / one folded run",
            ns("airplane with noise, folded, N"),
            ns("airplane with noise, folded ["),
        ),
        (
            "airplane with noise (auto) / gust, folded",
            ns("airplane with noise, folded"),
            folded,
        ),
        (
            "Van der Pol board / hand-written",
            ns("Van der Pol, stage"),
            ns("Van der Pol, hand"),
        ),
        (
            "Lorenz board / hand-written",
            ns("Lorenz, stage"),
            ns("Lorenz, hand"),
        ),
    ] {
        println!("  {what:<50} {:6.2}", a / b);
    }
}
