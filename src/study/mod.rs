//! Studies built on "set the parameters, run, read the meters": single
//! evaluations with their status, parallel sweeps of one parameter, the
//! named objective the optimiser ([`crate::study::optimize`]) minimises, and the
//! search ranges of K1–K4.

pub mod gusts;
pub mod imperfections;
pub mod map;
pub mod measure;
pub mod optimize;
pub mod outcome;
pub mod scale;
pub mod turbulence;

use rayon::prelude::*;

use crate::analysis::linear::Stability;
use crate::machine::board::{LoadedBoard, LoadedSheet};
use crate::machine::bookkeeping;
use crate::machine::compiler::{self, Settings};
use crate::machine::diagnostics::{Problem, Problems, locate_in};
use crate::machine::engine::{self, RunPlan, RunRequest, Stop};
use crate::machine::program::{OptionsError, Program};
use crate::machine::setup::Compiled;

pub use outcome::{Outcome, Status};

pub use crate::machine::bookkeeping::CriterionValue;

/// The outcome of one setting of the parameters.
#[derive(Debug, Clone, PartialEq)]
pub struct Evaluation {
    /// The parameter values set (on top of the sheet).
    pub sets: Vec<(String, f64)>,
    /// How it ended: whether the numbers below mean anything.
    pub outcome: Outcome,
    /// Physical mean square of each meter's variable (`∫ y² dt`).
    pub mean_squares: Vec<f64>,
    /// The paper's machine reading `∫ e² dτ` of each meter (V²·macsec).
    pub machine: Vec<f64>,
    /// The sheet's criteria.
    pub criteria: Vec<CriterionValue>,
    /// The value of the study's objective where that is a measure
    /// ([`measure::Measure`], in its unit); `None` otherwise, or where the
    /// run does not reach what it asks for.
    pub measured: Option<f64>,
}

/// What an objective is, by index into the program's criteria or meters.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Target {
    /// A criterion of the sheet, from the machine readings (the paper's R).
    Criterion(usize),
    /// One meter's machine reading `∫ e² dτ`.
    Meter(usize),
    /// A measure of a channel ([`Objective::measure`]).
    Measure,
}

/// What the optimisers minimise, chosen by name: a criterion of the sheet
/// (`R`, `R'`) or a meter of the board (`n2`, `q2`, `eta2`), from the
/// machine readings in V²·macsec, or a measure of a channel (`peak(x)`,
/// [`measure`]). It knows its name and says what it is.
#[derive(Debug, Clone, PartialEq)]
pub struct Objective {
    name: String,
    target: Target,
    definition: String,
    measure: Option<measure::Measure>,
}

impl Objective {
    /// The objective `name` names in `p`: a criterion of its sheet, or else
    /// one of its meters, matched regardless of case. Refused, with the
    /// name it most likely means, if it is neither.
    /// Text written as a measure (`peak(x)`) is read as one.
    pub fn resolve(p: &Compiled, name: &str) -> Result<Self, ObjectiveError> {
        if measure::looks_like_measure(name) {
            return Ok(Self::of_measure(measure::Measure::parse(p, name)?));
        }
        let names = p.setup.objective_names(&p.meters);
        let found = compiler::settings::resolve_name(name, &names).map_err(|guess| {
            ObjectiveError::Unknown {
                name: name.to_string(),
                guess: guess.map(str::to_string),
                objectives: names.iter().map(|n| n.to_string()).collect(),
            }
        })?;
        let target = match p.setup.criteria.iter().position(|c| c.name == found) {
            Some(i) => Target::Criterion(i),
            None => Target::Meter(
                p.meters
                    .iter()
                    .position(|m| m.name == found)
                    .expect("a name resolve_name returned"),
            ),
        };
        Ok(Self {
            name: found.to_string(),
            target,
            definition: definition(p, target),
            measure: None,
        })
    }

    /// The objective `name` names for `board` with `sheet`, compiled as
    /// `p`: a measure they declare ([`measure::declared`], by name,
    /// regardless of case), else as [`Objective::resolve`] finds it.
    pub fn resolve_in(
        p: &Compiled,
        (board, sheet): (&LoadedBoard, Option<&LoadedSheet>),
        name: &str,
    ) -> Result<Self, ObjectiveError> {
        let declared = measure::declared(p, board, sheet)?;
        let names: Vec<&str> = declared.iter().map(|m| m.name.as_str()).collect();
        match compiler::settings::resolve_name(name, &names) {
            Ok(n) => {
                let n = n.to_string();
                let m = declared
                    .into_iter()
                    .find(|m| m.name == n)
                    .expect("resolved");
                Ok(Self::of_measure(m))
            }
            Err(_) => Self::resolve(p, name),
        }
    }

