//! The forensic search: which change to the machine makes the emulator
//! report the paper's numbers?
//!
//! A hypothesis multiplies one machine element (a pot, a gain's scaling, a
//! parameter such as the elevator lag, a meter's reading) by a factor, in
//! one flight condition or in both at once (the 1960 patch was shared), or
//! two elements together. The factor is fitted continuously (Brent's method
//! over log factor, 0.05…20) to minimise the misfit against every number in
//! [`crate::paper::NUMBERS`] that carries a value: the RMS of each
//! number's difference, in percentage points for reductions and per cent of
//! the paper's value otherwise, each capped at
//! [`MISFIT_CAP`](crate::paper::MISFIT_CAP). Hypotheses are evaluated by the
//! exact linear analysis ([`exact`]); the report's tables of the winners
//! come from machine runs ([`machine`]).

pub mod class;
pub mod conclusion;
pub mod exact;
pub mod hypothesis;
pub mod machine;
pub mod section;
pub mod stack;

use crate::machine::board::{LoadedBoard, LoadedSheet};
use crate::machine::program::Link;
use crate::paper::{self, Condition, Evaluator, PaperNumber};
use crate::study::GAINS;

use hypothesis::{Candidate, Element};

/// Why a forensic model or search cannot be made of a case: the board
/// refuses a setting, it cannot be analysed, or it lacks a gain.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ForensicsError {
    /// The board does not compile with the sheet and the setting.
    #[error(transparent)]
    Compile(#[from] crate::machine::diagnostics::Problems),
    /// The study of the case cannot be set up.
    #[error(transparent)]
    Study(#[from] crate::study::StudyError),
    /// The sheet has no objective.
    #[error(transparent)]
    Objective(#[from] crate::study::ObjectiveError),
    /// The exact analysis refuses the board.
    #[error(transparent)]
    Linear(#[from] crate::analysis::linear::LinearError),
    /// The board has no parameter for this gain.
    #[error("the board has no parameter {0}")]
    NoParameter(&'static str),
}

/// The factors a hypothesis may take: 0.05…20.
pub const FACTOR_RANGE: (f64, f64) = (0.05, 20.0);

/// A flight condition's board and sheet.
#[derive(Clone, Copy)]
pub struct Case<'a> {
    /// Which condition.
    pub condition: Condition,
    /// The board.
    pub board: &'a LoadedBoard,
    /// Its sheet as stated.
    pub sheet: &'a LoadedSheet,
}

/// The scored numbers of `condition` among `numbers`, in their order.
pub fn scored(numbers: &[PaperNumber], condition: Condition) -> Vec<PaperNumber> {
    numbers
        .iter()
        .filter(|n| n.condition == condition && n.scored())
        .copied()
        .collect()
}

/// The values of `rows` computed by `ev`.
pub fn values(rows: &[PaperNumber], ev: &dyn Evaluator) -> Vec<Option<f64>> {
    rows.iter()
        .map(|n| paper::answer(&n.query, ev, n.condition.quantity()).value)
        .collect()
}

/// Each row's signed misfit.
pub fn misfits(rows: &[PaperNumber], values: &[Option<f64>]) -> Vec<f64> {
    rows.iter()
        .zip(values)
        .map(|(n, v)| n.query.misfit().of(*v, n.value.unwrap_or(f64::NAN)))
        .collect()
}

/// The root mean square of `misfits` (0 for none).
pub fn rms(misfits: impl IntoIterator<Item = f64>) -> f64 {
    let (sum, n) = misfits
        .into_iter()
        .fold((0.0, 0usize), |(s, n), d| (s + d * d, n + 1));
    (sum / n.max(1) as f64).sqrt()
}

/// The RMS misfit of `values` against `rows`, leaving out row `skip`.
pub fn misfit(rows: &[PaperNumber], values: &[Option<f64>], skip: Option<usize>) -> f64 {
    rms(misfits(rows, values)
        .into_iter()
        .enumerate()
        .filter(|(i, _)| Some(*i) != skip)
        .map(|(_, d)| d))
}

/// A fitted hypothesis.
#[derive(Debug, Clone)]
pub struct Fit {
    /// The elements changed.
    pub elements: Vec<Element>,
    /// The conditions it changes (one, or both).
    pub conditions: Vec<Condition>,
    /// The fitted factor of each element.
    pub factors: Vec<f64>,
    /// The misfit at the fitted factors.
    pub misfit: f64,
    /// The values of the scope's rows at the fitted factors.
    pub values: Vec<Option<f64>>,
    /// The rows' values at every evaluation the fit made (for refitting
    /// with a row left out).
    pub samples: Vec<Vec<Option<f64>>>,
    /// A fitted factor on an end of its range.
    pub at_bound: bool,
    /// Whether the exact analysis interpolated (else it compiled each
    /// setting).
    pub interpolated: bool,
}

impl Fit {
    /// "pot P_QQ × 1.6" or "pot P_QQ × 1.6 and T × 2".
    pub fn label(&self) -> String {
        self.elements
            .iter()
            .zip(&self.factors)
            .map(|(e, f)| {
                format!(
                    "{} × {}",
                    e.label(),
                    crate::present::show(*f, crate::present::Quantity::Figure)
                )
            })
            .collect::<Vec<_>>()
            .join(" and ")
    }

    /// The fit's misfit with row `skip` left out, refitted over the factors
    /// the search evaluated.
    pub fn without(&self, rows: &[PaperNumber], skip: usize) -> f64 {
        self.samples
            .iter()
            .map(|v| misfit(rows, v, Some(skip)))
            .fold(f64::INFINITY, f64::min)
    }
}

/// The search's results for one scope: a condition, or both at once.
#[derive(Debug, Clone)]
pub struct Scope {
    /// The conditions whose rows are scored.
    pub conditions: Vec<Condition>,
    /// The rows scored.
    pub rows: Vec<PaperNumber>,
    /// Their values as stated (no change).
    pub stated: Vec<Option<f64>>,
    /// The misfit as stated.
    pub stated_misfit: f64,
    /// Every factor on one element that moves a row, best first.
    pub ranked: Vec<Fit>,
    /// Every single change of every class that moves a row, best first by
    /// [`stack::rank`].
    pub singles: Vec<stack::Hypothesis>,
    /// The forward selection across classes.
    pub stack: stack::Stack,
    /// Elements tried that move no row of the scope.
    pub inert: Vec<Element>,
    /// For each row left out, the label of the winner then.
    pub leave_one_out: Vec<String>,
}

impl Scope {
    /// The winner.
    pub fn best(&self) -> Option<&Fit> {
        self.ranked.first()
    }

    /// How many leave-one-out refits keep the winner.
    pub fn robust(&self) -> usize {
        let Some(best) = self.best() else { return 0 };
        let label = element_label(best);
        self.leave_one_out.iter().filter(|w| **w == label).count()
    }

    /// The best hypothesis that changes different elements than the winner.
    pub fn runner_up(&self) -> Option<&Fit> {
        let best = self.best()?;
        self.ranked
            .iter()
            .skip(1)
            .find(|f| f.elements.iter().all(|e| !best.elements.contains(e)))
    }
}

/// The elements of a fit, without factors.
pub fn element_label(f: &Fit) -> String {
    f.elements
        .iter()
        .map(Element::label)
        .collect::<Vec<_>>()
        .join(" and ")
}

/// The search over one condition's case, or both (the same elements in
/// each), against `numbers` (the paper's: [`paper::NUMBERS`]): every
/// single change of every class ([`class`]), the factors among them ranked
/// as [`Fit`]s, and the forward selection across classes ([`stack`]).
pub fn search(cases: &[Case], numbers: &[PaperNumber]) -> Result<Scope, ForensicsError> {
    let conditions: Vec<Condition> = cases.iter().map(|c| c.condition).collect();
    let rows: Vec<PaperNumber> = conditions
        .iter()
        .flat_map(|c| scored(numbers, *c))
        .collect();
    let per_case: Vec<Vec<Candidate>> =
        cases.iter().map(case_elements).collect::<Result<_, _>>()?;
    let changes = class::changes(cases, &per_case);
    let stated = evaluate(cases, &rows, &[], &[])?;
    let stated_misfit = misfit(&rows, &stated, None);
    let mut singles = stack::try_each(cases, &rows, &[], &changes, &stated)?;
    singles.sort_by(stack::rank);
    let mut ranked: Vec<Fit> = singles
        .iter()
        .filter(|h| h.changes[0].class == class::Class::Factor)
        .map(|h| fit_of(h, &conditions))
        .collect();
    ranked.sort_by(|a, b| a.misfit.total_cmp(&b.misfit));
    let inert = changes
        .iter()
        .filter(|c| c.class == class::Class::Factor)
        .filter(|c| ranked.iter().all(|f| f.elements[0] != c.element))
        .map(|c| c.element.clone())
        .collect();
    let stack = stack::forward(cases, &rows, &changes, &singles, &stated)?;
    let leave_one_out = (0..rows.len())
        .map(|skip| {
            ranked
                .iter()
                .min_by(|a, b| a.without(&rows, skip).total_cmp(&b.without(&rows, skip)))
                .map_or(String::new(), element_label)
        })
        .collect();
    Ok(Scope {
        conditions,
        rows,
        stated,
        stated_misfit,
        ranked,
        singles,
        stack,
        inert,
        leave_one_out,
    })
}

/// A single factor hypothesis as a [`Fit`].
fn fit_of(h: &stack::Hypothesis, conditions: &[Condition]) -> Fit {
    Fit {
        elements: h.changes.iter().map(|c| c.element.clone()).collect(),
        conditions: conditions.to_vec(),
        factors: h.params.clone(),
        misfit: h.misfit,
        values: h.values.clone(),
        samples: h.samples.clone(),
        at_bound: h.at_bound,
        interpolated: h.interpolated,
    }
}

/// The elements a hypothesis may change in `case`, with the factors each
/// admits (a pot stays at or below 1).
fn case_elements(case: &Case) -> Result<Vec<Candidate>, ForensicsError> {
    let base = crate::study::Study::new(case.board, Some(case.sheet), None)?.program(&[])?;
    let mut meter_pots = Vec::new();
    for m in &base.meters {
        for link in m.before_squarer.iter().chain(&m.after_squarer) {
            if let Link::Pot { name, .. } = link {
                meter_pots.push(name.clone());
            }
        }
    }
    let meters: Vec<String> = base.meters.iter().map(|m| m.name.clone()).collect();
    Ok(hypothesis::elements(
        case.board,
        case.sheet,
        &GAINS,
        &meter_pots,
        &meters,
    ))
}

/// The rows' values in every case with `elements` at `factors`, in the
/// order of the cases' rows.
fn evaluate(
    cases: &[Case],
    rows: &[PaperNumber],
    elements: &[Element],
    factors: &[f64],
) -> Result<Vec<Option<f64>>, ForensicsError> {
    let mut out = Vec::new();
    for case in cases {
        let model = exact::Model::new(case.board, case.sheet, elements.to_vec())?;
        out.extend(values(&scored(rows, case.condition), &model.at(factors)));
    }
    Ok(out)
}
