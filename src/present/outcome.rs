//! The words of a run's [`Outcome`], in one place: its machine-readable
//! key (readings CSV, JSON, sweep CSV), its word in tables, its one-line
//! phrase (run text, console, chart banner), and the severity its banner
//! is drawn in. Every view that says how a run ended says it with these.

use crate::present::finite;
use crate::present::render::Severity;
use crate::present::{Quantity, show};
use crate::study::outcome::{Detail, Outcome, Status};

/// The fixed key of a status for machine-readable output: `settled`,
/// `full_length`, `read_as_planned`, `not_settled`, `diverged`,
/// `overloaded`, `unstable` or `refused`.
pub fn key(status: Status) -> &'static str {
    match status {
        Status::Settled => "settled",
        Status::FullLength => "full_length",
        Status::ReadAsPlanned => "read_as_planned",
        Status::NotSettled => "not_settled",
        Status::Diverged => "diverged",
        Status::Overloaded => "overloaded",
        Status::Unstable => "unstable",
        Status::Refused => "refused",
    }
}

/// The status a [`key`] names, if it names one.
pub fn parse_key(word: &str) -> Option<Status> {
    Status::ALL.into_iter().find(|s| key(*s) == word)
}

/// The short word of an outcome in a table: the key in words, and the
/// amplifier of an overload (`overload I_N`).
pub fn word(outcome: &Outcome) -> String {
    match &outcome.detail {
        Detail::Overloaded(o) => format!("overload {}", o.component),
        _ => key(outcome.status).replace('_', " "),
    }
}

/// How a transient run ended, as its line and chart say it: `ran to τ = 30
/// macsecs, every amplifier inside ±100 V` for a valid one (a transient is
/// planned to run its whole length), else its [`phrase`].
pub fn transient_phrase(outcome: &Outcome, reference: f64) -> String {
    if outcome.valid() {
        format!(
            "ran to τ = {} macsecs, every amplifier inside ±{} V",
            show(outcome.at, Quantity::Time),
            crate::present::exact(reference)
        )
    } else {
        phrase(outcome)
    }
}

/// How a run ended, in one line: `settled at τ = 61.40 macsecs`, `ran its
/// full length to τ = …`, `read at τ = … macsecs, as planned`, `NOT SETTLED
/// by the longest run, τ = …`, `DIVERGED at τ = 3.250 macsecs: I_Q reached
/// 1.000e6 V`, `OVERLOAD I_N first at τ = 0.500, peak 130.2 V; stopped at
/// τ = …`.
pub fn phrase(outcome: &Outcome) -> String {
    let at = outcome.at;
    match (&outcome.detail, outcome.status) {
        (
            Detail::Diverged {
                component,
                value,
                open,
            },
            _,
        ) => {
            let loop_left = open.map_or(String::new(), |o| {
                format!(
                    " (an open amplifier: there the least sum of its inputs its loop reaches is {} V, at an output of {} V, where the loop's slope is {} per V; a loop with no solution, or a slope of 0, saturates a real open amplifier)",
                    show(o.sum, Quantity::Volts),
                    show(o.output, Quantity::Volts),
                    show(o.slope, Quantity::Figure)
                )
            });
            format!(
                "DIVERGED at τ = {} macsecs: {component} reached {}{loop_left}",
                show(at, Quantity::Time),
                finite(*value).map_or("a value that is not a finite number".into(), |v| {
                    format!("{} V", show(v, Quantity::Volts))
                })
            )
        }
        (Detail::Overloaded(o), _) => {
            let more = match o.others {
                0 => String::new(),
                n => format!(" (and {n} more)"),
            };
            format!(
                "OVERLOAD {} first at τ = {}, peak {} V{more}; stopped at τ = {} macsecs",
                o.component,
                show(o.first_at, Quantity::Time),
                show(o.peak, Quantity::Volts),
                show(at, Quantity::Time)
            )
        }
        (Detail::Refused(why), _) => format!("REFUSED: {why}"),
        (Detail::Unstable(_), _) => {
            "UNSTABLE by its eigenvalues (a mode grows), so it was not run".into()
        }
        (Detail::None, Status::Settled) => {
            format!("settled at τ = {} macsecs", show(at, Quantity::Time))
        }
        (Detail::None, Status::FullLength) => format!(
            "ran its full length to τ = {} macsecs",
            show(at, Quantity::Time)
        ),
        (Detail::None, Status::ReadAsPlanned) => format!(
            "read at τ = {} macsecs, as planned",
            show(at, Quantity::Time)
        ),
        (Detail::None, Status::NotSettled) => {
            format!(
                "NOT SETTLED by the longest run, τ = {} macsecs",
                show(at, Quantity::Time)
            )
        }
        (Detail::None, status) => format!(
            "{} at τ = {} macsecs",
            key(status).to_uppercase(),
            show(at, Quantity::Time)
        ),
    }
}

/// How prominent a banner of this status is: valid readings are well
/// (green), unsettled ones provisional (orange), every other failed (red).
pub fn severity(status: Status) -> Severity {
    match status {
        s if s.valid() => Severity::Ok,
        Status::NotSettled => Severity::Warning,
        _ => Severity::Failure,
    }
}

/// A chart's status banner: the [`phrase`], with what it means for the
/// readings when they are not valid, in its [`severity`].
pub fn banner(outcome: &Outcome) -> (String, Severity) {
    let severity = severity(outcome.status);
    let consequence = match severity {
        Severity::Ok => "",
        Severity::Warning => "; readings provisional",
        Severity::Failure => "; readings invalid",
    };
    (format!("{}{consequence}", phrase(outcome)), severity)
}
