//! A run as the operator reads it, as text: the block `anacomp run` prints
//! (board, sheet, settings, parameters, stability from the eigenvalues, how
//! the run stopped, overloads, the meter table, criteria, the values at
//! `0+` and, asked for, each reading's chain of factors), why a run's
//! readings are invalid, the settings line of a chart's subtitle, a mode's
//! eigenvalue, and the terminal table of a sweep (its CSV is
//! [`crate::present::record::sweep_csv`]). Only text: the CLI prints it.

use std::fmt::Write as _;
use std::path::Path;

use crate::analysis::linear::{FrequencyModel, LinearModel, ModeInfo, Stability};
use crate::analysis::step_advice::{self, StepAdvice};
use crate::machine::bookkeeping::{self, Reading};
use crate::machine::engine::{Run, RunOptions, RunPlan, Trace};
use crate::machine::program::Program;
use crate::machine::setup::Compiled;
use crate::present::outcome::{phrase, word};
use crate::present::{self, NO_READING, exact, finite, reading, reading_because};
use crate::study::measure::Measure;
use crate::study::outcome::{Outcome, Status};
use crate::study::{self, Evaluation, Objective};

/// One line naming the board's pot settings and the step, for a run's
/// `settings` line and plot subtitles.
pub fn settings_line(p: &Compiled, options: &RunOptions) -> String {
    let pots: Vec<String> = p
        .setup
        .pots
        .iter()
        .map(|(n, v, _)| format!("{n}={}", present::show(*v, present::Quantity::Pot)))
        .collect();
    format!(
        "pots: {}   step {} macsec{}",
        if pots.is_empty() {
            "none".to_string()
        } else {
            pots.join(" ")
        },
        exact(options.step),
        seed_note(p)
    )
}

/// `   seed N` where `--seed` reseeded the noise generators, else nothing.
fn seed_note(p: &Compiled) -> String {
    p.setup
        .seed
        .map_or(String::new(), |seed| format!("   seed {seed}"))
}

/// [`settings_line`] for a chart, short enough to fit: the parameters in
/// force (`K1=0 K2=0 K3=250 …`, which set their pots) and any pot given
/// with `--pot`, or, on a board without parameters, its pots (a long list
/// becomes its count).
pub fn chart_settings_line(p: &Compiled, options: &RunOptions) -> String {
    let step = format!("step {} macsec{}", exact(options.step), seed_note(p));
    let overridden = crate::machine::setup::Origin::Override.describe(None);
    let given: Vec<String> = p
        .setup
        .pots
        .iter()
        .filter(|(_, _, origin)| *origin == overridden)
        .map(|(n, v, _)| format!("{n}={}", present::show(*v, present::Quantity::Pot)))
        .collect();
    let given = if given.is_empty() {
        String::new()
    } else {
        format!("--pot {}   ", given.join(" "))
    };
    if !p.setup.parameters.is_empty() {
        let parameters: Vec<String> = p
            .setup
            .parameters
            .iter()
            .map(|q| format!("{}={}", q.name, exact(q.value)))
            .collect();
        format!("parameters: {}   {given}{step}", parameters.join(" "))
    } else if p.setup.pots.len() > 8 {
        format!(
            "{} pots as set (anacomp show lists them)   {given}{step}",
            p.setup.pots.len()
        )
    } else {
        settings_line(p, options)
    }
}

/// A mode's eigenvalue as `λ = re ± im i per UNIT`, or `λ = re per UNIT`
/// for a real mode.
pub fn eigenvalue(m: &ModeInfo, unit: &str) -> String {
    let re = present::show(m.lambda.re, present::Quantity::Mode);
    if m.lambda.im == 0.0 {
        return format!("λ = {re} per {unit}");
    }
    format!(
        "λ = {re} ± {}i per {unit}",
        present::show(m.lambda.im.abs(), present::Quantity::Mode)
    )
}

