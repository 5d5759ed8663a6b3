//! Times one Fig. 3 run to settle, with and without the recorder, for
//! profiling (`valgrind --tool=callgrind`) and quick checks.
fn main() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("patchboards/fig3_etkin.ron");
    let b = anacomp::board::load_board(&path).unwrap();
    let p = anacomp::compiler::compile(&b, &Default::default()).unwrap();
    for interval in [p.options.record_interval, 1e6] {
        let mut o = p.options.clone();
        o.record_interval = interval;
        let t = std::time::Instant::now();
        let mut steps = 0;
        for _ in 0..300 {
            steps += anacomp::engine::run_with(&p, &o, anacomp::engine::Method::Auto)
                .stats
                .steps;
        }
        println!(
            "record every {interval}: {:.1} ns/step",
            t.elapsed().as_nanos() as f64 / steps as f64
        );
    }
}
