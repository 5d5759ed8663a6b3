//! Runs that can be compared: a run kept as a [`Record`] (its status, the
//! meter readings, the physical integral squares, the criteria and the
//! recorder traces by channel name), written beside the trace CSV as a
//! small readings CSV and read back from both, the differences between two
//! records, the other run's traces overlaid on a strip chart, and output
//! names that carry the setting ([`stem`]), so reruns with other settings do
//! not overwrite each other. A sweep's CSV ([`sweep_csv`]) is written here
//! too, beside the run's.
//!
//! The readings CSV (`STEM.readings.csv` beside `STEM.csv`, see
//! [`readings_path`]) has the header `kind,name,value,unit` and one row per
//! number; `kind` is one of the [`Kind`] words. The first row is
//! `status,KEY,τ,macsec` with the key of the run's [`Outcome`]
//! ([`crate::present::outcome::key`]) and the machine time it stopped at;
//! then the run's provenance ([`Provenance::rows`]: board, sheet,
//! parameters, pots, weights, profile, seed, version), then its numbers.
//! An empty `value` is "no reading" (a pot at 0 in the
//! meter's chain, or a run whose physical values are invalid). Numbers are
//! written exactly (the shortest text that reads back as the same number).
//! Every CSV here is written and read by [`crate::present::table`] (the
//! `csv` crate): a name or unit with a comma or a double quote is quoted as
//! in RFC 4180.

use std::path::{Path, PathBuf};

use crate::machine::bookkeeping;
use crate::machine::engine::Run;
use crate::machine::setup::Compiled;
use crate::present::outcome::{self as words, key};
use crate::present::provenance::Provenance;
use crate::present::render::{Chart, Series};
use crate::present::{self, exact, finite, table};
use crate::study::Evaluation;
use crate::study::measure::Measure;
use crate::study::outcome::{Detail, Outcome};

/// What the companion file of a trace CSV is called: `STEM.csv` →
/// `STEM.readings.csv`.
pub const READINGS_SUFFIX: &str = ".readings.csv";

/// Largest trace or readings CSV read back, in bytes (a run's recorder keeps
/// at most 20 000 samples per channel, a few MiB of text).
pub const MAX_CSV_BYTES: u64 = 64 * 1024 * 1024;

/// What a number of a run is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// A meter's voltmeter reading, volts.
    Reading,
    /// A meter's physical `∫ y² dt`.
    IntegralSquare,
    /// A criterion from the machine readings `∫ e² dτ` (the paper's R).
    Criterion,
    /// The same criterion from the physical values (the paper's r).
    CriterionPhysical,
}

impl Kind {
    /// Every kind, for parsing.
    const ALL: [Kind; 4] = [
        Kind::Reading,
        Kind::IntegralSquare,
        Kind::Criterion,
        Kind::CriterionPhysical,
    ];

    /// The word in the readings CSV.
    pub fn word(self) -> &'static str {
        match self {
            Kind::Reading => "reading",
            Kind::IntegralSquare => "integral_square",
            Kind::Criterion => "criterion",
            Kind::CriterionPhysical => "criterion_physical",
        }
    }

    /// How a quantity of this kind named `name` is labelled in tables.
    pub fn label(self, name: &str) -> String {
        match self {
            Kind::Reading => format!("{name} reading"),
            Kind::IntegralSquare => format!("{name} ∫y²dt"),
            Kind::Criterion => name.to_string(),
            Kind::CriterionPhysical => format!("{name} physical"),
        }
    }
}

/// One number of a run.
#[derive(Debug, Clone, PartialEq)]
pub struct Quantity {
    /// What it is.
    pub kind: Kind,
    /// The meter's or criterion's name.
    pub name: String,
    /// Its value; `None` is "no reading".
    pub value: Option<f64>,
    /// Its unit (empty for a criterion's physical value, a mix of units).
    pub unit: String,
}