/// Why a criterion has no value: a weighted meter that is not on the board
/// or has no reading.
fn criterion_gap(c: &crate::machine::setup::Criterion, readings: &[Reading]) -> String {
    for meter in c.machine_weights.keys().chain(c.physical_weights.keys()) {
        match readings.iter().find(|r| &r.meter == meter) {
            None => return format!("it weighs meter {meter}, which is not on this board"),
            Some(r) if r.integral_square.is_none() => {
                return format!("meter {meter} has no reading");
            }
            Some(_) => {}
        }
    }
    "its weighted sum is not a finite number".into()
}

/// The stability line's text (after `stability `): the verdict of the
/// eigenvalues naming the least-damped mode of the dynamics the gains
/// change (the input generator's own mode beside it), or, for a nonlinear
/// board that does not start at an equilibrium, no verdict and what its
/// linearisation does say.
pub fn stability_text(p: &Program, st: &Stability) -> String {
    let unit = &p.time.problem_unit;
    if let Some(j) = st.moving {
        return format!(
            "not judged: `{}` moves at τ = 0, so the start is not an equilibrium of this nonlinear board; the linearisation about τ = 0 (least damped: {}) tells how nearby starts part at first, not whether the motion settles",
            p.components[p.state_owner[j]].name,
            st.model
                .modes()
                .first()
                .map_or("no modes".into(), |m| eigenvalue(m, unit))
        );
    }
    match st.unstable_mode() {
        Some(m) if m.is_marginal() => format!(
            "marginal (eigenvalues{}): mode {} neither grows nor decays, so the meters may not settle",
            st.qualifier(),
            eigenvalue(&m, unit)
        ),
        Some(m) => format!(
            "UNSTABLE (eigenvalues{}): mode {}, ω = {} rad/{unit}, ζ = {}",
            st.qualifier(),
            eigenvalue(&m, unit),
            present::show(m.omega, present::Quantity::Mode),
            present::show(m.zeta, present::Quantity::Figure)
        ),
        None => {
            let input = match st.input_modes().first() {
                Some(m) => format!(
                    "; the input generator's own mode {}, which no gain changes",
                    eigenvalue(m, unit)
                ),
                None => String::new(),
            };
            format!(
                "stable{}: every mode decays (least damped: {}{input})",
                st.qualifier(),
                st.loop_modes()
                    .first()
                    .map_or("none".into(), |m| eigenvalue(m, unit))
            )
        }
    }
}

/// Whether an exponential gust drives the board (the generator of Fig. 3,
/// an integrator with only its own feedback): only then is `∫ y² dt` a
/// mean square in turbulence, by Etkin's theorem.
pub fn exponential_gust(p: &Program) -> bool {
    LinearModel::extract(p)
        .and_then(|lin| FrequencyModel::new(p, &lin))
        .is_ok()
}

/// Each metered variable's peak as the recorder saw it, `e = 3.973 ft/s
/// at t = 10 s`, for the variables whose amplifier is recorded.
fn peaks(p: &Program, run: &Run) -> Vec<String> {
    let mut out = Vec::new();
    for m in &p.meters {
        let var = &p.variables[m.variable];
        let Some(c) = run.trace.channels.iter().position(|&c| c == var.at) else {
            continue;
        };
        let Some((peak, at)) = run.trace.peak(c).filter(|(v, _)| v.is_finite()) else {
            continue;
        };
        out.push(format!(
            "{} = {} {} at t = {} {}",
            var.name,
            present::show(peak / var.volts_per_unit, present::Quantity::Figure),
            var.unit,
            present::show(at * p.time.problem_per_macsec, present::Quantity::Time),
            p.time.problem_unit
        ));
    }
    out
}

/// Appends one formatted line to a `String` (which cannot fail).
macro_rules! line {
    ($text:expr, $($arg:tt)*) => {{
        let _ = writeln!($text, $($arg)*);
    }};
}