    /// [`Objective::default_for`], or where the sheet has no criteria and
    /// the board no meters, the first measure they declare.
    pub fn default_in(
        p: &Compiled,
        (board, sheet): (&LoadedBoard, Option<&LoadedSheet>),
    ) -> Result<Self, ObjectiveError> {
        match Self::default_for(p) {
            Err(ObjectiveError::Nothing) => measure::declared(p, board, sheet)?
                .into_iter()
                .next()
                .map(Self::of_measure)
                .ok_or(ObjectiveError::Nothing),
            found => found,
        }
    }

    /// The objective that is measure `m`.
    pub fn of_measure(m: measure::Measure) -> Self {
        let unit = match m.unit() {
            "" => String::new(),
            unit => format!(" in {unit}"),
        };
        let definition = format!(
            "{}: {}, a measure of {}{unit}, from a run recorded on every step",
            m.name, m.text, m.channel.name
        );
        Self {
            name: m.name.clone(),
            target: Target::Measure,
            definition,
            measure: Some(m),
        }
    }

    /// The measure it is, if it is one.
    pub fn measure(&self) -> Option<&measure::Measure> {
        self.measure.as_ref()
    }

    /// The sheet's objective: the one its `objective` names, else its first
    /// criterion, else the board's first meter; `Err` if there is none.
    pub fn default_for(p: &Compiled) -> Result<Self, ObjectiveError> {
        let name = p
            .setup
            .objective
            .as_deref()
            .or_else(|| p.setup.criteria.first().map(|c| c.name.as_str()))
            .or_else(|| p.meters.first().map(|m| m.name.as_str()))
            .ok_or(ObjectiveError::Nothing)?;
        Self::resolve(p, name)
    }

    /// Its name as the sheet or board spells it (`R`, `n2`).
    pub fn name(&self) -> &str {
        &self.name
    }

    /// What it picks out of an evaluation.
    pub fn target(&self) -> Target {
        self.target
    }

    /// What it is: `R (Eq. 3.9), from machine readings: …` or
    /// `n2: machine reading ∫e_n² dτ, V²·macsec`.
    pub fn definition(&self) -> &str {
        &self.definition
    }
}

/// Why no objective can be chosen.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ObjectiveError {
    /// The name is neither a criterion of the sheet nor a meter of the
    /// board: the name it most likely means, and every objective there is.
    #[error("{}", unknown_text(.name, .guess.as_deref(), .objectives))]
    Unknown {
        /// The name given.
        name: String,
        /// The objective it most likely means, if any is close.
        guess: Option<String>,
        /// The objectives there are, criteria first.
        objectives: Vec<String>,
    },
    /// The sheet has no criteria and the board no meters.
    #[error(
        "nothing to minimise: the sheet has no criteria and the board no meters\n    hint: minimise a measure of a channel, e.g. --measure \"peak(X)\" ({})",
        measure::FORMS
    )]
    Nothing,
    /// A measure that cannot be read.
    #[error(transparent)]
    Measure(#[from] measure::MeasureError),
}

/// The message of [`ObjectiveError::Unknown`].
fn unknown_text(name: &str, guess: Option<&str>, objectives: &[String]) -> String {
    let list = if objectives.is_empty() {
        "none: the sheet has no criteria and the board no meters".to_string()
    } else {
        objectives.join(", ")
    };
    match guess {
        Some(m) => format!(
            "`{name}` is neither a criterion of the sheet nor a meter of the board; did you mean {m}? The objectives are: {list}"
        ),
        None => format!(
            "`{name}` is neither a criterion of the sheet nor a meter of the board; the objectives are: {list}"
        ),
    }
}

