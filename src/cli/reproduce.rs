//! `anacomp reproduce` (the default command): re-run McClean (1960)
//! through [`anacomp::paper::report::reproduce`], render its charts in parallel,
//! and write `report.md` with the computation's summary and timing table
//! appended ([`anacomp::paper::report::with_footer`]). The set (report,
//! charts, `report.manifest`) is staged and put in place together
//! ([`anacomp::output::Staged`]); an interrupt leaves the previous set.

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

/// The set `reproduce` writes (its manifest is `report.manifest`).
pub const SET: &str = "report";

/// Reproduces the paper and writes the report: the charts and report.md
/// into a staging directory in `--out`, then put in place together with
/// their manifest ([`output::Staged`]). SIGINT or SIGTERM before that
/// removes the staging directory and leaves the previous set as it was.
pub fn reproduce(args: &ReproduceArgs) -> Result<ExitCode> {
    check_out(&args.out)?;
    if let Some(n) = args.threads {
        // Only fails if the pool exists already, which it cannot here.
        let _ = rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build_global();
    }
    if args.out.join("report.md").exists()
        && let Err(why) = output::verify_set(&args.out, SET)
    {
        eprintln!("note: {why}; it is replaced now");
    }
    let staged = Guarded::start()?;
    staged.stage(output::Staged::new(&args.out, SET)?);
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
        staged.write(&format!("{stem}.png"), png)?;
    }
    let report = anacomp::paper::report::with_footer(&repro, &summary);
    staged.write("report.md", report.as_bytes())?;
    staged.commit()?;
    let path = args.out.join("report.md");
    out!("{summary}");
    out!(
        "wrote     {} and {} PNGs beside it",
        path.display(),
        rendered.len() + repro.images.len()
    );
    Ok(ExitCode::SUCCESS)
}

/// A staged set shared with the signal thread: each write and the commit
/// hold the lock, so a signal is handled between them, never inside one.
/// On SIGINT or SIGTERM the thread removes the staging directory (if the
/// set is not yet in place) and ends the process with 128 + the signal.
struct Guarded(std::sync::Arc<std::sync::Mutex<Option<output::Staged>>>);

impl Guarded {
    /// Takes SIGINT and SIGTERM over (before anything is staged).
    fn start() -> Result<Self> {
        use signal_hook::consts::{SIGINT, SIGTERM};
        let shared = std::sync::Arc::new(std::sync::Mutex::new(None));
        let mut signals = signal_hook::iterator::Signals::new([SIGINT, SIGTERM])?;
        let held = shared.clone();
        std::thread::spawn(move || {
            if let Some(signal) = signals.forever().next() {
                let mut set = held
                    .lock()
                    .unwrap_or_else(std::sync::PoisonError::into_inner);
                // Dropping the staged set removes its directory.
                if set.take().is_some() {
                    eprintln!(
                        "\ninterrupted: nothing was put in place; the previous set in the output directory is as it was"
                    );
                }
                std::process::exit(128 + signal);
            }
        });
        Ok(Self(shared))
    }

    /// The set to remove on a signal.
    fn stage(&self, staged: output::Staged) {
        *self
            .0
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner) = Some(staged);
    }

    /// Writes one file of the set into the staging directory.
    fn write(&self, file: &str, bytes: &[u8]) -> Result<()> {
        let mut set = self
            .0
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        match set.as_mut() {
            Some(s) => Ok(s.write(file, bytes)?),
            None => anyhow::bail!("the staged set is gone"),
        }
    }

    /// Puts the set in place.
    fn commit(&self) -> Result<()> {
        let mut set = self
            .0
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        match set.take() {
            Some(s) => {
                s.commit()?;
                Ok(())
            }
            None => anyhow::bail!("the staged set is gone"),
        }
    }
}

impl Drop for Guarded {
    /// A set not put in place (an error on the way) is removed.
    fn drop(&mut self) {
        let mut set = self
            .0
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        drop(set.take());
    }
}