/// Recorder traces by channel name.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Traces {
    /// Channel (component) names.
    pub names: Vec<String>,
    /// Sample times, macsecs.
    pub times: Vec<f64>,
    /// One column of volts per channel.
    pub values: Vec<Vec<f64>>,
}

/// A run as kept for comparison.
#[derive(Debug, Clone, PartialEq)]
pub struct Record {
    /// What the run is called in tables and legends.
    pub label: String,
    /// How it ended, and when (read back from a readings CSV: the status
    /// and the time only).
    pub outcome: Outcome,
    /// Its numbers: each meter's reading and `∫ y² dt`, then each criterion.
    pub quantities: Vec<Quantity>,
    /// Its recorder traces.
    pub traces: Traces,
    /// Where it came from, if known (a record read from a file written
    /// before provenance was, or built without it, has none).
    pub provenance: Option<Provenance>,
}

impl Record {
    /// The record of `run` of `p`. As `anacomp run` prints them, the
    /// voltmeter readings are kept whatever the outcome, the physical values
    /// and criteria only for a run whose outcome is valid.
    pub fn of_run(label: impl Into<String>, p: &Compiled, run: &Run) -> Self {
        let outcome = Outcome::of(p, run);
        let readings = bookkeeping::readings(p, &run.meters);
        let valid = outcome.valid();
        let mut quantities = Vec::new();
        for r in &readings {
            quantities.push(Quantity {
                kind: Kind::Reading,
                name: r.meter.clone(),
                value: finite(r.volts),
                unit: "V".into(),
            });
            quantities.push(Quantity {
                kind: Kind::IntegralSquare,
                name: r.meter.clone(),
                value: r.integral_square.filter(|_| valid).and_then(finite),
                unit: r.result_unit.clone(),
            });
        }
        let squares: Vec<f64> = readings
            .iter()
            .map(|r| r.integral_square.unwrap_or(f64::NAN))
            .collect();
        let machine = bookkeeping::machine_readings(p, &squares);
        for c in bookkeeping::criteria(p, &machine, &squares) {
            let keep = |v: f64| finite(v).filter(|_| valid);
            quantities.push(Quantity {
                kind: Kind::Criterion,
                name: c.name.clone(),
                value: keep(c.machine),
                unit: "V²·macsec".into(),
            });
            quantities.push(Quantity {
                kind: Kind::CriterionPhysical,
                name: c.name,
                value: keep(c.physical),
                unit: String::new(),
            });
        }
        Record {
            label: label.into(),
            outcome,
            quantities,
            traces: Traces {
                names: run
                    .trace
                    .channels
                    .iter()
                    .map(|&c| p.components[c].name.clone())
                    .collect(),
                times: run.trace.times.clone(),
                values: run.trace.values.clone(),
            },
            provenance: None,
        }
    }

    /// The record with its provenance, written into its readings CSV.
    pub fn with_provenance(mut self, provenance: Provenance) -> Self {
        self.provenance = Some(provenance);
        self
    }

    /// The value of the quantity `kind` of `name`, if the record has one.
    pub fn value(&self, kind: Kind, name: &str) -> Option<f64> {
        self.quantities
            .iter()
            .find(|q| q.kind == kind && q.name == name)
            .and_then(|q| q.value)
    }

    /// The readings CSV (format in the module doc).
    pub fn readings_csv(&self) -> String {
        let head = [
            ["kind", "name", "value", "unit"].map(String::from),
            [
                "status".into(),
                key(self.outcome.status).into(),
                exact(self.outcome.at),
                "macsec".into(),
            ],
        ];
        let provenance = self.provenance.iter().flat_map(Provenance::rows);
        let rows = self.quantities.iter().map(|q| {
            [
                q.kind.word().to_string(),
                q.name.clone(),
                q.value.map_or(String::new(), exact),
                q.unit.clone(),
            ]
        });
        table::write(head.into_iter().chain(provenance).chain(rows))
    }

