//! The forensic search's hot loop: one setting of the cruise board with a
//! hypothesis (pot P_QQ × 0.7) evaluated by the exact evaluator's
//! interpolation, against the baseline of compiling that setting and
//! solving its Lyapunov equations directly, measured in the same run; and
//! one hypothesis fitted to every cruise number.
//!
//! Run with `cargo bench --bench forensics`.

use std::hint::black_box;
use std::path::Path;
use std::time::Duration;

use criterion::{Criterion, criterion_group, criterion_main};

use anacomp::analysis::linear::{self, LinearModel};
use anacomp::machine::board;
use anacomp::machine::compiler::{self, Settings};
use anacomp::paper::forensics::exact::Model;
use anacomp::paper::forensics::hypothesis::{self, Element};
use anacomp::paper::{self, Condition, Evaluator};
use anacomp::study::sets_of;

fn bench(c: &mut Criterion) {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("patchboards");
    let b = board::load_board(&dir.join("airplane.ron")).expect("board");
    let s = board::load_sheet(&dir.join("cruise.ron")).expect("sheet");
    let element = Element::Pot("P_QQ".into());
    let model = Model::new(&b, &s, vec![element.clone()]).expect("model");
    let ev = model.at(&[0.7]);
    let k = [0.44, 0.40, 250.0, 0.0];
    let (slipped, _) = hypothesis::apply(&b, &s, &[(element, 0.7)]);
    let mut g = c.benchmark_group("forensics_cruise");
    g.sample_size(20);
    g.warm_up_time(Duration::from_secs(1));
    g.measurement_time(Duration::from_secs(5));
    g.bench_function("point_interpolated", |bch| {
        bch.iter(|| black_box(ev.point(black_box(&k))))
    });
    g.bench_function("point_compiled_baseline", |bch| {
        bch.iter(|| {
            let settings = Settings {
                sheet: Some(&slipped),
                overrides: Vec::new(),
                sets: sets_of(black_box(&k)),
                profile: None,
                seed: None,
            };
            let p = compiler::compile(&b, &settings).expect("compiles");
            let lin = LinearModel::extract(&p).expect("linear");
            black_box(linear::exact_physical(&p, &lin))
        })
    });
    let rows: Vec<_> = paper::of(Condition::Cruise)
        .filter(|n| n.scored())
        .copied()
        .collect();
    g.bench_function("every_cruise_number_once", |bch| {
        bch.iter(|| black_box(anacomp::paper::forensics::values(&rows, &ev)))
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
