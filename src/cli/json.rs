//! `--json` of `run`, `sweep`, `optimize` and `check`: one JSON object
//! each, in the schema family README documents (`anacomp-run-1`,
//! `anacomp-sweep-1`, `anacomp-optimize-1`, `anacomp-check-1`). A value
//! that cannot be computed is `null`, never NaN; every status is a fixed
//! word.

use std::path::Path;

use serde_json::{Value, json};

use anacomp::analysis::check::CheckResult;
use anacomp::analysis::linear::ModeInfo;
use anacomp::machine::bookkeeping::{self, Reading};
use anacomp::machine::engine::{Run, Stop};
use anacomp::machine::program::Program;
use anacomp::present::outcome::key;
use anacomp::study::optimize::{Bound, Optimization, Optimum, Step};
use anacomp::study::outcome::{Detail, Outcome};
use anacomp::study::{Evaluation, GAINS, Objective, Target};

/// A number, or `null` if it is not finite.
fn num(v: f64) -> Value {
    if v.is_finite() { json!(v) } else { Value::Null }
}

/// An optional number, `null` for `None` or a non-finite value.
fn maybe(v: Option<f64>) -> Value {
    v.map_or(Value::Null, num)
}

/// A path as the user gave it.
fn path(p: &Path) -> String {
    p.display().to_string()
}

/// A mode: eigenvalue, natural frequency and damping ratio.
fn mode(m: &ModeInfo) -> Value {
    json!({"re": num(m.lambda.re), "im": num(m.lambda.im), "omega": num(m.omega), "zeta": num(m.zeta)})
}

/// What an objective is: its name, definition, kind and unit.
fn objective(o: &Objective, from: &str) -> Value {
    json!({
        "name": o.name(),
        "definition": o.definition(),
        "kind": match o.target() { Target::Criterion(_) => "criterion", Target::Meter(_) => "meter" },
        "unit": "V²·macsec",
        "from": from,
    })
}

/// The board's meters: name, variable, its unit and the units of the values.
fn meters(p: &Program) -> Value {
    p.meters
        .iter()
        .map(|m| {
            let v = &p.variables[m.variable];
            json!({
                "name": m.name,
                "variable": v.name,
                "unit": v.unit,
                "integral_square_unit": bookkeeping::result_unit(p, m),
                "machine_unit": "V²·macsec",
            })
        })
        .collect()
}

/// A status word with what it concerns: the component that overloaded,
/// the mode that grows, the compiler's refusal.
fn status(o: &Outcome) -> (Value, Value) {
    let detail = match &o.detail {
        Detail::Overloaded(f) => json!({"component": f.component}),
        Detail::Unstable(m) => json!({"mode": mode(m)}),
        Detail::Refused(why) => json!({"message": why}),
        Detail::None | Detail::Diverged { .. } => Value::Null,
    };
    (json!(key(o.status)), detail)
}

/// `anacomp sweep --json` (schema `anacomp-sweep-1`): each point's status,
/// readings and criteria, and the least value of `goal` (its default
/// objective, from `from`).
#[allow(clippy::too_many_arguments)]
pub fn sweep(
    board: &Path,
    sheet: Option<&Path>,
    p: &Program,
    name: &str,
    unit: &str,
    fixed: &[(String, f64)],
    values: &[f64],
    evals: &[Evaluation],
    goal: &Objective,
    from: &str,
) -> String {
    let points: Vec<Value> = values
        .iter()
        .zip(evals)
        .map(|(v, e)| {
            let ok = e.outcome.valid();
            let shown = |x: Option<&f64>| if ok { maybe(x.copied()) } else { Value::Null };
            let (word, detail) = status(&e.outcome);
            json!({
                "value": v,
                "status": word,
                "detail": detail,
                "meters": p.meters.iter().enumerate().map(|(i, m)| json!({
                    "name": m.name,
                    "integral_square": shown(e.mean_squares.get(i)),
                    "machine": shown(e.machine.get(i)),
                })).collect::<Vec<_>>(),
                "criteria": e.criteria.iter().map(|c| json!({
                    "name": c.name,
                    "machine": shown(Some(&c.machine)),
                    "physical": shown(Some(&c.physical)),
                })).collect::<Vec<_>>(),
                "objective": maybe(e.value(goal)),
            })
        })
        .collect();
    let least = values
        .iter()
        .zip(evals)
        .filter_map(|(v, e)| e.value(goal).map(|f| (*v, f)))
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .map_or(Value::Null, |(v, f)| json!({"value": v, "objective": f}));
    json!({
        "schema": "anacomp-sweep-1",
        "board": path(board),
        "sheet": p.sheet,
        "sheet_file": sheet.map(path),
        "title": p.title,
        "parameter": {"name": name, "unit": unit},
        "fixed": fixed.iter().filter(|(n, _)| n != name).map(|(n, v)| json!({"name": n, "value": v})).collect::<Vec<_>>(),
        "objective": objective(goal, from),
        "meters": meters(p),
        "criteria": p.criteria.iter().map(|c| json!({"name": c.name, "source": c.source})).collect::<Vec<_>>(),
        "points": points,
        "least": least,
    })
    .to_string()
}

