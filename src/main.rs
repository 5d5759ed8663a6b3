//! The `anacomp` command line: argument definitions and glue over the
//! library. No numerics live here.
//!
//! Exit codes, as README documents them: 0 good; 1 bad input in a file (a
//! board or sheet with a problem, a file that cannot be read or written);
//! 2 bad command line (clap's own errors and every [`UsageError`]: a value
//! that is not finite or out of range, a setting the board refuses, an
//! output name or directory that cannot be used); 3 a run overloaded,
//! diverged or did not settle; 4 `check` failed. Every command-line value is
//! checked where it enters, and output names and directories before any
//! work starts.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Result, bail};
use clap::{Args, Parser, Subcommand};

use anacomp::board::{self, LoadedBoard, LoadedSheet};
use anacomp::bookkeeping::{self, Reading};
use anacomp::check;
use anacomp::compiler::{self, Settings};
use anacomp::diagnostics::{Problem, Problems};
use anacomp::engine::{self, Run, RunOptions, RunRequest, Stop};
use anacomp::optimize;
use anacomp::output;
use anacomp::plots;
use anacomp::present::{self, NO_READING, exact, finite, reading, reading_because};
use anacomp::profile::Profile;
use anacomp::program::Program;
use anacomp::record::{self, Record, complete, runs_full_length};
use anacomp::render;
use anacomp::sheet;
use anacomp::study::{self, Objective, Ranges, Status, Study};

mod cli;

/// Where the shipped boards live.
const BOARDS: &str = "patchboards";

/// Exit code of a bad command line (as clap's own errors).
const EXIT_USAGE: u8 = 2;
/// Exit code of a run that overloaded, diverged or did not settle.
const EXIT_RUN: u8 = 3;
/// Exit code of a failed `check`.
const EXIT_CHECK: u8 = 4;

/// `reproduce --threads` accepts up to this many worker threads, or the
/// number of cores if there are more.
const MAX_THREADS: usize = 64;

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
    /// Run a board until its meters settle (a board with no meters, or driven
    /// by a noise generator, for its full length); print readings, write
    /// traces.
    Run(RunArgs),
    /// Print a board as an operator's setting sheet.
    Show(ShowArgs),
    /// Sweep one parameter: mean squares against the gain (CSV and PNG).
    Sweep(SweepArgs),
    /// Overlay the transient responses for several values of one parameter.
    Transient(TransientArgs),
    /// Optimise K1–K4: the paper's seven-step procedure and Nelder–Mead.
    Optimize(OptimizeArgs),
    /// Check every meter: RK4 against Lyapunov and the frequency domain.
    Check(CheckArgs),
    /// Re-run McClean (1960) and write out/report.md with its figures (the
    /// default when no command is given).
    Reproduce(ReproduceArgs),
    /// Etkin's theorem by experiment: many long random-turbulence runs of a
    /// noise-driven board, each mean square with its 95 % interval beside
    /// the exact value and the exponential-gust board's integral square.
    Turbulence(TurbulenceArgs),
    /// Discrete ramp gusts (RAE paper): peak n, q and η against ramp length
    /// 0–300 ft, unalleviated and at the paper's best gains, both flight
    /// conditions; a table and a PNG like the RAE paper's Fig. 8.
    Gusts(GustsArgs),
    /// An interactive session at the machine: set pots and parameters, run,
    /// compare runs, sweep, save a pot sheet (commands from stdin when it is
    /// not a terminal).
    Console(cli::console::ConsoleArgs),
    /// Rescale a pot sheet as an operator did after an overload: new scale
    /// factors, pots and meter pots so every amplifier peaks inside
    /// ±reference, the physical results unchanged; writes a new sheet.
    Scale(cli::scale::ScaleArgs),
    /// Print a shell completion script (bash, zsh, fish, elvish,
    /// powershell) to stdout.
    Completions {
        /// The shell.
        shell: clap_complete::Shell,
    },
    /// Print the manual page (roff) to stdout.
    Man,
}

#[derive(Args, Debug)]
struct GustsArgs {
    /// Directory with the shipped boards (airplane_ramp.ron and the sheets).
    #[arg(long, default_value = "patchboards")]
    boards: PathBuf,
    /// Directory for gusts.png.
    #[arg(long, default_value = "out")]
    out: PathBuf,
}

#[derive(Args, Debug)]
struct TurbulenceArgs {
    /// A noise-driven board, e.g. patchboards/fig3_turbulence.ron or
    /// patchboards/airplane_turbulence.ron.
    board: PathBuf,
    #[command(flatten)]
    setting: SettingArgs,
    /// Length of each run, macsecs.
    #[arg(long, default_value_t = 5000.0, value_parser = parse_macsecs, allow_negative_numbers = true)]
    duration: f64,
    /// Number of independent runs (seeds SEED, SEED+1, …).
    #[arg(long, default_value_t = 16, value_parser = parse_runs)]
    runs: usize,
    /// The first seed.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Directory for the strip chart and the convergence chart.
    #[arg(long, default_value = "out")]
    out: PathBuf,
    /// Stem of the PNG names (`STEM_strip.png`, `STEM_convergence.png`;
    /// default: the board's file stem).
    #[arg(long)]
    name: Option<String>,
}

#[derive(Args, Debug, Clone)]
struct ReproduceArgs {
    /// Directory with the shipped boards.
    #[arg(long, default_value = "patchboards")]
    boards: PathBuf,
    /// Directory for report.md and its PNGs.
    #[arg(long, default_value = "out")]
    out: PathBuf,
    /// Worker threads (default: all cores; at most 64, or the number of
    /// cores if more).
    #[arg(long, value_parser = parse_threads, allow_negative_numbers = true)]
    threads: Option<usize>,
}

#[derive(Args, Debug)]
struct SweepArgs {
    /// Patchboard file (RON).
    board: PathBuf,
    #[command(flatten)]
    setting: SettingArgs,
    /// The parameter and its range, e.g. --vary K1=-0.1:1:0.02.
    #[arg(long, value_name = "NAME=FROM:TO:STEP")]
    vary: String,
    /// Directory for the CSV and PNG.
    #[arg(long, default_value = "out")]
    out: PathBuf,
    /// File stem for the outputs, a plain file name (default: sweep_NAME).
    #[arg(long)]
    name: Option<String>,
    /// Print the sweep as one JSON object (schema in README) instead of the
    /// table; the CSV and PNG are still written, silently.
    #[arg(long)]
    json: bool,
}

#[derive(Args, Debug)]
struct TransientArgs {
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
    /// File stem for the PNG, a plain file name (default: transient_NAME).
    #[arg(long)]
    name: Option<String>,
    /// Machine time to show, macsecs (positive).
    #[arg(long, default_value_t = 30.0, value_parser = parse_macsecs, allow_negative_numbers = true)]
    time: f64,
    #[command(flatten)]
    time_axis: TimeAxisArg,
}

#[derive(Args, Debug)]
struct OptimizeArgs {
    /// Patchboard file (RON).
    board: PathBuf,
    /// Pot sheet file with the dial settings and the `search` ranges of
    /// K1–K4.
    #[arg(long, value_name = "SHEET")]
    pots: PathBuf,
    /// What to minimise: a criterion of the sheet (R, R') or a meter of the
    /// board (n2, q2, eta2), regardless of case (default: the sheet's
    /// `objective`, else its first criterion, else the first meter).
    #[arg(long, value_name = "NAME")]
    objective: Option<String>,
    /// Print the optimisation as one JSON object (schema in README) instead
    /// of the text.
    #[arg(long)]
    json: bool,
}