/// Why a study cannot be set up, or one of its settings compiled or run.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum StudyError {
    /// The board does not compile with the sheet and the setting (the
    /// compiler's problems, each at its place).
    #[error(transparent)]
    Compile(#[from] Problems),
    /// The objective named, or the sheet's, is not there.
    #[error(transparent)]
    Objective(#[from] ObjectiveError),
    /// The run asked for cannot be run with the board's step.
    #[error(transparent)]
    Options(#[from] OptionsError),
}

/// The text of [`Objective::definition`].
fn definition(p: &Compiled, target: Target) -> String {
    match target {
        Target::Criterion(i) => {
            let c = &p.setup.criteria[i];
            // In the board's order of the meters (the compiler checked
            // that every weight names one).
            let terms: Vec<String> = p
                .meters
                .iter()
                .filter_map(|m| {
                    let w = c.machine_weights.get(&m.name)?;
                    Some(format!("{}·{}", crate::machine::number::exact(*w), m.name))
                })
                .collect();
            format!(
                "{} ({}), from machine readings: {} (V²·macsec)",
                c.name,
                c.source,
                terms.join(" + ")
            )
        }
        Target::Meter(i) => {
            let m = &p.meters[i];
            format!(
                "{}: machine reading ∫e_{}² dτ, V²·macsec",
                m.name, p.variables[m.variable].name
            )
        }
        Target::Measure => String::new(),
    }
}

impl Evaluation {
    /// The objective's value, or `None` if the evaluation is not valid or
    /// the value is not a finite number (a criterion weighing a meter that
    /// has no reading).
    pub fn value(&self, objective: &Objective) -> Option<f64> {
        if !self.outcome.valid() {
            return None;
        }
        match objective.target {
            Target::Criterion(i) => self.criteria.get(i).map(|c| c.machine),
            Target::Meter(i) => self.machine.get(i).copied(),
            Target::Measure => self.measured,
        }
        .filter(|v| v.is_finite())
    }
}

/// A board with its sheet, ready to evaluate.
#[derive(Clone)]
pub struct Study<'a> {
    /// The board.
    pub board: &'a LoadedBoard,
    /// Its pot sheet.
    pub sheet: Option<&'a LoadedSheet>,
    /// What the optimisers minimise.
    pub objective: Objective,
    /// `--seed`: every noise generator reseeded ([`Settings::seed`]).
    pub seed: Option<u64>,
}

impl<'a> Study<'a> {
    /// The board and sheet with the sheet's objective
    /// ([`Objective::default_for`]), or the one `objective` names; `Err`
    /// (the compiler's problems, or the refusal of the name) if the board
    /// does not compile with the sheet or the name is not an objective.
    pub fn new(
        board: &'a LoadedBoard,
        sheet: Option<&'a LoadedSheet>,
        objective: Option<&str>,
    ) -> Result<Self, StudyError> {
        let p = Study::program_of(board, sheet, None, &[], &[])?;
        let objective = match objective {
            Some(name) => Objective::resolve_in(&p, (board, sheet), name)?,
            None => Objective::default_in(&p, (board, sheet))?,
        };
        Ok(Study {
            board,
            sheet,
            objective,
            seed: None,
        })
    }

    fn program_of(
        board: &LoadedBoard,
        sheet: Option<&LoadedSheet>,
        seed: Option<u64>,
        sets: &[(String, f64)],
        pots: &[(String, f64)],
    ) -> Result<Compiled, Problems> {
        let settings = Settings {
            sheet,
            overrides: pots.to_vec(),
            sets: sets.to_vec(),
            profile: None,
            seed,
        };
        compiler::compile(board, &settings)
    }

    /// Compiles with parameter values `sets` (on top of the sheet).
    pub fn program(&self, sets: &[(String, f64)]) -> Result<Compiled, Problems> {
        Study::program_of(self.board, self.sheet, self.seed, sets, &[])
    }

    /// Evaluates one setting: refuse, or check stability, or run and read.
    pub fn evaluate(&self, sets: &[(String, f64)]) -> Evaluation {
        self.evaluate_with(sets, &[])
    }

    /// Evaluates parameter values `sets` with single pots `pots` set on top
    /// (as `--pot` sets them, applied last), as [`Study::evaluate`] does.
    pub fn evaluate_with(&self, sets: &[(String, f64)], pots: &[(String, f64)]) -> Evaluation {
        match self.prepare(sets, pots) {
            Prepared::Decided(ev) => ev,
            Prepared::Run(ev, p, request) => {
                let run = engine::run_with(&p, &request);
                self.finish(ev, &p, &run)
            }
        }
    }

    /// Evaluates each setting `(sets, pots)` as [`Study::evaluate_with`]
    /// does, their runs stepped together in lanes ([`engine::run_lanes`],
    /// each bit for bit its run alone), compiling and reading in parallel;
    /// the evaluations in the order given.
    pub fn evaluate_many(&self, points: &[Setting]) -> Vec<Evaluation> {
        let prepared: Vec<Prepared> = points
            .par_iter()
            .map(|(sets, pots)| self.prepare(sets, pots))
            .collect();
        let batch: Vec<(&Program, &RunRequest)> = prepared
            .iter()
            .filter_map(|p| match p {
                Prepared::Run(_, p, request) => Some((&p.program, request)),
                Prepared::Decided(_) => None,
            })
            .collect();
        let mut runs = engine::run_lanes(&batch).into_iter();
        let ready: Vec<(Prepared, Option<engine::Run>)> = prepared
            .into_iter()
            .map(|p| {
                let run = matches!(p, Prepared::Run(..)).then(|| runs.next().expect("a run"));
                (p, run)
            })
            .collect();
        ready
            .into_par_iter()
            .map(|(p, run)| match (p, run) {
                (Prepared::Run(ev, p, _), Some(run)) => self.finish(ev, &p, &run),
                (Prepared::Decided(ev), _) | (Prepared::Run(ev, ..), None) => ev,
            })
            .collect()
    }

    /// A setting compiled and checked: refused or unstable (decided), or
    /// to be run as requested.
    fn prepare(&self, sets: &[(String, f64)], pots: &[(String, f64)]) -> Prepared {
        let mut ev = Evaluation {
            sets: sets.to_vec(),
            outcome: Outcome::refused(String::new()),
            mean_squares: Vec::new(),
            machine: Vec::new(),
            criteria: Vec::new(),
            measured: None,
        };
        let p = match Study::program_of(self.board, self.sheet, self.seed, sets, pots) {
            Ok(p) => p,
            Err(e) => {
                ev.outcome = Outcome::refused(e.to_string());
                return Prepared::Decided(ev);
            }
        };
        // Only the exact test refuses a setting before running: a
        // linearisation about τ = 0 says nothing certain about a nonlinear
        // board's fate.
        let st = Stability::of(&p);
        if let Some(mode) = st.unstable_mode().filter(|_| !st.linearised) {
            ev.outcome = Outcome::unstable(mode);
            return Prepared::Decided(ev);
        }
        // A study reads meters, not traces, unless it measures a channel.
        let quiet = RunRequest::unrecorded(&p);
        let request = match &self.objective.measure {
            Some(m) => m.request(&quiet),
            None => quiet,
        };
        Prepared::Run(ev, Box::new(p), request)
    }

    /// The evaluation of a prepared setting from its run.
    fn finish(&self, mut ev: Evaluation, p: &Compiled, run: &engine::Run) -> Evaluation {
        ev.measured = self
            .objective
            .measure
            .as_ref()
            .and_then(|m| m.value(&run.trace));
        ev.outcome = Outcome::of(p, run);
        let readings = bookkeeping::readings(p, &run.meters);
        ev.mean_squares = readings
            .iter()
            .map(|r| r.integral_square.unwrap_or(f64::NAN))
            .collect();
        ev.machine = bookkeeping::machine_readings(p, &ev.mean_squares);
        ev.criteria = bookkeeping::criteria(p, &ev.machine, &ev.mean_squares);
        ev
    }

    /// Runs one setting for `time` macsecs with the recorder on every metered
    /// variable (the transients of Figs. 12, 14, 16), never stopping to settle.
    pub fn transient(
        &self,
        sets: &[(String, f64)],
        time: f64,
    ) -> Result<(Compiled, engine::Run), StudyError> {
        let p = self.program(sets)?;
        let request = transient_request(&p, time)?;
        let run = engine::run_with(&p, &request);
        Ok((p, run))
    }

    /// Evaluates `name = v` for each `v` (with `fixed` set too), in
    /// batches of runs stepped together ([`Study::evaluate_many`]), the
    /// batches in parallel; `tick` is called once per point done.
    pub fn sweep(
        &self,
        name: &str,
        values: &[f64],
        fixed: &[(String, f64)],
        tick: &(dyn Fn() + Sync),
    ) -> Vec<Evaluation> {
        let points: Vec<Setting> = values
            .iter()
            .map(|&v| {
                let mut sets = fixed.to_vec();
                sets.retain(|(n, _)| n != name);
                sets.push((name.to_string(), v));
                (sets, Vec::new())
            })
            .collect();
        self.evaluate_batches(&points, tick)
    }

    /// Evaluates pot `pot` set to each `v` (with the parameter values
    /// `fixed`), as `--pot POT=v` sets it, in batches as [`Study::sweep`];
    /// `tick` is called once per point done. A setting outside 0…1, or of
    /// a pot a parameter drives, is refused by the compiler point by point.
    pub fn sweep_pot(
        &self,
        pot: &str,
        values: &[f64],
        fixed: &[(String, f64)],
        tick: &(dyn Fn() + Sync),
    ) -> Vec<Evaluation> {
        let points: Vec<Setting> = values
            .iter()
            .map(|&v| (fixed.to_vec(), vec![(pot.to_string(), v)]))
            .collect();
        self.evaluate_batches(&points, tick)
    }

    /// [`Study::evaluate_many`] over batches of [`engine::lanes::BATCH`]
    /// points, the batches in parallel; `tick` once per point done.
    pub fn evaluate_batches(
        &self,
        points: &[Setting],
        tick: &(dyn Fn() + Sync),
    ) -> Vec<Evaluation> {
        let batches: Vec<Vec<Evaluation>> = points
            .par_chunks(engine::lanes::BATCH)
            .map(|chunk| {
                let evs = self.evaluate_many(chunk);
                for _ in &evs {
                    tick();
                }
                evs
            })
            .collect();
        batches.into_iter().flatten().collect()
    }
}

/// One setting of a study: parameter values, and single pots set on top.
pub type Setting = (Vec<(String, f64)>, Vec<(String, f64)>);

/// A setting compiled and checked ([`Study::evaluate_many`]).
enum Prepared {
    /// Refused or unstable: no run.
    Decided(Evaluation),
    /// To be run: the evaluation so far, the program, the request.
    Run(Evaluation, Box<Compiled>, RunRequest),
}

/// Where a sweep's least value lies in its range.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum End {
    /// At the range's first value: the least may lie below the range.
    Low,
    /// At the range's last value: the least may lie above it.
    High,
}

