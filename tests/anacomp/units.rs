//! Units as the user reads them: one composition (`present::unit`) for
//! every combined unit, so a run, its readings CSV, a sweep and the charts
//! spell a unit alike.

use anacomp::machine::board;
use anacomp::machine::bookkeeping;
use anacomp::machine::compiler::{self, Settings};
use anacomp::machine::engine;
use anacomp::present::plots;
use anacomp::present::record::{Kind, Record};
use anacomp::present::render;
use anacomp::present::{labelled, unit, volts_per};
use anacomp::study::Evaluation;
use anacomp::study::outcome::{Detail, Outcome, Status};

use crate::helpers::root;

#[test]
fn products_are_dotted_and_powers_superscript() {
    assert_eq!(unit(&[("rad", 2), ("airsec", 1)]), "rad²·airsec");
    assert_eq!(unit(&[("g", 2)]), "g²");
    assert_eq!(unit(&[("V", 2), ("macsec", 1)]), "V²·macsec");
    assert_eq!(unit(&[("s", 12)]), "s¹²");
    // An exponent already written multiplies, in either notation.
    assert_eq!(unit(&[("s²", 2)]), "s⁴");
    assert_eq!(unit(&[("s^2", 1)]), "s²");
}

#[test]
fn quotients_are_parenthesised_under_a_power_in_a_product_and_as_divisors() {
    assert_eq!(unit(&[("rad/s", 2)]), "(rad/s)²");
    assert_eq!(unit(&[("rad/s", 2), ("airsec", 1)]), "(rad/s)²·airsec");
    assert_eq!(unit(&[("V", 1), ("rad/s", -1)]), "V/(rad/s)");
    assert_eq!(unit(&[("rad", 1), ("rad/airsec", -1)]), "rad/(rad/airsec)");
    assert_eq!(
        unit(&[("rad", 1), ("rad/airsec²", -1)]),
        "rad/(rad/airsec²)"
    );
    assert_eq!(unit(&[("rad/s", 1), ("airsec", -1)]), "(rad/s)/airsec");
    assert_eq!(unit(&[("V", 1), ("rad/s", -2)]), "V/(rad/s)²");
    assert_eq!(unit(&[("rad", 1), ("g", -1), ("s", -1)]), "rad/(g·s)");
    assert_eq!(
        unit(&[("rad²", 1), ("rad/airsec", -1)]),
        "rad²/(rad/airsec)"
    );
    // A lone compound unit stands as written.
    assert_eq!(unit(&[("rad/(rad/airsec)", 1)]), "rad/(rad/airsec)");
}

#[test]
fn reciprocals_read_one_over_and_pure_numbers_are_one() {
    assert_eq!(unit(&[("s", -1)]), "1/s");
    assert_eq!(unit(&[("s", -2)]), "1/s²");
    assert_eq!(unit(&[("", 2), ("s", 1)]), "s");
    assert_eq!(unit(&[("", 2)]), "1");
    assert_eq!(unit(&[]), "1");
    assert_eq!(unit(&[("g", 0), ("rad", 1)]), "rad");
    assert_eq!(volts_per("g"), "V/g");
    assert_eq!(volts_per("rad/s"), "V/(rad/s)");
    assert_eq!(volts_per(""), "V/unit");
}

#[test]
fn labels_never_double_their_parentheses() {
    assert_eq!(labelled("mean square of n", "g²"), "mean square of n (g²)");
    assert_eq!(
        labelled("mean square of q", "(rad/s)²"),
        "mean square of q in (rad/s)²"
    );
    assert_eq!(labelled("mean square of x", "1"), "mean square of x");
    assert_eq!(labelled("K", ""), "K");
}

#[test]
fn run_readings_csv_sweep_and_charts_spell_the_airplanes_units_alike() {
    let b = board::load_board(&root().join("patchboards/airplane.ron")).unwrap();
    let s = board::load_sheet(&root().join("patchboards/cruise.ron")).unwrap();
    let p = compiler::compile(
        &b,
        &Settings {
            sheet: Some(&s),
            ..Settings::default()
        },
    )
    .unwrap();
    let run = engine::run(&p);
    let readings = bookkeeping::readings(&p, &run.meters);
    let q = readings.iter().find(|r| r.meter == "q2").unwrap();
    assert_eq!(q.result_unit, "(rad/s)²·airsec");
    assert!(
        q.factors
            .iter()
            .any(|f| f.what == "scale factor 10493.17943 V/(rad/s) on q (squared)"),
        "{:?}",
        q.factors
    );
    // The readings CSV carries the run's unit.
    let record = Record::of_run("cruise", &p, &run);
    let kept = record
        .quantities
        .iter()
        .find(|x| x.kind == Kind::IntegralSquare && x.name == "q2")
        .unwrap();
    assert_eq!(kept.unit, q.result_unit);
    // The strip chart's label and the sweep's axes.
    let chart = render::trace_chart(&p, &run.trace, String::new());
    assert!(
        chart
            .panels
            .iter()
            .any(|panel| panel.series[0].label == "INV_Q = 10493.17943 V/(rad/s) × q"),
        "{:?}",
        chart
            .panels
            .iter()
            .map(|x| &x.series[0].label)
            .collect::<Vec<_>>()
    );
    let k3 = p.setup.parameters.iter().find(|x| x.name == "K3").unwrap();
    assert_eq!(k3.unit, "rad/(rad/airsec)");
    let evals: Vec<Evaluation> = (0..3)
        .map(|_| Evaluation {
            sets: vec![],
            outcome: Outcome {
                status: Status::Settled,
                at: 0.0,
                detail: Detail::None,
            },
            mean_squares: vec![1.0, 2.0, 3.0],
            machine: vec![1.0, 2.0, 3.0],
            criteria: vec![bookkeeping::CriterionValue {
                name: "R".into(),
                machine: 1.0,
                physical: 1.0,
            }],
            measured: None,
        })
        .collect();
    let xs = [0.0, 1.0, 2.0];
    let sweep = plots::sweep_chart(&p, "K3", &k3.unit, &[("K3".into(), &xs, &evals)], "".into());
    assert_eq!(sweep.x_label, "K3 (rad/(rad/airsec))");
    let labels: Vec<&str> = sweep.panels.iter().map(|x| x.y_label.as_str()).collect();
    assert!(labels[0].starts_with("mean square of n (g²)"), "{labels:?}");
    assert!(
        labels[1].starts_with("mean square of q in (rad/s)²"),
        "{labels:?}"
    );
}
