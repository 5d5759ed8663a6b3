//! The patchboard file format (RON, serde) exactly as an operator writes it,
//! and the pot-sheet format that holds the dial settings.
//!
//! These types exist only at the edge: [`crate::machine::compiler`] turns a
//! [`BoardFile`] into a [`crate::machine::program::Program`] explicitly, and nothing
//! past the compiler sees them. Each component kind's own syntax lives with
//! the kind in [`crate::machine::components`]. Every struct and enum denies unknown
//! fields, so a misspelt key is an error with its line and column, never a
//! silent default; every map refuses a key given twice (and so does a pot
//! set both in a board and in one of its parts). Files are read only up to
//! [`MAX_FILE_BYTES`], and only if they are regular files (never devices,
//! directories or pipes: [`crate::machine::input`]).
//!
//! The format is documented with a complete example in `docs/patchboard.md`.

use std::collections::BTreeMap;
use std::fmt;
use std::marker::PhantomData;
use std::path::{Path, PathBuf};

use serde::de::{Deserializer, MapAccess, Visitor};
use serde::{Deserialize, Serialize, de::Error as _};

pub use crate::machine::components::ComponentSpec;
pub use crate::machine::components::integrator::IcSpec;
pub use crate::machine::components::reference::Polarity;
use crate::machine::diagnostics::{Problem, SourceText};
use crate::machine::input;
use crate::machine::profile::Profile;

/// A whole patchboard file: machine, components, wires, scale factors,
/// recorder channels and meters.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, rename = "Board")]
pub struct BoardFile {
    /// What the board computes, shown on every plot and sheet.
    pub title: String,
    /// Free text for the operator (source, scaling choices).
    #[serde(default)]
    pub notes: String,
    /// The machine the board is patched on.
    #[serde(default)]
    pub machine: MachineSpec,
    /// How machine time maps to problem time and real time; none: one
    /// macsec is taken as one second of problem time, and the real time is
    /// not known (a real-time chart axis is refused).
    #[serde(default)]
    pub time: Option<TimeSpec>,
    /// Part files (one per figure) whose components, wires, pots,
    /// variables, meters, recorder channels and parameters join this board;
    /// paths relative to this file. Parts may not include further parts.
    #[serde(default)]
    pub include: Vec<String>,
    /// The amplifiers, pots, squarers and reference sources on the panel.
    #[serde(default)]
    pub components: Vec<ComponentSpec>,
    /// Patch cords: `(output, input jack)`, e.g. `("P1", "I1.in2")`.
    #[serde(default)]
    pub wires: Vec<(String, String)>,
    /// The board's own pot sheet: pot name → setting 0.0000…1.0000.
    #[serde(default, deserialize_with = "unique_keys")]
    pub pots: BTreeMap<String, f64>,
    /// What physical quantity an amplifier's output voltage stands for.
    #[serde(default)]
    pub variables: Vec<VariableSpec>,
    /// Amplifier outputs to trace on the strip-chart recorder.
    #[serde(default)]
    pub recorder: Vec<String>,
    /// Integral-square meters (an integrator fed by a squarer).
    #[serde(default)]
    pub meters: Vec<MeterSpec>,
    /// Physical parameters (autopilot gains, time constants) that set pots.
    #[serde(default)]
    pub parameters: Vec<ParameterSpec>,
    /// Named measures of a channel, name → measure (`"amplitude":
    /// "peak(x)"`; the forms in `crate::study::measure`), printed by every
    /// run and usable as objectives. Read by the studies, not the compiler.
    #[serde(default, deserialize_with = "unique_keys")]
    pub measures: BTreeMap<String, String>,
    /// The machine's imperfections (default: the ideal machine); see
    /// [`crate::machine::profile`].
    #[serde(default)]
    pub machine_profile: Option<Profile>,
}

