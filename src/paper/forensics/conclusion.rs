//! The one conclusion of the report on what the 1960 machine computed: the
//! hypothesis classes ranked side by side for each condition and for both,
//! the stacked winner and what each of its changes moves, the numbers left
//! unexplained grouped by kind, every "not scored" row explained, and the
//! machine's imperfections (section 8) with their own misfits. Every
//! sentence is generated from the values computed.

use crate::paper::table::{Table, cell};
use crate::paper::{self, Condition, PaperNumber};
use crate::present::{Quantity, show};
use crate::study::imperfections::Study;

use super::class::Class;
use super::section::{Compared, READING_NOISE};
use super::stack::{self, Hypothesis};
use super::{Scope, rms};

fn scope_name(scope: &Scope) -> String {
    scope
        .conditions
        .iter()
        .map(|c| c.key())
        .collect::<Vec<_>>()
        .join(" and ")
}

/// The best single of `class` in `scope`, and the class's cross-validated
/// misfit with the choice among its changes re-made in each fold.
fn class_top(scope: &Scope, class: Class) -> Option<(&Hypothesis, f64, usize)> {
    let of: Vec<&Hypothesis> = scope
        .singles
        .iter()
        .filter(|h| h.changes[0].class == class)
        .collect();
    let best = of.first()?;
    let samples: Vec<&[Option<f64>]> = of
        .iter()
        .flat_map(|h| h.samples.iter().map(Vec::as_slice))
        .collect();
    Some((
        best,
        stack::cross_validated(&scope.rows, &samples),
        of.len(),
    ))
}

/// The table of the classes side by side, one row per scope and class.
pub fn classes(scopes: &[Scope]) -> String {
    let mut table = Table::new([
        "scope",
        "class",
        "parameters",
        "best change",
        "misfit",
        "its CV misfit",
        "class CV misfit",
        "changes tried",
    ]);
    for s in scopes {
        table.row([
            scope_name(s),
            "none (as stated)".into(),
            "0".into(),
            "—".into(),
            show(s.stated_misfit, Quantity::Coarse),
            show(s.stated_misfit, Quantity::Coarse),
            show(s.stated_misfit, Quantity::Coarse),
            "0".into(),
        ]);
        for class in Class::ALL {
            let Some((h, class_cv, n)) = class_top(s, class) else {
                continue;
            };
            table.row([
                scope_name(s),
                class.name().into(),
                h.parameters().to_string(),
                format!(
                    "{}{}",
                    cell(&h.label()),
                    if h.at_bound {
                        " (on its range's end)"
                    } else {
                        ""
                    }
                ),
                show(h.misfit, Quantity::Coarse),
                show(h.cv, Quantity::Coarse),
                show(class_cv, Quantity::Coarse),
                n.to_string(),
            ]);
        }
    }
    format!(
        "The classes side by side (misfit: in-sample RMS; its CV misfit: leave-one-out, each number predicted by the change's own fit refitted without it; class CV misfit: the same with the choice among the class's changes re-made in each fold, so a class of many options pays for them):\n\n{}",
        table.markdown()
    )
}

fn row_label(n: &PaperNumber) -> String {
    format!("{}: {}", n.condition.key(), n.what)
}

/// The forward selection of each scope: each step, its misfits, whether it
/// was kept, and which numbers its change moves.
pub fn stacking(scopes: &[Scope]) -> String {
    let mut table = Table::new([
        "scope",
        "step",
        "hypothesis",
        "parameters",
        "misfit",
        "step CV misfit",
        "kept",
        "numbers moved toward the paper",
        "away",
    ]);
    for s in scopes {
        let mut before = s.stated.clone();
        for (i, st) in s.stack.steps.iter().enumerate() {
            let (toward, away) = stack::moved(&s.rows, &before, &st.hypothesis.values);
            let names = |ix: &[usize]| {
                if ix.is_empty() {
                    "none".to_string()
                } else {
                    cell(
                        &ix.iter()
                            .map(|&i| row_label(&s.rows[i]))
                            .collect::<Vec<_>>()
                            .join("; "),
                    )
                }
            };
            table.row([
                scope_name(s),
                (i + 1).to_string(),
                cell(&st.hypothesis.label()),
                st.hypothesis.parameters().to_string(),
                show(st.hypothesis.misfit, Quantity::Coarse),
                show(st.cv, Quantity::Coarse),
                if st.kept { "yes" } else { "no" }.into(),
                names(&toward),
                names(&away),
            ]);
            before = st.hypothesis.values.clone();
        }
    }
    format!(
        "Stacking by forward selection, up to {} changes: each step adds the change of any class (tried on the {} elements of the best single changes, an imperfection of the machine counting as one; once an imperfection is kept, only the other imperfections among them) whose stack has the least CV misfit, refits all its parameters together, and is kept only where its step CV misfit (the choice of the change re-made with each number left out) is below the level before (for the first step, the misfit as stated). The numbers moved are those whose misfit the step's change lowers or raises by more than a unit:\n\n{}",
        stack::MAX_CHANGES,
        stack::STACKED_ELEMENTS,
        table.markdown()
    )
}