/// The values of `measures` (one each, `None` where the run does not reach
/// what it asks for), one line each; "invalid" for all unless `valid`.
pub fn measure_text(measures: &[Measure], values: &[Option<f64>], valid: bool) -> String {
    let mut text = String::new();
    for (m, v) in measures.iter().zip(values) {
        let value = match v {
            _ if !valid => "invalid".to_string(),
            Some(v) => format!(
                "{} {}",
                present::show(*v, present::Quantity::Reading),
                m.unit()
            )
            .trim_end()
            .to_string(),
            None => format!("{NO_READING} (the run does not reach it)"),
        };
        if m.name == m.text {
            line!(text, "measure   {} = {value}", m.name);
        } else {
            line!(text, "measure   {} = {} = {value}", m.name, m.text);
        }
    }
    text
}

/// Every amplifier's peak in `trace` (which records every amplifier, at
/// the record interval `every` in macsecs) and its headroom to the
/// reference: a table, one row per amplifier in board order, the peak the
/// greatest magnitude the recorder saw (thinning loses none).
pub fn peak_text(p: &Program, trace: &Trace, every: f64) -> String {
    let mut text = String::new();
    line!(
        text,
        "{:<10} {:>10}  {:>14}  {:>12}  (each amplifier's largest |output|, looked at every {} macsecs, against ±{} V)",
        "amplifier",
        "peak (V)",
        "at τ (macsecs)",
        "headroom (V)",
        exact(every),
        exact(p.reference)
    );
    for (c, peak) in amplifier_peaks(p, trace) {
        let comp = &p.components[c];
        let Some((peak, at)) = peak else {
            line!(text, "{:<10} {:>10}  (diverged)", comp.name, NO_READING);
            continue;
        };
        let headroom = p.reference - peak.abs();
        line!(
            text,
            "{:<10} {:>10}  {:>14}  {:>12}{}",
            comp.name,
            present::show(peak, present::Quantity::Volts),
            present::show(at, present::Quantity::Time),
            present::show(headroom, present::Quantity::Volts),
            if headroom < 0.0 { "  OVERLOAD" } else { "" }
        );
    }
    text
}

/// Each amplifier (or integrator) `trace` records, in board order, with its
/// largest |output| and the time of it, macsecs; `None` where a diverged
/// run's last look is past any finite value. What the peak table and the
/// run's JSON both show.
pub fn amplifier_peaks(p: &Program, trace: &Trace) -> Vec<(usize, Option<(f64, f64)>)> {
    trace
        .channels
        .iter()
        .enumerate()
        .filter(|&(_, &c)| p.components[c].amplifier || p.components[c].state.is_some())
        .map(|(k, &c)| (c, trace.peak(k).filter(|(v, _)| v.is_finite())))
        .collect()
}

/// What a run of `p` from the board file `path` printed as a block of
/// lines, each ending in a newline: the board and its settings, stability,
/// the run's [`Outcome`] (`outcome`, of `run`), overloads, the readings
/// (their physical values only if the outcome is valid), criteria, the
/// values at `0+`, and with `explain` every reading's factor chain.
pub fn run_text(
    p: &Compiled,
    options: &RunOptions,
    path: &Path,
    (run, outcome): (&Run, &Outcome),
    readings: &[Reading],
    explain: bool,
) -> String {
    let mut text = board_lines(p, options, path);
    text += &run_lines(p, options, run, outcome);
    text += &meter_lines(p, run, outcome.valid(), readings);
    if outcome.valid() {
        text += &criterion_lines(p, readings);
    }
    let init = bookkeeping::initial_values(p);
    if !init.is_empty() {
        let v: Vec<String> = init
            .iter()
            .map(|(n, u, v)| {
                format!("{n} = {} {u}", present::show(*v, present::Quantity::Figure))
                    .trim_end()
                    .to_string()
            })
            .collect();
        line!(text, "at 0+     {}", v.join(", "));
    }
    if explain {
        text += &explain_lines(p, readings);
    }
    text
}

