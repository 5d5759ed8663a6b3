//! Resolving settings: the board's own pots, the pot sheet, the physical
//! parameters (`K1`–`K4`, `T`) and the `--pot` / `--set` overrides, merged
//! into one pot table, each setting with where it came from. Settings past
//! 1.0000 are refused with the repatch that would serve.

use crate::machine::number::{Quantity, show};
use std::collections::BTreeMap;
use std::path::Path;

use super::Compiler;
use super::places::Loc;
use crate::machine::board::{self, BoardFile, LoadedSheet};
use crate::machine::diagnostics::{Problem, SourceText, locate_in, number};
use crate::machine::setup::{Drive, Law, Origin, ParamValue};

/// The most gain-10 summers a repatch hint proposes in series; a coefficient
/// past that is a scale factor to change, not a patch.
const MAX_SUMMERS: i32 = 3;

/// Pot settings and where they come from, applied over the board's own sheet.
#[derive(Debug, Clone, Default)]
pub struct Settings<'a> {
    /// A pot sheet file, overriding the board's `pots`, scales and parameters.
    pub sheet: Option<&'a LoadedSheet>,
    /// Single pot overrides (`--pot P1=0.25`), applied last.
    pub overrides: Vec<(String, f64)>,
    /// Parameter values (`--set K3=250`), applied over the sheet's.
    pub sets: Vec<(String, f64)>,
    /// The machine's imperfections (`--machine 1960`), replacing the
    /// sheet's and the board's profile.
    pub profile: Option<crate::machine::profile::Profile>,
    /// `--seed N`: every noise generator reseeded, generator `j` of the
    /// board (in file order, parts included) with `N + j·2³²`; `None`
    /// keeps the seeds the board gives.
    pub seed: Option<u64>,
}

impl Settings<'_> {
    /// The pot sheet's path, if one is in use.
    pub fn sheet_path(&self) -> Option<&Path> {
        self.sheet.map(|s| s.source.path.as_path())
    }
}

/// The name among `names` that `given` most likely means: the same but for
/// case, or the closest by Jaro–Winkler similarity (at least 0.8).
pub fn did_you_mean<'n>(given: &str, names: impl IntoIterator<Item = &'n str>) -> Option<&'n str> {
    let mut best: Option<(&str, f64)> = None;
    for n in names {
        if n.eq_ignore_ascii_case(given) {
            return Some(n);
        }
        let score = strsim::jaro_winkler(&n.to_ascii_lowercase(), &given.to_ascii_lowercase());
        if score >= 0.8 && best.is_none_or(|(_, b)| score > b) {
            best = Some((n, score));
        }
    }
    best.map(|(n, _)| n)
}

/// The name among `names` that `given` is: itself, or else the first name
/// that matches it but for case (`names` in order of precedence). `Err`
/// carries the name it most likely means, as [`did_you_mean`] finds it.
pub fn resolve_name<'n>(given: &str, names: &[&'n str]) -> Result<&'n str, Option<&'n str>> {
    if let Some(n) = names.iter().find(|n| **n == given) {
        return Ok(n);
    }
    if let Some(n) = names.iter().find(|n| n.eq_ignore_ascii_case(given)) {
        return Ok(n);
    }
    Err(did_you_mean(given, names.iter().copied()))
}

/// `given`, or the name of `names` it matches but for case.
fn canonical<'n>(given: &'n str, names: &[&'n str]) -> &'n str {
    if names.contains(&given) {
        return given;
    }
    names
        .iter()
        .find(|n| n.eq_ignore_ascii_case(given))
        .copied()
        .unwrap_or(given)
}

/// The set-up's law for the file's.
fn law(l: board::Law) -> Law {
    match l {
        board::Law::Proportional => Law::Proportional,
        board::Law::Reciprocal => Law::Reciprocal,
    }
}

/// The parameter values in force: board defaults, then the sheet, then
/// `--set` (names matched regardless of case). Not validated.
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
                law: law(p.law),
                pot: p.pot.clone(),
                negative_pot: p.negative_pot.clone(),
                also: p
                    .also
                    .iter()
                    .map(|d| Drive {
                        pot: d.pot.clone(),
                        negative_pot: d.negative_pot.clone(),
                        law: law(d.law),
                        pot_per_unit: d.pot_per_unit,
                    })
                    .collect(),
                origin: Origin::Board,
            };
            if let Some(s) = settings.sheet.and_then(|s| s.sheet.parameters.get(&p.name)) {
                v.value = s.value;
                v.pot_per_unit = s.pot_per_unit;
                v.origin = Origin::Sheet;
            }
            if let Some((_, x)) = settings
                .sets
                .iter()
                .rev()
                .find(|(n, _)| n.eq_ignore_ascii_case(&p.name))
            {
                v.value = *x;
                v.origin = Origin::Set;
            }
            v
        })
        .collect()
}

