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

pub mod exact;
pub mod hypothesis;
pub mod machine;
pub mod section;

use rayon::prelude::*;

use crate::analysis::minimize;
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

/// How closely a factor is fitted, in log factor (0.01 %).
const FACTOR_TOLERANCE: f64 = 1e-4;

/// A pair is kept only if its misfit is below this fraction of its better
/// single's: two changes must explain clearly more than one.
pub const PAIR_GAIN: f64 = 0.9;

/// … and by at least this much (a unit of misfit: a point or a per cent), so
/// that rounding does not prefer two changes to one that already fits.
pub const PAIR_MIN_GAIN: f64 = 1.0;

/// How many single hypotheses per scope are paired.
const PAIRED: usize = 4;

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
    /// Every evaluation the fit made: factors and the rows' values (for
    /// refitting with a row left out).
    pub samples: Vec<(Vec<f64>, Vec<Option<f64>>)>,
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
            .map(|(_, v)| misfit(rows, v, Some(skip)))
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
    /// Every hypothesis tried that moves a row, best first (singles and
    /// pairs together).
    pub ranked: Vec<Fit>,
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
/// each, with one factor), against `numbers` (the paper's:
/// [`paper::NUMBERS`]).
pub fn search(cases: &[Case], numbers: &[PaperNumber]) -> Result<Scope, ForensicsError> {
    let conditions: Vec<Condition> = cases.iter().map(|c| c.condition).collect();
    let rows: Vec<PaperNumber> = conditions
        .iter()
        .flat_map(|c| scored(numbers, *c))
        .collect();
    let candidates = shared_candidates(cases)?;
    let stated = evaluate(cases, &rows, &[], &[])?;
    let stated_misfit = misfit(&rows, &stated, None);
    let singles: Vec<Result<Option<Fit>, ForensicsError>> = candidates
        .par_iter()
        .map(|(e, range)| {
            fit(
                cases,
                &rows,
                std::slice::from_ref(e),
                &[(1.0, *range)],
                &stated,
            )
        })
        .collect();
    let mut ranked = Vec::new();
    let mut inert = Vec::new();
    for ((e, _), r) in candidates.iter().zip(singles) {
        match r? {
            Some(f) => ranked.push(f),
            None => inert.push(e.clone()),
        }
    }
    ranked.sort_by(|a, b| a.misfit.total_cmp(&b.misfit));
    let pairs = fit_pairs(cases, &rows, &candidates, &ranked, &stated)?;
    ranked.extend(pairs);
    ranked.sort_by(|a, b| a.misfit.total_cmp(&b.misfit));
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
        inert,
        leave_one_out,
    })
}

/// The elements every case has, each with the factors every case admits
/// (within [`FACTOR_RANGE`]).
fn shared_candidates(cases: &[Case]) -> Result<Vec<Candidate>, ForensicsError> {
    let mut candidates: Option<Vec<Candidate>> = None;
    for case in cases {
        let els = case_elements(case)?;
        candidates = Some(match candidates {
            None => els,
            Some(prev) => prev
                .into_iter()
                .filter_map(|(e, (lo, hi))| {
                    els.iter()
                        .find(|(f, _)| *f == e)
                        .map(|(_, (l, h))| (e.clone(), (lo.max(*l), hi.min(*h))))
                })
                .collect(),
        });
    }
    Ok(candidates
        .unwrap_or_default()
        .into_iter()
        .map(|(e, (lo, hi))| (e, (lo.max(FACTOR_RANGE.0), hi.min(FACTOR_RANGE.1))))
        .filter(|(_, (lo, hi))| lo < hi)
        .collect())
}

