//! The report's text for the paper's numbers: the comparison table, the
//! forensic search and its conclusion, every sentence generated from the
//! values computed.

use std::fmt::Write;

use rayon::prelude::*;

use crate::machine::board::{LoadedBoard, LoadedSheet};
use crate::paper::table::{Table, cell, or_none};
use crate::paper::{self, Answer, Condition, Misfit, PaperNumber};
use crate::present::{Quantity, show, signed};

use super::hypothesis::{self, Element};
use super::machine::Machine;
use super::{Case, Fit, ForensicsError, Scope};

/// A row's answer with its misfit against the paper.
#[derive(Debug, Clone)]
pub struct Compared {
    /// The paper's number.
    pub number: PaperNumber,
    /// The emulator's counterpart.
    pub answer: Answer,
}

impl Compared {
    /// The signed misfit, if the row is scored.
    pub fn misfit(&self) -> Option<f64> {
        let p = self.number.value?;
        Some(self.number.query.misfit().of(self.answer.value, p))
    }
}

/// Answers `numbers` by machine runs of `board` on `sheet` with `changes`.
pub fn answer_all(
    board: &LoadedBoard,
    sheet: &LoadedSheet,
    changes: &hypothesis::Changes,
    numbers: &[PaperNumber],
) -> Result<Vec<Compared>, ForensicsError> {
    let machine = Machine::new(board, sheet, changes)?;
    // The exact analysis says where each optimum is, so that the machine
    // runs look there first (a board it cannot analyse gives no hints).
    let elements: Vec<Element> = changes.iter().map(|c| c.0.clone()).collect();
    let factors: Vec<f64> = changes.iter().map(|c| c.1).collect();
    let model = super::exact::Model::new(board, sheet, elements).ok();
    let exact = model.as_ref().map(|m| m.at(&factors));
    Ok(numbers
        .par_iter()
        .map(|n| {
            let hint = exact
                .as_ref()
                .and_then(|ev| optimum_of(&n.query, ev, n.condition.quantity()));
            Compared {
                number: *n,
                answer: paper::answer_near(&n.query, &machine, n.condition.quantity(), hint),
            }
        })
        .collect())
}

/// Where `ev` puts the optimum an optimum query asks about, if it is one.
fn optimum_of(query: &paper::Query, ev: &dyn paper::Evaluator, quantity: &str) -> Option<f64> {
    match *query {
        paper::Query::Optimum { gain, fixed, range }
        | paper::Query::OptimumReduction { gain, fixed, range } => {
            paper::answer(&paper::Query::Optimum { gain, fixed, range }, ev, quantity).value
        }
        _ => None,
    }
}

/// Whether a row is more than 10 % (or 10 points) from the paper, or has
/// no counterpart.
fn far(c: &Compared) -> bool {
    c.misfit().is_none_or(|d| d.abs() > 10.0)
}

/// An emulator's value as the tables show it.
fn value(v: Option<f64>) -> String {
    or_none(v, Quantity::Figure)
}

/// A row's signed misfit with its unit (`+2.0 %`, `-8.9 pp`), or `not
/// scored`.
fn misfit_text(c: &Compared) -> String {
    match (c.misfit(), c.number.value) {
        (Some(d), Some(_)) => format!(
            "{} {}",
            signed(d, Quantity::Coarse),
            c.number.query.misfit().unit()
        ),
        _ => "not scored".into(),
    }
}

