//! The one optimiser of K1–K4, used by `anacomp optimize` and the report:
//! the paper's seven-step procedure (McClean Sec. 3.3) from each gain in
//! turn, then Nelder–Mead from the procedure's best, minimising a named
//! [`Objective`] among valid settings; its typed result ([`Optimization`]),
//! with every optimum that sits on a search bound flagged. The texts both
//! print are made by the presentation layer (present/optimize.rs).
//!
//! Cost: every evaluation is a board run. One gain's search is a grid of
//! [`GRID_INTERVALS`]` + 1` points run in parallel, then Brent's method
//! (golden section with parabolic steps) from the best grid point and its
//! neighbours, to [`GAIN_TOLERANCE`] of the range's width. Independent
//! searches run together (the four starts, and each step's trials over the
//! remaining gains), Nelder–Mead evaluates its reflection and expansion
//! together when more than one thread is available, and one optimisation
//! answers a setting it has run before from a cache.

use std::collections::{HashMap, HashSet};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex, OnceLock, PoisonError};

use rayon::prelude::*;

use crate::analysis::minimize;
use crate::study::{Objective, Ranges, Setting, Study, sets_of};

/// Intervals of the coarse grid each gain's search starts from.
pub const GRID_INTERVALS: usize = 8;

/// Where a gain's search stops: its bracket is a few times this fraction
/// of the search range's width (the optimum located to better than four
/// significant figures of the range).
pub const GAIN_TOLERANCE: f64 = 1e-5;

/// A gain within this fraction of its search range's width from a bound
/// is at that bound (well inside one search's resolution).
pub const BOUND_TOLERANCE: f64 = 1e-4;

/// Most objective evaluations Nelder–Mead spends after the procedure.
pub const NELDER_MEAD_EVALS: usize = 400;

pub use crate::analysis::minimize::Bound;

impl Ranges {
    /// The bound of gain `g`'s range that `x` sits on (within
    /// [`BOUND_TOLERANCE`] of the width), if any.
    pub fn bound(&self, g: usize, x: f64) -> Option<Bound> {
        let (low, high) = self.0[g];
        let tol = BOUND_TOLERANCE * (high - low);
        if x <= low + tol {
            Some(Bound::Lower)
        } else if x >= high - tol {
            Some(Bound::Upper)
        } else {
            None
        }
    }
}

/// Gains with the objective there, and which of them sit on a bound.
#[derive(Debug, Clone, PartialEq)]
pub struct Optimum {
    /// K1–K4.
    pub k: [f64; 4],
    /// The objective at `k`.
    pub value: f64,
    /// Per gain, the bound of its search range it sits on.
    pub bounds: [Option<Bound>; 4],
}

impl Optimum {
    /// `k` with the objective `value`, its bounds flagged against `ranges`.
    pub fn new(k: [f64; 4], value: f64, ranges: &Ranges) -> Self {
        Optimum {
            k,
            value,
            bounds: std::array::from_fn(|g| ranges.bound(g, k[g])),
        }
    }

    /// Whether any gain sits on a bound.
    pub fn on_a_bound(&self) -> bool {
        self.bounds.iter().any(Option::is_some)
    }
}

/// One step of the paper's procedure.
#[derive(Debug, Clone, PartialEq)]
pub enum Step {
    /// Step 1: the starting gain alone, the others zero: its best value and
    /// the objective there (`None`: no setting of it is valid).
    Alone {
        /// The gain (index into [`GAINS`]).
        gain: usize,
        /// Its best value and the objective there.
        found: Option<(f64, f64)>,
    },
    /// Steps 2, 4, 6: each remaining gain searched with the gains set so far
    /// held; the one that gives the least objective is set.
    Add {
        /// 2, 4 or 6.
        number: usize,
        /// The gains set so far and their values.
        fixed: Vec<(usize, f64)>,
        /// Each remaining gain's best value and the objective there.
        trials: Vec<(usize, Option<(f64, f64)>)>,
        /// The gain set (`None`: no trial was valid, and the procedure stops).
        chosen: Option<usize>,
    },
    /// Steps 3, 5, 7: the gains set so far readjusted one after another
    /// (after step 2 only the first), and the objective then.
    Readjust {
        /// 3, 5 or 7.
        number: usize,
        /// The gains set, in the order they were set, and their values.
        gains: Vec<(usize, f64)>,
        /// The objective at those gains.
        value: f64,
    },
}

