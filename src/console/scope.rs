//! The live scope (`anacomp scope`): repetitive operation as on a 1960
//! machine, the board run from IC over and over onto an oscilloscope while
//! the operator turns a pot. [`Scope`] holds a [`Session`] (settings in
//! force, undo, the console's commands and messages, `save`) and adds what
//! the screen needs: the knob selected, the latest run, a kept run shown as
//! a ghost, the line being typed and the message. [`Scope::key`] takes one
//! [`Key`]; [`Scope::step`] makes one run; [`Scope::view`] returns every
//! string and point the screen shows, so the terminal code in `src/cli/`
//! only lays them out and reads keys. No terminal code here.

use std::path::Path;

use crate::machine::bookkeeping;
use crate::machine::engine::{self, Run, RunPlan, RunRequest};
use crate::machine::setup::Compiled;
use crate::output;
use crate::present::outcome;
use crate::present::plots;
use crate::present::record::{self, Difference, Kind, Record};
use crate::present::render;
use crate::present::{Quantity, exact, percent, reading, show, signed};

use super::session::{COMMANDS, ConsoleError, Knob, Reply, Session};

/// Most samples a scope run keeps per channel: the screen has fewer
/// columns; the recorder keeps each interval's extremes past it.
pub const SCOPE_SAMPLES: usize = 1024;

/// Digits of a meter's physical value on the scope.
pub const METER_DIGITS: Quantity = Quantity::Reading;

/// A key the operator pressed, as the scope understands it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Key {
    /// A printable character.
    Char(char),
    /// Enter.
    Enter,
    /// Escape.
    Esc,
    /// Backspace.
    Backspace,
    /// Tab.
    Tab,
    /// Shift-Tab.
    BackTab,
    /// Arrow up.
    Up,
    /// Arrow down.
    Down,
    /// Arrow left.
    Left,
    /// Arrow right.
    Right,
    /// Page up.
    PageUp,
    /// Page down.
    PageDown,
    /// Ctrl-C: quit at once, whatever is being typed.
    Interrupt,
}

impl Key {
    /// A key from its name in a script: `Up`, `Down`, `Left`, `Right`,
    /// `Tab`, `BackTab`, `Enter`, `Esc`, `Backspace`, `PageUp`,
    /// `PageDown`, `Space`, `Ctrl-C`, or one character.
    pub fn parse(name: &str) -> Option<Key> {
        let key = match name {
            "Up" => Key::Up,
            "Down" => Key::Down,
            "Left" => Key::Left,
            "Right" => Key::Right,
            "Tab" => Key::Tab,
            "BackTab" => Key::BackTab,
            "Enter" => Key::Enter,
            "Esc" => Key::Esc,
            "Backspace" => Key::Backspace,
            "PageUp" => Key::PageUp,
            "PageDown" => Key::PageDown,
            "Space" => Key::Char(' '),
            "Ctrl-C" => Key::Interrupt,
            _ => {
                let mut chars = name.chars();
                match (chars.next(), chars.next()) {
                    (Some(c), None) => Key::Char(c),
                    _ => return None,
                }
            }
        };
        Some(key)
    }
}

/// What the scope does after a key.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Flow {
    /// Go on running.
    Go,
    /// The operator quit.
    Quit,
}

/// One run of the scope's loop, with what it ran.
#[derive(Debug, Clone)]
pub struct Shot {
    /// Its number in the scope (1, 2, …).
    pub number: u64,
    /// The program it ran.
    pub program: Compiled,
    /// The run.
    pub run: Run,
    /// Its record: outcome, readings, physical values, traces.
    pub record: Record,
}

/// The line at the bottom being typed, if any.
#[derive(Debug, Clone, PartialEq)]
enum Input {
    /// Keys turn and select.
    Keys,
    /// After `:`: a console command.
    Command(String),
    /// After `=` or Enter: a value for the selected knob.
    Value(String),
    /// After `w`: the pot sheet's file name.
    SaveName(String),
    /// The file exists: `y` replaces it.
    Confirm(String),
}

