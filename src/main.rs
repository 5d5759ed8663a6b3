//! The `anacomp` command line: argument definitions and glue over the
//! library. No numerics live here.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Result, bail};
use clap::{Args, Parser, Subcommand};

use anacomp::board::{self, LoadedBoard, LoadedSheet};
use anacomp::bookkeeping::{self, Reading};
use anacomp::check;
use anacomp::compiler::{self, Settings};
use anacomp::engine::{self, Run, RunOptions, RunRequest, Stop};
use anacomp::output;
use anacomp::plots;
use anacomp::program::Program;
use anacomp::render;
use anacomp::sheet;
use anacomp::study::{self, Ranges, Status, Study, sig};

/// Where the shipped boards live.
const BOARDS: &str = "patchboards";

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
}

#[derive(Args, Debug, Clone)]
struct ReproduceArgs {
    /// Directory with the shipped boards.
    #[arg(long, default_value = "patchboards")]
    boards: PathBuf,
    /// Directory for report.md and its PNGs.
    #[arg(long, default_value = "out")]
    out: PathBuf,
    /// Worker threads (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
}

#[derive(Args, Debug)]
struct SweepArgs {
    /// Patchboard file (RON).
    board: PathBuf,
    #[command(flatten)]
    pots: PotArgs,
    /// The parameter and its range, e.g. --vary K1=-0.1:1:0.02.
    #[arg(long, value_name = "NAME=FROM:TO:STEP")]
    vary: String,
    /// Directory for the CSV and PNG.
    #[arg(long, default_value = "out")]
    out: PathBuf,
    /// File stem for the outputs (default: sweep_NAME).
    #[arg(long)]
    name: Option<String>,
}

#[derive(Args, Debug)]
struct TransientArgs {
    /// Patchboard file (RON).
    board: PathBuf,
    #[command(flatten)]
    pots: PotArgs,
    /// The parameter and its values, e.g. --vary K3=0,3000.
    #[arg(long, value_name = "NAME=V1,V2,…")]
    vary: String,
    /// Directory for the PNG.
    #[arg(long, default_value = "out")]
    out: PathBuf,
    /// File stem for the PNG (default: transient_NAME).
    #[arg(long)]
    name: Option<String>,
    /// Machine time to show, macsecs.
    #[arg(long, default_value_t = 30.0)]
    time: f64,
}

#[derive(Args, Debug)]
struct OptimizeArgs {
    /// Patchboard file (RON).
    board: PathBuf,
    #[command(flatten)]
    pots: PotArgs,
}

#[derive(Args, Debug)]
struct CheckArgs {
    /// Patchboard file (RON).
    board: PathBuf,
    #[command(flatten)]
    pots: PotArgs,
    /// Largest relative difference allowed between the methods.
    #[arg(long, default_value_t = 1e-6)]
    tolerance: f64,
    /// Directory for the PNGs.
    #[arg(long, default_value = "out")]
    out: PathBuf,
    /// Do not draw the PNGs.
    #[arg(long)]
    no_plot: bool,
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
            profile: None,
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
        Some(Command::Sweep(args)) => cmd_sweep(&args),
        Some(Command::Transient(args)) => cmd_transient(&args),
        Some(Command::Optimize(args)) => cmd_optimize(&args),
        Some(Command::Check(args)) => cmd_check(&args),
        Some(Command::Reproduce(args)) => cmd_reproduce(&args),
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
            ExitCode::FAILURE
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
    Ok(ExitCode::SUCCESS)
}

fn cmd_run(args: &RunArgs) -> Result<ExitCode> {
    let (b, s) = load(&args.board, &args.pots)?;
    let program = compile(&b, s.as_ref(), &args.pots)?;
    let mut request = RunRequest::new(&program);
    if let Some(h) = args.step {
        if !(h > 0.0 && h.is_finite()) {
            bail!("--step {h} must be a positive number of macsecs");
        }
        request.options.step = h;
    }
    if let Some(t) = args.max_time {
        if !(t > request.options.step && t.is_finite()) {
            bail!(
                "--max-time {t} must be longer than one step ({} macsecs)",
                request.options.step
            );
        }
        request.options.max_time = t;
    }
    request.options.check().map_err(anyhow::Error::msg)?;
    let options = &request.options;
    let run = engine::run_with(&program, &request);
    let readings = bookkeeping::readings(&program, &run.meters);
    print_run(
        &program,
        options,
        &args.board,
        &run,
        &readings,
        args.explain,
    )?;
    let stem = args
        .board
        .file_stem()
        .map_or("board".into(), |s| s.to_string_lossy().into_owned());
    let mut written = Vec::new();
    if !args.no_plot || args.csv {
        output::ensure_dir(&args.out)?;
    }
    if !args.no_plot {
        let chart = render::trace_chart(&program, &run.trace, settings_line(&program, options));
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
        out!("wrote     {}", w.display());
    }
    if complete(&program, &run) {
        Ok(ExitCode::SUCCESS)
    } else {
        eprintln!(
            "error: {}",
            invalid_reason(&program, options, &args.board, &run)
        );
        Ok(ExitCode::from(3))
    }
}

