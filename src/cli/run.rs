//! `anacomp run BOARD`: run a board until its meters settle (or its full
//! length), print the readout ([`anacomp::present::readout::run_text`], or the JSON
//! with `--json`), compare with an earlier run (`--compare`), and write the
//! strip chart and, with `--csv`, the trace and readings CSVs. Exit 3 when
//! the run did not end as its board means to. `--watch` is
//! [`super::watch`].

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::Result;
use clap::Args;

use anacomp::machine::board::{LoadedBoard, LoadedSheet};
use anacomp::machine::bookkeeping::{self, Reading};
use anacomp::machine::engine::Run;
use anacomp::machine::engine::{self, RunPlan, RunRequest};
use anacomp::machine::setup::Compiled;
use anacomp::output;
use anacomp::present::plots::{self, XyUnits};
use anacomp::present::provenance::Provenance;
use anacomp::present::record::{self, Record};
use anacomp::present::render;
use anacomp::present::{self, exact};
use anacomp::present::{json, readout};
use anacomp::study::measure::{Channel, Measure};
use anacomp::study::{self, Outcome};

use super::args::MachineSetting;
use super::args::{PanelArgs, TimeAxisArg, parse_macsecs};
use super::common::{
    EXIT_RUN, UsageError, check_out, compile, compile_panel, load, out, out_raw, usage,
};

/// The arguments of `anacomp run`.
#[derive(Args, Debug)]
pub struct RunArgs {
    /// Patchboard file (RON).
    pub board: PathBuf,
    #[command(flatten)]
    pub panel: PanelArgs,
    /// Directory for the PNG (and CSV) files.
    #[arg(long, default_value = "out")]
    pub out: PathBuf,
    /// Also write the recorder trace as CSV.
    #[arg(long)]
    pub csv: bool,
    /// Do not draw the PNG trace.
    #[arg(long)]
    pub no_plot: bool,
    /// Show the chain of factors from each meter's volts to physical units.
    #[arg(long)]
    pub explain: bool,
    /// Override the board's RK4 step (macsecs; at least 1e-6).
    #[arg(long, value_name = "MACSECS", value_parser = parse_macsecs, allow_negative_numbers = true)]
    pub step: Option<f64>,
    /// Override the board's longest run (macsecs; at least one step).
    #[arg(long, value_name = "MACSECS", value_parser = parse_macsecs, allow_negative_numbers = true)]
    pub max_time: Option<f64>,
    /// File stem of the PNG and CSVs, a plain file name (default: the
    /// board's and sheet's stems and the settings given, e.g.
    /// airplane-cruise-K3=250).
    #[arg(long)]
    pub name: Option<String>,
    /// A run written with --csv to compare with: its traces are overlaid on
    /// the chart and the differences of the readings printed (reads
    /// OTHER.csv and OTHER.readings.csv).
    #[arg(long, value_name = "OTHER.csv")]
    pub compare: Option<PathBuf>,
    /// Print the run as one JSON object (schema in README) instead of the
    /// text; files are still written, silently.
    #[arg(long, conflicts_with_all = ["watch", "compare", "explain"])]
    pub json: bool,
    /// Rerun whenever the board, its parts or the sheet change on disk,
    /// until interrupted.
    #[arg(long)]
    pub watch: bool,
    /// For testing: with --watch, stop after this many reruns.
    #[arg(long, value_name = "N", requires = "watch")]
    pub watch_max: Option<u64>,
    /// Rerun at half the step and print how much each reading (each
    /// recorded channel's final value, on a board without meters) moved.
    #[arg(long, conflicts_with = "json")]
    pub step_check: bool,
    #[command(flatten)]
    pub time_axis: TimeAxisArg,
    /// Draw channel Y against channel X on the X–Y plotter, e.g. --xy X:V
    /// (components or variables; repeatable): one PNG per pair,
    /// STEM.xy-X-V.png.
    #[arg(long, value_name = "X:Y")]
    pub xy: Vec<String>,
    /// The X–Y plots' axes: machine volts, or the variables' own units
    /// (`physical`) where the board declares a variable at the channel.
    #[arg(long, value_enum, default_value = "volts")]
    pub units: UnitsArg,
    /// Print a measure of a channel, e.g. --measure "peak(x)" (peak, at,
    /// final, rms, cross, period; see docs/patchboard.md; repeatable).
    #[arg(long, value_name = "MEASURE")]
    pub measure: Vec<String>,
}

/// The units of the X–Y plots' axes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum UnitsArg {
    /// Machine volts.
    Volts,
    /// The variables' units.
    Physical,
}

