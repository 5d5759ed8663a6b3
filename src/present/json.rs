//! The `--json` views of `run`, `sweep` (and its two-gain map), `optimize`
//! and `check`: one `Serialize` struct per object of the schema family
//! README documents (`anacomp-run-1`, `anacomp-sweep-1`, `anacomp-map-1`,
//! `anacomp-optimize-1`, `anacomp-check-1`), built from the library's
//! results by [`run`], [`sweep`], [`map::map`], [`optimize`] and [`check`];
//! the CLI only serialises them.
//!
//! A value that cannot be computed is `null`, never NaN: every number that
//! may be missing is an `Option<f64>` made by [`num`] or [`maybe`] (and
//! serde_json writes a non-finite `f64` as `null` too). Every status is a
//! fixed word.
//!
//! The fields of each struct are in alphabetical order, the order of the
//! keys the schemas have always been printed in, so the text stays byte for
//! byte what it was; a new field goes in its alphabetical place.

pub mod map;

use crate::present::provenance::Provenance;
use std::path::Path;

use serde::Serialize;

use crate::analysis::check::CheckResult;
use crate::analysis::linear::ModeInfo;
use crate::analysis::minimize::Bound;
use crate::machine::bookkeeping::{self, Reading};
use crate::machine::engine::{Run, Stop, Trace};
use crate::machine::program::{OpenSaturation, Program};
use crate::machine::setup::Compiled;
use crate::present::outcome::key;
use crate::present::readout;
use crate::study::measure::Measure;
use crate::study::optimize::{Optimization, Optimum, Step};
use crate::study::outcome::{self, Outcome};
use crate::study::{Evaluation, GAINS, Objective, Target};

/// The unit of every machine reading `∫ e² dτ`.
const MACHINE_UNIT: &str = "V²·macsec";

/// `Some(v)` if `v` is finite, else `None` (`null`).
fn num(v: f64) -> Option<f64> {
    v.is_finite().then_some(v)
}

/// An optional number, `None` (`null`) for `None` or a non-finite value.
fn maybe(v: Option<f64>) -> Option<f64> {
    v.and_then(num)
}

/// A path as the user gave it.
fn path(p: &Path) -> String {
    p.display().to_string()
}

/// A name with a number: a fixed parameter, a gain of a readjustment.
#[derive(Debug, Serialize)]
pub struct Named {
    /// The parameter's or gain's name.
    pub name: String,
    /// Its value.
    pub value: Option<f64>,
}

/// A mode: eigenvalue, natural frequency and damping ratio.
#[derive(Debug, Serialize)]
pub struct Mode {
    /// Imaginary part of the eigenvalue, per unit problem time.
    pub im: Option<f64>,
    /// Natural frequency `|λ|`.
    pub omega: Option<f64>,
    /// Real part of the eigenvalue, per unit problem time.
    pub re: Option<f64>,
    /// Damping ratio.
    pub zeta: Option<f64>,
}

impl From<&ModeInfo> for Mode {
    fn from(m: &ModeInfo) -> Self {
        Mode {
            im: num(m.lambda.im),
            omega: num(m.omega),
            re: num(m.lambda.re),
            zeta: num(m.zeta),
        }
    }
}

/// What an objective is: its name, definition, kind and unit.
#[derive(Debug, Serialize)]
pub struct ObjectiveView {
    /// What it is, in words.
    pub definition: String,
    /// Where it was chosen (the sheet, the command line, the default).
    pub from: String,
    /// `criterion` or `meter`.
    pub kind: &'static str,
    /// Its name (`R`, `n2`).
    pub name: String,
    /// Its unit, always the machine reading's.
    pub unit: &'static str,
}

impl ObjectiveView {
    /// `o`, chosen as `from` says.
    fn new(o: &Objective, from: &str) -> Self {
        ObjectiveView {
            definition: o.definition().to_string(),
            from: from.to_string(),
            kind: match o.target() {
                Target::Criterion(_) => "criterion",
                Target::Meter(_) => "meter",
                Target::Measure => "measure",
            },
            name: o.name().to_string(),
            unit: MACHINE_UNIT,
        }
    }
}

