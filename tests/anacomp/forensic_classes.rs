//! The hypothesis classes and their stacking (issue 17): changes of each
//! class planted in copies of the sheets (or the board, for a repatch)
//! built here by hand, "paper numbers" generated from the planted machine
//! by the exact analysis, and the search, run on the sheets as stated, must
//! name the planted class, element and setting; the winners' values by the
//! exact analysis must agree with machine runs.

use anacomp::machine::board::{self, LoadedBoard, LoadedSheet};
use anacomp::machine::components::ComponentSpec;
use anacomp::paper::forensics::class::{self, Change, Class};
use anacomp::paper::forensics::exact::Model;
use anacomp::paper::forensics::hypothesis::Element;
use anacomp::paper::forensics::machine::Machine;
use anacomp::paper::forensics::stack::{self, Hypothesis};
use anacomp::paper::forensics::{self, Case, Scope};
use anacomp::paper::{self, Condition, Evaluator, PaperNumber, Query};

use crate::helpers::root;

fn load() -> (LoadedBoard, LoadedSheet, LoadedSheet) {
    let dir = root().join("patchboards");
    (
        board::load_board(&dir.join("airplane.ron")).expect("board"),
        board::load_sheet(&dir.join("cruise.ron")).expect("cruise"),
        board::load_sheet(&dir.join("landing.ron")).expect("landing"),
    )
}

/// The scored numbers of `c` as `board` on `sheet` gives them by the exact
/// analysis (rows with no value dropped), each moved by `noise(i)` units of
/// its misfit (points, or per cent of the value).
fn planted(
    b: &LoadedBoard,
    s: &LoadedSheet,
    c: Condition,
    noise: &dyn Fn(usize) -> f64,
) -> Vec<PaperNumber> {
    let model = Model::new(b, s, Vec::new()).expect("model");
    let ev = model.at(&[]);
    paper::of(c)
        .filter(|n| n.scored())
        .filter_map(|n| {
            paper::answer(&n.query, &ev, c.quantity())
                .value
                .map(|v| (n, v))
        })
        .enumerate()
        .map(|(i, (n, v))| {
            let d = noise(i);
            let v = match n.query.misfit() {
                paper::Misfit::Points => v + d,
                paper::Misfit::Relative { .. } => v * (1.0 + d / 100.0),
            };
            PaperNumber {
                value: Some(v),
                ..*n
            }
        })
        .collect()
}

fn quiet(_: usize) -> f64 {
    0.0
}

fn case<'a>(condition: Condition, b: &'a LoadedBoard, s: &'a LoadedSheet) -> Case<'a> {
    Case {
        condition,
        board: b,
        sheet: s,
    }
}

/// The best single change of `class` in `scope`.
fn best_of(scope: &Scope, class: Class) -> &Hypothesis {
    scope
        .singles
        .iter()
        .find(|h| h.changes[0].class == class)
        .unwrap_or_else(|| panic!("no {class:?} hypothesis"))
}

/// The values of rows of `c` that need no optimum search (a few machine
/// runs each) by machine runs and by the exact analysis, with the winner's
/// changes applied; they must agree to 0.1 %.
fn machine_agrees(b: &LoadedBoard, s: &LoadedSheet, c: Condition, winner: &Hypothesis) {
    let (board, sheet, factors) = stack::applied(b, s, c, &winner.settings());
    let machine = Machine::new(&board, &sheet, &factors).expect("machine");
    let elements: Vec<Element> = factors.iter().map(|f| f.0.clone()).collect();
    let fs: Vec<f64> = factors.iter().map(|f| f.1).collect();
    let model = Model::new(&board, &sheet, elements).expect("model");
    let exact = model.at(&fs);
    let rows =
        paper::of(c).filter(|n| matches!(n.query, Query::Reduction { .. } | Query::Ratio { .. }));
    // Both evaluators finding no reading (an unstable setting) agree too;
    // three rows with a value are compared.
    let mut compared = 0;
    for n in rows {
        let m = paper::answer(&n.query, &machine, c.quantity()).value;
        let e = paper::answer(&n.query, &exact, c.quantity()).value;
        let (m, e) = match (m, e) {
            (None, None) => continue,
            (Some(m), Some(e)) => (m, e),
            _ => panic!("{}: machine {m:?}, exact {e:?}", n.what),
        };
        let scale = if n.query.misfit() == paper::Misfit::Points {
            100.0
        } else {
            e.abs()
        };
        assert!(
            (m - e).abs() <= 1e-3 * scale,
            "{}: machine {m}, exact {e} ({})",
            n.what,
            winner.label()
        );
        compared += 1;
        if compared == 3 {
            break;
        }
    }
    assert!(compared > 0, "no row with a value ({})", winner.label());
}