#[derive(Args, Debug)]
struct CheckArgs {
    /// Patchboard file (RON).
    board: PathBuf,
    #[command(flatten)]
    panel: PanelArgs,
    /// Largest relative difference allowed between the methods (finite, not
    /// negative).
    #[arg(long, default_value_t = 1e-6, value_parser = parse_tolerance, allow_negative_numbers = true)]
    tolerance: f64,
    /// Directory for the PNGs.
    #[arg(long, default_value = "out")]
    out: PathBuf,
    /// Do not draw the PNGs.
    #[arg(long)]
    no_plot: bool,
    /// Print the check as one JSON object (schema in README) instead of the
    /// text; the PNGs are still written (unless --no-plot), silently.
    #[arg(long)]
    json: bool,
}

/// The pot sheet and the parameter values: what every command that
/// evaluates settings takes.
#[derive(Args, Debug, Clone)]
struct SettingArgs {
    /// Pot sheet file with the dial settings (overrides the board's own).
    #[arg(long, value_name = "SHEET")]
    pots: Option<PathBuf>,
    /// Set a physical parameter, e.g. --set K3=250 (repeatable); its pots
    /// follow through the scale factors.
    #[arg(long = "set", value_name = "NAME=VALUE", value_parser = parse_assignment)]
    set: Vec<(String, f64)>,
}

/// The settings and single pots: what the commands that patch one setting
/// (`run`, `show`, `check`) take.
#[derive(Args, Debug, Clone)]
struct PanelArgs {
    #[command(flatten)]
    setting: SettingArgs,
    /// Set one pot, e.g. --pot P1=0.1250 (repeatable; applied last).
    #[arg(long = "pot", value_name = "NAME=VALUE", value_parser = parse_assignment)]
    pot: Vec<(String, f64)>,
    /// The machine's imperfections: `ideal`, or `1960` for the typical
    /// 1960 machine (replaces the board's and the sheet's profile).
    #[arg(long, value_enum, value_name = "PROFILE")]
    machine: Option<MachineArg>,
    /// Seed of the drawn amplifier offsets and integrator drifts of
    /// `--machine 1960`.
    #[arg(long, default_value_t = 0, requires = "machine")]
    seed: u64,
}

/// A machine profile named on the command line.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
enum MachineArg {
    /// Every element ideal.
    Ideal,
    /// The typical 1960 machine (`src/profile.rs`).
    #[value(name = "1960")]
    M1960,
}

impl PanelArgs {
    /// The profile `--machine` and `--seed` ask for, if any.
    fn profile(&self) -> Option<Profile> {
        self.machine.map(|m| match m {
            MachineArg::Ideal => Profile::default(),
            MachineArg::M1960 => Profile::machine_1960(self.seed),
        })
    }
}

#[derive(Args, Debug)]
struct RunArgs {
    /// Patchboard file (RON).
    board: PathBuf,
    #[command(flatten)]
    panel: PanelArgs,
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
    /// Override the board's RK4 step (macsecs; at least 1e-6).
    #[arg(long, value_name = "MACSECS", value_parser = parse_macsecs, allow_negative_numbers = true)]
    step: Option<f64>,
    /// Override the board's longest run (macsecs; at least one step).
    #[arg(long, value_name = "MACSECS", value_parser = parse_macsecs, allow_negative_numbers = true)]
    max_time: Option<f64>,
    /// File stem of the PNG and CSVs, a plain file name (default: the
    /// board's and sheet's stems and the settings given, e.g.
    /// airplane-cruise-K3=250).
    #[arg(long)]
    name: Option<String>,
    /// A run written with --csv to compare with: its traces are overlaid on
    /// the chart and the differences of the readings printed (reads
    /// OTHER.csv and OTHER.readings.csv).
    #[arg(long, value_name = "OTHER.csv")]
    compare: Option<PathBuf>,
    /// Print the run as one JSON object (schema in README) instead of the
    /// text; files are still written, silently.
    #[arg(long, conflicts_with_all = ["watch", "compare", "explain"])]
    json: bool,
    /// Rerun whenever the board, its parts or the sheet change on disk,
    /// until interrupted.
    #[arg(long)]
    watch: bool,
    /// For testing: with --watch, stop after this many reruns.
    #[arg(long, value_name = "N", requires = "watch")]
    watch_max: Option<u64>,
    #[command(flatten)]
    time_axis: TimeAxisArg,
}

/// The strip chart's time axis (`run`, `transient`).
#[derive(Args, Debug, Clone)]
struct TimeAxisArg {
    /// The chart's x axis: machine time in macsecs, the board's problem
    /// time (its problem_unit, e.g. airsecs) or real seconds (refused if
    /// the board declares no time scale).
    #[arg(long = "time-axis", value_name = "TIME", default_value = "machine",
          value_parser = clap::builder::TypedValueParser::map(
              clap::builder::PossibleValuesParser::new(render::TimeAxis::NAMES),
              |s: String| render::TimeAxis::from_name(&s).unwrap_or_default()))]
    time_axis: render::TimeAxis,
}

impl TimeAxisArg {
    /// The axis for a board of time scale `time`; a refused one is a
    /// command-line error.
    fn scale(&self, time: &anacomp::program::TimeScale) -> Result<render::AxisScale> {
        Ok(self.time_axis.scale(time).map_err(UsageError)?)
    }
}

#[derive(Args, Debug)]
struct ShowArgs {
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

/// A command-line value that cannot be used: exits 2, as clap's own errors.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
struct UsageError(String);

/// Returns a [`UsageError`] from the enclosing function.
macro_rules! usage {
    ($($arg:tt)*) => {
        return Err(UsageError(format!($($arg)*)).into())
    };
}

/// `println!` that returns an error instead of panicking when stdout is
/// gone (a closed pipe ends the program quietly, see `main`).
macro_rules! out {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        writeln!(std::io::stdout(), $($arg)*)?
    }};
}

/// `print!` likewise.
macro_rules! out_raw {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        write!(std::io::stdout(), $($arg)*)?
    }};
}

/// A finite number (`-0` is read as `0`).
fn parse_finite(s: &str) -> Result<f64, String> {
    match s.trim().parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v + 0.0),
        Ok(v) => Err(format!("{v} is not a finite number")),
        Err(_) => Err(format!("`{s}` is not a number")),
    }
}

/// A length of machine time: positive and finite (whether it is usable
/// with the board's step is checked with the board).
fn parse_macsecs(s: &str) -> Result<f64, String> {
    let v = parse_finite(s)?;
    if v > 0.0 {
        Ok(v)
    } else {
        Err(format!(
            "{v} macsecs: a length of machine time must be positive"
        ))
    }
}

/// A tolerance: finite and not negative.
fn parse_tolerance(s: &str) -> Result<f64, String> {
    let v = parse_finite(s)?;
    if v >= 0.0 {
        Ok(v)
    } else {
        Err(format!("{v}: a tolerance cannot be negative"))
    }
}

/// The most worker threads `reproduce` takes here.
fn max_threads() -> usize {
    std::thread::available_parallelism()
        .map_or(1, |n| n.get())
        .max(MAX_THREADS)
}

/// A number of worker threads: 1 up to [`max_threads`].
/// A number of runs: 1 to 10 000.
fn parse_runs(s: &str) -> Result<usize, String> {
    match s.trim().parse::<usize>() {
        Ok(n) if (1..=10_000).contains(&n) => Ok(n),
        _ => Err(format!("`{s}` is not a number of runs from 1 to 10000")),
    }
}