/// A meter of the board: name, variable, its unit and the units of the
/// values.
#[derive(Debug, Serialize)]
pub struct MeterSpec {
    /// Unit of the physical integral square (`rad²·airsec`).
    pub integral_square_unit: String,
    /// Unit of the machine reading.
    pub machine_unit: &'static str,
    /// The meter's name.
    pub name: String,
    /// The metered variable's unit.
    pub unit: String,
    /// The metered variable.
    pub variable: String,
}

/// The board's meters.
fn meter_specs(p: &Program) -> Vec<MeterSpec> {
    p.meters
        .iter()
        .map(|m| {
            let v = &p.variables[m.variable];
            MeterSpec {
                integral_square_unit: bookkeeping::result_unit(p, m),
                machine_unit: MACHINE_UNIT,
                name: m.name.clone(),
                unit: v.unit.clone(),
                variable: v.name.clone(),
            }
        })
        .collect()
}

/// A criterion of the sheet: its name and where it comes from.
#[derive(Debug, Serialize)]
pub struct CriterionSpec {
    /// Its name (`R`).
    pub name: String,
    /// Where it comes from (`Eq. 3.9`).
    pub source: String,
}

/// The sheet's criteria: each name and where it comes from.
fn criterion_specs(p: &Compiled) -> Vec<CriterionSpec> {
    p.setup
        .criteria
        .iter()
        .map(|c| CriterionSpec {
            name: c.name.clone(),
            source: c.source.clone(),
        })
        .collect()
}

/// A criterion's value from the machine readings and the physical ones.
#[derive(Debug, Serialize)]
pub struct CriterionView {
    /// From the machine readings (V²·macsec).
    pub machine: Option<f64>,
    /// Its name.
    pub name: String,
    /// From the physical integral squares.
    pub physical: Option<f64>,
}

/// What a status concerns: the component that overloaded, the mode that
/// grows, or the compiler's refusal (one of the three).
#[derive(Debug, Serialize)]
pub struct Detail {
    /// The component that overloaded.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub component: Option<String>,
    /// The compiler's refusal.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub message: Option<String>,
    /// The mode that grows.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mode: Option<Mode>,
    /// The value the diverged amplifier reached, volts (`null` if not
    /// finite).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub volts: Option<Option<f64>>,
    /// Where a diverged open amplifier's loop came nearest to solved.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub open_loop: Option<OpenLoop>,
}

/// Where an open amplifier's loop came nearest to solved before it
/// saturated ([`crate::machine::program::OpenSaturation`]).
#[derive(Debug, Serialize)]
pub struct OpenLoop {
    /// Its output there, volts.
    pub output_volts: Option<f64>,
    /// The sum of its inputs there (the residual), volts.
    pub residual_volts: Option<f64>,
    /// The sum's slope per volt of output there.
    pub slope: Option<f64>,
}

impl From<&OpenSaturation> for OpenLoop {
    fn from(o: &OpenSaturation) -> Self {
        Self {
            output_volts: num(o.output),
            residual_volts: num(o.sum),
            slope: num(o.slope),
        }
    }
}

impl Detail {
    /// What `o` concerns, `None` for an outcome that concerns nothing.
    fn of(o: &Outcome) -> Option<Self> {
        let none = Detail {
            component: None,
            message: None,
            mode: None,
            volts: None,
            open_loop: None,
        };
        match &o.detail {
            outcome::Detail::Overloaded(f) => Some(Detail {
                component: Some(f.component.clone()),
                ..none
            }),
            outcome::Detail::Unstable(m) => Some(Detail {
                mode: Some(m.into()),
                ..none
            }),
            outcome::Detail::Refused(why) => Some(Detail {
                message: Some(why.clone()),
                ..none
            }),
            outcome::Detail::Diverged {
                component,
                value,
                open,
            } => Some(Detail {
                component: Some(component.clone()),
                volts: Some(num(*value)),
                open_loop: open.as_ref().map(OpenLoop::from),
                ..none
            }),
            outcome::Detail::None => None,
        }
    }
}

// --- anacomp-sweep-1 ---------------------------------------------------------

