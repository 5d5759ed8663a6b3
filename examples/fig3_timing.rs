//! Cost per RK4 step of the compiled Fig. 3 board against the hand-written
//! RK4 of the same equations, measured in one run:
//! `cargo run --release --example fig3_timing`. (The criterion benchmark
//! `cargo bench --bench fig3` measures the same two things more carefully.)

use std::hint::black_box;
use std::time::Instant;

use anacomp::machine::compiler::{self, Settings};
// Only the Fig. 3 reference is used here.
#[allow(dead_code)]
#[path = "../tests/support/reference.rs"]
mod reference;

use anacomp::machine::{board, engine};
use reference::fig3_hand_written_rk4;

fn main() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("patchboards/fig3_etkin.ron");
    let b = board::load_board(&path).expect("board");
    let p = compiler::compile(&b, &Settings::default()).expect("compiles");
    let runs = 300;
    let steps = engine::run(&p).stats.steps as usize;
    let t = Instant::now();
    for _ in 0..runs {
        black_box(engine::run(black_box(&p)));
    }
    let compiled = t.elapsed().as_nanos() as f64 / (runs * steps) as f64;
    let t = Instant::now();
    for _ in 0..runs {
        black_box(fig3_hand_written_rk4(
            black_box(steps),
            black_box(p.defaults.step),
        ));
    }
    let hand = t.elapsed().as_nanos() as f64 / (runs * steps) as f64;
    println!("{runs} runs of {steps} steps");
    println!("compiled board     {compiled:6.1} ns/step");
    println!("hand-written RK4   {hand:6.1} ns/step");
    println!("ratio              {:6.2}", compiled / hand);
}