/// The numbers more than [`READING_NOISE`] from the paper after `winner`,
/// grouped by condition and kind of query.
pub fn unexplained(scope: &Scope, values: &[Option<f64>]) -> String {
    let misfits = super::misfits(&scope.rows, values);
    let mut groups: Vec<(String, Vec<String>)> = Vec::new();
    for (n, d) in scope.rows.iter().zip(&misfits) {
        if d.abs() <= READING_NOISE {
            continue;
        }
        let key = format!("{} {}", n.condition.key(), n.query.kind());
        let item = format!(
            "{} ({} {})",
            n.what,
            crate::present::signed(*d, Quantity::Coarse),
            n.query.misfit().unit()
        );
        match groups.iter_mut().find(|g| g.0 == key) {
            Some(g) => g.1.push(item),
            None => groups.push((key, vec![item])),
        }
    }
    if groups.is_empty() {
        return format!(
            "After the winner every number is within {} of the paper.",
            show(READING_NOISE, Quantity::Tolerance)
        );
    }
    groups.sort_by_key(|g| std::cmp::Reverse(g.1.len()));
    format!(
        "After the winner {} of {} numbers stay more than {} from the paper, by kind: {}.",
        groups.iter().map(|g| g.1.len()).sum::<usize>(),
        scope.rows.len(),
        show(READING_NOISE, Quantity::Tolerance),
        groups
            .iter()
            .map(|(k, items)| format!("{k} ({}: {})", items.len(), items.join("; ")))
            .collect::<Vec<_>>()
            .join("; ")
    )
}

/// The paper's `a–b` range, if its words are one.
fn range_of(words: &str) -> Option<(f64, f64)> {
    let (a, b) = words.split_once('–')?;
    Some((a.trim().parse().ok()?, b.trim().parse().ok()?))
}

/// A meter's weight in a condition's first criterion, with the scale
/// factors that weight may undo: the metered variable's and that of the
/// variable metered with weight 1 (the objective's).
#[derive(Debug, Clone)]
pub struct MeterWeight {
    /// The condition.
    pub condition: Condition,
    /// The meter.
    pub meter: String,
    /// The criterion's name (`R`) and its machine weight on the meter.
    pub criterion: (String, f64),
    /// The metered variable and its volts per unit.
    pub variable: (String, f64),
    /// The variable metered with weight 1 and its volts per unit.
    pub reference: (String, f64),
}

/// What a machine reading of a meter the criterion weighs other than 1
/// says when weighted: the weighted value beside the paper's range, and
/// whether the weight is the squared ratio of the scale factors (the meter
/// read at the reference variable's scale).
fn weighted(c: &Compared, weights: &[MeterWeight]) -> Option<String> {
    let paper::Query::Reading {
        meter,
        physical: false,
        ..
    } = c.number.query
    else {
        return None;
    };
    let w = weights
        .iter()
        .find(|w| w.condition == c.number.condition && w.meter == meter)?;
    let (name, weight) = (&w.criterion.0, w.criterion.1);
    if (weight - 1.0).abs() < 1e-12 {
        return None;
    }
    let v = c.answer.value? * weight;
    let (a, b) = range_of(c.number.paper)?;
    let ratio = (w.reference.1 / w.variable.1).powi(2);
    let why = if (ratio / weight - 1.0).abs() < 1e-9 {
        format!(
            " = ({}/{})², the squared ratio of the scale factors of {} and {} (V per unit) on the sheet, so the weighted reading is {} read at {}'s scale factor",
            show(w.reference.1.abs(), Quantity::Figure),
            show(w.variable.1.abs(), Quantity::Figure),
            w.reference.0,
            w.variable.0,
            w.variable.0,
            w.reference.0
        )
    } else {
        String::new()
    };
    let unweighted = c.answer.value.is_some_and(|u| (a..=b).contains(&u));
    let verdict = match ((a..=b).contains(&v), unweighted) {
        (true, false) => format!(
            "inside the paper's {a}–{b}: the paper's range fits the term {} adds to {name}, not ∫e² dτ at {} V per unit",
            w.variable.0,
            show(w.variable.1.abs(), Quantity::Figure)
        ),
        (true, true) => format!(
            "inside the paper's {a}–{b} as the reading itself is, so the range cannot tell the two apart"
        ),
        (false, true) => format!(
            "outside the paper's {a}–{b}, which fits the reading itself, not the weighted term"
        ),
        (false, false) => format!("outside the paper's {a}–{b} as the reading itself is"),
    };
    Some(format!(
        " {name} weighs this meter by {}{why}; weighted, the reading as stated is {}, {verdict}.",
        show(weight, Quantity::Figure),
        show(v, Quantity::Figure)
    ))
}