/// The board, sheet, settings, parameters and stability lines of a run.
fn board_lines(p: &Compiled, options: &RunOptions, path: &Path) -> String {
    let mut text = String::new();
    line!(text, "board     {} ({})", p.setup.title, path.display());
    if let Some(sheet) = &p.setup.sheet {
        line!(text, "sheet     {sheet}");
    }
    line!(text, "settings  {}", settings_line(p, options));
    if !p.setup.parameters.is_empty() {
        let params: Vec<String> = p
            .setup
            .parameters
            .iter()
            .map(|q| {
                format!("{} = {} {}", q.name, exact(q.value), q.unit)
                    .trim_end()
                    .to_string()
            })
            .collect();
        line!(text, "params    {}", params.join(", "));
    }
    // Stability from the eigenvalues, before trusting the run.
    let stability = Stability::of(p);
    line!(text, "stability {}", stability_text(p, &stability));
    if let Some(advice) = step_advice::advise(&stability, options.step, options.max_time) {
        line!(text, "step      {}", step_warning(p, options, &advice));
    }
    text
}

/// `run --step-check`: how much each meter's reading (each recorded
/// channel's final value, on a board without meters) moved from the run at
/// `step` (`this`) to the rerun at half of it (`half`), relative to its
/// size; runs that are not valid are named instead.
pub fn step_check_text(
    p: &Program,
    step: f64,
    this: (&Run, &Outcome),
    half: (&Run, &Outcome),
) -> String {
    let mut text = String::new();
    line!(
        text,
        "step check rerun at {} macsec (half the step): {}",
        exact(step / 2.0),
        phrase(half.1)
    );
    if !this.1.valid() || !half.1.valid() {
        line!(
            text,
            "          not compared: {}",
            if this.1.valid() {
                "the rerun's readings are not valid"
            } else {
                "this run's readings are not valid"
            }
        );
        return text;
    }
    let (pairs, what) = if p.meters.is_empty() {
        let (at, pairs) = final_values(p, this.0, half.0);
        line!(
            text,
            "          each channel at τ = {} macsecs, moved by a share of its peak",
            present::show(at, present::Quantity::Time)
        );
        (pairs, "channel (V)")
    } else {
        let pairs = p
            .meters
            .iter()
            .zip(this.0.meters.iter().zip(&half.0.meters))
            .map(|(m, (&a, &b))| (m.name.clone(), a, b, a.abs()))
            .collect();
        (pairs, "reading (V)")
    };
    line!(
        text,
        "          {:<12} {:>16} {:>16} {:>10}",
        what,
        "at h",
        "at h/2",
        if p.meters.is_empty() {
            "of peak"
        } else {
            "moved"
        }
    );
    for (name, a, b, size) in pairs {
        let moved = if a == b {
            "0".to_string()
        } else if size == 0.0 {
            format!("{} V", present::show(b - a, present::Quantity::Tolerance))
        } else {
            present::show((b - a).abs() / size, present::Quantity::Tolerance)
        };
        line!(
            text,
            "          {name:<12} {:>16} {:>16} {moved:>10}",
            present::show(a, present::Quantity::Reading),
            present::show(b, present::Quantity::Reading)
        );
    }
    text
}

/// The last time both runs recorded, and there each recorded channel: name,
/// the value at h, at h/2, and the channel's peak |value| in the run at h,
/// which the move is measured against.
fn final_values(p: &Program, this: &Run, half: &Run) -> (f64, Vec<(String, f64, f64, f64)>) {
    let same = |a: f64, b: f64| (a - b).abs() <= 1e-9 * a.abs().max(1.0);
    let common = this
        .trace
        .times
        .iter()
        .enumerate()
        .rev()
        .find_map(|(i, &t)| {
            let j = half.trace.times.iter().rposition(|&u| same(t, u))?;
            Some((i, j))
        });
    let Some((i, j)) = common else {
        return (f64::NAN, Vec::new());
    };
    let rows = this
        .trace
        .channels
        .iter()
        .enumerate()
        .map(|(k, &c)| {
            let peak = this.trace.values[k]
                .iter()
                .fold(0.0f64, |m, v| m.max(v.abs()));
            let name = p.components[c].name.clone();
            (name, this.trace.values[k][i], half.trace.values[k][j], peak)
        })
        .collect();
    (this.trace.times[i], rows)
}

