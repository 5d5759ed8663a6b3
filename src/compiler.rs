//! The compiler: a patchboard plus pot settings → a flat [`Program`].
//!
//! Every component output becomes a sparse linear combination ("row") over
//! the *basis* `[integrator outputs…, 1, squarer outputs…]`. Summers, inverters
//! and pots are algebraic and linear, so the whole linear network, algebraic
//! loops included (the airplane's K2 loop), is solved once here with nalgebra.
//! Squarers are evaluated in dependency order; a loop through a squarer with
//! no integrator in it has no such order and is rejected.
//!
//! The compiler reports every problem of a board at once, each with its file,
//! line:column and component.

use std::collections::{BTreeMap, HashMap};

use nalgebra::DMatrix;

use crate::board::{
    BoardFile, ComponentSpec, CriterionSpec, IcSpec, Law, LoadedBoard, LoadedSheet, Polarity,
};
use crate::diagnostics::{Problem, Problems, SourceText, locate_in};

/// A sparse linear combination over the basis: `Σ coef · basis[index]`.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Row(pub Vec<(usize, f64)>);

impl Row {
    /// Evaluates the row on a basis vector.
    #[inline]
    pub fn eval(&self, basis: &[f64]) -> f64 {
        self.0.iter().map(|&(i, c)| c * basis[i]).sum()
    }

    /// The coefficient of one basis entry (0 if absent).
    pub fn coef(&self, index: usize) -> f64 {
        self.0
            .iter()
            .find(|(i, _)| *i == index)
            .map_or(0.0, |(_, c)| *c)
    }

    fn from_dense(dense: &[f64]) -> Self {
        Row(dense
            .iter()
            .enumerate()
            .filter(|(_, c)| **c != 0.0)
            .map(|(i, c)| (i, *c))
            .collect())
    }
}

/// What a compiled component is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// Integrator holding state `state`.
    Integrator {
        /// Index into the state vector.
        state: usize,
    },
    /// Inverting summer.
    Summer,
    /// Sign changer.
    Inverter,
    /// Coefficient potentiometer.
    Pot,
    /// Squarer, evaluated `order`-th.
    Squarer {
        /// Position in the squarer evaluation order.
        order: usize,
    },
    /// Reference supply.
    Reference,
}

impl Kind {
    /// Whether the component is an amplifier that can overload (pots and
    /// reference supplies cannot).
    pub fn is_amplifier(self) -> bool {
        !matches!(self, Kind::Pot | Kind::Reference)
    }

    /// Operator's name for the kind.
    pub fn label(self) -> &'static str {
        match self {
            Kind::Integrator { .. } => "integrator",
            Kind::Summer => "summer",
            Kind::Inverter => "inverter",
            Kind::Pot => "pot",
            Kind::Squarer { .. } => "squarer",
            Kind::Reference => "reference",
        }
    }
}

/// One component after compilation.
#[derive(Debug, Clone)]
pub struct Component {
    /// Panel name.
    pub name: String,
    /// What it is.
    pub kind: Kind,
    /// Its output voltage as a row over the basis.
    pub output: Row,
    /// For each input jack (in order `in1`, `in2`, …): source component index
    /// and gain (pots: their setting; squarers and inverters: 1).
    pub inputs: Vec<(usize, f64)>,
}

/// A declared scale factor: `voltage(at) = volts_per_unit × variable`.
#[derive(Debug, Clone)]
pub struct Variable {
    /// Physical variable name.
    pub name: String,
    /// Its unit ("" for a pure number).
    pub unit: String,
    /// Component index whose output carries it.
    pub at: usize,
    /// Volts per unit.
    pub volts_per_unit: f64,
}

/// One link of a meter's chain, upstream from the meter integrator.
#[derive(Debug, Clone, PartialEq)]
pub enum Link {
    /// The meter integrator's input gain.
    IntegratorGain(f64),
    /// A pot between squarer and meter, or between variable and squarer.
    Pot {
        /// Pot name.
        name: String,
        /// Its setting.
        setting: f64,
    },
    /// An inverter in the chain (factor −1).
    Inverter(String),
    /// The squarer: `e² / reference`.
    Squarer {
        /// Squarer name.
        name: String,
        /// Machine reference voltage.
        reference: f64,
    },
}

/// An integral-square meter: its state and the chain of factors between the
/// metered variable and the reading.
#[derive(Debug, Clone)]
pub struct Meter {
    /// Meter label.
    pub name: String,
    /// Component index of the meter integrator.
    pub component: usize,
    /// State index of the meter integrator.
    pub state: usize,
    /// Index into [`Program::variables`] of the metered variable.
    pub variable: usize,
    /// Factors from the integrator input back to the squarer, in order.
    pub after_squarer: Vec<Link>,
    /// The squarer.
    pub squarer: Link,
    /// Factors between the variable's amplifier and the squarer input.
    pub before_squarer: Vec<Link>,
}

/// Time scale of the board.
#[derive(Debug, Clone)]
pub struct TimeScale {
    /// Problem-time units per macsec.
    pub problem_per_macsec: f64,
    /// Problem-time unit name.
    pub problem_unit: String,
    /// Real seconds per macsec.
    pub real_seconds_per_macsec: f64,
}

/// Machine settings that govern a run; every field documents its default.
#[derive(Debug, Clone, PartialEq)]
pub struct RunOptions {
    /// RK4 step, macsecs (board `machine.step`, default 0.01).
    pub step: f64,
    /// Longest run, macsecs (board `machine.max_time`, default 1000).
    pub max_time: f64,
    /// Relative change of every meter over one window below which the run
    /// has settled (default 1e-10).
    pub settle_tolerance: f64,
    /// Settle window, macsecs (default 10).
    pub settle_window: f64,
    /// Recorder sample interval, macsecs (default 0.1).
    pub record_interval: f64,
    /// Any voltage beyond this many volts ends the run as diverged
    /// (default 10⁴ × reference).
    pub divergence_limit: f64,
}

