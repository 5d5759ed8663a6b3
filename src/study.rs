//! Studies built on "set the parameters, run, read the meters": single
//! evaluations with their status, parallel sweeps of one parameter, the
//! paper's seven-step optimisation (McClean Sec. 3.3) and a Nelder–Mead
//! optimiser over K1–K4 among stable settings.

use rayon::prelude::*;

use crate::board::{LoadedBoard, LoadedSheet};
use crate::bookkeeping;
use crate::compiler::{self, Settings};
use crate::diagnostics::{Problem, locate_in};
use crate::engine::{self, Stop};
use crate::linear::{ModeInfo, Stability};
use crate::program::Program;

/// Why an evaluation has no numbers, or that it has.
#[derive(Debug, Clone, PartialEq)]
pub enum Status {
    /// Settled, nothing overloaded.
    Valid,
    /// The eigenvalues say it cannot settle (checked before running).
    Unstable(ModeInfo),
    /// The run diverged.
    Diverged,
    /// An amplifier overloaded (its name).
    Overloaded(String),
    /// The meters did not settle within the longest run.
    NotSettled,
    /// The settings cannot be patched (the compiler's message).
    Refused(String),
}

impl Status {
    /// Short word for tables.
    pub fn word(&self) -> String {
        match self {
            Status::Valid => "ok".into(),
            Status::Unstable(_) => "unstable".into(),
            Status::Diverged => "diverged".into(),
            Status::Overloaded(c) => format!("overload {c}"),
            Status::NotSettled => "not settled".into(),
            Status::Refused(_) => "refused".into(),
        }
    }
}

pub use crate::bookkeeping::CriterionValue;

/// The outcome of one setting of the parameters.
#[derive(Debug, Clone, PartialEq)]
pub struct Evaluation {
    /// The parameter values set (on top of the sheet).
    pub sets: Vec<(String, f64)>,
    /// Whether the numbers below mean anything.
    pub status: Status,
    /// Physical mean square of each meter's variable (`∫ y² dt`).
    pub mean_squares: Vec<f64>,
    /// The paper's machine reading `∫ e² dτ` of each meter (V²·macsec).
    pub machine: Vec<f64>,
    /// The sheet's criteria.
    pub criteria: Vec<CriterionValue>,
}

/// What an optimiser minimises.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Objective {
    /// The sheet's first criterion, from machine readings (the paper's R).
    #[default]
    Criterion0,
    /// One meter's machine reading `∫ e² dτ` (index into the meters).
    Meter(usize),
}

impl Evaluation {
    /// The objective's value, or `None` if the evaluation is not valid or
    /// the value is not a finite number (a criterion weighing a meter that
    /// has no reading).
    pub fn value(&self, objective: Objective) -> Option<f64> {
        if self.status != Status::Valid {
            return None;
        }
        match objective {
            Objective::Criterion0 => self.criteria.first().map(|c| c.machine),
            Objective::Meter(i) => self.machine.get(i).copied(),
        }
        .filter(|v| v.is_finite())
    }
}

/// A board with its sheet, ready to evaluate.
#[derive(Clone, Copy)]
pub struct Study<'a> {
    /// The board.
    pub board: &'a LoadedBoard,
    /// Its pot sheet.
    pub sheet: Option<&'a LoadedSheet>,
    /// What the optimisers minimise.
    pub objective: Objective,
}

impl<'a> Study<'a> {
    /// Compiles with parameter values `sets` (on top of the sheet).
    pub fn program(&self, sets: &[(String, f64)]) -> Result<Program, String> {
        let settings = Settings {
            sheet: self.sheet,
            overrides: Vec::new(),
            sets: sets.to_vec(),
            profile: None,
        };
        compiler::compile(self.board, &settings).map_err(|e| e.to_string())
    }

