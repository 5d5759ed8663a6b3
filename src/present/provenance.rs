//! Where a run's numbers came from: the board and sheet files, the
//! parameters and pots in force, the criterion weights, the machine profile
//! and its seed, and the program's version. Built once per run
//! ([`Provenance::of`]) and written into every file a run leaves (the
//! readings CSV, the trace CSV's comment lines, every `--json` view), so a
//! file read back later says what made it, and `--compare` can tell when
//! two runs are not of one board and criterion ([`Provenance::mismatches`]).

use std::path::Path;

use serde::Serialize;

use crate::machine::number::exact;
use crate::machine::profile::Profile;
use crate::machine::setup::Compiled;

/// The readings-CSV row kind of a pot's dial in force.
const POT_ROW: &str = "pot";

/// The program's version, as `anacomp --version` prints it.
pub const VERSION: &str = env!("CARGO_PKG_VERSION");

/// A named value in force (a parameter or a pot).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Setting {
    /// Its name (`K3`, `P_QQ`).
    pub name: String,
    /// Its value (a parameter in its unit, a pot's dial).
    pub value: f64,
    /// The parameter's unit (empty for a pot).
    pub unit: String,
}

/// One criterion's weight on one meter's machine reading.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Weight {
    /// The criterion (`R`).
    pub criterion: String,
    /// The meter it weighs.
    pub meter: String,
    /// The weight on `∫ e² dτ`, per V²·macsec.
    pub value: f64,
}

/// Where a run came from (see the module doc).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Provenance {
    /// The board file, as given.
    pub board: String,
    /// The pot sheet file, if one was given.
    pub sheet: Option<String>,
    /// The physical parameters in force.
    pub parameters: Vec<Setting>,
    /// Every pot's dial in force.
    pub pots: Vec<Setting>,
    /// The criteria's machine weights, by criterion and meter.
    pub weights: Vec<Weight>,
    /// The machine profile (`ideal`, or the imperfections in force).
    pub profile: String,
    /// The seed in force: `--seed`'s (every noise generator reseeded from
    /// it, and the profile's drawn offsets and drifts), else the
    /// profile's.
    pub seed: u64,
    /// The program's version.
    pub version: String,
}

impl Provenance {
    /// The `kind`s of the readings-CSV rows that carry a provenance (see
    /// [`Provenance::rows`]).
    pub const ROW_KINDS: [&'static str; 8] = [
        "board",
        "sheet",
        "parameter",
        POT_ROW,
        "weight",
        "profile",
        "seed",
        "version",
    ];

    /// The provenance of a run of `p`, compiled from `board` and `sheet`.
    pub fn of(p: &Compiled, board: &Path, sheet: Option<&Path>) -> Self {
        let parameters = p
            .setup
            .parameters
            .iter()
            .map(|q| Setting {
                name: q.name.clone(),
                value: q.value,
                unit: q.unit.clone(),
            })
            .collect();
        let pots = p
            .setup
            .pots
            .iter()
            .map(|(name, value, _)| Setting {
                name: name.clone(),
                value: *value + 0.0,
                unit: String::new(),
            })
            .collect();
        let weights = p
            .setup
            .criteria
            .iter()
            .flat_map(|c| {
                c.machine_weights.iter().map(|(meter, w)| Weight {
                    criterion: c.name.clone(),
                    meter: meter.clone(),
                    value: *w,
                })
            })
            .collect();
        Provenance {
            board: board.display().to_string(),
            sheet: sheet.map(|s| s.display().to_string()),
            parameters,
            pots,
            weights,
            profile: profile_text(&p.profile),
            seed: p.setup.seed.unwrap_or(p.profile.seed),
            version: VERSION.to_string(),
        }
    }

    /// The rows of a readings CSV that carry this provenance, as
    /// `(kind, name, value, unit)`: `board`, `sheet`, `parameter`, `pot`,
    /// `weight` (name `CRITERION.METER`), `profile`, `seed`, `version`.
    pub fn rows(&self) -> Vec<[String; 4]> {
        let row = |kind: &str, name: &str, value: String, unit: &str| {
            [kind.to_string(), name.to_string(), value, unit.to_string()]
        };
        let mut rows = vec![row("board", &self.board, String::new(), "")];
        if let Some(sheet) = &self.sheet {
            rows.push(row("sheet", sheet, String::new(), ""));
        }
        for q in &self.parameters {
            rows.push(row("parameter", &q.name, exact(q.value), &q.unit));
        }
        for q in &self.pots {
            rows.push(row(POT_ROW, &q.name, exact(q.value), ""));
        }
        for w in &self.weights {
            let name = format!("{}.{}", w.criterion, w.meter);
            rows.push(row("weight", &name, exact(w.value), "1/(V²·macsec)"));
        }
        rows.push(row("profile", &self.profile, String::new(), ""));
        rows.push(row("seed", "", self.seed.to_string(), ""));
        rows.push(row("version", &self.version, String::new(), ""));
        rows
    }