    /// Reads a run written by `anacomp run --csv`: the trace CSV at `csv`
    /// and its readings CSV beside it ([`readings_path`]). The record is
    /// labelled with the file's stem. Errors name the file and say what is
    /// wrong.
    pub fn load(csv: &Path) -> Result<Self, RecordError> {
        let parsed = |path: &Path| {
            let path = path.to_path_buf();
            move |error| RecordError::Parse { path, error }
        };
        let traces = parse_trace_csv(&read_text(csv)?).map_err(parsed(csv))?;
        let companion = readings_path(csv);
        let text = read_text(&companion).map_err(|e| match e {
            RecordError::Read { path, why } => RecordError::NoReadings { path, why },
            other => other,
        })?;
        let (outcome, quantities, provenance) =
            parse_readings_csv(&text).map_err(parsed(&companion))?;
        Ok(Record {
            label: csv
                .file_stem()
                .map_or("other".into(), |s| s.to_string_lossy().into_owned()),
            outcome,
            quantities,
            traces,
            provenance,
        })
    }
}

/// Why a recorded run cannot be loaded: the file, and what is wrong with it.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RecordError {
    /// The file cannot be read (missing, a directory, too large, not UTF-8).
    #[error("cannot read {}: {why}", .path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// Why not.
        why: String,
    },
    /// The readings CSV beside a trace CSV cannot be read.
    #[error(
        "cannot read {}: {why}\n    hint: `anacomp run … --csv` writes the readings beside the trace CSV",
        .path.display()
    )]
    NoReadings {
        /// The readings CSV looked for.
        path: PathBuf,
        /// Why it cannot be read.
        why: String,
    },
    /// The file is read but its text is not what `anacomp run --csv` writes.
    #[error("{}: {error}", .path.display())]
    Parse {
        /// The file.
        path: PathBuf,
        /// What is wrong in it.
        error: CsvError,
    },
}

/// What is wrong in the text of a trace or readings CSV, with the line.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum CsvError {
    /// A trace CSV's header does not start with `time_macsec`.
    #[error("not a trace CSV: its header does not start with `time_macsec`")]
    TraceHeader,
    /// A trace CSV's column that is not `NAME_V`.
    #[error("not a trace CSV: column `{0}` is not NAME_V")]
    Column(String),
    /// A trace row with another number of cells than the header.
    #[error("line {line}: {cells} cells, the header has {header}")]
    Cells {
        /// The line, 1-based.
        line: usize,
        /// Its cells.
        cells: usize,
        /// The header's cells.
        header: usize,
    },
    /// A trace cell that is not a number.
    #[error("line {line}: `{cell}` is not a number")]
    NotNumber {
        /// The line, 1-based.
        line: usize,
        /// The cell.
        cell: String,
    },
    /// A trace row whose time is not finite (its line, 1-based).
    #[error("line {0}: the time is not a finite number")]
    Time(usize),
    /// A readings CSV's header is not `kind,name,value,unit`.
    #[error("not a readings CSV: its header is not `kind,name,value,unit`")]
    ReadingsHeader,
    /// A readings row that cannot be read.
    #[error("line {line}: {fault}")]
    Reading {
        /// The line, 1-based.
        line: usize,
        /// What is wrong with it.
        fault: RowFault,
    },
    /// A readings CSV without its status row.
    #[error("it has no status row")]
    NoStatus,
}

/// What is wrong with one row of a readings CSV.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum RowFault {
    /// Not 4 cells (how many).
    #[error("{0} cells, not 4")]
    Cells(usize),
    /// A value that is not a finite number.
    #[error("`{0}` is not a finite number")]
    NotFinite(String),
    /// A status word that is no run status.
    #[error("`{0}` is not a run status")]
    Status(String),
    /// The status row has no time.
    #[error("the status has no time")]
    NoTime,
    /// A kind that is no kind of reading.
    #[error("`{0}` is not a kind of reading")]
    Kind(String),
}