/// The pot settings in force: the board's own, then the sheet's, then those
/// set by parameters, then the `--pot` overrides (names matched regardless
/// of case), each later one replacing an earlier. Not validated.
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
    let pots: Vec<&str> = board
        .components
        .iter()
        .filter(|c| c.as_pot().is_some())
        .map(|c| c.name())
        .collect();
    for (k, v) in &settings.overrides {
        merged.insert(canonical(k, &pots).to_string(), (*v, Origin::Override));
    }
    merged
}

/// The first problem of parameter `p`'s scaling or value (`value` its
/// `NAME = VALUE UNIT`), with where it was given: a pot per unit that is
/// not positive and finite (the sheet's for the first pot, else the
/// board's), a value that is not finite (or not positive for a reciprocal
/// law), a negative value for a drive without an inverted feed.
fn scaling_problem(p: &ParamValue, value: &str) -> Option<(Problem, Origin)> {
    let problem =
        |message: String, hint: String| Problem::new(message).component(&p.name).with_hint(hint);
    let drives = p.drives();
    if let Some(d) = drives
        .iter()
        .find(|d| !(d.pot_per_unit.is_finite() && d.pot_per_unit > 0.0))
    {
        let q = problem(
            format!(
                "{}: pot_per_unit = {} (pot {}) is not usable",
                p.name,
                number(d.pot_per_unit),
                d.pot
            ),
            "give the pot setting per unit as a positive, finite number".into(),
        );
        let origin = if d.pot == p.pot {
            Origin::Sheet
        } else {
            Origin::Board
        };
        return Some((q, origin));
    }
    let reciprocal = drives.iter().any(|d| d.law == Law::Reciprocal);
    if !p.value.is_finite() || (reciprocal && p.value <= 0.0) {
        let q = problem(
            format!("{value} is not a usable value"),
            "give a positive, finite value".into(),
        );
        return Some((q, p.origin.clone()));
    }
    let d = drives
        .iter()
        .find(|d| p.value < 0.0 && d.law == Law::Proportional && d.negative_pot.is_none())?;
    let q = problem(
        format!(
            "{value} is negative, and this patch has no inverted feed for pot {} of {}",
            d.pot, p.name
        ),
        format!(
            "patch a second pot from the inverted signal and name it as the `negative_pot` beside {} of {}",
            d.pot, p.name
        ),
    );
    Some((q, p.origin.clone()))
}

