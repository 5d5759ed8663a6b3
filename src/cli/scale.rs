//! `anacomp scale BOARD --pots SHEET [--set K=V]… [--out DIR] [--name
//! STEM] [--force]`: rescale a pot sheet as an operator did after an overload
//! ([`anacomp::study::scale`]), print the peaks before and after, the groups'
//! factors and every change, and write the new sheet (atomically, never
//! over an existing file without `--force`). Exit codes as README: 1 for a
//! bad file or a board that cannot be rescaled as patched, 2 for a bad
//! command line (a refused `--set`, an existing file without `--force`),
//! 3 when the setting diverges or the rescaled run does not settle.

use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Result;
use clap::Args;

use anacomp::machine::board;
use anacomp::output;
use anacomp::present::outcome::phrase;
use anacomp::present::{Quantity, record, show};
use anacomp::study::scale::{self, Rescaled, ScaleError};

/// The arguments of `anacomp scale`.
#[derive(Args, Debug)]
pub struct ScaleArgs {
    /// Patchboard file (RON).
    board: PathBuf,
    /// The pot sheet to rescale.
    #[arg(long, value_name = "SHEET")]
    pots: PathBuf,
    /// Rescale at this parameter value, e.g. --set K4=99855 (repeatable);
    /// the value is written into the new sheet.
    #[arg(long = "set", value_name = "NAME=VALUE", value_parser = super::args::parse_assignment)]
    set: Vec<(String, f64)>,
    /// Directory for the new sheet.
    #[arg(long, default_value = "out")]
    out: PathBuf,
    /// File stem of the new sheet, a plain file name (default: the board's
    /// and sheet's stems and the setting, e.g.
    /// airplane-cruise-K4=99855-scaled).
    #[arg(long)]
    name: Option<String>,
    /// Replace the new sheet's file if it exists.
    #[arg(long)]
    force: bool,
}

/// Rescales, prints the tables and writes the sheet.
pub fn scale(args: &ScaleArgs) -> Result<ExitCode> {
    let b = board::load_board(&args.board)?;
    let s = board::load_sheet(&args.pots)?;
    // The setting compiles (a refused --set exits 2, a bad file 1) before
    // anything runs.
    let p = super::common::compile(
        &b,
        Some(&s),
        &[],
        &args.set,
        super::args::MachineSetting::default(),
    )?;
    let stem = args.name.clone().unwrap_or_else(|| {
        let mut tags = scale::setting_tags(&p);
        tags.push("scaled".into());
        record::stem(&args.board, Some(&args.pots), &tags)
    });
    super::common::check_stem(&stem)?;
    super::common::check_out(&args.out)?;
    let out = args.out.join(format!("{stem}.ron"));
    if !args.force && std::fs::symlink_metadata(&out).is_ok() {
        return Err(super::common::UsageError(format!(
            "{} exists: give --force to replace it, or another --name or --out",
            out.display()
        ))
        .into());
    }
    let rescaled = match scale::rescale(&b, &s, &args.set) {
        Ok(r) => r,
        Err(e @ ScaleError::Diverged { .. }) => {
            eprintln!("error: {e}");
            return Ok(ExitCode::from(super::common::EXIT_RUN));
        }
        Err(e) => return Err(anyhow::Error::new(e)),
    };
    print(&rescaled)?;
    output::write_atomic(&out, rescaled.sheet.source.text.as_bytes())?;
    writeln!(std::io::stdout(), "wrote     {}", out.display())?;
    if rescaled.after.valid() {
        Ok(ExitCode::SUCCESS)
    } else {
        eprintln!(
            "error: the rescaled sheet's run did not end as its board means to: {}",
            phrase(&rescaled.after)
        );
        Ok(ExitCode::from(super::common::EXIT_RUN))
    }
}

/// The peak table, the groups' factors and the changes.
fn print(r: &Rescaled) -> std::io::Result<()> {
    let mut o = std::io::stdout().lock();
    writeln!(o, "before    {}", phrase(&r.before))?;
    writeln!(o, "after     {}", phrase(&r.after))?;
    writeln!(o, "\namplifier    peak before (V)  peak after (V)")?;
    for p in &r.peaks {
        writeln!(
            o,
            "{:<12} {:>15}  {:>14}",
            p.component,
            show(p.before, Quantity::Pot),
            show(p.after, Quantity::Pot)
        )?;
    }
    writeln!(o, "\nfactors   new volts = factor × old volts")?;
    for g in &r.groups {
        writeln!(
            o,
            "  {:<9} {}: {}",
            scale::factor_text(g.factor),
            g.members.join(", "),
            g.why
        )?;
    }
    writeln!(o, "\nchanges")?;
    if r.changes.is_empty() {
        writeln!(o, "  none")?;
    }
    for c in &r.changes {
        writeln!(o, "  {}", c.line())?;
    }
    Ok(())
}
