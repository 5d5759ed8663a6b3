//! Section 6 of the report: every metered board checked three ways (the
//! RK4 run, the Lyapunov equation, the frequency domain) at K = 0 and the
//! paper's best gains.

use std::fmt::Write;

use rayon::prelude::*;

use crate::analysis::check::{self, CheckResult, MeterCheck};
use crate::paper::table::{NONE, Table, or_none};
use crate::present::{Quantity, exact, show};
use crate::study::sets_of;

use super::flight::Condition;
use super::{ReportError, Section};

/// `value`'s difference from the meter's Lyapunov value, relative (as
/// `anacomp check` judges it), or [`NONE`] where there is no value or the
/// Lyapunov value is exactly 0: nothing is relative to 0, and two zeros
/// agreeing test nothing.
pub fn relative(m: &MeterCheck, value: Option<f64>) -> String {
    match value {
        Some(v) if m.lyapunov != 0.0 => show(m.relative(v, m.lyapunov), Quantity::Tolerance),
        _ => NONE.into(),
    }
}

/// `cond`'s board checked at gains `k`, labelled `cruise K = (…)`.
fn checked(cond: &Condition, k: &[f64; 4]) -> Result<(String, CheckResult), ReportError> {
    let p = cond.study.program(&sets_of(k))?;
    let gains: Vec<String> = k.iter().map(|g| exact(*g)).collect();
    Ok((
        format!("{} K = ({})", cond.key, gains.join(", ")),
        check::check(&p)?,
    ))
}

/// The checks of the report: Fig. 3's (`fig3`), then each flight
/// condition at K = 0 and at the paper's best gains.
pub(super) fn checks(
    fig3: &CheckResult,
    conditions: &[&Condition],
) -> Result<Vec<(String, CheckResult)>, ReportError> {
    let settings: Vec<(&Condition, [f64; 4])> = conditions
        .iter()
        .flat_map(|c| [(*c, [0.0; 4]), (*c, c.best)])
        .collect();
    let flight: Vec<(String, CheckResult)> = settings
        .par_iter()
        .map(|(c, k)| checked(c, k))
        .collect::<Result<_, ReportError>>()?;
    let mut all = vec![("Fig. 3".to_string(), fig3.clone())];
    all.extend(flight);
    Ok(all)
}

/// The section `number`: one row per meter of every check, and the worst
/// disagreement against `anacomp check`'s tolerance.
pub fn section(number: usize, checks: &[(String, CheckResult)]) -> Result<Section, ReportError> {
    let mut md = String::new();
    let _ = writeln!(
        md,
        "## {number}. Linear analysis: the same boards checked three ways\n"
    );
    let mut table = Table::new([
        "board",
        "meter",
        "RK4",
        "Lyapunov",
        "∫\\|G\\|²Φ dω",
        "RK4 − Lyapunov",
        "FD − Lyapunov",
    ]);
    for (label, c) in checks {
        for m in &c.meters {
            table.row([
                label.clone(),
                m.variable.clone(),
                show(m.rk4, Quantity::Reading),
                show(m.lyapunov, Quantity::Reading),
                or_none(m.frequency, Quantity::Reading),
                relative(m, Some(m.rk4)),
                relative(m, m.frequency),
            ]);
        }
    }
    md += &table.markdown();
    let worst = checks
        .iter()
        .map(|(label, c)| {
            c.worst_difference()
                .map_err(|error| ReportError::NotJudged {
                    label: label.clone(),
                    error,
                })
        })
        .collect::<Result<Vec<f64>, _>>()?
        .into_iter()
        .fold(0.0, f64::max);
    let _ = writeln!(
        md,
        "\nWorst disagreement: {} (tolerance of `anacomp check`: 1e-6).\n",
        show(worst, Quantity::Tolerance)
    );
    Ok(Section::text(md))
}