/// `anacomp sweep --json` (schema `anacomp-sweep-1`).
#[derive(Debug, Serialize)]
pub struct SweepView {
    /// The board file.
    pub board: String,
    /// The sheet's criteria.
    pub criteria: Vec<CriterionSpec>,
    /// The other parameters set on the command line.
    pub fixed: Vec<Named>,
    /// The setting of least objective, if any point has one.
    pub least: Option<Least>,
    /// The board's meters.
    pub meters: Vec<MeterSpec>,
    /// The objective of `least`.
    pub objective: ObjectiveView,
    /// The parameter varied.
    pub parameter: Parameter,
    /// Each setting's results.
    pub points: Vec<Point>,
    /// Where the sweep came from: files, settings, profile, seed, version.
    pub provenance: Provenance,
    /// Always `anacomp-sweep-1`.
    pub schema: &'static str,
    /// The sheet's title.
    pub sheet: Option<String>,
    /// The sheet file.
    pub sheet_file: Option<String>,
    /// The board's title.
    pub title: String,
}

/// The parameter a sweep varies.
#[derive(Debug, Serialize)]
pub struct Parameter {
    /// Its name (`K1`).
    pub name: String,
    /// Its unit.
    pub unit: String,
}

/// The least objective of a sweep and where.
#[derive(Debug, Serialize)]
pub struct Least {
    /// `lower` or `upper` if the least lies on that end of the range (only
    /// the least of the range, not a minimum), else `null`.
    pub at_end: Option<&'static str>,
    /// The objective there.
    pub objective: f64,
    /// The parameter's value.
    pub value: f64,
}

/// One setting of a sweep.
#[derive(Debug, Serialize)]
pub struct Point {
    /// What the run at this setting gave.
    #[serde(flatten)]
    pub result: PointResult,
    /// The parameter's value.
    pub value: f64,
}

/// What the run at one setting of a sweep or a map gave.
#[derive(Debug, Serialize)]
pub struct PointResult {
    /// The criteria (numbers only for an `ok` point).
    pub criteria: Vec<CriterionView>,
    /// What the status concerns.
    pub detail: Option<Detail>,
    /// Each meter's values (numbers only for an `ok` point).
    pub meters: Vec<PointMeter>,
    /// The objective.
    pub objective: Option<f64>,
    /// The status word (`ok`, `unstable`, …).
    pub status: &'static str,
}

/// A meter's values at one setting of a sweep.
#[derive(Debug, Serialize)]
pub struct PointMeter {
    /// Physical integral square.
    pub integral_square: Option<f64>,
    /// Machine reading.
    pub machine: Option<f64>,
    /// The meter's name.
    pub name: String,
}

/// Where a sweep's view comes from: the files, the program and the
/// parameter varied with its unit and the others set.
pub struct SweepSource<'a> {
    /// The board file.
    pub board: &'a Path,
    /// The sheet file, if any.
    pub sheet: Option<&'a Path>,
    /// The compiled board.
    pub program: &'a Compiled,
    /// The parameter varied.
    pub name: &'a str,
    /// Its unit.
    pub unit: &'a str,
    /// The parameters set on the command line (the varied one left out).
    pub fixed: &'a [(String, f64)],
}

/// The view of a sweep over `values` with results `evals`, and the least
/// value of `goal` (chosen as `from` says).
pub fn sweep(
    source: &SweepSource,
    values: &[f64],
    evals: &[Evaluation],
    goal: &Objective,
    from: &str,
) -> SweepView {
    let p = source.program;
    let points = values
        .iter()
        .zip(evals)
        .map(|(&value, e)| Point {
            result: point_result(p, e, goal),
            value,
        })
        .collect();
    let objectives: Vec<Option<f64>> = evals.iter().map(|e| e.value(goal)).collect();
    let least = crate::study::least(values, &objectives).map(|l| Least {
        at_end: l.end.map(|e| match e {
            crate::study::End::Low => "lower",
            crate::study::End::High => "upper",
        }),
        objective: l.objective,
        value: l.value,
    });
    SweepView {
        board: path(source.board),
        criteria: criterion_specs(p),
        fixed: source
            .fixed
            .iter()
            .filter(|(n, _)| n != source.name)
            .map(|(n, v)| Named {
                name: n.clone(),
                value: Some(*v),
            })
            .collect(),
        least,
        meters: meter_specs(p),
        objective: ObjectiveView::new(goal, from),
        parameter: Parameter {
            name: source.name.to_string(),
            unit: source.unit.to_string(),
        },
        points,
        provenance: Provenance::of(p, source.board, source.sheet),
        schema: "anacomp-sweep-1",
        sheet: p.setup.sheet.clone(),
        sheet_file: source.sheet.map(path),
        title: p.setup.title.clone(),
    }
}

