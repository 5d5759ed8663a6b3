//! Sections 2 and 3 of the report, one per flight condition (cruise,
//! Sec. 3.3; landing approach, Sec. 4.2): the unalleviated readings, the
//! sweeps of the paper's figures with their optima, the cruise transients
//! and the optimisation.

use std::fmt::Write;

use rayon::prelude::*;

use crate::machine::bookkeeping;
use crate::machine::setup::Compiled;
use crate::paper::table::{NONE, Table, or_none};
use crate::present::outcome::word;
use crate::present::{Quantity, exact, plots, show};
use crate::study::{Evaluation, Ranges, Study, sets_of};

use super::sweeps::{SweepResult, SweepSpec, spec_label};
use super::{ReportError, Section, optimisation};

/// A flight condition: its sheet, what the paper minimises there, the
/// paper's best gains and the paper's sweeps.
pub(super) struct Condition<'a> {
    /// `cruise`, the stem of its sheet.
    pub(super) key: &'static str,
    /// The section's title.
    pub(super) title: &'static str,
    /// The board on the condition's sheet.
    pub(super) study: Study<'a>,
    /// The paper's best gains `[K1, K2, K3, K4]`.
    pub(super) best: [f64; 4],
    /// The paper's sweeps.
    pub(super) sweeps: &'static [SweepSpec],
}

/// A condition's unalleviated board and its sweeps, run.
pub(super) struct Sweeps {
    /// The board at K = 0.
    p0: Compiled,
    /// Its evaluation.
    base: Evaluation,
    /// Every sweep of the condition, in the paper's order.
    results: Vec<SweepResult>,
}

impl Sweeps {
    /// Runs the baseline and every sweep of `cond` (the sweeps in parallel).
    pub(super) fn run(cond: &Condition) -> Result<Self, ReportError> {
        let st = &cond.study;
        let p0 = st.program(&[])?;
        let base = st.evaluate(&sets_of(&[0.0; 4]));
        let results = cond
            .sweeps
            .par_iter()
            .map(|s| SweepResult::run(st, s))
            .collect();
        Ok(Self { p0, base, results })
    }
}

/// The condition's section `number` up to its transients: the quantity
/// minimised, the unalleviated readings, the sweeps and their charts.
pub(super) fn sweeps_section(number: usize, cond: &Condition, sweeps: &Sweeps) -> Section {
    let mut md = baseline(number, cond, sweeps);
    md += &sweep_table(&sweeps.results);
    let _ = writeln!(md, "\n{}\n", overloads(&sweeps.results));
    let charts = sweep_charts(cond, &sweeps.p0, &sweeps.results, &mut md);
    let _ = writeln!(md);
    Section {
        markdown: md,
        charts,
    }
}

/// The heading, what is minimised, the readings at K = 0 and the initial
/// responses to the gust step.
fn baseline(number: usize, cond: &Condition, sweeps: &Sweeps) -> String {
    let (p0, base) = (&sweeps.p0, &sweeps.base);
    let mut md = String::new();
    let _ = writeln!(md, "## {number}. {}\n", cond.title);
    let _ = writeln!(
        md,
        "Board `airplane.ron` (Figs. 6–9) with sheet `{}.ron`. The quantity minimised, as in the paper: {}.\n",
        cond.key,
        cond.study.objective.definition()
    );
    let _ = writeln!(md, "Unalleviated (K = 0):\n");
    let mut table = Table::new([
        "quantity",
        "machine reading `∫e² dτ` (V²·macsec)",
        "physical mean square",
    ]);
    for (i, m) in p0.meters.iter().enumerate() {
        let v = &p0.variables[m.variable];
        table.row([
            v.name.clone(),
            show(base.machine[i], Quantity::Figure),
            format!(
                "{} {}",
                show(base.mean_squares[i], Quantity::Figure),
                plots::squared(&v.unit)
            ),
        ]);
    }
    for c in &base.criteria {
        table.row([
            c.name.clone(),
            show(c.machine, Quantity::Figure),
            format!(
                "r = {} (time scale kept; the paper's r is {} of it)",
                show(c.physical, Quantity::Figure),
                show(1.0 / p0.time.problem_per_macsec, Quantity::Figure)
            ),
        ]);
    }
    let _ = writeln!(md, "{}", table.markdown());
    let init = bookkeeping::initial_values(p0);
    // The paper's sign: the landing board's gust is patched inverted.
    let sign = if cond.key == "landing" { -1.0 } else { 1.0 };
    let value = |v: &str| init.iter().find(|(n, _, _)| n == v).map(|x| sign * x.2);
    let _ = writeln!(
        md,
        "Initial responses to the gust step: n(0+) = {} g, q̂(0+) = {} rad/airsec (with the paper's sign).\n",
        or_none(value("n"), Quantity::Figure),
        or_none(value("q_hat"), Quantity::Figure)
    );
    md
}

/// The table of sweeps: each one's optimum, the objective there, where it
/// is within 1 %, the reduction from the varied gain at 0, and the first
/// invalid points.
fn sweep_table(results: &[SweepResult]) -> String {
    let mut table = Table::new([
        "figure",
        "sweep",
        "optimum",
        "objective there",
        "within 1 % of it for",
        "reduction from the gain at 0",
        "first invalid points",
    ]);
    for r in results {
        let invalid: Vec<String> = r
            .values
            .iter()
            .zip(&r.evals)
            .filter(|(_, e)| !e.outcome.valid())
            .take(3)
            .map(|(v, e)| format!("{} ({})", show(*v, Quantity::Figure), word(&e.outcome)))
            .collect();
        let gain = r.spec.gain;
        table.row([
            r.spec.fig.to_string(),
            spec_label(r.spec),
            format!(
                "{gain} = {}",
                or_none(r.optimum.map(|o| o.0), Quantity::Figure)
            ),
            or_none(r.optimum.map(|o| o.1), Quantity::Figure),
            r.flat(&r.objective).map_or(NONE.into(), |(a, b)| {
                format!(
                    "{gain} = {}…{}",
                    show(a, Quantity::Figure),
                    show(b, Quantity::Figure)
                )
            }),
            r.reduction()
                .map_or(NONE.into(), |v| format!("{} %", show(v, Quantity::Figure))),
            if invalid.is_empty() {
                "none".into()
            } else {
                invalid.join(", ")
            },
        ]);
    }
    format!("### Sweeps\n\n{}", table.markdown())
}

