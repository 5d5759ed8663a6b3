//! The forensic search recovers slips planted in a copy of the cruise
//! sheet: "paper numbers" are generated from the slipped copy, and the
//! search, run on the sheet as stated, must name the slipped element and
//! its factor to within 1 %.

use anacomp::machine::board::{self, LoadedBoard, LoadedSheet};
use anacomp::paper::forensics::exact::Model;
use anacomp::paper::forensics::hypothesis::{self, Element};
use anacomp::paper::forensics::{self, Case};
use anacomp::paper::{self, Condition, PaperNumber};

use crate::helpers::root;

fn cruise() -> (LoadedBoard, LoadedSheet) {
    let dir = root().join("patchboards");
    (
        board::load_board(&dir.join("airplane.ron")).expect("board"),
        board::load_sheet(&dir.join("cruise.ron")).expect("sheet"),
    )
}

/// The paper's cruise numbers as the machine with `element × factor` would
/// have given them (rows it gives no value for are dropped).
fn planted(b: &LoadedBoard, s: &LoadedSheet, element: Element, factor: f64) -> Vec<PaperNumber> {
    let model = Model::new(b, s, vec![element]).expect("model");
    let ev = model.at(&[factor]);
    paper::of(Condition::Cruise)
        .filter(|n| n.scored())
        .filter_map(|n| {
            let v = paper::answer(&n.query, &ev, n.condition.quantity()).value?;
            Some(PaperNumber {
                value: Some(v),
                ..*n
            })
        })
        .collect()
}

fn recovers(element: Element, factor: f64) -> forensics::Fit {
    let (b, s) = cruise();
    let numbers = planted(&b, &s, element.clone(), factor);
    assert!(numbers.len() >= 15, "{} numbers", numbers.len());
    let case = Case {
        condition: Condition::Cruise,
        board: &b,
        sheet: &s,
    };
    let scope = forensics::search(&[case], &numbers).expect("search");
    let best = scope.best().expect("a hypothesis").clone();
    assert_eq!(best.elements, vec![element], "winner: {}", best.label());
    assert!(
        (best.factors[0] / factor - 1.0).abs() < 0.01,
        "factor {} against the planted {factor}",
        best.factors[0]
    );
    assert!(
        best.misfit < 0.1 * scope.stated_misfit,
        "{} against {}",
        best.misfit,
        scope.stated_misfit
    );
    // Leaving any one number out does not change the winner.
    assert_eq!(scope.robust(), scope.rows.len());
    best
}

#[test]
fn the_search_recovers_a_pot_set_with_two_digits_swapped() {
    // P_QQ = 0.1205 set as 0.1025.
    let (_, s) = cruise();
    let nominal = s.sheet.pots["P_QQ"];
    let factor = 0.1025 / nominal;
    let best = recovers(Element::Pot("P_QQ".into()), factor);
    let slip = hypothesis::slip(&best.elements[0], nominal, best.factors[0], &[], 0.01);
    assert!(
        slip.as_deref()
            .is_some_and(|t| t.contains("digits swapped")),
        "{slip:?}"
    );
}

#[test]
fn the_search_recovers_a_named_parameter_off_by_a_factor() {
    // The elevator lag T set to 2.5 times its value.
    recovers(Element::Parameter("T".into()), 2.5);
}

#[test]
fn the_search_over_both_conditions_recovers_a_gain_scaling_slipped_in_the_shared_patch() {
    // K2's pot per unit three times too large on both sheets: the numbers
    // of both conditions come from the slipped machine.
    let dir = root().join("patchboards");
    let b = board::load_board(&dir.join("airplane.ron")).expect("board");
    let cruise = board::load_sheet(&dir.join("cruise.ron")).expect("cruise");
    let landing = board::load_sheet(&dir.join("landing.ron")).expect("landing");
    let element = Element::Gain("K2".into());
    let mut numbers = Vec::new();
    for (c, s) in [(Condition::Cruise, &cruise), (Condition::Landing, &landing)] {
        let model = Model::new(&b, s, vec![element.clone()]).expect("model");
        let ev = model.at(&[3.0]);
        numbers.extend(paper::of(c).filter(|n| n.scored()).filter_map(|n| {
            let v = paper::answer(&n.query, &ev, c.quantity()).value?;
            Some(PaperNumber {
                value: Some(v),
                ..*n
            })
        }));
    }
    let cases = [
        Case {
            condition: Condition::Cruise,
            board: &b,
            sheet: &cruise,
        },
        Case {
            condition: Condition::Landing,
            board: &b,
            sheet: &landing,
        },
    ];
    let scope = forensics::search(&cases, &numbers).expect("search");
    let best = scope.best().expect("a hypothesis");
    assert_eq!(best.elements, vec![element], "winner: {}", best.label());
    assert!(
        (best.factors[0] / 3.0 - 1.0).abs() < 0.01,
        "{}",
        best.label()
    );
    assert_eq!(best.conditions, vec![Condition::Cruise, Condition::Landing]);
}