/// The readings CSV beside the trace CSV `csv`: `out/a.csv` →
/// `out/a.readings.csv` (a path not ending in `.csv` gets the suffix
/// added).
pub fn readings_path(csv: &Path) -> PathBuf {
    let text = csv.as_os_str().to_string_lossy();
    let stem = text.strip_suffix(".csv").unwrap_or(&text);
    PathBuf::from(format!("{stem}{READINGS_SUFFIX}"))
}

/// Reads a CSV file of at most [`MAX_CSV_BYTES`] as UTF-8 text (a regular
/// file only: [`crate::machine::input::read_text`]).
fn read_text(path: &Path) -> Result<String, RecordError> {
    crate::machine::input::read_text(path, MAX_CSV_BYTES).map_err(|why| RecordError::Read {
        path: path.to_path_buf(),
        why: why.to_string(),
    })
}

/// Parses a trace CSV as [`crate::present::render::trace_csv`] writes it: a header
/// `time_macsec,NAME_V,…`, then one row of numbers per sample (an empty or
/// non-finite cell is a gap in the trace).
pub fn parse_trace_csv(text: &str) -> Result<Traces, CsvError> {
    let mut lines = table::read(text).into_iter();
    let header = lines.next().map_or(Vec::new(), |(_, cells)| cells);
    let mut columns = header.iter().map(String::as_str);
    if columns.next() != Some("time_macsec") {
        return Err(CsvError::TraceHeader);
    }
    let names = columns
        .map(|c| {
            c.strip_suffix("_V")
                .map(str::to_string)
                .ok_or_else(|| CsvError::Column(c.to_string()))
        })
        .collect::<Result<Vec<_>, _>>()?;
    let mut traces = Traces {
        values: vec![Vec::new(); names.len()],
        names,
        times: Vec::new(),
    };
    for (line, cells) in lines {
        if cells.len() != traces.names.len() + 1 {
            return Err(CsvError::Cells {
                line,
                cells: cells.len(),
                header: traces.names.len() + 1,
            });
        }
        let number = |c: &str| {
            if c.is_empty() {
                return Ok(f64::NAN);
            }
            c.parse::<f64>().map_err(|_| CsvError::NotNumber {
                line,
                cell: c.to_string(),
            })
        };
        let t = number(&cells[0])?;
        if !t.is_finite() {
            return Err(CsvError::Time(line));
        }
        traces.times.push(t);
        for (column, cell) in traces.values.iter_mut().zip(&cells[1..]) {
            column.push(number(cell)?);
        }
    }
    Ok(traces)
}

/// What a readings CSV holds: the outcome (its status and the time the run
/// stopped at), the quantities, and the provenance if the file has one.
pub type Readings = (Outcome, Vec<Quantity>, Option<Provenance>);

/// Parses a readings CSV (format in the module doc).
pub fn parse_readings_csv(text: &str) -> Result<Readings, CsvError> {
    let mut lines = table::read(text).into_iter();
    if lines.next().map(|(_, cells)| cells)
        != Some(["kind", "name", "value", "unit"].map(String::from).to_vec())
    {
        return Err(CsvError::ReadingsHeader);
    }
    let mut status = None;
    let mut quantities = Vec::new();
    let mut provenance = Vec::new();
    let lines: Vec<_> = lines.collect();
    for (line, cells) in &lines {
        let line = *line;
        let at = |fault| CsvError::Reading { line, fault };
        let [kind, name, value, unit] = cells.iter().map(String::as_str).collect::<Vec<_>>()[..]
        else {
            return Err(at(RowFault::Cells(cells.len())));
        };
        if Provenance::ROW_KINDS.contains(&kind) {
            provenance.push([kind, name, value, unit]);
            continue;
        }
        let value = match value {
            "" => None,
            v => Some(
                v.parse::<f64>()
                    .ok()
                    .and_then(finite)
                    .ok_or_else(|| at(RowFault::NotFinite(v.to_string())))?,
            ),
        };
        if kind == "status" {
            let found =
                words::parse_key(name).ok_or_else(|| at(RowFault::Status(name.to_string())))?;
            let when = value.ok_or_else(|| at(RowFault::NoTime))?;
            status = Some(Outcome {
                status: found,
                at: when,
                detail: Detail::None,
            });
            continue;
        }
        let kind = Kind::ALL
            .into_iter()
            .find(|k| k.word() == kind)
            .ok_or_else(|| at(RowFault::Kind(kind.to_string())))?;
        quantities.push(Quantity {
            kind,
            name: name.to_string(),
            value,
            unit: unit.to_string(),
        });
    }
    let outcome = status.ok_or(CsvError::NoStatus)?;
    Ok((outcome, quantities, Provenance::from_rows(provenance)))
}

