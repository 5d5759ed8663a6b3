//! `anacomp bode BOARD --from JACK --to JACK`: the frequency response
//! between two jacks of a linear board
//! ([`anacomp::analysis::transfer`]: FROM's output broken open and driven,
//! TO's output read); the text, the CSV and the two-panel chart of
//! [`anacomp::present::bode`].

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Result;
use clap::Args;

use anacomp::analysis::transfer::{self, Transfer, TransferError};
use anacomp::output;
use anacomp::present::bode;

use super::args::{PanelArgs, parse_finite};
use super::common::{
    UsageError, check_out, check_stem, compile_panel, load, out, out_raw, usage, write_png,
};
use super::names;

/// Most frequencies a response may have.
const MAX_POINTS: usize = 100_000;

/// The arguments of `anacomp bode`.
#[derive(Args, Debug)]
pub struct BodeArgs {
    /// Patchboard file (RON).
    board: PathBuf,
    #[command(flatten)]
    panel: PanelArgs,
    /// The input: a component whose output is broken open and driven by a
    /// sinusoid (an integrator, a source, a nonlinear unit, or the board's
    /// one reference).
    #[arg(long, value_name = "JACK")]
    from: String,
    /// The output: the component whose output is read.
    #[arg(long, value_name = "JACK")]
    to: String,
    /// The frequency range, rad per unit problem time (default: a decade
    /// beyond the poles on each side, to whole decades).
    #[arg(long, value_name = "LOW:HIGH")]
    omega: Option<String>,
    /// Frequencies, spaced evenly in log ω over the range.
    #[arg(long, default_value_t = 401, value_parser = parse_points)]
    points: usize,
    /// Directory for the CSV and PNG.
    #[arg(long, default_value = "out")]
    out: PathBuf,
    /// File stem for the outputs, a plain file name (default: the board's
    /// and sheet's stems, `bode`, FROM-TO and the settings given, e.g.
    /// fig3_etkin-bode-F-X).
    #[arg(long)]
    name: Option<String>,
}

/// A number of frequencies: 2 to [`MAX_POINTS`].
fn parse_points(s: &str) -> Result<usize, String> {
    match s.trim().parse::<usize>() {
        Ok(n) if (2..=MAX_POINTS).contains(&n) => Ok(n),
        _ => Err(format!(
            "`{s}` is not a number of frequencies from 2 to {MAX_POINTS}"
        )),
    }
}

/// `LOW:HIGH`, both positive and finite, `LOW < HIGH`.
fn parse_omega(text: &str) -> Result<(f64, f64)> {
    let Some((lo, hi)) = text.split_once(':') else {
        usage!("--omega `{text}` is not LOW:HIGH (e.g. --omega 0.01:100)");
    };
    let num = |s: &str| parse_finite(s).map_err(|why| UsageError(format!("--omega: {why}")));
    let (lo, hi) = (num(lo)?, num(hi)?);
    if lo <= 0.0 || hi <= lo {
        usage!("--omega `{text}`: need 0 < LOW < HIGH (a log axis)");
    }
    Ok((lo, hi))
}

/// Forms the transfer, prints its text and writes the CSV and the chart.
pub fn bode(args: &BodeArgs) -> Result<ExitCode> {
    let range = args.omega.as_deref().map(parse_omega).transpose()?;
    let set = &args.panel.setting;
    let (b, s) = load(&args.board, set.pots.as_deref())?;
    let p = compile_panel(&b, s.as_ref(), &args.panel)?;
    let t = match Transfer::between(&p, &args.from, &args.to) {
        Ok(t) => t,
        Err(e @ TransferError::Nonlinear(..)) => {
            return Err(anyhow::Error::new(e).context(args.board.display().to_string()));
        }
        Err(e) => usage!("{e}"),
    };
    let mut tags = vec![format!("{}-{}", t.from, t.to)];
    tags.extend(names::panel_tags(&p, &args.panel));
    let stem = args
        .name
        .clone()
        .unwrap_or_else(|| names::stem(&args.board, set.pots.as_deref(), Some("bode"), &tags));
    check_stem(&stem)?;
    check_out(&args.out)?;
    let points = transfer::sweep(&t, range.unwrap_or_else(|| t.default_range()), args.points);
    out_raw!("{}", bode::text(&t, &points));
    output::ensure_dir(&args.out)?;
    let csv_path = args.out.join(format!("{stem}.csv"));
    output::write_atomic(&csv_path, bode::csv(&t, &points).as_bytes())?;
    out!("wrote     {}", csv_path.display());
    let title = format!(
        "Frequency response {} → {}: {}",
        t.from, t.to, p.setup.title
    );
    let mut subtitle = format!("{} broken open and driven, {} read", t.from, t.to);
    if let Some(sheet) = &p.setup.sheet {
        subtitle += &format!("; {sheet}");
    }
    write_png(
        &args.out,
        &stem,
        &bode::chart(&t, &points, title, subtitle),
        false,
    )?;
    Ok(ExitCode::SUCCESS)
}