    /// The provenance read back from readings-CSV rows `(kind, name,
    /// value, unit)`; rows of other kinds are left alone. `None` if the
    /// rows name no board (a file from before provenance was written).
    pub fn from_rows<'r>(rows: impl IntoIterator<Item = [&'r str; 4]>) -> Option<Self> {
        let mut p = Provenance {
            board: String::new(),
            sheet: None,
            parameters: Vec::new(),
            pots: Vec::new(),
            weights: Vec::new(),
            profile: String::new(),
            seed: 0,
            version: String::new(),
        };
        let mut board = false;
        for [kind, name, value, unit] in rows {
            let number = value.parse::<f64>().ok();
            let setting = |unit: &str| {
                number.map(|value| Setting {
                    name: name.to_string(),
                    value,
                    unit: unit.to_string(),
                })
            };
            match kind {
                "board" => {
                    board = true;
                    p.board = name.to_string();
                }
                "sheet" => p.sheet = Some(name.to_string()),
                "parameter" => p.parameters.extend(setting(unit)),
                POT_ROW => p.pots.extend(setting("")),
                "weight" => {
                    if let (Some((criterion, meter)), Some(value)) = (name.split_once('.'), number)
                    {
                        p.weights.push(Weight {
                            criterion: criterion.to_string(),
                            meter: meter.to_string(),
                            value,
                        });
                    }
                }
                "profile" => p.profile = name.to_string(),
                "seed" => p.seed = value.parse().unwrap_or(0),
                "version" => p.version = name.to_string(),
                _ => {}
            }
        }
        board.then_some(p)
    }

    /// The comment lines a trace CSV opens with (`# board: …`), one per
    /// fact, the same facts as [`Provenance::rows`].
    pub fn comment_lines(&self) -> String {
        self.rows()
            .iter()
            .map(|[kind, name, value, unit]| {
                let text: Vec<&str> = [name, value, unit]
                    .into_iter()
                    .map(String::as_str)
                    .filter(|s| !s.is_empty())
                    .collect();
                format!("# {kind}: {}\n", text.join(" "))
            })
            .collect()
    }

    /// Why a run of this provenance cannot be compared with `other`
    /// quantity by quantity: another board file, and criteria of one name
    /// that weigh the meters differently (another sheet). Empty if they may
    /// be compared.
    pub fn mismatches(&self, other: &Provenance) -> Vec<Mismatch> {
        let mut found = Vec::new();
        let file = |b: &str| Path::new(b).file_name().map(|n| n.to_os_string());
        if file(&self.board) != file(&other.board) {
            found.push(Mismatch::Board {
                this: self.board.clone(),
                other: other.board.clone(),
            });
        }
        let weights = |p: &Provenance, c: &str| -> Vec<(String, f64)> {
            p.weights
                .iter()
                .filter(|w| w.criterion == c)
                .map(|w| (w.meter.clone(), w.value))
                .collect()
        };
        let mut criteria: Vec<String> = self.weights.iter().map(|w| w.criterion.clone()).collect();
        criteria.dedup();
        criteria.retain(|c| {
            let theirs = weights(other, c);
            !theirs.is_empty() && weights(self, c) != theirs
        });
        if !criteria.is_empty() {
            found.push(Mismatch::Weights { criteria });
        }
        found
    }
}

/// Why two runs are not of one board and criterion.
#[derive(Debug, Clone, PartialEq)]
pub enum Mismatch {
    /// The runs are of different board files.
    Board {
        /// This run's board.
        this: String,
        /// The other run's board.
        other: String,
    },
    /// Criteria of these names weigh the meters differently in the two runs.
    Weights {
        /// The criteria that differ.
        criteria: Vec<String>,
    },
}

impl std::fmt::Display for Mismatch {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Mismatch::Board { this, other } => write!(
                f,
                "the other run is of another board ({other}, this one {this}): its numbers are not this board's"
            ),
            Mismatch::Weights { criteria } => write!(
                f,
                "criteria {} weigh the meters differently in the other run (another sheet): they are not compared",
                criteria.join(", ")
            ),
        }
    }
}

/// The profile as one word: `ideal`, or its imperfections as RON (the
/// seed is given on its own).
fn profile_text(profile: &Profile) -> String {
    let imperfections = Profile {
        seed: 0,
        ..profile.clone()
    };
    if imperfections == Profile::default() {
        "ideal".to_string()
    } else {
        ron::to_string(&imperfections).unwrap_or_else(|e| format!("(not written: {e})"))
    }
}