/// What the evaluation `e` of a sweep's or a map's point gave, its
/// readings shown only if its run is valid.
fn point_result(p: &Compiled, e: &Evaluation, goal: &Objective) -> PointResult {
    let ok = e.outcome.valid();
    let shown = |x: Option<&f64>| if ok { maybe(x.copied()) } else { None };
    PointResult {
        criteria: e
            .criteria
            .iter()
            .map(|c| CriterionView {
                machine: shown(Some(&c.machine)),
                name: c.name.clone(),
                physical: shown(Some(&c.physical)),
            })
            .collect(),
        detail: Detail::of(&e.outcome),
        meters: p
            .meters
            .iter()
            .enumerate()
            .map(|(i, m)| PointMeter {
                integral_square: shown(e.mean_squares.get(i)),
                machine: shown(e.machine.get(i)),
                name: m.name.clone(),
            })
            .collect(),
        objective: maybe(e.value(goal)),
        status: key(e.outcome.status),
    }
}

// --- anacomp-optimize-1 ------------------------------------------------------

/// `anacomp optimize --json` (schema `anacomp-optimize-1`).
#[derive(Debug, Serialize)]
pub struct OptimizeView {
    /// The objective at K = 0.
    pub at_zero: Option<f64>,
    /// The board file.
    pub board: String,
    /// Settings run.
    pub evaluated: usize,
    /// Nelder–Mead's optimum, if it ran.
    pub nelder_mead: Option<NelderMeadView>,
    /// The objective minimised.
    pub objective: ObjectiveView,
    /// The best of the procedures' results.
    pub procedure_best: Option<OptimumView>,
    /// One procedure per starting gain.
    pub procedures: Vec<ProcedureView>,
    /// Where the optimisation came from: files, settings, profile, seed,
    /// version.
    pub provenance: Provenance,
    /// Settings asked for again.
    pub repeats: usize,
    /// Always `anacomp-optimize-1`.
    pub schema: &'static str,
    /// Each gain's search range.
    pub search: Vec<Range>,
    /// The sheet's title.
    pub sheet: Option<String>,
    /// The sheet file.
    pub sheet_file: String,
    /// The board's title.
    pub title: String,
}

/// A gain's search range.
#[derive(Debug, Serialize)]
pub struct Range {
    /// Upper end.
    pub high: f64,
    /// Lower end.
    pub low: f64,
    /// The gain.
    pub name: &'static str,
}

/// A gain of an optimum, with the bound it sits on.
#[derive(Debug, Serialize)]
pub struct Gain {
    /// `lower`, `upper` or `null`.
    pub at_bound: Option<&'static str>,
    /// The gain.
    pub name: &'static str,
    /// Its value.
    pub value: Option<f64>,
}

/// An optimum with its reduction from K = 0.
#[derive(Debug, Serialize)]
pub struct OptimumView {
    /// Its gains.
    pub gains: Vec<Gain>,
    /// The objective there.
    pub objective: Option<f64>,
    /// Whether a gain sits on a bound of its range.
    pub on_a_bound: bool,
    /// Per cent below the objective at K = 0.
    pub reduction_percent: Option<f64>,
}

impl OptimumView {
    /// `o`, found by `opt`.
    fn new(o: &Optimum, opt: &Optimization) -> Self {
        OptimumView {
            gains: (0..4)
                .map(|g| Gain {
                    at_bound: o.bounds[g].map(Bound::word),
                    name: GAINS[g],
                    value: num(o.k[g]),
                })
                .collect(),
            objective: num(o.value),
            on_a_bound: o.on_a_bound(),
            reduction_percent: maybe(opt.reduction(o.value)),
        }
    }
}

/// Nelder–Mead's optimum and its cost.
#[derive(Debug, Serialize)]
pub struct NelderMeadView {
    /// Settings it ran.
    pub evaluations: usize,
    /// Its optimum.
    pub optimum: OptimumView,
}

/// One procedure of the paper's search.
#[derive(Debug, Serialize)]
pub struct ProcedureView {
    /// Its result.
    pub result: Option<OptimumView>,
    /// The gain it starts from.
    pub start: &'static str,
    /// Its steps.
    pub steps: Vec<StepView>,
}