#[test]
fn a_shared_absolute_setting_is_recovered_as_such_and_beats_a_factor() {
    // The elevator lag set to 2 airsecs on both sheets (0.2 and 0.5 of
    // the stated 10 and 4): no one factor makes both.
    let (b, cruise, landing) = load();
    let mut numbers = Vec::new();
    for (c, s) in [(Condition::Cruise, &cruise), (Condition::Landing, &landing)] {
        let mut slipped = s.clone();
        slipped.sheet.parameters.get_mut("T").expect("T").value = 2.0;
        numbers.extend(planted(&b, &slipped, c, &quiet));
    }
    let cases = [
        case(Condition::Cruise, &b, &cruise),
        case(Condition::Landing, &b, &landing),
    ];
    let scope = forensics::search(&cases, &numbers).expect("search");
    let best = &scope.singles[0];
    assert_eq!(best.changes[0].class, Class::Absolute, "{}", best.label());
    assert_eq!(best.changes[0].element, Element::Parameter("T".into()));
    assert!(
        (best.params[0] / 2.0 - 1.0).abs() < 0.01,
        "{}",
        best.label()
    );
    let factor = best_of(&scope, Class::Factor);
    assert!(
        best.cv < 0.1 * factor.cv && best.misfit < 0.1 * factor.misfit,
        "absolute {} / {}, factor {} / {}",
        best.misfit,
        best.cv,
        factor.misfit,
        factor.cv
    );
    let winner = scope.stack.winner().expect("a winner");
    assert_eq!(winner.changes[0].class, Class::Absolute);
    machine_agrees(&b, &cruise, Condition::Cruise, winner);
    machine_agrees(&b, &landing, Condition::Landing, winner);
}

#[test]
fn a_setting_past_a_pots_limit_is_recovered_as_a_repatch() {
    // Landing's P_AQ (1.0, into gain-1 input 2 of S_A) wanted at 2.5:
    // patched by hand as 0.25 into that input turned to gain 10.
    let (b, _, landing) = load();
    let mut repatched = b.clone();
    for comp in &mut repatched.file.components {
        if let ComponentSpec::Summer(s) = comp
            && s.name == "S_A"
        {
            assert_eq!(s.inputs[1], 1);
            s.inputs[1] = 10;
        }
    }
    let mut sheet = landing.clone();
    *sheet.sheet.pots.get_mut("P_AQ").expect("P_AQ") = 0.25;
    let numbers = planted(&repatched, &sheet, Condition::Landing, &quiet);
    let cases = [case(Condition::Landing, &b, &landing)];
    let scope = forensics::search(&cases, &numbers).expect("search");
    let best = &scope.singles[0];
    assert_eq!(best.changes[0].class, Class::Repatch, "{}", best.label());
    assert_eq!(best.changes[0].element, Element::Pot("P_AQ".into()));
    assert!(
        (best.params[0] / 2.5 - 1.0).abs() < 0.01,
        "{}",
        best.label()
    );
    assert!(
        best.label().contains("patched as 0.25") && best.label().contains("S_A.in2"),
        "{}",
        best.label()
    );
    assert!(best.misfit < 0.02 * scope.stated_misfit, "{}", best.misfit);
    machine_agrees(&b, &landing, Condition::Landing, best);
}

/// The coefficient ratio a change makes on its element in `c` at `x`: its
/// factor, times the gain ratio of a rewired input (not a repatch's, which
/// sets the pot to a tenth).
fn effective(b: &LoadedBoard, change: &Change, c: Condition, x: f64) -> f64 {
    let f = change.factor(c, x).unwrap_or(1.0);
    match (&change.rewire, &change.element) {
        (Some(r), Element::Pot(p)) if !change.tenth => {
            let (_, _, gain) = class::input_of(b, p).expect("an input");
            f * f64::from(r.gain) / f64::from(gain)
        }
        _ => f,
    }
}