/// The least of a sweep's objective values and where it lies.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Least {
    /// Its point's index in the sweep.
    pub index: usize,
    /// The swept value there.
    pub value: f64,
    /// The objective there.
    pub objective: f64,
    /// The end of the range it lies on, if it does: a least there is only
    /// the least of the range, not a minimum.
    pub end: Option<End>,
}

/// The least of `objectives` (one per swept value, `None` where there is
/// no value) over the sweep of `values`, the one optimum every view of a
/// sweep shows; `None` if no point has a value.
pub fn least(values: &[f64], objectives: &[Option<f64>]) -> Option<Least> {
    let (index, objective) = objectives
        .iter()
        .enumerate()
        .filter_map(|(i, f)| Some((i, (*f)?)))
        .filter(|(_, f)| f.is_finite())
        .min_by(|a, b| a.1.total_cmp(&b.1))?;
    let end = match index {
        _ if values.len() < 2 => None,
        0 => Some(End::Low),
        i if i + 1 == values.len() => Some(End::High),
        _ => None,
    };
    Some(Least {
        index,
        value: values[index],
        objective,
        end,
    })
}

/// The plan of a run of `p` in steps of `step` macsecs: the board's own
/// ([`RunPlan::of`]), except that a drifting machine (offsets, drift or
/// leak, [`Profile::drifts`](crate::machine::profile::Profile::drifts)),
/// whose meters never settle by the settle rule, is read when the ideal
/// machine's meters settle, as the operator reads it; `ideal` compiles the
/// ideal machine's program. If the ideal machine does not settle either,
/// the board's own plan.
pub fn plan<E>(
    p: &Program,
    step: f64,
    ideal: impl FnOnce() -> Result<Compiled, E>,
) -> Result<RunPlan, E> {
    let own = RunPlan::of(p);
    if own != RunPlan::Settle || !p.profile.drifts() {
        return Ok(own);
    }
    let ideal = ideal()?;
    let mut plain = RunRequest::unrecorded(&ideal);
    plain.options.step = step;
    Ok(match engine::run_with(&ideal, &plain).stop {
        Stop::Settled { at } => RunPlan::ReadAt(at),
        _ => own,
    })
}

