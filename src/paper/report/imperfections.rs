//! The report's section on the 1960 machine's imperfections
//! ([`crate::study::imperfections`]): one table per flight condition and
//! the conclusion the numbers give.

use std::fmt::Write;

use crate::paper::table::Table;
use crate::present::{NO_READING, Quantity, show};
use crate::study::imperfections::{self as study, QUANTITIES, Study};

use super::flight::Condition;
use super::{ReportError, Section};

/// The imperfection study of each condition at the paper's best gains.
pub(super) fn run(conditions: &[&Condition]) -> Result<Vec<Study>, ReportError> {
    conditions
        .iter()
        .map(|c| {
            let sheet = c
                .study
                .sheet
                .ok_or_else(|| ReportError::NoSheet(c.title.to_string()))?;
            Ok(study::study(c.study.board, sheet, c.best, 1)?)
        })
        .collect()
}

/// The report's section `number` on `studies`.
pub(super) fn report(number: usize, studies: &[Study]) -> Section {
    Section::text(format!(
        "## {number}. The 1960 machine's imperfections\n\n{}\n",
        section(studies)
    ))
}

/// The imperfections section: one table per flight condition, each row a knob
/// alone (and all together), and the conclusion drawn from the numbers.
pub fn section(studies: &[Study]) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "Each imperfection of `--machine 1960` switched on alone at its typical size \
         (`src/machine/profile.rs` gives the sizes and their sources), read when the ideal \
         machine's meters settle. R is the sheet's first criterion on the machine \
         readings; the reduction is 1 − R(best)/R(K = 0).\n"
    );
    let cell = |v: Option<f64>| v.map_or(NO_READING.to_string(), |v| show(v, Quantity::Figure));
    for st in studies {
        let gains: Vec<String> = st.best.iter().map(|g| show(*g, Quantity::Figure)).collect();
        let _ = writeln!(
            s,
            "**{}**, best gains K = ({})\n",
            st.condition,
            gains.join(", ")
        );
        let mut table = Table::new(std::iter::once("imperfection").chain(QUANTITIES));
        table.row(std::iter::once("none (ideal)".to_string()).chain(st.ideal.map(cell)));
        for r in &st.rows {
            table.row(std::iter::once(r.knob.to_string()).chain(r.values.map(cell)));
        }
        s += &table.markdown();
        if let (Some((knob, moved)), Some(ideal)) = (st.largest_on_reduction(), st.ideal[3]) {
            let all = st
                .rows
                .iter()
                .find(|r| r.knob == "all of them")
                .and_then(|r| r.values[3]);
            let _ = writeln!(
                s,
                "\nThe largest single effect on the reduction is the {knob}: {} percentage points \
                 (from {} % to {} %){}.\n",
                show(moved, Quantity::Figure),
                show(ideal, Quantity::Figure),
                show(ideal + moved, Quantity::Figure),
                all.map_or(String::new(), |a| format!(
                    "; all the imperfections together give {} %",
                    show(a, Quantity::Figure)
                ))
            );
        }
    }
    s
}
