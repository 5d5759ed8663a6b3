//! The `anacomp` command line: argument definitions and glue over the
//! library. No numerics live here.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Result, bail};
use clap::{Args, Parser, Subcommand};

use anacomp::board::{self, LoadedBoard, LoadedSheet};
use anacomp::bookkeeping::{self, Reading};
use anacomp::compiler::{self, Program, Settings};
use anacomp::engine::{self, Run, Stop};
use anacomp::output;
use anacomp::render;
use anacomp::sheet;

/// The board `anacomp` runs when given no command.
const DEFAULT_BOARD: &str = "patchboards/fig3_etkin.ron";

/// A virtual 1960 analogue computer: patch a board, set the pots, run it,
/// read the integral-square meters.
#[derive(Parser, Debug)]
#[command(name = "anacomp", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Run a board until its meters settle; print readings, write traces.
    Run(RunArgs),
    /// Print a board as an operator's setting sheet.
    Show(ShowArgs),
}

#[derive(Args, Debug, Clone)]
struct PotArgs {
    /// Pot sheet file with the dial settings (overrides the board's own).
    #[arg(long, value_name = "SHEET")]
    pots: Option<PathBuf>,
    /// Set one pot, e.g. --pot P1=0.1250 (repeatable; applied last).
    #[arg(long = "pot", value_name = "NAME=VALUE", value_parser = parse_assignment)]
    pot: Vec<(String, f64)>,
    /// Set a physical parameter, e.g. --set K3=250 (repeatable); its pots
    /// follow through the scale factors.
    #[arg(long = "set", value_name = "NAME=VALUE", value_parser = parse_assignment)]
    set: Vec<(String, f64)>,
}

impl PotArgs {
    fn settings<'a>(&self, sheet: Option<&'a LoadedSheet>) -> Settings<'a> {
        Settings {
            sheet,
            overrides: self.pot.clone(),
            sets: self.set.clone(),
        }
    }
}

#[derive(Args, Debug)]
struct RunArgs {
    /// Patchboard file (RON).
    board: PathBuf,
    #[command(flatten)]
    pots: PotArgs,
    /// Directory for the PNG (and CSV) files.
    #[arg(long, default_value = "out")]
    out: PathBuf,
    /// Also write the recorder trace as CSV.
    #[arg(long)]
    csv: bool,
    /// Do not draw the PNG trace.
    #[arg(long)]
    no_plot: bool,
    /// Show the chain of factors from each meter's volts to physical units.
    #[arg(long)]
    explain: bool,
    /// Override the board's RK4 step (macsecs).
    #[arg(long, value_name = "MACSECS")]
    step: Option<f64>,
    /// Override the board's longest run (macsecs).
    #[arg(long, value_name = "MACSECS")]
    max_time: Option<f64>,
}

#[derive(Args, Debug)]
struct ShowArgs {
    /// Patchboard file (RON).
    board: PathBuf,
    #[command(flatten)]
    pots: PotArgs,
}

fn parse_assignment(s: &str) -> Result<(String, f64), String> {
    let (name, value) = s
        .split_once('=')
        .ok_or_else(|| format!("`{s}` is not NAME=VALUE (e.g. P1=0.25)"))?;
    let v: f64 = value
        .trim()
        .parse()
        .map_err(|_| format!("`{value}` in `{s}` is not a number"))?;
    Ok((name.trim().to_string(), v))
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Some(Command::Run(args)) => cmd_run(&args),
        Some(Command::Show(args)) => cmd_show(&args),
        None => cmd_run(&RunArgs {
            board: default_board(),
            pots: PotArgs {
                pots: None,
                pot: Vec::new(),
                set: Vec::new(),
            },
            out: PathBuf::from("out"),
            csv: true,
            no_plot: false,
            explain: true,
            step: None,
            max_time: None,
        }),
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            if is_broken_pipe(&e) {
                return ExitCode::SUCCESS;
            }
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}

fn is_broken_pipe(e: &anyhow::Error) -> bool {
    e.chain()
        .filter_map(|c| c.downcast_ref::<std::io::Error>())
        .any(|io| io.kind() == std::io::ErrorKind::BrokenPipe)
}

/// The shipped default board, found from the working directory or, failing
/// that, from the source tree the binary was built in.
fn default_board() -> PathBuf {
    let here = PathBuf::from(DEFAULT_BOARD);
    if here.exists() {
        here
    } else {
        Path::new(env!("CARGO_MANIFEST_DIR")).join(DEFAULT_BOARD)
    }
}

fn load(board: &Path, pots: &PotArgs) -> Result<(LoadedBoard, Option<LoadedSheet>)> {
    let b = board::load_board(board).map_err(anyhow::Error::new)?;
    let s = match &pots.pots {
        Some(p) => Some(board::load_sheet(p).map_err(anyhow::Error::new)?),
        None => None,
    };
    Ok((b, s))
}

fn compile<'a>(b: &'a LoadedBoard, s: Option<&'a LoadedSheet>, pots: &PotArgs) -> Result<Program> {
    compiler::compile(b, &pots.settings(s)).map_err(anyhow::Error::new)
}

fn cmd_show(args: &ShowArgs) -> Result<ExitCode> {
    let (b, s) = load(&args.board, &args.pots)?;
    let settings = args.pots.settings(s.as_ref());
    let table = compiler::pot_table(&b.file, &settings)
        .into_iter()
        .map(|(k, (v, o))| (k, (v, o.describe(&settings))))
        .collect();
    let params = compiler::parameter_table(&b.file, &settings);
    print!("{}", sheet::setting_sheet(&b, &table, &params));
    Ok(ExitCode::SUCCESS)
}