/// What the trace panel plots.
#[derive(Debug, Clone, PartialEq)]
enum Plot {
    /// Volts against macsecs, every charted channel.
    Strip,
    /// The X–Y plotter: channel `y` against channel `x` (component
    /// indices).
    Xy(usize, usize),
}

/// The live scope over a console [`Session`].
#[derive(Debug)]
pub struct Scope {
    /// The session: settings, undo, commands.
    session: Session,
    /// The run window, macsecs (`None`: the board's own plan, until its
    /// meters settle).
    window: Option<f64>,
    /// The knob selected (index into [`Session::knobs`]).
    selected: usize,
    /// Runs made.
    runs: u64,
    /// The latest run.
    latest: Option<Shot>,
    /// The kept run drawn as a ghost and compared with.
    ghost: Option<Shot>,
    /// The line being typed.
    input: Input,
    /// The last message (a reply, or an error).
    message: String,
    /// Whether the message is an error.
    error: bool,
    /// A long reply or the help, shown over the panels until a key.
    overlay: Option<String>,
    /// What the trace panel plots.
    plot: Plot,
    /// Repetitive operation paused (the last run stays on the screen).
    paused: bool,
    /// The loop's rate, runs per second, as the front end measured it.
    rate: Option<f64>,
    /// The scope's vertical gain: an index into [`GAINS`].
    gain: usize,
}

/// The scope's vertical gains: the panel spans ± reference / gain.
pub const GAINS: [f64; 7] = [1.0, 2.0, 5.0, 10.0, 20.0, 50.0, 100.0];

impl Scope {
    /// A scope over `session`, running each window of `window` macsecs
    /// (`None`: until the meters settle, as `anacomp run` does).
    pub fn new(session: Session, window: Option<f64>) -> Self {
        Scope {
            session,
            window,
            selected: 0,
            runs: 0,
            latest: None,
            ghost: None,
            input: Input::Keys,
            message: "? for help, q to quit".into(),
            error: false,
            overlay: None,
            plot: Plot::Strip,
            paused: false,
            rate: None,
            gain: 0,
        }
    }

    /// The session behind the scope.
    pub fn session(&self) -> &Session {
        &self.session
    }

    /// The latest run, if any.
    pub fn latest(&self) -> Option<&Shot> {
        self.latest.as_ref()
    }

    /// Runs made so far.
    pub fn runs(&self) -> u64 {
        self.runs
    }

    /// The loop's rate as the front end measured it, for the title line.
    pub fn set_rate(&mut self, runs_per_second: f64) {
        self.rate = Some(runs_per_second).filter(|r| r.is_finite());
    }

    /// The request of one scope run of `p`: the board's own, or its
    /// window run full length; the recorder on the charted channels (both
    /// X–Y channels in X–Y mode), at most [`SCOPE_SAMPLES`] kept.
    pub fn request(&self, p: &Compiled) -> RunRequest {
        let mut request = RunRequest::new(p);
        if let Some(w) = self.window {
            request.options.max_time = w;
            request.plan = RunPlan::FullLength;
        }
        if let Plot::Xy(x, y) = self.plot {
            request.channels = vec![x, y];
        }
        request.max_samples = SCOPE_SAMPLES;
        request
    }

    /// One run of the settings in force from IC (none while paused).
    /// Returns whether it ran.
    pub fn step(&mut self) -> bool {
        if self.paused && self.latest.is_some() {
            return false;
        }
        let p = self.session.program();
        let request = self.request(p);
        let run = engine::run_with(p, &request);
        self.runs += 1;
        let record = Record::of_run(format!("run {}", self.runs), p, &run);
        self.latest = Some(Shot {
            number: self.runs,
            program: p.clone(),
            run,
            record,
        });
        true
    }

    /// Takes one key.
    pub fn key(&mut self, key: Key) -> Flow {
        if key == Key::Interrupt {
            return Flow::Quit;
        }
        if self.overlay.take().is_some() && self.input == Input::Keys {
            return Flow::Go;
        }
        match std::mem::replace(&mut self.input, Input::Keys) {
            Input::Keys => self.command_key(key),
            Input::Command(line) => self.typed(key, line, Input::Command),
            Input::Value(line) => self.typed(key, line, Input::Value),
            Input::SaveName(line) => self.typed(key, line, Input::SaveName),
            Input::Confirm(file) => {
                if key == Key::Char('y') {
                    self.save(&file, true);
                } else {
                    self.say(format!("kept {file} as it was"), false);
                }
                Flow::Go
            }
        }
    }