fn parse_threads(s: &str) -> Result<usize, String> {
    let n: usize = s
        .trim()
        .parse()
        .map_err(|_| format!("`{s}` is not a whole number of threads"))?;
    let max = max_threads();
    if n == 0 {
        Err("at least one worker thread is needed".into())
    } else if n > max {
        Err(format!(
            "{n} threads is more than the {max} allowed ({MAX_THREADS}, or the number of cores if more)"
        ))
    } else {
        Ok(n)
    }
}

/// `NAME=VALUE` with a finite value.
fn parse_assignment(s: &str) -> Result<(String, f64), String> {
    let (name, value) = s
        .split_once('=')
        .ok_or_else(|| format!("`{s}` is not NAME=VALUE (e.g. P1=0.25)"))?;
    let v = parse_finite(value).map_err(|why| format!("`{s}`: {why}"))?;
    Ok((name.trim().to_string(), v))
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Some(Command::Run(args)) if args.watch => cli::watch::watch(&args),
        Some(Command::Run(args)) => cmd_run(&args),
        Some(Command::Show(args)) => cmd_show(&args),
        Some(Command::Sweep(args)) => cmd_sweep(&args),
        Some(Command::Transient(args)) => cmd_transient(&args),
        Some(Command::Optimize(args)) => cmd_optimize(&args),
        Some(Command::Check(args)) => cmd_check(&args),
        Some(Command::Reproduce(args)) => cmd_reproduce(&args),
        Some(Command::Turbulence(args)) => cmd_turbulence(&args),
        Some(Command::Gusts(args)) => cmd_gusts(&args),
        Some(Command::Console(args)) => cli::console::console(&args),
        Some(Command::Scale(args)) => cli::scale::scale(&args),
        Some(Command::Completions { shell }) => {
            use clap::CommandFactory;
            let mut cmd = Cli::command();
            clap_complete::generate(shell, &mut cmd, "anacomp", &mut std::io::stdout());
            Ok(ExitCode::SUCCESS)
        }
        Some(Command::Man) => {
            use clap::CommandFactory;
            clap_mangen::Man::new(Cli::command())
                .render(&mut std::io::stdout())
                .map(|()| ExitCode::SUCCESS)
                .map_err(anyhow::Error::new)
        }
        None => cmd_reproduce(&ReproduceArgs {
            boards: default_boards(),
            out: PathBuf::from("out"),
            threads: None,
        }),
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            if is_broken_pipe(&e) {
                return ExitCode::SUCCESS;
            }
            eprintln!("error: {e:#}");
            if e.chain().any(|c| c.is::<UsageError>()) {
                ExitCode::from(EXIT_USAGE)
            } else {
                ExitCode::FAILURE
            }
        }
    }
}

fn is_broken_pipe(e: &anyhow::Error) -> bool {
    e.chain()
        .filter_map(|c| c.downcast_ref::<std::io::Error>())
        .any(|io| io.kind() == std::io::ErrorKind::BrokenPipe)
}

/// The shipped boards, found from the working directory or, failing that,
/// in the source tree the binary was built from.
fn default_boards() -> PathBuf {
    let here = PathBuf::from(BOARDS);
    if here.join("airplane.ron").exists() {
        here
    } else {
        Path::new(env!("CARGO_MANIFEST_DIR")).join(BOARDS)
    }
}

/// Loads the board and the pot sheet, if one is given.
fn load(board: &Path, sheet: Option<&Path>) -> Result<(LoadedBoard, Option<LoadedSheet>)> {
    let b = board::load_board(board).map_err(anyhow::Error::new)?;
    let s = match sheet {
        Some(p) => Some(board::load_sheet(p).map_err(anyhow::Error::new)?),
        None => None,
    };
    Ok((b, s))
}

/// The compiler's settings: the sheet, `--pot` overrides and `--set` values.
fn settings<'a>(
    sheet: Option<&'a LoadedSheet>,
    pots: &[(String, f64)],
    sets: &[(String, f64)],
    profile: Option<Profile>,
) -> Settings<'a> {
    Settings {
        sheet,
        overrides: pots.to_vec(),
        sets: sets.to_vec(),
        profile,
    }
}

