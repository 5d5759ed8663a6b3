//! `anacomp sweep BOARD --vary NAME=FROM:TO:STEP`: one parameter or pot
//! swept in parallel ([`anacomp::study::Study::sweep`]); the table
//! ([`anacomp::present::readout::sweep_table`]) or the JSON, the CSV
//! ([`anacomp::present::record::sweep_csv`]) and the chart
//! ([`anacomp::present::plots::sweep_chart`]). With two `--vary` ranges,
//! a two-gain map ([`map`]).

mod map;

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Result, bail};
use clap::Args;

use anacomp::machine::board::{LoadedBoard, LoadedSheet};
use anacomp::output;
use anacomp::present::readout::{self, fixed_text};
use anacomp::present::record;
use anacomp::present::{json, plots};
use anacomp::study::{self, Objective, Study};

use anacomp::machine::compiler::settings::{did_you_mean, resolve_name};
use anacomp::machine::setup::Compiled;
use anacomp::present::exact;

use super::args::MachineSetting;
use super::args::{SettingArgs, parse_finite};
use super::common::{
    UsageError, check_out, check_stem, compile, default_source, load, out, out_raw,
    split_assignment, unit_of, usage, write_png,
};
use super::names::{self, canonical};
use super::progress::progress;

/// The arguments of `anacomp sweep`.
#[derive(Args, Debug)]
pub struct SweepArgs {
    /// Patchboard file (RON).
    board: PathBuf,
    #[command(flatten)]
    setting: SettingArgs,
    /// The parameter or pot and its range, e.g. --vary K1=-0.1:1:0.02 or
    /// --vary P_DAMP=0.1:0.2:0.05 (a pot's range within 0…1). Given twice,
    /// a two-gain map: the objective's contours over the grid (CSV and
    /// PNG), the least and the invalid points marked by cause.
    #[arg(long, value_name = "NAME=FROM:TO:STEP", required = true)]
    vary: Vec<String>,
    /// Directory for the CSV and PNG.
    #[arg(long, default_value = "out")]
    out: PathBuf,
    /// File stem for the outputs, a plain file name (default: the board's
    /// and sheet's stems, `sweep`, the range and the settings given, e.g.
    /// airplane-cruise-sweep-K3=0..3000..100).
    #[arg(long)]
    name: Option<String>,
    /// Print the sweep (or the two-gain map) as one JSON object (schemas in
    /// README) instead of the text; the CSV and PNG are still written,
    /// silently.
    #[arg(long)]
    json: bool,
    /// Sweep by a measure of a channel instead of the meters, e.g.
    /// --measure "peak(X)" (peak, at, final, rms, cross, period; see
    /// docs/patchboard.md), or one the board or sheet declares, by name: a
    /// board needs no meters for it.
    #[arg(long, value_name = "MEASURE")]
    measure: Option<String>,
    /// Reseed every noise generator (generator j of the board gets
    /// SEED + j·2³²; default: the board's seeds).
    #[arg(long, value_name = "SEED")]
    seed: Option<u64>,
}

/// What `--vary` names: a parameter of the board, or one of its pots.
enum Knob {
    /// A parameter (its pots follow through the scale factors).
    Parameter,
    /// A pot, set as `--pot` sets it.
    Pot,
}

/// The parameter or pot `given` names (matched regardless of case, as the
/// board spells it), or a [`UsageError`] listing both.
fn knob(p: &Compiled, given: &str) -> Result<(Knob, String)> {
    let parameters: Vec<&str> = p.setup.parameters.iter().map(|q| q.name.as_str()).collect();
    let pots: Vec<&str> = p.setup.pots.iter().map(|(n, _, _)| n.as_str()).collect();
    if let Ok(n) = resolve_name(given, &parameters) {
        return Ok((Knob::Parameter, n.to_string()));
    }
    if let Ok(n) = resolve_name(given, &pots) {
        return Ok((Knob::Pot, n.to_string()));
    }
    let list = |names: &[&str]| {
        if names.is_empty() {
            "none".to_string()
        } else {
            names.join(", ")
        }
    };
    let guess = did_you_mean(given, parameters.iter().chain(&pots).copied())
        .map_or(String::new(), |m| format!("did you mean {m}? "));
    usage!(
        "--vary {given}: neither a parameter nor a pot of this board\n    hint: {guess}the parameters are: {}; the pots are: {}",
        list(&parameters),
        list(&pots)
    )
}

/// `FROM..TO..STEP` of a range `parse_range` accepted, each number exactly.
fn range_tag(range: &str) -> String {
    range
        .split(':')
        .map(|v| parse_finite(v).map_or_else(|_| v.trim().to_string(), exact))
        .collect::<Vec<_>>()
        .join("..")
}

/// Refuses a pot sweep whose range leaves 0…1, or of a pot that a
/// parameter drives, before any point is run.
fn check_pot_range(
    b: &LoadedBoard,
    s: Option<&LoadedSheet>,
    base: &[(String, f64)],
    (given, range): (&str, &str),
    name: &str,
    values: &[f64],
) -> Result<()> {
    let (low, high) = (values[0], values[values.len() - 1]);
    if low < 0.0 || high > 1.0 {
        usage!(
            "--vary {given}={range}: pot {name} is set within 0…1, and this range runs {}\n    hint: sweep the pot from 0 to 1 at most; a larger coefficient takes a gain-10 input, a negative one an inverter",
            if low < 0.0 {
                format!("down to {} (below 0)", exact(low))
            } else {
                format!("up to {} (above 1)", exact(high))
            }
        );
    }
    // A pot that a parameter drives is refused here, not point by point.
    compile(
        b,
        s,
        &[(name.to_string(), low)],
        base,
        MachineSetting::default(),
    )?;
    Ok(())
}

