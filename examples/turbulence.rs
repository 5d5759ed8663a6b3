//! Etkin's theorem by experiment: long random-turbulence runs of a
//! noise-driven board, in parallel, against the exponential-gust board.
//!
//!     cargo run --release --example turbulence -- BOARD SHEET DURATION RUNS [K=V …]
//!
//! `SHEET` is a pot sheet or `-` for none; `DURATION` is each run's length
//! in macsecs; `K=V` sets a parameter on both boards (`K3=250`). Prints,
//! per meter, the mean square with its 95 % Student-t interval, the exact
//! expectation (discrete Lyapunov of the held samples; white-noise
//! Lyapunov), the exponential-gust board's integral square and its
//! frequency-domain Dryden value; every amplifier's stationary rms; the ns
//! per RK4 step; and how the interval narrows with the number of runs, and
//! what that costs in wall time, at 4 and 16 runs (those fewer than `RUNS`)
//! and at `RUNS`. Writes `out/turbulence_strip.png` and
//! `out/turbulence_convergence.png`.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anacomp::machine::board::{self, LoadedSheet};
use anacomp::machine::compiler::Settings;
use anacomp::present::figure;
use anacomp::present::render;
use anacomp::present::turbulence as plots;
use anacomp::study::turbulence::{self, Request};

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args.len() < 4 {
        eprintln!("usage: turbulence BOARD SHEET|- DURATION RUNS [K=V …]");
        std::process::exit(2);
    }
    let board_path = PathBuf::from(&args[0]);
    let sheet_path = (args[1] != "-").then(|| PathBuf::from(&args[1]));
    let duration: f64 = args[2].parse().expect("DURATION in macsecs");
    let runs: usize = args[3].parse().expect("RUNS");
    let sets: Vec<(String, f64)> = args[4..]
        .iter()
        .map(|a| {
            let (k, v) = a.split_once('=').expect("K=V");
            (k.to_string(), v.parse().expect("a number"))
        })
        .collect();
    let b = board::load_board(&board_path).unwrap_or_else(|e| panic!("{e}"));
    let sheet = sheet_path
        .as_deref()
        .map(|p| board::load_sheet(p).unwrap_or_else(|e| panic!("{e}")));
    let settings = settings_for(sheet.as_ref(), &sets);

    let t0 = Instant::now();
    let t = turbulence::run(&b, &settings, &Request::new(duration, runs, 1))
        .unwrap_or_else(|e| panic!("{e}"));
    let wall = t0.elapsed().as_secs_f64();
    let threads = rayon::current_num_threads();
    println!("board     {}", t.program.setup.title);
    println!(
        "runs      {runs} × {duration} macsecs from seed 1, averaged after {:.1} macsecs ({} {} each)",
        t.warm_up,
        figure(t.averaged_problem_time()),
        t.program.time.problem_unit
    );
    println!(
        "speed     {} steps in {wall:.2} s wall on {threads} threads ({:.1} ns per step of wall time)",
        t.steps,
        wall * 1e9 / t.steps as f64
    );
    // One run on one thread: the cost of a step of this board.
    let mut single = Request::new(duration, 1, 1);
    single.threads = Some(1);
    let t1 = Instant::now();
    let one = turbulence::run(&b, &settings, &single).unwrap_or_else(|e| panic!("{e}"));
    println!(
        "          one run on one thread: {:.1} ns per RK4 step ({} steps, {:.2} s)",
        t1.elapsed().as_secs_f64() * 1e9 / one.steps as f64,
        one.steps,
        t1.elapsed().as_secs_f64()
    );

    let gust = turbulence::paired_gust(&board_path, sheet_path.as_deref()).and_then(|(g, s)| {
        let gb = board::load_board(&g).ok()?;
        let gs = match s {
            Some(s) => Some(board::load_sheet(&s).ok()?),
            None => None,
        };
        turbulence::gust_reference(&gb, &settings_for(gs.as_ref(), &sets)).ok()
    });
    println!();
    match &gust {
        Some(g) => println!("gust      {}", g.title),
        None => println!("gust      no exponential-gust board pairs with this one"),
    }
    println!(
        "meter     mean square ± 95 % (Student t)        held exact    white exact   gust ∫y²dt RK4  gust Lyapunov   Dryden (FD)"
    );
    for (i, m) in t.meters.iter().enumerate() {
        let (lo, hi) = m.ci95.unwrap_or((f64::NAN, f64::NAN));
        let (held, white) = match &t.exact {
            Ok(e) => (e.held[i], e.white[i].unwrap_or(f64::NAN)),
            Err(_) => (f64::NAN, f64::NAN),
        };
        let g = gust
            .as_ref()
            .and_then(|g| g.meters.iter().find(|x| x.name == m.name));
        println!(
            "{:<9} {:>13.6e} [{:>12.6e}, {:>12.6e}] {:>13.6e} {:>13.6e} {:>15.6e} {:>14.6e} {:>13.6e}",
            m.name,
            m.mean,
            lo,
            hi,
            held,
            white,
            g.map_or(f64::NAN, |g| g.rk4),
            g.map_or(f64::NAN, |g| g.lyapunov),
            g.map_or(f64::NAN, |g| g.dryden),
        );
    }
    match &t.exact {
        Ok(e) => {
            println!();
            println!("predicted scatter of one run's mean square (Lyapunov): c/√L");
            for (m, c) in t.meters.iter().zip(&e.scatter) {
                if let Some(c) = c.filter(|&c| c > 0.0) {
                    let l = t.averaged_problem_time();
                    println!(
                        "  {:<8} one run {:.3e} ({:.2} %); mean of {runs}: {:.3e}; runs' own s/√n: {:.3e}",
                        m.name,
                        c / l.sqrt(),
                        100.0 * c / l.sqrt() / m.mean.abs(),
                        c / (l * runs as f64).sqrt(),
                        m.standard_error.unwrap_or(f64::NAN)
                    );
                }
            }
            println!();
            println!("stationary rms of every amplifier (held noise), volts:");
            let mut line = String::new();
            for (c, rms) in &e.amplifier_rms {
                line.push_str(&format!("{}={:.1} ", t.program.components[*c].name, rms));
            }
            println!("  {line}");
        }
        Err(e) => println!("exact     not available: {e}"),
    }

    std::fs::create_dir_all("out").expect("out/");
    for (name, chart) in [
        ("turbulence_strip", plots::strip_chart(&t)),
        ("turbulence_convergence", plots::convergence_chart(&t)),
    ] {
        let path = Path::new("out").join(format!("{name}.png"));
        let png = render::render_png(&chart).expect("renders");
        anacomp::output::write_atomic(&path, &png).expect("writes");
        println!("wrote     {}", path.display());
    }

    println!();
    println!("how the interval narrows (same length, seeds from 1):");
    println!("  runs   wall (s)   then, per meter: half-width of the 95 % interval (relative)");
    let mut rows: Vec<(usize, f64, turbulence::Turbulence)> = Vec::new();
    for n in [4, 16].into_iter().filter(|&n| n < runs) {
        let t0 = Instant::now();
        let r = turbulence::run(&b, &settings, &Request::new(duration, n, 1))
            .unwrap_or_else(|e| panic!("{e}"));
        rows.push((n, t0.elapsed().as_secs_f64(), r));
    }
    rows.push((runs, wall, t));
    for (n, wall, r) in &rows {
        let widths: Vec<String> = r
            .meters
            .iter()
            .filter(|m| m.mean != 0.0)
            .map(|m| {
                let (lo, hi) = m.ci95.unwrap_or((f64::NAN, f64::NAN));
                format!("{} ±{:.2} %", m.name, 50.0 * (hi - lo) / m.mean.abs())
            })
            .collect();
        println!("  {n:>4}   {wall:>8.2}   {}", widths.join("   "));
    }
}

/// The sheet and `K=V` settings.
fn settings_for<'a>(sheet: Option<&'a LoadedSheet>, sets: &[(String, f64)]) -> Settings<'a> {
    Settings {
        sheet,
        overrides: vec![],
        sets: sets.to_vec(),
        profile: None,
        seed: None,
    }
}