/// The table of every number the paper reports beside the machine's.
pub fn comparison(rows: &[Compared]) -> String {
    let mut md = String::new();
    let _ = writeln!(
        md,
        "Each row is a number of the paper with the query that computes its counterpart on the emulated machine, by machine runs on the shipped sheets. Reductions are of the quantity the paper minimises ({}), from K = 0 unless the row says otherwise. The misfit is in percentage points (pp) for reductions and in per cent of the paper's value otherwise (for an optimum's location, of at least {} % of the range searched), capped at ±{}; a number with no counterpart counts as the cap.\n",
        Condition::FLIGHT
            .iter()
            .map(|c| format!("{}: `{}`", c.key(), c.quantity()))
            .collect::<Vec<_>>()
            .join("; "),
        show(100.0 * paper::OPTIMUM_FLOOR, Quantity::Tolerance),
        show(paper::MISFIT_CAP, Quantity::Tolerance)
    );
    let mut table = Table::new([
        "where", "quantity", "paper", "emulator", "misfit", "query", "note",
    ]);
    for c in rows {
        table.row([
            cell(c.number.section),
            format!(
                "{}{}",
                match c.number.condition {
                    Condition::Fig3 => String::new(),
                    k => format!("{}: ", k.key()),
                },
                cell(c.number.what)
            ),
            cell(c.number.paper),
            value(c.answer.value),
            misfit_text(c),
            c.number.query.kind().into(),
            cell(&c.answer.notes.join("; ")),
        ]);
    }
    md += &table.markdown();
    let numeric: Vec<&Compared> = rows.iter().filter(|c| c.number.value.is_some()).collect();
    let _ = writeln!(
        md,
        "\n{} of the {} numbers with a value differ by more than 10 % (or 10 points) or have no counterpart.\n",
        numeric.iter().filter(|c| far(c)).count(),
        numeric.len()
    );
    md
}

/// What a fit moves: rows whose misfit falls by more than a unit, and
/// rows whose misfit grows by more than a unit.
fn moved(scope: &Scope, fit: &Fit) -> (Vec<String>, Vec<String>) {
    let before = super::misfits(&scope.rows, &scope.stated);
    let after = super::misfits(&scope.rows, &fit.values);
    let mut toward = Vec::new();
    let mut away = Vec::new();
    for ((n, b), a) in scope.rows.iter().zip(before).zip(after) {
        let label = format!("{}: {}", n.condition.key(), n.what);
        if a.abs() < b.abs() - 1.0 {
            toward.push(label);
        } else if a.abs() > b.abs() + 1.0 {
            away.push(label);
        }
    }
    (toward, away)
}

/// The nominal value of an element on a sheet, for naming a slip, and the
/// other pots' settings.
fn nominal(e: &Element, sheet: &LoadedSheet) -> (f64, Vec<(String, f64)>) {
    match e {
        Element::Pot(p) => (
            sheet.sheet.pots.get(p).copied().unwrap_or(1.0),
            sheet
                .sheet
                .pots
                .iter()
                .filter(|(n, _)| *n != p)
                .map(|(n, v)| (n.clone(), *v))
                .collect(),
        ),
        _ => (1.0, Vec::new()),
    }
}

/// How close a fitted factor must be to a slip to be called one.
pub const SLIP: f64 = 0.01;

/// How close it must be to be named as the nearest slip.
pub const NEAR_SLIP: f64 = 0.05;

/// The slips a fit's factors would be, element by element, within
/// `tolerance`.
pub fn slips(fit: &Fit, sheet: &LoadedSheet, tolerance: f64) -> Vec<String> {
    fit.elements
        .iter()
        .zip(&fit.factors)
        .filter_map(|(e, f)| {
            let (n, others) = nominal(e, sheet);
            hypothesis::slip(e, n, *f, &others, tolerance).map(|s| format!("{}: {s}", e.label()))
        })
        .collect()
}

fn scope_name(scope: &Scope) -> String {
    scope
        .conditions
        .iter()
        .map(|c| c.key())
        .collect::<Vec<_>>()
        .join(" and ")
}