/// Gains as `[{name, value, at_bound}]`, `at_bound` `lower`, `upper` or
/// `null`.
fn gains(k: &[f64; 4], bounds: &[Option<Bound>; 4]) -> Value {
    (0..4)
        .map(|g| json!({"name": GAINS[g], "value": num(k[g]), "at_bound": bounds[g].map(Bound::word)}))
        .collect()
}

/// An optimum with its reduction from K = 0.
fn optimum(o: &Optimum, opt: &Optimization) -> Value {
    json!({
        "gains": gains(&o.k, &o.bounds),
        "objective": num(o.value),
        "reduction_percent": opt.reduction(o.value).map_or(Value::Null, num),
        "on_a_bound": o.on_a_bound(),
    })
}

/// `(gain, value)` pairs as `[{name, value}]`.
fn pairs(list: &[(usize, f64)]) -> Value {
    list.iter()
        .map(|&(g, x)| json!({"name": GAINS[g], "value": num(x)}))
        .collect()
}

/// One step of the procedure.
fn step(s: &Step, opt: &Optimization) -> Value {
    let found = |g: usize, t: Option<(f64, f64)>| match t {
        Some((x, f)) => json!({
            "name": GAINS[g],
            "value": num(x),
            "at_bound": opt.ranges.bound(g, x).map(Bound::word),
            "objective": num(f),
        }),
        None => json!({"name": GAINS[g], "value": null, "at_bound": null, "objective": null}),
    };
    match s {
        Step::Alone { gain, found: t } => {
            json!({"step": 1, "kind": "alone", "trials": [found(*gain, *t)]})
        }
        Step::Add {
            number,
            fixed,
            trials,
            chosen,
        } => json!({
            "step": number,
            "kind": "add",
            "fixed": pairs(fixed),
            "trials": trials.iter().map(|&(g, t)| found(g, t)).collect::<Vec<_>>(),
            "chosen": chosen.map(|g| GAINS[g]),
        }),
        Step::Readjust {
            number,
            gains,
            value,
        } => json!({
            "step": number,
            "kind": "readjust",
            "gains": pairs(gains),
            "objective": num(*value),
        }),
    }
}

/// `anacomp optimize --json` (schema `anacomp-optimize-1`); `from` says
/// where the objective came from.
pub fn optimize(board: &Path, sheet: &Path, p: &Program, opt: &Optimization, from: &str) -> String {
    json!({
        "schema": "anacomp-optimize-1",
        "board": path(board),
        "sheet": p.sheet,
        "sheet_file": path(sheet),
        "title": p.title,
        "objective": objective(&opt.objective, from),
        "search": (0..4).map(|g| json!({"name": GAINS[g], "low": opt.ranges.0[g].0, "high": opt.ranges.0[g].1})).collect::<Vec<_>>(),
        "at_zero": maybe(opt.at_zero),
        "procedures": opt.procedures.iter().map(|pr| json!({
            "start": GAINS[pr.start],
            "steps": pr.steps.iter().map(|s| step(s, opt)).collect::<Vec<_>>(),
            "result": pr.result.as_ref().map_or(Value::Null, |o| optimum(o, opt)),
        })).collect::<Vec<_>>(),
        "procedure_best": opt.procedure_best.as_ref().map_or(Value::Null, |o| optimum(o, opt)),
        "nelder_mead": opt.nelder_mead.as_ref().map_or(Value::Null, |n| json!({
            "optimum": optimum(&n.optimum, opt),
            "evaluations": n.evals,
        })),
        "evaluated": opt.evaluated,
        "repeats": opt.repeats,
    })
    .to_string()
}