/// A compiled board: flat arrays and indices, no names in the hot path.
#[derive(Debug, Clone)]
pub struct Program {
    /// Board title.
    pub title: String,
    /// Reference voltage.
    pub reference: f64,
    /// Run settings.
    pub options: RunOptions,
    /// Time scale.
    pub time: TimeScale,
    /// Every component, in file order.
    pub components: Vec<Component>,
    /// Component index of each state (integrator).
    pub state_owner: Vec<usize>,
    /// Initial condition of each state, volts.
    pub ic: Vec<f64>,
    /// `d state / dτ` as rows over the basis.
    pub derivatives: Vec<Row>,
    /// Input row of each squarer, in evaluation order (each depends only on
    /// states, the constant and earlier squarers).
    pub squarer_inputs: Vec<Row>,
    /// Declared scale factors.
    pub variables: Vec<Variable>,
    /// Integral-square meters.
    pub meters: Vec<Meter>,
    /// Recorder channels (component indices).
    pub recorder: Vec<usize>,
    /// Pot settings in force: (name, setting, where it came from).
    pub pots: Vec<(String, f64, String)>,
    /// Physical parameters in force.
    pub parameters: Vec<ParamValue>,
    /// The sheet's weighted criteria (the first is minimised).
    pub criteria: Vec<CriterionSpec>,
    /// Title of the pot sheet in use, if any.
    pub sheet: Option<String>,
}

impl Program {
    /// Number of integrator states.
    pub fn n_states(&self) -> usize {
        self.state_owner.len()
    }

    /// Length of the basis vector.
    pub fn basis_len(&self) -> usize {
        self.n_states() + 1 + self.squarer_inputs.len()
    }

    /// Component index by name.
    pub fn find(&self, name: &str) -> Option<usize> {
        self.components.iter().position(|c| c.name == name)
    }

    /// The variable carried by a component, if one is declared.
    pub fn variable_at(&self, component: usize) -> Option<&Variable> {
        self.variables.iter().find(|v| v.at == component)
    }
}

/// Pot settings and where they come from, applied over the board's own sheet.
#[derive(Debug, Clone, Default)]
pub struct Settings<'a> {
    /// A pot sheet file, overriding the board's `pots`, scales and parameters.
    pub sheet: Option<&'a LoadedSheet>,
    /// Single pot overrides (`--pot P1=0.25`), applied last.
    pub overrides: Vec<(String, f64)>,
    /// Parameter values (`--set K3=250`), applied over the sheet's.
    pub sets: Vec<(String, f64)>,
}

/// Where a pot setting or parameter value came from.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Origin {
    /// The board file's own `pots` or parameter defaults.
    Board,
    /// The pot sheet file.
    Sheet,
    /// A `--pot NAME=VALUE` override.
    Override,
    /// Set by this parameter.
    Parameter(String),
    /// A `--set NAME=VALUE`.
    Set,
}

impl Origin {
    /// Short description for sheets and reports.
    pub fn describe(&self, settings: &Settings) -> String {
        match self {
            Origin::Board => "board".into(),
            Origin::Sheet => settings.sheet.map_or("sheet".into(), |s| {
                format!("sheet {}", s.source.path.display())
            }),
            Origin::Override => "--pot".into(),
            Origin::Parameter(name) => format!("from {name}"),
            Origin::Set => "--set".into(),
        }
    }
}

/// A physical parameter's value in force, and the pots it sets.
#[derive(Debug, Clone, PartialEq)]
pub struct ParamValue {
    /// Name (`K1`).
    pub name: String,
    /// Unit (`rad/g`).
    pub unit: String,
    /// What it is.
    pub doc: String,
    /// Value.
    pub value: f64,
    /// Pot setting per unit (or setting × value for a reciprocal law).
    pub pot_per_unit: f64,
    /// The mapping law.
    pub law: Law,
    /// Pot for values ≥ 0.
    pub pot: String,
    /// Pot for values < 0, if patched.
    pub negative_pot: Option<String>,
    /// Where the value came from.
    pub origin: Origin,
}

impl ParamValue {
    /// The pot settings this value asks for (possibly outside 0…1; the
    /// compiler refuses those with a repatch hint).
    pub fn pot_settings(&self) -> Vec<(String, f64)> {
        match self.law {
            Law::Reciprocal => vec![(self.pot.clone(), self.pot_per_unit / self.value)],
            Law::Proportional => {
                let k = self.pot_per_unit * self.value.abs();
                match (&self.negative_pot, self.value < 0.0) {
                    (Some(neg), true) => vec![(self.pot.clone(), 0.0), (neg.clone(), k)],
                    (Some(neg), false) => vec![(self.pot.clone(), k), (neg.clone(), 0.0)],
                    (None, _) => vec![(self.pot.clone(), self.pot_per_unit * self.value)],
                }
            }
        }
    }
}

/// The parameter values in force: board defaults, then the sheet, then
/// `--set`. Not validated.
pub fn parameter_table(board: &BoardFile, settings: &Settings) -> Vec<ParamValue> {
    board
        .parameters
        .iter()
        .map(|p| {
            let mut v = ParamValue {
                name: p.name.clone(),
                unit: p.unit.clone(),
                doc: p.doc.clone(),
                value: p.value,
                pot_per_unit: p.pot_per_unit,
                law: p.law,
                pot: p.pot.clone(),
                negative_pot: p.negative_pot.clone(),
                origin: Origin::Board,
            };
            if let Some(s) = settings.sheet.and_then(|s| s.sheet.parameters.get(&p.name)) {
                v.value = s.value;
                v.pot_per_unit = s.pot_per_unit;
                v.origin = Origin::Sheet;
            }
            if let Some((_, x)) = settings.sets.iter().rev().find(|(n, _)| *n == p.name) {
                v.value = *x;
                v.origin = Origin::Set;
            }
            v
        })
        .collect()
}

