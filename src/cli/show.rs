//! `anacomp show BOARD`: the board as an operator's setting sheet
//! ([`anacomp::present::sheet`]), with the machine profile and, with `--loaded`,
//! the dial settings that deliver each pot's ratio under load. Its numbers
//! are refused as `run` refuses them (the compiler's one check,
//! [`compiler::check_values`]); the files' other problems (a lone part's
//! unset pots and open jacks) still show; the command line's are refused
//! (exit 2).

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Result;
use clap::Args;

use anacomp::machine::compiler;
use anacomp::machine::diagnostics::Problems;
use anacomp::present::sheet;

use super::args::PanelArgs;
use super::common::{command_line_share, load, out_raw, settings, usage};

/// The arguments of `anacomp show`.
#[derive(Args, Debug)]
pub struct ShowArgs {
    /// Patchboard file (RON).
    board: PathBuf,
    #[command(flatten)]
    panel: PanelArgs,
    /// Also print, for each pot, the dial setting that delivers its ratio
    /// under the load of the inputs it feeds (the machine profile's pot
    /// loading).
    #[arg(long)]
    loaded: bool,
}

/// Prints the setting sheet.
pub fn show(args: &ShowArgs) -> Result<ExitCode> {
    let set = &args.panel.setting;
    let (b, s) = load(&args.board, set.pots.as_deref())?;
    let settings = settings(s.as_ref(), &args.panel.pot, &set.set, args.panel.machine());
    let given = !(args.panel.pot.is_empty() && set.set.is_empty());
    // Every number is refused as `run` refuses it, by the compiler's one
    // check of them: the command line's (exit 2) or the files' (exit 1).
    if let Err(problems) = compiler::check_values(&b, &settings) {
        let alone = super::common::settings(s.as_ref(), &[], &[], args.panel.machine());
        if given && compiler::check_values(&b, &alone).is_ok() {
            usage!("{problems}");
        }
        return Err(anyhow::Error::new(problems));
    }
    // Refuse what `run` would refuse of the command line's settings; the
    // files' other problems (a lone figure's unset pots, its open jacks)
    // still show.
    if let Err(with) = compiler::compile(&b, &settings) {
        let (from_command_line, _) = command_line_share(&b, s.as_ref(), &with, given);
        if !from_command_line.is_empty() {
            usage!("{}", Problems(from_command_line));
        }
    }
    let table = compiler::pot_table(&b.file, &settings)
        .into_iter()
        .map(|(k, (v, o))| (k, (v, o.describe(settings.sheet_path()))))
        .collect();
    let params = compiler::parameter_table(&b.file, &settings);
    let scales = s
        .as_ref()
        .map(|s| s.sheet.scales.clone())
        .unwrap_or_default();
    let time = s.as_ref().and_then(|s| s.sheet.time.as_ref());
    out_raw!(
        "{}",
        sheet::setting_sheet(&b, &table, &params, &scales, time, args.panel.seed)
    );
    let (profile, loads) = compiler::pot_loads(&b, &settings);
    out_raw!("{}", sheet::profile_section(&profile));
    if args.loaded {
        out_raw!("\n{}", sheet::loaded_dials(&profile, &loads, &table));
    }
    Ok(ExitCode::SUCCESS)
}