#[test]
fn two_slips_are_recovered_by_stacking_and_a_third_change_fitting_noise_is_rejected() {
    // Cruise with the elevator lag's 10 airsecs set as 1 and P_AE's 0.0441
    // set ten times too large (decimal points), the numbers then moved by
    // a deterministic "reading noise" of up to 1.5 units.
    let (b, cruise, _) = load();
    let mut slipped = cruise.clone();
    slipped.sheet.parameters.get_mut("T").expect("T").value = 1.0;
    *slipped.sheet.pots.get_mut("P_AE").expect("P_AE") *= 10.0;
    let noise = |i: usize| 1.5 * (2.3 * i as f64 + 0.7).sin();
    let numbers = planted(&b, &slipped, Condition::Cruise, &noise);
    let cases = [case(Condition::Cruise, &b, &cruise)];
    let scope = forensics::search(&cases, &numbers).expect("search");
    let steps = &scope.stack.steps;
    let labels: Vec<String> = steps.iter().map(|s| s.hypothesis.label()).collect();
    assert_eq!(steps.len(), 3, "{labels:?}");
    let two = &steps[1].hypothesis;
    assert!(steps[0].kept && steps[1].kept, "{labels:?}");
    let mut found: Vec<(Element, f64)> = two
        .changes
        .iter()
        .zip(&two.params)
        .map(|(c, x)| (c.element.clone(), effective(&b, c, Condition::Cruise, *x)))
        .collect();
    found.sort_by(|a, b| a.0.cmp(&b.0));
    let want = [
        (Element::Parameter("T".into()), 0.1),
        (Element::Pot("P_AE".into()), 10.0),
    ];
    let mut want = want.to_vec();
    want.sort_by(|a, b| a.0.cmp(&b.0));
    for ((e, f), (we, wf)) in found.iter().zip(&want) {
        assert_eq!(e, we, "{labels:?}");
        assert!((f / wf - 1.0).abs() < 0.01, "{labels:?}");
    }
    // The third change fits some of the noise in-sample, but predicts
    // the numbers it did not see worse.
    assert!(steps[2].hypothesis.misfit < two.misfit, "{labels:?}");
    assert!(!steps[2].kept && steps[2].cv >= steps[1].cv, "{labels:?}");
    assert_eq!(
        scope.stack.winner().map(Hypothesis::label),
        Some(two.label())
    );
    machine_agrees(&b, &cruise, Condition::Cruise, two);
}

/// `sheet` with squarers of `n` diode segments.
fn segmented(sheet: &LoadedSheet, n: u32) -> LoadedSheet {
    let mut s = sheet.clone();
    s.sheet.machine_profile = Some(anacomp::machine::profile::Profile {
        squarer_segments: Some(n),
        ..Default::default()
    });
    s
}

#[test]
fn squarers_of_diode_segments_followed_along_the_motion_agree_with_machine_runs() {
    // The exact evaluator follows segmented squarers along the free motion;
    // the machine runs them stage-wise through the squarer component.
    let (b, cruise, landing) = load();
    for (c, s) in [(Condition::Cruise, &cruise), (Condition::Landing, &landing)] {
        let sheet = segmented(s, 14);
        let machine = Machine::new(&b, &sheet, &[]).expect("machine");
        let model = Model::new(&b, &sheet, Vec::new()).expect("model");
        let exact = model.at(&[]);
        let ideal_model = Model::new(&b, s, Vec::new()).expect("model");
        let ideal = ideal_model.at(&[]);
        for k in [[0.0; 4], [0.3, 0.25, 170.0, 0.0]] {
            let (m, e, i) = (machine.point(&k), exact.point(&k), ideal.point(&k));
            for ((mm, em), im) in m.meters.iter().zip(&e.meters).zip(&i.meters) {
                assert!(
                    (mm.1 - em.1).abs() <= 1e-4 * em.1.abs() + 1e-12,
                    "{c:?} {k:?} {}: machine {}, along the motion {}",
                    mm.0,
                    mm.1,
                    em.1
                );
                // And the segments matter: the ideal squarer reads otherwise
                // (a meter whose signal is 0 at K = 0, e_η, reads 0 on both).
                assert!(
                    im.1 == 0.0 && em.1 == 0.0 || (im.1 / em.1 - 1.0).abs() > 1e-3,
                    "{}",
                    mm.0
                );
            }
        }
    }
}

#[test]
fn squarers_of_n_segments_planted_in_machine_runs_are_recovered_as_the_imperfection_class_winner() {
    // The paper's cruise numbers made by machine runs of squarers of 14
    // segments (not the typical 10): the imperfection class must name the
    // squarers and 14, with one parameter fitted.
    let (b, cruise, _) = load();
    let sheet = segmented(&cruise, 14);
    let machine = Machine::new(&b, &sheet, &[]).expect("machine");
    let numbers: Vec<PaperNumber> = paper::of(Condition::Cruise)
        .filter(|n| n.scored())
        .filter_map(|n| {
            let v = paper::answer(&n.query, &machine, Condition::Cruise.quantity()).value?;
            Some(PaperNumber {
                value: Some(v),
                ..*n
            })
        })
        .collect();
    let cases = [case(Condition::Cruise, &b, &cruise)];
    let scope = forensics::search(&cases, &numbers).expect("search");
    let best = best_of(&scope, Class::Imperfection);
    let change = &best.changes[0];
    assert_eq!(
        change.element,
        Element::Imperfection("squarer segments".into()),
        "{}",
        best.label()
    );
    assert_eq!(change.per_condition[0].2, 14.0, "{}", best.label());
    assert_eq!(best.parameters(), 1, "{}", best.label());
    assert!(
        best.misfit < 0.05 * scope.stated_misfit,
        "{}: {} against {} as stated",
        best.label(),
        best.misfit,
        scope.stated_misfit
    );
    assert_eq!(
        scope.singles[0].label(),
        best.label(),
        "the planted imperfection should beat every other class"
    );
}
