//! `anacomp check BOARD`: every meter three ways ([`anacomp::analysis::check`]: RK4,
//! Lyapunov, the frequency domain), the text or the JSON, and the charts.
//! Exit 3 if the run itself failed, 4 if the methods disagree by more than
//! `--tolerance` or the check could not be made.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Result;
use clap::Args;

use anacomp::analysis::check::{self, NotJudged};
use anacomp::analysis::linear::LinearError;
use anacomp::machine::board::LoadedBoard;
use anacomp::machine::diagnostics::{Problem, locate_in};
use anacomp::machine::setup::Compiled;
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
        return Err(refusal(
            &b,
            &p,
            "the board has no meters, so there is nothing to check".into(),
            None,
            "meter a variable (`meters: [(name: …, integrator: …)]`, see docs/patchboard.md), or look at its traces with `anacomp run`",
        )
        .into());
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
    let result = check::check(&p);
    bar.finish_and_clear();
    let result = result.map_err(|e| linear_refusal(&b, &p, &e))?;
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
            let meter = match &why {
                NotJudged::NoRk4(m)
                | NotJudged::NoLyapunov(m)
                | NotJudged::FrequencyNotFinite(m)
                | NotJudged::DifferenceNotFinite(m) => Some(m.as_str()),
                _ => None,
            };
            let problem = refusal(&b, &p, format!("the check failed: {why}"), meter, "");
            eprintln!("error: {problem}");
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

/// A refusal of the check placed as the compiler places a board's
/// problems: at the declaration of the component or meter `name` (a
/// component of that name first, else a meter), or, naming none, at the
/// board's `meters` (else its `components`); file:line:column, and the
/// component or meter.
fn refusal(
    b: &LoadedBoard,
    p: &Compiled,
    message: String,
    name: Option<&str>,
    hint: &str,
) -> Problem {
    let sources = b.sources();
    let main = &b.source;
    let (src, (l, c), what) = match name.filter(|n| !n.is_empty()) {
        Some(n) if p.find(n).is_some() => {
            let (src, at) = locate_in(&sources, "components", n, 0);
            (src, at, n.to_string())
        }
        Some(n) => {
            let (src, at) = locate_in(&sources, "meters", n, 0);
            (src, at, n.to_string())
        }
        None => {
            let key = ["meters:", "components:"]
                .iter()
                .find_map(|k| main.text.find(k))
                .unwrap_or(0);
            (main, main.position(key), "board".to_string())
        }
    };
    let problem = Problem::new(message).at(src, l, c).component(what);
    if hint.is_empty() {
        problem
    } else {
        problem.with_hint(hint)
    }
}

/// Why the board has no exact linear analysis, placed at the element at
/// fault (a file's problem: exit 1).
fn linear_refusal(b: &LoadedBoard, p: &Compiled, e: &LinearError) -> anyhow::Error {
    let linear = "the check compares RK4 with the exact linear analysis, which this board has not; `anacomp run` runs it";
    let (name, hint) = match e {
        LinearError::Nonlinear(_, _, element) if !element.is_empty() => {
            (Some(element.as_str()), linear)
        }
        LinearError::Nonlinear(fed, _, _) => (Some(fed.as_str()), linear),
        LinearError::ConstantInput(x) => (
            Some(x.as_str()),
            "drive the board from an integrator (a gust generator) instead of the reference",
        ),
        LinearError::NotAMeter(m) => (
            Some(m.as_str()),
            "a meter integrates a squarer's (or multiplier's) output through pots only",
        ),
        LinearError::NotAtRest(x, _) => (
            Some(x.as_str()),
            "start the plant at rest (IC 0) and give the gust generator the IC",
        ),
        LinearError::NoGenerator => (
            None,
            "drive the plant from an integrator with only its own feedback, as Fig. 3's gust generator",
        ),
    };
    anyhow::Error::new(refusal(b, p, e.to_string(), name, hint))
}
