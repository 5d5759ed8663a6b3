//! `anacomp sweep BOARD --vary NAME=FROM:TO:STEP`: one parameter swept in
//! parallel ([`anacomp::study::Study::sweep`]); the table
//! ([`anacomp::present::readout::sweep_table`]) or the JSON, the CSV
//! ([`anacomp::present::record::sweep_csv`]) and the chart
//! ([`anacomp::present::plots::sweep_chart`]).

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Result, bail};
use clap::Args;

use anacomp::output;
use anacomp::present::readout::{self, fixed_text};
use anacomp::present::record;
use anacomp::present::{json, plots};
use anacomp::study::{self, Objective, Study};

use super::args::SettingArgs;
use super::common::{
    UsageError, check_out, check_parameter, check_stem, compile, default_source, load, out,
    out_raw, split_assignment, unit_of, write_png,
};
use super::progress::progress;

/// The arguments of `anacomp sweep`.
#[derive(Args, Debug)]
pub struct SweepArgs {
    /// Patchboard file (RON).
    board: PathBuf,
    #[command(flatten)]
    setting: SettingArgs,
    /// The parameter and its range, e.g. --vary K1=-0.1:1:0.02.
    #[arg(long, value_name = "NAME=FROM:TO:STEP")]
    vary: String,
    /// Directory for the CSV and PNG.
    #[arg(long, default_value = "out")]
    out: PathBuf,
    /// File stem for the outputs, a plain file name (default: sweep_NAME).
    #[arg(long)]
    name: Option<String>,
    /// Print the sweep as one JSON object (schema in README) instead of the
    /// table; the CSV and PNG are still written, silently.
    #[arg(long)]
    json: bool,
}

/// Sweeps, prints and writes the CSV and the chart.
pub fn sweep(args: &SweepArgs) -> Result<ExitCode> {
    let (name, range) = split_assignment(&args.vary, "--vary", "K1=-0.1:1:0.02")?;
    let values = study::parse_range(range).map_err(|why| UsageError(format!("--vary: {why}")))?;
    let (b, s) = load(&args.board, args.setting.pots.as_deref())?;
    let base = args.setting.set.clone();
    let p = compile(&b, s.as_ref(), &[], &base, None)?;
    check_parameter(&p, name)?;
    let stem = args.name.clone().unwrap_or_else(|| format!("sweep_{name}"));
    check_stem(&stem)?;
    check_out(&args.out)?;
    if p.meters.is_empty() {
        bail!(
            "{}: the board has no meters, so a sweep has nothing to read\n    hint: meter a variable (`meters: [(name: …, integrator: …)]`, see docs/patchboard.md), or look at its traces with `anacomp transient`",
            args.board.display()
        );
    }
    let st = Study {
        board: &b,
        sheet: s.as_ref(),
        objective: Objective::default_for(&p)?,
    };
    let bar = progress(values.len() as u64);
    let evals = st.sweep(name, &values, &base, &|| bar.inc(1));
    bar.finish_and_clear();
    if args.json {
        out!(
            "{}",
            serde_json::to_string(&json::sweep(
                &json::SweepSource {
                    board: &args.board,
                    sheet: args.setting.pots.as_deref(),
                    program: &p,
                    name,
                    unit: &unit_of(&p, name),
                    fixed: &base,
                },
                &values,
                &evals,
                &st.objective,
                default_source(&p)
            ))?
        );
    } else {
        out_raw!("{}", readout::sweep_table(&p, name, &values, &evals));
    }
    let csv_path = args.out.join(format!("{stem}.csv"));
    let csv = record::sweep_csv(&p, name, &values, &evals);
    output::write_atomic(&csv_path, csv.as_bytes())?;
    if !args.json {
        out!("wrote     {}", csv_path.display());
    }
    let subtitle = format!(
        "{}; fixed: {}",
        p.setup.sheet.clone().unwrap_or_default(),
        fixed_text(&base, name)
    );
    let lines = [(
        format!("{name} varied; {}", fixed_text(&base, name)),
        values.as_slice(),
        evals.as_slice(),
    )];
    write_png(
        &args.out,
        &stem,
        &plots::sweep_chart(&p, name, &unit_of(&p, name), &lines, subtitle),
        args.json,
    )?;
    Ok(ExitCode::SUCCESS)
}
