//! An optimisation ([`crate::study::optimize`]) as the user reads it: the
//! gains with the bounds they sit on, the search ranges, the seven-step
//! procedure step by step, and the result, as `anacomp optimize` and the
//! report both print them.

use std::fmt::Write;

use crate::present::figure;
use crate::study::optimize::{Bound, Optimization, Optimum, Step};
use crate::study::{GAINS, Ranges};

/// `K1 = 0.7585, K2 = 1.200 (at the upper bound of the search range), …`.
pub fn gains_text(o: &Optimum) -> String {
    (0..4)
        .map(|g| gain_text(g, o.k[g], o.bounds[g], true))
        .collect::<Vec<_>>()
        .join(", ")
}

/// One note per gain on a bound: `K4 = 0 (at the lower bound of the
/// search range)`.
pub fn bound_notes(o: &Optimum) -> Vec<String> {
    (0..4)
        .filter(|&g| o.bounds[g].is_some())
        .map(|g| gain_text(g, o.k[g], o.bounds[g], true))
        .collect()
}

/// `K2 = 1.200`, with its bound: in full (`(at the upper bound of the
/// search range)`) or short (`(upper bound)`).
fn gain_text(g: usize, x: f64, bound: Option<Bound>, full: bool) -> String {
    match bound {
        None => format!("{} = {}", GAINS[g], figure(x)),
        Some(b) if full => format!(
            "{} = {} (at the {} bound of the search range)",
            GAINS[g],
            figure(x),
            b.word()
        ),
        Some(b) => format!("{} = {} ({} bound)", GAINS[g], figure(x), b.word()),
    }
}

/// `K1 ∈ [-0.06000, 1.000], K2 ∈ […], …`.
pub fn ranges_text(ranges: &Ranges) -> String {
    GAINS
        .iter()
        .zip(ranges.0)
        .map(|(g, (a, b))| format!("{g} ∈ [{}, {}]", figure(a), figure(b)))
        .collect::<Vec<_>>()
        .join(", ")
}

/// The seven-step procedure from each gain as text, one block per start
/// and one line per step, naming the objective in every value and marking
/// a gain on a bound of its search range: what `anacomp optimize` and the
/// report both print.
pub fn procedure_text(opt: &Optimization) -> String {
    let name = opt.objective.name();
    let mut s = String::new();
    for p in &opt.procedures {
        let _ = writeln!(
            s,
            "the paper's procedure (Sec. 3.3), minimising {name}, starting from {}:",
            GAINS[p.start]
        );
        for step in &p.steps {
            let _ = writeln!(s, "{}", step_line(step, name, &opt.ranges));
        }
        let _ = match &p.result {
            Some(o) => writeln!(
                s,
                "  result: {}; {name} = {}",
                gains_text(o),
                figure(o.value)
            ),
            None => writeln!(s, "  result: none"),
        };
    }
    s
}

/// A gain and its value, a bound of its search range noted short.
fn short_gain(ranges: &Ranges, g: usize, x: f64) -> String {
    gain_text(g, x, ranges.bound(g, x), false)
}

/// The gains held while a step searches (short), or `the others zero`.
fn held_gains(ranges: &Ranges, gains: &[(usize, f64)]) -> String {
    if gains.is_empty() {
        "the others zero".into()
    } else {
        gains
            .iter()
            .map(|&(g, x)| short_gain(ranges, g, x))
            .collect::<Vec<_>>()
            .join(", ")
    }
}

/// One step of the procedure as a line, the objective called `name`.
fn step_line(step: &Step, name: &str, ranges: &Ranges) -> String {
    match step {
        Step::Alone {
            gain,
            found: Some((x, f)),
        } => format!(
            "  step 1: {} alone: optimum {}, {name} = {}",
            GAINS[*gain],
            short_gain(ranges, *gain, *x),
            figure(*f)
        ),
        Step::Alone { gain, found: None } => {
            format!("  step 1: no valid setting of {} alone", GAINS[*gain])
        }
        Step::Add {
            number,
            fixed,
            trials,
            chosen,
        } => {
            let tried: Vec<String> = trials
                .iter()
                .map(|&(g, t)| trial_text(g, t, name, ranges))
                .collect();
            match chosen {
                Some(g) => format!(
                    "  step {number}: with {}: {}; set {}",
                    held_gains(ranges, fixed),
                    tried.join(", "),
                    GAINS[*g]
                ),
                None => format!(
                    "  step {number}: with {}: {}; no valid setting of the remaining gains",
                    held_gains(ranges, fixed),
                    tried.join(", ")
                ),
            }
        }
        Step::Readjust {
            number,
            gains,
            value,
        } => format!(
            "  step {number}: readjusted: {}, {name} = {}",
            held_gains(ranges, gains),
            figure(*value)
        ),
    }
}

/// One gain tried in a step: its best setting (and bound) and the
/// objective there, or that it has no valid setting.
fn trial_text(g: usize, t: Option<(f64, f64)>, name: &str, ranges: &Ranges) -> String {
    match t {
        Some((x, f)) => match ranges.bound(g, x) {
            Some(b) => format!(
                "{} = {} ({} bound; {name} = {})",
                GAINS[g],
                figure(x),
                b.word(),
                figure(f)
            ),
            None => {
                format!("{} = {} ({name} = {})", GAINS[g], figure(x), figure(f))
            }
        },
        None => format!("{}: no valid setting", GAINS[g]),
    }
}

/// The optimisation's result as text: the objective and its definition,
/// the value at K = 0, the procedure's best and Nelder–Mead's optimum with
/// their reductions from K = 0, every gain on a bound flagged, and the
/// settings evaluated.
pub fn result_text(opt: &Optimization) -> String {
    let name = opt.objective.name();
    let mut s = String::new();
    let at_zero = opt.at_zero.map_or_else(
        || {
            format!(
                "{} (K = 0 is unstable, overloaded or does not settle)",
                crate::present::NO_READING
            )
        },
        figure,
    );
    let _ = writeln!(s, "at K = 0: {name} = {at_zero}");
    let line = |label: &str, o: &Optimum| {
        let reduction = opt.reduction(o.value).map_or(String::new(), |r| {
            format!(
                ", {} % below K = 0",
                crate::present::show(r, crate::present::Quantity::Figure)
            )
        });
        format!(
            "{label}: {}; {name} = {}{reduction}",
            gains_text(o),
            figure(o.value)
        )
    };
    match &opt.procedure_best {
        Some(o) => {
            let _ = writeln!(s, "{}", line("the procedure's best", o));
        }
        None => {
            let _ = writeln!(
                s,
                "the procedure found no valid setting in the search ranges"
            );
        }
    }
    if let Some(n) = &opt.nelder_mead {
        let _ = writeln!(
            s,
            "{}",
            line(
                &format!(
                    "Nelder–Mead ({} evaluations from the procedure's best)",
                    n.evals
                ),
                &n.optimum
            )
        );
    }
    let _ = writeln!(
        s,
        "(unstable, overloaded or unpatchable settings count as +∞; {} settings evaluated, {} repeated ones answered from the cache)",
        opt.evaluated, opt.repeats
    );
    s
}