fn cmd_run(args: &RunArgs) -> Result<ExitCode> {
    let (b, s) = load(&args.board, &args.pots)?;
    let mut program = compile(&b, s.as_ref(), &args.pots)?;
    if let Some(h) = args.step {
        if !(h > 0.0 && h.is_finite()) {
            bail!("--step {h} must be a positive number of macsecs");
        }
        program.options.step = h;
    }
    if let Some(t) = args.max_time {
        if !(t > program.options.step && t.is_finite()) {
            bail!(
                "--max-time {t} must be longer than one step ({} macsecs)",
                program.options.step
            );
        }
        program.options.max_time = t;
    }
    let run = engine::run(&program);
    let readings = bookkeeping::readings(&program, &run.meters);
    print_run(&program, &args.board, &run, &readings, args.explain);
    let stem = args
        .board
        .file_stem()
        .map_or("board".into(), |s| s.to_string_lossy().into_owned());
    let mut written = Vec::new();
    if !args.no_plot || args.csv {
        output::ensure_dir(&args.out)?;
    }
    if !args.no_plot {
        let chart = render::trace_chart(&program, &run.trace, settings_line(&program));
        let png = render::render_png(&chart).map_err(anyhow::Error::msg)?;
        let path = args.out.join(format!("{stem}.png"));
        output::write_atomic(&path, &png)?;
        written.push(path);
    }
    if args.csv {
        let path = args.out.join(format!("{stem}.csv"));
        output::write_atomic(&path, render::trace_csv(&program, &run.trace).as_bytes())?;
        written.push(path);
    }
    for w in &written {
        println!("wrote     {}", w.display());
    }
    if run.is_valid() {
        Ok(ExitCode::SUCCESS)
    } else {
        eprintln!("error: {}", invalid_reason(&program, &args.board, &run));
        Ok(ExitCode::from(3))
    }
}

/// One line naming the board's pot settings, for plot subtitles.
fn settings_line(p: &Program) -> String {
    let pots: Vec<String> = p
        .pots
        .iter()
        .map(|(n, v, _)| format!("{n}={v:.4}"))
        .collect();
    format!("pots: {}   step {} macsec", pots.join(" "), p.options.step)
}

fn print_run(p: &Program, path: &Path, run: &Run, readings: &[Reading], explain: bool) {
    println!("board     {} ({})", p.title, path.display());
    println!("settings  {}", settings_line(p));
    let stop = match run.stop {
        Stop::Settled { at } => format!("settled at τ = {at:.2} macsecs (HOLD)"),
        Stop::TimeLimit { at } => {
            format!("NOT settled: longest run reached at τ = {at:.2} macsecs")
        }
        Stop::Diverged {
            at,
            component,
            value,
        } => format!(
            "DIVERGED at τ = {at:.3} macsecs: {} reached {value:.3e} V",
            p.components[component].name
        ),
    };
    println!(
        "run       {stop}; {} steps of {} macsec, {} evaluations",
        run.stats.steps, p.options.step, run.stats.evaluations
    );
    if run.overloads.is_empty() {
        println!("overload  none (all amplifiers within ±{} V)", p.reference);
    } else {
        for o in &run.overloads {
            println!(
                "OVERLOAD  {} first at τ = {:.3} macsecs, peak {:.2} V at τ = {:.3}",
                p.components[o.component].name, o.first_at, o.peak, o.peak_at
            );
        }
    }
    println!(
        "{:<10} {:>14}  {:<10} {:>16}  unit",
        "meter", "reading (V)", "variable", "∫ y² dt"
    );
    for r in readings {
        let value = r
            .integral_square
            .map_or("—".to_string(), |v| format!("{v:.9}"));
        println!(
            "{:<10} {:>14.9}  {:<10} {:>16}  {}",
            r.meter, r.volts, r.variable, value, r.result_unit
        );
    }
    if !readings.is_empty() {
        println!("          (∫ y² dt over problem time = mean square of y, by Etkin's theorem)");
    }
    if explain {
        for r in readings {
            println!("explain   {} = {:.9} V", r.meter, r.volts);
            for f in &r.factors {
                println!("            × {:<14.9} {}", f.value, f.what);
            }
            if let Some(v) = r.integral_square {
                println!("            = {v:.9} {}", r.result_unit);
            }
        }
    }
}

fn invalid_reason(p: &Program, path: &Path, run: &Run) -> String {
    let file = path.display();
    match run.stop {
        Stop::Diverged { component, .. } => format!(
            "{file}: `{}`: the board diverged; the readings mean nothing.\n    hint: an unstable setting (check the gains), or rescale so the amplifier stays within ±{} V",
            p.components[component].name, p.reference
        ),
        Stop::TimeLimit { .. } => format!(
            "{file}: the meters did not settle within {} macsecs.\n    hint: lengthen machine.max_time or --max-time, or check that the board is stable",
            p.options.max_time
        ),
        Stop::Settled { .. } => {
            let first = run
                .overloads
                .first()
                .map_or("?".to_string(), |o| p.components[o.component].name.clone());
            format!(
                "{file}: `{first}`: overloaded; a real machine's readings would be wrong.\n    hint: lower that amplifier's scale factor (or the gain feeding it) so it stays within ±{} V",
                p.reference
            )
        }
    }
}