/// The pot settings in force: the board's own, then the sheet's, then those
/// set by parameters, then the `--pot` overrides, each later one replacing an
/// earlier. Not validated.
pub fn pot_table(board: &BoardFile, settings: &Settings) -> BTreeMap<String, (f64, Origin)> {
    let mut merged: BTreeMap<String, (f64, Origin)> = BTreeMap::new();
    for (k, v) in &board.pots {
        merged.insert(k.clone(), (*v, Origin::Board));
    }
    if let Some(s) = settings.sheet {
        for (k, v) in &s.sheet.pots {
            merged.insert(k.clone(), (*v, Origin::Sheet));
        }
    }
    for p in parameter_table(board, settings) {
        for (pot, v) in p.pot_settings() {
            merged.insert(pot, (v, Origin::Parameter(p.name.clone())));
        }
    }
    for (k, v) in &settings.overrides {
        merged.insert(k.clone(), (*v, Origin::Override));
    }
    merged
}

/// Gains an operator can patch on an amplifier input.
const ALLOWED_GAINS: [u32; 2] = [1, 10];

/// Compiles a board with its pot settings.
pub fn compile<'a>(board: &'a LoadedBoard, settings: &Settings<'a>) -> Result<Program, Problems> {
    Compiler::new(board).run(settings)
}

struct Compiler<'a> {
    file: &'a BoardFile,
    sheet: Option<&'a LoadedSheet>,
    srcs: Vec<&'a SourceText>,
    problems: Problems,
    index: HashMap<&'a str, usize>,
}

/// A place in one of the board's files.
type Loc<'a> = (&'a SourceText, (usize, usize));

/// A place to look up in the board's text: only when there is a problem
/// there, so compiling a good board searches no text.
#[derive(Clone)]
enum Place {
    /// The `nth` occurrence of `"word"` after `section`.
    Word {
        section: &'static str,
        word: String,
        nth: usize,
    },
    /// The first occurrence of a key in the main file.
    Key(&'static str),
}

/// Where each component's input jacks are fed from.
type Feeds = Vec<Vec<Option<usize>>>;

impl<'a> Compiler<'a> {
    fn new(board: &'a LoadedBoard) -> Self {
        // `sheet` is set by `run`, which has the settings.
        Self {
            file: &board.file,
            sheet: None,
            srcs: board.sources(),
            problems: Problems::default(),
            index: HashMap::new(),
        }
    }

    fn at_component(&self, name: &str, nth: usize) -> Place {
        self.locate("components", name, nth)
    }

    /// Where `"word"` stands (the `nth` time) after `section`; searched for
    /// only if a problem is reported there.
    fn locate(&self, section: &'static str, word: &str, nth: usize) -> Place {
        Place::Word {
            section,
            word: word.to_string(),
            nth,
        }
    }

    /// The start of a key in the main file.
    fn at_key(&self, key: &'static str) -> Place {
        Place::Key(key)
    }

    /// Finds a place in the board's files.
    fn resolve(&self, place: &Place) -> Loc<'a> {
        match place {
            Place::Word { section, word, nth } => locate_in(&self.srcs, section, word, *nth),
            Place::Key(key) => {
                let main = self.srcs[0];
                (main, main.position(main.text.find(key).unwrap_or(0)))
            }
        }
    }

    fn problem_at(&mut self, place: Place, component: &str, message: String, hint: &str) {
        let (src, (l, c)) = self.resolve(&place);
        let p = Problem::new(message)
            .at(src, l, c)
            .component(component)
            .with_hint(hint);
        self.problems.push(p);
    }

    fn run(mut self, settings: &Settings<'a>) -> Result<Program, Problems> {
        self.sheet = settings.sheet;
        self.check_names();
        self.check_gains();
        let pot_settings = self.pot_settings(settings);
        let feeds = self.wire();
        let m = &self.file.machine;
        if !(m.reference > 0.0 && m.reference.is_finite()) {
            let pos = self.at_key("reference");
            self.problem_at(
                pos,
                "machine",
                format!("reference {} V must be positive", m.reference),
                "use 100.0",
            );
        }
        for (key, v) in [
            ("step", m.step),
            ("max_time", m.max_time),
            ("settle_window", m.settle_window),
            ("record_interval", m.record_interval),
            ("settle_tolerance", m.settle_tolerance),
        ] {
            if !(v > 0.0 && v.is_finite()) {
                let pos = self.at_key(key);
                self.problem_at(
                    pos,
                    "machine",
                    format!("{key} = {v} must be a positive number"),
                    "see the defaults in docs/patchboard.md",
                );
            }
        }
        if m.step > 0.0 && m.max_time > 0.0 && m.step > m.max_time {
            let pos = self.at_key("machine");
            self.problem_at(
                pos,
                "machine",
                format!("step {} exceeds max_time {}", m.step, m.max_time),
                "make the step smaller than the run",
            );
        }
        if !self.problems.0.is_empty() {
            return Err(self.problems);
        }
        self.check_squarer_loops(&feeds);
        if !self.problems.0.is_empty() {
            return Err(self.problems);
        }
        let params = parameter_table(self.file, settings);
        let program = self.build(&feeds, pot_settings, params);
        match program {
            Some(p) => self.problems.into_result(p),
            None => Err(self.problems),
        }
    }

    fn check_names(&mut self) {
        let mut seen: HashMap<&str, usize> = HashMap::new();
        for (i, c) in self.file.components.iter().enumerate() {
            let name = c.name();
            if name.is_empty() || name.contains('.') || name.contains('=') {
                let pos = self.at_component(name, 0);
                self.problem_at(
                    pos,
                    name,
                    format!("`{name}` is not a usable panel name"),
                    "use letters, digits and _ (no `.` or `=`)",
                );
            }
            let count = seen.entry(name).or_insert(0);
            *count += 1;
            if *count > 1 {
                let pos = self.at_component(name, *count - 1);
                self.problem_at(
                    pos,
                    name,
                    format!("duplicate component name `{name}`"),
                    "every amplifier, pot and squarer needs its own name",
                );
            } else {
                self.index.insert(name, i);
            }
        }
    }