/// The table of a scope's `top` hypotheses.
fn ranking_table(scope: &Scope, sheet: &LoadedSheet, top: usize) -> String {
    let mut table = Table::new([
        "rank",
        "hypothesis",
        "misfit",
        "of the stated",
        "numbers moved toward the paper",
        "away",
        "a recognisable slip",
    ]);
    for (i, f) in scope.ranked.iter().take(top).enumerate() {
        let (toward, away) = moved(scope, f);
        let slip = slips(f, sheet, SLIP);
        table.row([
            (i + 1).to_string(),
            format!(
                "{}{}",
                cell(&f.label()),
                if f.at_bound {
                    " (a factor at the end of its range)"
                } else {
                    ""
                }
            ),
            show(f.misfit, Quantity::Coarse),
            format!(
                "{} %",
                show(100.0 * f.misfit / scope.stated_misfit, Quantity::Coarse)
            ),
            toward.len().to_string(),
            if away.is_empty() {
                "none".into()
            } else {
                cell(&away.join("; "))
            },
            if slip.is_empty() {
                format!("none within {} %", show(100.0 * SLIP, Quantity::Tolerance))
            } else {
                cell(&slip.join("; "))
            },
        ]);
    }
    table.markdown()
}

/// One scope's ranking: the top hypotheses, what they move, the inert
/// elements and the leave-one-out robustness.
pub fn ranking(scope: &Scope, sheet: &LoadedSheet, top: usize) -> String {
    let mut md = String::new();
    let _ = writeln!(
        md,
        "**{}**: {} numbers; misfit as stated {} (RMS).\n",
        scope_name(scope),
        scope.rows.len(),
        show(scope.stated_misfit, Quantity::Coarse)
    );
    md += &ranking_table(scope, sheet, top);
    if !scope.inert.is_empty() {
        let _ = writeln!(
            md,
            "\nMove no number here (factors 0.5 and 2 change nothing): {}.",
            scope
                .inert
                .iter()
                .map(Element::label)
                .collect::<Vec<_>>()
                .join(", ")
        );
    }
    if let Some(best) = scope.best() {
        let winner = super::element_label(best);
        let mut others: Vec<(String, usize)> = Vec::new();
        for w in scope.leave_one_out.iter().filter(|w| **w != winner) {
            match others.iter_mut().find(|(n, _)| n == w) {
                Some((_, k)) => *k += 1,
                None => others.push((w.clone(), 1)),
            }
        }
        let _ = writeln!(
            md,
            "\nLeaving one number out at a time and refitting, {} stays first in {} of {} cases{}.\n",
            cell(&winner),
            scope.robust(),
            scope.rows.len(),
            if others.is_empty() {
                String::new()
            } else {
                format!(
                    "; otherwise {}",
                    others
                        .iter()
                        .map(|(n, k)| format!("{} ({k})", cell(n)))
                        .collect::<Vec<_>>()
                        .join(", ")
                )
            }
        );
    }
    md
}

/// The full table of paper, as stated and hypothesis side by side, from
/// machine runs.
pub fn side_by_side(fit: &Fit, stated: &[Compared], hypothesis: &[Compared]) -> String {
    let mut md = String::new();
    let label = cell(&fit.label());
    let mut table = Table::new([
        "quantity",
        "paper",
        "as stated",
        "misfit",
        label.as_str(),
        "misfit",
    ]);
    for (s, h) in stated.iter().zip(hypothesis) {
        table.row([
            format!("{}: {}", s.number.condition.key(), cell(s.number.what)),
            cell(s.number.paper),
            value(s.answer.value),
            misfit_text(s),
            value(h.answer.value),
            misfit_text(h),
        ]);
    }
    md += &table.markdown();
    let rms = |rows: &[Compared]| super::rms(rows.iter().filter_map(Compared::misfit));
    let _ = writeln!(
        md,
        "\nBy machine runs: misfit {} as stated, {} with the hypothesis.\n",
        show(rms(stated), Quantity::Coarse),
        show(rms(hypothesis), Quantity::Coarse)
    );
    md
}

/// How much of the misfit a residual the reading of curves could leave:
/// an assumption, stated in the report (a 1960 operator read an optimum or
/// a reduction off a curve through a few points to about 10 %).
pub const READING_NOISE: f64 = 10.0;

