//! The optimiser's hot loop on the cruise sheet: one gain's line search
//! (`Study::minimize_gain`, K3 alone over the sheet's range) and one whole
//! optimisation (`Study::optimize`: the seven-step procedure from each gain,
//! then Nelder–Mead). Every evaluation is a board run, so these measure
//! how many runs the searches need and how well they run in parallel.
//!
//! Run with `cargo bench --bench optimize` (`RAYON_NUM_THREADS=1` for one
//! thread).

use std::hint::black_box;
use std::path::Path;
use std::time::Duration;

use criterion::{Criterion, criterion_group, criterion_main};

use anacomp::machine::board;
use anacomp::study::{Ranges, Study};

fn bench(c: &mut Criterion) {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("patchboards");
    let b = board::load_board(&dir.join("airplane.ron")).expect("board");
    let s = board::load_sheet(&dir.join("cruise.ron")).expect("sheet");
    let st = Study::new(&b, Some(&s), None).expect("the cruise sheet's objective");
    let ranges = Ranges::from_sheet(Some(&s)).expect("search ranges");
    let mut g = c.benchmark_group("optimize_cruise");
    g.sample_size(10);
    g.warm_up_time(Duration::from_secs(1));
    g.measurement_time(Duration::from_secs(10));
    g.bench_function("minimize_gain_K3_alone", |bch| {
        bch.iter(|| black_box(st.minimize_gain(&[0.0; 4], 2, ranges.0[2])))
    });
    g.bench_function("study_optimize", |bch| {
        bch.iter(|| black_box(st.optimize(black_box(&ranges))))
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