/// `anacomp check --json` (schema `anacomp-check-1`).
pub fn check(board: &Path, p: &Program, r: &CheckResult, tolerance: f64) -> String {
    let meters: Vec<Value> = r
        .meters
        .iter()
        .map(|m| {
            let rel = |a: f64, b: f64| num(m.relative(a, b));
            json!({
                "name": m.name,
                "variable": m.variable,
                "unit": m.unit,
                "rk4": num(m.rk4),
                "lyapunov": num(m.lyapunov),
                "frequency": maybe(m.frequency),
                "rk4_vs_lyapunov": rel(m.rk4, m.lyapunov),
                "frequency_vs_lyapunov": m.frequency.map_or(Value::Null, |f| rel(f, m.lyapunov)),
                "dryden": maybe(m.dryden),
                "von_karman": maybe(m.von_karman),
                "n0_exponential": maybe(m.n0_exponential),
                "n0_dryden": maybe(m.n0_dryden),
                "duhamel_difference": if r.frequency_note.is_some() || m.duhamel.is_empty() {
                    Value::Null
                } else {
                    num(m.duhamel_difference())
                },
            })
        })
        .collect();
    let (worst, agreement, why) = match r.worst_difference() {
        Ok(w) if w <= tolerance => (num(w), "ok", Value::Null),
        Ok(w) => (num(w), "failed", Value::Null),
        Err(why) => (Value::Null, "not_judged", json!(why)),
    };
    json!({
        "schema": "anacomp-check-1",
        "board": path(board),
        "title": p.title,
        "sheet": p.sheet,
        "tolerance": tolerance,
        "run_valid": r.run_valid,
        "modes": r.modes.iter().map(mode).collect::<Vec<_>>(),
        "input": if r.input.is_empty() { Value::Null } else { json!({"name": r.input, "unit": r.input_unit}) },
        "meters": meters,
        "frequency_note": r.frequency_note,
        "worst_difference": worst,
        "agreement": agreement,
        "why": why,
    })
    .to_string()
}

/// A run as one JSON object (the schema README documents): the board, the
/// stop, the overloads, each meter's reading and physical value, the
/// criteria. A value that cannot be computed is `null`, never NaN.
pub fn run(p: &Program, path: &Path, run: &Run, readings: &[Reading], valid: bool) -> String {
    let stop = match run.stop {
        Stop::Settled { at } => json!({"kind": "settled", "at_macsecs": at}),
        Stop::TimeLimit { at } => json!({"kind": "time_limit", "at_macsecs": at}),
        Stop::Diverged {
            at,
            component,
            value,
        } => json!({
            "kind": "diverged",
            "at_macsecs": at,
            "component": p.components[component].name,
            "volts": num(value),
        }),
    };
    let overloads: Vec<Value> = run
        .overloads
        .iter()
        .map(|o| {
            json!({
                "component": p.components[o.component].name,
                "first_at_macsecs": o.first_at,
                "peak_volts": num(o.peak),
                "peak_at_macsecs": o.peak_at,
            })
        })
        .collect();
    let meters: Vec<Value> = readings
        .iter()
        .map(|r| {
            json!({
                "name": r.meter,
                "volts": num(r.volts),
                "variable": r.variable,
                "unit": r.unit,
                "integral_square": if valid { r.integral_square.map_or(Value::Null, num) } else { Value::Null },
                "integral_square_unit": r.result_unit,
            })
        })
        .collect();
    let squares: Vec<f64> = readings
        .iter()
        .map(|r| r.integral_square.unwrap_or(f64::NAN))
        .collect();
    let machine = bookkeeping::machine_readings(p, &squares);
    let criteria: Vec<Value> = bookkeeping::criteria(p, &machine, &squares)
        .into_iter()
        .map(|c| {
            json!({
                "name": c.name,
                "machine": if valid { num(c.machine) } else { Value::Null },
                "physical": if valid { num(c.physical) } else { Value::Null },
            })
        })
        .collect();
    json!({
        "schema": "anacomp-run-1",
        "board": path.display().to_string(),
        "title": p.title,
        "sheet": p.sheet,
        "valid": valid,
        "stop": stop,
        "steps": run.stats.steps,
        "overloads": overloads,
        "meters": meters,
        "criteria": criteria,
    })
    .to_string()
}
