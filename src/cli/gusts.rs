//! `anacomp gusts`: discrete ramp gusts (the RAE paper's Fig. 8) through
//! [`anacomp::study::gusts::study`]: the table of peaks and `gusts.png`.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Result;
use clap::Args;

use anacomp::present::gusts as view;
use anacomp::study::gusts;

use super::common::{check_out, out_raw, write_png};
use super::progress::spinner;

/// The arguments of `anacomp gusts`.
#[derive(Args, Debug)]
pub struct GustsArgs {
    /// Directory with the shipped boards (airplane_ramp.ron and the sheets).
    #[arg(long, default_value = "patchboards")]
    boards: PathBuf,
    /// Directory for gusts.png.
    #[arg(long, default_value = "out")]
    out: PathBuf,
}

/// Runs the ramp gusts, prints the table and writes the chart.
pub fn gusts(args: &GustsArgs) -> Result<ExitCode> {
    check_out(&args.out)?;
    let bar = spinner("ramp-gust runs");
    let study = gusts::study(&args.boards, &gusts::rae_lengths())?;
    bar.finish_and_clear();
    out_raw!("{}", view::table(&study));
    write_png(&args.out, "gusts", &view::chart(&study), false)?;
    Ok(ExitCode::SUCCESS)
}