/// A gain tried at a step, with the best value found for it.
#[derive(Debug, Serialize)]
pub struct Trial {
    /// `lower`, `upper` or `null`.
    pub at_bound: Option<&'static str>,
    /// The gain.
    pub name: &'static str,
    /// The objective there, `null` if none was found.
    pub objective: Option<f64>,
    /// The value found, `null` if none.
    pub value: Option<f64>,
}

/// One step of a procedure: `alone` (step 1), `add` or `readjust`; the
/// fields a kind does not have are left out.
#[derive(Debug, Serialize)]
pub struct StepView {
    /// The gain chosen (`add`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub chosen: Option<Option<&'static str>>,
    /// The gains held (`add`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub fixed: Option<Vec<Named>>,
    /// The gains readjusted (`readjust`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub gains: Option<Vec<Named>>,
    /// `alone`, `add` or `readjust`.
    pub kind: &'static str,
    /// The objective after readjusting (`readjust`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub objective: Option<Option<f64>>,
    /// Its number, 1–7.
    pub step: usize,
    /// The gains tried (`alone`, `add`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub trials: Option<Vec<Trial>>,
}

impl StepView {
    /// `s`, a step of `opt`.
    fn new(s: &Step, opt: &Optimization) -> Self {
        let found = |g: usize, t: Option<(f64, f64)>| match t {
            Some((x, f)) => Trial {
                at_bound: opt.ranges.bound(g, x).map(Bound::word),
                name: GAINS[g],
                objective: num(f),
                value: num(x),
            },
            None => Trial {
                at_bound: None,
                name: GAINS[g],
                objective: None,
                value: None,
            },
        };
        let pairs = |list: &[(usize, f64)]| -> Vec<Named> {
            list.iter()
                .map(|&(g, x)| Named {
                    name: GAINS[g].to_string(),
                    value: num(x),
                })
                .collect()
        };
        let empty = StepView {
            chosen: None,
            fixed: None,
            gains: None,
            kind: "",
            objective: None,
            step: 0,
            trials: None,
        };
        match s {
            Step::Alone { gain, found: t } => StepView {
                kind: "alone",
                step: 1,
                trials: Some(vec![found(*gain, *t)]),
                ..empty
            },
            Step::Add {
                number,
                fixed,
                trials,
                chosen,
            } => StepView {
                chosen: Some(chosen.map(|g| GAINS[g])),
                fixed: Some(pairs(fixed)),
                kind: "add",
                step: *number,
                trials: Some(trials.iter().map(|&(g, t)| found(g, t)).collect()),
                ..empty
            },
            Step::Readjust {
                number,
                gains,
                value,
            } => StepView {
                gains: Some(pairs(gains)),
                kind: "readjust",
                objective: Some(num(*value)),
                step: *number,
                ..empty
            },
        }
    }
}

/// The view of an optimisation of `p` (board file `board`, sheet file
/// `sheet`); `from` says where the objective came from.
pub fn optimize(
    board: &Path,
    sheet: &Path,
    p: &Compiled,
    opt: &Optimization,
    from: &str,
) -> OptimizeView {
    OptimizeView {
        at_zero: maybe(opt.at_zero),
        board: path(board),
        evaluated: opt.evaluated,
        nelder_mead: opt.nelder_mead.as_ref().map(|n| NelderMeadView {
            evaluations: n.evals,
            optimum: OptimumView::new(&n.optimum, opt),
        }),
        objective: ObjectiveView::new(&opt.objective, from),
        procedure_best: opt
            .procedure_best
            .as_ref()
            .map(|o| OptimumView::new(o, opt)),
        procedures: opt
            .procedures
            .iter()
            .map(|pr| ProcedureView {
                result: pr.result.as_ref().map(|o| OptimumView::new(o, opt)),
                start: GAINS[pr.start],
                steps: pr.steps.iter().map(|s| StepView::new(s, opt)).collect(),
            })
            .collect(),
        provenance: Provenance::of(p, board, Some(sheet)),
        repeats: opt.repeats,
        schema: "anacomp-optimize-1",
        search: (0..4)
            .map(|g| Range {
                high: opt.ranges.0[g].1,
                low: opt.ranges.0[g].0,
                name: GAINS[g],
            })
            .collect(),
        sheet: p.setup.sheet.clone(),
        sheet_file: path(sheet),
        title: p.setup.title.clone(),
    }
}