/// The conclusion: which hypothesis the numbers support, and how strongly.
pub fn conclusion(scopes: &[Scope]) -> String {
    let mut md = String::new();
    let Some(both) = scopes.iter().find(|s| s.conditions.len() == 2) else {
        return md;
    };
    let singles: Vec<&Scope> = scopes.iter().filter(|s| s.conditions.len() == 1).collect();
    let Some(best) = both.best() else {
        let _ = writeln!(
            md,
            "No hypothesis moves any number; the search has nothing to say."
        );
        return md;
    };
    let share = best.misfit / both.stated_misfit;
    let runner = both.runner_up();
    let robust = both.robust() as f64 / both.rows.len().max(1) as f64;
    // Whether one element is in the winner and in every condition's own.
    let agree = best.elements.iter().any(|e| {
        singles
            .iter()
            .all(|s| s.best().is_some_and(|b| b.elements.contains(e)))
    });
    let _ = writeln!(
        md,
        "Across both flight conditions, with one factor for the shared patch, the best hypothesis is **{}**: it lowers the misfit from {} to {} ({} % of it){}. {} Leaving one number out keeps it first in {} of {} cases. {}",
        best.label(),
        show(both.stated_misfit, Quantity::Coarse),
        show(best.misfit, Quantity::Coarse),
        show(100.0 * share, Quantity::Coarse),
        runner.map_or(String::new(), |r| format!(
            "; the best hypothesis that changes other elements, {}, reaches {}",
            r.label(),
            show(r.misfit, Quantity::Coarse)
        )),
        singles
            .iter()
            .filter_map(|s| s.best().map(|b| format!(
                "Alone, {} is best explained by {} ({} against {} as stated).",
                scope_name(s),
                b.label(),
                show(b.misfit, Quantity::Coarse),
                show(s.stated_misfit, Quantity::Coarse)
            )))
            .collect::<Vec<_>>()
            .join(" "),
        both.robust(),
        both.rows.len(),
        if agree {
            "Each condition's own winner changes an element of it too."
        } else {
            "No element is in both conditions' own winners and in it."
        }
    );
    let clear_of_runner = runner.is_none_or(|r| r.misfit >= 1.25 * best.misfit);
    let verdict = if best.misfit <= READING_NOISE {
        if share <= 0.5 && clear_of_runner && robust >= 0.9 && agree {
            "strong: the hypothesis brings the paper's numbers within what reading curves could account for, no other comes close, and no single number decides it"
        } else {
            "moderate: the hypothesis brings the numbers within reading accuracy, but the ranking is not clear-cut"
        }
    } else if share <= 0.6 && robust >= 0.9 {
        "partial: the hypothesis explains a large part of the difference, but the residual misfit is more than reading curves could account for, so none of the changes tried explains the paper"
    } else {
        "weak: none of the hypotheses explains the paper; the residual misfit stays well above what reading curves could account for"
    };
    let _ = writeln!(
        md,
        "\nThe evidence is {verdict} (a residual misfit of {} is taken as what a 1960 reading of curves through a few points could leave; that figure is an assumption)..\n",
        show(READING_NOISE, Quantity::Tolerance)
    );
    md
}

/// The slips of the winners, by condition, as sentences.
pub fn slip_sentences<'a>(
    scopes: &[Scope],
    sheet_of: &dyn Fn(Condition) -> Option<&'a LoadedSheet>,
) -> String {
    let mut out = Vec::new();
    let mut near = Vec::new();
    for s in scopes {
        let Some(best) = s.best() else { continue };
        let Some(sheet) = sheet_of(s.conditions[0]) else {
            continue;
        };
        for text in slips(best, sheet, SLIP) {
            out.push(format!("{}: {text}.", scope_name(s)));
        }
        for text in slips(best, sheet, NEAR_SLIP) {
            near.push(format!("{}: {text}.", scope_name(s)));
        }
    }
    let kinds = "a decimal point, a gain-10 input, two digits swapped or one off by one, another pot's setting, a unit taken for another";
    if out.is_empty() {
        format!(
            "No winner's factor is within {} % of a recognisable slip ({kinds}).{}\n",
            show(100.0 * SLIP, Quantity::Tolerance),
            if near.is_empty() {
                String::new()
            } else {
                format!(
                    " Within {} %: {}",
                    show(100.0 * NEAR_SLIP, Quantity::Tolerance),
                    near.join(" ")
                )
            }
        )
    } else {
        format!("As slips: {}\n", out.join(" "))
    }
}

