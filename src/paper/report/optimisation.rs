//! The report's optimisation section: what is minimised, the search
//! ranges, the procedure, and the table of optima beside the paper's.

use std::fmt::Write;

use crate::present::optimize::{bound_notes, procedure_text, ranges_text};
use crate::study::optimize::Optimization;
use crate::study::sig;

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
    let _ = writeln!(
        md,
        "| | K1 | K2 | K3 | K4 | {name} | reduction from K = 0 |\n|---|---|---|---|---|---|---|"
    );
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
    for (label, k, f) in &rows {
        let cells: Vec<String> = (0..4)
            .map(|g| match opt.ranges.bound(g, k[g]) {
                Some(b) => format!("{} ({} bound)", sig(k[g]), b.word()),
                None => sig(k[g]),
            })
            .collect();
        let _ = writeln!(
            md,
            "| {label} | {} | {} | {} | {} | {} | {} |",
            cells[0],
            cells[1],
            cells[2],
            cells[3],
            f.map_or("—".into(), sig),
            f.and_then(|f| opt.reduction(f))
                .map_or("—".into(), |r| format!("{r:.1} %"))
        );
    }
    let _ = writeln!(md);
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