/// A physical parameter that sets a pot through its scale factors:
/// `setting = pot_per_unit × |value|` (or `pot_per_unit / value` for a
/// reciprocal law such as a time constant).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ParameterSpec {
    /// Name used with `--set` (`K1`).
    pub name: String,
    /// Physical unit (`rad/g`).
    pub unit: String,
    /// What it is.
    #[serde(default)]
    pub doc: String,
    /// The pot it sets for values ≥ 0.
    pub pot: String,
    /// The pot, patched from the inverted signal, it sets for values < 0.
    #[serde(default)]
    pub negative_pot: Option<String>,
    /// How the value maps to the setting.
    #[serde(default)]
    pub law: Law,
    /// Default value.
    pub value: f64,
    /// Pot setting per unit of the value (for `Reciprocal`: setting × value).
    pub pot_per_unit: f64,
    /// Further pots the same value sets, each through its own law (Van der
    /// Pol's μ on two pots): `also: [(pot: "P_MU2", pot_per_unit: 0.1)]`.
    /// A pot sheet's `pot_per_unit` replaces only the first pot's.
    #[serde(default)]
    pub also: Vec<DriveSpec>,
}

/// One more pot a parameter sets, with its own law and scaling.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DriveSpec {
    /// The pot it sets for values ≥ 0.
    pub pot: String,
    /// The pot, patched from the inverted signal, it sets for values < 0.
    #[serde(default)]
    pub negative_pot: Option<String>,
    /// How the value maps to this pot's setting.
    #[serde(default)]
    pub law: Law,
    /// This pot's setting per unit of the value.
    pub pot_per_unit: f64,
}

/// How a parameter maps to its pot setting.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
pub enum Law {
    /// `setting = pot_per_unit × |value|`.
    #[default]
    Proportional,
    /// `setting = pot_per_unit / value` (value > 0).
    Reciprocal,
}

/// The machine: reference voltage, RK4 step, longest run and settle rule.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MachineSpec {
    /// Reference voltage in volts (default 100). Outputs beyond ± it overload.
    pub reference: f64,
    /// RK4 step in macsecs (default 0.01).
    pub step: f64,
    /// Longest run in macsecs (default 1000).
    pub max_time: f64,
    /// Settle tolerance: relative change of every meter over the window
    /// (default 1e-10).
    pub settle_tolerance: f64,
    /// Settle window in macsecs (default 10).
    pub settle_window: f64,
    /// Recorder sample interval in macsecs (default 0.1).
    pub record_interval: f64,
    /// Most RK4 steps one run may take (default 10 000 000): a bound on
    /// the cost of every run, checked when the board is compiled.
    pub max_steps: u64,
}

impl Default for MachineSpec {
    fn default() -> Self {
        Self {
            reference: 100.0,
            step: 0.01,
            max_time: 1000.0,
            settle_tolerance: 1e-10,
            settle_window: 10.0,
            record_interval: 0.1,
            max_steps: 10_000_000,
        }
    }
}

/// The time scale: one macsec of machine time in problem and real time.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct TimeSpec {
    /// Problem-time units per macsec (Fig. 3: 1 s; airplane: 10 airsecs).
    pub problem_per_macsec: f64,
    /// Name of the problem-time unit ("s", "airsec").
    pub problem_unit: String,
    /// Real seconds per macsec (airplane cruise: 1/9.53).
    pub real_seconds_per_macsec: f64,
}

impl Default for TimeSpec {
    fn default() -> Self {
        Self {
            problem_per_macsec: 1.0,
            problem_unit: "s".into(),
            real_seconds_per_macsec: 1.0,
        }
    }
}

/// A scale factor: the output of amplifier `at` carries
/// `volts_per_unit × variable`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VariableSpec {
    /// Name of the physical variable (`x`, `alpha`, `n`).
    pub name: String,
    /// Physical unit of the variable (`rad`, `g`); empty for a pure number.
    #[serde(default)]
    pub unit: String,
    /// Amplifier (or pot) whose output voltage stands for it.
    pub at: String,
    /// Machine volts per physical unit; negative when the amplifier carries
    /// the variable inverted.
    pub volts_per_unit: f64,
}