    /// A key with nothing being typed: select, turn, or start a line.
    fn command_key(&mut self, key: Key) -> Flow {
        match key {
            Key::Char('q') => return Flow::Quit,
            Key::Up | Key::BackTab => self.select(-1),
            Key::Down | Key::Tab => self.select(1),
            Key::Right => self.turn(1.0),
            Key::Left => self.turn(-1.0),
            Key::PageUp | Key::Char('+') => self.turn(10.0),
            Key::PageDown | Key::Char('-') => self.turn(-10.0),
            Key::Char(':') => self.input = Input::Command(String::new()),
            Key::Char('=') | Key::Enter => self.input = Input::Value(String::new()),
            Key::Char('w') => self.input = Input::SaveName(self.default_sheet()),
            Key::Char('k') => self.keep(),
            Key::Char('u') => self.command("undo"),
            Key::Char('s') => self.snapshot(),
            Key::Char('x') => self.toggle_xy(),
            Key::Char('z') => self.zoom(1),
            Key::Char('Z') => self.zoom(-1),
            Key::Char('p') | Key::Char(' ') => {
                self.paused = !self.paused;
                let word = if self.paused { "paused" } else { "running" };
                self.say(word.into(), false);
            }
            Key::Char('?') => self.overlay = Some(help_text()),
            _ => {}
        }
        Flow::Go
    }

    /// A key while a line is typed: edit it, or on Enter act on it.
    fn typed(&mut self, key: Key, mut line: String, again: fn(String) -> Input) -> Flow {
        match key {
            Key::Enter => {
                let kind = again(String::new());
                return self.enter(kind, line.trim());
            }
            Key::Esc => return Flow::Go,
            Key::Backspace => {
                line.pop();
            }
            Key::Char(c) => line.push(c),
            _ => {}
        }
        self.input = again(line);
        Flow::Go
    }

    /// Acts on a line typed in `kind`'s prompt.
    fn enter(&mut self, kind: Input, line: &str) -> Flow {
        match kind {
            Input::Command(_) => return self.console(line),
            Input::Value(_) => match line.parse::<f64>() {
                Ok(v) => self.turn_to(v),
                Err(_) if line.is_empty() => {}
                Err(_) => self.say(format!("`{line}` is not a number"), true),
            },
            Input::SaveName(_) if !line.is_empty() => self.save(line, false),
            _ => {}
        }
        Flow::Go
    }

    /// A console command typed after `:`; `xy X Y` also puts the trace
    /// panel in X–Y mode on those channels.
    fn console(&mut self, line: &str) -> Flow {
        let words: Vec<&str> = line.split_whitespace().collect();
        match self.session.execute(line) {
            Ok(Reply::Quit) => return Flow::Quit,
            Ok(Reply::Text(text)) => {
                if let ["xy", x, y] = words[..] {
                    self.xy_mode(x, y);
                }
                self.reply(text);
            }
            Err(e) => self.refused(e),
        }
        self.clamp();
        Flow::Go
    }

    /// A reply: one line as the message, more over the panels.
    fn reply(&mut self, text: String) {
        let text = text.trim_end().to_string();
        if text.lines().count() > 1 {
            self.message = text.lines().next().unwrap_or("").to_string();
            self.overlay = Some(text);
        } else {
            self.message = text;
        }
        self.error = false;
    }

    /// Sets the message.
    fn say(&mut self, message: String, error: bool) {
        self.message = message.trim_end().to_string();
        self.error = error;
    }

    /// Runs a console command as if typed after `:`.
    fn command(&mut self, line: &str) {
        self.console(line);
    }

    /// Moves the selection by `by` knobs, wrapping.
    fn select(&mut self, by: isize) {
        let n = self.session.knobs().len();
        if n > 0 {
            self.selected = (self.selected as isize + by).rem_euclid(n as isize) as usize;
        }
    }

