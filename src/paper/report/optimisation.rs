//! The report's optimisation section: what is minimised, the search
//! ranges, the procedure, and the table of optima beside the paper's.

use std::fmt::Write;

use crate::paper::table::{NONE, Table, or_none};
use crate::present::optimize::{bound_notes, procedure_text, ranges_text};
use crate::present::{Quantity, show};
use crate::study::optimize::Optimization;

/// The optimisation section (Markdown): what is minimised, the
/// search ranges, the procedure text, a table of `others` (label, gains,
/// objective there), the procedure's best and Nelder–Mead with their
/// reductions from K = 0, and the gains on a bound.
pub fn section(opt: &Optimization, others: &[(&str, [f64; 4], Option<f64>)]) -> String {
    let name = opt.objective.name();
    let mut md = String::new();
    let _ = writeln!(
        md,
        "### Optimisation\n\nMinimised: {}. The paper's seven-step procedure (Sec. 3.3), started from each gain in turn, then Nelder–Mead over K1–K4 from the procedure's best (unstable, overloaded or unpatchable settings count as +∞). Search ranges: {}.\n",
        opt.objective.definition(),
        ranges_text(&opt.ranges)
    );
    let _ = writeln!(md, "```\n{}```\n", procedure_text(opt));
    let mut rows: Vec<(String, [f64; 4], Option<f64>)> = others
        .iter()
        .map(|(label, k, f)| (label.to_string(), *k, *f))
        .collect();
    let mut notes = Vec::new();
    if let Some(o) = &opt.procedure_best {
        rows.push(("the procedure, on the emulator".into(), o.k, Some(o.value)));
        if o.on_a_bound() {
            notes.push(format!(
                "the procedure's best: {}",
                bound_notes(o).join(", ")
            ));
        }
    }
    if let Some(n) = &opt.nelder_mead {
        rows.push((
            format!("Nelder–Mead ({} evaluations)", n.evals),
            n.optimum.k,
            Some(n.optimum.value),
        ));
        if n.optimum.on_a_bound() {
            notes.push(format!(
                "Nelder–Mead: {}",
                bound_notes(&n.optimum).join(", ")
            ));
        }
    }
    let mut table = Table::new(["", "K1", "K2", "K3", "K4", name, "reduction from K = 0"]);
    for (label, k, f) in &rows {
        let gains = (0..4).map(|g| {
            let v = show(k[g], Quantity::Figure);
            match opt.ranges.bound(g, k[g]) {
                Some(b) => format!("{v} ({} bound)", b.word()),
                None => v,
            }
        });
        let reduction = f
            .and_then(|f| opt.reduction(f))
            .map_or(NONE.into(), |r| format!("{} %", show(r, Quantity::Figure)));
        table.row(
            std::iter::once(label.clone())
                .chain(gains)
                .chain([or_none(*f, Quantity::Figure), reduction]),
        );
    }
    let _ = writeln!(md, "{}", table.markdown());
    if !notes.is_empty() {
        let _ = writeln!(
            md,
            "On a bound of the search range: {}.\n",
            notes.join("; ")
        );
    }
    let _ = writeln!(
        md,
        "({} settings evaluated; {} repeated ones answered from a cache.)\n",
        opt.evaluated, opt.repeats
    );
    md
}