/// An integral-square meter: the integrator that integrates a squarer's
/// output, read by the voltmeter when the run settles.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MeterSpec {
    /// Meter label in the readings.
    pub name: String,
    /// The integrator whose output is read.
    pub integrator: String,
    /// Which declared variable it meters, when several are declared on the
    /// amplifier feeding the squarer (default: the first).
    #[serde(default)]
    pub variable: Option<String>,
}

/// A pot sheet: dial settings for a board, kept apart from the patch so one
/// patch can be run with several sheets.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct PotSheet {
    /// What this setting is (e.g. "cruise, K = 0").
    pub title: String,
    /// Free text (the source of the settings).
    #[serde(default)]
    pub notes: String,
    /// Pot name → setting 0.0000…1.0000.
    #[serde(default, deserialize_with = "unique_keys")]
    pub pots: BTreeMap<String, f64>,
    /// Variable name → volts per unit, replacing the board's scale factors.
    #[serde(default, deserialize_with = "unique_keys")]
    pub scales: BTreeMap<String, f64>,
    /// Replaces the board's time scale.
    #[serde(default)]
    pub time: Option<TimeSpec>,
    /// Parameter name → value and pot per unit, replacing the board's.
    #[serde(default, deserialize_with = "unique_keys")]
    pub parameters: BTreeMap<String, ParameterSetting>,
    /// Search range `(low, high)` of each gain for the optimisers.
    #[serde(default, deserialize_with = "unique_keys")]
    pub search: BTreeMap<String, (f64, f64)>,
    /// The machine's imperfections, replacing the board's profile.
    #[serde(default)]
    pub machine_profile: Option<Profile>,
    /// Weighted mean-square criteria for this setting.
    #[serde(default)]
    pub criteria: Vec<CriterionSpec>,
    /// What the optimisers minimise by default: a criterion's name (`R`,
    /// `R'`) or a meter's (`n2`), matched regardless of case; without it,
    /// the first criterion, else the first meter. Checked when the board is
    /// compiled with the sheet.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub objective: Option<String>,
    /// Named measures of a channel for this setting, name → measure, as
    /// the board's [`BoardFile::measures`] (a name given in both is the
    /// sheet's).
    #[serde(
        default,
        deserialize_with = "unique_keys",
        skip_serializing_if = "BTreeMap::is_empty"
    )]
    pub measures: BTreeMap<String, String>,
}

/// A parameter's value and scaling on one pot sheet.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ParameterSetting {
    /// Value in the parameter's unit.
    pub value: f64,
    /// Pot setting per unit (see [`ParameterSpec::pot_per_unit`]).
    pub pot_per_unit: f64,
}

/// A weighted sum of integral squares (McClean Eqs. 3.7–3.9, 4.5–4.6).
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct CriterionSpec {
    /// Name of the machine-reading criterion (`R`).
    pub name: String,
    /// Where it comes from (`Eq. 3.9`).
    pub source: String,
    /// Meter name → weight on `∫ e² dτ` (V²·macsec), the paper's readings.
    #[serde(deserialize_with = "unique_keys")]
    pub machine_weights: BTreeMap<String, f64>,
    /// Meter name → weight on the physical mean square, for `r`.
    #[serde(deserialize_with = "unique_keys")]
    pub physical_weights: BTreeMap<String, f64>,
}

/// Deserializes a map of names, refusing a name given twice (serde's own
/// map would silently keep the last). The error is raised right after the
/// second key is read, so the parser's position points at it.
fn unique_keys<'de, D, V>(deserializer: D) -> Result<BTreeMap<String, V>, D::Error>
where
    D: Deserializer<'de>,
    V: Deserialize<'de>,
{
    struct Unique<V>(PhantomData<V>);

    impl<'de, V: Deserialize<'de>> Visitor<'de> for Unique<V> {
        type Value = BTreeMap<String, V>;

        fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
            f.write_str("a map of names, e.g. { \"P1\": 0.5 }")
        }

        fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Self::Value, A::Error> {
            let mut out = BTreeMap::new();
            while let Some(key) = map.next_key::<String>()? {
                if out.contains_key(&key) {
                    return Err(A::Error::custom(format!(
                        "duplicate key {key:?}: each name may be given once in a map"
                    )));
                }
                let value = map.next_value()?;
                out.insert(key, value);
            }
            Ok(out)
        }
    }

    deserializer.deserialize_map(Unique(PhantomData))
}