    fn check_gains(&mut self) {
        for c in &self.file.components {
            let (name, gains) = match c {
                ComponentSpec::Integrator { name, inputs, .. }
                | ComponentSpec::Summer { name, inputs } => (name, inputs),
                _ => continue,
            };
            if gains.is_empty() {
                let pos = self.at_component(name, 0);
                self.problem_at(
                    pos,
                    name,
                    format!("{} `{name}` has no inputs", c.kind()),
                    "list at least one input gain, e.g. inputs: [1]",
                );
            }
            for (j, g) in gains.iter().enumerate() {
                if !ALLOWED_GAINS.contains(g) {
                    let pos = self.at_component(name, 0);
                    self.problem_at(
                        pos,
                        name,
                        format!("input in{} has gain {g}; the machine's inputs have gain 1 or 10", j + 1),
                        "realise other coefficients as a pot (0…1) feeding a gain-1 or gain-10 input",
                    );
                }
            }
        }
    }

    fn pot_settings(&mut self, settings: &Settings) -> BTreeMap<String, (f64, String)> {
        self.check_parameters(settings);
        let sheet_srcs: Vec<&SourceText> = settings.sheet.map(|s| &s.source).into_iter().collect();
        let table = pot_table(self.file, settings);
        for (name, (v, origin)) in &table {
            // Parameter-set pots are checked, with a repatch hint, as parameters.
            if matches!(origin, Origin::Parameter(_) | Origin::Set) {
                continue;
            }
            // Positions are looked up only for a problem: no text search on
            // the good path (sweeps compile a board thousands of times).
            if let Some(q) = self.pot_problem(name, *v) {
                let at = match origin {
                    Origin::Board => Some(self.resolve(&self.locate("pots", name, 0))),
                    Origin::Sheet => Some(locate_in(&sheet_srcs, "pots", name, 0)),
                    _ => None,
                };
                let q = match at {
                    Some((src, (l, c))) => q.at(src, l, c),
                    None => q,
                };
                self.problems.push(q);
            }
        }
        let merged: BTreeMap<String, (f64, String)> = table
            .into_iter()
            .map(|(k, (v, o))| (k, (v, o.describe(settings))))
            .collect();
        for c in &self.file.components {
            if let ComponentSpec::Pot { name } = c
                && !merged.contains_key(name)
            {
                let pos = self.at_component(name, 0);
                self.problem_at(
                    pos,
                    name,
                    format!("pot `{name}` has no setting"),
                    "give it one in the board's `pots`, a pot sheet, or --pot NAME=VALUE",
                );
            }
        }
        merged
    }

    /// Every parameter's pots exist and get settings within 0…1; otherwise
    /// the problem says which repatch would serve.
    fn check_parameters(&mut self, settings: &Settings) {
        let names: Vec<&str> = self
            .file
            .parameters
            .iter()
            .map(|p| p.name.as_str())
            .collect();
        let list = if names.is_empty() {
            "none".to_string()
        } else {
            names.join(", ")
        };
        for (n, _) in &settings.sets {
            if !names.contains(&n.as_str()) {
                self.problems.push(
                    Problem::new(format!("`{n}` is not a parameter of this board"))
                        .component(n)
                        .with_hint(format!("the parameters are: {list}")),
                );
            }
        }
        if let Some(s) = settings.sheet {
            for n in s.sheet.parameters.keys() {
                if !names.contains(&n.as_str()) {
                    let (src, (l, c)) = locate_in(&[&s.source], "parameters", n, 0);
                    self.problems.push(
                        Problem::new(format!("`{n}` is not a parameter of this board"))
                            .at(src, l, c)
                            .component(n)
                            .with_hint(format!("the parameters are: {list}")),
                    );
                }
            }
        }
        for p in parameter_table(self.file, settings) {
            for pot in std::iter::once(&p.pot).chain(p.negative_pot.as_ref()) {
                if !matches!(
                    self.index
                        .get(pot.as_str())
                        .map(|&i| &self.file.components[i]),
                    Some(ComponentSpec::Pot { .. })
                ) {
                    let loc = self.locate("parameters", &p.name, 0);
                    self.problem_at(
                        loc,
                        &p.name,
                        format!(
                            "parameter {} sets `{pot}`, which is not a pot on this board",
                            p.name
                        ),
                        "name a pot in `pot` / `negative_pot`",
                    );
                }
            }
            let value = format!("{} = {} {}", p.name, p.value, p.unit);
            if !p.value.is_finite() || (p.law == Law::Reciprocal && p.value <= 0.0) {
                self.problems.push(
                    Problem::new(format!("{value} is not a usable value"))
                        .component(&p.name)
                        .with_hint("give a positive, finite value"),
                );
                continue;
            }
            if p.value < 0.0 && p.law == Law::Proportional && p.negative_pot.is_none() {
                self.problems.push(
                    Problem::new(format!("{value} is negative, and this patch has no inverted feed for {}", p.name))
                        .component(&p.name)
                        .with_hint(format!(
                            "patch a second pot from the inverted signal and name it as `negative_pot` of {}",
                            p.name
                        )),
                );
                continue;
            }
            for (pot, k) in p.pot_settings() {
                if k > 1.0 {
                    let hint = self.repatch_hint(&pot, k);
                    self.problems.push(
                        Problem::new(format!("{value} needs pot {pot} at {k:.4}, above 1.0000"))
                            .component(&p.name)
                            .with_hint(hint),
                    );
                }
            }
        }
    }

    /// What repatch would let pot `pot` serve a coefficient of `k` > 1.
    fn repatch_hint(&self, pot: &str, k: f64) -> String {
        let fed: Vec<(String, u32)> = self
            .file
            .wires
            .iter()
            .filter(|(from, _)| from == pot)
            .filter_map(|(_, to)| {
                let (comp, jack) = to.split_once('.')?;
                let c = &self.file.components[*self.index.get(comp)?];
                let j: usize = jack.strip_prefix("in")?.parse().ok()?;
                match c {
                    ComponentSpec::Integrator { inputs, .. }
                    | ComponentSpec::Summer { inputs, .. } => {
                        Some((to.clone(), *inputs.get(j - 1)?))
                    }
                    _ => None,
                }
            })
            .collect();
        match fed.first() {
            Some((jack, 1)) => format!(
                "{pot} feeds {jack} at gain 1: move its cord to a gain-10 input (the pot would then read {:.4})",
                k / 10.0
            ),
            Some((jack, _)) => format!(
                "{pot} already feeds {jack} at gain 10: put a gain-10 summer between the pot and {jack} (pot {:.4}), or lower that variable's scale factor",
                k / 10.0
            ),
            None => {
                "feed the pot's output into a gain-10 input or through another amplifier".into()
            }
        }
    }