    /// Keeps the selection on a knob after the knobs changed.
    fn clamp(&mut self) {
        let n = self.session.knobs().len();
        self.selected = self.selected.min(n.saturating_sub(1));
    }

    /// The knob selected, if the board has any.
    fn knob(&self) -> Option<Knob> {
        self.session.knobs().get(self.selected).cloned()
    }

    /// Turns the selected knob by `steps` fine steps.
    fn turn(&mut self, steps: f64) {
        if let Some(k) = self.knob() {
            self.turn_to(k.stepped(steps));
        }
    }

    /// Sets the selected knob to `value` through the session.
    fn turn_to(&mut self, value: f64) {
        let Some(k) = self.knob() else {
            return self.say("this board has no pots or parameters to turn".into(), true);
        };
        match self.session.turn(&k, value) {
            Ok(text) => self.say(text, false),
            Err(e) => self.refused(e),
        }
    }

    /// A refusal: its first line as the message, all of it (with the
    /// hint) over the panels when it has more.
    fn refused(&mut self, e: ConsoleError) {
        let text = e.to_string();
        if text.lines().count() > 1 {
            self.overlay = Some(text.clone());
        }
        let first = text.lines().next().unwrap_or("").to_string();
        self.say(first, true);
    }

    /// Keeps the latest run as the ghost.
    fn keep(&mut self) {
        match &self.latest {
            Some(shot) => {
                let mut ghost = shot.clone();
                ghost.record.label = format!("kept run {}", shot.number);
                self.say(format!("kept run {} as the ghost", shot.number), false);
                self.ghost = Some(ghost);
            }
            None => self.say("no run yet to keep".into(), true),
        }
    }

    /// `w` → the default file name offered.
    fn default_sheet(&self) -> String {
        self.session
            .out_dir()
            .join(format!("{}-scope.ron", self.session.stem()))
            .display()
            .to_string()
    }

    /// Saves the settings as a pot sheet through the console's `save`; a
    /// file that exists is replaced only after `y`.
    fn save(&mut self, file: &str, force: bool) {
        match self.session.save_sheet(file, force) {
            Ok(text) => self.say(text, false),
            Err(ConsoleError::Exists { path, .. }) => {
                self.say(
                    format!(
                        "{} exists: replace it? y replaces, any other key keeps it",
                        path.display()
                    ),
                    true,
                );
                self.input = Input::Confirm(file.to_string());
            }
            Err(e) => self.refused(e),
        }
    }

    /// Changes the vertical gain by `by` places in [`GAINS`].
    fn zoom(&mut self, by: isize) {
        let last = GAINS.len() as isize - 1;
        self.gain = (self.gain as isize + by).clamp(0, last) as usize;
        let span = self.session.program().reference / GAINS[self.gain];
        let text = format!(
            "scope gain ×{}: the panel spans ±{} V",
            exact(GAINS[self.gain]),
            show(span, Quantity::Volts)
        );
        self.say(text, false);
    }

    /// X–Y mode on the first two recorder channels, or back to the strip.
    fn toggle_xy(&mut self) {
        if self.plot != Plot::Strip {
            self.plot = Plot::Strip;
            return self.say("strip chart: volts against macsecs".into(), false);
        }
        let p = self.session.program();
        match p.recorder[..] {
            [x, y, ..] => {
                self.plot = Plot::Xy(x, y);
                let (xn, yn) = (&p.components[x].name, &p.components[y].name);
                let text = format!("X–Y: {yn} against {xn} (`:xy X Y` for others)");
                self.say(text, false);
            }
            _ => self.say("X–Y needs two recorder channels: `:xy X Y`".into(), true),
        }
    }

    /// X–Y mode on the channels a console `xy` command named.
    fn xy_mode(&mut self, x: &str, y: &str) {
        let p = self.session.program();
        let find = |a: &str| crate::study::measure::Channel::resolve(p, a).ok();
        if let (Some(cx), Some(cy)) = (find(x), find(y)) {
            self.plot = Plot::Xy(cx.component, cy.component);
        }
    }