/// The procedure from one starting gain.
#[derive(Debug, Clone, PartialEq)]
pub struct Procedure {
    /// The gain it starts from (index into [`GAINS`]).
    pub start: usize,
    /// Its steps as taken.
    pub steps: Vec<Step>,
    /// Where it ends (`None`: no setting of the starting gain was valid).
    pub result: Option<Optimum>,
}

/// Nelder–Mead's end.
#[derive(Debug, Clone, PartialEq)]
pub struct NelderMead {
    /// The best vertex.
    pub optimum: Optimum,
    /// Objective evaluations it used (the procedure's best counted).
    pub evals: usize,
}

/// Everything one optimisation found.
#[derive(Debug, Clone, PartialEq)]
pub struct Optimization {
    /// What was minimised.
    pub objective: Objective,
    /// The search ranges of K1–K4.
    pub ranges: Ranges,
    /// The objective at K = 0 (`None`: not valid there).
    pub at_zero: Option<f64>,
    /// The procedure from each gain in turn, K1 first.
    pub procedures: Vec<Procedure>,
    /// The best of the procedures' results (the first, of equal ones).
    pub procedure_best: Option<Optimum>,
    /// Nelder–Mead from the procedure's best.
    pub nelder_mead: Option<NelderMead>,
    /// Settings evaluated, each a board run unless the compiler refused it
    /// or its eigenvalues said it cannot settle.
    pub evaluated: usize,
    /// Settings asked for again and answered from the cache.
    pub repeats: usize,
}

impl Optimization {
    /// How far `value` is below the objective at K = 0, in per cent.
    pub fn reduction(&self, value: f64) -> Option<f64> {
        let r = 100.0 * (1.0 - value / self.at_zero?);
        r.is_finite().then_some(r)
    }
}

/// One setting's objective, set once by the first trial that asks for it.
type Answer = OnceLock<Option<f64>>;

/// The objective of one study at gains K1–K4, each setting run once per
/// optimisation: a repeated setting is answered from the cache. A setting
/// asked for by two trials at once is run once (the second waits for the
/// first), so the count of repeats does not depend on thread timing.
struct Evaluator<'s, 'a> {
    study: &'s Study<'a>,
    cache: Mutex<HashMap<[u64; 4], Arc<Answer>>>,
    /// Settings run ahead ([`Evaluator::prefetch`]) and not yet asked for:
    /// their first ask is no repeat.
    fresh: Mutex<HashSet<[u64; 4]>>,
    repeats: AtomicUsize,
}

/// A setting's key: -0 and 0 are the same setting.
fn key(k: &[f64; 4]) -> [u64; 4] {
    k.map(|v| (v + 0.0).to_bits())
}

impl<'s, 'a> Evaluator<'s, 'a> {
    fn new(study: &'s Study<'a>) -> Self {
        Evaluator {
            study,
            cache: Mutex::new(HashMap::new()),
            fresh: Mutex::new(HashSet::new()),
            repeats: AtomicUsize::new(0),
        }
    }

    /// The objective at `k`; `None` where the setting is not valid.
    fn value(&self, k: &[f64; 4]) -> Option<f64> {
        let key = key(k);
        // The entry is made under the lock, so of two asking at once
        // exactly one is first; the run is outside it.
        let entry = {
            let mut cache = self.cache.lock().unwrap_or_else(PoisonError::into_inner);
            match cache.get(&key) {
                Some(e) => {
                    let mut fresh = self.fresh.lock().unwrap_or_else(PoisonError::into_inner);
                    if !fresh.remove(&key) {
                        self.repeats.fetch_add(1, Ordering::Relaxed);
                    }
                    Arc::clone(e)
                }
                None => Arc::clone(cache.entry(key).or_default()),
            }
        };
        *entry.get_or_init(|| self.study.objective(k))
    }

    /// Runs the settings `ks` not yet asked for together, in lanes
    /// ([`Study::evaluate_many`]), before the trials ask for them (each the
    /// same evaluation as alone); a later ask of one is its first, not a
    /// repeat.
    fn prefetch(&self, ks: &[[f64; 4]]) {
        let new: Vec<([f64; 4], Arc<Answer>)> = {
            let mut cache = self.cache.lock().unwrap_or_else(PoisonError::into_inner);
            let mut fresh = self.fresh.lock().unwrap_or_else(PoisonError::into_inner);
            ks.iter()
                .filter_map(|k| {
                    let key = key(k);
                    if cache.contains_key(&key) {
                        return None;
                    }
                    fresh.insert(key);
                    Some((*k, Arc::clone(cache.entry(key).or_default())))
                })
                .collect()
        };
        if new.is_empty() {
            return;
        }
        let points: Vec<Setting> = new.iter().map(|(k, _)| (sets_of(k), Vec::new())).collect();
        let evs = self.study.evaluate_many(&points);
        for ((_, answer), ev) in new.iter().zip(evs) {
            // A trial that asked meanwhile found the same value.
            let _ = answer.set(ev.value(&self.study.objective));
        }
    }