    /// What is wrong with setting `name` to `v`, if anything.
    fn pot_problem(&self, name: &str, v: f64) -> Option<Problem> {
        let is_pot = matches!(
            self.index.get(name).map(|&i| &self.file.components[i]),
            Some(ComponentSpec::Pot { .. })
        );
        let p = if !is_pot {
            Problem::new(format!("`{name}` is not a pot on this board"))
                .with_hint(format!("the pots are: {}", self.pot_names().join(", ")))
        } else if !(0.0..=1.0).contains(&v) {
            Problem::new(format!("pot setting {v} is outside 0.0000…1.0000")).with_hint(
                "a coefficient above 1 takes a gain-10 input or another amplifier; a negative one takes an inverter",
            )
        } else {
            return None;
        };
        Some(p.component(name))
    }

    fn pot_names(&self) -> Vec<&str> {
        self.file
            .components
            .iter()
            .filter(|c| matches!(c, ComponentSpec::Pot { .. }))
            .map(|c| c.name())
            .collect()
    }

    /// Jack names of a component, in order.
    fn jacks(c: &ComponentSpec) -> Vec<String> {
        match c {
            ComponentSpec::Integrator { inputs, ic, .. } => {
                let mut j: Vec<String> = (1..=inputs.len()).map(|k| format!("in{k}")).collect();
                if *ic == IcSpec::Wired {
                    j.push("ic".into());
                }
                j
            }
            ComponentSpec::Summer { inputs, .. } => {
                (1..=inputs.len()).map(|k| format!("in{k}")).collect()
            }
            ComponentSpec::Inverter { .. }
            | ComponentSpec::Pot { .. }
            | ComponentSpec::Squarer { .. } => vec!["in".into()],
            ComponentSpec::Reference { .. } => vec![],
        }
    }

    fn wire(&mut self) -> Feeds {
        let comps = &self.file.components;
        let mut feeds: Feeds = comps
            .iter()
            .map(|c| vec![None; Self::jacks(c).len()])
            .collect();
        let mut seen_to: HashMap<&str, usize> = HashMap::new();
        for (from, to) in &self.file.wires {
            let nth = seen_to.entry(to.as_str()).or_insert(0);
            let pos = self.locate("wires", to, *nth);
            *nth += 1;
            let src_idx = self.index.get(from.as_str()).copied();
            if src_idx.is_none() {
                let pos_from = self.locate("wires", from, 0);
                self.problem_at(
                    pos_from,
                    from,
                    format!("wire from unknown component `{from}`"),
                    "wires run from a component's name to a jack `NAME.inK`",
                );
            }
            let Some((comp, jack)) = to.split_once('.') else {
                self.problem_at(
                    pos,
                    to,
                    format!("`{to}` is not an input jack"),
                    "name jacks as `NAME.in1`, `NAME.in` or `NAME.ic`",
                );
                continue;
            };
            let Some(&ci) = self.index.get(comp) else {
                self.problem_at(
                    pos,
                    to,
                    format!("wire to unknown component `{comp}`"),
                    "check the spelling against the components list",
                );
                continue;
            };
            let jacks = Self::jacks(&comps[ci]);
            let Some(ji) = jacks.iter().position(|j| j == jack) else {
                let list = if jacks.is_empty() {
                    "none".to_string()
                } else {
                    jacks.join(", ")
                };
                self.problem_at(
                    pos,
                    to,
                    format!("{} `{comp}` has no jack `{jack}`", comps[ci].kind()),
                    &format!("its jacks are: {list}"),
                );
                continue;
            };
            if let Some(s) = src_idx {
                if let Some(prev) = feeds[ci][ji] {
                    let prev_name = comps[prev].name();
                    self.problem_at(
                        pos,
                        to,
                        format!("two outputs drive one input: `{prev_name}` and `{from}` both wired to `{to}`"),
                        "an input takes one patch cord; to add signals use another summer input",
                    );
                } else {
                    feeds[ci][ji] = Some(s);
                }
            }
        }
        for (ci, c) in comps.iter().enumerate() {
            for (ji, jack) in Self::jacks(c).iter().enumerate() {
                if feeds[ci][ji].is_none() && !self.jack_already_reported(c.name(), jack) {
                    let pos = self.at_component(c.name(), 0);
                    let name = c.name();
                    self.problem_at(
                        pos,
                        name,
                        format!("input `{name}.{jack}` is wired to nothing"),
                        "patch a cord to it, or remove the unused input from the list",
                    );
                }
            }
        }
        feeds
    }

    fn jack_already_reported(&self, comp: &str, jack: &str) -> bool {
        let full = format!("{comp}.{jack}");
        self.problems
            .0
            .iter()
            .any(|p| p.component.as_deref() == Some(full.as_str()))
    }

    fn is_algebraic(c: &ComponentSpec) -> bool {
        matches!(
            c,
            ComponentSpec::Summer { .. }
                | ComponentSpec::Inverter { .. }
                | ComponentSpec::Pot { .. }
                | ComponentSpec::Squarer { .. }
        )
    }

    /// Rejects any cycle of algebraic elements that passes through a squarer.
    fn check_squarer_loops(&mut self, feeds: &Feeds) {
        let comps = &self.file.components;
        for (q, c) in comps.iter().enumerate() {
            if !matches!(c, ComponentSpec::Squarer { .. }) {
                continue;
            }
            if let Some(cycle) = algebraic_path(comps, feeds, q) {
                let names: Vec<&str> = cycle.iter().map(|&i| comps[i].name()).collect();
                let pos = self.at_component(c.name(), 0);
                self.problem_at(
                    pos,
                    c.name(),
                    format!(
                        "loop through squarer with no integrator in it: {}",
                        names.join(" → ")
                    ),
                    "a squarer's output may reach its own input only through an integrator",
                );
            }
        }
    }