/// The request of a transient of `p` over `time` macsecs: the board's
/// options run for `time` without settling, the recorder on every metered
/// variable; refused (with how to fix it) if `time` is not a usable length
/// for the board's step, as [`RunOptions::check`](crate::machine::program::RunOptions::check) says.
pub fn transient_request(p: &Program, time: f64) -> Result<engine::RunRequest, OptionsError> {
    let mut request = engine::RunRequest::new(p);
    request.options.max_time = time;
    request.plan = RunPlan::FullLength;
    request.channels = p
        .meters
        .iter()
        .map(|m| p.variables[m.variable].at)
        .collect();
    request.options.check()?;
    Ok(request)
}

/// Most points a sweep range may have.
pub const MAX_SWEEP_POINTS: usize = 10_001;

/// Parses `FROM:TO:STEP` into the values `FROM, FROM+STEP, …, TO`, checked
/// up front, each refusal with its reason: finite bounds, a positive,
/// finite and normal (not subnormal) step, `TO ≥ FROM`, at most
/// [`MAX_SWEEP_POINTS`] points, a whole number of steps, and points that
/// stay apart when rounded to 12 significant digits.
pub fn parse_range(text: &str) -> Result<Vec<f64>, RangeError> {
    let range = || text.to_string();
    let parts: Vec<&str> = text.split(':').collect();
    let [from, to, step] = parts.as_slice() else {
        return Err(RangeError::Form(range()));
    };
    let num = |s: &str| match s.trim().parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        Ok(_) => Err(RangeError::NotFinite {
            part: s.to_string(),
            range: range(),
        }),
        Err(_) => Err(RangeError::NotNumber {
            part: s.to_string(),
            range: range(),
        }),
    };
    let (from, to, step) = (num(from)?, num(to)?, num(step)?);
    if step <= 0.0 {
        return Err(RangeError::StepNotPositive {
            step,
            range: range(),
        });
    }
    if !step.is_normal() {
        return Err(RangeError::StepSubnormal {
            step,
            range: range(),
        });
    }
    if to < from {
        return Err(RangeError::Backwards(range()));
    }
    let n = ((to - from) / step).round();
    if n >= MAX_SWEEP_POINTS as f64 {
        return Err(RangeError::TooMany {
            points: n + 1.0,
            range: range(),
        });
    }
    if ((from + n * step) - to).abs() > 1e-9 * step.max(to.abs()) {
        return Err(RangeError::NotWhole(range()));
    }
    // Exact decimals: each value from its index, rounded to 12 digits; a
    // point within rounding of zero is zero.
    let values: Vec<f64> = (0..=n as usize)
        .map(|i| from + i as f64 * step)
        .map(|v| {
            if v.abs() < 1e-9 * step {
                0.0
            } else {
                round12(v)
            }
        })
        .collect();
    if values.windows(2).any(|w| w[1] <= w[0]) {
        return Err(RangeError::TooFine(range()));
    }
    Ok(values)
}