/// One row of a comparison: a quantity in this run and in the other.
#[derive(Debug, Clone, PartialEq)]
pub struct Difference {
    /// What it is.
    pub kind: Kind,
    /// The meter's or criterion's name.
    pub name: String,
    /// Its unit.
    pub unit: String,
    /// In this run (`None`: no reading, or not on this board).
    pub this: Option<f64>,
    /// In the other run.
    pub other: Option<f64>,
}

impl Difference {
    /// This minus the other, when both have a value.
    pub fn change(&self) -> Option<f64> {
        Some(self.this? - self.other?).and_then(finite)
    }

    /// The change relative to the other's magnitude, when that is not 0.
    pub fn relative(&self) -> Option<f64> {
        let other = self.other?;
        (other != 0.0)
            .then(|| self.change().map(|d| d / other.abs()))
            .flatten()
            .and_then(finite)
    }
}

/// The rows comparing `this` with `other`: every quantity of `this` in its
/// order, then those only `other` has.
pub fn differences(this: &Record, other: &Record) -> Vec<Difference> {
    let mut rows: Vec<Difference> = this
        .quantities
        .iter()
        .map(|q| Difference {
            kind: q.kind,
            name: q.name.clone(),
            unit: q.unit.clone(),
            this: q.value,
            other: other.value(q.kind, &q.name),
        })
        .collect();
    for q in &other.quantities {
        if !rows.iter().any(|r| r.kind == q.kind && r.name == q.name) {
            rows.push(Difference {
                kind: q.kind,
                name: q.name.clone(),
                unit: q.unit.clone(),
                this: None,
                other: q.value,
            });
        }
    }
    rows
}

/// The comparison of `this` with `other` as a table: one row per quantity
/// with both values, the change (this − other) and the relative change.
pub fn differences_text(this: &Record, other: &Record) -> String {
    let mut out = format!(
        "{:<20} {:>18} {:>18} {:>16} {:>11}  unit\n",
        "quantity",
        clip_label(&this.label),
        clip_label(&other.label),
        "change",
        "relative"
    );
    for d in differences(this, other) {
        out += &format!(
            "{:<20} {:>18} {:>18} {:>16} {:>11}  {}\n",
            d.kind.label(&d.name),
            present::reading(d.this),
            present::reading(d.other),
            d.change().map_or("—".into(), |c| present::signed(
                c,
                present::Quantity::Change
            )),
            d.relative().map_or("—".into(), present::percent),
            d.unit
        );
    }
    for (record, whose) in [(this, "this run"), (other, "the other run")] {
        if !record.outcome.valid() {
            out += &format!(
                "({whose}, {}, {}: its physical values are not valid)\n",
                record.label,
                words::word(&record.outcome)
            );
        }
    }
    out
}

/// A label cut to fit an 18-character column.
fn clip_label(label: &str) -> String {
    if label.chars().count() <= 18 {
        label.to_string()
    } else {
        let cut: String = label.chars().take(17).collect();
        format!("{cut}…")
    }
}

