//! Glue shared by the commands: the exit codes, [`UsageError`] and the
//! `usage!`, `out!` and `out_raw!` macros, the shipped boards' directory,
//! loading a board and its sheet, compiling with the command line's
//! settings (its problems exit 2, the files' 1), checking output names and
//! directories before any work, writing a chart's PNG, and the small
//! checks several studies make of `--vary`.

use std::path::{Path, PathBuf};

use anyhow::Result;

use super::args::MachineSetting;
use anacomp::machine::board::{self, LoadedBoard, LoadedSheet};
use anacomp::machine::compiler::{self, Settings};
use anacomp::machine::diagnostics::{Problem, Problems};
use anacomp::machine::setup::Compiled;
use anacomp::output;
use anacomp::present::render;

use super::args::{PanelArgs, parse_finite};

/// Where the shipped boards live.
const BOARDS: &str = "patchboards";

/// Exit code of a bad command line (as clap's own errors).
pub const EXIT_USAGE: u8 = 2;
/// Exit code of a run that overloaded, diverged or did not settle.
pub const EXIT_RUN: u8 = 3;
/// Exit code of a failed `check`.
pub const EXIT_CHECK: u8 = 4;

/// A command-line value that cannot be used: exits 2, as clap's own errors.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct UsageError(pub String);

/// Returns a [`UsageError`] from the enclosing function.
macro_rules! usage {
    ($($arg:tt)*) => {
        return Err($crate::cli::common::UsageError(format!($($arg)*)).into())
    };
}
pub(crate) use usage;

/// `println!` that returns an error instead of panicking when stdout is
/// gone (a closed pipe ends the program quietly, see `main`).
macro_rules! out {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        writeln!(std::io::stdout(), $($arg)*)?
    }};
}
pub(crate) use out;

/// `print!` likewise.
macro_rules! out_raw {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        write!(std::io::stdout(), $($arg)*)?
    }};
}
pub(crate) use out_raw;

/// Whether an error is stdout's pipe closed (the reader went away).
pub fn is_broken_pipe(e: &anyhow::Error) -> bool {
    e.chain()
        .filter_map(|c| c.downcast_ref::<std::io::Error>())
        .any(|io| io.kind() == std::io::ErrorKind::BrokenPipe)
}

/// The shipped boards, found from the working directory or, failing that,
/// in the source tree the binary was built from.
pub fn default_boards() -> PathBuf {
    let here = PathBuf::from(BOARDS);
    if here.join("airplane.ron").exists() {
        here
    } else {
        Path::new(env!("CARGO_MANIFEST_DIR")).join(BOARDS)
    }
}

/// Loads the board and the pot sheet, if one is given.
pub fn load(board: &Path, sheet: Option<&Path>) -> Result<(LoadedBoard, Option<LoadedSheet>)> {
    let b = board::load_board(board).map_err(anyhow::Error::new)?;
    let s = match sheet {
        Some(p) => Some(board::load_sheet(p).map_err(anyhow::Error::new)?),
        None => None,
    };
    Ok((b, s))
}

/// The compiler's settings: the sheet, `--pot` overrides and `--set` values.
pub fn settings<'a>(
    sheet: Option<&'a LoadedSheet>,
    pots: &[(String, f64)],
    sets: &[(String, f64)],
    machine: MachineSetting,
) -> Settings<'a> {
    Settings {
        sheet,
        overrides: pots.to_vec(),
        sets: sets.to_vec(),
        profile: machine.profile,
        seed: machine.seed,
    }
}

/// The problems of a compile with the command line's `pots` and `sets` that
/// the board and sheet alone do not have, and whether those alone compile.
pub fn command_line_share(
    b: &LoadedBoard,
    s: Option<&LoadedSheet>,
    with: &Problems,
    given: bool,
) -> (Vec<Problem>, bool) {
    if !given {
        return (Vec::new(), false);
    }
    match compiler::compile(b, &settings(s, &[], &[], MachineSetting::default())) {
        Ok(_) => (with.0.clone(), true),
        Err(alone) => (
            with.0
                .iter()
                .filter(|p| !alone.0.contains(p))
                .cloned()
                .collect(),
            false,
        ),
    }
}