/// Runs the board once: prints, writes, and exits 3 if the run is invalid.
pub fn run(args: &RunArgs) -> Result<ExitCode> {
    let set = &args.panel.setting;
    let (b, s) = load(&args.board, set.pots.as_deref())?;
    let program = compile_panel(&b, s.as_ref(), &args.panel)?;
    let axis = args.time_axis.scale(&program.time)?;
    let request = request_for(args, &b, s.as_ref(), &program)?;
    let stem = output_stem(args, &program)?;
    let other = super::compare::other(args)?;
    let extra = Extra::of(args, &program, (&b, s.as_ref()))?;
    let options = &request.options;
    let (run, full) = extra.run(&program, &request);
    let outcome = Outcome::of(&program, &run);
    let readings = bookkeeping::readings(&program, &run.meters);
    let valid = outcome.valid();
    let provenance = Provenance::of(&program, &args.board, set.pots.as_deref());
    print_run(
        args,
        (&program, &request, &extra),
        (&run, &full, &outcome),
        (&readings, &provenance),
    )?;
    if args.step_check {
        out_raw!("{}", step_check(&program, &request, (&run, &outcome)));
    }
    let record = Record::of_run("this run", &program, &run).with_provenance(provenance.clone());
    if let (Some(o), Some(path)) = (&other, &args.compare) {
        out_raw!("{}", super::compare::text(&record, o, path));
    }
    let mut written = Vec::new();
    if !args.no_plot {
        let title = (
            run_title(&program, args),
            readout::chart_settings_line(&program, options),
        );
        let mut chart = plots::run_chart(
            &program,
            (&run, &outcome),
            &readings,
            title.0.clone(),
            title.1.clone(),
        );
        if let Some(o) = &other {
            record::overlay(&mut chart, &record.traces.names, &o.traces, &o.label);
        }
        let png = render::render_png(&axis.applied(chart)).map_err(anyhow::Error::msg)?;
        let path = args.out.join(format!("{stem}.png"));
        output::write_atomic(&path, &png)?;
        written.push(path);
        written.extend(extra.plots(args, &program, (&full, &outcome), title, &stem)?);
    }
    if args.csv {
        let path = args.out.join(format!("{stem}.csv"));
        written.extend(write_csv(&path, &program, &run, &record)?);
    }
    for w in written.iter().filter(|_| !args.json) {
        out!("wrote     {}", w.display());
    }
    if valid {
        Ok(ExitCode::SUCCESS)
    } else {
        eprintln!(
            "error: {}",
            readout::invalid_reason(&program, options, &args.board, &outcome)
        );
        Ok(ExitCode::from(EXIT_RUN))
    }
}

/// Prints the run: its JSON view with `--json`, else the readout with the
/// peak table and the measures (`extra`'s).
fn print_run(
    args: &RunArgs,
    (program, request, extra): (&Compiled, &RunRequest, &Extra),
    (run, full, outcome): (&Run, &Run, &Outcome),
    (readings, provenance): (&[Reading], &Provenance),
) -> Result<()> {
    if args.json {
        let view = json::run(program, provenance, (run, outcome), readings)
            .with_peaks(program, &full.trace)
            .with_measures(&extra.measures, &extra.values(program, request));
        out!("{}", serde_json::to_string(&view)?);
    } else {
        let text = readout::run_text(
            program,
            &request.options,
            &args.board,
            (run, outcome),
            readings,
            args.explain,
        );
        out_raw!("{text}{}", extra.text(program, (full, outcome), request));
    }
    Ok(())
}

/// `--step-check`: the run at `request` rerun at half its step, and how far
/// each reading moved.
fn step_check(program: &Compiled, request: &RunRequest, this: (&Run, &Outcome)) -> String {
    let mut half = request.clone();
    half.options.step /= 2.0;
    let again = engine::run_with(program, &half);
    let again_outcome = Outcome::of(program, &again);
    readout::step_check_text(
        program,
        request.options.step,
        this,
        (&again, &again_outcome),
    )
}

/// The stem of the files written, checked with `--out`; empty when none
/// is (the output name only matters, and is only checked, if files are
/// written).
fn output_stem(args: &RunArgs, program: &Compiled) -> Result<String> {
    if args.no_plot && !args.csv {
        return Ok(String::new());
    }
    let stem = super::compare::stem(args, program)?;
    check_out(&args.out)?;
    Ok(stem)
}

/// Writes the trace CSV at `path` (its provenance first, as comments)
/// and the readings CSV beside it; returns both paths.
fn write_csv(
    path: &Path,
    program: &Compiled,
    run: &anacomp::machine::engine::Run,
    record: &Record,
) -> Result<[PathBuf; 2]> {
    let trace = render::trace_csv(program, &run.trace, record.provenance.as_ref());
    output::write_atomic(path, trace.as_bytes())?;
    let readings = record::readings_path(path);
    output::write_atomic(&readings, record.readings_csv().as_bytes())?;
    Ok([path.to_path_buf(), readings])
}