/// Why a sweep range `FROM:TO:STEP` is refused; each carries the range as
/// given.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RangeError {
    /// Not three numbers separated by colons.
    #[error("`{0}` is not FROM:TO:STEP (e.g. 0:1:0.05)")]
    Form(String),
    /// A part that is a number but not finite.
    #[error("`{part}` in `{range}` is not a finite number")]
    NotFinite {
        /// The part at fault.
        part: String,
        /// The whole range.
        range: String,
    },
    /// A part that is not a number.
    #[error("`{part}` in `{range}` is not a number")]
    NotNumber {
        /// The part at fault.
        part: String,
        /// The whole range.
        range: String,
    },
    /// A step of zero or below.
    #[error("the step {step} in `{range}` must be positive")]
    StepNotPositive {
        /// The step given.
        step: f64,
        /// The whole range.
        range: String,
    },
    /// A step too small to step by.
    #[error(
        "the step {step:e} in `{range}` is subnormal (below {:e}): too small to step by",
        f64::MIN_POSITIVE
    )]
    StepSubnormal {
        /// The step given.
        step: f64,
        /// The whole range.
        range: String,
    },
    /// `TO` below `FROM`.
    #[error("`{0}` runs backwards: TO must be at least FROM")]
    Backwards(String),
    /// More than [`MAX_SWEEP_POINTS`] points.
    #[error(
        "`{range}` has {} points; at most {MAX_SWEEP_POINTS}",
        crate::machine::number::finite(*.points).map_or("more than 10³⁰⁸".into(), |c| crate::machine::number::show(c, crate::machine::number::Quantity::Figure))
    )]
    TooMany {
        /// The number of points the range has (possibly not finite).
        points: f64,
        /// The whole range.
        range: String,
    },
    /// `TO − FROM` is not a whole number of steps.
    #[error("`{0}`: TO − FROM is not a whole number of steps")]
    NotWhole(String),
    /// Points that round to the same 12 significant digits.
    #[error(
        "the step in `{0}` is too small for its bounds: points 12 significant digits apart at least are needed"
    )]
    TooFine(String),
}

