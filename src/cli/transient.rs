//! `anacomp transient BOARD --vary NAME=V1,V2,…`: one run per value, each
//! run's status printed, the traces overlaid on one chart
//! ([`anacomp::present::plots::transient_chart`]). Every setting is compiled and
//! checked before anything runs; exit 3 if a run diverged or overloaded.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Result;
use clap::Args;

use anacomp::machine::engine;
use anacomp::present::exact;
use anacomp::present::outcome::transient_phrase;
use anacomp::present::plots;
use anacomp::present::readout::fixed_text;
use anacomp::present::record;
use anacomp::study;
use anacomp::study::outcome::Outcome;

use super::args::MachineSetting;
use super::args::{SettingArgs, TimeAxisArg, parse_macsecs};
use super::common::{
    EXIT_RUN, UsageError, check_out, check_parameter, check_stem, compile, load, out, parse_list,
    split_assignment, unit_of, usage, write_png,
};
use super::names::{self, canonical};

/// Machine time a transient shows unless `--time` says otherwise, macsecs.
const DEFAULT_TIME: f64 = 30.0;

/// The arguments of `anacomp transient`.
#[derive(Args, Debug)]
pub struct TransientArgs {
    /// Patchboard file (RON).
    board: PathBuf,
    #[command(flatten)]
    setting: SettingArgs,
    /// The parameter and its values, e.g. --vary K3=0,3000.
    #[arg(long, value_name = "NAME=V1,V2,…")]
    vary: String,
    /// Directory for the PNG.
    #[arg(long, default_value = "out")]
    out: PathBuf,
    /// File stem for the PNG, a plain file name (default: the board's and
    /// sheet's stems, `transient`, the values and the settings given, e.g.
    /// airplane-cruise-transient-K3=0,3000).
    #[arg(long)]
    name: Option<String>,
    /// Machine time to show, macsecs (positive).
    #[arg(long, default_value_t = DEFAULT_TIME, value_parser = parse_macsecs, allow_negative_numbers = true)]
    time: f64,
    #[command(flatten)]
    time_axis: TimeAxisArg,
}

/// The output stem: `--name`, or the board's, the sheet's and the values
/// varied (of the first setting's program `first`, none if no value).
fn transient_stem(
    args: &TransientArgs,
    name: &str,
    values: &[f64],
    first: Option<&anacomp::machine::setup::Compiled>,
) -> Result<String> {
    let stem = match (&args.name, first) {
        (Some(given), _) => given.clone(),
        (None, Some(p)) => {
            let list: Vec<String> = values.iter().map(|v| exact(*v)).collect();
            let mut tags = vec![format!("{}={}", canonical(p, name), list.join(","))];
            let fixed: Vec<(String, f64)> = args
                .setting
                .set
                .iter()
                .filter(|(n, _)| canonical(p, n) != canonical(p, name))
                .cloned()
                .collect();
            tags.extend(names::tags(p, &fixed));
            if args.time != DEFAULT_TIME {
                tags.push(record::tag("time", args.time));
            }
            tags.extend(names::axis_tag(args.time_axis.time_axis));
            names::stem(
                &args.board,
                args.setting.pots.as_deref(),
                Some("transient"),
                &tags,
            )
        }
        (None, None) => usage!("--vary {name}: give at least one value"),
    };
    Ok(stem)
}

/// Runs every value, prints each status and writes the chart.
pub fn transient(args: &TransientArgs) -> Result<ExitCode> {
    let (name, list) = split_assignment(&args.vary, "--vary", "K3=0,3000")?;
    let values = parse_list(list)?;
    let (b, s) = load(&args.board, args.setting.pots.as_deref())?;
    // Every setting compiled and the time checked before anything runs.
    let mut settings = Vec::new();
    for v in &values {
        let mut sets = args.setting.set.clone();
        sets.retain(|(n, _)| n != name);
        sets.push((name.to_string(), *v));
        let p = compile(&b, s.as_ref(), &[], &sets, MachineSetting::default())?;
        check_parameter(&p, name)?;
        let request = study::transient_request(&p, args.time)
            .map_err(|why| UsageError(format!("--time {}: {why}", exact(args.time))))?;
        args.time_axis.scale(&p.time)?;
        settings.push((*v, p, request));
    }
    let stem = transient_stem(args, name, &values, settings.first().map(|(_, p, _)| p))?;
    check_stem(&stem)?;
    check_out(&args.out)?;
    let mut runs = Vec::new();
    let mut failed = 0;
    for (v, p, request) in &settings {
        let run = engine::run_with(p, request);
        // A transient is planned to run its whole time without settling
        // (`transient_request`): it fails only by diverging or overloading.
        let outcome = Outcome::of(p, &run);
        if !outcome.valid() {
            failed += 1;
        }
        let status = transient_phrase(&outcome, p.reference);
        out!("{name} = {}: {status}", exact(*v));
        runs.push((
            format!("{name} = {} {}", exact(*v), unit_of(p, name)),
            run.trace,
            outcome,
        ));
    }
    let Some((_, p, _)) = settings.last() else {
        usage!("--vary {name}: give at least one value")
    };
    let subtitle = format!(
        "{}; {}",
        p.setup.sheet.clone().unwrap_or_default(),
        fixed_text(&args.setting.set, name)
    );
    write_png(
        &args.out,
        &stem,
        &args
            .time_axis
            .scale(&p.time)?
            .applied(plots::transient_chart(p, &runs, subtitle)),
        false,
    )?;
    if failed > 0 {
        eprintln!(
            "{failed} of {} runs failed (diverged or overloaded): their traces beyond ±{} V are clipped on the chart; \
             check a failed value's stability with `anacomp check`, or rescale an overloaded one with `anacomp scale`",
            settings.len(),
            exact(p.reference)
        );
        return Ok(ExitCode::from(EXIT_RUN));
    }
    Ok(ExitCode::SUCCESS)
}
