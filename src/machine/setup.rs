//! What the operator set up, the compiler's product beside the
//! [`Program`]: the board's and sheet's titles, the pot settings and
//! physical parameters in force with where each came from, and the sheet's
//! criteria and objective. The program holds the equations; this holds the
//! names and numbers that studies and views need to say what was run. Its
//! types are its own: nothing here knows the file format.

use std::collections::BTreeMap;
use std::ops::Deref;

use crate::machine::program::{Meter, Program};

/// How a parameter maps to its pot setting.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Law {
    /// `setting = pot_per_unit × |value|`.
    #[default]
    Proportional,
    /// `setting = pot_per_unit / value` (value > 0).
    Reciprocal,
}

/// A weighted criterion of the sheet: a sum of meters' readings.
#[derive(Debug, Clone, PartialEq)]
pub struct Criterion {
    /// Name of the machine-reading criterion (`R`).
    pub name: String,
    /// Where it comes from (`Eq. 3.9`).
    pub source: String,
    /// Meter name → weight on `∫ e² dτ` (V²·macsec), the paper's readings.
    pub machine_weights: BTreeMap<String, f64>,
    /// Meter name → weight on the physical mean square, for `r`.
    pub physical_weights: BTreeMap<String, f64>,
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
    /// Short description for sheets and reports; `sheet` is the pot sheet's
    /// path, if one is in use.
    pub fn describe(&self, sheet: Option<&std::path::Path>) -> String {
        match self {
            Origin::Board => "board".into(),
            Origin::Sheet => sheet.map_or("sheet".into(), |s| format!("sheet {}", s.display())),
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
    /// Further pots the value sets, each through its own law.
    pub also: Vec<Drive>,
    /// Where the value came from.
    pub origin: Origin,
}

/// One pot (and perhaps its inverted-feed twin) a parameter sets, through
/// a law.
#[derive(Debug, Clone, PartialEq)]
pub struct Drive {
    /// Pot for values ≥ 0.
    pub pot: String,
    /// Pot for values < 0, if patched.
    pub negative_pot: Option<String>,
    /// The mapping law.
    pub law: Law,
    /// Pot setting per unit (or setting × value for a reciprocal law).
    pub pot_per_unit: f64,
}

impl Drive {
    /// The pot settings `value` asks of this drive (possibly outside 0…1).
    pub fn settings(&self, value: f64) -> Vec<(String, f64)> {
        match self.law {
            Law::Reciprocal => vec![(self.pot.clone(), self.pot_per_unit / value)],
            Law::Proportional => {
                let k = self.pot_per_unit * value.abs();
                match (&self.negative_pot, value < 0.0) {
                    (Some(neg), true) => vec![(self.pot.clone(), 0.0), (neg.clone(), k)],
                    (Some(neg), false) => vec![(self.pot.clone(), k), (neg.clone(), 0.0)],
                    (None, _) => vec![(self.pot.clone(), self.pot_per_unit * value)],
                }
            }
        }
    }

    /// The pots this drive may set.
    pub fn pots(&self) -> impl Iterator<Item = &str> {
        std::iter::once(self.pot.as_str()).chain(self.negative_pot.as_deref())
    }
}

impl ParamValue {
    /// Every drive of the value: the first pot's, then the `also` pots'.
    pub fn drives(&self) -> Vec<Drive> {
        let first = Drive {
            pot: self.pot.clone(),
            negative_pot: self.negative_pot.clone(),
            law: self.law,
            pot_per_unit: self.pot_per_unit,
        };
        std::iter::once(first)
            .chain(self.also.iter().cloned())
            .collect()
    }

    /// The pot settings this value asks for (possibly outside 0…1; the
    /// compiler refuses those with a repatch hint).
    pub fn pot_settings(&self) -> Vec<(String, f64)> {
        self.drives()
            .iter()
            .flat_map(|d| d.settings(self.value))
            .collect()
    }

    /// Every pot the value may set, on either sign.
    pub fn pots(&self) -> Vec<String> {
        self.drives()
            .iter()
            .flat_map(|d| d.pots().map(str::to_string).collect::<Vec<_>>())
            .collect()
    }
}

/// The set-up of a compiled board: everything but the equations.
#[derive(Debug, Clone)]
pub struct Setup {
    /// Board title.
    pub title: String,
    /// Title of the pot sheet in use, if any.
    pub sheet: Option<String>,
    /// Pot settings in force: (name, setting, where it came from).
    pub pots: Vec<(String, f64, String)>,
    /// Physical parameters in force.
    pub parameters: Vec<ParamValue>,
    /// The sheet's weighted criteria.
    pub criteria: Vec<Criterion>,
    /// The sheet's `objective` as the sheet or board spells it (checked to
    /// name a criterion or a meter), if the sheet gives one.
    pub objective: Option<String>,
    /// `--seed`: the noise generators' new first seed, if given
    /// ([`crate::machine::compiler::Settings::seed`]).
    pub seed: Option<u64>,
}

impl Setup {
    /// The names an objective may take, in order of precedence: the
    /// sheet's criteria, then the board's meters.
    pub fn objective_names<'n>(&'n self, meters: &'n [Meter]) -> Vec<&'n str> {
        self.criteria
            .iter()
            .map(|c| c.name.as_str())
            .chain(meters.iter().map(|m| m.name.as_str()))
            .collect()
    }
}

/// What the compiler makes of a board and its settings: the equations and,
/// beside them, the set-up. It reads as its [`Program`] (the engine and the
/// analyses take `&Program`), and the studies and views that must say what
/// was run read its [`Setup`].
#[derive(Debug, Clone)]
pub struct Compiled {
    /// The equations.
    pub program: Program,
    /// The set-up.
    pub setup: Setup,
}

impl Deref for Compiled {
    type Target = Program;

    fn deref(&self) -> &Program {
        &self.program
    }
}
