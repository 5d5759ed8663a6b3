//! Where the time of one airplane evaluation goes: compile, stability
//! check, run. `cargo run --release --example airplane_timing`.

use std::time::Instant;

use anacomp::analysis::linear::LinearModel;
use anacomp::machine::compiler::{self, Settings};
use anacomp::machine::{board, engine};

fn main() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("patchboards");
    let b = board::load_board(&dir.join("airplane.ron")).expect("board");
    let s = board::load_sheet(&dir.join("cruise.ron")).expect("sheet");
    let settings = Settings {
        sheet: Some(&s),
        overrides: vec![],
        sets: vec![("K3".into(), 250.0)],
        profile: None,
        seed: None,
    };
    let n = 200;
    let t = Instant::now();
    let mut p = None;
    for _ in 0..n {
        p = Some(compiler::compile(&b, &settings).expect("compiles"));
    }
    let compile = t.elapsed().as_secs_f64() / n as f64;
    let p = p.expect("compiled");
    let t = Instant::now();
    for _ in 0..n {
        std::hint::black_box(LinearModel::extract(&p).expect("linear").unstable_mode());
    }
    let stability = t.elapsed().as_secs_f64() / n as f64;
    let t = Instant::now();
    let mut steps = 0;
    for _ in 0..n {
        steps = engine::run(&p).stats.steps;
    }
    let run = t.elapsed().as_secs_f64() / n as f64;
    let quiet = engine::RunRequest::unrecorded(&p);
    let t = Instant::now();
    for _ in 0..n {
        std::hint::black_box(engine::run_with(&p, &quiet));
    }
    let unrecorded = t.elapsed().as_secs_f64() / n as f64;
    println!("compile   {:8.1} µs", compile * 1e6);
    println!("stability {:8.1} µs", stability * 1e6);
    println!(
        "run       {:8.1} µs ({steps} steps, {:.1} ns/step)",
        run * 1e6,
        run * 1e9 / steps as f64
    );
    println!(
        "unrecorded{:8.1} µs ({:.1} ns/step)",
        unrecorded * 1e6,
        unrecorded * 1e9 / steps as f64
    );
}
