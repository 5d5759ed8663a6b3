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
pub fn side_by_side(label: &str, stated: &[Compared], hypothesis: &[Compared]) -> String {
    let mut md = String::new();
    let label = cell(label);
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
/// condition and in both, the classes side by side, the stacking, the
/// winner's table by machine runs, and the one conclusion
/// ([`super::conclusion`]). `stated` are the machine's answers on the
/// shipped sheets (every number, in [`paper::NUMBERS`] order); `studies`
/// the imperfection study of section 8.
pub fn forensics(
    board: &LoadedBoard,
    cruise: &LoadedSheet,
    landing: &LoadedSheet,
    stated: &[Compared],
    studies: &[crate::study::imperfections::Study],
) -> Result<String, ForensicsError> {
    let cases = cases(board, cruise, landing);
    let scopes: Vec<Scope> = [&cases[..1], &cases[1..], &cases[..]]
        .par_iter()
        .map(|c| super::search(c, paper::NUMBERS))
        .collect::<Result<_, _>>()?;
    let sheet_of = |c: Condition| {
        if c == Condition::Landing {
            landing
        } else {
            cruise
        }
    };
    let mut md = String::new();
    let elements = scopes.first().map_or(0, |s| s.ranked.len() + s.inert.len());
    let _ = writeln!(
        md,
        "A hypothesis changes the 1960 machine by one or more changes, each of a class with its own count of fitted parameters: a factor on one element (a pot, one coefficient of the machine equations; a gain's scaling, its pot per unit; a parameter such as the elevator lag T; a meter's reading), fitted between {} and {} with a pot kept at or below 1; one absolute setting of an element shared by both sheets (a pot's dial, a pot per unit, a parameter in the board's unit); a pot past its limit reached by patching it at a tenth into its amplifier's gain-1 input turned to gain 10; and a discrete slip with nothing fitted (a decimal point, a gain-1/gain-10 input swapped, two adjacent digits swapped, another pot's setting, a unit taken for another); and the 1960 machine's imperfections (pot loading, squarers of diode segments, the summers' DC gain), each at its typical size with nothing fitted or at the best of the sizes of its typical range. Each is fitted (Brent's method over the logarithm) to minimise the RMS misfit over every number of the table above that carries a value ({}), by the exact linear analysis (`src/paper/forensics/exact.rs`, checked against machine runs in the tests), for each condition alone and for both at once. {} elements were tried in cruise. The Fig. 3 numbers do not depend on the airplane's machine and are not scored.\n",
        show(super::FACTOR_RANGE.0, Quantity::Tolerance),
        show(super::FACTOR_RANGE.1, Quantity::Tolerance),
        misfit_kinds(),
        elements
    );
    let _ = writeln!(md, "The factors on one element in detail:\n");
    for s in &scopes {
        let _ = writeln!(md, "{}", ranking(s, sheet_of(s.conditions[0]), 5));
    }
    let _ = writeln!(md, "{}\n", super::conclusion::classes(&scopes));
    let _ = writeln!(md, "{}\n", super::conclusion::stacking(&scopes));
    md += &winner_section(board, &scopes, stated, studies, &sheet_of)?;
    let _ = writeln!(md, "{}", super::conclusion::verdict(&scopes));
    Ok(md)
}

/// The both-condition winner by machine runs beside the paper and the
/// sheets as stated; the numbers it leaves unexplained; the rows not
/// scored; section 8's imperfections beside it.
fn winner_section<'a>(
    board: &LoadedBoard,
    scopes: &[Scope],
    stated: &[Compared],
    studies: &[crate::study::imperfections::Study],
    sheet_of: &dyn Fn(Condition) -> &'a LoadedSheet,
) -> Result<String, ForensicsError> {
    let mut md = String::new();
    let Some(s) = scopes.iter().find(|s| s.conditions.len() == 2) else {
        return Ok(md);
    };
    let Some(best) = s.stack.winner() else {
        return Ok(md);
    };
    let (mut stated_rows, mut winner_rows, mut unscored) = (Vec::new(), Vec::new(), Vec::new());
    for c in &s.conditions {
        let (b, sheet, factors) = super::stack::applied(board, sheet_of(*c), *c, &best.settings());
        let rows: Vec<PaperNumber> = paper::of(*c).copied().collect();
        for r in answer_all(&b, &sheet, &factors, &rows)? {
            if r.number.scored() {
                winner_rows.push(r);
            } else {
                unscored.push(r);
            }
        }
        stated_rows.extend(
            stated
                .iter()
                .filter(|x| x.number.condition == *c && x.number.scored())
                .cloned(),
        );
    }
    let _ = writeln!(
        md,
        "The stacked winner for {}, {}, beside the paper and the sheets as stated, by machine runs:\n",
        s.conditions
            .iter()
            .map(|c| c.key())
            .collect::<Vec<_>>()
            .join(" and "),
        cell(&best.label())
    );
    let _ = writeln!(
        md,
        "{}",
        side_by_side(&best.label(), &stated_rows, &winner_rows)
    );
    let values: Vec<Option<f64>> = winner_rows.iter().map(|r| r.answer.value).collect();
    let _ = writeln!(md, "{}\n", super::conclusion::unexplained(s, &values));
    let weights = meter_weights(board, &s.conditions, sheet_of)?;
    let _ = writeln!(
        md,
        "{}",
        super::conclusion::not_scored(stated, &unscored, &weights)
    );
    let best_rows = section8_rows(&s.conditions, &winner_rows, sheet_of);
    let _ = writeln!(
        md,
        "{}",
        super::conclusion::imperfections(studies, &best_rows, scopes)
    );
    Ok(md)
}