/// A board as loaded: the parsed file (with its parts merged in) plus the
/// texts, for positions.
#[derive(Debug, Clone)]
pub struct LoadedBoard {
    /// The parsed file, parts merged.
    pub file: BoardFile,
    /// The main file's text and path.
    pub source: SourceText,
    /// The texts of the included parts.
    pub parts: Vec<SourceText>,
}

impl LoadedBoard {
    /// Every source text, the main file first.
    pub fn sources(&self) -> Vec<&SourceText> {
        std::iter::once(&self.source).chain(&self.parts).collect()
    }
}

/// A pot sheet as loaded, with its text for positions.
#[derive(Debug, Clone)]
pub struct LoadedSheet {
    /// The parsed sheet.
    pub sheet: PotSheet,
    /// The source text and its path.
    pub source: SourceText,
}

pub use crate::machine::limits::MAX_FILE_BYTES;
use crate::machine::limits::{MAX_INCLUDED_BYTES, MAX_INCLUDES};

/// Reads and parses a patchboard file and the parts it includes.
pub fn load_board(path: &Path) -> Result<LoadedBoard, Problem> {
    let source = read_source(path, "patchboard")?;
    with_parts(source)
}

/// Parses a patchboard from text; `path` names it in messages and anchors
/// its includes.
pub fn parse_board(text: &str, path: &Path) -> Result<LoadedBoard, Problem> {
    with_parts(SourceText::new(PathBuf::from(path), text.to_owned()))
}

fn with_parts(source: SourceText) -> Result<LoadedBoard, Problem> {
    let mut file = parse_ron::<BoardFile>(&source, "patchboard")?;
    let dir = source
        .path
        .parent()
        .map(Path::to_path_buf)
        .unwrap_or_default();
    let includes = std::mem::take(&mut file.include);
    if includes.len() > MAX_INCLUDES {
        let (l, c) = source.position(source.text.find("include").unwrap_or(0));
        return Err(Problem::new(format!(
            "the board includes {} parts, more than the {MAX_INCLUDES} one board may include",
            includes.len()
        ))
        .at(&source, l, c)
        .with_hint("merge parts into fewer files; the limits are in docs/patchboard.md"));
    }
    let mut included_bytes = 0u64;
    // Which file (0: the main board, k: part k) set each pot and declared
    // each measure.
    let mut pot_file: BTreeMap<String, usize> = file.pots.keys().map(|k| (k.clone(), 0)).collect();
    let mut measure_file: BTreeMap<String, usize> =
        file.measures.keys().map(|k| (k.clone(), 0)).collect();
    let mut parts: Vec<SourceText> = Vec::new();
    for (k, inc) in includes.iter().enumerate() {
        // Errors about a part's file are placed at its entry in `include`.
        let nth = includes[..k].iter().filter(|i| *i == inc).count();
        let (l, c) = source.locate("include", inc, nth);
        let part_src =
            read_source(&dir.join(inc), "patchboard part").map_err(|p| p.at(&source, l, c))?;
        included_bytes += part_src.text.len() as u64;
        if included_bytes > MAX_INCLUDED_BYTES {
            return Err(Problem::new(format!(
                "the parts included up to here come to {included_bytes} bytes, more than the {} MiB one board may include (a part counts each time it is included)",
                MAX_INCLUDED_BYTES >> 20
            ))
            .at(&source, l, c)
            .with_hint("include each part once, and keep parts small; the limits are in docs/patchboard.md"));
        }
        let part = parse_ron::<BoardFile>(&part_src, "patchboard part")?;
        if !part.include.is_empty() {
            let (l, c) = part_src.position(part_src.text.find("include").unwrap_or(0));
            return Err(Problem::new("a part may not include further parts")
                .at(&part_src, l, c)
                .with_hint("list every part in the main board's `include`"));
        }
        let files = (&source, parts.as_slice(), &part_src);
        claim(&mut pot_file, SECTIONS[0], part.pots.keys(), files, k)?;
        claim(
            &mut measure_file,
            SECTIONS[1],
            part.measures.keys(),
            files,
            k,
        )?;
        merge(&mut file, part);
        parts.push(part_src);
    }
    Ok(LoadedBoard {
        file,
        source,
        parts,
    })
}