// --- anacomp-check-1 ---------------------------------------------------------

/// `anacomp check --json` (schema `anacomp-check-1`).
#[derive(Debug, Serialize)]
pub struct CheckView {
    /// `ok`, `failed` or `not_judged`.
    pub agreement: &'static str,
    /// The board file.
    pub board: String,
    /// Why the frequency-domain values are missing, if they are.
    pub frequency_note: Option<String>,
    /// The input (gust) source, `null` for a board without one.
    pub input: Option<Input>,
    /// Each meter's values by every method.
    pub meters: Vec<MeterCheckView>,
    /// The modes of the linearised board.
    pub modes: Vec<Mode>,
    /// Where the check came from: files, settings, profile, seed, version.
    pub provenance: Provenance,
    /// Whether the run the check compares was valid.
    pub run_valid: bool,
    /// Always `anacomp-check-1`.
    pub schema: &'static str,
    /// The sheet's title.
    pub sheet: Option<String>,
    /// The board's title.
    pub title: String,
    /// The relative difference allowed.
    pub tolerance: f64,
    /// Why the agreement was not judged.
    pub why: Option<String>,
    /// The worst relative difference.
    pub worst_difference: Option<f64>,
}

/// A board's input source.
#[derive(Debug, Serialize)]
pub struct Input {
    /// Its name.
    pub name: String,
    /// Its unit.
    pub unit: String,
}

/// A meter's integral square by every method, with the differences.
#[derive(Debug, Serialize)]
pub struct MeterCheckView {
    /// By Dryden's spectrum.
    pub dryden: Option<f64>,
    /// RK4's trace against Duhamel's integral, `null` when not computed.
    pub duhamel_difference: Option<f64>,
    /// From the frequency response.
    pub frequency: Option<f64>,
    /// `frequency` against `lyapunov`, relative.
    pub frequency_vs_lyapunov: Option<f64>,
    /// From the Lyapunov equation.
    pub lyapunov: Option<f64>,
    /// Zero crossings by Dryden's spectrum.
    pub n0_dryden: Option<f64>,
    /// Zero crossings by the exponential spectrum.
    pub n0_exponential: Option<f64>,
    /// The meter's name.
    pub name: String,
    /// From the RK4 run.
    pub rk4: Option<f64>,
    /// `rk4` against `lyapunov`, relative.
    pub rk4_vs_lyapunov: Option<f64>,
    /// Whether the methods' agreement tests anything: `false` for a
    /// variable that is identically 0 on the board (its comparisons and
    /// zero-crossing counts are then `null`).
    pub tested: bool,
    /// The metered variable's unit.
    pub unit: String,
    /// The metered variable.
    pub variable: String,
    /// By von Kármán's spectrum.
    pub von_karman: Option<f64>,
}

/// The view of the check `r` of `p` (board file `board`) at `tolerance`.
pub fn check(
    board: &Path,
    sheet: Option<&Path>,
    p: &Compiled,
    r: &CheckResult,
    tolerance: f64,
) -> CheckView {
    let meters = r
        .meters
        .iter()
        .map(|m| {
            let tested = !m.identically_zero;
            let rel = |a: f64, b: f64| num(m.relative(a, b)).filter(|_| tested);
            MeterCheckView {
                dryden: maybe(m.dryden),
                duhamel_difference: if !tested || r.frequency_note.is_some() || m.duhamel.is_empty()
                {
                    None
                } else {
                    num(m.duhamel_difference())
                },
                frequency: maybe(m.frequency),
                frequency_vs_lyapunov: m.frequency.and_then(|f| rel(f, m.lyapunov)),
                lyapunov: num(m.lyapunov),
                n0_dryden: maybe(m.n0_dryden).filter(|_| tested),
                n0_exponential: maybe(m.n0_exponential).filter(|_| tested),
                name: m.name.clone(),
                rk4: num(m.rk4),
                rk4_vs_lyapunov: rel(m.rk4, m.lyapunov),
                tested,
                unit: m.unit.clone(),
                variable: m.variable.clone(),
                von_karman: maybe(m.von_karman),
            }
        })
        .collect();
    let (worst_difference, agreement, why) = match r.worst_difference() {
        Ok(w) if w <= tolerance => (num(w), "ok", None),
        Ok(w) => (num(w), "failed", None),
        Err(why) => (None, "not_judged", Some(why.to_string())),
    };
    CheckView {
        agreement,
        board: path(board),
        frequency_note: r.frequency_note.clone(),
        input: (!r.input.is_empty()).then(|| Input {
            name: r.input.clone(),
            unit: r.input_unit.clone(),
        }),
        meters,
        modes: r.modes.iter().map(Mode::from).collect(),
        provenance: Provenance::of(p, board, sheet),
        run_valid: r.run_valid,
        schema: "anacomp-check-1",
        sheet: p.setup.sheet.clone(),
        title: p.setup.title.clone(),
        tolerance,
        why,
        worst_difference,
    }
}