/// The warning of a step RK4 does not follow a mode accurately with: the
/// mode, its `|λh|`, its error over its life, and the step that serves.
pub fn step_warning(p: &Program, options: &RunOptions, advice: &StepAdvice) -> String {
    if !advice.error.is_finite() {
        return format!(
            "warning: at a step of {} macsec RK4 does not decay mode {} (|λh| = {}, past RK4's limit); --step {} follows every mode within {}",
            exact(options.step),
            eigenvalue(&advice.mode, &p.time.problem_unit),
            present::show(advice.lambda_h, present::Quantity::Figure),
            exact(advice.serving),
            present::show(step_advice::ACCURACY, present::Quantity::Tolerance)
        );
    }
    format!(
        "warning: at a step of {} macsec RK4 misses mode {} (|λh| = {}) by {} of its amplitude over its life (accurate: within {}); --step {} follows every mode within that",
        exact(options.step),
        eigenvalue(&advice.mode, &p.time.problem_unit),
        present::show(advice.lambda_h, present::Quantity::Figure),
        present::show(advice.error, present::Quantity::Tolerance),
        present::show(step_advice::ACCURACY, present::Quantity::Tolerance),
        exact(advice.serving)
    )
}

/// How the run ended and what overloaded (at most five by name).
fn run_lines(p: &Compiled, options: &RunOptions, run: &Run, outcome: &Outcome) -> String {
    let mut text = String::new();
    // The machine is left in HOLD unless the run diverged.
    let stop = match outcome.status {
        Status::Diverged => phrase(outcome),
        _ => format!("{} (HOLD)", phrase(outcome)),
    };
    line!(
        text,
        "run       {stop}; {} steps of {} macsec, {} evaluations",
        run.stats.steps,
        exact(options.step),
        run.stats.evaluations
    );
    if run.overloads.is_empty() {
        line!(
            text,
            "overload  none (all amplifiers within ±{} V)",
            exact(p.reference)
        );
        return text;
    }
    const SHOWN: usize = 5;
    for o in run.overloads.iter().take(SHOWN) {
        line!(
            text,
            "OVERLOAD  {} first at τ = {} macsecs, peak {} V at τ = {}",
            p.components[o.component].name,
            present::show(o.first_at, present::Quantity::Time),
            present::show(o.peak, present::Quantity::Volts),
            present::show(o.peak_at, present::Quantity::Time)
        );
    }
    if run.overloads.len() > SHOWN {
        let rest: Vec<&str> = run.overloads[SHOWN..]
            .iter()
            .map(|o| p.components[o.component].name.as_str())
            .collect();
        line!(
            text,
            "OVERLOAD  and {} more, in this order: {}",
            rest.len(),
            rest.join(", ")
        );
    }
    text
}

/// The meter table (volts always, physical values only for a `valid`
/// run) and what its `∫ y² dt` means on this board.
fn meter_lines(p: &Compiled, run: &Run, valid: bool, readings: &[Reading]) -> String {
    let mut text = String::new();
    if readings.is_empty() {
        line!(text, "meter     none on this board");
        return text;
    }
    line!(
        text,
        "{:<10} {:>14}  {:<10} {:>16}  unit",
        "meter",
        "reading (V)",
        "variable",
        "∫ y² dt"
    );
    for r in readings {
        // An invalid run's volts are shown (the voltmeter reads something);
        // its physical values are not.
        let value = if valid {
            reading_because(r.integral_square, "a pot in its chain is at 0")
        } else {
            "invalid".to_string()
        };
        line!(
            text,
            "{:<10} {:>14}  {:<10} {:>16}  {}",
            r.meter,
            present::show(
                r.volts,
                present::Quantity::meter(p.profile.meter_resolution)
            ),
            r.variable,
            value,
            r.result_unit
        );
    }
    let unit = &p.time.problem_unit;
    if run.plan == RunPlan::FullLength {
        line!(
            text,
            "          (∫ y² dt over the run's {} {unit} of problem time; divided by it, the mean square of y)",
            present::show(
                run.time * p.time.problem_per_macsec,
                present::Quantity::Time
            ),
        );
    } else if exponential_gust(p) {
        line!(
            text,
            "          (∫ y² dt over problem time = mean square of y, by Etkin's theorem)"
        );
    } else {
        line!(text, "          (∫ y² dt over problem time)");
        let peaks = peaks(p, run);
        // An invalid run's peaks are no physical values either.
        if valid && !peaks.is_empty() {
            line!(text, "peak      {} (as recorded)", peaks.join(", "));
        }
    }
    text
}

