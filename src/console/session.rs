//! The operator's console (`anacomp console`): a session at the machine
//! that keeps a board, its pot sheet and the settings changed since, runs
//! it, and compares each run with the last. [`Session::execute`] takes one
//! command line and returns the text to show; the session has no terminal
//! code and prints nothing (the CLI reads lines and prints replies). Files
//! are written atomically ([`crate::output::write_atomic`]): the chart of
//! the latest run (one path, redrawn every run), kept runs, sweep charts and
//! saved pot sheets (never over an existing file without `--force`).
//!
//! Every setting is compiled when it is given, so a refused one is an error
//! at once and leaves the session as it was. A pot that a parameter sets is
//! changed through the parameter (`set K3 250`), never on its own, so a
//! saved sheet means what the session ran. The commands are in
//! [`COMMANDS`]; `docs/console.md` describes them.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use crate::analysis::linear::Stability;
use crate::machine::board::{self, LoadedBoard, LoadedSheet, ParameterSetting, PotSheet};
use crate::machine::compiler::{self, Settings};
use crate::machine::diagnostics::{Problem, Problems};
use crate::machine::engine::{self, Run, RunRequest};
use crate::machine::setup::Compiled;
use crate::output;
use crate::present::outcome;
use crate::present::plots;
use crate::present::provenance::Provenance;
use crate::present::readout;
use crate::present::record::{self, Kind, Record, differences_text};
use crate::present::render;
use crate::present::{self, NO_READING, exact, finite};
use crate::present::{Quantity, percent, show, signed};
use crate::study::measure::Channel;
use crate::study::{self, Evaluation, RangeError, Study, StudyError};

/// Every command: name, usage, what it does. `help` prints them; the
/// command names complete.
pub const COMMANDS: [(&str, &str, &str); 15] = [
    (
        "set",
        "set PARAM VALUE",
        "set a physical parameter (set K3 250); the pots it sets follow",
    ),
    (
        "pot",
        "pot POT VALUE",
        "set a pot that no parameter sets, 0…1 (pot P_QQ 0.12)",
    ),
    (
        "run",
        "run",
        "run the machine: readings, physical values and the change from the last run; redraws the chart",
    ),
    (
        "show",
        "show",
        "the parameters and pots in force; those changed in this session are marked *",
    ),
    ("readings", "readings", "the last run's readings again"),
    (
        "diff",
        "diff [NAME | FILE.csv]",
        "the last run against the run before it, a kept run, or a run written by `anacomp run --csv`; the chart overlays it",
    ),
    (
        "keep",
        "keep NAME",
        "keep the last run as NAME for `diff NAME`; also writes NAME.csv and NAME.readings.csv",
    ),
    (
        "seed",
        "seed N",
        "reseed every noise generator from N (generator j gets N + j·2³²); undo takes it back",
    ),
    ("undo", "undo", "take back the last `set`, `pot` or `seed`"),
    (
        "plot",
        "plot [CHANNEL…]",
        "chart only these recorder channels, from now on (no channels: all); redraws the last run",
    ),
    (
        "xy",
        "xy X Y",
        "run the settings in force and draw Y against X on the X–Y plotter (components or variables, in volts): a phase portrait PNG",
    ),
    (
        "sweep",
        "sweep NAME FROM:TO:STEP",
        "run each value of a parameter or pot (a pot within 0…1), the rest as set now: a table and a chart",
    ),
    (
        "save",
        "save SHEET [--force]",
        "write the settings in force as a new pot sheet (`.ron` added if SHEET has no extension)",
    ),
    ("help", "help [COMMAND]", "the commands, or one command"),
    (
        "quit",
        "quit",
        "end the session (also `exit`, or the end of the input)",
    ),
];

/// A pot's fine step: a thousandth of its travel (a ten-turn pot's
/// smallest division but one); the coarse step is ten of them.
pub const POT_FINE: f64 = 0.001;

/// A knob the operator turns ([`Session::knobs`]).
#[derive(Debug, Clone, PartialEq)]
pub struct Knob {
    /// Parameter or pot name.
    pub name: String,
    /// Its value in force (a parameter's physical value, or a pot's
    /// setting 0…1).
    pub value: f64,
    /// A parameter's unit (empty for a pot).
    pub unit: String,
    /// Whether it is a parameter (`set`) rather than a pot (`pot`).
    pub parameter: bool,
    /// The fine step: [`POT_FINE`] of the pot it turns, in the knob's
    /// own unit, rounded down to a power of ten; the coarse step is ten.
    pub fine: f64,
}

impl Knob {
    /// The value `steps` fine steps from the value in force (negative:
    /// down), rounded to 12 significant digits so that steps of a round
    /// value stay round (0.12 + 0.01 is 0.13).
    pub fn stepped(&self, steps: f64) -> f64 {
        let v = self.value + steps * self.fine;
        format!("{v:.11e}").parse().unwrap_or(v) + 0.0
    }
}

/// The power of ten at or below `step` (1 for a step that is not a
/// positive finite number).
fn knob_step(step: f64) -> f64 {
    if step.is_finite() && step > 0.0 {
        10f64.powf(step.log10().floor())
    } else {
        1.0
    }
}

/// What a command gives back.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Reply {
    /// Text to show (possibly empty).
    Text(String),
    /// The session is over.
    Quit,
}

/// The settings changed in the session, on top of the sheet: parameter
/// values and single pots, each name once, in the order first given.
#[derive(Debug, Clone, Default, PartialEq)]
struct Setting {
    /// Parameter values (`set`).
    sets: Vec<(String, f64)>,
    /// Pots that no parameter sets (`pot`).
    pots: Vec<(String, f64)>,
    /// The noise generators' seed (`seed`; `None`: the board's own).
    seed: Option<u64>,
}

impl Setting {
    /// The compiler's settings for this setting on `sheet`.
    fn settings<'a>(&self, sheet: Option<&'a LoadedSheet>) -> Settings<'a> {
        Settings {
            sheet,
            overrides: self.pots.clone(),
            sets: self.sets.clone(),
            profile: None,
            seed: self.seed,
        }
    }

    /// Replaces or adds `name = value` in `list`.
    fn put(list: &mut Vec<(String, f64)>, name: &str, value: f64) {
        match list.iter_mut().find(|(n, _)| n == name) {
            Some(entry) => entry.1 = value,
            None => list.push((name.to_string(), value)),
        }
    }

    /// `K3 = 250, P_QQ = 0.12`, or `None` if nothing is changed.
    fn text(&self) -> Option<String> {
        let all: Vec<String> = self
            .sets
            .iter()
            .chain(&self.pots)
            .map(|(n, v)| format!("{n} = {}", exact(*v)))
            .chain(self.seed.map(|seed| format!("seed {seed}")))
            .collect();
        (!all.is_empty()).then(|| all.join(", "))
    }
}

