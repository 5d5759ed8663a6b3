//! `anacomp turbulence BOARD`: many long random-turbulence runs of a
//! noise-driven board ([`anacomp::study::turbulence::run`]), the table of mean
//! squares with their intervals beside the exact and the paired
//! exponential-gust values ([`anacomp::present::turbulence::text`]), and the strip
//! and convergence charts.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Result;
use clap::Args;

use anacomp::machine::board;
use anacomp::present::turbulence as view;
use anacomp::study::turbulence::{self, TurbulenceError};

use super::args::{SettingArgs, parse_macsecs, parse_runs};
use super::common::{UsageError, check_out, check_stem, load, out_raw, settings, write_png};
use super::progress::spinner;

/// The arguments of `anacomp turbulence`.
#[derive(Args, Debug)]
pub struct TurbulenceArgs {
    /// A noise-driven board, e.g. patchboards/fig3_turbulence.ron or
    /// patchboards/airplane_turbulence.ron.
    board: PathBuf,
    #[command(flatten)]
    setting: SettingArgs,
    /// Length of each run, macsecs.
    #[arg(long, default_value_t = 5000.0, value_parser = parse_macsecs, allow_negative_numbers = true)]
    duration: f64,
    /// Number of independent runs (seeds SEED, SEED+1, …).
    #[arg(long, default_value_t = 16, value_parser = parse_runs)]
    runs: usize,
    /// The first seed.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Directory for the strip chart and the convergence chart.
    #[arg(long, default_value = "out")]
    out: PathBuf,
    /// Stem of the PNG names (`STEM_strip.png`, `STEM_convergence.png`;
    /// default: the board's file stem).
    #[arg(long)]
    name: Option<String>,
}

/// Runs the study, prints the table and writes the charts.
pub fn turbulence(args: &TurbulenceArgs) -> Result<ExitCode> {
    check_out(&args.out)?;
    let stem = args.name.clone().unwrap_or_else(|| {
        args.board
            .file_stem()
            .map_or("turbulence".into(), |s| s.to_string_lossy().into_owned())
    });
    check_stem(&stem)?;
    let set = &args.setting;
    let (b, s) = load(&args.board, set.pots.as_deref())?;
    let with = settings(s.as_ref(), &[], &set.set, None);
    let request = turbulence::Request::new(args.duration, args.runs, args.seed);
    let bar = spinner("random-turbulence runs");
    let t = turbulence::run(&b, &with, &request).map_err(|e| {
        let e = anyhow::Error::new(e);
        match e.downcast_ref::<TurbulenceError>() {
            Some(TurbulenceError::Request(_) | TurbulenceError::Options(_)) => {
                anyhow::Error::new(UsageError(format!("{e:#}")))
            }
            _ => e,
        }
    })?;
    bar.finish_and_clear();
    let gust = turbulence::paired_gust(&args.board, set.pots.as_deref()).and_then(|(g, gs)| {
        let gb = board::load_board(&g).ok()?;
        let gs = match gs {
            Some(p) => Some(board::load_sheet(&p).ok()?),
            None => None,
        };
        turbulence::gust_reference(&gb, &settings(gs.as_ref(), &[], &set.set, None)).ok()
    });
    out_raw!("{}", view::text(&t, gust.as_ref()));
    for (suffix, chart) in [
        ("strip", view::strip_chart(&t)),
        ("convergence", view::convergence_chart(&t)),
    ] {
        write_png(&args.out, &format!("{stem}_{suffix}"), &chart, false)?;
    }
    Ok(ExitCode::SUCCESS)
}