/// Every row not scored: why, and what it would say if it were (as stated
/// and, for a flight condition, with the winner: `winner_rows`); a reading
/// of a meter the criterion weighs is also given weighted (`weights`).
pub fn not_scored(
    stated: &[Compared],
    winner_rows: &[Compared],
    weights: &[MeterWeight],
) -> String {
    let mut out = Vec::new();
    for c in stated.iter().filter(|c| !c.number.scored()) {
        let why = if c.number.condition == Condition::Fig3 {
            "belongs to the check of Etkin's theorem (Fig. 3), which does not run on the airplane's machine, so no hypothesis about that machine can move it".to_string()
        } else {
            format!(
                "the paper gives no number tied to a setting (\"{}\")",
                c.number.paper
            )
        };
        let at = |v: Option<f64>| -> String {
            let Some(v) = v else {
                return "no value".into();
            };
            let shown = show(v, Quantity::Figure);
            match range_of(c.number.paper) {
                Some((a, b)) if v < a || v > b => {
                    format!(
                        "{shown}, outside the paper's {a}–{b} ({} times its top)",
                        show(v / b, Quantity::Coarse)
                    )
                }
                Some(_) => format!("{shown}, inside the paper's range"),
                None => shown,
            }
        };
        let with = winner_rows
            .iter()
            .find(|w| w.number == c.number)
            .map_or(String::new(), |w| {
                format!("; with the winner, {}", at(w.answer.value))
            });
        out.push(format!(
            "- {}: {}: {why}. As stated the emulator gives {}{with}.{}",
            c.number.section,
            row_label(&c.number),
            at(c.answer.value),
            weighted(c, weights).unwrap_or_default()
        ));
    }
    format!("Not scored:\n\n{}\n", out.join("\n"))
}

/// Section 8's imperfections, each alone at its typical size, on the
/// paper's best-gain reduction: the value and its own misfit (points), beside
/// the winner's misfit on the same row (`winner`, by condition); then the
/// imperfection class of the search on every number: each fitted knob at
/// its typical size and at its best size, in-sample and CV, beside the
/// winner.
pub fn imperfections(
    studies: &[Study],
    winner: &[(Condition, f64, f64)],
    scopes: &[Scope],
) -> String {
    let mut out = Vec::new();
    for (st, (c, paper, won)) in studies.iter().zip(winner) {
        let Some(ideal) = st.ideal[3] else { continue };
        let mut rows: Vec<(f64, String)> = st
            .rows
            .iter()
            .filter_map(|r| {
                let v = r.values[3]?;
                Some((
                    v - paper,
                    format!(
                        "{} {} % ({} pp)",
                        r.knob,
                        show(v, Quantity::Coarse),
                        crate::present::signed(v - paper, Quantity::Coarse)
                    ),
                ))
            })
            .collect();
        rows.sort_by(|a, b| a.0.abs().total_cmp(&b.0.abs()));
        out.push(format!(
            "{}: the ideal machine's reduction of the sheet's first criterion at the paper's best gains is {} % against the paper's {} ({} pp); with the stacked winner (machine runs, no imperfection) the misfit is {} pp; each imperfection alone on the sheets as stated (closest to the paper first): {}.",
            c.key(),
            show(ideal, Quantity::Coarse),
            show(*paper, Quantity::Coarse),
            crate::present::signed(ideal - paper, Quantity::Coarse),
            crate::present::signed(*won, Quantity::Coarse),
            rows.into_iter().map(|r| r.1).collect::<Vec<_>>().join("; ")
        ));
    }
    format!(
        "The 1960 machine's imperfections (section \"The 1960 machine's imperfections\"), on the one number they are all measured on, the reduction at the paper's best gains: {}\n\n{}",
        out.join(" "),
        imperfection_class(scopes)
    )
}