    /// Evaluates one setting: refuse, or check stability, or run and read.
    pub fn evaluate(&self, sets: &[(String, f64)]) -> Evaluation {
        let mut ev = Evaluation {
            sets: sets.to_vec(),
            status: Status::Valid,
            mean_squares: Vec::new(),
            machine: Vec::new(),
            criteria: Vec::new(),
        };
        let p = match self.program(sets) {
            Ok(p) => p,
            Err(e) => {
                ev.status = Status::Refused(e);
                return ev;
            }
        };
        // Only the exact test refuses a setting before running: a
        // linearisation about τ = 0 says nothing certain about a nonlinear
        // board's fate.
        let st = Stability::of(&p);
        if let Some(mode) = st.unstable_mode().filter(|_| !st.linearised) {
            ev.status = Status::Unstable(mode);
            return ev;
        }
        // A study reads meters, not traces.
        let run = engine::run_with(&p, &engine::RunRequest::unrecorded(&p));
        ev.status = match run.stop {
            Stop::Diverged { .. } => Status::Diverged,
            Stop::TimeLimit { .. } => Status::NotSettled,
            Stop::Settled { .. } => match run.overloads.first() {
                Some(o) => Status::Overloaded(p.components[o.component].name.clone()),
                None => Status::Valid,
            },
        };
        let readings = bookkeeping::readings(&p, &run.meters);
        ev.mean_squares = readings
            .iter()
            .map(|r| r.integral_square.unwrap_or(f64::NAN))
            .collect();
        ev.machine = bookkeeping::machine_readings(&p, &ev.mean_squares);
        ev.criteria = bookkeeping::criteria(&p, &ev.machine, &ev.mean_squares);
        ev
    }

    /// Runs one setting for `time` macsecs with the recorder on every metered
    /// variable (the transients of Figs. 12, 14, 16), never stopping to settle.
    pub fn transient(
        &self,
        sets: &[(String, f64)],
        time: f64,
    ) -> Result<(Program, engine::Run), String> {
        let p = self.program(sets)?;
        let request = transient_request(&p, time)?;
        let run = engine::run_with(&p, &request);
        Ok((p, run))
    }

    /// Evaluates `name = v` for each `v` (with `fixed` set too), in parallel;
    /// `tick` is called once per point done.
    pub fn sweep(
        &self,
        name: &str,
        values: &[f64],
        fixed: &[(String, f64)],
        tick: &(dyn Fn() + Sync),
    ) -> Vec<Evaluation> {
        values
            .par_iter()
            .map(|&v| {
                let mut sets = fixed.to_vec();
                sets.retain(|(n, _)| n != name);
                sets.push((name.to_string(), v));
                let ev = self.evaluate(&sets);
                tick();
                ev
            })
            .collect()
    }
}

/// The request of a transient of `p` over `time` macsecs: the board's
/// options run for `time` without settling, the recorder on every metered
/// variable; refused (with how to fix it) if `time` is not a usable length
/// for the board's step, as [`RunOptions::check`](crate::program::RunOptions::check) says.
pub fn transient_request(p: &Program, time: f64) -> Result<engine::RunRequest, String> {
    let mut request = engine::RunRequest::new(p);
    request.options.max_time = time;
    request.options.settle_window = (2.0 * time).min(f64::MAX);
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
pub fn parse_range(text: &str) -> Result<Vec<f64>, String> {
    let parts: Vec<&str> = text.split(':').collect();
    let [from, to, step] = parts.as_slice() else {
        return Err(format!("`{text}` is not FROM:TO:STEP (e.g. 0:1:0.05)"));
    };
    let num = |s: &str| match s.trim().parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        Ok(_) => Err(format!("`{s}` in `{text}` is not a finite number")),
        Err(_) => Err(format!("`{s}` in `{text}` is not a number")),
    };
    let (from, to, step) = (num(from)?, num(to)?, num(step)?);
    if step <= 0.0 {
        return Err(format!("the step {step} in `{text}` must be positive"));
    }
    if !step.is_normal() {
        return Err(format!(
            "the step {step:e} in `{text}` is subnormal (below {:e}): too small to step by",
            f64::MIN_POSITIVE
        ));
    }
    if to < from {
        return Err(format!("`{text}` runs backwards: TO must be at least FROM"));
    }
    let n = ((to - from) / step).round();
    if n >= MAX_SWEEP_POINTS as f64 {
        let count = crate::present::finite(n + 1.0)
            .map_or("more than 10³⁰⁸".into(), |c| crate::present::sig(c, 4));
        return Err(format!(
            "`{text}` has {count} points; at most {MAX_SWEEP_POINTS}"
        ));
    }
    if ((from + n * step) - to).abs() > 1e-9 * step.max(to.abs()) {
        return Err(format!(
            "`{text}`: TO − FROM is not a whole number of steps"
        ));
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
        return Err(format!(
            "the step in `{text}` is too small for its bounds: points 12 significant digits apart at least are needed"
        ));
    }
    Ok(values)
}

/// `v` rounded to 12 significant digits (through its decimal text, so no
/// power of ten overflows for tiny or huge values).
fn round12(v: f64) -> f64 {
    format!("{v:.11e}").parse().unwrap_or(v)
}