/// Where the paper's gain ranges overload this scaling: the overloaded
/// points of each sweep and the amplifiers, as a sentence.
fn overloads(results: &[SweepResult]) -> String {
    let overloads: Vec<String> = results
        .iter()
        .filter_map(|r| {
            let mut at: Vec<f64> = Vec::new();
            let mut who: Vec<String> = Vec::new();
            for (v, e) in r.values.iter().zip(&r.evals) {
                if let Some(c) = e.outcome.overloaded() {
                    at.push(*v);
                    if !who.iter().any(|w| w == c) {
                        who.push(c.to_string());
                    }
                }
            }
            let (first, last) = (at.first()?, at.last()?);
            let who: Vec<String> = who.iter().map(|c| format!("`{c}`")).collect();
            Some(format!(
                "{} for {} = {}…{} ({} of {} points; {})",
                spec_label(r.spec),
                r.spec.gain,
                show(*first, Quantity::Figure),
                show(*last, Quantity::Figure),
                at.len(),
                r.values.len(),
                who.join(", ")
            ))
        })
        .collect();
    if overloads.is_empty() {
        "No amplifier overloads anywhere in these sweeps: the paper's scale factors keep the machine inside ±100 V over its gain ranges.".into()
    } else {
        format!(
            "With these scale factors (the paper's for the variables, the sheet's for the meters) the machine overloads (readings invalid, marked ×) in: {}. An operator would have rescaled there: `anacomp scale` writes such a sheet, and the table of the paper's numbers below uses one wherever a number's reading overloads.",
            overloads.join("; ")
        )
    }
}

/// One chart per figure of the sweeps, with the paper's optima marked;
/// each chart's link is written to `md`.
fn sweep_charts(
    cond: &Condition,
    p0: &Compiled,
    results: &[SweepResult],
    md: &mut String,
) -> Vec<(String, crate::present::render::Chart)> {
    let mut figs: Vec<&str> = results.iter().map(|r| r.spec.fig).collect();
    figs.dedup();
    let mut charts = Vec::new();
    for fig in figs {
        let of_fig: Vec<&SweepResult> = results.iter().filter(|r| r.spec.fig == fig).collect();
        let lines: Vec<plots::SweepLine> = of_fig
            .iter()
            .map(|r| (spec_label(r.spec), r.values.as_slice(), r.evals.as_slice()))
            .collect();
        let gain = of_fig.first().map_or("K", |r| r.spec.gain);
        let unit = p0
            .setup
            .parameters
            .iter()
            .find(|q| q.name == gain)
            .map_or(String::new(), |q| q.unit.clone());
        let references: Vec<(usize, String, f64)> = of_fig
            .iter()
            .enumerate()
            .filter_map(|(k, r)| {
                let label = format!("{}: paper's optimum", spec_label(r.spec));
                r.spec.paper_optimum.map(|x| (k, label, x))
            })
            .collect();
        let stem = format!("{}_fig{fig}", cond.key);
        let title = format!("{}: the counterpart of the paper's Fig. {fig}", cond.title);
        let chart = plots::sweep_chart_with(
            p0,
            gain,
            &unit,
            &lines,
            title,
            plots::DEFAULT_Y_SCALE,
            &references,
        );
        let _ = writeln!(md, "\n![Fig. {fig} counterpart]({stem}.png)");
        charts.push((stem, chart));
    }
    charts
}

/// The cruise transients of Figs. 12, 14 and 16 (none for landing).
pub(super) fn transients(cond: &Condition) -> Result<Section, ReportError> {
    let mut section = Section::text(String::new());
    if cond.key != "cruise" {
        return Ok(section);
    }
    for (fig, gain, vals) in [
        ("12", "K1", [-0.05, 0.0, 0.1]),
        ("14", "K2", [-0.4, 0.0, 0.6]),
        ("16", "K3", [0.0, 1000.0, 3000.0]),
    ] {
        let mut runs = Vec::new();
        let mut last = None;
        for v in vals {
            let (p, run) = cond.study.transient(&[(gain.to_string(), v)], 30.0)?;
            runs.push((format!("{gain} = {}", exact(v)), run.trace));
            last = Some(p);
        }
        if let Some(p) = last {
            let stem = format!("cruise_fig{fig}");
            let subtitle =
                format!("the counterpart of the paper's Fig. {fig}: {gain} varied, machine volts");
            section
                .charts
                .push((stem.clone(), plots::transient_chart(&p, &runs, subtitle)));
            let _ = writeln!(
                section.markdown,
                "![Fig. {fig} counterpart: transients for several {gain}]({stem}.png)\n"
            );
        }
    }
    Ok(section)
}

/// The condition's optimisation: the paper's procedure and Nelder–Mead,
/// beside the paper's best gains.
pub(super) fn optimisation(cond: &Condition) -> Result<Section, ReportError> {
    let st = &cond.study;
    let ranges = Ranges::from_sheet(st.sheet)?;
    let opt = st.optimize(&ranges);
    Ok(Section::text(optimisation::section(
        &opt,
        &[("paper's best gains", cond.best, st.objective(&cond.best))],
    )))
}