/// Prints the sweep: its JSON view with `--json`, else its table.
fn print_sweep(
    args: &SweepArgs,
    p: &Compiled,
    (name, base): (&str, &[(String, f64)]),
    st: &Study,
    (values, evals): (&[f64], &[anacomp::study::Evaluation]),
) -> Result<()> {
    if args.json {
        out!(
            "{}",
            serde_json::to_string(&json::sweep(
                &json::SweepSource {
                    board: &args.board,
                    sheet: args.setting.pots.as_deref(),
                    program: p,
                    name,
                    unit: &unit_of(p, name),
                    fixed: base,
                },
                values,
                evals,
                &st.objective,
                default_source(p)
            ))?
        );
    } else {
        out_raw!(
            "{}",
            readout::sweep_table(p, name, values, evals, &st.objective)
        );
    }
    Ok(())
}

/// Sweeps, prints and writes the CSV and the chart.
pub fn sweep(args: &SweepArgs) -> Result<ExitCode> {
    let vary = match args.vary.as_slice() {
        [one] => one,
        [x, y] => return map::map(args, x, y),
        _ => usage!("--vary: give one range (a sweep) or two (a map)"),
    };
    let (given, range) = split_assignment(vary, "--vary", "K1=-0.1:1:0.02")?;
    let values = study::parse_range(range).map_err(|why| UsageError(format!("--vary: {why}")))?;
    let (b, s) = load(&args.board, args.setting.pots.as_deref())?;
    let base = args.setting.set.clone();
    let machine = MachineSetting {
        profile: None,
        seed: args.seed,
    };
    let p = compile(&b, s.as_ref(), &[], &base, machine)?;
    let (knob, name) = knob(&p, given)?;
    let name = name.as_str();
    if let Knob::Pot = knob {
        check_pot_range(&b, s.as_ref(), &base, (given, range), name, &values)?;
    }
    let tags = vec![format!("{name}={}", range_tag(range))];
    let (stem, _) = outputs_named(args, &p, &base, ("sweep", &[name]), tags)?;
    let objective = match &args.measure {
        Some(text) => Objective::resolve_in(&p, (&b, s.as_ref()), text)
            .map_err(|why| UsageError(format!("--measure {text}: {why}")))?,
        None => objective_of_meters(args, &p, (&b, s.as_ref()))?,
    };
    let st = Study {
        board: &b,
        sheet: s.as_ref(),
        objective,
        seed: args.seed,
    };
    let bar = progress(values.len() as u64);
    let evals = match knob {
        Knob::Parameter => st.sweep(name, &values, &base, &|| bar.inc(1)),
        Knob::Pot => st.sweep_pot(name, &values, &base, &|| bar.inc(1)),
    };
    bar.finish_and_clear();
    print_sweep(args, &p, (name, &base), &st, (&values, &evals))?;
    let csv_path = args.out.join(format!("{stem}.csv"));
    let csv = record::sweep_csv(&p, name, (&values, &evals), st.objective.measure());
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
    let mut chart = plots::sweep_chart(&p, name, &unit_of(&p, name), &lines, subtitle);
    if let Some(m) = st.objective.measure() {
        chart = plots::with_measure(chart, &lines, name, m);
    }
    write_png(&args.out, &stem, &chart, args.json)?;
    Ok(ExitCode::SUCCESS)
}

/// The output stem (`--name`, or one built from the board, the sheet, `kind`,
/// the varied ranges' `tags` and the settings held fixed) and those fixed
/// settings: every `base` setting but the `varied` names. The stem and
/// `--out` are checked before any run starts.
fn outputs_named(
    args: &SweepArgs,
    p: &Compiled,
    base: &[(String, f64)],
    (kind, varied): (&str, &[&str]),
    mut tags: Vec<String>,
) -> Result<(String, Vec<(String, f64)>)> {
    let fixed: Vec<(String, f64)> = base
        .iter()
        .filter(|(n, _)| !varied.contains(&canonical(p, n).as_str()))
        .cloned()
        .collect();
    tags.extend(names::tags(p, &fixed));
    let stem = args.name.clone().unwrap_or_else(|| {
        names::stem(&args.board, args.setting.pots.as_deref(), Some(kind), &tags)
    });
    check_stem(&stem)?;
    check_out(&args.out)?;
    Ok((stem, fixed))
}

/// The board's own objective, from its meters (or the first measure it or
/// its sheet declares); refused (with what to do) if it has none.
fn objective_of_meters(
    args: &SweepArgs,
    p: &Compiled,
    files: (&LoadedBoard, Option<&LoadedSheet>),
) -> Result<Objective> {
    let objective = Objective::default_in(p, files);
    if let Err(anacomp::study::ObjectiveError::Nothing) = objective {
        bail!(
            "{}: the board has no meters, so a sweep has nothing to read\n    hint: sweep by a measure of a channel (--measure \"peak(X)\"; see docs/patchboard.md), meter a variable (`meters: [(name: …, integrator: …)]`), or look at its traces with `anacomp transient`",
            args.board.display()
        );
    }
    Ok(objective?)
}