    fn build(
        &mut self,
        feeds: &Feeds,
        pots: BTreeMap<String, (f64, String)>,
        parameters: Vec<ParamValue>,
    ) -> Option<Program> {
        let comps = &self.file.components;
        let reference = self.file.machine.reference;
        // Numbering: states, then squarers in dependency order.
        let mut state_owner = Vec::new();
        let mut state_of = vec![usize::MAX; comps.len()];
        for (i, c) in comps.iter().enumerate() {
            if matches!(c, ComponentSpec::Integrator { .. }) {
                state_of[i] = state_owner.len();
                state_owner.push(i);
            }
        }
        let n = state_owner.len();
        let order = squarer_order(comps, feeds);
        let mut squarer_of = vec![usize::MAX; comps.len()];
        for (k, &q) in order.iter().enumerate() {
            squarer_of[q] = k;
        }
        let nb = n + 1 + order.len();
        // Linear algebraic unknowns.
        let linear: Vec<usize> = (0..comps.len())
            .filter(|&i| {
                matches!(
                    comps[i],
                    ComponentSpec::Summer { .. }
                        | ComponentSpec::Inverter { .. }
                        | ComponentSpec::Pot { .. }
                )
            })
            .collect();
        let mut lin_of = vec![usize::MAX; comps.len()];
        for (k, &i) in linear.iter().enumerate() {
            lin_of[i] = k;
        }
        let nl = linear.len();
        let gain_of = |i: usize, j: usize| -> f64 {
            match &comps[i] {
                ComponentSpec::Integrator { inputs, .. } | ComponentSpec::Summer { inputs, .. } => {
                    inputs.get(j).map_or(1.0, |&g| f64::from(g))
                }
                ComponentSpec::Pot { name } => pots.get(name).map_or(0.0, |p| p.0),
                _ => 1.0,
            }
        };
        // Direct (unsolved) contribution of a source to a row.
        let direct =
            |src: usize, scale: f64, m_row: &mut [f64], n_row: &mut [f64]| match &comps[src] {
                ComponentSpec::Integrator { .. } => n_row[state_of[src]] += scale,
                ComponentSpec::Reference { polarity, .. } => {
                    let sign = if *polarity == Polarity::Plus {
                        1.0
                    } else {
                        -1.0
                    };
                    n_row[n] += scale * sign * reference;
                }
                ComponentSpec::Squarer { .. } => n_row[n + 1 + squarer_of[src]] += scale,
                _ => m_row[lin_of[src]] += scale,
            };
        // (I - M) Y = N
        let mut mm = DMatrix::<f64>::identity(nl, nl);
        let mut nn = DMatrix::<f64>::zeros(nl, nb);
        for (k, &i) in linear.iter().enumerate() {
            let sign = if matches!(comps[i], ComponentSpec::Pot { .. }) {
                1.0
            } else {
                -1.0
            };
            let mut m_row = vec![0.0; nl];
            let mut n_row = vec![0.0; nb];
            for (j, f) in feeds[i].iter().enumerate() {
                direct(
                    f.expect("wired"),
                    sign * gain_of(i, j),
                    &mut m_row,
                    &mut n_row,
                );
            }
            for (j, v) in m_row.iter().enumerate() {
                mm[(k, j)] -= v;
            }
            for (j, v) in n_row.iter().enumerate() {
                nn[(k, j)] = *v;
            }
        }
        let solved = if nl == 0 {
            DMatrix::zeros(0, nb)
        } else {
            match mm.clone().lu().solve(&nn) {
                Some(y) if y.iter().all(|v| v.is_finite()) => y,
                _ => {
                    let names: Vec<&str> = linear.iter().map(|&i| comps[i].name()).collect();
                    let first = names.first().copied().unwrap_or("board");
                    let pos = self.at_component(first, 0);
                    self.problem_at(pos, first, "the algebraic loop through summers and pots has no unique solution (loop gain exactly 1)".into(), "change a pot in the loop or break it with an integrator");
                    return None;
                }
            }
        };
        let output_of = |i: usize| -> Row {
            match &comps[i] {
                ComponentSpec::Integrator { .. } => Row(vec![(state_of[i], 1.0)]),
                ComponentSpec::Reference { polarity, .. } => Row(vec![(
                    n,
                    if *polarity == Polarity::Plus {
                        reference
                    } else {
                        -reference
                    },
                )]),
                ComponentSpec::Squarer { .. } => Row(vec![(n + 1 + squarer_of[i], 1.0)]),
                _ => {
                    let r: Vec<f64> = solved.row(lin_of[i]).iter().copied().collect();
                    Row::from_dense(&r)
                }
            }
        };
        let outputs: Vec<Row> = (0..comps.len()).map(output_of).collect();
        let combine = |terms: &[(usize, f64)]| -> Row {
            let mut dense = vec![0.0; nb];
            for &(src, g) in terms {
                for &(b, c) in &outputs[src].0 {
                    dense[b] += g * c;
                }
            }
            Row::from_dense(&dense)
        };
        let mut components = Vec::with_capacity(comps.len());
        let mut derivatives = vec![Row::default(); n];
        let mut squarer_inputs = vec![Row::default(); order.len()];
        let mut ic = vec![0.0; n];
        for (i, c) in comps.iter().enumerate() {
            let n_in = match c {
                ComponentSpec::Integrator { inputs, .. } => inputs.len(),
                _ => feeds[i].len(),
            };
            let inputs: Vec<(usize, f64)> = (0..n_in)
                .map(|j| (feeds[i][j].expect("wired"), gain_of(i, j)))
                .collect();
            let kind = match c {
                ComponentSpec::Integrator {
                    ic: ic_spec, name, ..
                } => {
                    let s = state_of[i];
                    let neg: Vec<(usize, f64)> = inputs.iter().map(|&(src, g)| (src, -g)).collect();
                    derivatives[s] = combine(&neg);
                    ic[s] = match ic_spec {
                        IcSpec::Zero => 0.0,
                        IcSpec::Volts(v) => *v,
                        IcSpec::Wired => {
                            let row = &outputs[feeds[i][n_in].expect("wired")];
                            if row.0.iter().any(|&(b, _)| b != n) {
                                let pos = self.at_component(name, 0);
                                self.problem_at(
                                    pos,
                                    name,
                                    "the IC jack must be fed from the reference through pots"
                                        .into(),
                                    "patch the IC from a reference supply via a pot",
                                );
                            }
                            -row.coef(n)
                        }
                    };
                    if !ic[s].is_finite() || ic[s].abs() > reference {
                        let pos = self.at_component(name, 0);
                        self.problem_at(
                            pos,
                            name,
                            format!(
                                "initial condition {} V is beyond the ±{reference} V reference",
                                ic[s]
                            ),
                            "rescale the variable so its IC fits the machine",
                        );
                    }
                    Kind::Integrator { state: s }
                }
                ComponentSpec::Summer { .. } => Kind::Summer,
                ComponentSpec::Inverter { .. } => Kind::Inverter,
                ComponentSpec::Pot { .. } => Kind::Pot,
                ComponentSpec::Squarer { .. } => {
                    squarer_inputs[squarer_of[i]] = outputs[feeds[i][0].expect("wired")].clone();
                    Kind::Squarer {
                        order: squarer_of[i],
                    }
                }
                ComponentSpec::Reference { .. } => Kind::Reference,
            };
            components.push(Component {
                name: c.name().to_string(),
                kind,
                output: outputs[i].clone(),
                inputs,
            });
        }
        let variables = self.variables();
        let meters = self.meters(&components, &variables, &state_of);
        let recorder = self.recorder();
        let m = &self.file.machine;
        let t = self
            .sheet
            .and_then(|s| s.sheet.time.as_ref())
            .unwrap_or(&self.file.time);
        if !(t.problem_per_macsec > 0.0 && t.real_seconds_per_macsec > 0.0) {
            let pos = self.at_key("time");
            self.problem_at(
                pos,
                "time",
                "time scale factors must be positive".into(),
                "e.g. problem_per_macsec: 1.0, real_seconds_per_macsec: 1.0",
            );
        }
        Some(Program {
            title: self.file.title.clone(),
            reference,
            options: RunOptions {
                step: m.step,
                max_time: m.max_time,
                settle_tolerance: m.settle_tolerance,
                settle_window: m.settle_window,
                record_interval: m.record_interval,
                divergence_limit: 1e4 * reference,
            },
            time: TimeScale {
                problem_per_macsec: t.problem_per_macsec,
                problem_unit: t.problem_unit.clone(),
                real_seconds_per_macsec: t.real_seconds_per_macsec,
            },
            components,
            state_owner,
            ic,
            derivatives,
            squarer_inputs,
            variables,
            meters,
            recorder,
            pots: pots.into_iter().map(|(k, (v, o))| (k, v, o)).collect(),
            parameters,
            criteria: self
                .sheet
                .map(|s| s.sheet.criteria.clone())
                .unwrap_or_default(),
            sheet: self.sheet.map(|s| s.sheet.title.clone()),
        })
    }

