//! Hypotheses of every class fitted to the paper's numbers, scored by
//! leave-one-out cross-validation, and stacked by forward selection: up to
//! [`MAX_CHANGES`] changes, each kept only where it lowers the
//! cross-validated misfit.
//!
//! A leave-one-out refit is made over the evaluations the fits made (each
//! fit's samples): with row `i` left out, the sample with the least misfit
//! over the other rows predicts row `i`. Pooling the samples of every
//! candidate of a step re-makes the step's choice in each fold too, so a
//! class with many options (the slips) pays for them.

use rayon::prelude::*;

use crate::analysis::minimize;
use crate::machine::board::{LoadedBoard, LoadedSheet};
use crate::paper::{Condition, PaperNumber};

use super::class::{self, Change, Class};
use super::hypothesis::Element;
use super::{Case, ForensicsError, exact};

/// The most changes stacked.
pub const MAX_CHANGES: usize = 3;

/// How many elements (the best singles') a later step tries changes on.
pub const STACKED_ELEMENTS: usize = 4;

/// How closely a parameter is fitted, in its logarithm (0.01 %).
const TOLERANCE: f64 = 1e-4;

/// A fitted hypothesis: one or more changes with their parameters.
#[derive(Debug, Clone)]
pub struct Hypothesis {
    /// The changes.
    pub changes: Vec<Change>,
    /// Each change's parameter (a slip's is unused).
    pub params: Vec<f64>,
    /// The in-sample RMS misfit.
    pub misfit: f64,
    /// The leave-one-out cross-validated misfit over its own samples.
    pub cv: f64,
    /// The rows' values at the fitted parameters.
    pub values: Vec<Option<f64>>,
    /// The rows' values at every evaluation the fit made.
    pub samples: Vec<Vec<Option<f64>>>,
    /// A fitted parameter on an end of its range.
    pub at_bound: bool,
    /// Whether the exact analysis interpolated (else it compiled).
    pub interpolated: bool,
}

impl Hypothesis {
    /// How many continuous parameters it fits.
    pub fn parameters(&self) -> usize {
        self.changes.iter().map(Change::parameters).sum()
    }

    /// Its changes, named with their parameters, joined by "and".
    pub fn label(&self) -> String {
        self.changes
            .iter()
            .zip(&self.params)
            .map(|(c, x)| c.label(*x))
            .collect::<Vec<_>>()
            .join(" and ")
    }

    /// Each change with its parameter.
    pub fn settings(&self) -> Vec<(Change, f64)> {
        self.changes
            .iter()
            .cloned()
            .zip(self.params.iter().copied())
            .collect()
    }
}

/// The leave-one-out cross-validated misfit of `samples` (each the rows'
/// values at one evaluation): each row predicted by the sample that fits
/// the other rows best.
pub fn cross_validated(rows: &[PaperNumber], samples: &[&[Option<f64>]]) -> f64 {
    let m: Vec<Vec<f64>> = samples.iter().map(|v| super::misfits(rows, v)).collect();
    let sums: Vec<f64> = m.iter().map(|d| d.iter().map(|x| x * x).sum()).collect();
    let predicted = (0..rows.len()).filter_map(|i| {
        m.iter()
            .zip(&sums)
            .min_by(|a, b| (a.1 - a.0[i] * a.0[i]).total_cmp(&(b.1 - b.0[i] * b.0[i])))
            .map(|(d, _)| d[i])
    });
    super::rms(predicted)
}

/// A case with the board and sheet a set of changes patches, and the
/// elements it changes there.
struct Prepared {
    condition: Condition,
    board: LoadedBoard,
    sheet: LoadedSheet,
    elements: Vec<Element>,
    rows: Vec<PaperNumber>,
}

impl Prepared {
    /// Every change's element is in every case (at factor 1 where the
    /// change does not apply), so that changes on one element and rewire
    /// share one model whatever conditions they apply to.
    fn new(case: &Case, rows: &[PaperNumber], changes: &[&Change]) -> Self {
        let mut elements: Vec<Element> = Vec::new();
        for c in changes {
            if !elements.contains(&c.element) {
                elements.push(c.element.clone());
            }
        }
        Prepared {
            condition: case.condition,
            board: class::rewired(case.board, changes),
            sheet: class::profiled(&class::tenths(case.sheet, changes), changes),
            elements,
            rows: super::scored(rows, case.condition),
        }
    }

