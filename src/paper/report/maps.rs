//! The K1–K3 map of a flight condition (issue 16, item 9): the
//! condition's objective over a coarse grid of K1 × K3 with K2 and K4 at
//! the paper's best, every point a board run ([`crate::study::Study::map`]),
//! its contours, invalid region and least drawn by
//! [`crate::present::map`], the paper's optimum marked and evaluated.

use std::fmt::Write;

use crate::present::map::{self as view, Labels};
use crate::present::{Quantity, exact, show};
use crate::study::map::{Axis, Knob};

use super::ReportError;
use super::flight::Condition;

/// Points along each axis: coarse, to keep the report's cost modest.
pub const POINTS: usize = 15;

/// `n` values evenly from `low` to `high`.
fn even(low: f64, high: f64, n: usize) -> Vec<f64> {
    (0..n)
        .map(|i| low + (high - low) * i as f64 / (n - 1) as f64)
        .collect()
}

/// The map's title, subtitle, axis units and the paper's optimum marked.
fn labels(cond: &Condition) -> Result<Labels, ReportError> {
    let p = cond.study.program(&[])?;
    let unit = |n: &str| {
        p.setup
            .parameters
            .iter()
            .find(|q| q.name == n)
            .map_or(String::new(), |q| q.unit.clone())
    };
    Ok(Labels {
        title: format!("{} over K1 × K3, {}", cond.study.objective.name(), cond.key),
        subtitle: format!(
            "{}; K2 = {}, K4 = {} (the paper's best)",
            p.setup.sheet.clone().unwrap_or_default(),
            exact(cond.best[1]),
            exact(cond.best[3])
        ),
        x_unit: unit("K1"),
        y_unit: unit("K3"),
        mark: Some((
            format!(
                "the paper's optimum K1 = {}, K3 = {}",
                exact(cond.best[0]),
                exact(cond.best[2])
            ),
            cond.best[0],
            cond.best[2],
        )),
    })
}

/// The map of `cond`: its Markdown and its PNG `(stem, bytes)`. K1 runs
/// over the sheet's search range, K3 from its search range's low end to
/// four times the paper's best K3.
pub(super) fn section(cond: &Condition) -> Result<(String, (String, Vec<u8>)), ReportError> {
    let ranges = crate::study::Ranges::from_sheet(cond.study.sheet)?;
    let [(k1_lo, k1_hi), _, (k3_lo, _), _] = ranges.0;
    let axis = |name: &str, values| Axis {
        name: name.to_string(),
        knob: Knob::Parameter,
        values,
    };
    let x = axis("K1", even(k1_lo, k1_hi, POINTS));
    let y = axis("K3", even(k3_lo, 4.0 * cond.best[2], POINTS));
    let fixed = vec![
        ("K2".to_string(), cond.best[1]),
        ("K4".to_string(), cond.best[3]),
    ];
    let map = cond.study.map(&x, &y, &fixed, &|| {});
    let objective = &cond.study.objective;
    let at_best = cond.study.objective(&cond.best);
    let stem = format!("map_{}_K1_K3", cond.key);
    let labels = labels(cond)?;
    let png = view::chart(&map, objective, &labels)?;
    let mut md = String::new();
    let _ = writeln!(
        md,
        "### K1–K3 map\n\n{} over a {POINTS} × {POINTS} grid of K1 × K3 ({} board runs), K2 and K4 at the paper's best: contours at multiples of the least, unstable and overloaded settings filled by cause, the least starred and the paper's optimum as a diamond. The grid's resolution is {} in K1 and {} in K3.\n",
        objective.name(),
        POINTS * POINTS,
        show(x.values[1] - x.values[0], Quantity::Figure),
        show(y.values[1] - y.values[0], Quantity::Figure),
    );
    let _ = writeln!(md, "- settings: {}", view::counts(&map));
    let _ = writeln!(
        md,
        "- least {}: {}",
        objective.name(),
        map.least(objective)
            .map_or("none valid".to_string(), |l| format!(
                "{} at K1 = {}, K3 = {}{}",
                show(l.objective, Quantity::Reading),
                show(l.x, Quantity::Figure),
                show(l.y, Quantity::Figure),
                if l.on_edge {
                    " (on the grid's edge)"
                } else {
                    ""
                }
            ))
    );
    let _ = writeln!(
        md,
        "- at the paper's optimum ({}): {}\n",
        crate::present::readout::fixed_text(&crate::study::sets_of(&cond.best), ""),
        at_best.map_or("not valid".to_string(), |v| show(v, Quantity::Reading))
    );
    let _ = writeln!(
        md,
        "![{} over K1 × K3, {}]({stem}.png)\n",
        objective.name(),
        cond.key
    );
    Ok((md, (stem, png)))
}
