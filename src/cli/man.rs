//! `anacomp man`: the manual pages (roff, by clap_mangen) of the program
//! and of each command, named as `man` looks them up (`anacomp.1`,
//! `anacomp-run.1`, …), so the page of `anacomp` that lists the commands
//! as `anacomp-run(1)` and so on refers to pages that exist: printed one at
//! a time, or all written into a directory.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Result;
use clap::Args;

use anacomp::output;

use super::common::{check_out, out, usage};

/// The arguments of `anacomp man`.
#[derive(Args, Debug)]
pub struct ManArgs {
    /// The command whose page to print (e.g. `run`; default: the page of
    /// anacomp itself).
    #[arg(value_name = "COMMAND", conflicts_with = "out")]
    command: Option<String>,
    /// Write every page into this directory instead: anacomp.1 and one
    /// anacomp-COMMAND.1 per command (e.g. for `man -M`, in DIR/man1).
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
}

/// The pages of `cmd` and of each of its commands: file name and roff.
fn pages(cmd: clap::Command) -> Result<Vec<(String, Vec<u8>)>> {
    let mut cmd = cmd.disable_help_subcommand(true);
    cmd.build();
    let mut all = Vec::new();
    for c in std::iter::once(&cmd).chain(cmd.get_subcommands().filter(|s| !s.is_hide_set())) {
        let man = clap_mangen::Man::new(c.clone());
        let mut roff = Vec::new();
        man.render(&mut roff)?;
        all.push((man.get_filename(), roff));
    }
    Ok(all)
}

/// Prints one page, or writes them all into `--out` and lists them.
pub fn man(args: &ManArgs, cmd: clap::Command) -> Result<ExitCode> {
    let name = cmd.get_name().to_string();
    if let Some(dir) = &args.out {
        check_out(dir)?;
        for (file, roff) in pages(cmd)? {
            let path = dir.join(file);
            output::write_atomic(&path, &roff)?;
            out!("wrote     {}", path.display());
        }
        return Ok(ExitCode::SUCCESS);
    }
    let wanted = match &args.command {
        Some(c) => format!("{name}-{c}.1"),
        None => format!("{name}.1"),
    };
    let all = pages(cmd)?;
    let Some((_, roff)) = all.iter().find(|(file, _)| *file == wanted) else {
        let commands: Vec<&str> = all
            .iter()
            .filter_map(|(f, _)| f.strip_prefix(&format!("{name}-"))?.strip_suffix(".1"))
            .collect();
        usage!(
            "man {}: no such command (the commands are: {})",
            args.command.as_deref().unwrap_or_default(),
            commands.join(", ")
        );
    };
    use std::io::Write as _;
    std::io::stdout().write_all(roff)?;
    Ok(ExitCode::SUCCESS)
}
