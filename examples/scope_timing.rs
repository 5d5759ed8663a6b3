//! Runs per second in the scope's loop on the airplane board (cruise
//! sheet): `Scope::step` alone (one run from IC until the meters settle,
//! the recorder capped as the scope caps it), then with `Scope::view` (the
//! strings and points of a frame, drawing excluded).
//! `cargo run --release --example scope_timing [RUNS]`.
//! The binary's own drawing is timed by `anacomp scope … --headless 100x30
//! --script` with `wait N` (see docs/console.md).

use std::time::Instant;

use anacomp::console::scope::Scope;
use anacomp::console::session::Session;

fn main() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("patchboards");
    let out = std::env::temp_dir();
    let runs: u32 = std::env::args()
        .nth(1)
        .and_then(|a| a.parse().ok())
        .unwrap_or(500);
    let session = Session::open(
        &dir.join("airplane.ron"),
        Some(&dir.join("cruise.ron")),
        &out,
    )
    .expect("the airplane board opens")
    .with_setting(&[("K3".into(), 250.0)], &[])
    .expect("K3 = 250 compiles");
    let mut scope = Scope::new(session, None);
    scope.step();
    let t = Instant::now();
    for _ in 0..runs {
        scope.step();
    }
    let alone = t.elapsed().as_secs_f64();
    let t = Instant::now();
    let mut points = 0;
    for _ in 0..runs {
        scope.step();
        let view = scope.view();
        points += view
            .traces
            .series
            .iter()
            .map(|s| s.points.len())
            .sum::<usize>();
    }
    let with_view = t.elapsed().as_secs_f64();
    let shot = scope.latest().expect("a run");
    println!(
        "airplane/cruise, K3 = 250: {} steps a run to τ = {} macsecs, {} points a frame",
        shot.run.stats.steps,
        shot.run.time,
        points / runs as usize
    );
    println!(
        "step alone:        {:8.1} runs/s ({:.3} ms a run)",
        f64::from(runs) / alone,
        1e3 * alone / f64::from(runs)
    );
    println!(
        "step + view:       {:8.1} runs/s ({:.3} ms a run)",
        f64::from(runs) / with_view,
        1e3 * with_view / f64::from(runs)
    );
}