/// Whether a board runs for its whole `max_time` rather than until its
/// meters settle: one with no meters has nothing to settle, and the meters
/// of one driven by a time-dependent source (a noise generator) grow with
/// the run, so their readings are over its length.
fn runs_full_length(p: &Program) -> bool {
    p.meters.is_empty() || p.nonlinear().any(|(_, op, _)| op.depends_on_time())
}

/// Whether a run ended as its board means to end, with nothing overloaded:
/// settled, or at the longest run for a board that runs its full length.
fn complete(p: &Program, run: &Run) -> bool {
    run.is_valid()
        || (matches!(run.stop, Stop::TimeLimit { .. })
            && run.overloads.is_empty()
            && runs_full_length(p))
}

/// One line naming the board's pot settings, for plot subtitles.
fn settings_line(p: &Program, options: &RunOptions) -> String {
    let pots: Vec<String> = p
        .pots
        .iter()
        .map(|(n, v, _)| format!("{n}={v:.4}"))
        .collect();
    format!("pots: {}   step {} macsec", pots.join(" "), options.step)
}

fn print_run(
    p: &Program,
    options: &RunOptions,
    path: &Path,
    run: &Run,
    readings: &[Reading],
    explain: bool,
) -> Result<()> {
    out!("board     {} ({})", p.title, path.display());
    if let Some(sheet) = &p.sheet {
        out!("sheet     {sheet}");
    }
    out!("settings  {}", settings_line(p, options));
    if !p.parameters.is_empty() {
        let params: Vec<String> = p
            .parameters
            .iter()
            .map(|q| format!("{} = {} {}", q.name, q.value, q.unit))
            .collect();
        out!("params    {}", params.join(", "));
    }
    // Stability from the eigenvalues, before trusting the run.
    let st = anacomp::linear::Stability::of(p);
    match st.unstable_mode() {
        Some(m) => out!(
            "stability UNSTABLE (eigenvalues{}): mode λ = {:.5} ± {:.5}i per {}, ω = {:.5} rad/{}, ζ = {:.4}",
            st.qualifier(),
            m.lambda.re,
            m.lambda.im,
            p.time.problem_unit,
            m.omega,
            p.time.problem_unit,
            m.zeta
        ),
        None => out!(
            "stability stable{}: every mode decays (least damped: {})",
            st.qualifier(),
            st.model.modes().first().map_or("none".into(), |m| format!(
                "λ = {:.5} ± {:.5}i per {}",
                m.lambda.re, m.lambda.im, p.time.problem_unit
            ))
        ),
    }
    let stop = match run.stop {
        Stop::Settled { at } => format!("settled at τ = {at:.2} macsecs (HOLD)"),
        Stop::TimeLimit { at } if runs_full_length(p) => {
            format!("ran its full length to τ = {at:.2} macsecs (HOLD)")
        }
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
    out!(
        "run       {stop}; {} steps of {} macsec, {} evaluations",
        run.stats.steps,
        options.step,
        run.stats.evaluations
    );
    if run.overloads.is_empty() {
        out!("overload  none (all amplifiers within ±{} V)", p.reference);
    } else {
        const SHOWN: usize = 5;
        for o in run.overloads.iter().take(SHOWN) {
            out!(
                "OVERLOAD  {} first at τ = {:.3} macsecs, peak {:.2} V at τ = {:.3}",
                p.components[o.component].name,
                o.first_at,
                o.peak,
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
    let valid = complete(p, run);
    for r in readings {
        // An invalid run's volts are shown (the voltmeter reads something);
        // its physical values are not.
        let value = match (valid, r.integral_square) {
            (true, Some(v)) => format!("{v:.9}"),
            (false, _) => "invalid".to_string(),
            (true, None) => "—".to_string(),
        };
        out!(
            "{:<10} {:>14.9}  {:<10} {:>16}  {}",
            r.meter,
            r.volts,
            r.variable,
            value,
            r.result_unit
        );
    }
    if !readings.is_empty() {
        if runs_full_length(p) {
            out!(
                "          (∫ y² dt over the run's {} {} of problem time; divided by it, the mean square of y)",
                run.time * p.time.problem_per_macsec,
                p.time.problem_unit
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
            out!(
                "criterion {} ({}) = {:.6} from the readings ∫e²dτ; physical r = {:.6e}",
                c.name,
                c.source,
                v.machine,
                v.physical
            );
        }
    }
    let init = bookkeeping::initial_values(p);
    if !init.is_empty() {
        let v: Vec<String> = init
            .iter()
            .map(|(n, u, v)| format!("{n} = {v:.4e} {u}"))
            .collect();
        out!("at 0+     {}", v.join(", "));
    }
    if explain {
        for r in readings {
            out!("explain   {} = {:.9} V", r.meter, r.volts);
            for f in &r.factors {
                out!("            × {:<14.9} {}", f.value, f.what);
            }
            if let Some(v) = r.integral_square {
                out!("            = {v:.9} {}", r.result_unit);
            }
        }
    }
    Ok(())
}

fn invalid_reason(p: &Program, options: &RunOptions, path: &Path, run: &Run) -> String {
    let file = path.display();
    match run.stop {
        Stop::Diverged { component, .. } => {
            let mode = anacomp::linear::Stability::of(p).unstable_mode();
            match mode {
                Some(m) => format!(
                    "{file}: `{}`: the board diverged; the readings mean nothing.\n    hint: the setting is unstable: mode λ = {:.5} ± {:.5}i per {} grows; change the gains",
                    p.components[component].name, m.lambda.re, m.lambda.im, p.time.problem_unit
                ),
                None => format!(
                    "{file}: `{}`: the board diverged; the readings mean nothing.\n    hint: check the gains, or rescale so the amplifier stays within ±{} V",
                    p.components[component].name, p.reference
                ),
            }
        }
        Stop::TimeLimit { .. } => format!(
            "{file}: the meters did not settle within {} macsecs.\n    hint: lengthen machine.max_time or --max-time, or check that the board is stable",
            options.max_time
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

/// Splits `NAME=REST`.
fn split_assignment<'s>(s: &'s str, flag: &str, example: &str) -> Result<(&'s str, &'s str)> {
    s.split_once('=')
        .map(|(a, b)| (a.trim(), b.trim()))
        .ok_or_else(|| anyhow::anyhow!("{flag} `{s}` is not NAME=…, e.g. {flag} {example}"))
}

/// Writes a chart as PNG into `dir/stem.png` and says so.
fn write_png(dir: &Path, stem: &str, chart: &anacomp::render::Chart) -> Result<PathBuf> {
    output::ensure_dir(dir)?;
    let png = render::render_png(chart).map_err(anyhow::Error::msg)?;
    let path = dir.join(format!("{stem}.png"));
    output::write_atomic(&path, &png)?;
    out!("wrote     {}", path.display());
    Ok(path)
}

fn unit_of(p: &Program, name: &str) -> String {
    p.parameters
        .iter()
        .find(|q| q.name == name)
        .map_or(String::new(), |q| q.unit.clone())
}

fn cmd_sweep(args: &SweepArgs) -> Result<ExitCode> {
    let (b, s) = load(&args.board, &args.pots)?;
    let (name, range) = split_assignment(&args.vary, "--vary", "K1=-0.1:1:0.02")?;
    let values = study::parse_range(range).map_err(anyhow::Error::msg)?;
    let st = Study {
        board: &b,
        sheet: s.as_ref(),
        objective: study::Objective::Criterion0,
    };
    let base = args.pots.set.clone();
    let p = st.program(&base).map_err(anyhow::Error::msg)?;
    if !p.parameters.iter().any(|q| q.name == name) {
        bail!(
            "--vary {name}: not a parameter of this board (the parameters are: {})",
            p.parameters
                .iter()
                .map(|q| q.name.as_str())
                .collect::<Vec<_>>()
                .join(", ")
        );
    }
    let bar = progress(values.len() as u64);
    let evals = st.sweep(name, &values, &base, &|| bar.inc(1));
    bar.finish_and_clear();
    let stem = args.name.clone().unwrap_or_else(|| format!("sweep_{name}"));
    let (table, csv) = sweep_table(&p, name, &values, &evals);
    out_raw!("{table}");
    output::ensure_dir(&args.out)?;
    let csv_path = args.out.join(format!("{stem}.csv"));
    output::write_atomic(&csv_path, csv.as_bytes())?;
    out!("wrote     {}", csv_path.display());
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
    )?;
    Ok(ExitCode::SUCCESS)
}

fn fixed_text(sets: &[(String, f64)], except: &str) -> String {
    let v: Vec<String> = sets
        .iter()
        .filter(|(n, _)| n != except)
        .map(|(n, v)| format!("{n} = {v}"))
        .collect();
    if v.is_empty() {
        "other gains as on the sheet".into()
    } else {
        v.join(", ")
    }
}

/// A progress bar on a terminal for long work; hidden otherwise.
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
        table += &format!(" {:>14}", format!("∫{}²dτ", m.name.trim_end_matches('2')));
    }
    for c in &p.criteria {
        table += &format!(" {:>12}", c.name);
    }
    table += "\n";
    for (v, e) in values.iter().zip(evals) {
        let ok = e.status == Status::Valid;
        let mut row = vec![format!("{v}"), e.status.word()];
        table += &format!("{:>12} {:<14}", sig(*v), e.status.word());
        for i in 0..p.meters.len() {
            let (ms, mach) = if ok {
                (e.mean_squares[i], e.machine[i])
            } else {
                (f64::NAN, f64::NAN)
            };
            row.push(if ok { format!("{ms}") } else { String::new() });
            row.push(if ok { format!("{mach}") } else { String::new() });
            table += &if ok {
                format!(" {:>14}", sig(mach))
            } else {
                format!(" {:>14}", "—")
            };
        }
        for c in &e.criteria {
            row.push(if ok {
                format!("{}", c.machine)
            } else {
                String::new()
            });
            row.push(if ok {
                format!("{}", c.physical)
            } else {
                String::new()
            });
            table += &if ok {
                format!(" {:>12}", sig(c.machine))
            } else {
                format!(" {:>12}", "—")
            };
        }
        if !ok && e.criteria.is_empty() {
            for _ in &p.criteria {
                row.push(String::new());
                row.push(String::new());
                table += &format!(" {:>12}", "—");
            }
        }
        if let Status::Unstable(m) = &e.status {
            table += &format!(
                "  λ = {:.4} ± {:.4}i per {}",
                m.lambda.re, m.lambda.im, p.time.problem_unit
            );
        }
        csv += &(row.join(",") + "\n");
        table += "\n";
    }
    (table, csv)
}

fn parse_list(text: &str) -> Result<Vec<f64>> {
    text.split(',')
        .map(|v| {
            v.trim()
                .parse::<f64>()
                .map_err(|_| anyhow::anyhow!("`{v}` in `{text}` is not a number"))
        })
        .collect()
}

fn cmd_transient(args: &TransientArgs) -> Result<ExitCode> {
    let (b, s) = load(&args.board, &args.pots)?;
    let (name, list) = split_assignment(&args.vary, "--vary", "K3=0,3000")?;
    let values = parse_list(list)?;
    let st = Study {
        board: &b,
        sheet: s.as_ref(),
        objective: study::Objective::Criterion0,
    };
    let mut runs = Vec::new();
    let mut last = None;
    for v in &values {
        let mut sets = args.pots.set.clone();
        sets.push((name.to_string(), *v));
        let (p, run) = st.transient(&sets, args.time).map_err(anyhow::Error::msg)?;
        out!(
            "{name} = {v}: {}",
            match run.stop {
                Stop::Diverged { at, .. } => format!("diverged at τ = {at:.2}"),
                _ => "ran".into(),
            }
        );
        runs.push((format!("{name} = {v} {}", unit_of(&p, name)), run.trace));
        last = Some(p);
    }
    let Some(p) = last else {
        bail!("--vary {name}: give at least one value")
    };
    let subtitle = format!(
        "{}; {}",
        p.sheet.clone().unwrap_or_default(),
        fixed_text(&args.pots.set, name)
    );
    let stem = args
        .name
        .clone()
        .unwrap_or_else(|| format!("transient_{name}"));
    write_png(
        &args.out,
        &stem,
        &plots::transient_chart(&p, &runs, subtitle),
    )?;
    Ok(ExitCode::SUCCESS)
}

fn cmd_optimize(args: &OptimizeArgs) -> Result<ExitCode> {
    let (b, s) = load(&args.board, &args.pots)?;
    let st = Study {
        board: &b,
        sheet: s.as_ref(),
        objective: study::Objective::Criterion0,
    };
    let ranges = Ranges::from_sheet(s.as_ref()).map_err(anyhow::Error::msg)?;
    let p = st.program(&[]).map_err(anyhow::Error::msg)?;
    let crit = p
        .criteria
        .first()
        .map_or("R".to_string(), |c| format!("{} ({})", c.name, c.source));
    let base = st.objective(&[0.0; 4]);
    out!(
        "minimising {crit}; K = 0 gives {}",
        base.map_or("no reading".into(), sig)
    );
    let mut best: Option<([f64; 4], f64)> = None;
    for start in 0..4 {
        out!(
            "\nthe paper's procedure (Sec. 3.3), starting from {}:",
            study::GAINS[start]
        );
        let (result, log) = st.paper_procedure(start, &ranges);
        for line in log {
            out!("  {line}");
        }
        if let Some((k, f)) = result {
            out!("  result: {}  {} = {}", gains_text(&k), crit, sig(f));
            if best.is_none_or(|b| f < b.1) {
                best = Some((k, f));
            }
        }
    }
    let Some((k0, f0)) = best else {
        bail!("no valid setting found in the search ranges")
    };
    let (k, f, evals) = st.nelder_mead(k0, &ranges, 400);
    out!(
        "\n{:<24} {:>10} {:>10} {:>10} {:>10} {:>12} {:>10}",
        "",
        "K1",
        "K2",
        "K3",
        "K4",
        crit.split(' ').next().unwrap_or("R"),
        "reduction"
    );
    for (label, kk, ff) in [("paper's procedure", k0, f0), ("Nelder–Mead", k, f)] {
        let red = base.map_or(String::new(), |b0| {
            format!("{:.1} %", 100.0 * (1.0 - ff / b0))
        });
        out!(
            "{label:<24} {:>10} {:>10} {:>10} {:>10} {:>12} {:>10}",
            sig(kk[0]),
            sig(kk[1]),
            sig(kk[2]),
            sig(kk[3]),
            sig(ff),
            red
        );
    }
    out!(
        "(Nelder–Mead: {evals} evaluations from the procedure's best; unstable or overloaded settings count as +∞)"
    );
    Ok(ExitCode::SUCCESS)
}

fn gains_text(k: &[f64; 4]) -> String {
    study::GAINS
        .iter()
        .zip(k)
        .map(|(n, v)| format!("{n} = {}", sig(*v)))
        .collect::<Vec<_>>()
        .join(", ")
}

fn cmd_check(args: &CheckArgs) -> Result<ExitCode> {
    let (b, s) = load(&args.board, &args.pots)?;
    let p = compile(&b, s.as_ref(), &args.pots)?;
    let result = check::check(&p).map_err(anyhow::Error::new)?;
    out_raw!("{}", check::text(&p, &result, args.tolerance));
    if !args.no_plot {
        let stem = args
            .board
            .file_stem()
            .map_or("board".into(), |s| s.to_string_lossy().into_owned());
        for (suffix, chart) in check::charts(&p, &result) {
            write_png(&args.out, &format!("{stem}_{suffix}"), &chart)?;
        }
    }
    if result.worst_difference() > args.tolerance {
        eprintln!(
            "error: the methods disagree by {:.2e}, more than the tolerance {:e}\n    hint: a smaller --step or a longer run brings RK4 closer; a large difference means the board is not what its equations say",
            result.worst_difference(),
            args.tolerance
        );
        return Ok(ExitCode::from(4));
    }
    Ok(ExitCode::SUCCESS)
}

fn cmd_reproduce(args: &ReproduceArgs) -> Result<ExitCode> {
    if let Some(n) = args.threads {
        // Only fails if the pool exists already, which it cannot here.
        let _ = rayon::ThreadPoolBuilder::new()
            .num_threads(n.max(1))
            .build_global();
    }
    let start = std::time::Instant::now();
    let runs0 = engine::runs_so_far();
    let repro = anacomp::report::reproduce(&args.boards).map_err(anyhow::Error::msg)?;
    let seconds = start.elapsed().as_secs_f64();
    let runs = engine::runs_so_far() - runs0;
    let summary = anacomp::report::summary(runs, seconds, rayon::current_num_threads());
    output::ensure_dir(&args.out)?;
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
