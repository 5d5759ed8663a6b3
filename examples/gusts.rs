//! The discrete ramp-gust study (the RAE paper's Fig. 8 on McClean's
//! airplane): prints the table of peak n, q and η per unit gust velocity
//! against ramp length, K = 0 and the paper's best gains, cruise and
//! landing, and writes the chart.
//! `cargo run --release --example gusts -- out/gusts.png`.

use std::path::Path;
use std::time::Instant;

use anacomp::output;
use anacomp::present::render;
use anacomp::study::gusts;

fn main() -> Result<(), String> {
    let png = std::env::args_os()
        .nth(1)
        .ok_or("usage: gusts PNG (the chart's path)")?;
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("patchboards");
    let t = Instant::now();
    let study = gusts::study(&dir, &gusts::rae_lengths()).map_err(|e| e.to_string())?;
    let seconds = t.elapsed().as_secs_f64();
    print!("{}", anacomp::present::gusts::table(&study));
    println!(
        "{} board runs in {seconds:.2} s on {} threads",
        anacomp::machine::engine::runs_so_far(),
        rayon::current_num_threads()
    );
    let bytes =
        render::render_png(&anacomp::present::gusts::chart(&study)).map_err(|e| e.to_string())?;
    output::write_atomic(Path::new(&png), &bytes).map_err(|e| e.to_string())?;
    println!("wrote {}", Path::new(&png).display());
    Ok(())
}
