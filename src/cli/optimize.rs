//! `anacomp optimize BOARD --pots SHEET`: minimise the objective over
//! K1–K4 in the sheet's `search` ranges ([`anacomp::study::optimize`]: the
//! paper's seven-step procedure, then Nelder–Mead) and print the objective,
//! the ranges, the procedure and the result (or the JSON). Exit 3 if no
//! setting in the ranges settled without overload.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Result;
use clap::Args;

use anacomp::present::json;
use anacomp::present::optimize as view;
use anacomp::study::{Objective, Ranges, Study};

use super::args::MachineSetting;
use super::common::{EXIT_RUN, UsageError, compile, default_source, load, out, out_raw};
use super::progress::spinner;

/// The arguments of `anacomp optimize`.
#[derive(Args, Debug)]
pub struct OptimizeArgs {
    /// Patchboard file (RON).
    board: PathBuf,
    /// Pot sheet file with the dial settings and the `search` ranges of
    /// K1–K4.
    #[arg(long, value_name = "SHEET")]
    pots: PathBuf,
    /// What to minimise: a criterion of the sheet (R, R') or a meter of the
    /// board (n2, q2, eta2), regardless of case, or a measure of a channel
    /// ("peak(x)", or one the board or sheet declares, by name; also
    /// --measure) (default: the sheet's `objective`, else its first
    /// criterion, else the first meter, else the first declared measure).
    #[arg(long, visible_alias = "measure", value_name = "NAME")]
    objective: Option<String>,
    /// Print the optimisation as one JSON object (schema in README) instead
    /// of the text.
    #[arg(long)]
    json: bool,
}

/// Optimises and prints.
pub fn optimize(args: &OptimizeArgs) -> Result<ExitCode> {
    let (b, s) = load(&args.board, Some(&args.pots))?;
    let p = compile(&b, s.as_ref(), &[], &[], MachineSetting::default())?;
    let ranges = Ranges::from_sheet(s.as_ref())?;
    let (objective, from) = match &args.objective {
        Some(name) => (
            Objective::resolve_in(&p, (&b, s.as_ref()), name)
                .map_err(|why| UsageError(format!("--objective {name}: {why}")))?,
            "--objective",
        ),
        None => (
            Objective::default_in(&p, (&b, s.as_ref()))
                .map_err(|why| anyhow::anyhow!("{}: {why}", args.pots.display()))?,
            default_source(&p),
        ),
    };
    let st = Study {
        board: &b,
        sheet: s.as_ref(),
        objective,
        seed: None,
    };
    let bar = spinner(&format!(
        "minimising {}: the paper's procedure from each gain, then Nelder–Mead",
        st.objective.name()
    ));
    let opt = st.optimize(&ranges);
    bar.finish_and_clear();
    if args.json {
        out!(
            "{}",
            serde_json::to_string(&json::optimize(&args.board, &args.pots, &p, &opt, from))?
        );
    } else {
        let names = p.setup.objective_names(&p.meters);
        out!("objective: {}", opt.objective.definition());
        out!(
            "  chosen by {from}; --objective NAME for another of: {}",
            names.join(", ")
        );
        out!("search ranges: {}\n", view::ranges_text(&ranges));
        out_raw!("{}", view::procedure_text(&opt));
        out!();
        out_raw!("{}", view::result_text(&opt));
    }
    if opt.procedure_best.is_none() {
        eprintln!(
            "error: {}: no setting in the search ranges settled without overload\n    hint: widen or move the sheet's `search` ranges, or check that the board is stable at K = 0",
            args.pots.display()
        );
        return Ok(ExitCode::from(EXIT_RUN));
    }
    Ok(ExitCode::SUCCESS)
}
