//! The report's section on the 1960 machine's imperfections
//! ([`crate::study::imperfections`]): one table per flight condition and
//! the conclusion the numbers give.

use std::fmt::Write;

use crate::study::imperfections::{QUANTITIES, Study};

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
    let cell = |v: Option<f64>| v.map_or("no reading".to_string(), crate::study::sig);
    for st in studies {
        let gains: Vec<String> = st.best.iter().map(|g| crate::study::sig(*g)).collect();
        let _ = writeln!(
            s,
            "**{}**, best gains K = ({})\n",
            st.condition,
            gains.join(", ")
        );
        let _ = writeln!(s, "| imperfection | {} |", QUANTITIES.join(" | "));
        let _ = writeln!(s, "|---|{}", "---|".repeat(QUANTITIES.len()));
        let _ = writeln!(s, "| none (ideal) | {} |", st.ideal.map(cell).join(" | "));
        for r in &st.rows {
            let _ = writeln!(s, "| {} | {} |", r.knob, r.values.map(cell).join(" | "));
        }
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
                crate::study::sig(moved),
                crate::study::sig(ideal),
                crate::study::sig(ideal + moved),
                all.map_or(String::new(), |a| format!(
                    "; all the imperfections together give {} %",
                    crate::study::sig(a)
                ))
            );
        }
    }
    s
}