// --- anacomp-run-1 -----------------------------------------------------------

/// `anacomp run --json` (schema `anacomp-run-1`): the board, the stop, the
/// overloads, each meter's reading and physical value, the criteria.
#[derive(Debug, Serialize)]
pub struct RunView {
    /// The board file.
    pub board: String,
    /// The sheet's criteria (physical values `null` for an invalid run).
    pub criteria: Vec<CriterionView>,
    /// Each meter's reading.
    pub meters: Vec<RunMeter>,
    /// The measures asked for (`--measure`, the board's and the sheet's).
    pub measures: Vec<MeasureView>,
    /// Every amplifier that overloaded.
    pub overloads: Vec<OverloadView>,
    /// Every amplifier's peak.
    pub peaks: Vec<PeakView>,
    /// Where the run came from: files, settings, profile, seed, version.
    pub provenance: Provenance,
    /// Always `anacomp-run-1`.
    pub schema: &'static str,
    /// The sheet's title.
    pub sheet: Option<String>,
    /// Steps taken.
    pub steps: u64,
    /// Why the run stopped.
    pub stop: StopView,
    /// The board's title.
    pub title: String,
    /// Whether the readings are valid.
    pub valid: bool,
}

/// An amplifier's largest |output| over the run and its headroom to the
/// reference (all `null` where the run diverged past a finite value).
#[derive(Debug, Serialize)]
pub struct PeakView {
    /// When, macsecs.
    pub at_macsecs: Option<f64>,
    /// The amplifier.
    pub component: String,
    /// The reference less |peak|, volts (negative: overloaded).
    pub headroom_volts: Option<f64>,
    /// The output of greatest magnitude, volts, with its sign.
    pub peak_volts: Option<f64>,
}

/// A measure and its value on the run.
#[derive(Debug, Serialize)]
pub struct MeasureView {
    /// Its text (`peak(X)`).
    pub definition: String,
    /// Its name.
    pub name: String,
    /// The value's unit.
    pub unit: String,
    /// Its value (`null` if the run is not valid or does not reach it).
    pub value: Option<f64>,
}

impl RunView {
    /// The view with every amplifier's peak in `trace` (a run of `p` that
    /// recorded every amplifier), as the text's peak table gives them.
    pub fn with_peaks(mut self, p: &Program, trace: &Trace) -> Self {
        self.peaks = readout::amplifier_peaks(p, trace)
            .into_iter()
            .map(|(c, peak)| PeakView {
                at_macsecs: peak.map(|(_, at)| at),
                component: p.components[c].name.clone(),
                headroom_volts: peak.map(|(v, _)| p.reference - v.abs()),
                peak_volts: peak.map(|(v, _)| v),
            })
            .collect();
        self
    }

    /// The view with `measures` and their `values` (shown only where the
    /// run is valid, as in the text).
    pub fn with_measures(mut self, measures: &[Measure], values: &[Option<f64>]) -> Self {
        let valid = self.valid;
        self.measures = measures
            .iter()
            .zip(values)
            .map(|(m, v)| MeasureView {
                definition: m.text.clone(),
                name: m.name.clone(),
                unit: m.unit().to_string(),
                value: v.filter(|_| valid).and_then(num),
            })
            .collect();
        self
    }
}

