//! One Fig. 3 run to settle on the compiled board, against a hand-written
//! straight-line RK4 of the same machine equations as the baseline.
//!
//! Both take the same number of steps of the same size, so the ratio of
//! their times is the ratio of their cost per RK4 step. The compiled run also
//! watches every amplifier for overload, records the trace and checks the
//! settle rule; the baseline only integrates.
//!
//! Run with `cargo bench --bench fig3`.

use std::hint::black_box;
use std::path::Path;

use criterion::{Criterion, criterion_group, criterion_main};

use anacomp::machine::board;
use anacomp::machine::compiler::{self, Settings};
use anacomp::machine::engine;
// Only the Fig. 3 reference is used here.
#[allow(dead_code)]
#[path = "../tests/support/reference.rs"]
mod reference;

use reference::fig3_hand_written_rk4 as hand_written;

fn bench(c: &mut Criterion) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("patchboards/fig3_etkin.ron");
    let b = board::load_board(&path).expect("board");
    let program = compiler::compile(&b, &Settings::default()).expect("compiles");
    let run = engine::run(&program);
    let steps = run.stats.steps as usize;
    let h = program.defaults.step;
    // The baseline computes the same reading.
    let base = hand_written(steps, h);
    assert!((base[3] - run.meters[0]).abs() < 1e-9 * run.meters[0].abs());
    eprintln!("fig3: {steps} steps of {h} macsec per run");
    let mut g = c.benchmark_group("fig3_run_to_settle");
    g.bench_function("compiled_board", |bch| {
        bch.iter(|| black_box(engine::run(black_box(&program))))
    });
    g.bench_function("hand_written_rk4", |bch| {
        bch.iter(|| black_box(hand_written(black_box(steps), black_box(h))))
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