/// The condition's misfit kind name, for the method paragraph.
pub fn misfit_kinds() -> String {
    format!(
        "{} for reductions, {} of the paper's value otherwise",
        Misfit::Points.unit(),
        Misfit::Relative { floor: 0.0 }.unit()
    )
}

/// Cases of the two flight conditions.
pub fn cases<'a>(
    board: &'a LoadedBoard,
    cruise: &'a LoadedSheet,
    landing: &'a LoadedSheet,
) -> [Case<'a>; 2] {
    [
        Case {
            condition: Condition::Cruise,
            board,
            sheet: cruise,
        },
        Case {
            condition: Condition::Landing,
            board,
            sheet: landing,
        },
    ]
}

/// The section "What the 1960 machine computed": the search in each
/// condition and in both, the winners' tables by machine runs, the slips,
/// and the conclusion. `stated` are the machine's answers on the shipped
/// sheets (every number, in [`paper::NUMBERS`] order).
pub fn forensics(
    board: &LoadedBoard,
    cruise: &LoadedSheet,
    landing: &LoadedSheet,
    stated: &[Compared],
) -> Result<String, ForensicsError> {
    let cases = cases(board, cruise, landing);
    let scopes: Vec<Scope> = [&cases[..1], &cases[1..], &cases[..]]
        .par_iter()
        .map(|c| super::search(c, paper::NUMBERS))
        .collect::<Result<_, _>>()?;
    let sheet_of = |c: Condition| match c {
        Condition::Cruise => Some(cruise),
        Condition::Landing => Some(landing),
        Condition::Fig3 => None,
    };
    let mut md = String::new();
    let elements = scopes.first().map_or(0, |s| s.ranked.len() + s.inert.len());
    let _ = writeln!(
        md,
        "A hypothesis multiplies one element of the 1960 machine by a factor: a pot (one coefficient of the machine equations), a gain's scaling (its pot per unit), a parameter such as the elevator lag T, or a meter's reading (a slip in its pot, or in its variable's scale factor). The factor is fitted continuously between {} and {} (Brent's method over its logarithm, a pot kept at or below 1) to minimise the RMS misfit over every number of the table above that carries a value ({}), by the exact linear analysis (`src/paper/forensics/exact.rs`, checked against machine runs in the tests). The search is run for each condition alone and for both at once with one factor, since the 1960 patch was shared; then up to {} changes of any class are stacked by forward selection. {} elements were tried in cruise. The Fig. 3 numbers do not depend on the airplane's machine and are not scored.\n",
        show(super::FACTOR_RANGE.0, Quantity::Tolerance),
        show(super::FACTOR_RANGE.1, Quantity::Tolerance),
        misfit_kinds(),
        super::stack::MAX_CHANGES,
        elements
    );
    for s in &scopes {
        let sheet = sheet_of(s.conditions[0]).unwrap_or(cruise);
        let _ = writeln!(md, "{}", ranking(s, sheet, 5));
    }
    // The winner across both conditions, by machine runs.
    for s in scopes.iter().filter(|s| s.conditions.len() == 2) {
        let Some(best) = s.best() else { continue };
        let mut stated_rows = Vec::new();
        let mut hypothesis_rows = Vec::new();
        for c in &s.conditions {
            let Some(sheet) = sheet_of(*c) else { continue };
            let rows: Vec<PaperNumber> = s
                .rows
                .iter()
                .filter(|n| n.condition == *c)
                .copied()
                .collect();
            let changes: Vec<(Element, f64)> = best
                .elements
                .iter()
                .cloned()
                .zip(best.factors.iter().copied())
                .collect();
            hypothesis_rows.extend(answer_all(board, sheet, &changes, &rows)?);
            stated_rows.extend(
                stated
                    .iter()
                    .filter(|x| x.number.condition == *c && x.number.scored())
                    .cloned(),
            );
        }
        let _ = writeln!(
            md,
            "The winner for {}, {}, beside the paper and the sheets as stated, by machine runs:\n",
            scope_name(s),
            best.label()
        );
        let _ = writeln!(md, "{}", side_by_side(best, &stated_rows, &hypothesis_rows));
    }
    let _ = writeln!(md, "{}", slip_sentences(&scopes, &sheet_of));
    let _ = writeln!(
        md,
        "{}",
        imperfection_hypotheses(board, cruise, landing, stated)?
    );
    let _ = writeln!(md, "{}", conclusion(&scopes));
    Ok(md)
}