    fn variables(&mut self) -> Vec<Variable> {
        let mut out = Vec::new();
        if let Some(sheet) = self.sheet {
            for name in sheet.sheet.scales.keys() {
                if !self.file.variables.iter().any(|v| &v.name == name) {
                    let (src, (l, c)) = locate_in(&[&sheet.source], "scales", name, 0);
                    self.problems.push(
                        Problem::new(format!(
                            "scale factor for `{name}`, which the board does not declare"
                        ))
                        .at(src, l, c)
                        .component(name)
                        .with_hint(
                            "the sheet's `scales` name variables of the board's `variables`",
                        ),
                    );
                }
            }
        }
        let sheet = self.sheet;
        let scale_of = move |name: &str, board: f64| -> f64 {
            sheet
                .and_then(|s| s.sheet.scales.get(name).copied())
                .unwrap_or(board)
        };
        for (k, v) in self.file.variables.iter().enumerate() {
            let pos = self.locate("variables", &v.at, 0);
            match self.index.get(v.at.as_str()) {
                None => self.problem_at(
                    pos,
                    &v.name,
                    format!(
                        "variable `{}` is declared at unknown component `{}`",
                        v.name, v.at
                    ),
                    "name the amplifier whose output carries it",
                ),
                Some(&at) => {
                    let volts_per_unit = scale_of(&v.name, v.volts_per_unit);
                    if !(volts_per_unit.is_finite() && volts_per_unit != 0.0) {
                        self.problem_at(
                            pos.clone(),
                            &v.name,
                            format!(
                                "scale factor {} V/{} is not usable",
                                v.volts_per_unit, v.unit
                            ),
                            "give volts per unit, non-zero",
                        );
                    }
                    if self.file.variables[..k].iter().any(|w| w.name == v.name) {
                        self.problem_at(
                            pos,
                            &v.name,
                            format!("variable `{}` is declared twice", v.name),
                            "give each variable one scale factor",
                        );
                    }
                    out.push(Variable {
                        name: v.name.clone(),
                        unit: v.unit.clone(),
                        at,
                        volts_per_unit,
                    });
                }
            }
        }
        out
    }

    fn recorder(&mut self) -> Vec<usize> {
        let mut out = Vec::new();
        for name in &self.file.recorder {
            match self.index.get(name.as_str()) {
                Some(&i) => out.push(i),
                None => {
                    let pos = self.locate("recorder", name, 0);
                    self.problem_at(
                        pos,
                        name,
                        format!("recorder channel `{name}` is not a component"),
                        "list amplifier names to trace",
                    );
                }
            }
        }
        out
    }