/// The gains the optimisers vary, in order.
pub const GAINS: [&str; 4] = ["K1", "K2", "K3", "K4"];

/// Search ranges of K1–K4 for the optimisers.
#[derive(Debug, Clone, Copy)]
pub struct Ranges(pub [(f64, f64); 4]);

impl Ranges {
    /// The ranges a pot sheet's `search` gives for K1–K4, each finite with
    /// `LOW < HIGH`; a range that is not is refused at its place in the
    /// sheet (file, line:column, key).
    pub fn from_sheet(sheet: Option<&LoadedSheet>) -> Result<Self, String> {
        let Some(sheet) = sheet else {
            return Err(
                "no pot sheet: the optimisers search the ranges of a sheet's `search`; give one with --pots SHEET"
                    .into(),
            );
        };
        let search = &sheet.sheet.search;
        let mut r = [(0.0, 0.0); 4];
        for (i, g) in GAINS.iter().enumerate() {
            let Some(&(low, high)) = search.get(*g) else {
                return Err(format!(
                    "{}: the pot sheet gives no search range for {g}; add `search: {{ \"{g}\": (LOW, HIGH), … }}`",
                    sheet.source.path.display()
                ));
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
                return Err(Problem::new(format!("search range ({low}, {high}): {why}"))
                    .at(src, l, c)
                    .component(*g)
                    .with_hint(format!(
                        "give {g} as (LOW, HIGH) with LOW < HIGH, e.g. (0.0, 1.0)"
                    ))
                    .to_string());
            }
            r[i] = (low, high);
        }
        Ok(Ranges(r))
    }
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
    /// The objective (first criterion, machine readings) at gains `k`;
    /// `None` where the setting is not valid.
    pub fn objective(&self, k: &[f64; 4]) -> Option<f64> {
        self.evaluate(&sets_of(k)).value(self.objective)
    }

    /// Minimises over gain `g` in `range` with the other gains as in `k`:
    /// a grid of 9 points in parallel, then golden-section search around
    /// the best valid point. Returns the best gain and objective.
    pub fn minimize_gain(&self, k: &[f64; 4], g: usize, range: (f64, f64)) -> Option<(f64, f64)> {
        let n = 8;
        let xs: Vec<f64> = (0..=n)
            .map(|i| range.0 + (range.1 - range.0) * i as f64 / n as f64)
            .collect();
        let fs: Vec<Option<f64>> = xs
            .par_iter()
            .map(|&x| {
                let mut kk = *k;
                kk[g] = x;
                self.objective(&kk)
            })
            .collect();
        let (i, f) = fs
            .iter()
            .enumerate()
            .filter_map(|(i, f)| f.map(|f| (i, f)))
            .min_by(|a, b| a.1.total_cmp(&b.1))?;
        let (mut a, mut b) = (xs[i.saturating_sub(1)], xs[(i + 1).min(n)]);
        let (mut best_x, mut best_f) = (xs[i], f);
        let phi = 0.5 * (5f64.sqrt() - 1.0);
        let eval = |x: f64| {
            let mut kk = *k;
            kk[g] = x;
            self.objective(&kk).unwrap_or(f64::INFINITY)
        };
        let (mut c, mut d) = (b - phi * (b - a), a + phi * (b - a));
        let (mut fc, mut fd) = (eval(c), eval(d));
        for _ in 0..16 {
            if fc < fd {
                b = d;
                d = c;
                fd = fc;
                c = b - phi * (b - a);
                fc = eval(c);
            } else {
                a = c;
                c = d;
                fc = fd;
                d = a + phi * (b - a);
                fd = eval(d);
            }
        }
        for (x, fx) in [(c, fc), (d, fd)] {
            if fx < best_f {
                best_x = x;
                best_f = fx;
            }
        }
        Some((best_x, best_f))
    }