    /// The PNG of the latest run (ghost overlaid) through `run`'s chart
    /// code: `OUT/STEM-scope-N.png`.
    fn snapshot(&mut self) {
        let Some(shot) = &self.latest else {
            return self.say("no run yet to snapshot".into(), true);
        };
        let path = self.session.out_dir().join(format!(
            "{}-scope-{}.png",
            self.session.stem(),
            shot.number
        ));
        let text = match write_snapshot(&path, shot, self.ghost.as_ref(), &self.session) {
            Ok(()) => format!("wrote     {} (run {})", path.display(), shot.number),
            Err(e) => format!("snapshot not written: {e}"),
        };
        self.say(text, false);
    }
}

/// Renders `shot` as `anacomp run` charts a run, with `ghost` overlaid.
fn write_snapshot(
    path: &Path,
    shot: &Shot,
    ghost: Option<&Shot>,
    session: &Session,
) -> Result<(), ConsoleError> {
    let p = &shot.program;
    let outcome = &shot.record.outcome;
    let readings = bookkeeping::readings(p, &shot.run.meters);
    let title = format!("{}: scope run {}", p.setup.title, shot.number);
    let subtitle = format!("{}; {}", session.setting_line(), outcome::phrase(outcome));
    let mut chart = plots::run_chart(p, (&shot.run, outcome), &readings, title, subtitle);
    if let Some(g) = ghost {
        let names = shot.record.traces.names.clone();
        record::overlay(&mut chart, &names, &g.record.traces, &g.record.label);
    }
    let png = render::render_png(&chart)?;
    Ok(output::write_atomic(path, &png)?)
}

/// The help shown on `?`.
fn help_text() -> String {
    let mut out = String::from(
        "keys\n\
         ↑ ↓  Tab  select a pot or parameter\n\
         ← →       turn it fine (a thousandth of its pot)\n\
         - +  PgDn PgUp   turn it coarse (ten fine steps)\n\
         = or Enter  type a value      :  a console command\n\
         k  keep this run as the ghost   u  undo\n\
         s  snapshot PNG   w  save the settings as a pot sheet\n\
         x  X–Y mode on/off   z Z  scope gain up, down\n\
         p or Space  pause   q  Ctrl-C  quit\n\
         console commands after `:`\n",
    );
    for (_, usage, _) in COMMANDS {
        out += &format!("  {usage}\n");
    }
    out
}

/// A trace on the panel: its name and points.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// The channel's name.
    pub name: String,
    /// `(x, y)` points: (macsecs, volts), or (volts, volts) in X–Y mode.
    pub points: Vec<(f64, f64)>,
}

/// The trace panel: the series, the ghost's, the axes.
#[derive(Debug, Clone, PartialEq)]
pub struct Traces {
    /// The panel's title.
    pub title: String,
    /// This run's traces.
    pub series: Vec<Series>,
    /// The kept run's traces, drawn dim.
    pub ghost: Vec<Series>,
    /// The x axis: its range and name.
    pub x: (f64, f64, String),
    /// The y axis: its range (± reference at gain 1, the rails) and name.
    pub y: (f64, f64, String),
    /// The labels of the x axis's ends and middle.
    pub x_labels: Vec<String>,
    /// The labels of the y axis: its ends and 0.
    pub y_labels: Vec<String>,
    /// The rails' voltage (the reference).
    pub rail: f64,
}

/// A row of the knobs panel.
#[derive(Debug, Clone, PartialEq)]
pub struct KnobRow {
    /// Name.
    pub name: String,
    /// Value in force.
    pub value: String,
    /// Unit (empty for a pot).
    pub unit: String,
}

/// A row of the meters panel.
#[derive(Debug, Clone, PartialEq)]
pub struct MeterRow {
    /// `n2`, or a criterion's name.
    pub name: String,
    /// The voltmeter reading, volts (empty for a criterion).
    pub reading: String,
    /// The physical value, or why there is none.
    pub value: String,
    /// Its unit.
    pub unit: String,
    /// The change from the kept run (empty without one).
    pub change: String,
}

/// An overload lamp.
#[derive(Debug, Clone, PartialEq)]
pub struct Lamp {
    /// The amplifier.
    pub name: String,
    /// Lit: the machine time of its first overload in this run.
    pub lit: Option<String>,
}

