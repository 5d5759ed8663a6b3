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

use anacomp::board;
use anacomp::compiler::{self, Settings};
use anacomp::engine;

/// Machine equations of the Fig. 3 board written out by hand:
/// `F' = −0.1 F`, `V' = −(10·0.12·V − X + F)`, `X' = −V`,
/// `M' = −0.5 · X²/100`, from `F = 50 V`.
fn hand_written(steps: usize, h: f64) -> [f64; 4] {
    #[inline(always)]
    fn f(s: [f64; 4]) -> [f64; 4] {
        let [ef, ev, ex, _] = s;
        [
            -0.1 * ef,
            -(1.2 * ev - ex + ef),
            -ev,
            -0.5 * ex * ex / 100.0,
        ]
    }
    let mut s = [50.0, 0.0, 0.0, 0.0];
    for _ in 0..steps {
        let k1 = f(s);
        let k2 = f(std::array::from_fn(|i| s[i] + 0.5 * h * k1[i]));
        let k3 = f(std::array::from_fn(|i| s[i] + 0.5 * h * k2[i]));
        let k4 = f(std::array::from_fn(|i| s[i] + h * k3[i]));
        s = std::array::from_fn(|i| s[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]));
    }
    s
}

fn bench(c: &mut Criterion) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("patchboards/fig3_etkin.ron");
    let b = board::load_board(&path).expect("board");
    let program = compiler::compile(&b, &Settings::default()).expect("compiles");
    let run = engine::run(&program);
    let steps = run.stats.steps as usize;
    let h = program.options.step;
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