/// The run asked for: the board's request with the meters recorded, the
/// `--step` and `--max-time` given (checked), and the plan
/// ([`study::plan`]: a drifting machine is read when the ideal one
/// settles, which is said unless `--json`).
fn request_for(
    args: &RunArgs,
    b: &LoadedBoard,
    s: Option<&LoadedSheet>,
    program: &Compiled,
) -> Result<RunRequest> {
    let set = &args.panel.setting;
    let mut request = RunRequest::new(program);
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
    // reads it when the ideal machine's meters settle (unless the length
    // is given).
    if args.max_time.is_none() {
        request.plan = study::plan(program, request.options.step, || {
            compile(b, s, &args.panel.pot, &set.set, MachineSetting::default())
        })?;
    }
    if let (RunPlan::ReadAt(t), false) = (request.plan, args.json) {
        out!(
            "reading   at τ = {} macsecs, when the ideal machine's meters settle (this machine's offsets, drift and leak keep its meters moving)",
            present::show(t, present::Quantity::Time)
        );
    }
    Ok(request)
}

/// A run chart's title: the board and sheet files, and the parameter and
/// pot values the command line gives on top of the sheet.
fn run_title(p: &Compiled, args: &RunArgs) -> String {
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
    format!("{} — {}", p.setup.title, parts.join(" · "))
}

/// What `run` adds to the readout: every amplifier's peak, the X–Y plots
/// and the measures asked for.
struct Extra {
    /// The X–Y pairs, component indices.
    xy: Vec<(usize, usize)>,
    /// The measures.
    measures: Vec<Measure>,
}

impl Extra {
    /// The `--xy` pairs of `args`, the measures the board and sheet declare
    /// and the `--measure`s, resolved on `p` (a [`UsageError`] naming the
    /// one that is not there).
    fn of(
        args: &RunArgs,
        p: &Compiled,
        (b, s): (&LoadedBoard, Option<&LoadedSheet>),
    ) -> Result<Self> {
        let channel = |given: &str, flag: &str| {
            Channel::resolve(p, given.trim())
                .map(|c| c.component)
                .map_err(|why| UsageError(format!("{flag}: {why}")))
        };
        let mut xy = Vec::new();
        for pair in &args.xy {
            let Some((x, y)) = pair.split_once(':') else {
                usage!("--xy {pair}: give two channels as X:Y, e.g. --xy X:V");
            };
            let flag = format!("--xy {pair}");
            let pair = (channel(x, &flag)?, channel(y, &flag)?);
            if !xy.contains(&pair) {
                xy.push(pair);
            }
        }
        let mut measures = study::measure::declared(p, b, s)?;
        for text in &args.measure {
            let m = Measure::parse(p, text)
                .map_err(|why| UsageError(format!("--measure {text}: {why}")))?;
            measures.push(m);
        }
        Ok(Extra { xy, measures })
    }

    /// Runs `request` with every amplifier and the X–Y channels recorded
    /// too: the run as the board's recorder shows it, and the full one.
    fn run(&self, p: &Compiled, request: &RunRequest) -> (Run, Run) {
        let mut wide = request.clone();
        let amplifiers = p
            .components
            .iter()
            .enumerate()
            .filter(|(_, c)| c.amplifier || c.state.is_some())
            .map(|(i, _)| i);
        let pairs = self.xy.iter().flat_map(|&(x, y)| [x, y]);
        for c in amplifiers.chain(pairs) {
            if !wide.channels.contains(&c) {
                wide.channels.push(c);
            }
        }
        let full = engine::run_with(p, &wide);
        let mut shown = full.clone();
        shown.trace = full.trace.only(&request.channels);
        (shown, full)
    }

    /// The peak table and the measures' values (none shown for a run that
    /// is not valid).
    fn text(
        &self,
        p: &Compiled,
        (full, outcome): (&Run, &Outcome),
        request: &RunRequest,
    ) -> String {
        let mut text = readout::peak_text(p, &full.trace, request.options.record_interval);
        if self.measures.is_empty() {
            return text;
        }
        let values = self.values(p, request);
        text += &readout::measure_text(&self.measures, &values, outcome.valid());
        text
    }

    /// The measures' values, each on its own recording of the run
    /// `request` asks for (none where there are no measures).
    fn values(&self, p: &Compiled, request: &RunRequest) -> Vec<Option<f64>> {
        if self.measures.is_empty() {
            return Vec::new();
        }
        study::measure::measure(p, request, &self.measures)
    }

    /// Writes one X–Y plot per pair; returns the paths written.
    fn plots(
        &self,
        args: &RunArgs,
        p: &Compiled,
        (full, outcome): (&Run, &Outcome),
        title: (String, String),
        stem: &str,
    ) -> Result<Vec<PathBuf>> {
        let units = match args.units {
            UnitsArg::Volts => XyUnits::Volts,
            UnitsArg::Physical => XyUnits::Physical,
        };
        let mut written = Vec::new();
        for &(x, y) in &self.xy {
            let chart = plots::xy_chart(p, (full, outcome), (x, y), units, title.clone());
            let png = render::render_portrait_png(&chart).map_err(anyhow::Error::msg)?;
            let (xn, yn) = (&p.components[x].name, &p.components[y].name);
            let path = args.out.join(format!("{stem}.xy-{xn}-{yn}.png"));
            output::write_atomic(&path, &png)?;
            written.push(path);
        }
        Ok(written)
    }
}