/// Everything the screen shows, as strings and points.
#[derive(Debug, Clone, PartialEq)]
pub struct View {
    /// The title line: run, rate, the session's changes, the board.
    pub title: String,
    /// The run's outcome phrase, and whether it is valid.
    pub status: (String, bool),
    /// The trace panel.
    pub traces: Traces,
    /// The knobs, and which is selected.
    pub knobs: (Vec<KnobRow>, usize),
    /// The meters and criteria; the change column's heading.
    pub meters: (Vec<MeterRow>, String),
    /// One lamp per amplifier.
    pub lamps: Vec<Lamp>,
    /// The bottom line: a prompt being typed, or the message; whether
    /// it is an error.
    pub line: (String, bool),
    /// Text over the panels (help, a long reply), if any.
    pub overlay: Option<String>,
}

impl Scope {
    /// What the screen shows now.
    pub fn view(&self) -> View {
        let p = self.session.program();
        let mut title = match &self.latest {
            Some(shot) => format!("run {}", shot.number),
            None => "no run yet".into(),
        };
        if let Some(r) = self.rate {
            title += &format!(", {} runs/s", show(r, Quantity::Coarse));
        }
        if self.paused {
            title += " (paused)";
        }
        title += &format!(" — {} — {}", self.session.setting_line(), p.setup.title);
        let status = match &self.latest {
            Some(s) => (outcome::phrase(&s.record.outcome), s.record.outcome.valid()),
            None => ("no run yet".into(), true),
        };
        View {
            title,
            status,
            traces: self.traces(),
            knobs: (self.knob_rows(), self.selected),
            meters: (self.meter_rows(), self.change_heading()),
            lamps: self.lamps(),
            line: self.line(),
            overlay: self.overlay.clone(),
        }
    }

    /// The knobs panel's rows.
    fn knob_rows(&self) -> Vec<KnobRow> {
        self.session
            .knobs()
            .iter()
            .map(|k| KnobRow {
                name: k.name.clone(),
                value: if k.parameter {
                    exact(k.value)
                } else {
                    show(k.value, Quantity::Pot)
                },
                unit: k.unit.clone(),
            })
            .collect()
    }

    /// The bottom line.
    fn line(&self) -> (String, bool) {
        let name = self.knob().map_or(String::new(), |k| k.name);
        match &self.input {
            Input::Keys => (self.message.clone(), self.error),
            Input::Command(l) => (format!(":{l}▏"), false),
            Input::Value(l) => (
                format!("{name} = {l}▏  (Enter sets it, Esc cancels)"),
                false,
            ),
            Input::SaveName(l) => (format!("save the settings as: {l}▏"), false),
            Input::Confirm(_) => (self.message.clone(), true),
        }
    }

    /// The heading of the meters' change column.
    fn change_heading(&self) -> String {
        match &self.ghost {
            Some(g) => format!("change from run {}", g.number),
            None => "change (k keeps a run)".into(),
        }
    }

    /// The meters panel: each meter's reading, physical value and change
    /// from the ghost; each criterion's physical value.
    fn meter_rows(&self) -> Vec<MeterRow> {
        let Some(shot) = &self.latest else {
            return Vec::new();
        };
        let r = &shot.record;
        let valid = r.outcome.valid();
        let value = |v: Option<f64>| match v {
            Some(v) if valid => show(v, METER_DIGITS),
            None if valid => crate::present::NO_READING.into(),
            _ => "invalid".into(),
        };
        let mut rows = Vec::new();
        for m in &shot.program.meters {
            let unit = r
                .quantities
                .iter()
                .find(|q| q.kind == Kind::IntegralSquare && q.name == m.name)
                .map_or(String::new(), |q| q.unit.clone());
            rows.push(MeterRow {
                name: m.name.clone(),
                reading: reading(r.value(Kind::Reading, &m.name)),
                value: value(r.value(Kind::IntegralSquare, &m.name)),
                unit,
                change: self.change(Kind::IntegralSquare, &m.name),
            });
        }
        for c in &shot.program.setup.criteria {
            rows.push(MeterRow {
                name: c.name.clone(),
                reading: String::new(),
                value: value(r.value(Kind::CriterionPhysical, &c.name)),
                unit: String::new(),
                change: self.change(Kind::CriterionPhysical, &c.name),
            });
        }
        rows
    }