/// The imperfection of the 1960 machine that changes its linear equations
/// (pot loading), taken whole as a hypothesis at its typical size with no
/// factor fitted: the misfit of every number by machine runs. (A segmented
/// squarer makes every run stage-wise and about seven times as long; its
/// effect on the headline numbers is in the imperfection study.)
fn imperfection_hypotheses(
    board: &LoadedBoard,
    cruise: &LoadedSheet,
    landing: &LoadedSheet,
    stated: &[Compared],
) -> Result<String, ForensicsError> {
    const KNOBS: [&str; 1] = ["pot loading"];
    let rms = |rows: &[&Compared]| super::rms(rows.iter().filter_map(|c| c.misfit()));
    let scored = |c: Condition| -> Vec<PaperNumber> {
        paper::of(c).filter(|n| n.scored()).copied().collect()
    };
    let knobs: Vec<(&str, crate::machine::profile::Profile)> =
        crate::study::imperfections::knobs(1)
            .into_iter()
            .filter(|(k, _)| KNOBS.contains(k))
            .collect();
    let rows: Vec<(String, Vec<Compared>)> = knobs
        .par_iter()
        .map(|(knob, profile)| {
            let mut out = Vec::new();
            for (c, sheet) in [(Condition::Cruise, cruise), (Condition::Landing, landing)] {
                let mut s = sheet.clone();
                s.sheet.machine_profile = Some(profile.clone());
                out.extend(answer_all(board, &s, &[], &scored(c))?);
            }
            Ok((knob.to_string(), out))
        })
        .collect::<Result<_, ForensicsError>>()?;
    let mut md = String::new();
    let _ = writeln!(
        md,
        "The 1960 machine's pot loading (section \"The 1960 machine's imperfections\" below), which changes every coefficient of its equations, taken as a hypothesis at its typical size with nothing fitted, by machine runs:\n"
    );
    fn of(rows: &[Compared], c: Option<Condition>) -> Vec<&Compared> {
        rows.iter()
            .filter(|x| x.number.scored() && c.is_none_or(|c| x.number.condition == c))
            .collect()
    }
    let misfits = |label: &str, r: &[Compared]| {
        [
            label.to_string(),
            show(rms(&of(r, Some(Condition::Cruise))), Quantity::Coarse),
            show(rms(&of(r, Some(Condition::Landing))), Quantity::Coarse),
            show(rms(&of(r, None)), Quantity::Coarse),
        ]
    };
    let mut table = Table::new(["imperfection", "cruise misfit", "landing misfit", "both"]);
    table.row(misfits("none (as stated)", stated));
    for (knob, r) in &rows {
        table.row(misfits(knob, r));
    }
    md += &table.markdown();
    Ok(md)
}