/// Why a run stopped: `settled`, `time_limit` or `diverged` (with the
/// component and its voltage).
#[derive(Debug, Serialize)]
pub struct StopView {
    /// When, macsecs.
    pub at_macsecs: f64,
    /// The component that diverged.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub component: Option<String>,
    /// `settled`, `time_limit` or `diverged`.
    pub kind: &'static str,
    /// Its voltage (`null` if not finite).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub volts: Option<Option<f64>>,
    /// If it is an open amplifier, where its loop came nearest to solved.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub open_loop: Option<OpenLoop>,
}

/// An amplifier's overload.
#[derive(Debug, Serialize)]
pub struct OverloadView {
    /// The amplifier.
    pub component: String,
    /// When it first passed the limit, macsecs.
    pub first_at_macsecs: f64,
    /// When it peaked, macsecs.
    pub peak_at_macsecs: f64,
    /// Its peak, volts.
    pub peak_volts: Option<f64>,
}

/// A meter's reading in a run.
#[derive(Debug, Serialize)]
pub struct RunMeter {
    /// The physical integral square (`null` for an invalid run or a chain
    /// with a pot at 0).
    pub integral_square: Option<f64>,
    /// Its unit.
    pub integral_square_unit: String,
    /// The meter's name.
    pub name: String,
    /// The metered variable's unit.
    pub unit: String,
    /// The metered variable.
    pub variable: String,
    /// The voltmeter's reading.
    pub volts: Option<f64>,
}

/// Why the run stopped, when, and (if it diverged) where, at what voltage
/// and, for an open amplifier, where its loop came nearest to solved (from
/// the run's `outcome`).
fn stop_view(p: &Compiled, stop: &Stop, outcome: &Outcome) -> StopView {
    let view = |at, kind| StopView {
        at_macsecs: at,
        component: None,
        kind,
        volts: None,
        open_loop: None,
    };
    match *stop {
        Stop::Settled { at } => view(at, "settled"),
        Stop::TimeLimit { at } => view(at, "time_limit"),
        Stop::Diverged {
            at,
            component,
            value,
        } => StopView {
            component: Some(p.components[component].name.clone()),
            volts: Some(num(value)),
            open_loop: match &outcome.detail {
                outcome::Detail::Diverged { open, .. } => open.as_ref().map(OpenLoop::from),
                _ => None,
            },
            ..view(at, "diverged")
        },
    }
}

/// The view of `run` of `p` (of `provenance`) with its `outcome` and
/// `readings`; the physical values are shown only if the outcome is valid.
pub fn run(
    p: &Compiled,
    provenance: &Provenance,
    (run, outcome): (&Run, &Outcome),
    readings: &[Reading],
) -> RunView {
    let valid = outcome.valid();
    let stop = stop_view(p, &run.stop, outcome);
    let overloads = run
        .overloads
        .iter()
        .map(|o| OverloadView {
            component: p.components[o.component].name.clone(),
            first_at_macsecs: o.first_at,
            peak_at_macsecs: o.peak_at,
            peak_volts: num(o.peak),
        })
        .collect();
    let meters = readings
        .iter()
        .map(|r| RunMeter {
            integral_square: if valid {
                maybe(r.integral_square)
            } else {
                None
            },
            integral_square_unit: r.result_unit.clone(),
            name: r.meter.clone(),
            unit: r.unit.clone(),
            variable: r.variable.clone(),
            volts: num(r.volts),
        })
        .collect();
    let squares: Vec<f64> = readings
        .iter()
        .map(|r| r.integral_square.unwrap_or(f64::NAN))
        .collect();
    let machine = bookkeeping::machine_readings(p, &squares);
    let shown = |v: f64| if valid { num(v) } else { None };
    let criteria = bookkeeping::criteria(p, &machine, &squares)
        .into_iter()
        .map(|c| CriterionView {
            machine: shown(c.machine),
            name: c.name,
            physical: shown(c.physical),
        })
        .collect();
    RunView {
        board: provenance.board.clone(),
        criteria,
        measures: Vec::new(),
        meters,
        overloads,
        peaks: Vec::new(),
        provenance: provenance.clone(),
        schema: "anacomp-run-1",
        sheet: p.setup.sheet.clone(),
        steps: run.stats.steps,
        stop,
        title: p.setup.title.clone(),
        valid,
    }
}