    /// The change of a quantity from the ghost: relative where it can be,
    /// else absolute; "—" without both values; empty without a ghost.
    fn change(&self, kind: Kind, name: &str) -> String {
        let (Some(shot), Some(g)) = (&self.latest, &self.ghost) else {
            return String::new();
        };
        let row = Difference {
            kind,
            name: name.to_string(),
            unit: String::new(),
            this: shot.record.value(kind, name),
            other: g.record.value(kind, name),
        };
        match (row.relative(), row.change()) {
            (Some(r), _) => percent(r),
            (None, Some(d)) => signed(d, Quantity::Change),
            (None, None) => "—".into(),
        }
    }

    /// One lamp per amplifier, lit with its first overload's time.
    fn lamps(&self) -> Vec<Lamp> {
        let p = self.session.program();
        let overloads = self
            .latest
            .as_ref()
            .map_or(&[][..], |s| &s.run.overloads[..]);
        p.components
            .iter()
            .enumerate()
            .filter(|(_, c)| c.amplifier)
            .map(|(i, c)| Lamp {
                name: c.name.clone(),
                lit: overloads
                    .iter()
                    .find(|o| o.component == i)
                    .map(|o| show(o.first_at, Quantity::Time)),
            })
            .collect()
    }

    /// The trace panel from the latest run and the ghost.
    fn traces(&self) -> Traces {
        let p = self.session.program();
        let rail = p.reference;
        let span = rail / GAINS[self.gain];
        let end = self
            .latest
            .as_ref()
            .map_or(self.request(p).plan.end(&p.defaults), |s| s.run.time)
            .max(f64::MIN_POSITIVE);
        let volts = |v: f64| format!("{} V", signed(v, Quantity::Volts));
        let y_labels = vec![volts(-span), "0".into(), volts(span)];
        let series = |shot: Option<&Shot>| shot.map_or(Vec::new(), |s| self.series(s));
        let (title, x, x_labels) = match self.plot {
            Plot::Strip => (
                "scope: machine volts against macsecs".to_string(),
                (0.0, end, "macsecs".to_string()),
                vec![
                    "0".to_string(),
                    show(end / 2.0, Quantity::Time),
                    show(end, Quantity::Time),
                ],
            ),
            Plot::Xy(cx, cy) => (
                format!(
                    "X–Y: {} against {}, volts",
                    p.components[cy].name, p.components[cx].name
                ),
                (-span, span, format!("{} (V)", p.components[cx].name)),
                y_labels.clone(),
            ),
        };
        Traces {
            title,
            series: series(self.latest.as_ref()),
            ghost: series(self.ghost.as_ref()),
            x,
            y: (-span, span, "volts".into()),
            x_labels,
            y_labels,
            rail,
        }
    }

    /// A run's series: each charted channel against time, or the X–Y
    /// pair. A run of other channels than the plot's (made before a
    /// change of mode) gives what it has.
    fn series(&self, shot: &Shot) -> Vec<Series> {
        let trace = &shot.run.trace;
        let names = &shot.record.traces.names;
        if let Plot::Xy(cx, cy) = self.plot {
            let find = |c: usize| trace.channels.iter().position(|&k| k == c);
            let (Some(i), Some(j)) = (find(cx), find(cy)) else {
                return Vec::new();
            };
            let points = trace.values[i]
                .iter()
                .zip(&trace.values[j])
                .map(|(&x, &y)| (x, y))
                .collect();
            return vec![Series {
                name: format!("{} vs {}", names[j], names[i]),
                points,
            }];
        }
        let wanted = self.session.charted();
        names
            .iter()
            .enumerate()
            .filter(|(_, n)| wanted.is_none_or(|w| w.contains(n)))
            .map(|(c, n)| Series {
                name: n.clone(),
                points: trace
                    .times
                    .iter()
                    .zip(&trace.values[c])
                    .map(|(&t, &v)| (t, v))
                    .collect(),
            })
            .collect()
    }
}