/// `v` rounded to 12 significant digits (through its decimal text, so no
/// power of ten overflows for tiny or huge values).
fn round12(v: f64) -> f64 {
    format!("{v:.11e}").parse().unwrap_or(v)
}

/// The gains the optimisers vary, in order.
pub const GAINS: [&str; 4] = ["K1", "K2", "K3", "K4"];

/// Search ranges of K1–K4 for the optimisers.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ranges(pub [(f64, f64); 4]);

impl Ranges {
    /// The ranges a pot sheet's `search` gives for K1–K4, each finite with
    /// `LOW < HIGH`; a range that is not is refused at its place in the
    /// sheet (file, line:column, key).
    pub fn from_sheet(sheet: Option<&LoadedSheet>) -> Result<Self, SearchError> {
        let Some(sheet) = sheet else {
            return Err(SearchError::NoSheet);
        };
        let search = &sheet.sheet.search;
        let mut r = [(0.0, 0.0); 4];
        for (i, g) in GAINS.iter().enumerate() {
            let Some(&(low, high)) = search.get(*g) else {
                return Err(SearchError::Missing {
                    sheet: sheet.source.path.clone(),
                    gain: g,
                });
            };
            if !(low.is_finite() && high.is_finite() && low < high) {
                let why = if !(low.is_finite() && high.is_finite()) {
                    "its bounds must be finite numbers"
                } else if low > high {
                    "it runs backwards: LOW must be below HIGH"
                } else {
                    "it is empty: LOW must be below HIGH"
                };
                let (src, (l, c)) = locate_in(&[&sheet.source], "search", g, 0);
                return Err(SearchError::Range(
                    Problem::new(format!("search range ({low}, {high}): {why}"))
                        .at(src, l, c)
                        .component(*g)
                        .with_hint(format!(
                            "give {g} as (LOW, HIGH) with LOW < HIGH, e.g. (0.0, 1.0)"
                        )),
                ));
            }
            r[i] = (low, high);
        }
        Ok(Ranges(r))
    }
}

/// Why a sheet gives no search ranges for the optimisers.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SearchError {
    /// No pot sheet was given.
    #[error(
        "no pot sheet: the optimisers search the ranges of a sheet's `search`; give one with --pots SHEET"
    )]
    NoSheet,
    /// The sheet gives no range for this gain.
    #[error(
        "{}: the pot sheet gives no search range for {gain}; add `search: {{ \"{gain}\": (LOW, HIGH), … }}`",
        .sheet.display()
    )]
    Missing {
        /// The sheet's path.
        sheet: std::path::PathBuf,
        /// The gain without a range.
        gain: &'static str,
    },
    /// A range that is not finite with `LOW < HIGH`, at its place in the
    /// sheet.
    #[error(transparent)]
    Range(Problem),
}

/// `[(K1, k[0]), …, (K4, k[3])]`.
pub fn sets_of(k: &[f64; 4]) -> Vec<(String, f64)> {
    GAINS
        .iter()
        .zip(k)
        .map(|(n, v)| (n.to_string(), *v))
        .collect()
}

impl Study<'_> {
    /// The study's objective at gains `k`; `None` where the setting is not
    /// valid.
    pub fn objective(&self, k: &[f64; 4]) -> Option<f64> {
        self.evaluate(&sets_of(k)).value(&self.objective)
    }
}