/// The boards beside `part` (in its directory) whose `include` lists it,
/// by path in that directory, sorted by file name: empty when `part` is a
/// board of its own (or does not exist on disk). Reads every `.ron` file of
/// the directory, so it is for messages about a board that failed, not for
/// the good path.
pub fn including_boards(part: &Path) -> Vec<PathBuf> {
    /// Only a board's `include`, every other field skipped.
    #[derive(Deserialize)]
    #[serde(rename = "Board")]
    struct Includes {
        #[serde(default)]
        include: Vec<String>,
    }
    let Ok(me) = std::fs::canonicalize(part) else {
        return Vec::new();
    };
    let dir = part.parent().map(Path::to_path_buf).unwrap_or_default();
    let listed = if dir.as_os_str().is_empty() {
        Path::new(".")
    } else {
        dir.as_path()
    };
    let Ok(entries) = std::fs::read_dir(listed) else {
        return Vec::new();
    };
    let mut found: Vec<PathBuf> = entries
        .filter_map(Result::ok)
        .map(|e| dir.join(e.file_name()))
        .filter(|p| p.extension().is_some_and(|x| x == "ron"))
        .filter(|p| std::fs::canonicalize(p).is_ok_and(|c| c != me))
        .filter(|p| {
            read_source(p, "patchboard")
                .ok()
                .and_then(|src| parse_ron::<Includes>(&src, "patchboard").ok())
                .is_some_and(|b| {
                    b.include
                        .iter()
                        .any(|inc| std::fs::canonicalize(dir.join(inc)).is_ok_and(|c| c == me))
                })
        })
        .collect();
    found.sort();
    found
}

/// A section whose names one file only may give: its key in the RON, the
/// noun and the verb of the message, and the hint.
type Section = (&'static str, &'static str, &'static str, &'static str);

/// Pots (set once) and measures (declared once) across a board and its parts.
const SECTIONS: [Section; 2] = [
    (
        "pots:",
        "pot",
        "set",
        "set each pot in one file: the main board, one part, or a pot sheet",
    ),
    (
        "measures:",
        "measure",
        "declared",
        "declare each measure in one file: the main board or one part (a pot sheet's measure of the same name replaces the board's)",
    ),
];

/// Records that part `k` (of `files`: the main board, the parts before it,
/// its own source) gives `names` in `section`, refusing a name an earlier
/// file gave (`first`: which file gave each, 0 for the main board).
fn claim<'n>(
    first: &mut BTreeMap<String, usize>,
    (key, noun, verb, hint): Section,
    names: impl Iterator<Item = &'n String>,
    (source, parts, part_src): (&SourceText, &[SourceText], &SourceText),
    k: usize,
) -> Result<(), Problem> {
    for name in names {
        if let Some(&earlier) = first.get(name) {
            let earlier = if earlier == 0 {
                source
            } else {
                &parts[earlier - 1]
            };
            let (l0, c0) = earlier.locate(key, name, 0);
            let (l, c) = part_src.locate(key, name, 0);
            return Err(Problem::new(format!(
                "{noun} `{name}` is {verb} here and also in {}:{l0}:{c0}",
                earlier.path.display()
            ))
            .at(part_src, l, c)
            .component(name)
            .with_hint(hint));
        }
        first.insert(name.clone(), k + 1);
    }
    Ok(())
}