/// The problems of a compile with the command line's `pots` and `sets` that
/// the board and sheet alone do not have, and whether those alone compile.
fn command_line_share(
    b: &LoadedBoard,
    s: Option<&LoadedSheet>,
    with: &Problems,
    given: bool,
) -> (Vec<Problem>, bool) {
    if !given {
        return (Vec::new(), false);
    }
    match compiler::compile(b, &settings(s, &[], &[], None)) {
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
fn compile(
    b: &LoadedBoard,
    s: Option<&LoadedSheet>,
    pots: &[(String, f64)],
    sets: &[(String, f64)],
    profile: Option<Profile>,
) -> Result<Program> {
    compiler::compile(b, &settings(s, pots, sets, profile)).map_err(|problems| {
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
fn compile_panel(b: &LoadedBoard, s: Option<&LoadedSheet>, panel: &PanelArgs) -> Result<Program> {
    compile(b, s, &panel.pot, &panel.setting.set, panel.profile())
}

/// Checks `--out` before any work (exit 2 if it cannot take files).
fn check_out(dir: &Path) -> Result<()> {
    output::check_out_dir(dir).map_err(|e| UsageError(format!("--out: {e}")).into())
}

/// Checks an output stem (`--name` or its default) before any work.
fn check_stem(stem: &str) -> Result<()> {
    output::check_name(stem).map_err(|e| UsageError(e.to_string()).into())
}

fn cmd_show(args: &ShowArgs) -> Result<ExitCode> {
    let set = &args.panel.setting;
    let (b, s) = load(&args.board, set.pots.as_deref())?;
    let settings = settings(s.as_ref(), &args.panel.pot, &set.set, args.panel.profile());
    // Refuse what `run` would refuse of the command line's settings; the
    // files' own problems (a lone figure's unset pots) still show.
    if let Err(with) = compiler::compile(&b, &settings) {
        let given = !(args.panel.pot.is_empty() && set.set.is_empty());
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
        sheet::setting_sheet(&b, &table, &params, &scales, time)
    );
    let (profile, loads) = compiler::pot_loads(&b, &settings);
    out_raw!("{}", sheet::profile_section(&profile));
    if args.loaded {
        out_raw!("\n{}", sheet::loaded_dials(&profile, &loads, &table));
    }
    Ok(ExitCode::SUCCESS)
}

fn cmd_run(args: &RunArgs) -> Result<ExitCode> {
    let set = &args.panel.setting;
    let (b, s) = load(&args.board, set.pots.as_deref())?;
    let program = compile_panel(&b, s.as_ref(), &args.panel)?;
    let axis = args.time_axis.scale(&program.time)?;
    let mut request = RunRequest::new(&program);
    // The meters are on the chart too: their settling is the point of a run.
    for m in &program.meters {
        if !request.channels.contains(&m.component) {
            request.channels.push(m.component);
        }
    }
    let mut given = Vec::new();
    if let Some(h) = args.step {
        request.options.step = h;
        given.push(format!("--step {}", exact(h)));
    }
    if let Some(t) = args.max_time {
        request.options.max_time = t;
        given.push(format!("--max-time {}", exact(t)));
    }
    // The board's own options were checked when it compiled.
    if !given.is_empty()
        && let Err(why) = request.options.check()
    {
        usage!("{}: {why}", given.join(" "));
    }
    // A drifting machine never settles by the settle rule: the operator
    // reads it when the ideal machine's meters settle.
    let read_at = match (&program.profile, args.max_time) {
        (profile, None) if drifts(profile) && !record::runs_full_length(&program) => {
            let ideal = compile(&b, s.as_ref(), &args.panel.pot, &set.set, None)?;
            let mut plain = RunRequest::unrecorded(&ideal);
            plain.options.step = request.options.step;
            match engine::run_with(&ideal, &plain).stop {
                Stop::Settled { at } => Some(at),
                _ => None,
            }
        }
        _ => None,
    };
    if let Some(t) = read_at {
        request.options.max_time = t;
        request.options.settle_window = 2.0 * t;
    }
    if let Some(t) = read_at.filter(|_| !args.json) {
        out!(
            "reading   at τ = {} macsecs, when the ideal machine's meters settle (this machine's offsets, drift and leak keep its meters moving)",
            present::sig(t, 6)
        );
    }
    let writes = !args.no_plot || args.csv;
    // The output name only matters, and is only checked, if files are written.
    let stem = if writes {
        let stem = cli::compare::stem(args)?;
        check_out(&args.out)?;
        stem
    } else {
        String::new()
    };
    let other = cli::compare::other(args)?;
    let options = &request.options;
    let run = engine::run_with(&program, &request);
    let readings = bookkeeping::readings(&program, &run.meters);
    let valid = complete(&program, &run)
        || (read_at.is_some()
            && matches!(run.stop, Stop::TimeLimit { .. })
            && run.overloads.is_empty());
    if args.json {
        out!(
            "{}",
            run_json(&program, &args.board, &run, &readings, valid)
        );
    } else {
        print_run(
            &program,
            options,
            &args.board,
            &run,
            &readings,
            args.explain,
            read_at.is_some(),
        )?;
    }
    let record = Record::of_run("this run", &program, &run);
    if let (Some(o), Some(path)) = (&other, &args.compare) {
        out_raw!("{}", cli::compare::text(&record, o, path));
    }
    let mut written = Vec::new();
    if !args.no_plot {
        let mut chart = anacomp::plots::run_chart(
            &program,
            &run,
            &readings,
            run_title(&program, args),
            chart_settings_line(&program, options),
        );
        if let Some(o) = &other {
            record::overlay(&mut chart, &record.traces.names, &o.traces, &o.label);
        }
        let png = render::render_png(&axis.applied(chart)).map_err(anyhow::Error::msg)?;
        let path = args.out.join(format!("{stem}.png"));
        output::write_atomic(&path, &png)?;
        written.push(path);
    }
    if args.csv {
        let path = args.out.join(format!("{stem}.csv"));
        output::write_atomic(&path, render::trace_csv(&program, &run.trace).as_bytes())?;
        let readings = record::readings_path(&path);
        output::write_atomic(&readings, record.readings_csv().as_bytes())?;
        written.push(path);
        written.push(readings);
    }
    for w in written.iter().filter(|_| !args.json) {
        out!("wrote     {}", w.display());
    }
    let read_as_planned =
        read_at.is_some() && matches!(run.stop, Stop::TimeLimit { .. }) && run.overloads.is_empty();
    if complete(&program, &run) || read_as_planned {
        Ok(ExitCode::SUCCESS)
    } else {
        eprintln!(
            "error: {}",
            invalid_reason(&program, options, &args.board, &run)
        );
        Ok(ExitCode::from(EXIT_RUN))
    }
}

/// One line naming the board's pot settings, for plot subtitles.
fn settings_line(p: &Program, options: &RunOptions) -> String {
    let pots: Vec<String> = p
        .pots
        .iter()
        // `+ 0.0`: a pot at −0 (from a sheet) reads 0.0000.
        .map(|(n, v, _)| format!("{n}={:.4}", v + 0.0))
        .collect();
    format!(
        "pots: {}   step {} macsec",
        pots.join(" "),
        exact(options.step)
    )
}

/// [`settings_line`] for a chart: a long pot list (which would run off the
/// chart) becomes its count.
fn chart_settings_line(p: &Program, options: &RunOptions) -> String {
    if p.pots.len() > 8 {
        format!(
            "{} pots as set (anacomp show lists them)   step {} macsec",
            p.pots.len(),
            exact(options.step)
        )
    } else {
        settings_line(p, options)
    }
}

/// A mode's eigenvalue as `λ = re ± im i per UNIT`.
fn eigenvalue(m: &anacomp::linear::ModeInfo, unit: &str) -> String {
    format!(
        "λ = {} ± {}i per {unit}",
        present::sig(m.lambda.re, 6),
        present::sig(m.lambda.im.abs(), 6)
    )
}

/// Why a criterion has no value: a weighted meter that is not on the board
/// or has no reading.
fn criterion_gap(c: &anacomp::board::CriterionSpec, readings: &[Reading]) -> String {
    for meter in c.machine_weights.keys().chain(c.physical_weights.keys()) {
        match readings.iter().find(|r| &r.meter == meter) {
            None => return format!("it weighs meter {meter}, which is not on this board"),
            Some(r) if r.integral_square.is_none() => {
                return format!("meter {meter} has no reading");
            }
            Some(_) => {}
        }
    }
    "its weighted sum is not a finite number".into()
}

fn print_run(
    p: &Program,
    options: &RunOptions,
    path: &Path,
    run: &Run,
    readings: &[Reading],
    explain: bool,
    planned_end: bool,
) -> Result<()> {
    let sig = present::sig;
    out!("board     {} ({})", p.title, path.display());
    if let Some(sheet) = &p.sheet {
        out!("sheet     {sheet}");
    }
    out!("settings  {}", settings_line(p, options));
    if !p.parameters.is_empty() {
        let params: Vec<String> = p
            .parameters
            .iter()
            .map(|q| format!("{} = {} {}", q.name, exact(q.value), q.unit))
            .collect();
        out!("params    {}", params.join(", "));
    }
    // Stability from the eigenvalues, before trusting the run.
    let unit = &p.time.problem_unit;
    let st = anacomp::linear::Stability::of(p);
    match st.unstable_mode() {
        Some(m) if m.is_marginal() => out!(
            "stability marginal (eigenvalues{}): mode {} neither grows nor decays, so the meters may not settle",
            st.qualifier(),
            eigenvalue(&m, unit)
        ),
        Some(m) => out!(
            "stability UNSTABLE (eigenvalues{}): mode {}, ω = {} rad/{unit}, ζ = {}",
            st.qualifier(),
            eigenvalue(&m, unit),
            sig(m.omega, 6),
            sig(m.zeta, 4)
        ),
        None => out!(
            "stability stable{}: every mode decays (least damped: {})",
            st.qualifier(),
            st.model
                .modes()
                .first()
                .map_or("none".into(), |m| eigenvalue(m, unit))
        ),
    }
    let stop = match run.stop {
        Stop::Settled { at } => format!("settled at τ = {at:.2} macsecs (HOLD)"),
        Stop::TimeLimit { at } if runs_full_length(p) => {
            format!("ran its full length to τ = {at:.2} macsecs (HOLD)")
        }
        Stop::TimeLimit { at } if planned_end => {
            format!("read at τ = {at:.2} macsecs (HOLD), as planned")
        }
        Stop::TimeLimit { at } => {
            format!("NOT settled: longest run reached at τ = {at:.2} macsecs")
        }
        Stop::Diverged {
            at,
            component,
            value,
        } => record::diverged_text(p, at, component, value),
    };
    out!(
        "run       {stop}; {} steps of {} macsec, {} evaluations",
        run.stats.steps,
        exact(options.step),
        run.stats.evaluations
    );
    if run.overloads.is_empty() {
        out!(
            "overload  none (all amplifiers within ±{} V)",
            exact(p.reference)
        );
    } else {
        const SHOWN: usize = 5;
        for o in run.overloads.iter().take(SHOWN) {
            out!(
                "OVERLOAD  {} first at τ = {:.3} macsecs, peak {} V at τ = {:.3}",
                p.components[o.component].name,
                o.first_at,
                sig(o.peak, 5),
                o.peak_at
            );
        }
        if run.overloads.len() > SHOWN {
            let rest: Vec<&str> = run.overloads[SHOWN..]
                .iter()
                .map(|o| p.components[o.component].name.as_str())
                .collect();
            out!(
                "OVERLOAD  and {} more, in this order: {}",
                rest.len(),
                rest.join(", ")
            );
        }
    }
    out!(
        "{:<10} {:>14}  {:<10} {:>16}  unit",
        "meter",
        "reading (V)",
        "variable",
        "∫ y² dt"
    );
    let valid = complete(p, run)
        || (planned_end && matches!(run.stop, Stop::TimeLimit { .. }) && run.overloads.is_empty());
    for r in readings {
        // An invalid run's volts are shown (the voltmeter reads something);
        // its physical values are not.
        let value = if valid {
            reading_because(r.integral_square, "a pot in its chain is at 0")
        } else {
            "invalid".to_string()
        };
        out!(
            "{:<10} {:>14}  {:<10} {:>16}  {}",
            r.meter,
            reading(Some(r.volts)),
            r.variable,
            value,
            r.result_unit
        );
    }
    if !readings.is_empty() {
        if runs_full_length(p) {
            out!(
                "          (∫ y² dt over the run's {} {unit} of problem time; divided by it, the mean square of y)",
                sig(run.time * p.time.problem_per_macsec, 6),
            );
        } else {
            out!("          (∫ y² dt over problem time = mean square of y, by Etkin's theorem)");
        }
    }
    if valid {
        let squares: Vec<f64> = readings
            .iter()
            .map(|r| r.integral_square.unwrap_or(f64::NAN))
            .collect();
        let machine = bookkeeping::machine_readings(p, &squares);
        for (c, v) in p
            .criteria
            .iter()
            .zip(bookkeeping::criteria(p, &machine, &squares))
        {
            match (finite(v.machine), finite(v.physical)) {
                (Some(m), Some(r)) => out!(
                    "criterion {} ({}) = {} from the readings ∫e²dτ; physical r = {}",
                    c.name,
                    c.source,
                    reading(Some(m)),
                    reading(Some(r))
                ),
                _ => out!(
                    "criterion {} ({}) = {}",
                    c.name,
                    c.source,
                    reading_because(None, &criterion_gap(c, readings))
                ),
            }
        }
    }
    let init = bookkeeping::initial_values(p);
    if !init.is_empty() {
        let v: Vec<String> = init
            .iter()
            .map(|(n, u, v)| format!("{n} = {} {u}", sig(*v, 5)))
            .collect();
        out!("at 0+     {}", v.join(", "));
    }
    if explain {
        for r in readings {
            out!("explain   {} = {} V", r.meter, reading(Some(r.volts)));
            for f in &r.factors {
                out!(
                    "            × {:<14} {}",
                    reading_because(finite(f.value), "divides by a pot at 0"),
                    f.what
                );
            }
            if let Some(v) = r.integral_square {
                out!("            = {} {}", reading(Some(v)), r.result_unit);
            }
        }
    }
    Ok(())
}

fn invalid_reason(p: &Program, options: &RunOptions, path: &Path, run: &Run) -> String {
    let file = path.display();
    let unit = &p.time.problem_unit;
    match run.stop {
        Stop::Diverged { component, .. } => {
            let mode = anacomp::linear::Stability::of(p).unstable_mode();
            match mode {
                Some(m) => format!(
                    "{file}: `{}`: the board diverged; the readings mean nothing.\n    hint: the setting is unstable: mode {} grows; change the gains",
                    p.components[component].name,
                    eigenvalue(&m, unit)
                ),
                None => format!(
                    "{file}: `{}`: the board diverged; the readings mean nothing.\n    hint: check the gains, or rescale so the amplifier stays within ±{} V",
                    p.components[component].name,
                    exact(p.reference)
                ),
            }
        }
        Stop::TimeLimit { .. } if !runs_full_length(p) => format!(
            "{file}: the meters did not settle within {} macsecs.\n    hint: lengthen machine.max_time or --max-time, or check that the board is stable",
            exact(options.max_time)
        ),
        // Settled, or ran its full length as it means to: overloaded.
        Stop::Settled { .. } | Stop::TimeLimit { .. } => {
            let first = run
                .overloads
                .first()
                .map_or("?".to_string(), |o| p.components[o.component].name.clone());
            format!(
                "{file}: `{first}`: overloaded; a real machine's readings would be wrong.\n    hint: lower that amplifier's scale factor (or the gain feeding it) so it stays within ±{} V",
                exact(p.reference)
            )
        }
    }
}

/// Splits `NAME=REST` (a [`UsageError`] if there is no `=`).
fn split_assignment<'s>(s: &'s str, flag: &str, example: &str) -> Result<(&'s str, &'s str)> {
    match s.split_once('=') {
        Some((a, b)) => Ok((a.trim(), b.trim())),
        None => usage!("{flag} `{s}` is not NAME=…, e.g. {flag} {example}"),
    }
}

/// Writes a chart as PNG into `dir/stem.png` and says so.
/// Renders `chart` to `DIR/STEM.png` and says so, unless `quiet` (the
/// `--json` of a command prints nothing else).
fn write_png(
    dir: &Path,
    stem: &str,
    chart: &anacomp::render::Chart,
    quiet: bool,
) -> Result<PathBuf> {
    output::ensure_dir(dir)?;
    let png = render::render_png(chart).map_err(anyhow::Error::msg)?;
    let path = dir.join(format!("{stem}.png"));
    output::write_atomic(&path, &png)?;
    if !quiet {
        out!("wrote     {}", path.display());
    }
    Ok(path)
}

fn unit_of(p: &Program, name: &str) -> String {
    p.parameters
        .iter()
        .find(|q| q.name == name)
        .map_or(String::new(), |q| q.unit.clone())
}

/// Refuses `--vary NAME` if `NAME` is not a parameter of the board.
fn check_parameter(p: &Program, name: &str) -> Result<()> {
    if !p.parameters.iter().any(|q| q.name == name) {
        usage!(
            "--vary {name}: not a parameter of this board (the parameters are: {})",
            if p.parameters.is_empty() {
                "none".to_string()
            } else {
                p.parameters
                    .iter()
                    .map(|q| q.name.as_str())
                    .collect::<Vec<_>>()
                    .join(", ")
            }
        );
    }
    Ok(())
}

fn cmd_sweep(args: &SweepArgs) -> Result<ExitCode> {
    let (name, range) = split_assignment(&args.vary, "--vary", "K1=-0.1:1:0.02")?;
    let values = study::parse_range(range).map_err(|why| UsageError(format!("--vary: {why}")))?;
    let (b, s) = load(&args.board, args.setting.pots.as_deref())?;
    let base = args.setting.set.clone();
    let p = compile(&b, s.as_ref(), &[], &base, None)?;
    check_parameter(&p, name)?;
    let stem = args.name.clone().unwrap_or_else(|| format!("sweep_{name}"));
    check_stem(&stem)?;
    check_out(&args.out)?;
    if p.meters.is_empty() {
        bail!(
            "{}: the board has no meters, so a sweep has nothing to read\n    hint: meter a variable (`meters: [(name: …, integrator: …)]`, see docs/patchboard.md), or look at its traces with `anacomp transient`",
            args.board.display()
        );
    }
    let st = Study {
        board: &b,
        sheet: s.as_ref(),
        objective: Objective::default_for(&p).map_err(anyhow::Error::msg)?,
    };
    let bar = progress(values.len() as u64);
    let evals = st.sweep(name, &values, &base, &|| bar.inc(1));
    bar.finish_and_clear();
    let (table, csv) = sweep_table(&p, name, &values, &evals);
    if args.json {
        out!(
            "{}",
            cli::json::sweep(
                &args.board,
                args.setting.pots.as_deref(),
                &p,
                name,
                &unit_of(&p, name),
                &base,
                &values,
                &evals,
                &st.objective,
                default_source(&p)
            )
        );
    } else {
        out_raw!("{table}");
    }
    let csv_path = args.out.join(format!("{stem}.csv"));
    output::write_atomic(&csv_path, csv.as_bytes())?;
    if !args.json {
        out!("wrote     {}", csv_path.display());
    }
    let subtitle = format!(
        "{}; fixed: {}",
        p.sheet.clone().unwrap_or_default(),
        fixed_text(&base, name)
    );
    let lines = [(
        format!("{name} varied; {}", fixed_text(&base, name)),
        values.as_slice(),
        evals.as_slice(),
    )];
    write_png(
        &args.out,
        &stem,
        &plots::sweep_chart(&p, name, &unit_of(&p, name), &lines, subtitle),
        args.json,
    )?;
    Ok(ExitCode::SUCCESS)
}

fn fixed_text(sets: &[(String, f64)], except: &str) -> String {
    let v: Vec<String> = sets
        .iter()
        .filter(|(n, _)| n != except)
        .map(|(n, v)| format!("{n} = {}", exact(*v)))
        .collect();
    if v.is_empty() {
        "other gains as on the sheet".into()
    } else {
        v.join(", ")
    }
}

/// A progress bar on a terminal for long work; hidden otherwise.
/// A spinner with a message on stderr while long work runs (only on a
/// terminal; nothing otherwise).
fn spinner(message: &str) -> indicatif::ProgressBar {
    use std::io::IsTerminal;
    if !std::io::stderr().is_terminal() {
        return indicatif::ProgressBar::hidden();
    }
    let bar = indicatif::ProgressBar::new_spinner();
    bar.set_message(message.to_string());
    bar.enable_steady_tick(std::time::Duration::from_millis(120));
    bar
}

fn progress(len: u64) -> indicatif::ProgressBar {
    use std::io::IsTerminal;
    if len < 20 || !std::io::stderr().is_terminal() {
        return indicatif::ProgressBar::hidden();
    }
    let bar = indicatif::ProgressBar::new(len);
    if let Ok(style) =
        indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} runs ({eta} left)")
    {
        bar.set_style(style);
    }
    bar
}

/// The terminal table and the CSV of a sweep.
fn sweep_table(
    p: &Program,
    name: &str,
    values: &[f64],
    evals: &[study::Evaluation],
) -> (String, String) {
    let mut head = vec![name.to_string(), "status".into()];
    for m in &p.meters {
        let v = &p.variables[m.variable];
        head.push(format!(
            "{}_mean_square_{}",
            v.name,
            plots::squared(&v.unit)
        ));
        head.push(format!("{}_machine_V2macsec", m.name));
    }
    for c in &p.criteria {
        head.push(c.name.clone());
        head.push(format!("{}_physical", c.name));
    }
    let mut csv = head.join(",") + "\n";
    let mut table = format!("{:>12} {:<14}", name, "status");
    for m in &p.meters {
        table += &format!(" {:>14}", format!("∫e_{}²dτ", m.name.trim_end_matches('2')));
    }
    for c in &p.criteria {
        table += &format!(" {:>12}", c.name);
    }
    table += "\n          (the paper's machine readings ∫e² dτ, V²·macsec; criteria on them)\n";
    for (v, e) in values.iter().zip(evals) {
        // Numbers only for a valid point, and only finite ones.
        let ok = e.status == Status::Valid;
        let shown = |x: Option<&f64>| x.copied().filter(|_| ok).and_then(finite);
        let csv_cell = |x: Option<&f64>| shown(x).map_or(String::new(), exact);
        let table_cell = |x: Option<&f64>| match shown(x) {
            Some(x) => study::sig(x),
            None if ok => NO_READING.into(),
            None => "—".into(),
        };
        let mut row = vec![exact(*v), e.status.word()];
        table += &format!("{:>12} {:<14}", study::sig(*v), e.status.word());
        for i in 0..p.meters.len() {
            row.push(csv_cell(e.mean_squares.get(i)));
            row.push(csv_cell(e.machine.get(i)));
            table += &format!(" {:>14}", table_cell(e.machine.get(i)));
        }
        for j in 0..p.criteria.len() {
            let c = e.criteria.get(j);
            row.push(csv_cell(c.map(|c| &c.machine)));
            row.push(csv_cell(c.map(|c| &c.physical)));
            table += &format!(" {:>12}", table_cell(c.map(|c| &c.machine)));
        }
        if let Status::Unstable(m) = &e.status {
            table += &format!("  {}", eigenvalue(m, &p.time.problem_unit));
        }
        csv += &(row.join(",") + "\n");
        table += "\n";
    }
    (table, csv)
}

/// Parses `V1,V2,…`: finite numbers (a [`UsageError`] otherwise).
fn parse_list(text: &str) -> Result<Vec<f64>> {
    text.split(',')
        .map(|v| {
            parse_finite(v)
                .map_err(|why| UsageError(format!("--vary: `{v}` in `{text}`: {why}")).into())
        })
        .collect()
}

fn cmd_transient(args: &TransientArgs) -> Result<ExitCode> {
    let (name, list) = split_assignment(&args.vary, "--vary", "K3=0,3000")?;
    let values = parse_list(list)?;
    let (b, s) = load(&args.board, args.setting.pots.as_deref())?;
    // Every setting compiled and the time checked before anything runs.
    let mut settings = Vec::new();
    for v in &values {
        let mut sets = args.setting.set.clone();
        sets.retain(|(n, _)| n != name);
        sets.push((name.to_string(), *v));
        let p = compile(&b, s.as_ref(), &[], &sets, None)?;
        check_parameter(&p, name)?;
        let request = study::transient_request(&p, args.time)
            .map_err(|why| UsageError(format!("--time {}: {why}", exact(args.time))))?;
        args.time_axis.scale(&p.time)?;
        settings.push((*v, p, request));
    }
    let stem = args
        .name
        .clone()
        .unwrap_or_else(|| format!("transient_{name}"));
    check_stem(&stem)?;
    check_out(&args.out)?;
    let mut runs = Vec::new();
    let mut failed = 0;
    for (v, p, request) in &settings {
        let run = engine::run_with(p, request);
        // A transient is meant to run its whole time without settling: it
        // fails only by diverging or overloading.
        let (text, severity) = plots::banner(p, &run);
        let status = if severity == anacomp::render::Severity::Failure {
            failed += 1;
            text.trim_end_matches("; readings invalid").to_string()
        } else {
            format!(
                "ran to τ = {} macsecs, every amplifier inside ±{} V",
                study::sig(args.time),
                exact(p.reference)
            )
        };
        out!("{name} = {}: {status}", exact(*v));
        runs.push((
            format!("{name} = {} {}", exact(*v), unit_of(p, name)),
            run.trace,
        ));
    }
    let Some((_, p, _)) = settings.last() else {
        usage!("--vary {name}: give at least one value")
    };
    let subtitle = format!(
        "{}; {}",
        p.sheet.clone().unwrap_or_default(),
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
            "{failed} of {} runs failed (diverged or overloaded): their traces beyond ±{} V are clipped on the chart",
            settings.len(),
            exact(p.reference)
        );
        return Ok(ExitCode::from(EXIT_RUN));
    }
    Ok(ExitCode::SUCCESS)
}

/// Where a program's default objective comes from (see
/// [`Objective::default_for`]).
fn default_source(p: &Program) -> &'static str {
    if p.objective.is_some() {
        "the sheet's `objective`"
    } else if p.criteria.is_empty() {
        "the board's first meter (the sheet names no objective and has no criteria)"
    } else {
        "the sheet's first criterion (the sheet names no objective)"
    }
}

fn cmd_optimize(args: &OptimizeArgs) -> Result<ExitCode> {
    let (b, s) = load(&args.board, Some(&args.pots))?;
    let p = compile(&b, s.as_ref(), &[], &[], None)?;
    let ranges = Ranges::from_sheet(s.as_ref()).map_err(anyhow::Error::msg)?;
    let (objective, from) = match &args.objective {
        Some(name) => (
            Objective::resolve(&p, name)
                .map_err(|why| UsageError(format!("--objective {name}: {why}")))?,
            "--objective",
        ),
        None => (
            Objective::default_for(&p)
                .map_err(|why| anyhow::anyhow!("{}: {why}", args.pots.display()))?,
            default_source(&p),
        ),
    };
    let st = Study {
        board: &b,
        sheet: s.as_ref(),
        objective,
    };
    let bar = spinner(&format!(
        "minimising {}: the paper's procedure from each gain, then Nelder–Mead",
        st.objective.name()
    ));
    let opt = st.optimize(&ranges);
    bar.finish_and_clear();
    if args.json {
        out!(
            "{}",
            cli::json::optimize(&args.board, &args.pots, &p, &opt, from)
        );
    } else {
        let names = anacomp::compiler::objective_names(&p.criteria, &p.meters);
        out!("objective: {}", opt.objective.definition());
        out!(
            "  chosen by {from}; --objective NAME for another of: {}",
            names.join(", ")
        );
        out!("search ranges: {}\n", optimize::ranges_text(&ranges));
        out_raw!("{}", optimize::procedure_text(&opt));
        out!();
        out_raw!("{}", optimize::result_text(&opt));
    }
    if opt.procedure_best.is_none() {
        eprintln!(
            "error: {}: no setting in the search ranges settled without overload\n    hint: widen or move the sheet's `search` ranges, or check that the board is stable at K = 0",
            args.pots.display()
        );
        return Ok(ExitCode::from(EXIT_RUN));
    }
    Ok(ExitCode::SUCCESS)
}

fn cmd_check(args: &CheckArgs) -> Result<ExitCode> {
    let set = &args.panel.setting;
    let (b, s) = load(&args.board, set.pots.as_deref())?;
    let p = compile_panel(&b, s.as_ref(), &args.panel)?;
    let file = args.board.display();
    if p.meters.is_empty() {
        bail!(
            "{file}: the board has no meters, so there is nothing to check\n    hint: meter a variable (`meters: [(name: …, integrator: …)]`, see docs/patchboard.md), or look at its traces with `anacomp run`"
        );
    }
    if !args.no_plot {
        check_out(&args.out)?;
    }
    let bar = spinner("checking every meter three ways");
    let result = check::check(&p).map_err(anyhow::Error::new);
    bar.finish_and_clear();
    let result = result?;
    if args.json {
        out!(
            "{}",
            cli::json::check(&args.board, &p, &result, args.tolerance)
        );
    } else {
        out_raw!("{}", check::text(&p, &result, args.tolerance));
    }
    if !args.no_plot {
        let stem = args
            .board
            .file_stem()
            .map_or("board".into(), |s| s.to_string_lossy().into_owned());
        for (suffix, chart) in check::charts(&p, &result) {
            write_png(&args.out, &format!("{stem}_{suffix}"), &chart, args.json)?;
        }
    }
    match result.worst_difference() {
        Err(why) if !result.run_valid => {
            eprintln!(
                "error: {file}: {why}\n    hint: `anacomp run` on the same board says what stopped the run"
            );
            Ok(ExitCode::from(EXIT_RUN))
        }
        Err(why) => {
            eprintln!("error: {file}: the check failed: {why}");
            Ok(ExitCode::from(EXIT_CHECK))
        }
        Ok(worst) if worst > args.tolerance => {
            eprintln!(
                "error: {file}: the methods disagree by {worst:.2e}, more than the tolerance {:e}\n    hint: a smaller --step or a longer run brings RK4 closer; a large difference means the board is not what its equations say",
                args.tolerance
            );
            Ok(ExitCode::from(EXIT_CHECK))
        }
        Ok(_) => Ok(ExitCode::SUCCESS),
    }
}

fn cmd_reproduce(args: &ReproduceArgs) -> Result<ExitCode> {
    check_out(&args.out)?;
    if let Some(n) = args.threads {
        // Only fails if the pool exists already, which it cannot here.
        let _ = rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build_global();
    }
    let start = std::time::Instant::now();
    let runs0 = engine::runs_so_far();
    let bar = spinner("re-running the paper (sweeps, optimisations, checks, studies)");
    let repro = anacomp::report::reproduce(&args.boards).map_err(anyhow::Error::msg)?;
    bar.finish_and_clear();
    let seconds = start.elapsed().as_secs_f64();
    let runs = engine::runs_so_far() - runs0;
    let summary = anacomp::report::summary(runs, seconds, rayon::current_num_threads());
    let rendered: Vec<(String, Vec<u8>)> = {
        use rayon::prelude::*;
        repro
            .charts
            .par_iter()
            .map(|(stem, chart)| render::render_png(chart).map(|png| (stem.clone(), png)))
            .collect::<Result<_, _>>()
            .map_err(anyhow::Error::msg)?
    };
    for (stem, png) in &rendered {
        output::write_atomic(&args.out.join(format!("{stem}.png")), png)?;
    }
    let mut report = format!(
        "{}\n---\n\n*Computation: {summary} (PNG rendering not included).*\n\n| part | wall s | board runs |\n|---|---|---|\n",
        repro.markdown
    );
    for (part, secs, n) in &repro.timing {
        report += &format!("| {part} | {secs:.2} | {n} |\n");
    }
    let path = args.out.join("report.md");
    output::write_atomic(&path, report.as_bytes())?;
    out!("{summary}");
    out!(
        "wrote     {} and {} PNGs beside it",
        path.display(),
        rendered.len()
    );
    Ok(ExitCode::SUCCESS)
}

fn cmd_turbulence(args: &TurbulenceArgs) -> Result<ExitCode> {
    check_out(&args.out)?;
    let stem = args.name.clone().unwrap_or_else(|| {
        args.board
            .file_stem()
            .map_or("turbulence".into(), |s| s.to_string_lossy().into_owned())
    });
    check_stem(&stem)?;
    let set = &args.setting;
    let (b, s) = load(&args.board, set.pots.as_deref())?;
    let with = settings(s.as_ref(), &[], &set.set, None);
    let request = anacomp::turbulence::Request::new(args.duration, args.runs, args.seed);
    let bar = spinner("random-turbulence runs");
    let t = anacomp::turbulence::run(&b, &with, &request).map_err(|e| {
        let e = anyhow::Error::new(e);
        match e.downcast_ref::<anacomp::turbulence::TurbulenceError>() {
            Some(anacomp::turbulence::TurbulenceError::Request(_)) => {
                anyhow::Error::new(UsageError(format!("{e:#}")))
            }
            _ => e,
        }
    })?;
    bar.finish_and_clear();
    let gust =
        anacomp::turbulence::paired_gust(&args.board, set.pots.as_deref()).and_then(|(g, gs)| {
            let gb = board::load_board(&g).ok()?;
            let gs = match gs {
                Some(p) => Some(board::load_sheet(&p).ok()?),
                None => None,
            };
            anacomp::turbulence::gust_reference(&gb, &settings(gs.as_ref(), &[], &set.set, None))
                .ok()
        });
    out!("board     {}", t.program.title);
    out!(
        "runs      {} × {} macsecs from seed {}, averaged after {} macsecs ({} {} each)",
        t.runs,
        exact(t.duration),
        t.seed,
        present::sig(t.warm_up, 4),
        present::sig(t.averaged_problem_time(), 4),
        t.program.time.problem_unit
    );
    match &gust {
        Some(g) => out!(
            "gust      {} (exponential gust, by Etkin's theorem)",
            g.title
        ),
        None => out!("gust      no exponential-gust board pairs with this one"),
    }
    out!(
        "{:<8} {:>12} {:>27} {:>12} {:>12} {:>12}  exact held value",
        "meter",
        "mean square",
        "95 % interval (Student t)",
        "exact held",
        "gust RK4",
        "gust exact"
    );
    for (i, m) in t.meters.iter().enumerate() {
        let interval = m.ci95.map_or("one run: none".to_string(), |(lo, hi)| {
            format!("[{}, {}]", present::sig(lo, 5), present::sig(hi, 5))
        });
        let held = t.exact.as_ref().ok().map(|e| e.held[i]);
        let g = gust
            .as_ref()
            .and_then(|g| g.meters.iter().find(|x| x.name == m.name));
        let inside = match (m.ci95, held) {
            (Some((lo, hi)), Some(x)) if (lo..=hi).contains(&x) => "inside the interval",
            (Some(_), Some(_)) => "OUTSIDE the interval",
            _ => "",
        };
        out!(
            "{:<8} {:>12} {:>27} {:>12} {:>12} {:>12}  {inside}",
            m.name,
            present::sig(m.mean, 5),
            interval,
            reading(held),
            reading(g.map(|g| g.rk4).and_then(finite)),
            reading(g.map(|g| g.lyapunov))
        );
    }
    if let Err(e) = &t.exact {
        out!("exact     not available: {e}");
    }
    out!(
        "          (seeds {}…{}; a 95 % interval misses the true value one time in twenty, and a rerun whose seeds overlap these repeats those runs)",
        t.seed,
        t.seed + t.runs as u64 - 1
    );
    for (suffix, chart) in [
        ("strip", anacomp::turbulence::plots::strip_chart(&t)),
        (
            "convergence",
            anacomp::turbulence::plots::convergence_chart(&t),
        ),
    ] {
        write_png(&args.out, &format!("{stem}_{suffix}"), &chart, false)?;
    }
    Ok(ExitCode::SUCCESS)
}

fn cmd_gusts(args: &GustsArgs) -> Result<ExitCode> {
    check_out(&args.out)?;
    let bar = spinner("ramp-gust runs");
    let study = anacomp::gusts::study(&args.boards, &anacomp::gusts::rae_lengths())
        .map_err(anyhow::Error::msg)?;
    bar.finish_and_clear();
    out_raw!("{}", anacomp::gusts::table(&study));
    write_png(&args.out, "gusts", &anacomp::gusts::chart(&study), false)?;
    Ok(ExitCode::SUCCESS)
}

/// Whether a machine profile keeps the meters from settling: offsets,
/// drifts or leaks.
fn drifts(profile: &Profile) -> bool {
    profile.amplifier_offset.is_some()
        || profile.integrator_drift.is_some()
        || profile.integrator_leak.is_some()
}

/// A run chart's title: the board and sheet files, and the parameter and
/// pot values the command line gives on top of the sheet.
fn run_title(p: &Program, args: &RunArgs) -> String {
    let file = |path: &Path| {
        path.file_name()
            .map_or(String::new(), |f| f.to_string_lossy().into_owned())
    };
    let mut parts = vec![file(&args.board)];
    if let Some(s) = &args.panel.setting.pots {
        parts.push(file(s));
    }
    for (k, v) in args.panel.setting.set.iter().chain(&args.panel.pot) {
        parts.push(format!("{k} = {}", exact(*v)));
    }
    if let Some(m) = args.panel.machine {
        parts.push(
            format!("machine {m:?}")
                .replace("M1960", "1960")
                .to_lowercase(),
        );
    }
    format!("{} — {}", p.title, parts.join(" · "))
}

/// A run as one JSON object (the schema README documents): the board, the
/// stop, the overloads, each meter's reading and physical value, the
/// criteria. A value that cannot be computed is `null`, never NaN.
fn run_json(p: &Program, path: &Path, run: &Run, readings: &[Reading], valid: bool) -> String {
    use serde_json::{Value, json};
    let num = |v: f64| if v.is_finite() { json!(v) } else { Value::Null };
    let stop = match run.stop {
        Stop::Settled { at } => json!({"kind": "settled", "at_macsecs": at}),
        Stop::TimeLimit { at } => json!({"kind": "time_limit", "at_macsecs": at}),
        Stop::Diverged {
            at,
            component,
            value,
        } => json!({
            "kind": "diverged",
            "at_macsecs": at,
            "component": p.components[component].name,
            "volts": num(value),
        }),
    };
    let overloads: Vec<Value> = run
        .overloads
        .iter()
        .map(|o| {
            json!({
                "component": p.components[o.component].name,
                "first_at_macsecs": o.first_at,
                "peak_volts": num(o.peak),
                "peak_at_macsecs": o.peak_at,
            })
        })
        .collect();
    let meters: Vec<Value> = readings
        .iter()
        .map(|r| {
            json!({
                "name": r.meter,
                "volts": num(r.volts),
                "variable": r.variable,
                "unit": r.unit,
                "integral_square": if valid { r.integral_square.map_or(Value::Null, num) } else { Value::Null },
                "integral_square_unit": r.result_unit,
            })
        })
        .collect();
    let squares: Vec<f64> = readings
        .iter()
        .map(|r| r.integral_square.unwrap_or(f64::NAN))
        .collect();
    let machine = bookkeeping::machine_readings(p, &squares);
    let criteria: Vec<Value> = bookkeeping::criteria(p, &machine, &squares)
        .into_iter()
        .map(|c| {
            json!({
                "name": c.name,
                "machine": if valid { num(c.machine) } else { Value::Null },
                "physical": if valid { num(c.physical) } else { Value::Null },
            })
        })
        .collect();
    json!({
        "schema": "anacomp-run-1",
        "board": path.display().to_string(),
        "title": p.title,
        "sheet": p.sheet,
        "valid": valid,
        "stop": stop,
        "steps": run.stats.steps,
        "overloads": overloads,
        "meters": meters,
        "criteria": criteria,
    })
    .to_string()
}