/// Pairs of the [`PAIRED`] best singles of `ranked` (best first), fitted
/// from their single fits; those kept explain clearly more than either
/// alone ([`PAIR_GAIN`], [`PAIR_MIN_GAIN`]).
fn fit_pairs(
    cases: &[Case],
    rows: &[PaperNumber],
    candidates: &[Candidate],
    ranked: &[Fit],
    stated: &[Option<f64>],
) -> Result<Vec<Fit>, ForensicsError> {
    let top: Vec<&Fit> = ranked.iter().take(PAIRED).collect();
    let mut pairs = Vec::new();
    for i in 0..top.len() {
        for j in i + 1..top.len() {
            pairs.push((top[i], top[j]));
        }
    }
    let range_of = |e: &Element| {
        candidates
            .iter()
            .find(|c| c.0 == *e)
            .map_or(FACTOR_RANGE, |c| c.1)
    };
    let fitted: Vec<Result<Option<Fit>, ForensicsError>> = pairs
        .par_iter()
        .map(|(a, b)| {
            let els = [a.elements[0].clone(), b.elements[0].clone()];
            let starts = [
                (a.factors[0], range_of(&els[0])),
                (b.factors[0], range_of(&els[1])),
            ];
            fit(cases, rows, &els, &starts, stated)
        })
        .collect();
    let mut kept = Vec::new();
    for ((a, b), r) in pairs.iter().zip(fitted) {
        let single = a.misfit.min(b.misfit);
        if let Some(f) = r?
            && f.misfit < PAIR_GAIN * single
            && single - f.misfit > PAIR_MIN_GAIN
        {
            kept.push(f);
        }
    }
    Ok(kept)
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

/// Fits the factors of `elements` (each from its start, within its range)
/// by Brent's method over log factor, coordinate by coordinate; `None` if
/// no factor moves any row.
fn fit(
    cases: &[Case],
    rows: &[PaperNumber],
    elements: &[Element],
    starts: &[(f64, (f64, f64))],
    stated: &[Option<f64>],
) -> Result<Option<Fit>, ForensicsError> {
    let models: Vec<exact::Model> = cases
        .iter()
        .map(|c| exact::Model::new(c.board, c.sheet, elements.to_vec()))
        .collect::<Result<_, _>>()?;
    let interpolated = models.iter().all(exact::Model::interpolated);
    let case_rows: Vec<Vec<PaperNumber>> =
        cases.iter().map(|c| scored(rows, c.condition)).collect();
    let eval = |factors: &[f64]| -> Vec<Option<f64>> {
        case_rows
            .iter()
            .zip(&models)
            .flat_map(|(r, m)| values(r, &m.at(factors)))
            .collect()
    };
    let samples = std::sync::Mutex::new(Vec::<(Vec<f64>, Vec<Option<f64>>)>::new());
    let score = |factors: &[f64]| -> f64 {
        let v = eval(factors);
        let m = misfit(rows, &v, None);
        samples.lock().expect("samples").push((factors.to_vec(), v));
        m
    };
    // Coordinate by coordinate, each over its whole range from the others'
    // current factors; a pair takes two passes.
    let mut factors: Vec<f64> = starts.iter().map(|s| s.0).collect();
    let mut at_bound = false;
    for _ in 0..elements.len() {
        at_bound = false;
        for j in 0..elements.len() {
            let (lo, hi) = (starts[j].1.0.ln(), starts[j].1.1.ln());
            let g = |u: f64| {
                let mut f = factors.clone();
                f[j] = u.exp();
                Some(score(&f))
            };
            let scan = if elements.len() == 1 { 9 } else { 7 };
            if let Some(m) = minimize::minimize(&g, lo, hi, scan, FACTOR_TOLERANCE) {
                factors[j] = m.x.exp();
                at_bound |= m.at_bound.is_some();
            }
        }
    }
    let samples = samples.into_inner().expect("samples");
    // An element that moves no row anywhere in its range is inert.
    let same = |a: &Option<f64>, b: &Option<f64>| match (a, b) {
        (Some(a), Some(b)) => (a - b).abs() <= 1e-9 * a.abs().max(b.abs()),
        (a, b) => a.is_none() && b.is_none(),
    };
    if samples
        .iter()
        .all(|(_, v)| v.iter().zip(stated).all(|(a, b)| same(a, b)))
    {
        return Ok(None);
    }
    // The best factors evaluated (where the last minimisation ended).
    let Some((factors, values)) = samples
        .iter()
        .min_by(|a, b| misfit(rows, &a.1, None).total_cmp(&misfit(rows, &b.1, None)))
        .cloned()
    else {
        return Ok(None);
    };
    let misfit = misfit(rows, &values, None);
    Ok(Some(Fit {
        elements: elements.to_vec(),
        conditions: cases.iter().map(|c| c.condition).collect(),
        factors,
        misfit,
        values,
        samples,
        at_bound,
        interpolated,
    }))
}