    /// The factor on each element at the changes' parameters `xs`.
    fn factors(&self, changes: &[&Change], xs: &[f64]) -> Vec<f64> {
        self.elements
            .iter()
            .map(|e| {
                changes
                    .iter()
                    .zip(xs)
                    .filter(|(c, _)| &c.element == e)
                    .filter_map(|(c, x)| c.factor(self.condition, *x))
                    .product()
            })
            .collect()
    }

    fn model(&self) -> Result<exact::Model<'_>, ForensicsError> {
        exact::Model::new(&self.board, &self.sheet, self.elements.clone())
    }
}

/// A set of changes of one structure, ready to evaluate at any parameters.
struct Bench {
    prepared: Vec<Prepared>,
}

impl Bench {
    fn new(cases: &[Case], rows: &[PaperNumber], changes: &[&Change]) -> Self {
        Bench {
            prepared: cases
                .iter()
                .map(|c| Prepared::new(c, rows, changes))
                .collect(),
        }
    }

    fn models(&self) -> Result<Vec<exact::Model<'_>>, ForensicsError> {
        self.prepared.iter().map(Prepared::model).collect()
    }

    /// The rows' values with `changes` at `xs`.
    fn values(&self, models: &[exact::Model], changes: &[&Change], xs: &[f64]) -> Vec<Option<f64>> {
        self.prepared
            .iter()
            .zip(models)
            .flat_map(|(p, m)| super::values(&p.rows, &m.at(&p.factors(changes, xs))))
            .collect()
    }
}

/// Whether two rows' values are the same (an inert change).
fn same(a: &[Option<f64>], b: &[Option<f64>]) -> bool {
    a.iter().zip(b).all(|(a, b)| match (a, b) {
        (Some(a), Some(b)) => (a - b).abs() <= 1e-9 * a.abs().max(b.abs()),
        (a, b) => a.is_none() && b.is_none(),
    })
}

/// The hypothesis of `changes` with its best sample, or `None` if no
/// sample moves any row from `stated`.
fn hypothesis_of(
    rows: &[PaperNumber],
    changes: Vec<Change>,
    samples: Vec<(Vec<f64>, Vec<Option<f64>>)>,
    stated: &[Option<f64>],
    at_bound: bool,
    interpolated: bool,
) -> Option<Hypothesis> {
    if samples.iter().all(|(_, v)| same(v, stated)) {
        return None;
    }
    let (params, values) = samples
        .iter()
        .min_by(|a, b| super::misfit(rows, &a.1, None).total_cmp(&super::misfit(rows, &b.1, None)))
        .cloned()?;
    let refs: Vec<&[Option<f64>]> = samples.iter().map(|s| s.1.as_slice()).collect();
    Some(Hypothesis {
        cv: cross_validated(rows, &refs),
        misfit: super::misfit(rows, &values, None),
        changes,
        params,
        values,
        samples: samples.into_iter().map(|s| s.1).collect(),
        at_bound,
        interpolated,
    })
}

/// Fits the parameters of `changes` with indices in `free` (each over its
/// range, from `start`, coordinate by coordinate, one pass per free
/// parameter); the others stay at `start`.
pub fn fit(
    cases: &[Case],
    rows: &[PaperNumber],
    changes: Vec<Change>,
    start: Vec<f64>,
    free: &[usize],
    stated: &[Option<f64>],
) -> Result<Option<Hypothesis>, ForensicsError> {
    let refs: Vec<&Change> = changes.iter().collect();
    let bench = Bench::new(cases, rows, &refs);
    let models = bench.models()?;
    let on = On {
        bench: &bench,
        models: &models,
        rows,
        stated,
    };
    Ok(on.fit(changes, start, free))
}

/// A bench with its models: where changes of one structure are fitted.
struct On<'b> {
    bench: &'b Bench,
    models: &'b [exact::Model<'b>],
    rows: &'b [PaperNumber],
    stated: &'b [Option<f64>],
}

