//! `anacomp diagram BOARD [--pots SHEET] [--set …] [--pot …] [--out DIR]`:
//! the patch drawn as a diagram ([`anacomp::present::diagram`]), written as
//! `DIR/STEM.diagram.svg` and `DIR/STEM.diagram.png` (atomically, never
//! over an existing file without `--force`). Like `show`, it draws the
//! board as written, so one figure of a board (a part) draws too, its open
//! jacks as trunk lines named from the board that includes it; what `run`
//! refuses of a whole board (a bad sheet, a setting past a pot's limit) it
//! refuses with `run`'s message and exit code.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::Result;
use clap::Args;

use anacomp::machine::board::{self, LoadedBoard, LoadedSheet};
use anacomp::machine::compiler::{self, Settings};
use anacomp::machine::limits::MAX_DIAGRAM_COMPONENTS;
use anacomp::output;
use anacomp::present::diagram::{self, Heading, Trunks};
use anacomp::present::record;

use super::args::{MachineSetting, SettingArgs, parse_assignment};
use super::common::{
    UsageError, check_out, check_stem, command_line_share, compile, load, out, settings,
};

/// The arguments of `anacomp diagram`.
#[derive(Args, Debug)]
pub struct DiagramArgs {
    /// Patchboard file (RON).
    board: PathBuf,
    #[command(flatten)]
    setting: SettingArgs,
    /// Set one pot, e.g. --pot P1=0.1250 (repeatable; applied last).
    #[arg(long = "pot", value_name = "NAME=VALUE", value_parser = parse_assignment)]
    pot: Vec<(String, f64)>,
    /// Directory for the SVG and PNG.
    #[arg(long, default_value = "out")]
    out: PathBuf,
    /// File stem, a plain file name (default: the board's and sheet's
    /// stems and the settings given, e.g. airplane-cruise; the files are
    /// STEM.diagram.svg and STEM.diagram.png).
    #[arg(long)]
    name: Option<String>,
    /// Replace the files if they exist.
    #[arg(long)]
    force: bool,
}

/// Draws the board and writes the SVG and the PNG.
pub fn diagram(args: &DiagramArgs) -> Result<ExitCode> {
    let sheet = args.setting.pots.as_deref();
    let (b, s) = load(&args.board, sheet)?;
    let drawn = b.file.components.len();
    if drawn > MAX_DIAGRAM_COMPONENTS {
        anyhow::bail!(
            "{}: the board has {drawn} components, more than the {MAX_DIAGRAM_COMPONENTS} one diagram draws (its layout grows faster than the board, and no page would show it)\n    hint: draw one figure of it, a part file it includes, or split it; the limits are in docs/patchboard.md",
            args.board.display()
        );
    }
    let given = settings(
        s.as_ref(),
        &args.pot,
        &args.setting.set,
        MachineSetting::default(),
    );
    let part = refused_as_run(&b, s.as_ref(), &given, args)?;
    let mut tags: Vec<String> = args
        .setting
        .set
        .iter()
        .map(|(n, v)| record::tag(n, *v))
        .collect();
    tags.extend(args.pot.iter().map(|(n, v)| record::tag(n, *v)));
    let stem = args
        .name
        .clone()
        .unwrap_or_else(|| record::stem(&args.board, sheet, &tags));
    check_stem(&stem)?;
    check_out(&args.out)?;
    let paths = targets(&args.out, &stem, args.force)?;
    // A part's pots are set as the whole board sets them (its parameters
    // drive some of them), where a board including it loads.
    let whole = if part { whole_board(&b) } else { None };
    let pots = compiler::pot_table(&whole.as_ref().unwrap_or(&b).file, &given)
        .into_iter()
        .map(|(k, (v, o))| (k, (v, o.describe(given.sheet_path()))))
        .collect();
    let trunks = whole
        .as_ref()
        .map_or_else(Trunks::default, |w| diagram::trunks(&b.file, &w.file));
    let heading = Heading {
        title: b.file.title.clone(),
        subtitle: subtitle(&args.board, sheet, &tags, part),
    };
    let scene = diagram::diagram(&b.file, &pots, &trunks, &heading);
    let svg = scene.svg();
    let png = scene.png().map_err(anyhow::Error::msg)?;
    for (path, bytes) in paths.iter().zip([svg.as_bytes(), &png[..]]) {
        write(path, bytes, args.force)?;
        out!("wrote     {}", path.display());
    }
    Ok(ExitCode::SUCCESS)
}

/// Refuses what `run` refuses (its message, its exit code), but for a
/// part (one figure) whose only problem is being run alone; says whether
/// the board is such a part.
fn refused_as_run(
    b: &LoadedBoard,
    s: Option<&LoadedSheet>,
    given: &Settings,
    args: &DiagramArgs,
) -> Result<bool> {
    let Err(problems) = compiler::compile(b, given) else {
        return Ok(false);
    };
    let from_line = !(args.pot.is_empty() && args.setting.set.is_empty());
    let (from_command_line, _) = command_line_share(b, s, &problems, from_line);
    let including = board::including_boards(&b.source.path);
    if !from_command_line.is_empty() || including.is_empty() || problems.0.len() > 1 {
        compile(
            b,
            s,
            &args.pot,
            &args.setting.set,
            MachineSetting::default(),
        )?;
    }
    Ok(true)
}

/// The SVG's and the PNG's paths, refused if one exists (unless `force`).
fn targets(dir: &Path, stem: &str, force: bool) -> Result<[PathBuf; 2]> {
    let paths = [
        dir.join(format!("{stem}.diagram.svg")),
        dir.join(format!("{stem}.diagram.png")),
    ];
    if let Some(p) = paths
        .iter()
        .find(|p| !force && std::fs::symlink_metadata(p).is_ok())
    {
        return Err(UsageError(format!(
            "{} exists: give --force to replace it, or another --name or --out",
            p.display()
        ))
        .into());
    }
    Ok(paths)
}

/// Writes one file, never over one that appeared meanwhile (unless
/// `force`).
fn write(path: &Path, bytes: &[u8], force: bool) -> Result<()> {
    let replace = if force {
        output::Replace::RegularFile
    } else {
        output::Replace::Nothing
    };
    match output::write(path, bytes, replace) {
        Err(e) if e.target_exists() && !force => Err(UsageError(format!(
            "{} appeared while diagram ran, and was kept: give --force to replace it, or another --name or --out",
            path.display()
        ))
        .into()),
        written => Ok(written?),
    }
}

/// The first board including the part `b` that loads, if any.
fn whole_board(b: &LoadedBoard) -> Option<LoadedBoard> {
    board::including_boards(&b.source.path)
        .iter()
        .find_map(|whole| board::load_board(whole).ok())
}

/// `board FILE · sheet FILE · K3=250 · a part: …`.
fn subtitle(board: &Path, sheet: Option<&Path>, tags: &[String], part: bool) -> String {
    let mut parts = vec![format!("board {}", board.display())];
    parts.extend(sheet.map(|s| format!("sheet {}", s.display())));
    parts.extend(tags.iter().cloned());
    if part {
        parts.push("a part: its trunk lines named by the board that includes it".into());
    }
    parts.push("summers and integrators invert".into());
    parts.join(" · ")
}