    /// The objective at `k` with gain `g` at `x`, +∞ where not valid.
    fn along(&self, k: &[f64; 4], g: usize, x: f64) -> f64 {
        let mut kk = *k;
        kk[g] = x;
        self.value(&kk).unwrap_or(f64::INFINITY)
    }

    fn evaluated(&self) -> usize {
        self.cache
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .len()
    }

    /// Gain `g`'s best value in `range` with the other gains as in `k`, and
    /// the objective there: the grid in parallel, then Brent's method from
    /// the best valid grid point, bracketed by its neighbours.
    fn line_search(&self, k: &[f64; 4], g: usize, range: (f64, f64)) -> Option<(f64, f64)> {
        let tol = GAIN_TOLERANCE * (range.1 - range.0);
        let grid: Vec<[f64; 4]> = minimize::scan_points(range.0, range.1, GRID_INTERVALS + 1)
            .into_iter()
            .map(|x| {
                let mut kk = *k;
                kk[g] = x;
                kk
            })
            .collect();
        self.prefetch(&grid);
        let f = |x: f64| Some(self.along(k, g, x));
        minimize::minimize(&f, range.0, range.1, GRID_INTERVALS + 1, tol).map(|m| (m.x, m.value))
    }
}

/// The paper's seven-step procedure from gain `start`.
fn procedure(ev: &Evaluator, start: usize, ranges: &Ranges) -> Procedure {
    let mut k = [0.0; 4];
    let found = ev.line_search(&k, start, ranges.0[start]);
    let mut steps = vec![Step::Alone { gain: start, found }];
    let Some((x, mut best)) = found else {
        return Procedure {
            start,
            steps,
            result: None,
        };
    };
    k[start] = x;
    let mut set = vec![start];
    for (add, readjust) in [(2, 3), (4, 5), (6, 7)] {
        let fixed: Vec<(usize, f64)> = set.iter().map(|&g| (g, k[g])).collect();
        let remaining: Vec<usize> = (0..4).filter(|g| !set.contains(g)).collect();
        let trials: Vec<(usize, Option<(f64, f64)>)> = remaining
            .par_iter()
            .map(|&g| (g, ev.line_search(&k, g, ranges.0[g])))
            .collect();
        let chosen = trials
            .iter()
            .filter_map(|&(g, t)| t.map(|(x, f)| (g, x, f)))
            .min_by(|a, b| a.2.total_cmp(&b.2));
        steps.push(Step::Add {
            number: add,
            fixed,
            trials,
            chosen: chosen.map(|c| c.0),
        });
        let Some((g, x, f)) = chosen else { break };
        if f < best {
            k[g] = x;
            best = f;
        }
        set.push(g);
        // Readjust: the first gain after step 2, every set gain after 4 and 6.
        let again: Vec<usize> = if add == 2 { vec![set[0]] } else { set.clone() };
        for h in again {
            if let Some((x, f)) = ev.line_search(&k, h, ranges.0[h])
                && f < best
            {
                k[h] = x;
                best = f;
            }
        }
        steps.push(Step::Readjust {
            number: readjust,
            gains: set.iter().map(|&g| (g, k[g])).collect(),
            value: best,
        });
    }
    Procedure {
        start,
        steps,
        result: Some(Optimum::new(k, best, ranges)),
    }
}