    /// The paper's seven-step procedure (Sec. 3.3), starting from gain
    /// `start`: returns the gains, the objective and a log line per step.
    pub fn paper_procedure(
        &self,
        start: usize,
        ranges: &Ranges,
    ) -> (Option<([f64; 4], f64)>, Vec<String>) {
        let mut log = Vec::new();
        let mut k = [0.0; 4];
        let mut set: Vec<usize> = Vec::new();
        let mut best = f64::INFINITY;
        let fmt = |k: &[f64; 4], set: &[usize]| -> String {
            let parts: Vec<String> = set
                .iter()
                .map(|&g| format!("{} = {}", GAINS[g], sig(k[g])))
                .collect();
            if parts.is_empty() {
                "the others zero".into()
            } else {
                parts.join(", ")
            }
        };
        // Step 1: the starting gain alone.
        let Some((x, f)) = self.minimize_gain(&k, start, ranges.0[start]) else {
            log.push(format!(
                "step 1: no valid setting of {} alone",
                GAINS[start]
            ));
            return (None, log);
        };
        k[start] = x;
        best = best.min(f);
        set.push(start);
        log.push(format!(
            "step 1: {} alone: optimum {} = {}, R = {}",
            GAINS[start],
            GAINS[start],
            sig(x),
            sig(f)
        ));
        // Steps 2/3, 4/5, 6/7: add the best remaining gain, then readjust.
        for (add_step, readjust_step) in [(2, 3), (4, 5), (6, 7)] {
            let remaining: Vec<usize> = (0..4).filter(|g| !set.contains(g)).collect();
            let mut trials = Vec::new();
            for &g in &remaining {
                if let Some((x, f)) = self.minimize_gain(&k, g, ranges.0[g]) {
                    trials.push((g, x, f));
                }
            }
            let desc: Vec<String> = trials
                .iter()
                .map(|(g, x, f)| format!("{} = {} (R = {})", GAINS[*g], sig(*x), sig(*f)))
                .collect();
            let Some(&(g, x, f)) = trials.iter().min_by(|a, b| a.2.total_cmp(&b.2)) else {
                log.push(format!(
                    "step {add_step}: no valid setting of the remaining gains"
                ));
                break;
            };
            if f < best {
                k[g] = x;
                best = f;
            }
            set.push(g);
            log.push(format!(
                "step {add_step}: with {}: {}; set {}",
                fmt(&k, &set[..set.len() - 1]),
                desc.join(", "),
                GAINS[g]
            ));
            // Readjust: the first gain after step 2, every set gain after 4 and 6.
            let again: Vec<usize> = if add_step == 2 {
                vec![set[0]]
            } else {
                set.clone()
            };
            for &h in &again {
                if let Some((x, f)) = self.minimize_gain(&k, h, ranges.0[h])
                    && f < best
                {
                    k[h] = x;
                    best = f;
                }
            }
            log.push(format!(
                "step {readjust_step}: readjusted: {}, R = {}",
                fmt(&k, &set),
                sig(best)
            ));
        }
        (Some((k, best)), log)
    }

    /// Nelder–Mead over K1–K4 within `ranges` from `start` (coordinates
    /// scaled by the range widths); invalid settings count as +∞, so the
    /// optimum is among stable, unoverloaded settings.
    pub fn nelder_mead(
        &self,
        start: [f64; 4],
        ranges: &Ranges,
        max_evals: usize,
    ) -> ([f64; 4], f64, usize) {
        let width: Vec<f64> = ranges.0.iter().map(|(a, b)| b - a).collect();
        let to_k = |u: &[f64; 4]| -> [f64; 4] {
            std::array::from_fn(|i| {
                (ranges.0[i].0 + u[i] * width[i]).clamp(ranges.0[i].0, ranges.0[i].1)
            })
        };
        let f = |u: &[f64; 4]| self.objective(&to_k(u)).unwrap_or(f64::INFINITY);
        let u0: [f64; 4] = std::array::from_fn(|i| (start[i] - ranges.0[i].0) / width[i]);
        let mut simplex: Vec<[f64; 4]> = vec![u0];
        for i in 0..4 {
            let mut u = u0;
            u[i] += if u[i] > 0.9 { -0.05 } else { 0.05 };
            simplex.push(u);
        }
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
            let xr = along(-1.0);
            let fr = f(&xr);
            evals += 1;
            if fr < values[0] {
                let xe = along(-2.0);
                let fe = f(&xe);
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
                    let shrunk: Vec<f64> = simplex[1..].par_iter().map(f).collect();
                    values[1..].copy_from_slice(&shrunk);
                    evals += 4;
                }
            }
        }
        let best = (0..5)
            .min_by(|&a, &b| values[a].total_cmp(&values[b]))
            .expect("simplex");
        (to_k(&simplex[best]), values[best], evals)
    }
}

/// A number to four significant figures, for logs and reports (see
/// [`present::sig`](crate::present::sig)).
pub fn sig(v: f64) -> String {
    crate::present::sig(v, 4)
}