/// Each meter's machine weight in each condition's first criterion, with
/// the scale factors of its variable and of the variable metered with
/// weight 1, from the compiled sheet.
fn meter_weights<'a>(
    board: &LoadedBoard,
    conditions: &[Condition],
    sheet_of: &dyn Fn(Condition) -> &'a LoadedSheet,
) -> Result<Vec<super::conclusion::MeterWeight>, ForensicsError> {
    let mut out = Vec::new();
    for c in conditions {
        let sheet = sheet_of(*c);
        let p = crate::machine::compiler::compile(
            board,
            &crate::machine::compiler::Settings {
                sheet: Some(sheet),
                ..Default::default()
            },
        )?;
        let Some(criterion) = sheet.sheet.criteria.first() else {
            continue;
        };
        let variable = |m: &crate::machine::program::Meter| {
            let v = &p.variables[m.variable];
            (v.name.clone(), v.volts_per_unit)
        };
        let weight =
            |m: &crate::machine::program::Meter| criterion.machine_weights.get(&m.name).copied();
        let Some(reference) = p.meters.iter().find(|m| weight(m) == Some(1.0)) else {
            continue;
        };
        for m in &p.meters {
            if let Some(w) = weight(m) {
                out.push(super::conclusion::MeterWeight {
                    condition: *c,
                    meter: m.name.clone(),
                    criterion: (criterion.name.clone(), w),
                    variable: variable(m),
                    reference: variable(reference),
                });
            }
        }
    }
    Ok(out)
}

/// For each condition, the paper's value and the winner's misfit on the
/// row of section 8's quantity: the sheet's first criterion's reduction at
/// the paper's best gains from K = 0.
fn section8_rows<'a>(
    conditions: &[Condition],
    winner_rows: &[Compared],
    sheet_of: &dyn Fn(Condition) -> &'a LoadedSheet,
) -> Vec<(Condition, f64, f64)> {
    conditions
        .iter()
        .filter_map(|c| {
            let k = if *c == Condition::Landing {
                paper::LANDING_BEST
            } else {
                paper::CRUISE_BEST
            };
            // The row of section 8's quantity: the sheet's first criterion's
            // reduction at the paper's best gains from K = 0.
            let criterion = sheet_of(*c).sheet.criteria.first()?.name.clone();
            let r = winner_rows.iter().find(|r| match r.number.query {
                paper::Query::Reduction { at, from, of } => {
                    r.number.condition == *c
                        && at == k
                        && from == [0.0; 4]
                        && of.unwrap_or(c.quantity()) == criterion
                }
                _ => false,
            })?;
            Some((*c, r.number.value?, r.misfit()?))
        })
        .collect()
}