/// Nelder–Mead over K1–K4 within `ranges` from `start` (coordinates scaled
/// by the range widths, clamped to the ranges); invalid settings count as
/// +∞, so the optimum is among valid settings. With more than one thread
/// the expansion is evaluated beside the reflection; the path taken is the
/// same either way.
fn nelder_mead(ev: &Evaluator, start: [f64; 4], ranges: &Ranges, max_evals: usize) -> NelderMead {
    let width: [f64; 4] = std::array::from_fn(|i| ranges.0[i].1 - ranges.0[i].0);
    let to_k = |u: &[f64; 4]| -> [f64; 4] {
        std::array::from_fn(|i| {
            (ranges.0[i].0 + u[i] * width[i]).clamp(ranges.0[i].0, ranges.0[i].1)
        })
    };
    let f = |u: &[f64; 4]| ev.value(&to_k(u)).unwrap_or(f64::INFINITY);
    let speculate = rayon::current_num_threads() > 1;
    let u0: [f64; 4] = std::array::from_fn(|i| (start[i] - ranges.0[i].0) / width[i]);
    let mut simplex: Vec<[f64; 4]> = vec![u0];
    for i in 0..4 {
        let mut u = u0;
        u[i] += if u[i] > 0.9 { -0.05 } else { 0.05 };
        simplex.push(u);
    }
    let ks = |us: &[[f64; 4]]| -> Vec<[f64; 4]> { us.iter().map(to_k).collect() };
    ev.prefetch(&ks(&simplex));
    let mut values: Vec<f64> = simplex.par_iter().map(f).collect();
    let mut evals = 5;
    while evals < max_evals {
        let mut idx: Vec<usize> = (0..5).collect();
        idx.sort_by(|&a, &b| values[a].total_cmp(&values[b]));
        simplex = idx.iter().map(|&i| simplex[i]).collect();
        values = idx.iter().map(|&i| values[i]).collect();
        if (values[4] - values[0]).abs() <= 1e-9 * values[0].abs() {
            break;
        }
        let centroid: [f64; 4] =
            std::array::from_fn(|j| simplex[..4].iter().map(|u| u[j]).sum::<f64>() / 4.0);
        let along = |t: f64| -> [f64; 4] {
            std::array::from_fn(|j| centroid[j] + t * (simplex[4][j] - centroid[j]))
        };
        let (xr, xe) = (along(-1.0), along(-2.0));
        let (fr, fe_ahead) = if speculate {
            ev.prefetch(&ks(&[xr, xe]));
            let (fr, fe) = rayon::join(|| f(&xr), || f(&xe));
            (fr, Some(fe))
        } else {
            (f(&xr), None)
        };
        evals += 1;
        if fr < values[0] {
            let fe = fe_ahead.unwrap_or_else(|| f(&xe));
            evals += 1;
            (simplex[4], values[4]) = if fe < fr { (xe, fe) } else { (xr, fr) };
        } else if fr < values[3] {
            (simplex[4], values[4]) = (xr, fr);
        } else {
            let xc = along(if fr < values[4] { -0.5 } else { 0.5 });
            let fc = f(&xc);
            evals += 1;
            if fc < values[4].min(fr) {
                (simplex[4], values[4]) = (xc, fc);
            } else {
                for i in 1..5 {
                    simplex[i] = std::array::from_fn(|j| {
                        simplex[0][j] + 0.5 * (simplex[i][j] - simplex[0][j])
                    });
                }
                ev.prefetch(&ks(&simplex[1..]));
                let shrunk: Vec<f64> = simplex[1..].par_iter().map(f).collect();
                values[1..].copy_from_slice(&shrunk);
                evals += 4;
            }
        }
    }
    let best = (0..5)
        .min_by(|&a, &b| values[a].total_cmp(&values[b]))
        .expect("a simplex has five vertices");
    NelderMead {
        optimum: Optimum::new(to_k(&simplex[best]), values[best], ranges),
        evals,
    }
}

impl Study<'_> {
    /// Minimises the objective over gain `g` in `range` with the other
    /// gains as in `k`: a grid of [`GRID_INTERVALS`]` + 1` points in
    /// parallel, then Brent's method around the best valid point. Returns
    /// the best gain and the objective there; `None` if no grid point is
    /// valid.
    pub fn minimize_gain(&self, k: &[f64; 4], g: usize, range: (f64, f64)) -> Option<(f64, f64)> {
        Evaluator::new(self).line_search(k, g, range)
    }

    /// The optimiser: the objective at K = 0, the paper's seven-step
    /// procedure (Sec. 3.3) from each gain in turn (in parallel), then
    /// Nelder–Mead from the procedure's best, all within `ranges` and
    /// among valid settings.
    pub fn optimize(&self, ranges: &Ranges) -> Optimization {
        let ev = Evaluator::new(self);
        let at_zero = ev.value(&[0.0; 4]);
        let procedures: Vec<Procedure> = (0..4)
            .into_par_iter()
            .map(|s| procedure(&ev, s, ranges))
            .collect();
        let procedure_best = procedures
            .iter()
            .filter_map(|p| p.result.clone())
            .min_by(|a, b| a.value.total_cmp(&b.value));
        let nelder_mead = procedure_best
            .as_ref()
            .map(|b| nelder_mead(&ev, b.k, ranges, NELDER_MEAD_EVALS));
        Optimization {
            objective: self.objective.clone(),
            ranges: *ranges,
            at_zero,
            procedures,
            procedure_best,
            nelder_mead,
            evaluated: ev.evaluated(),
            repeats: ev.repeats.load(Ordering::Relaxed),
        }
    }
}