impl On<'_> {
    /// [`fit`] on this bench (`changes` of its structure).
    fn fit(&self, changes: Vec<Change>, start: Vec<f64>, free: &[usize]) -> Option<Hypothesis> {
        let refs: Vec<&Change> = changes.iter().collect();
        let interpolated = self.models.iter().all(exact::Model::interpolated);
        let samples = std::sync::Mutex::new(Vec::<(Vec<f64>, Vec<Option<f64>>)>::new());
        let score = |xs: &[f64]| -> f64 {
            let v = self.bench.values(self.models, &refs, xs);
            let m = super::misfit(self.rows, &v, None);
            samples.lock().expect("samples").push((xs.to_vec(), v));
            m
        };
        let mut xs = start;
        score(&xs);
        let mut at_bound = false;
        for _ in 0..free.len() {
            at_bound = false;
            for &j in free {
                let (lo, hi) = (changes[j].range.0.ln(), changes[j].range.1.ln());
                let g = |u: f64| {
                    let mut x = xs.clone();
                    x[j] = u.exp();
                    Some(score(&x))
                };
                let scan = if free.len() == 1 { 9 } else { 7 };
                if let Some(m) = minimize::minimize(&g, lo, hi, scan, TOLERANCE) {
                    xs[j] = m.x.exp();
                    at_bound |= m.at_bound.is_some();
                }
            }
        }
        let samples = samples.into_inner().expect("samples");
        hypothesis_of(
            self.rows,
            changes,
            samples,
            self.stated,
            at_bound,
            interpolated,
        )
    }

    /// A slip added to the kept changes: one evaluation.
    fn slip(&self, changes: Vec<Change>, xs: Vec<f64>) -> Option<Hypothesis> {
        let refs: Vec<&Change> = changes.iter().collect();
        let interpolated = self.models.iter().all(exact::Model::interpolated);
        let v = self.bench.values(self.models, &refs, &xs);
        hypothesis_of(
            self.rows,
            changes,
            vec![(xs, v)],
            self.stated,
            false,
            interpolated,
        )
    }
}

/// The changes `group` (all on one element with one rewire) each added to
/// `kept` on one bench: a slip evaluated once, any other fitted (its own
/// parameter; the kept ones stay).
fn group_fits(
    cases: &[Case],
    rows: &[PaperNumber],
    kept: &[(Change, f64)],
    group: &[&Change],
    stated: &[Option<f64>],
) -> Result<Vec<Hypothesis>, ForensicsError> {
    let Some(first) = group.first() else {
        return Ok(Vec::new());
    };
    let mut refs: Vec<&Change> = kept.iter().map(|k| &k.0).collect();
    refs.push(first);
    let bench = Bench::new(cases, rows, &refs);
    let models = bench.models()?;
    let on = On {
        bench: &bench,
        models: &models,
        rows,
        stated,
    };
    let mut out = Vec::new();
    for c in group {
        let mut changes: Vec<Change> = kept.iter().map(|k| k.0.clone()).collect();
        let mut xs: Vec<f64> = kept.iter().map(|k| k.1).collect();
        changes.push((*c).clone());
        xs.push(1.0_f64.clamp(c.range.0, c.range.1));
        let h = if c.fixed() {
            on.slip(changes, xs)
        } else {
            let free = [changes.len() - 1];
            on.fit(changes, xs, &free)
        };
        out.extend(h);
    }
    Ok(out)
}

/// What makes changes share a bench: their element, rewire, tenth and
/// machine profile.
fn structure(c: &Change) -> String {
    format!("{:?} {:?} {} {:?}", c.element, c.rewire, c.tenth, c.profile)
}

/// Each of `candidates` added to `kept` and fitted (its own parameter
/// only; the kept ones stay), one bench per element and rewire, the
/// benches in parallel; inert ones dropped.
pub fn try_each(
    cases: &[Case],
    rows: &[PaperNumber],
    kept: &[(Change, f64)],
    candidates: &[Change],
    stated: &[Option<f64>],
) -> Result<Vec<Hypothesis>, ForensicsError> {
    let mut groups: Vec<(String, Vec<&Change>)> = Vec::new();
    for c in candidates {
        let key = structure(c);
        match groups.iter_mut().find(|g| g.0 == key) {
            Some(g) => g.1.push(c),
            None => groups.push((key, vec![c])),
        }
    }
    let fitted: Vec<Result<Vec<Hypothesis>, ForensicsError>> = groups
        .par_iter()
        .map(|(_, g)| group_fits(cases, rows, kept, g, stated))
        .collect();
    let mut out = Vec::new();
    for r in fitted {
        out.extend(r?);
    }
    Ok(sized(rows, out))
}

