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

use super::args::MachineSetting;
use super::args::{SettingArgs, parse_macsecs, parse_runs};
use anacomp::machine::setup::Compiled;
use anacomp::present::record;

use super::common::{
    UsageError, check_out, check_stem, compile, load, out_raw, settings, write_png,
};
use super::names;
use super::progress::spinner;

/// The length of each run unless `--duration` says otherwise, macsecs.
const DEFAULT_DURATION: f64 = 5000.0;
/// The number of runs unless `--runs` says otherwise.
const DEFAULT_RUNS: usize = 16;
/// The first seed unless `--seed` says otherwise.
const DEFAULT_SEED: u64 = 1;

/// The arguments of `anacomp turbulence`.
#[derive(Args, Debug)]
pub struct TurbulenceArgs {
    /// A noise-driven board, e.g. patchboards/fig3_turbulence.ron or
    /// patchboards/airplane_turbulence.ron.
    board: PathBuf,
    #[command(flatten)]
    setting: SettingArgs,
    /// Length of each run, macsecs.
    #[arg(long, default_value_t = DEFAULT_DURATION, value_parser = parse_macsecs, allow_negative_numbers = true)]
    duration: f64,
    /// Number of independent runs (seeds SEED, SEED+1, …).
    #[arg(long, default_value_t = DEFAULT_RUNS, value_parser = parse_runs)]
    runs: usize,
    /// The first seed.
    #[arg(long, default_value_t = DEFAULT_SEED)]
    seed: u64,
    /// Most RK4 steps the study may take in all, runs × steps per run
    /// (default 1e10; checked before any run starts, with an estimate of
    /// the time at the rate measured on the board).
    #[arg(long, value_name = "STEPS", value_parser = parse_work, allow_negative_numbers = true)]
    max_work: Option<u64>,
    /// Directory for the strip chart and the convergence chart.
    #[arg(long, default_value = "out")]
    out: PathBuf,
    /// Stem of the PNG names (`STEM_strip.png`, `STEM_convergence.png`;
    /// default: the board's and sheet's stems, `turbulence` and the
    /// settings given, e.g. fig3_turbulence-turbulence-runs=4).
    #[arg(long)]
    name: Option<String>,
}

/// A work limit in steps: a whole number from 1 to 10¹⁸ (`1e11` is read
/// as written).
fn parse_work(s: &str) -> Result<u64, String> {
    let v = super::args::parse_finite(s)?;
    if (1.0..=1e18).contains(&v) && v.fract() == 0.0 {
        Ok(v as u64)
    } else {
        Err(format!(
            "{} is not a number of steps from 1 to 1e18",
            anacomp::machine::number::number(v)
        ))
    }
}

/// `BOARD[-SHEET]-turbulence[-K3=250…][-duration=…][-runs=…][-seed=…]`:
/// the settings given, and the study's lengths other than the defaults.
fn default_stem(args: &TurbulenceArgs, p: &Compiled) -> String {
    let mut tags = names::tags(p, &args.setting.set);
    if args.duration != DEFAULT_DURATION {
        tags.push(record::tag("duration", args.duration));
    }
    if args.runs != DEFAULT_RUNS {
        tags.push(format!("runs={}", args.runs));
    }
    if args.seed != DEFAULT_SEED {
        tags.push(format!("seed={}", args.seed));
    }
    names::stem(
        &args.board,
        args.setting.pots.as_deref(),
        Some("turbulence"),
        &tags,
    )
}

/// Runs the study, prints the table and writes the charts.
pub fn turbulence(args: &TurbulenceArgs) -> Result<ExitCode> {
    check_out(&args.out)?;
    let set = &args.setting;
    let (b, s) = load(&args.board, set.pots.as_deref())?;
    let stem = match &args.name {
        Some(given) => given.clone(),
        None => default_stem(
            args,
            &compile(&b, s.as_ref(), &[], &set.set, MachineSetting::default())?,
        ),
    };
    check_stem(&stem)?;
    let with = settings(s.as_ref(), &[], &set.set, MachineSetting::default());
    let mut request = turbulence::Request::new(args.duration, args.runs, args.seed);
    if let Some(work) = args.max_work {
        request.max_work = work;
    }
    let bar = spinner("random-turbulence runs");
    let t = turbulence::run(&b, &with, &request).map_err(|e| {
        let e = anyhow::Error::new(e);
        match e.downcast_ref::<TurbulenceError>() {
            Some(
                TurbulenceError::Request(_)
                | TurbulenceError::Options(_)
                | TurbulenceError::Work(_),
            ) => anyhow::Error::new(UsageError(format!("{e:#}"))),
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
        turbulence::gust_reference(
            &gb,
            &settings(gs.as_ref(), &[], &set.set, MachineSetting::default()),
        )
        .ok()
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