impl<'a> Compiler<'a> {
    /// The checked pot table: name → (setting, where it came from).
    pub(super) fn pot_settings(&mut self, settings: &Settings) -> BTreeMap<String, (f64, String)> {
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
                if matches!(origin, Origin::Sheet) && !self.is_pot(name) {
                    // A sheet made for the whole board names its other pots.
                    self.missing(super::parts::Missing::Sheet);
                }
            }
        }
        let merged: BTreeMap<String, (f64, String)> = table
            .into_iter()
            .map(|(k, (v, o))| (k, (v, o.describe(settings.sheet_path()))))
            .collect();
        for c in &self.file.components {
            if let Some(pot) = c.as_pot()
                && !merged.contains_key(&pot.name)
            {
                let name = &pot.name;
                let pos = self.at_component(name, 0);
                self.problem_at(
                    pos,
                    name,
                    format!("pot `{name}` has no setting"),
                    "give it one in the board's `pots`, a pot sheet, or --pot NAME=VALUE",
                );
                self.missing(super::parts::Missing::Setting);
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
        self.check_sets(settings, &names, &list);
        self.check_driven_pots(settings);
        self.check_sheet_parameters(settings, &names, &list);
        for p in parameter_table(self.file, settings) {
            self.check_parameter_pots(&p);
            let found = self.value_problems(settings, &p);
            self.problems.0.extend(found);
        }
    }

    /// Every `--set` names a parameter of the board (`names`, listed in
    /// `list`).
    fn check_sets(&mut self, settings: &Settings, names: &[&str], list: &str) {
        for (n, _) in &settings.sets {
            if !names.iter().any(|p| p.eq_ignore_ascii_case(n)) {
                let hint = match did_you_mean(n, names.iter().copied()) {
                    Some(m) => format!("did you mean {m}? The parameters are: {list}"),
                    None => format!("the parameters are: {list}"),
                };
                self.problems.push(
                    Problem::new(format!("`{n}` is not a parameter of this board"))
                        .component(n)
                        .with_hint(hint),
                );
            }
        }
    }

    /// No `--pot` on a pot that a parameter drives: it would leave the
    /// parameter's value saying one thing and the pot another.
    fn check_driven_pots(&mut self, settings: &Settings) {
        for p in parameter_table(self.file, settings) {
            for (pot, _) in p.pot_settings() {
                if let Some((given, v)) = settings
                    .overrides
                    .iter()
                    .find(|(o, _)| o.eq_ignore_ascii_case(&pot))
                {
                    let message = if p.origin == Origin::Set {
                        format!(
                            "--pot {given}={} and --set {}={} both set pot {pot}",
                            number(*v),
                            p.name,
                            number(p.value)
                        )
                    } else {
                        format!(
                            "--pot {given}={} sets pot {pot}, which the parameter {} drives",
                            number(*v),
                            p.name
                        )
                    };
                    self.problems.push(Problem::new(message).component(&pot).with_hint(format!(
                        "{} drives {pot} through its scale factor: give --set {}=VALUE instead (the pot follows)",
                        p.name, p.name
                    )));
                }
            }
        }
    }

    /// Every parameter the sheet sets is one of the board's (`names`,
    /// listed in `list`).
    fn check_sheet_parameters(&mut self, settings: &Settings, names: &[&str], list: &str) {
        let Some(s) = settings.sheet else {
            return;
        };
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

    /// The pots parameter `p` sets are pots of the board.
    fn check_parameter_pots(&mut self, p: &ParamValue) {
        for pot in &p.pots() {
            if !self.is_pot(pot) {
                let loc = self.locate("parameters", &p.name, 0);
                self.problem_at(
                    loc,
                    &p.name,
                    format!(
                        "parameter {} sets `{pot}`, which is not a pot on this board",
                        p.name
                    ),
                    "name a pot in `pot` / `negative_pot` (or in `also`)",
                );
            }
        }
        let pots = p.pots();
        for (i, pot) in pots.iter().enumerate() {
            if pots[..i].contains(pot) {
                let loc = self.locate("parameters", &p.name, 0);
                self.problem_at(
                    loc,
                    &p.name,
                    format!("parameter {} names pot `{pot}` twice", p.name),
                    "name each pot once among `pot`, `negative_pot` and `also`",
                );
            }
        }
    }

    /// The problems of parameter `p`'s value and scaling, each placed where
    /// it was written: the sheet, the board, or the command line (`--set`,
    /// no place).
    fn value_problems(&self, settings: &Settings, p: &ParamValue) -> Vec<Problem> {
        let value = format!("{} = {} {}", p.name, number(p.value), p.unit)
            .trim_end()
            .to_string();
        let in_sheet = settings
            .sheet
            .filter(|s| s.sheet.parameters.contains_key(&p.name));
        let place = |origin: &Origin| -> Option<Loc> {
            match (origin, in_sheet) {
                (Origin::Set, _) => None,
                (_, Some(s)) => Some(locate_in(&[&s.source], "parameters", &p.name, 0)),
                (_, None) => Some(self.resolve(&self.locate("parameters", &p.name, 0))),
            }
        };
        let placed = |q: Problem, origin: &Origin| match place(origin) {
            Some((src, (l, c))) => q.at(src, l, c),
            None => q,
        };
        if let Some((q, origin)) = scaling_problem(p, &value) {
            return vec![placed(q, &origin)];
        }
        let problem = |message: String, hint: String| {
            Problem::new(message).component(&p.name).with_hint(hint)
        };
        p.pot_settings()
            .into_iter()
            .filter(|&(_, k)| k > 1.0 || k.is_nan())
            .map(|(pot, k)| {
                let q = problem(
                    format!(
                        "{value} needs pot {pot} at {}, above 1.0000",
                        show(k, Quantity::Pot)
                    ),
                    self.repatch_hint(&pot, k),
                );
                placed(q, &p.origin)
            })
            .collect()
    }

    /// What repatch would let pot `pot` serve a setting of `k` > 1: the
    /// cord moved to a gain-10 input and as many gain-10 summers between
    /// the pot and the jack as bring the pot to 1 or below, with the
    /// product that gives the coefficient back and, when an odd number of
    /// summers inverts the signal, what restores its sign.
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
                Some((to.clone(), *c.kind().gains().get(j.checked_sub(1)?)?))
            })
            .collect();
        let Some((jack, gain)) = fed.first() else {
            return "feed the pot's output into a gain-10 input or through another amplifier"
                .into();
        };
        let (jack, gain) = (jack.as_str(), f64::from(*gain));
        // The coefficient from the pot's input to the jack, and the
        // gain-10 summers it takes with the cord on a gain-10 input.
        let coefficient = k * gain;
        let Some(summers) = (0..=MAX_SUMMERS).find(|&n| coefficient <= 10f64.powi(n + 1)) else {
            return format!(
                "{pot} feeds {jack} at gain {gain}: a coefficient of {} is past what {MAX_SUMMERS} gain-10 summers serve; lower that variable's scale factor",
                number(coefficient)
            );
        };
        let setting = coefficient / 10f64.powi(summers + 1);
        let product = format!(
            "pot {}{} × 10 (input) = {}",
            show(setting, Quantity::Pot),
            " × 10 (summer)".repeat(summers as usize),
            number(coefficient)
        );
        let sign = match summers {
            0 => String::new(),
            1 => "; the summer inverts the signal, so feed the pot from the inverted signal or follow the summer with an inverter".into(),
            n if n % 2 == 1 => format!("; {n} summers invert the signal, so feed the pot from the inverted signal or add an inverter"),
            n => format!("; the {n} summers' inversions cancel"),
        };
        let summers_text = match summers {
            1 => format!("a gain-10 summer between the pot and {jack}"),
            n => format!("{n} gain-10 summers in series between the pot and {jack}"),
        };
        match (gain == 1.0, summers) {
            (true, 0) => format!(
                "{pot} feeds {jack} at gain 1: move its cord to a gain-10 input (the pot would then read {})",
                show(setting, Quantity::Pot)
            ),
            (true, _) => format!(
                "{pot} feeds {jack} at gain 1: move its cord to a gain-10 input and put {summers_text}: {product}{sign}"
            ),
            (false, _) => format!(
                "{pot} already feeds {jack} at gain 10: put {summers_text}: {product}{sign}; or lower that variable's scale factor"
            ),
        }
    }

    /// A problem if the pot sheet plainly belongs to another board: most of
    /// its pots (and at least three) are not on this one.
    pub(super) fn foreign_sheet(&self, settings: &Settings) -> Option<Problem> {
        let sheet = settings.sheet?;
        let pots: Vec<&String> = sheet.sheet.pots.keys().collect();
        // Before the names are checked, so not through the name index.
        let board_pots: std::collections::HashSet<&str> = self.pot_names().into_iter().collect();
        let foreign: Vec<&str> = pots
            .iter()
            .filter(|p| !board_pots.contains(p.as_str()))
            .map(|p| p.as_str())
            .collect();
        if foreign.len() < 3 || 2 * foreign.len() <= pots.len() {
            return None;
        }
        let src = &sheet.source;
        let (l, c) = src.position(src.text.find("pots").unwrap_or(0));
        let shown: Vec<&str> = foreign.iter().take(4).copied().collect();
        Some(
            Problem::new(format!(
                "this sheet belongs to another board: {} of its {} pots ({}{}) are not on `{}`",
                foreign.len(),
                pots.len(),
                shown.join(", "),
                if foreign.len() > shown.len() {
                    ", …"
                } else {
                    ""
                },
                self.file.title
            ))
            .at(src, l, c)
            .component("pots")
            .with_hint(
                "give the pot sheet made for this board, or the board this sheet was made for",
            ),
        )
    }

    /// Whether `name` is a pot on this board (through the name index, so
    /// once the names are checked).
    fn is_pot(&self, name: &str) -> bool {
        self.index
            .get(name)
            .is_some_and(|&i| self.file.components[i].as_pot().is_some())
    }

    /// What is wrong with setting `name` to `v`, if anything.
    fn pot_problem(&self, name: &str, v: f64) -> Option<Problem> {
        let p = if !self.is_pot(name) {
            let pots = self.pot_names();
            let hint = match did_you_mean(name, pots.iter().copied()) {
                Some(m) => format!("did you mean {m}? The pots are: {}", pots.join(", ")),
                None => format!("the pots are: {}", pots.join(", ")),
            };
            Problem::new(format!("`{name}` is not a pot on this board")).with_hint(hint)
        } else if !(0.0..=1.0).contains(&v) {
            Problem::new(format!("pot setting {} is outside 0.0000…1.0000", number(v))).with_hint(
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
            .filter(|c| c.as_pot().is_some())
            .map(|c| c.name())
            .collect()
    }
}