    fn meters(&mut self, comps: &[Component], vars: &[Variable], state_of: &[usize]) -> Vec<Meter> {
        let mut out = Vec::new();
        for m in &self.file.meters {
            let pos = self.locate("meters", &m.integrator, 0);
            let Some(&i) = self.index.get(m.integrator.as_str()) else {
                self.problem_at(
                    pos,
                    &m.name,
                    format!(
                        "meter `{}` reads unknown component `{}`",
                        m.name, m.integrator
                    ),
                    "name the integrator that integrates the squarer",
                );
                continue;
            };
            match trace_meter(
                comps,
                vars,
                i,
                self.file.machine.reference,
                m.variable.as_deref(),
            ) {
                Ok((after, squarer, before, variable)) => {
                    if let ComponentSpec::Integrator { ic, .. } = &self.file.components[i]
                        && *ic != IcSpec::Zero
                    {
                        self.problem_at(
                            pos,
                            &m.name,
                            "a meter integrator must start from 0 V".into(),
                            "remove its initial condition",
                        );
                    }
                    out.push(Meter {
                        name: m.name.clone(),
                        component: i,
                        state: state_of[i],
                        variable,
                        after_squarer: after,
                        squarer,
                        before_squarer: before,
                    });
                }
                Err(msg) => self.problem_at(
                    pos,
                    &m.name,
                    msg,
                    "a meter is: variable → (pots) → squarer → (pots) → integrator with one input",
                ),
            }
        }
        out
    }
}

type MeterChain = (Vec<Link>, Link, Vec<Link>, usize);

/// Follows a meter integrator's input back through pots and inverters to a
/// squarer, and the squarer's input back to a declared variable.
fn trace_meter(
    comps: &[Component],
    vars: &[Variable],
    meter: usize,
    reference: f64,
    wanted: Option<&str>,
) -> Result<MeterChain, String> {
    let c = &comps[meter];
    if !matches!(c.kind, Kind::Integrator { .. }) {
        return Err(format!(
            "`{}` is a {}, not an integrator",
            c.name,
            c.kind.label()
        ));
    }
    if c.inputs.len() != 1 {
        return Err(format!(
            "meter integrator `{}` has {} inputs; it needs exactly one",
            c.name,
            c.inputs.len()
        ));
    }
    let mut after = vec![Link::IntegratorGain(c.inputs[0].1)];
    let mut cur = c.inputs[0].0;
    let squarer = loop {
        let k = &comps[cur];
        match k.kind {
            Kind::Pot => after.push(Link::Pot {
                name: k.name.clone(),
                setting: k.inputs[0].1,
            }),
            Kind::Inverter => after.push(Link::Inverter(k.name.clone())),
            Kind::Squarer { .. } => {
                break Link::Squarer {
                    name: k.name.clone(),
                    reference,
                };
            }
            _ => {
                return Err(format!(
                    "meter input reaches {} `{}` before any squarer",
                    k.kind.label(),
                    k.name
                ));
            }
        }
        cur = k.inputs[0].0;
    };
    let mut before = Vec::new();
    cur = comps[cur].inputs[0].0;
    loop {
        if let Some(v) = vars
            .iter()
            .position(|v| v.at == cur && wanted.is_none_or(|w| v.name == w))
        {
            return Ok((after, squarer, before, v));
        }
        let k = &comps[cur];
        match k.kind {
            Kind::Pot => before.push(Link::Pot {
                name: k.name.clone(),
                setting: k.inputs[0].1,
            }),
            Kind::Inverter => before.push(Link::Inverter(k.name.clone())),
            _ => {
                return Err(format!(
                    "the squarer's input `{}` carries no declared variable",
                    k.name
                ));
            }
        }
        cur = k.inputs[0].0;
    }
}

/// A cycle of algebraic components from `start` back to itself, if any.
fn algebraic_path(comps: &[ComponentSpec], feeds: &Feeds, start: usize) -> Option<Vec<usize>> {
    // Depth-first search upstream through algebraic components.
    let mut stack = vec![(start, 0usize)];
    let mut on_path = vec![false; comps.len()];
    let mut done = vec![false; comps.len()];
    on_path[start] = true;
    while let Some(&mut (node, ref mut next)) = stack.last_mut() {
        let srcs = &feeds[node];
        if *next < srcs.len() {
            let s = srcs[*next];
            *next += 1;
            let Some(s) = s else { continue };
            if s == start {
                // The stack runs upstream; signals flow the other way.
                let mut cycle = vec![start];
                cycle.extend(stack.iter().skip(1).rev().map(|&(n, _)| n));
                cycle.push(start);
                return Some(cycle);
            }
            if Compiler::is_algebraic(&comps[s]) && !on_path[s] && !done[s] {
                on_path[s] = true;
                stack.push((s, 0));
            }
        } else {
            on_path[node] = false;
            done[node] = true;
            stack.pop();
        }
    }
    None
}

/// Squarers ordered so each comes after every squarer that feeds it through
/// algebraic components (requires no loop through a squarer).
fn squarer_order(comps: &[ComponentSpec], feeds: &Feeds) -> Vec<usize> {
    let is_sq = |i: usize| matches!(comps[i], ComponentSpec::Squarer { .. });
    let mut order = Vec::new();
    let mut placed = vec![false; comps.len()];
    fn visit(
        i: usize,
        comps: &[ComponentSpec],
        feeds: &Feeds,
        placed: &mut [bool],
        order: &mut Vec<usize>,
        seen: &mut [bool],
    ) {
        if seen[i] {
            return;
        }
        seen[i] = true;
        for s in feeds[i].iter().flatten() {
            if Compiler::is_algebraic(&comps[*s]) {
                visit(*s, comps, feeds, placed, order, seen);
            }
        }
        if matches!(comps[i], ComponentSpec::Squarer { .. }) && !placed[i] {
            placed[i] = true;
            order.push(i);
        }
    }
    for i in 0..comps.len() {
        if is_sq(i) {
            let mut seen = vec![false; comps.len()];
            visit(i, comps, feeds, &mut placed, &mut order, &mut seen);
        }
    }
    order
}