/// The imperfection class on every number, scope by scope: each knob at
/// its typical size and at its best size, beside the scope's winner.
fn imperfection_class(scopes: &[Scope]) -> String {
    let mut table = Table::new([
        "scope",
        "imperfection",
        "at its typical size: misfit",
        "best size",
        "misfit",
        "CV misfit (size re-chosen per fold)",
        "the scope's stacked winner: CV misfit",
    ]);
    let mut closest: Vec<String> = Vec::new();
    for s in scopes {
        let winner_cv = s.stack.kept().last().map_or(s.stated_misfit, |k| k.cv);
        let of = |knob: &str, fitted: bool| {
            s.singles.iter().find(|h| {
                let c = &h.changes[0];
                c.class == Class::Imperfection
                    && c.element.label().ends_with(knob)
                    && (c.parameters() == 1) == fitted
            })
        };
        let mut best: Option<(&str, f64)> = None;
        for (knob, _) in crate::study::imperfections::FITTED {
            let (Some(t), Some(f)) = (of(knob, false), of(knob, true)) else {
                continue;
            };
            if best.is_none_or(|b| f.cv < b.1) {
                best = Some((knob, f.cv));
            }
            table.row([
                scope_name(s),
                knob.to_string(),
                show(t.misfit, Quantity::Coarse),
                cell(f.changes[0].what.as_deref().unwrap_or("")),
                show(f.misfit, Quantity::Coarse),
                show(f.cv, Quantity::Coarse),
                show(winner_cv, Quantity::Coarse),
            ]);
        }
        if let Some((knob, cv)) = best {
            closest.push(format!(
                "{}: the best imperfection is the {knob} (CV {}, against {} as stated and {} for the stacked winner)",
                scope_name(s),
                show(cv, Quantity::Coarse),
                show(s.stated_misfit, Quantity::Coarse),
                show(winner_cv, Quantity::Coarse)
            ));
        }
    }
    format!(
        "The same imperfections as hypotheses of their own class, scored on every number like the other classes (pot loading and the summers' gain by the exact analysis of the equations they change; squarers of diode segments, which feed only the meters, along the free motion sampled every two board steps through the segmented law; the search's tests check both against machine runs), each at its typical size (nothing fitted) and at the size among {} that fits best (one parameter). Integrator drift and the summers' offsets are not in the class: they are constant inputs that make every integral square grow without bound, so they give no reading at settling, and section 8 reads them at the ideal machine's settle time on its one row:\n\n{}\n{}.\n",
        crate::study::imperfections::FITTED
            .iter()
            .map(|(k, sizes)| format!(
                "{} for the {k}",
                sizes
                    .iter()
                    .map(|x| format!("{x}"))
                    .collect::<Vec<_>>()
                    .join(", ")
            ))
            .collect::<Vec<_>>()
            .join("; "),
        table.markdown(),
        closest.join("; ")
    )
}

/// The verdict on the both-condition winner: how much of the misfit it
/// removes, whether the per-condition winners share its first change, and
/// how strong the evidence is.
pub fn verdict(scopes: &[Scope]) -> String {
    let Some(both) = scopes.iter().find(|s| s.conditions.len() == 2) else {
        return String::new();
    };
    let Some(w) = both.stack.winner() else {
        return "No change of any class lowers the cross-validated misfit; the search has nothing to say.\n".into();
    };
    let level = both.stack.kept().last().map_or(w.cv, |s| s.cv);
    let share = level / both.stated_misfit;
    let first = &w.changes[0].element;
    let agree: Vec<String> = scopes
        .iter()
        .filter(|s| s.conditions.len() == 1)
        .filter_map(|s| {
            let win = s.stack.winner()?;
            Some(format!(
                "{} alone: {} (CV {})",
                scope_name(s),
                win.label(),
                show(
                    s.stack.kept().last().map_or(win.cv, |k| k.cv),
                    Quantity::Coarse
                )
            ))
        })
        .collect();
    let shared = scopes.iter().filter(|s| s.conditions.len() == 1).all(|s| {
        s.stack
            .winner()
            .is_some_and(|h| h.changes.iter().any(|c| &c.element == first))
    });
    let strength = if level <= READING_NOISE && shared {
        "strong: the winner brings the numbers it did not see within what reading curves could leave, and each condition alone picks the same element"
    } else if share <= 0.6 && shared {
        "partial: one element explains a large part of the difference in each condition and in both, but what remains is more than reading curves could leave"
    } else if share <= 0.6 {
        "partial and not consistent: the winner across both conditions explains a large part of the difference, but the conditions alone prefer other elements"
    } else {
        "weak: no stack of changes predicts the numbers it did not see much better than the sheets as stated"
    };
    format!(
        "Across both conditions the stacked winner is **{}** ({} fitted parameter{}): misfit {} in-sample and {} cross-validated, against {} as stated ({} % of it). {}. The evidence is {strength} (a residual of {} is taken as what a 1960 reading of curves through a few points could leave; that figure is an assumption).\n",
        w.label(),
        w.parameters(),
        if w.parameters() == 1 { "" } else { "s" },
        show(w.misfit, Quantity::Coarse),
        show(level, Quantity::Coarse),
        show(both.stated_misfit, Quantity::Coarse),
        show(100.0 * share, Quantity::Coarse),
        agree.join("; "),
        show(READING_NOISE, Quantity::Tolerance)
    )
}

/// The RMS misfit of the scored `rows`.
pub fn rms_of(rows: &[Compared]) -> f64 {
    rms(rows.iter().filter_map(Compared::misfit))
}