/// Compiles the board with the command line's `--pot` values and `--set`
/// parameters. Problems of a board and sheet that compile alone come from
/// the command line (a [`UsageError`], exit 2); otherwise they are the
/// files' (exit 1).
pub fn compile(
    b: &LoadedBoard,
    s: Option<&LoadedSheet>,
    pots: &[(String, f64)],
    sets: &[(String, f64)],
    machine: MachineSetting,
) -> Result<Compiled> {
    compiler::compile(b, &settings(s, pots, sets, machine)).map_err(|problems| {
        let given = !(pots.is_empty() && sets.is_empty());
        if command_line_share(b, s, &problems, given).1 {
            UsageError(problems.to_string()).into()
        } else {
            anyhow::Error::new(problems)
        }
    })
}

/// Compiles the board with a command's panel arguments: `--pot`, `--set`
/// and `--machine`.
pub fn compile_panel(
    b: &LoadedBoard,
    s: Option<&LoadedSheet>,
    panel: &PanelArgs,
) -> Result<Compiled> {
    compile(b, s, &panel.pot, &panel.setting.set, panel.machine())
}

/// Checks `--out` before any work (exit 2 if it cannot take files).
pub fn check_out(dir: &Path) -> Result<()> {
    output::check_out_dir(dir).map_err(|e| UsageError(format!("--out: {e}")).into())
}

/// Checks an output stem (`--name` or its default) before any work.
pub fn check_stem(stem: &str) -> Result<()> {
    output::check_name(stem).map_err(|e| UsageError(e.to_string()).into())
}

/// Renders `chart` to `DIR/STEM.png` and says so, unless `quiet` (the
/// `--json` of a command prints nothing else).
pub fn write_png(dir: &Path, stem: &str, chart: &render::Chart, quiet: bool) -> Result<PathBuf> {
    output::ensure_dir(dir)?;
    let png = render::render_png(chart).map_err(anyhow::Error::msg)?;
    let path = dir.join(format!("{stem}.png"));
    output::write_atomic(&path, &png)?;
    if !quiet {
        out!("wrote     {}", path.display());
    }
    Ok(path)
}

/// Splits `NAME=REST` (a [`UsageError`] if there is no `=`).
pub fn split_assignment<'s>(s: &'s str, flag: &str, example: &str) -> Result<(&'s str, &'s str)> {
    match s.split_once('=') {
        Some((a, b)) => Ok((a.trim(), b.trim())),
        None => usage!("{flag} `{s}` is not NAME=…, e.g. {flag} {example}"),
    }
}

/// Parses `V1,V2,…`: finite numbers (a [`UsageError`] otherwise).
pub fn parse_list(text: &str) -> Result<Vec<f64>> {
    text.split(',')
        .map(|v| {
            parse_finite(v)
                .map_err(|why| UsageError(format!("--vary: `{v}` in `{text}`: {why}")).into())
        })
        .collect()
}

/// The unit of the board's parameter `name` (empty if it has none).
pub fn unit_of(p: &Compiled, name: &str) -> String {
    p.setup
        .parameters
        .iter()
        .find(|q| q.name == name)
        .map_or(String::new(), |q| q.unit.clone())
}

/// Refuses `--vary NAME` if `NAME` is not a parameter of the board.
pub fn check_parameter(p: &Compiled, name: &str) -> Result<()> {
    if !p.setup.parameters.iter().any(|q| q.name == name) {
        usage!(
            "--vary {name}: not a parameter of this board (the parameters are: {})",
            if p.setup.parameters.is_empty() {
                "none".to_string()
            } else {
                p.setup
                    .parameters
                    .iter()
                    .map(|q| q.name.as_str())
                    .collect::<Vec<_>>()
                    .join(", ")
            }
        );
    }
    Ok(())
}

/// Where a program's default objective comes from (see
/// [`anacomp::study::Objective::default_for`]).
pub fn default_source(p: &Compiled) -> &'static str {
    if p.setup.objective.is_some() {
        "the sheet's `objective`"
    } else if p.setup.criteria.is_empty() {
        "the board's first meter (the sheet names no objective and has no criteria)"
    } else {
        "the sheet's first criterion (the sheet names no objective)"
    }
}