/// Each criterion of the sheet from the readings of a valid run (or why it
/// has no value).
fn criterion_lines(p: &Compiled, readings: &[Reading]) -> String {
    let mut text = String::new();
    let squares: Vec<f64> = readings
        .iter()
        .map(|r| r.integral_square.unwrap_or(f64::NAN))
        .collect();
    let machine = bookkeeping::machine_readings(p, &squares);
    for (c, v) in p
        .setup
        .criteria
        .iter()
        .zip(bookkeeping::criteria(p, &machine, &squares))
    {
        match (finite(v.machine), finite(v.physical)) {
            (Some(m), Some(r)) => line!(
                text,
                "criterion {} ({}) = {} from the readings ∫e²dτ; physical r = {}",
                c.name,
                c.source,
                reading(Some(m)),
                reading(Some(r))
            ),
            _ => line!(
                text,
                "criterion {} ({}) = {}",
                c.name,
                c.source,
                reading_because(None, &criterion_gap(c, readings))
            ),
        }
    }
    text
}

/// Every reading's chain of factors from volts to its physical value.
fn explain_lines(p: &Compiled, readings: &[Reading]) -> String {
    let mut text = String::new();
    for r in readings {
        line!(
            text,
            "explain   {} = {} V",
            r.meter,
            present::show(
                r.volts,
                present::Quantity::meter(p.profile.meter_resolution)
            )
        );
        for f in &r.factors {
            line!(
                text,
                "            × {:<14} {}",
                reading_because(finite(f.value), "divides by a pot at 0"),
                f.what
            );
        }
        if let Some(v) = r.integral_square {
            line!(text, "            = {} {}", reading(Some(v)), r.result_unit);
        }
    }
    text
}

/// Why a run of `p` from the board file `path` whose `outcome` is not
/// valid has no valid readings, with a hint (the text after `error: `): it
/// diverged (naming the growing mode if the eigenvalues show one), did not
/// settle within `options.max_time`, or overloaded.
pub fn invalid_reason(p: &Program, options: &RunOptions, path: &Path, outcome: &Outcome) -> String {
    let file = path.display();
    let unit = &p.time.problem_unit;
    match &outcome.detail {
        crate::study::outcome::Detail::Diverged { component, .. } => {
            let mode = Stability::of(p).unstable_mode();
            match mode {
                Some(m) => format!(
                    "{file}: `{component}`: the board diverged; the readings mean nothing.\n    hint: the setting is unstable: mode {} grows; change the gains",
                    eigenvalue(&m, unit)
                ),
                None => match Stability::of(p).step_too_long(options.step) {
                    Some(t) => format!(
                        "{file}: `{}`: the board diverged; the readings mean nothing.\n    hint: the dynamics are stable, but the step is too long for RK4: mode {} has |λh| = {} at a step of {} macsec, past RK4's limit of {} {}; --step {} would serve",
                        component,
                        eigenvalue(&t.mode, unit),
                        present::show(t.lambda_h, present::Quantity::Figure),
                        exact(options.step),
                        present::show(t.reach, present::Quantity::Figure),
                        if t.mode.lambda.im == 0.0 {
                            "on the real axis"
                        } else {
                            "in that direction (2.785 on the real axis)"
                        },
                        exact(t.step_that_serves())
                    ),
                    None => format!(
                        "{file}: `{}`: the board diverged; the readings mean nothing.\n    hint: check the gains, or rescale so the amplifier stays within ±{} V",
                        component,
                        exact(p.reference)
                    ),
                },
            }
        }
        _ if outcome.status == Status::NotSettled => format!(
            "{file}: the meters did not settle within {} macsecs.\n    hint: lengthen machine.max_time or --max-time, or check that the board is stable",
            exact(options.max_time)
        ),
        // Ended as planned, but overloaded.
        _ => {
            let first = outcome.overloaded().unwrap_or("?");
            format!(
                "{file}: `{first}`: overloaded; a real machine's readings would be wrong.\n    hint: lower that amplifier's scale factor (or the gain feeding it) so it stays within ±{} V",
                exact(p.reference)
            )
        }
    }
}