/// Overlays `other`'s traces on a strip chart whose panels show the
/// channels `names` (one panel per name, in order): each channel `other`
/// also recorded gets its trace, labelled `compared: LABEL`. Returns how
/// many channels were overlaid.
pub fn overlay(chart: &mut Chart, names: &[String], other: &Traces, label: &str) -> usize {
    let mut overlaid = 0;
    for (panel, name) in chart.panels.iter_mut().zip(names) {
        if let Some(k) = other.names.iter().position(|n| n == name) {
            panel.series.push(Series::line(
                format!("compared: {label}"),
                other.times.clone(),
                other.values[k].clone(),
            ));
            overlaid += 1;
        }
    }
    overlaid
}

pub use crate::machine::number::tag;

/// An output file stem that carries the setting: the board's file stem,
/// the sheet's, then the tags, joined by `-`: `airplane-cruise-K3=250`.
/// Names from a board's content (a parameter `D/../../x`) stay one path
/// component: path separators and control characters become `_`, as does
/// a leading `.`. The caller checks it with [`crate::output::check_name`].
pub fn stem(board: &Path, sheet: Option<&Path>, tags: &[String]) -> String {
    let file_stem = |p: &Path| {
        p.file_stem()
            .map_or("board".into(), |s| s.to_string_lossy().into_owned())
    };
    let mut parts = vec![file_stem(board)];
    parts.extend(sheet.map(file_stem));
    parts.extend(tags.iter().cloned());
    let joined: String = parts
        .join("-")
        .chars()
        .map(|c| {
            if c == '/' || c == '\\' || c.is_control() {
                '_'
            } else {
                c
            }
        })
        .collect();
    match joined.strip_prefix('.') {
        Some(rest) => format!("_{rest}"),
        None => joined,
    }
}

/// The CSV of a sweep of parameter `name` over `values`: a header
/// `NAME,status`, then for each meter its variable's physical mean square
/// (`VAR_mean_square_UNIT²`) and its machine reading
/// (`METER_machine_V2macsec`), then each criterion's machine and physical
/// value, then the sweep's `measure` if its objective is one
/// (`NAME_UNIT`, `NAME` for a pure number); one row per point, numbers written exactly and only
/// for a valid point (an empty cell otherwise).
pub fn sweep_csv(
    p: &Compiled,
    name: &str,
    (values, evals): (&[f64], &[Evaluation]),
    measure: Option<&Measure>,
) -> String {
    let mut head = vec![name.to_string(), "status".into()];
    for m in &p.meters {
        let v = &p.variables[m.variable];
        head.push(format!(
            "{}_mean_square_{}",
            v.name,
            present::unit(&[(&v.unit, 2)])
        ));
        head.push(format!("{}_machine_V2macsec", m.name));
    }
    for c in &p.setup.criteria {
        head.push(c.name.clone());
        head.push(format!("{}_physical", c.name));
    }
    if let Some(m) = measure {
        head.push(match m.unit() {
            "" => m.name.clone(),
            unit => format!("{}_{unit}", m.name),
        });
    }
    let rows = values.iter().zip(evals).map(|(v, e)| {
        // Numbers only for a valid point, and only finite ones.
        let ok = e.outcome.valid();
        let cell = |x: Option<&f64>| {
            x.copied()
                .filter(|_| ok)
                .and_then(finite)
                .map_or(String::new(), exact)
        };
        let mut row = vec![exact(*v), key(e.outcome.status).to_string()];
        for i in 0..p.meters.len() {
            row.push(cell(e.mean_squares.get(i)));
            row.push(cell(e.machine.get(i)));
        }
        for j in 0..p.setup.criteria.len() {
            let c = e.criteria.get(j);
            row.push(cell(c.map(|c| &c.machine)));
            row.push(cell(c.map(|c| &c.physical)));
        }
        if measure.is_some() {
            row.push(cell(e.measured.as_ref()));
        }
        row
    });
    table::write(std::iter::once(head).chain(rows))
}
