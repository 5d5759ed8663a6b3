//! `anacomp reproduce` (the default command): re-run McClean (1960)
//! through [`anacomp::paper::report::reproduce`], render its charts in parallel,
//! and write `report.md` with the computation's summary and timing table
//! appended ([`anacomp::paper::report::with_footer`]).

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Result;
use clap::Args;

use anacomp::machine::engine;
use anacomp::output;
use anacomp::present::render;

use super::args::parse_threads;
use super::common::{check_out, default_boards, out};
use super::progress::spinner;

/// The arguments of `anacomp reproduce`.
#[derive(Args, Debug, Clone)]
pub struct ReproduceArgs {
    /// Directory with the shipped boards.
    #[arg(long, default_value = "patchboards")]
    boards: PathBuf,
    /// Directory for report.md and its PNGs.
    #[arg(long, default_value = "out")]
    out: PathBuf,
    /// Worker threads (default: all cores; at most 64, or the number of
    /// cores if more).
    #[arg(long, value_parser = parse_threads, allow_negative_numbers = true)]
    threads: Option<usize>,
}

impl ReproduceArgs {
    /// What `anacomp` with no command does: the shipped boards (from the
    /// working directory, or the source tree), `out/`, every core.
    pub fn default_command() -> Self {
        ReproduceArgs {
            boards: default_boards(),
            out: PathBuf::from("out"),
            threads: None,
        }
    }
}

/// Reproduces the paper and writes the report.
pub fn reproduce(args: &ReproduceArgs) -> Result<ExitCode> {
    check_out(&args.out)?;
    if let Some(n) = args.threads {
        // Only fails if the pool exists already, which it cannot here.
        let _ = rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build_global();
    }
    let start = std::time::Instant::now();
    let runs0 = engine::runs_so_far();
    let bar = spinner("re-running the paper (sweeps, optimisations, checks, studies)");
    let repro = anacomp::paper::report::reproduce(&args.boards).map_err(anyhow::Error::msg)?;
    bar.finish_and_clear();
    let seconds = start.elapsed().as_secs_f64();
    let runs = engine::runs_so_far() - runs0;
    let summary = anacomp::paper::report::summary(runs, seconds, rayon::current_num_threads());
    let rendered: Vec<(String, Vec<u8>)> = {
        use rayon::prelude::*;
        repro
            .charts
            .par_iter()
            .map(|(stem, chart)| render::render_png(chart).map(|png| (stem.clone(), png)))
            .collect::<Result<_, _>>()
            .map_err(anyhow::Error::msg)?
    };
    for (stem, png) in rendered.iter().chain(&repro.images) {
        output::write_atomic(&args.out.join(format!("{stem}.png")), png)?;
    }
    let report = anacomp::paper::report::with_footer(&repro, &summary);
    let path = args.out.join("report.md");
    output::write_atomic(&path, report.as_bytes())?;
    out!("{summary}");
    out!(
        "wrote     {} and {} PNGs beside it",
        path.display(),
        rendered.len() + repro.images.len()
    );
    Ok(ExitCode::SUCCESS)
}
