//! `anacomp sweep BOARD --vary X=… --vary Y=…`: two parameters or pots
//! over a grid, every point a board run in parallel
//! ([`anacomp::study::Study::map`]); the text, the CSV (one row per point)
//! and the contour chart of [`anacomp::present::map`].

use std::process::ExitCode;

use anyhow::{Result, bail};

use anacomp::machine::board::{LoadedBoard, LoadedSheet};
use anacomp::machine::setup::Compiled;
use anacomp::output;
use anacomp::present::json;
use anacomp::present::map::{self as view, Labels};
use anacomp::present::readout::fixed_text;
use anacomp::study::map::{Axis, Knob as AxisKnob};
use anacomp::study::{self, Objective, Study};

use super::super::args::MachineSetting;
use super::super::common::{
    UsageError, compile, default_source, load, out, out_raw, split_assignment, unit_of, usage,
};

use super::super::progress::progress;
use super::{Knob, SweepArgs, check_pot_range, knob, outputs_named, range_tag};

/// Most points a map may have.
pub const MAX_MAP_POINTS: usize = 40_000;

/// The two axes `--vary` gives, each checked (a range of two values at
/// least, a pot's within 0…1), and their output-name tags.
fn axes(
    b: &LoadedBoard,
    s: Option<&LoadedSheet>,
    p: &Compiled,
    base: &[(String, f64)],
    varies: [&str; 2],
) -> Result<(Vec<Axis>, Vec<String>)> {
    let mut axes = Vec::new();
    let mut tags = Vec::new();
    for vary in varies {
        let (given, range) = split_assignment(vary, "--vary", "K1=-0.1:1:0.02")?;
        let values =
            study::parse_range(range).map_err(|why| UsageError(format!("--vary: {why}")))?;
        if values.len() < 2 {
            usage!("--vary {vary}: a map needs at least two values on each axis");
        }
        let (k, name) = knob(p, given)?;
        if let Knob::Pot = k {
            check_pot_range(b, s, base, (given, range), &name, &values)?;
        }
        tags.push(format!("{name}={}", range_tag(range)));
        let knob = match k {
            Knob::Parameter => AxisKnob::Parameter,
            Knob::Pot => AxisKnob::Pot,
        };
        axes.push(Axis { name, knob, values });
    }
    Ok((axes, tags))
}

/// Maps the two ranges `--vary` gives, prints the summary and writes the
/// CSV and the contour PNG.
pub fn map(args: &SweepArgs, vary_x: &str, vary_y: &str) -> Result<ExitCode> {
    let (b, s) = load(&args.board, args.setting.pots.as_deref())?;
    let base = args.setting.set.clone();
    let machine = MachineSetting {
        profile: None,
        seed: args.seed,
    };
    let p = compile(&b, s.as_ref(), &[], &base, machine)?;
    let (axes, tags) = axes(&b, s.as_ref(), &p, &base, [vary_x, vary_y])?;
    let (x, y) = (&axes[0], &axes[1]);
    if x.name == y.name {
        usage!("--vary: both ranges vary {}; a map needs two names", x.name);
    }
    let points = x.values.len() * y.values.len();
    if points > MAX_MAP_POINTS {
        usage!("--vary: the map has {points} points; at most {MAX_MAP_POINTS}");
    }
    let (stem, fixed) = outputs_named(args, &p, &base, ("map", &[&x.name, &y.name]), tags)?;
    if p.meters.is_empty() {
        bail!(
            "{}: the board has no meters, so a map has nothing to read\n    hint: meter a variable (`meters: [(name: …, integrator: …)]`, see docs/patchboard.md)",
            args.board.display()
        );
    }
    let st = Study {
        board: &b,
        sheet: s.as_ref(),
        objective: Objective::default_for(&p)?,
        seed: args.seed,
    };
    let bar = progress(points as u64);
    let map = st.map(x, y, &fixed, &|| bar.inc(1));
    bar.finish_and_clear();
    if args.json {
        let units = [unit_of(&p, &x.name), unit_of(&p, &y.name)];
        let source = json::map::MapSource {
            board: &args.board,
            sheet: args.setting.pots.as_deref(),
            program: &p,
            units: [&units[0], &units[1]],
            fixed: &fixed,
        };
        let view = json::map::map(&source, &map, &st.objective, default_source(&p));
        out!("{}", serde_json::to_string(&view)?);
    } else {
        out_raw!("{}", view::text(&map, &st.objective));
    }
    output::ensure_dir(&args.out)?;
    let csv_path = args.out.join(format!("{stem}.csv"));
    output::write_atomic(&csv_path, view::csv(&map, &st.objective).as_bytes())?;
    if !args.json {
        out!("wrote     {}", csv_path.display());
    }
    let labels = Labels {
        title: format!(
            "{} over {} × {}: {}",
            st.objective.name(),
            x.name,
            y.name,
            p.setup.title
        ),
        subtitle: format!(
            "{}{}fixed: {}",
            p.setup.sheet.clone().unwrap_or_default(),
            if p.setup.sheet.is_some() { "; " } else { "" },
            fixed_text(&fixed, "")
        ),
        x_unit: unit_of(&p, &x.name),
        y_unit: unit_of(&p, &y.name),
        mark: None,
    };
    let png = view::chart(&map, &st.objective, &labels).map_err(anyhow::Error::msg)?;
    let png_path = args.out.join(format!("{stem}.png"));
    output::write_atomic(&png_path, &png)?;
    if !args.json {
        out!("wrote     {}", png_path.display());
    }
    Ok(ExitCode::SUCCESS)
}