/// One run of the session.
#[derive(Debug, Clone)]
struct Kept {
    /// Its number in the session (1, 2, …).
    number: usize,
    /// The program it ran.
    program: Compiled,
    /// The run.
    run: Run,
    /// Its record, for comparisons.
    record: Record,
}

/// A console session: the board, its sheet, the settings changed since, and
/// the runs made.
#[derive(Debug)]
pub struct Session {
    /// The board.
    board: LoadedBoard,
    /// Its pot sheet, if one was given.
    sheet: Option<LoadedSheet>,
    /// Where charts and kept runs go.
    out: PathBuf,
    /// The stem of output files: board and sheet stems.
    stem: String,
    /// The settings changed in the session.
    setting: Setting,
    /// Earlier settings, for `undo`.
    undo: Vec<Setting>,
    /// The board compiled with the settings in force.
    program: Compiled,
    /// Pot → the parameter that sets it.
    driven: BTreeMap<String, String>,
    /// The recorder channels charted (`None`: all).
    channels: Option<Vec<String>>,
    /// Runs made so far.
    count: usize,
    /// The latest run.
    last: Option<Kept>,
    /// The run before it.
    previous: Option<Kept>,
    /// Runs kept by name.
    kept: BTreeMap<String, Kept>,
}

/// Why a console command, or opening the session, is refused; the session
/// is as it was. Its text is the message the console shows.
#[derive(Debug, thiserror::Error)]
pub enum ConsoleError {
    /// The command line is not one the console takes, or not now (the
    /// message says what to type instead).
    #[error("{0}")]
    Command(String),
    /// A board or sheet file cannot be read or parsed.
    #[error(transparent)]
    Load(#[from] Problem),
    /// The board does not compile with the setting asked for.
    #[error(transparent)]
    Compile(#[from] Problems),
    /// A recorded run to compare with cannot be loaded.
    #[error(transparent)]
    Record(#[from] record::RecordError),
    /// A sweep's range is refused.
    #[error("sweep {name}: {error}")]
    Range {
        /// The parameter swept.
        name: String,
        /// What is wrong with the range.
        error: RangeError,
    },
    /// The study behind a sweep cannot be set up.
    #[error(transparent)]
    Study(#[from] StudyError),
    /// The settings cannot be written as a pot sheet.
    #[error(transparent)]
    Sheet(#[from] ron::Error),
    /// A chart cannot be rendered.
    #[error(transparent)]
    Render(#[from] render::RenderError),
    /// An output name is refused.
    #[error(transparent)]
    Name(#[from] output::NameError),
    /// A file cannot be written.
    #[error(transparent)]
    Write(#[from] output::WriteError),
    /// `save` without `--force` would replace a file (`file` as given).
    #[error("{} exists: `save {file} --force` replaces it, or give another name", path.display())]
    Exists {
        /// The path that exists.
        path: PathBuf,
        /// The name as the operator gave it.
        file: String,
    },
}

impl Session {
    /// Opens a session on the board at `board` with the pot sheet at
    /// `sheet`, writing into `out` (which the caller has checked with
    /// [`output::check_out_dir`]). The board must compile with the sheet.
    pub fn open(board: &Path, sheet: Option<&Path>, out: &Path) -> Result<Self, ConsoleError> {
        let loaded = board::load_board(board)?;
        let sheet = sheet.map(board::load_sheet).transpose()?;
        let settings = Settings {
            sheet: sheet.as_ref(),
            ..Settings::default()
        };
        let program = compiler::compile(&loaded, &settings)?;
        let driven = program
            .setup
            .parameters
            .iter()
            .flat_map(|q| q.pots().into_iter().map(|pot| (pot, q.name.clone())))
            .collect();
        let stem = record::stem(board, sheet.as_ref().map(|s| s.source.path.as_path()), &[]);
        Ok(Session {
            board: loaded,
            sheet,
            out: out.to_path_buf(),
            stem,
            setting: Setting::default(),
            undo: Vec::new(),
            program,
            driven,
            channels: None,
            count: 0,
            last: None,
            previous: None,
            kept: BTreeMap::new(),
        })
    }

    /// The PNG redrawn by every run, `diff` and `plot`:
    /// `OUT/BOARD-SHEET-console.png`.
    pub fn chart_path(&self) -> PathBuf {
        self.out.join(format!("{}-console.png", self.stem))
    }

    /// A few lines to greet the operator: the board, the sheet, the
    /// parameters and where the chart goes.
    pub fn banner(&self) -> String {
        let p = &self.program;
        let mut out = self.board_lines();
        if !p.setup.parameters.is_empty() {
            out += &format!("params    {}\n", self.parameters_text(p));
        }
        out += &format!(
            "chart     {} (redrawn by every run)\n",
            self.chart_path().display()
        );
        out += "`help` lists the commands\n";
        out
    }

    /// Runs one command line. Blank lines and lines starting with `#` do
    /// nothing. An error is the message to show; the session is as before.
    pub fn execute(&mut self, line: &str) -> Result<Reply, ConsoleError> {
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            return Ok(Reply::Text(String::new()));
        }
        let words: Vec<&str> = line.split_whitespace().collect();
        let (command, args) = (words[0], &words[1..]);
        let command = if command == "exit" {
            "quit".to_string()
        } else {
            resolve("command", command, COMMANDS.iter().map(|c| c.0))?
        };
        let text = match command.as_str() {
            "set" => self.set(args)?,
            "pot" => self.pot(args)?,
            "seed" => self.seed(args)?,
            "run" => {
                no_arguments("run", args)?;
                self.run()
            }
            "show" => {
                no_arguments("show", args)?;
                self.show()
            }
            "readings" => {
                no_arguments("readings", args)?;
                let last = self
                    .last
                    .as_ref()
                    .ok_or_else(|| ConsoleError::Command("no run yet: `run` first".into()))?;
                self.block(last, self.previous.as_ref())
            }
            "diff" => self.diff(args)?,
            "keep" => self.keep(args)?,
            "undo" => {
                no_arguments("undo", args)?;
                self.undo()?
            }
            "plot" => self.plot(args)?,
            "xy" => self.xy(args)?,
            "sweep" => self.sweep(args)?,
            "save" => self.save(args)?,
            "help" => help(args)?,
            "quit" => {
                no_arguments("quit", args)?;
                return Ok(Reply::Quit);
            }
            other => unreachable!("`{other}` is in COMMANDS"),
        };
        Ok(Reply::Text(text))
    }

    /// The board compiled with the settings in force.
    pub fn program(&self) -> &Compiled {
        &self.program
    }

    /// The board file's path.
    pub fn board_path(&self) -> &Path {
        &self.board.source.path
    }

    /// The pot sheet's path, if one was given.
    pub fn sheet_path(&self) -> Option<&Path> {
        self.sheet.as_ref().map(|s| s.source.path.as_path())
    }

    /// Where charts and kept runs go.
    pub fn out_dir(&self) -> &Path {
        &self.out
    }

    /// The stem of the session's output files (board and sheet stems).
    pub fn stem(&self) -> &str {
        &self.stem
    }

    /// The recorder channels `plot` chose (`None`: all).
    pub fn charted(&self) -> Option<&[String]> {
        self.channels.as_deref()
    }

    /// The session's changes (`K3 = 250, P_QQ = 0.12`), or where the
    /// settings in force come from.
    pub fn setting_line(&self) -> String {
        self.setting_text(&self.program)
    }

    /// The knobs the operator turns: every parameter, then every pot that
    /// no parameter sets, with their values in force.
    pub fn knobs(&self) -> Vec<Knob> {
        let setup = &self.program.setup;
        let parameters = setup.parameters.iter().map(|q| Knob {
            name: q.name.clone(),
            value: q.value,
            unit: q.unit.clone(),
            parameter: true,
            fine: knob_step(POT_FINE / q.pot_per_unit.abs()),
        });
        let pots = setup
            .pots
            .iter()
            .filter(|(n, _, _)| !self.driven.contains_key(n))
            .map(|(n, v, _)| Knob {
                name: n.clone(),
                value: *v,
                unit: String::new(),
                parameter: false,
                fine: POT_FINE,
            });
        parameters.chain(pots).collect()
    }

    /// Sets `knob` to `value`, as `set` (a parameter) or `pot` (a pot)
    /// would: the same checks and messages, and `undo` takes it back.
    pub fn turn(&mut self, knob: &Knob, value: f64) -> Result<String, ConsoleError> {
        if !value.is_finite() {
            return Err(ConsoleError::Command(format!(
                "{value} is not a finite number"
            )));
        }
        if knob.parameter {
            self.set_parameter(&knob.name, value + 0.0)
        } else {
            self.set_pot(&knob.name, value + 0.0)
        }
    }

    /// The session with `sets` (parameters) and `pots` in force from the
    /// start (`--set`, `--pot`): `undo` does not take them back.
    pub fn with_setting(
        mut self,
        sets: &[(String, f64)],
        pots: &[(String, f64)],
    ) -> Result<Self, ConsoleError> {
        for (n, v) in sets {
            Setting::put(&mut self.setting.sets, n, *v);
        }
        for (n, v) in pots {
            Setting::put(&mut self.setting.pots, n, *v);
        }
        let settings = self.setting.settings(self.sheet.as_ref());
        self.program = compiler::compile(&self.board, &settings)?;
        Ok(self)
    }

    /// What completes at the cursor, from the names in force now.
    pub fn completer(&self) -> Completer {
        Completer {
            parameters: self
                .program
                .setup
                .parameters
                .iter()
                .map(|q| q.name.clone())
                .collect(),
            pots: self
                .program
                .setup
                .pots
                .iter()
                .map(|(n, _, _)| n.clone())
                .filter(|n| !self.driven.contains_key(n))
                .collect(),
            channels: self.channel_names(),
            kept: self.kept.keys().cloned().collect(),
        }
    }

    /// The names of the recorder channels.
    fn channel_names(&self) -> Vec<String> {
        self.program
            .recorder
            .iter()
            .map(|&c| self.program.components[c].name.clone())
            .collect()
    }

    /// Compiles `next`; if it compiles, makes it the setting in force (the
    /// one before goes on the undo list) and says what changed.
    fn apply(&mut self, next: Setting) -> Result<String, ConsoleError> {
        let settings = next.settings(self.sheet.as_ref());
        let program = compiler::compile(&self.board, &settings)?;
        let changed = changes(&self.program, &program, &self.driven);
        self.undo.push(std::mem::replace(&mut self.setting, next));
        self.program = program;
        Ok(format!(
            "{}\n",
            changed.unwrap_or_else(|| "no change".into())
        ))
    }

    fn set(&mut self, args: &[&str]) -> Result<String, ConsoleError> {
        let (name, value) = assignment(args, "set", "K3 250")?;
        self.set_parameter(name, value)
    }

    /// `set NAME VALUE`: a parameter's new value, its pots following.
    fn set_parameter(&mut self, name: &str, value: f64) -> Result<String, ConsoleError> {
        if self.program.setup.parameters.is_empty() {
            return Err(ConsoleError::Command(
                "this board has no parameters; set its pots with `pot`".into(),
            ));
        }
        let name = resolve(
            "parameter",
            name,
            self.program
                .setup
                .parameters
                .iter()
                .map(|q| q.name.as_str()),
        )?;
        let now = self
            .program
            .setup
            .parameters
            .iter()
            .find(|q| q.name == name);
        if now.is_some_and(|q| q.value == value) {
            return Ok(format!("{name} is already {}\n", exact(value)));
        }
        let mut next = self.setting.clone();
        Setting::put(&mut next.sets, &name, value);
        self.apply(next)
    }

    fn pot(&mut self, args: &[&str]) -> Result<String, ConsoleError> {
        let (name, value) = assignment(args, "pot", "P_QQ 0.12")?;
        self.set_pot(name, value)
    }

    /// `pot NAME VALUE`: a pot that no parameter sets.
    fn set_pot(&mut self, name: &str, value: f64) -> Result<String, ConsoleError> {
        let name = resolve(
            "pot",
            name,
            self.program.setup.pots.iter().map(|(n, _, _)| n.as_str()),
        )?;
        if let Some(q) = self.driven.get(&name) {
            let unit = self
                .program
                .setup
                .parameters
                .iter()
                .find(|p| &p.name == q)
                .map_or(String::new(), |p| p.unit.clone());
            return Err(ConsoleError::Command(format!(
                "{name} is set by the parameter {q}: change it with `set {q} VALUE` ({unit}), so the sheet and the value agree"
            )));
        }
        if self
            .program
            .setup
            .pots
            .iter()
            .any(|(n, v, _)| *n == name && *v == value)
        {
            return Ok(format!("{name} is already {}\n", exact(value)));
        }
        let mut next = self.setting.clone();
        Setting::put(&mut next.pots, &name, value);
        self.apply(next)
    }

    /// The session with every noise generator reseeded from `seed`
    /// (`anacomp console --seed N`), as its starting setting: `undo` does
    /// not take it back.
    pub fn with_seed(mut self, seed: u64) -> Result<Self, ConsoleError> {
        self.setting.seed = Some(seed);
        let settings = self.setting.settings(self.sheet.as_ref());
        self.program = compiler::compile(&self.board, &settings)?;
        Ok(self)
    }

    /// `seed N`: reseeds every noise generator from `N` (generator `j`
    /// with `N + j·2³²`).
    fn seed(&mut self, args: &[&str]) -> Result<String, ConsoleError> {
        let [n] = args else {
            return Err(ConsoleError::Command(
                "seed takes one whole number: seed 7".into(),
            ));
        };
        let seed: u64 = n.parse().map_err(|_| {
            ConsoleError::Command(format!(
                "`{n}` is not a seed: give a whole number from 0 to {}",
                u64::MAX
            ))
        })?;
        if self.program.noise_generators().is_empty() {
            return Err(ConsoleError::Command(
                "this board has no noise generator to reseed".into(),
            ));
        }
        if self.setting.seed == Some(seed) {
            return Ok(format!("the seed is already {seed}\n"));
        }
        let mut next = self.setting.clone();
        next.seed = Some(seed);
        self.apply(next)?;
        Ok(format!("noise generators reseeded from {seed}\n"))
    }

    fn undo(&mut self) -> Result<String, ConsoleError> {
        let earlier = self
            .undo
            .pop()
            .ok_or_else(|| ConsoleError::Command("nothing to undo".into()))?;
        let settings = earlier.settings(self.sheet.as_ref());
        // It compiled when it was in force.
        let program = compiler::compile(&self.board, &settings)?;
        let text = changes(&self.program, &program, &self.driven);
        self.program = program;
        self.setting = earlier;
        Ok(format!(
            "undone: {}\n",
            text.unwrap_or_else(|| "no change".into())
        ))
    }

    fn run(&mut self) -> String {
        let request = RunRequest::new(&self.program);
        let run = engine::run_with(&self.program, &request);
        self.count += 1;
        let label = format!("run {}", self.count);
        let provenance = Provenance::of(
            &self.program,
            &self.board.source.path,
            self.sheet.as_ref().map(|s| s.source.path.as_path()),
        );
        let record = Record::of_run(label, &self.program, &run).with_provenance(provenance);
        let kept = Kept {
            number: self.count,
            program: self.program.clone(),
            run,
            record,
        };
        let mut text = self.block(&kept, self.last.as_ref());
        text += &self.draw(&kept, None);
        self.previous = self.last.replace(kept);
        text
    }

    /// The compact block of a run: its setting, status, stability where
    /// the eigenvalues warn, each meter's reading and physical value, the
    /// criteria, and the change of each from `before`.
    fn block(&self, this: &Kept, before: Option<&Kept>) -> String {
        let p = &this.program;
        let mut out = match before {
            Some(b) => format!(
                "run {:<5} {}\n",
                this.number,
                match changes(&b.program, p, &self.driven) {
                    Some(c) => format!("changed since run {}: {c}", b.number),
                    None => format!("same setting as run {}", b.number),
                }
            ),
            None => format!("run {:<5} {}\n", this.number, self.setting_text(p)),
        };
        out += &format!("status    {}\n", outcome::phrase(&this.record.outcome));
        out += &stability_warning(p);
        out += &Rows { this, before }.text();
        out
    }

    /// Draws `this` (with `other` overlaid) into the console's chart and
    /// says where; a chart that cannot be written is said so too.
    fn draw(&self, this: &Kept, other: Option<&Record>) -> String {
        let p = &this.program;
        let mut subtitle = format!(
            "{}: {}; {}",
            this.record.label,
            self.setting_text(p),
            outcome::phrase(&this.record.outcome)
        );
        let mut chart = render::trace_chart(p, &this.run.trace, String::new());
        let mut names: Vec<String> = this.record.traces.names.clone();
        if let Some(wanted) = &self.channels {
            let (panels, kept): (Vec<_>, Vec<_>) = chart
                .panels
                .into_iter()
                .zip(names)
                .filter(|(_, n)| wanted.contains(n))
                .unzip();
            chart.panels = panels;
            names = kept;
        }
        if let Some(o) = other {
            let n = record::overlay(&mut chart, &names, &o.traces, &o.label);
            subtitle += &format!("; overlaid: {} ({n} channels)", o.label);
        }
        chart.subtitle = subtitle;
        let path = self.chart_path();
        match write_png(&path, &chart) {
            Ok(()) => format!("chart     {}\n", path.display()),
            Err(why) => format!("chart     not written: {why}\n"),
        }
    }

    /// The session's changes for `p`, or where its settings come from.
    fn setting_text(&self, p: &Compiled) -> String {
        match self.setting.text() {
            Some(t) => t,
            None => match &p.setup.sheet {
                Some(s) => format!("as on the sheet ({s})"),
                None => "as on the board".into(),
            },
        }
    }

    /// `K1 = 0 rad/g, …`.
    /// The `board` and `sheet` lines: titles and files.
    fn board_lines(&self) -> String {
        let mut out = format!(
            "board     {} ({})\n",
            self.program.setup.title,
            self.board.source.path.display()
        );
        if let Some(s) = &self.sheet {
            out += &format!(
                "sheet     {} ({})\n",
                s.sheet.title,
                s.source.path.display()
            );
        }
        out
    }

    fn parameters_text(&self, p: &Compiled) -> String {
        p.setup
            .parameters
            .iter()
            .map(|q| {
                format!("{} = {} {}", q.name, exact(q.value), q.unit)
                    .trim_end()
                    .to_string()
            })
            .collect::<Vec<_>>()
            .join(", ")
    }

    fn show(&self) -> String {
        let p = &self.program;
        let changed = |n: &str| {
            self.setting
                .sets
                .iter()
                .chain(&self.setting.pots)
                .any(|(m, _)| m == n)
        };
        let mark = |n: &str| if changed(n) { "*" } else { " " };
        let mut out = self.board_lines();
        if !p.setup.parameters.is_empty() {
            out += &format!(
                "{:<12} {:>16} {:<12} pots it sets\n",
                "parameter", "value", "unit"
            );
            for q in &p.setup.parameters {
                let pots: Vec<String> = q
                    .pot_settings()
                    .iter()
                    .map(|(n, v)| format!("{n} = {}", exact(*v)))
                    .collect();
                out += &format!(
                    "{}{:<11} {:>16} {:<12} {}\n",
                    mark(&q.name),
                    q.name,
                    exact(q.value),
                    q.unit,
                    pots.join(", ")
                );
            }
        }
        out += &format!("{:<12} {:>16} from\n", "pot", "setting");
        for (n, v, origin) in &p.setup.pots {
            let from = if changed(n) {
                "console".to_string()
            } else {
                origin.clone()
            };
            out += &format!("{}{:<11} {:>16} {from}\n", mark(n), n, exact(*v));
        }
        if let Some(seed) = self.setting.seed {
            out += &format!("noise seed {seed}: generator j (in file order) gets {seed} + j·2³²\n");
        }
        match self.setting.text() {
            Some(t) => out += &format!("changed in this session (*): {t}\n"),
            None => out += "nothing changed in this session\n",
        }
        out
    }

    fn diff(&self, args: &[&str]) -> Result<String, ConsoleError> {
        let last = self
            .last
            .as_ref()
            .ok_or_else(|| ConsoleError::Command("no run yet: `run` first".into()))?;
        let (other, setting) = match args {
            [] => {
                let b = self.previous.as_ref().ok_or_else(|| {
                    ConsoleError::Command(
                        "only one run so far: `run` again after a change, or `diff NAME` against a kept run"
                            .into(),
                    )
                })?;
                (
                    b.record.clone(),
                    changes(&b.program, &last.program, &self.driven),
                )
            }
            [name] if self.kept.contains_key(*name) => {
                let k = &self.kept[*name];
                (
                    k.record.clone(),
                    changes(&k.program, &last.program, &self.driven),
                )
            }
            [file] if file.contains(['/', '\\']) || file.ends_with(".csv") => {
                (Record::load(Path::new(file))?, None)
            }
            [name] => {
                if self.kept.is_empty() {
                    return Err(ConsoleError::Command(format!(
                        "no kept run `{name}`: keep one with `keep NAME`, or give a FILE.csv written by `anacomp run --csv`"
                    )));
                }
                let found = resolve("kept run", name, self.kept.keys().map(String::as_str))?;
                let k = &self.kept[&found];
                (
                    k.record.clone(),
                    changes(&k.program, &last.program, &self.driven),
                )
            }
            _ => return Err(ConsoleError::Command(usage("diff"))),
        };
        let mut out = format!("{} against {}\n", last.record.label, other.label);
        if let Some(s) = setting {
            out += &format!(
                "setting   {s} (from {} to {})\n",
                other.label, last.record.label
            );
        }
        out += &differences_text(&last.record, &other);
        out += &self.draw(last, Some(&other));
        Ok(out)
    }

    fn keep(&mut self, args: &[&str]) -> Result<String, ConsoleError> {
        let [name] = args else {
            return Err(ConsoleError::Command(usage("keep")));
        };
        output::check_name(name)?;
        let last = self
            .last
            .as_ref()
            .ok_or_else(|| ConsoleError::Command("no run yet: `run` first".into()))?;
        let mut kept = last.clone();
        kept.record.label = name.to_string();
        let csv = self.out.join(format!("{name}.csv"));
        let readings = record::readings_path(&csv);
        output::write_atomic(
            &csv,
            render::trace_csv(
                &kept.program,
                &kept.run.trace,
                kept.record.provenance.as_ref(),
            )
            .as_bytes(),
        )?;
        output::write_atomic(&readings, kept.record.readings_csv().as_bytes())?;
        let replaced = self.kept.insert(name.to_string(), kept).is_some();
        Ok(format!(
            "kept run {} as {name}{}; wrote {} and {}\n",
            last.number,
            if replaced {
                " (replacing the one kept before)"
            } else {
                ""
            },
            csv.display(),
            readings.display()
        ))
    }

    fn plot(&mut self, args: &[&str]) -> Result<String, ConsoleError> {
        let names = self.channel_names();
        if args.is_empty() || args == ["all"] {
            self.channels = None;
        } else {
            let wanted = args
                .iter()
                .map(|a| resolve("recorder channel", a, names.iter().map(String::as_str)))
                .collect::<Result<Vec<_>, _>>()?;
            self.channels = Some(wanted);
        }
        let shown = match &self.channels {
            Some(c) => c.join(", "),
            None => format!("all ({})", names.join(", ")),
        };
        Ok(match &self.last {
            Some(last) => format!("channels  {shown}\n{}", self.draw(last, None)),
            None => format!("channels  {shown}; the next run draws them\n"),
        })
    }

    /// `xy X Y`: a run of the settings in force recording channels X and
    /// Y, drawn as Y against X (in volts) with the run's outcome;
    /// `OUT/BOARD-SHEET-console-xy-X-Y.png`.
    fn xy(&self, args: &[&str]) -> Result<String, ConsoleError> {
        let [x, y] = args else {
            return Err(ConsoleError::Command(
                "xy takes two channels, components or variables: `xy X Y`".into(),
            ));
        };
        let p = &self.program;
        let channel = |a: &str| {
            Channel::resolve(p, a)
                .map(|c| c.component)
                .map_err(|e| ConsoleError::Command(format!("xy: {e}")))
        };
        let (cx, cy) = (channel(x)?, channel(y)?);
        let mut request = RunRequest::new(p);
        request.channels = vec![cx, cy];
        let run = engine::run_with(p, &request);
        let outcome = study::Outcome::of(p, &run);
        let title = format!("{}: X–Y plot", p.setup.title);
        let chart = plots::xy_chart(
            p,
            (&run, &outcome),
            (cx, cy),
            plots::XyUnits::Volts,
            (title, self.setting_text(p)),
        );
        let (xn, yn) = (&p.components[cx].name, &p.components[cy].name);
        let path = self
            .out
            .join(format!("{}-console-xy-{xn}-{yn}.png", self.stem));
        let written = render::render_portrait_png(&chart)
            .map_err(ConsoleError::from)
            .and_then(|png| Ok(output::write_atomic(&path, &png)?));
        Ok(match written {
            Ok(()) => format!(
                "xy        {yn} against {xn}: {}\nchart     {}\n",
                outcome::phrase(&outcome),
                path.display()
            ),
            Err(why) => format!("chart     not written: {why}\n"),
        })
    }

    /// `sweep NAME RANGE`: runs each value of a parameter or pot, the rest
    /// as set now; the table, the least objective, and a chart.
    fn sweep(&self, args: &[&str]) -> Result<String, ConsoleError> {
        let (name, values, is_pot) = self.sweep_values(args)?;
        let sheet = self.current_sheet()?;
        let st = Study {
            seed: self.setting.seed,
            ..Study::new(&self.board, Some(&sheet), None)?
        };
        let evals = if is_pot {
            st.sweep_pot(&name, &values, &[], &|| {})
        } else {
            st.sweep(&name, &values, &[], &|| {})
        };
        let p = &self.program;
        let mut out = sweep_table(p, &name, &values, &evals);
        let objectives: Vec<Option<f64>> = evals.iter().map(|e| e.value(&st.objective)).collect();
        if let Some(least) = study::least(&values, &objectives) {
            out += &readout::least_line(&st.objective, &name, &least);
            out += "\n";
        }
        let unit = p
            .setup
            .parameters
            .iter()
            .find(|q| q.name == name)
            .map_or(String::new(), |q| q.unit.clone());
        let lines = [(
            format!("{name} varied"),
            values.as_slice(),
            evals.as_slice(),
        )];
        let subtitle = format!("{}; {name} varied", self.setting_text(p));
        let chart = plots::sweep_chart(p, &name, &unit, &lines, subtitle);
        let path = self
            .out
            .join(format!("{}-console-sweep-{name}.png", self.stem));
        out += &match write_png(&path, &chart) {
            Ok(()) => format!("chart     {}\n", path.display()),
            Err(why) => format!("chart     not written: {why}\n"),
        };
        Ok(out)
    }

    /// What a `sweep` varies: the parameter's or pot's name, its values,
    /// and whether it is a pot; refused when the board has no meters, or a
    /// pot is set by a parameter or swept outside 0…1.
    fn sweep_values(&self, args: &[&str]) -> Result<(String, Vec<f64>, bool), ConsoleError> {
        let [name, range] = args else {
            return Err(ConsoleError::Command(usage("sweep")));
        };
        let name = resolve(
            "parameter or pot",
            name,
            self.program
                .setup
                .parameters
                .iter()
                .map(|q| q.name.as_str())
                .chain(self.program.setup.pots.iter().map(|(n, _, _)| n.as_str())),
        )?;
        let values = study::parse_range(range).map_err(|error| ConsoleError::Range {
            name: name.clone(),
            error,
        })?;
        if self.program.meters.is_empty() {
            return Err(ConsoleError::Command(
                "the board has no meters, so a sweep has nothing to read".into(),
            ));
        }
        let is_pot = !self.program.setup.parameters.iter().any(|q| q.name == name);
        if is_pot {
            if let Some(q) = self.driven.get(&name) {
                return Err(ConsoleError::Command(format!(
                    "{name} is set by the parameter {q}: sweep {q} instead, so the sheet and the value agree"
                )));
            }
            let (low, high) = (values[0], values[values.len() - 1]);
            if low < 0.0 || high > 1.0 {
                return Err(ConsoleError::Command(format!(
                    "sweep {name} {range}: pot {name} is set within 0…1, and this range runs {}",
                    if low < 0.0 {
                        format!("down to {} (below 0)", exact(low))
                    } else {
                        format!("up to {} (above 1)", exact(high))
                    }
                )));
            }
        }
        Ok((name, values, is_pot))
    }

    /// The settings in force as a pot sheet: the sheet given (or an empty
    /// one) with the session's pots in its `pots` and its parameter values
    /// in its `parameters`, read back from its own RON text so it is exactly
    /// what `save` writes.
    fn current_sheet(&self) -> Result<LoadedSheet, ConsoleError> {
        let text = self.sheet_text()?;
        Ok(board::parse_sheet(&text, Path::new("(console settings)"))?)
    }

    /// The RON text of [`Session::current_sheet`], with a comment saying
    /// where it came from.
    fn sheet_text(&self) -> Result<String, ConsoleError> {
        let mut sheet = match &self.sheet {
            Some(s) => s.sheet.clone(),
            None => PotSheet {
                title: String::new(),
                notes: String::new(),
                pots: BTreeMap::new(),
                scales: BTreeMap::new(),
                time: None,
                parameters: BTreeMap::new(),
                search: BTreeMap::new(),
                machine_profile: None,
                criteria: Vec::new(),
                objective: None,
                measures: BTreeMap::new(),
            },
        };
        for (n, v) in &self.setting.pots {
            sheet.pots.insert(n.clone(), *v);
        }
        for (n, v) in &self.setting.sets {
            let pot_per_unit = self
                .program
                .setup
                .parameters
                .iter()
                .find(|q| &q.name == n)
                .map_or(1.0, |q| q.pot_per_unit);
            let entry = sheet
                .parameters
                .entry(n.clone())
                .or_insert(ParameterSetting {
                    value: *v,
                    pot_per_unit,
                });
            entry.value = *v;
        }
        let changed = self.setting.text();
        let base = match &self.sheet {
            Some(s) => s.sheet.title.clone(),
            None => self.program.setup.title.clone(),
        };
        sheet.title = match &changed {
            Some(c) => format!("{base}, with {c}"),
            None => base,
        };
        let from = match &self.sheet {
            Some(s) => format!(
                "{} with the sheet {}",
                self.board.source.path.display(),
                s.source.path.display()
            ),
            None => self.board.source.path.display().to_string(),
        };
        Ok(board::sheet_text(
            &sheet,
            &[
                format!("Pot sheet saved by `anacomp console` from {from}."),
                format!(
                    "Changed in the console: {}.",
                    changed.unwrap_or_else(|| "nothing".into())
                ),
            ],
        )?)
    }

    fn save(&self, args: &[&str]) -> Result<String, ConsoleError> {
        let (file, force) = match args {
            [file] => (*file, false),
            [file, "--force"] | ["--force", file] => (*file, true),
            _ => return Err(ConsoleError::Command(usage("save"))),
        };
        self.save_sheet(file, force)
    }

    /// `save FILE [--force]`: writes the settings in force as a new pot
    /// sheet (`.ron` added if `file` has no extension); an existing file
    /// is replaced only with `force` ([`ConsoleError::Exists`] otherwise).
    pub fn save_sheet(&self, file: &str, force: bool) -> Result<String, ConsoleError> {
        let mut path = PathBuf::from(file);
        if path.extension().is_none() {
            path.set_extension("ron");
        }
        if !force && std::fs::symlink_metadata(&path).is_ok() {
            return Err(ConsoleError::Exists {
                path,
                file: file.to_string(),
            });
        }
        let text = self.sheet_text()?;
        // What is written must read back as a sheet.
        board::parse_sheet(&text, &path)?;
        let replace = if force {
            output::Replace::RegularFile
        } else {
            output::Replace::Nothing
        };
        match output::write(&path, text.as_bytes(), replace) {
            Err(e) if e.target_exists() && !force => {
                return Err(ConsoleError::Command(format!(
                    "{} appeared meanwhile and was kept: `save {file} --force` replaces it, or give another name",
                    path.display()
                )));
            }
            written => written?,
        }
        Ok(format!(
            "wrote     {} (pot sheet; changed here: {})\n",
            path.display(),
            self.setting.text().unwrap_or_else(|| "nothing".into())
        ))
    }
}

/// Renders `chart` and writes it to `path`.
fn write_png(path: &Path, chart: &render::Chart) -> Result<(), ConsoleError> {
    let png = render::render_png(chart)?;
    Ok(output::write_atomic(path, &png)?)
}

/// The changes from `before` to `after`, `K3 0 → 250, P_QQ 0.1205 → 0.12`:
/// parameters whose value changed, then pots that no parameter sets whose
/// setting changed; `None` if nothing did.
fn changes(
    before: &Compiled,
    after: &Compiled,
    driven: &BTreeMap<String, String>,
) -> Option<String> {
    let mut out = Vec::new();
    for q in &after.setup.parameters {
        let old = before.setup.parameters.iter().find(|b| b.name == q.name);
        if let Some(b) = old.filter(|b| b.value != q.value) {
            out.push(format!(
                "{} {} → {}",
                q.name,
                exact(b.value),
                exact(q.value)
            ));
        }
    }
    for (n, v, _) in &after.setup.pots {
        if driven.contains_key(n) {
            continue;
        }
        let old = before.setup.pots.iter().find(|b| &b.0 == n);
        if let Some(b) = old.filter(|b| b.1 != *v) {
            out.push(format!("{n} {} → {}", exact(b.1), exact(*v)));
        }
    }
    (!out.is_empty()).then(|| out.join(", "))
}

/// The stability line when the eigenvalues warn (a mode that does not
/// decay), as `anacomp run` words it
/// ([`readout::stability_text`](crate::present::readout::stability_text)):
/// a board whose start is not an equilibrium gets no verdict there either.
/// Nothing when every mode decays.
fn stability_warning(p: &Compiled) -> String {
    let stability = Stability::of(p);
    if stability.unstable_mode().is_none() {
        return String::new();
    }
    format!("stability {}\n", readout::stability_text(p, &stability))
}

/// The table of a run's block: each meter's reading and physical value and
/// each criterion, with the change of each from the run `before`.
struct Rows<'a> {
    /// The run shown.
    this: &'a Kept,
    /// The run it is compared with, if any.
    before: Option<&'a Kept>,
}

impl Rows<'_> {
    /// The heading and every row.
    fn text(&self) -> String {
        let p = &self.this.program;
        let mut out = format!(
            "{:<14} {:>18} {:>18}  {:<16} {}\n",
            "",
            "reading (V)",
            "value",
            "unit",
            match self.before {
                Some(b) => format!("change from run {}", b.number),
                None => "change".into(),
            }
        );
        for m in &p.meters {
            out += &self.meter(&m.name);
        }
        for c in &p.setup.criteria {
            for (kind, label, unit) in [
                (Kind::Criterion, c.name.clone(), "V²·macsec"),
                (Kind::CriterionPhysical, format!("{} physical", c.name), ""),
            ] {
                out += &format!(
                    "{:<14} {:>18} {:>18}  {:<16} {}\n",
                    label,
                    "",
                    self.physical(
                        self.this.record.value(kind, &c.name),
                        "a meter it weighs has no reading"
                    ),
                    unit,
                    self.change(kind, &c.name)
                );
            }
        }
        out
    }

    /// A meter's row: its reading, physical value, unit, and the change of
    /// the physical value (of the volts where there is none).
    fn meter(&self, name: &str) -> String {
        let record = &self.this.record;
        let unit = record
            .quantities
            .iter()
            .find(|q| q.kind == Kind::IntegralSquare && q.name == name)
            .map_or(String::new(), |q| q.unit.clone());
        let mut delta = self.change(Kind::IntegralSquare, name);
        if delta == "—" {
            delta = self.change(Kind::Reading, name);
        }
        format!(
            "{:<14} {:>18} {:>18}  {:<16} {}\n",
            format!("∫y²dt {name}"),
            present::reading(record.value(Kind::Reading, name)),
            self.physical(
                record.value(Kind::IntegralSquare, name),
                "a pot in its chain is at 0"
            ),
            unit,
            delta
        )
    }

    /// A physical value, "no reading (why)" without one, or "invalid" if
    /// the run's readings are not valid.
    fn physical(&self, v: Option<f64>, why: &str) -> String {
        if self.this.record.outcome.valid() {
            present::reading_because(v, why)
        } else {
            "invalid".into()
        }
    }

    /// The change of a quantity from the run `before`: relative where it
    /// can be, else absolute, "—" without both values, nothing without a
    /// run before.
    fn change(&self, kind: Kind, name: &str) -> String {
        let Some(b) = self.before else {
            return String::new();
        };
        let row = record::Difference {
            kind,
            name: name.to_string(),
            unit: String::new(),
            this: self.this.record.value(kind, name),
            other: b.record.value(kind, name),
        };
        match (row.relative(), row.change()) {
            (Some(r), _) => percent(r),
            (None, Some(d)) => signed(d, Quantity::Change),
            (None, None) => "—".into(),
        }
    }
}

/// A sweep's table: per value, its outcome's word, each meter's mean
/// square and each criterion ("—" where the run is not valid).
fn sweep_table(p: &Compiled, name: &str, values: &[f64], evals: &[Evaluation]) -> String {
    let mut out = format!("{:>12} {:<14}", name, "status");
    for m in &p.meters {
        out += &format!(" {:>16}", format!("∫y²dt {}", m.name));
    }
    for c in &p.setup.criteria {
        out += &format!(" {:>16}", c.name);
    }
    out += "\n";
    for (v, e) in values.iter().zip(evals) {
        let ok = e.outcome.valid();
        let cell = |x: Option<&f64>| match x.copied().filter(|_| ok).and_then(finite) {
            Some(x) => show(x, Quantity::Reading),
            None if ok => NO_READING.into(),
            None => "—".into(),
        };
        out += &format!("{:>12} {:<14}", exact(*v), outcome::word(&e.outcome));
        for i in 0..p.meters.len() {
            out += &format!(" {:>16}", cell(e.mean_squares.get(i)));
        }
        for j in 0..p.setup.criteria.len() {
            out += &format!(" {:>16}", cell(e.criteria.get(j).map(|c| &c.machine)));
        }
        out += "\n";
    }
    out
}

/// Refuses arguments to a command that takes none.
fn no_arguments(command: &str, args: &[&str]) -> Result<(), ConsoleError> {
    if args.is_empty() {
        Ok(())
    } else {
        Err(ConsoleError::Command(format!(
            "`{command}` takes no arguments: {}",
            usage(command)
        )))
    }
}

/// `usage: set PARAM VALUE`.
fn usage(command: &str) -> String {
    let u = COMMANDS
        .iter()
        .find(|c| c.0 == command)
        .map_or(command, |c| c.1);
    format!("usage: {u}")
}

/// `NAME VALUE` or `NAME=VALUE`, with a finite value (`-0` is 0).
fn assignment<'a>(
    args: &[&'a str],
    command: &str,
    example: &str,
) -> Result<(&'a str, f64), ConsoleError> {
    let (name, value) = match args {
        [name, value] => (*name, *value),
        [both] if both.contains('=') => both.split_once('=').unwrap_or((both, "")),
        _ => {
            return Err(ConsoleError::Command(format!(
                "{}, e.g. `{command} {example}`",
                usage(command)
            )));
        }
    };
    match value.parse::<f64>() {
        Ok(v) if v.is_finite() => Ok((name, v + 0.0)),
        Ok(v) => Err(ConsoleError::Command(format!("{v} is not a finite number"))),
        Err(_) => Err(ConsoleError::Command(format!(
            "`{value}` is not a number, e.g. `{command} {example}`"
        ))),
    }
}

/// Names listed in full in a "no such name" error when there are at most
/// this many.
const LIST_AT_MOST: usize = 16;

/// The known name `given` means: itself, or the one name equal to it but
/// for case. Otherwise an error naming what `what` it is not, suggesting
/// the nearest name (see [`nearest`]) and listing up to [`LIST_AT_MOST`].
fn resolve<'a>(
    what: &str,
    given: &str,
    names: impl Iterator<Item = &'a str> + Clone,
) -> Result<String, ConsoleError> {
    if let Some(n) = names.clone().find(|n| *n == given) {
        return Ok(n.to_string());
    }
    let lower = given.to_lowercase();
    let same: Vec<&str> = names
        .clone()
        .filter(|n| n.to_lowercase() == lower)
        .collect();
    if let [one] = same[..] {
        return Ok(one.to_string());
    }
    let mut message = format!("no {what} `{given}`");
    if let Some(n) = nearest(given, names.clone()) {
        message += &format!("; did you mean `{n}`?");
    }
    let all: Vec<&str> = names.collect();
    if all.len() <= LIST_AT_MOST {
        message += &format!(
            " ({}: {})",
            if what == "command" {
                "the commands are"
            } else {
                "known"
            },
            all.join(", ")
        );
    }
    Err(ConsoleError::Command(message))
}

/// The known name nearest to a misspelt `given`, without regard to case:
/// the fewest edits (optimal string alignment: insertions, deletions,
/// substitutions, swaps of neighbours), at most one per three characters
/// of the longer of the two (so `rn` finds `run` and `K33` finds `K3`, but
/// one letter suggests nothing), ties going to the greater Jaro–Winkler
/// similarity; `None` if no name is that near.
pub fn nearest<'a>(given: &str, names: impl Iterator<Item = &'a str>) -> Option<&'a str> {
    let lower = given.to_lowercase();
    names
        .filter_map(|n| {
            let name = n.to_lowercase();
            let edits = strsim::osa_distance(&lower, &name);
            let allowed = name.chars().count().max(lower.chars().count()) / 3;
            (edits <= allowed).then(|| (edits, strsim::jaro_winkler(&lower, &name), n))
        })
        .min_by(|a, b| a.0.cmp(&b.0).then(b.1.total_cmp(&a.1)))
        .map(|(_, _, n)| n)
}

fn help(args: &[&str]) -> Result<String, ConsoleError> {
    match args {
        [] => {
            let mut out = String::new();
            for (_, u, doc) in COMMANDS {
                out += &format!("{u:<26} {doc}\n");
            }
            out += "Names complete with Tab; a name may be given in any case.\n";
            Ok(out)
        }
        [c] => {
            let name = resolve("command", c, COMMANDS.iter().map(|c| c.0))?;
            let (_, u, doc) = COMMANDS
                .iter()
                .find(|x| x.0 == name)
                .expect("resolved to a command");
            Ok(format!("{u}\n    {doc}\n"))
        }
        _ => Err(ConsoleError::Command(usage("help"))),
    }
}

/// The names that complete in a console line, taken from a session
/// ([`Session::completer`]).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Completer {
    /// Parameter names (after `set` and `sweep`).
    pub parameters: Vec<String>,
    /// Pots that no parameter sets (after `pot` and `sweep`).
    pub pots: Vec<String>,
    /// Recorder channels (after `plot`).
    pub channels: Vec<String>,
    /// Kept runs (after `diff`).
    pub kept: Vec<String>,
}

impl Completer {
    /// The start of the word at `pos` in `line` and the names it can
    /// complete to (matched without regard to case), sorted: command names
    /// for the first word, then the names each command takes.
    pub fn complete(&self, line: &str, pos: usize) -> (usize, Vec<String>) {
        let upto = line.get(..pos).unwrap_or(line);
        let start = upto.rfind(char::is_whitespace).map_or(0, |i| i + 1);
        let word = &upto[start..];
        let before: Vec<&str> = upto[..start].split_whitespace().collect();
        let commands: Vec<String> = COMMANDS.iter().map(|c| c.0.to_string()).collect();
        let knobs: Vec<String> = self.parameters.iter().chain(&self.pots).cloned().collect();
        let pool: &[String] = match before.as_slice() {
            [] => &commands,
            ["set"] => &self.parameters,
            ["sweep"] => &knobs,
            ["pot"] => &self.pots,
            ["plot", ..] | ["xy", ..] => &self.channels,
            ["diff"] => &self.kept,
            ["help"] => &commands,
            _ => &[],
        };
        let lower = word.to_lowercase();
        let mut found: Vec<String> = pool
            .iter()
            .filter(|n| n.to_lowercase().starts_with(&lower))
            .cloned()
            .collect();
        found.sort();
        found.dedup();
        (start, found)
    }
}