/// Adds a part's contents to a board (no pot or measure is in both:
/// checked before, by [`claim`]).
fn merge(board: &mut BoardFile, part: BoardFile) {
    board.components.extend(part.components);
    board.wires.extend(part.wires);
    board.pots.extend(part.pots);
    board.variables.extend(part.variables);
    board.recorder.extend(part.recorder);
    board.meters.extend(part.meters);
    board.parameters.extend(part.parameters);
    board.measures.extend(part.measures);
    if board.machine_profile.is_none() {
        board.machine_profile = part.machine_profile;
    }
}

/// Reads and parses a pot sheet file.
pub fn load_sheet(path: &Path) -> Result<LoadedSheet, Problem> {
    parse_sheet_source(read_source(path, "pot sheet")?)
}

/// Parses a pot sheet from text; `path` names it in messages.
pub fn parse_sheet(text: &str, path: &Path) -> Result<LoadedSheet, Problem> {
    parse_sheet_source(SourceText::new(PathBuf::from(path), text.to_owned()))
}

fn parse_sheet_source(source: SourceText) -> Result<LoadedSheet, Problem> {
    let sheet = parse_ron::<PotSheet>(&source, "pot sheet")?;
    Ok(LoadedSheet { sheet, source })
}

/// A pot sheet as RON text, written as the sheets are read (struct names,
/// implicit `Some`), after the lines of `header` as `//` comments: what the
/// console's `save` and `anacomp scale` write. Numbers are written in their
/// shortest form that reads back to the same value.
pub fn sheet_text(sheet: &PotSheet, header: &[String]) -> Result<String, ron::Error> {
    let config = ron::ser::PrettyConfig::new()
        .struct_names(true)
        .extensions(ron::extensions::Extensions::IMPLICIT_SOME);
    let body = ron::ser::to_string_pretty(sheet, config)?;
    let comments: String = header.iter().map(|l| format!("// {l}\n")).collect();
    Ok(format!("{comments}{body}\n"))
}

/// Reads an input file of at most [`MAX_FILE_BYTES`] through
/// [`input::read_text`]: anything but a regular file is refused before it
/// is read (a pipe or a terminal device would wait for a writer), reading
/// stops one byte past the limit, and a byte that is not UTF-8 is located
/// by line and column. Every error names the file; `what` says what it
/// should have been.
fn read_source(path: &Path, what: &str) -> Result<SourceText, Problem> {
    let shown = path.display();
    match input::read_text(path, MAX_FILE_BYTES) {
        Ok(text) => Ok(SourceText::new(path.to_path_buf(), text)),
        Err(input::Unreadable::TooLarge(_)) => Err(Problem::new(format!(
            "{shown} is larger than {} MiB: not a {what}",
            MAX_FILE_BYTES >> 20
        ))
        .with_hint(format!("a {what} is a small text file; check the path"))),
        Err(why) => {
            let why = match why {
                input::Unreadable::NotRegular(kind) => format!("it is a {kind}, not a {what}"),
                input::Unreadable::NotUtf8 { .. } => format!("{why}, so not a {what}"),
                _ => why.to_string(),
            };
            Err(
                Problem::new(format!("cannot read {shown}: {why}")).with_hint(format!(
                    "give the path of a {what} file; boards live in patchboards/"
                )),
            )
        }
    }
}

fn parse_ron<T: for<'de> Deserialize<'de>>(source: &SourceText, what: &str) -> Result<T, Problem> {
    ron::Options::default()
        .with_default_extension(
            ron::extensions::Extensions::IMPLICIT_SOME
                | ron::extensions::Extensions::UNWRAP_VARIANT_NEWTYPES,
        )
        .from_str::<T>(&source.text)
        .map_err(|e| {
            Problem::new(format!("not a valid {what}: {}", e.code))
                .at(source, e.span.start.line, e.span.start.col)
                .with_hint(format!(
                    "see docs/patchboard.md for the {what} format and a complete example"
                ))
        })
}