/// The hypotheses whose last change is an imperfection at one size, each
/// knob's replaced by two: at its typical size (nothing fitted) and at the
/// size that fits best (one parameter, scored over every size's values so
/// that the choice among them is re-made in each fold).
fn sized(rows: &[PaperNumber], hypotheses: Vec<Hypothesis>) -> Vec<Hypothesis> {
    let mut out = Vec::new();
    let mut knobs: Vec<(Element, Vec<Hypothesis>)> = Vec::new();
    for h in hypotheses {
        let last = h.changes.last().expect("a change");
        if last.class != Class::Imperfection {
            out.push(h);
            continue;
        }
        match knobs.iter_mut().find(|k| k.0 == last.element) {
            Some(k) => k.1.push(h),
            None => knobs.push((last.element.clone(), vec![h])),
        }
    }
    for (_, sizes) in knobs {
        for h in &sizes {
            let last = h.changes.last().expect("a change");
            if let Some(typical) = class::at_typical(last) {
                let mut t = h.clone();
                *t.changes.last_mut().expect("a change") = typical;
                out.push(t);
            }
        }
        let Some(best) = sizes.iter().min_by(|a, b| a.misfit.total_cmp(&b.misfit)) else {
            continue;
        };
        let mut fitted = best.clone();
        fitted.samples = sizes.iter().flat_map(|h| h.samples.clone()).collect();
        let refs: Vec<&[Option<f64>]> = fitted.samples.iter().map(Vec::as_slice).collect();
        fitted.cv = cross_validated(rows, &refs);
        fitted.at_bound = sizes.len() > 1 && {
            let x = best
                .changes
                .last()
                .and_then(|c| c.per_condition.first())
                .map(|c| c.2);
            let r = best.changes.last().map(|c| c.range);
            matches!((x, r), (Some(x), Some(r)) if x == r.0 || x == r.1)
        };
        out.push(fitted);
    }
    out
}

/// The order hypotheses are ranked in: cross-validated misfit, then fewer
/// parameters, then in-sample misfit.
pub fn rank(a: &Hypothesis, b: &Hypothesis) -> std::cmp::Ordering {
    a.cv.total_cmp(&b.cv)
        .then(a.parameters().cmp(&b.parameters()))
        .then(a.misfit.total_cmp(&b.misfit))
}

/// One step of the forward selection.
#[derive(Debug, Clone)]
pub struct Step {
    /// The best stack with one more change (jointly refitted).
    pub hypothesis: Hypothesis,
    /// The step's cross-validated misfit, the choice of the change re-made
    /// with each number left out.
    pub cv: f64,
    /// Whether it lowers the previous level's cross-validated misfit.
    pub kept: bool,
    /// How many candidate changes the step tried.
    pub tried: usize,
}

/// The forward selection of one scope.
#[derive(Debug, Clone)]
pub struct Stack {
    /// The steps tried, in order; the selection stops at the first not kept.
    pub steps: Vec<Step>,
}

impl Stack {
    /// The last kept hypothesis.
    pub fn winner(&self) -> Option<&Hypothesis> {
        self.steps
            .iter()
            .take_while(|s| s.kept)
            .last()
            .map(|s| &s.hypothesis)
    }

    /// The kept steps.
    pub fn kept(&self) -> impl Iterator<Item = &Step> {
        self.steps.iter().take_while(|s| s.kept)
    }
}

/// The pooled cross-validated misfit of `tried`'s samples.
fn pooled(rows: &[PaperNumber], tried: &[Hypothesis]) -> f64 {
    let refs: Vec<&[Option<f64>]> = tried
        .iter()
        .flat_map(|h| h.samples.iter().map(Vec::as_slice))
        .collect();
    cross_validated(rows, &refs)
}

/// The best of `tried` refitted jointly (every continuous parameter).
fn refit(
    cases: &[Case],
    rows: &[PaperNumber],
    best: &Hypothesis,
    stated: &[Option<f64>],
) -> Result<Hypothesis, ForensicsError> {
    let free: Vec<usize> = (0..best.changes.len())
        .filter(|&i| best.changes[i].parameters() > 0 && !best.changes[i].fixed())
        .collect();
    if best.changes.len() < 2 || free.is_empty() {
        return Ok(best.clone());
    }
    let joint = fit(
        cases,
        rows,
        best.changes.clone(),
        best.params.clone(),
        &free,
        stated,
    )?;
    Ok(match joint {
        Some(mut j) if j.misfit <= best.misfit => {
            j.samples.extend(best.samples.iter().cloned());
            let refs: Vec<&[Option<f64>]> = j.samples.iter().map(Vec::as_slice).collect();
            j.cv = cross_validated(rows, &refs);
            j
        }
        _ => best.clone(),
    })
}

