//! `anacomp check BOARD`: every meter three ways ([`anacomp::analysis::check`]: RK4,
//! Lyapunov, the frequency domain), the text or the JSON, and the charts.
//! Exit 3 if the run itself failed, 4 if the methods disagree by more than
//! `--tolerance` or the check could not be made.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Result, bail};
use clap::Args;

use anacomp::analysis::check;
use anacomp::present::check as check_view;
use anacomp::present::json;
use anacomp::present::{Quantity, exact, show};

use super::args::{PanelArgs, parse_tolerance};
use super::common::{
    EXIT_CHECK, EXIT_RUN, check_out, check_stem, compile_panel, load, out, out_raw, write_png,
};
use super::names;
use super::progress::spinner;

/// The arguments of `anacomp check`.
#[derive(Args, Debug)]
pub struct CheckArgs {
    /// Patchboard file (RON).
    board: PathBuf,
    #[command(flatten)]
    panel: PanelArgs,
    /// Largest relative difference allowed between the methods (finite, not
    /// negative).
    #[arg(long, default_value_t = 1e-6, value_parser = parse_tolerance, allow_negative_numbers = true)]
    tolerance: f64,
    /// Directory for the PNGs.
    #[arg(long, default_value = "out")]
    out: PathBuf,
    /// Do not draw the PNGs.
    #[arg(long)]
    no_plot: bool,
    /// Print the check as one JSON object (schema in README) instead of the
    /// text; the PNGs are still written (unless --no-plot), silently.
    #[arg(long)]
    json: bool,
}

/// Checks, prints, draws, and exits by the worst difference.
pub fn check(args: &CheckArgs) -> Result<ExitCode> {
    let set = &args.panel.setting;
    let (b, s) = load(&args.board, set.pots.as_deref())?;
    let p = compile_panel(&b, s.as_ref(), &args.panel)?;
    let file = args.board.display();
    if p.meters.is_empty() {
        bail!(
            "{file}: the board has no meters, so there is nothing to check\n    hint: meter a variable (`meters: [(name: …, integrator: …)]`, see docs/patchboard.md), or look at its traces with `anacomp run`"
        );
    }
    // The charts are `STEM_bode.png`, … (see [`check::charts`]).
    let stem = names::stem(
        &args.board,
        set.pots.as_deref(),
        Some("check"),
        &names::panel_tags(&p, &args.panel),
    );
    if !args.no_plot {
        check_stem(&stem)?;
        check_out(&args.out)?;
    }
    let bar = spinner("checking every meter three ways");
    let result = check::check(&p).map_err(anyhow::Error::new);
    bar.finish_and_clear();
    let result = result?;
    if args.json {
        out!(
            "{}",
            serde_json::to_string(&json::check(
                &args.board,
                set.pots.as_deref(),
                &p,
                &result,
                args.tolerance
            ))?
        );
    } else {
        out_raw!("{}", check_view::text(&p, &result, args.tolerance));
    }
    if !args.no_plot {
        for (suffix, chart) in check_view::charts(&p, &result) {
            write_png(&args.out, &format!("{stem}_{suffix}"), &chart, args.json)?;
        }
    }
    match result.worst_difference() {
        Err(why) if !result.run_valid => {
            eprintln!(
                "error: {file}: {why}\n    hint: `anacomp run` on the same board says what stopped the run"
            );
            Ok(ExitCode::from(EXIT_RUN))
        }
        Err(why) => {
            eprintln!("error: {file}: the check failed: {why}");
            Ok(ExitCode::from(EXIT_CHECK))
        }
        Ok(worst) if worst > args.tolerance => {
            eprintln!(
                "error: {file}: the methods disagree by {}, more than the tolerance {}\n    hint: a smaller --step or a longer run brings RK4 closer; a large difference means the board is not what its equations say",
                show(worst, Quantity::Coarse),
                exact(args.tolerance)
            );
            Ok(ExitCode::from(EXIT_CHECK))
        }
        Ok(_) => Ok(ExitCode::SUCCESS),
    }
}