/// The parameter values `sets` other than `except`, as `K1 = 0.5, K2 = 3`
/// (or "other gains as on the sheet"), for a study's subtitle.
pub fn fixed_text(sets: &[(String, f64)], except: &str) -> String {
    let v: Vec<String> = sets
        .iter()
        .filter(|(n, _)| n != except)
        .map(|(n, v)| format!("{n} = {}", exact(*v)))
        .collect();
    if v.is_empty() {
        "other gains as on the sheet".into()
    } else {
        v.join(", ")
    }
}

/// The one line every text view of a sweep gives its optimum in:
/// `least R: 0.1234 at K1 = 0.2 (R, Eq. 3.9 …)`, flagged when it lies on
/// an end of the range ([`end_note`]).
pub fn least_line(objective: &Objective, name: &str, least: &study::Least) -> String {
    format!(
        "least {}: {} at {name} = {}{} ({})",
        objective.name(),
        present::show(least.objective, present::Quantity::Reading),
        exact(least.value),
        least
            .end
            .map_or(String::new(), |e| format!(", {}", end_note(e))),
        objective.definition()
    )
}

/// What a least on an end of its range means: `at the range's upper end:
/// the least may lie above it`.
pub fn end_note(end: study::End) -> &'static str {
    match end {
        study::End::Low => "at the range's lower end: the least may lie below it",
        study::End::High => "at the range's upper end: the least may lie above it",
    }
}

/// The terminal table of a sweep of parameter `name` over `values`: a
/// header with each meter's machine reading `∫e²dτ` and each criterion,
/// then one row per point (numbers only for a valid point; an unstable one
/// names its growing mode).
pub fn sweep_table(
    p: &Compiled,
    name: &str,
    values: &[f64],
    evals: &[Evaluation],
    objective: &Objective,
) -> String {
    let mut table = format!("{:>12} {:<14}", name, "status");
    for m in &p.meters {
        table += &format!(" {:>14}", format!("∫e_{}²dτ", m.name.trim_end_matches('2')));
    }
    for c in &p.setup.criteria {
        table += &format!(" {:>12}", c.name);
    }
    let measure = objective.measure();
    if let Some(m) = measure {
        table += &format!(" {:>14}", present::labelled(&m.name, m.unit()));
    }
    table += if p.meters.is_empty() {
        "\n"
    } else {
        "\n          (the paper's machine readings ∫e² dτ, V²·macsec; criteria on them)\n"
    };
    for (v, e) in values.iter().zip(evals) {
        // Numbers only for a valid point, and only finite ones.
        let ok = e.outcome.valid();
        let cell = |x: Option<&f64>| match x.copied().filter(|_| ok).and_then(finite) {
            Some(x) => present::show(x, present::Quantity::Reading),
            None if ok => NO_READING.into(),
            None => "—".into(),
        };
        table += &format!("{:>12} {:<14}", exact(*v), word(&e.outcome));
        for i in 0..p.meters.len() {
            table += &format!(" {:>14}", cell(e.machine.get(i)));
        }
        for j in 0..p.setup.criteria.len() {
            table += &format!(" {:>12}", cell(e.criteria.get(j).map(|c| &c.machine)));
        }
        if let Some(m) = measure {
            let w = present::labelled(&m.name, m.unit()).chars().count().max(14);
            table += &format!(" {:>w$}", cell(e.measured.as_ref()));
        }
        if let Some(m) = e.outcome.unstable_mode() {
            table += &format!("  {}", eigenvalue(m, &p.time.problem_unit));
        }
        table += "\n";
    }
    let objectives: Vec<Option<f64>> = evals.iter().map(|e| e.value(objective)).collect();
    if let Some(least) = study::least(values, &objectives) {
        table += &least_line(objective, name, &least);
        table += "\n";
    }
    table
}