/// The elements of the best singles (by [`rank`]), at most `n`, not in
/// `kept`.
fn top_elements(singles: &[Hypothesis], kept: &[(Change, f64)], n: usize) -> Vec<Element> {
    let mut sorted: Vec<&Hypothesis> = singles.iter().collect();
    sorted.sort_by(|a, b| rank(a, b));
    let mut out: Vec<Element> = Vec::new();
    for h in sorted {
        let e = &h.changes[0].element;
        if !out.contains(e) && kept.iter().all(|k| &k.0.element != e) {
            out.push(e.clone());
        }
        if out.len() == n {
            break;
        }
    }
    out
}

/// The changes a later step tries on top of `kept`: those on the elements
/// of the best singles (an imperfection among them as any element); once
/// an imperfection is kept, only the other imperfections among them (an
/// element's factor fitted through an imperfection would compile, or
/// follow the motion, at every evaluation of every fit).
fn later_candidates(
    changes: &[Change],
    singles: &[Hypothesis],
    kept: &[(Change, f64)],
) -> Vec<Change> {
    let elements = top_elements(singles, kept, STACKED_ELEMENTS);
    let imperfect = kept.iter().any(|k| k.0.class == Class::Imperfection);
    changes
        .iter()
        .filter(|c| kept.iter().all(|k| k.0.element != c.element))
        .filter(|c| elements.contains(&c.element))
        .filter(|c| !imperfect || c.class == Class::Imperfection)
        .cloned()
        .collect()
}

/// Forward selection over `changes` (every class), starting from the
/// singles already fitted: each step adds the change whose stack has the
/// least cross-validated misfit, kept only where the step's pooled
/// cross-validated misfit is below the previous level's.
pub fn forward(
    cases: &[Case],
    rows: &[PaperNumber],
    changes: &[Change],
    singles: &[Hypothesis],
    stated: &[Option<f64>],
) -> Result<Stack, ForensicsError> {
    let mut steps: Vec<Step> = Vec::new();
    let mut level_cv = super::misfit(rows, stated, None);
    let mut kept: Vec<(Change, f64)> = Vec::new();
    while kept.len() < MAX_CHANGES {
        let tried = if kept.is_empty() {
            singles.to_vec()
        } else {
            let candidates = later_candidates(changes, singles, &kept);
            try_each(cases, rows, &kept, &candidates, stated)?
        };
        let Some(best) = tried.iter().min_by(|a, b| rank(a, b)) else {
            break;
        };
        let joint = refit(cases, rows, best, stated)?;
        let mut pool = tried.clone();
        pool.push(joint.clone());
        let cv = pooled(rows, &pool);
        let keep = cv < level_cv;
        steps.push(Step {
            hypothesis: joint.clone(),
            cv,
            kept: keep,
            tried: tried.len(),
        });
        if !keep {
            break;
        }
        level_cv = cv;
        kept = joint.settings();
    }
    Ok(Stack { steps })
}

/// The rows a change moves from `before` to `after`: those whose misfit
/// falls by more than a unit, and those whose misfit grows by more.
pub fn moved(
    rows: &[PaperNumber],
    before: &[Option<f64>],
    after: &[Option<f64>],
) -> (Vec<usize>, Vec<usize>) {
    let b = super::misfits(rows, before);
    let a = super::misfits(rows, after);
    let toward = (0..rows.len())
        .filter(|&i| a[i].abs() < b[i].abs() - 1.0)
        .collect();
    let away = (0..rows.len())
        .filter(|&i| a[i].abs() > b[i].abs() + 1.0)
        .collect();
    (toward, away)
}

/// `sheet` and `board` with `settings` applied, for machine runs: the
/// rewired board, and the sheet with its tenths and factors (meters'
/// factors returned by name).
pub fn applied(
    board: &LoadedBoard,
    sheet: &LoadedSheet,
    condition: Condition,
    settings: &[(Change, f64)],
) -> (LoadedBoard, LoadedSheet, Vec<(Element, f64)>) {
    let refs: Vec<&Change> = settings.iter().map(|s| &s.0).collect();
    let b = class::rewired(board, &refs);
    let s = class::profiled(&class::tenths(sheet, &refs), &refs);
    let factors = settings
        .iter()
        .filter_map(|(c, x)| c.factor(condition, *x).map(|f| (c.element.clone(), f)))
        .collect();
    (b, s, factors)
}
