//! The paper's numbers as data: every query kind checked on a case with a
//! known answer, by machine runs and by the exact evaluator; the exact
//! evaluator's interpolation checked against direct analysis and runs.

use std::path::Path;

use anacomp::analysis::linear::{self, LinearModel, Stability};
use anacomp::machine::board::{self, LoadedBoard, LoadedSheet};
use anacomp::machine::compiler::{self, Settings};
use anacomp::paper::forensics::exact::Model;
use anacomp::paper::forensics::hypothesis::{self, Element};
use anacomp::paper::forensics::machine::Machine;
use anacomp::paper::{self, Condition, Evaluator, Query};
use anacomp::study::sets_of;

use crate::helpers::root;

/// `y = x − K1·z` with `x = e^(−τ)`, `z = e^(−2τ)` (50 V per unit), so
/// `∫y² dτ = 1/2 − 2K1/3 + K1²/4`: a parabola in K1 with its vertex at
/// K1 = 4/3, where it is 1/18. K2–K4 set pots that feed nothing the meter
/// sees.
const PARABOLA: &str = r#"Board(
    title: "parabola in K1",
    machine: (reference: 100.0, step: 0.005, max_time: 200.0, settle_tolerance: 1e-12, settle_window: 5.0, record_interval: 0.1),
    time: (problem_per_macsec: 1.0, problem_unit: "s", real_seconds_per_macsec: 1.0),
    components: [
        Reference(name: "REF-", polarity: Minus),
        Pot(name: "P_XIC"),
        Integrator(name: "X", inputs: [1], ic: Wired),
        Pot(name: "P_X"),
        Pot(name: "P_ZIC"),
        Integrator(name: "Z", inputs: [10], ic: Wired),
        Pot(name: "P_Z"),
        Inverter(name: "NZ"),
        Pot(name: "P_K1"),
        Summer(name: "S_Y", inputs: [1, 10]),
        Squarer(name: "SQ"),
        Pot(name: "P_M"),
        Integrator(name: "M", inputs: [1]),
        Pot(name: "P_K2"),
        Pot(name: "P_K3"),
        Pot(name: "P_K4"),
        Summer(name: "S_IDLE", inputs: [1, 1, 1]),
    ],
    wires: [
        ("REF-", "P_XIC.in"), ("P_XIC", "X.ic"), ("X", "P_X.in"), ("P_X", "X.in1"),
        ("REF-", "P_ZIC.in"), ("P_ZIC", "Z.ic"), ("Z", "P_Z.in"), ("P_Z", "Z.in1"),
        ("Z", "NZ.in"), ("NZ", "P_K1.in"),
        ("X", "S_Y.in1"), ("P_K1", "S_Y.in2"),
        ("S_Y", "SQ.in"), ("SQ", "P_M.in"), ("P_M", "M.in1"),
        ("Z", "P_K2.in"), ("Z", "P_K3.in"), ("Z", "P_K4.in"),
        ("P_K2", "S_IDLE.in1"), ("P_K3", "S_IDLE.in2"), ("P_K4", "S_IDLE.in3"),
    ],
    pots: { "P_XIC": 0.5, "P_X": 1.0, "P_ZIC": 0.5, "P_Z": 0.2, "P_M": 1.0 },
    variables: [
        (name: "x", unit: "", at: "X", volts_per_unit: 50.0),
        (name: "y", unit: "", at: "S_Y", volts_per_unit: -50.0),
    ],
    meters: [(name: "y2", integrator: "M")],
    parameters: [
        (name: "K1", unit: "", pot: "P_K1", value: 0.0, pot_per_unit: 0.1),
        (name: "K2", unit: "", pot: "P_K2", value: 0.0, pot_per_unit: 0.1),
        (name: "K3", unit: "", pot: "P_K3", value: 0.0, pot_per_unit: 0.1),
        (name: "K4", unit: "", pot: "P_K4", value: 0.0, pot_per_unit: 0.1),
    ],
)"#;

fn parabola() -> (LoadedBoard, LoadedSheet) {
    let b = board::parse_board(PARABOLA, Path::new("parabola.ron")).expect("board");
    let s = board::parse_sheet(
        r#"PotSheet(title: "parabola")"#,
        Path::new("parabola-sheet.ron"),
    )
    .expect("sheet");
    (b, s)
}

/// `∫y² dτ` at K1 = k.
fn j(k: f64) -> f64 {
    0.5 - 2.0 * k / 3.0 + k * k / 4.0
}

fn close(a: Option<f64>, b: f64, tol: f64, what: &str) {
    let a = a.unwrap_or_else(|| panic!("{what}: no value"));
    assert!(
        (a - b).abs() <= tol * b.abs() + 1e-15,
        "{what}: {a} against {b} (tolerance {tol})"
    );
}

fn check_every_kind(ev: &dyn Evaluator, tol: f64, who: &str) {
    let q = "y2";
    let z = [0.0; 4];
    let k1 = |v: f64| [v, 0.0, 0.0, 0.0];
    let a = |query: Query| paper::answer(&query, ev, q);
    // The optimum: the parabola's vertex, to the search's tolerance.
    let opt = a(Query::Optimum {
        gain: 0,
        fixed: z,
        range: (0.0, 2.0),
    });
    close(opt.value, 4.0 / 3.0, 5e-4, &format!("{who}: optimum"));
    assert!(opt.notes.is_empty(), "{who}: {:?}", opt.notes);
    close(
        a(Query::OptimumReduction {
            gain: 0,
            fixed: z,
            range: (0.0, 2.0),
        })
        .value,
        100.0 * (1.0 - j(4.0 / 3.0) / j(0.0)),
        tol.max(1e-7),
        &format!("{who}: reduction at the optimum"),
    );
    // An optimum on the bound of a range that stops short of the vertex.
    let short = a(Query::Optimum {
        gain: 0,
        fixed: z,
        range: (0.0, 1.0),
    });
    close(short.value, 1.0, 1e-4, &format!("{who}: bounded optimum"));
    assert!(
        short.notes.iter().any(|n| n.contains("upper bound")),
        "{who}: {:?}",
        short.notes
    );
    close(
        a(Query::Reduction {
            at: k1(1.0),
            from: z,
            of: None,
        })
        .value,
        100.0 * (1.0 - j(1.0) / j(0.0)),
        tol,
        &format!("{who}: reduction"),
    );
    close(
        a(Query::Reduction {
            at: k1(1.0),
            from: k1(0.5),
            of: None,
        })
        .value,
        100.0 * (1.0 - j(1.0) / j(0.5)),
        tol,
        &format!("{who}: reduction from another setting"),
    );
    close(
        a(Query::Ratio {
            meter: "y2",
            at: k1(1.0),
            as_reduction: false,
        })
        .value,
        j(1.0) / j(0.0),
        tol,
        &format!("{who}: ratio"),
    );
    close(
        a(Query::Ratio {
            meter: "y2",
            at: k1(1.0),
            as_reduction: true,
        })
        .value,
        100.0 * (1.0 - j(1.0) / j(0.0)),
        tol,
        &format!("{who}: ratio as a reduction"),
    );
    // Machine reading: ∫e² dτ with e = −50 y; physical ∫y² dt; half of it.
    close(
        a(Query::Reading {
            meter: "y2",
            at: k1(0.5),
            physical: false,
            times: 1.0,
        })
        .value,
        2500.0 * j(0.5),
        tol,
        &format!("{who}: machine reading"),
    );
    close(
        a(Query::Reading {
            meter: "y2",
            at: k1(0.5),
            physical: true,
            times: 0.5,
        })
        .value,
        0.5 * j(0.5),
        tol,
        &format!("{who}: half the physical reading"),
    );
    close(
        a(Query::Initial { variable: "x" }).value,
        1.0,
        1e-12,
        &format!("{who}: initial value"),
    );
}

#[test]
fn every_query_kind_agrees_with_a_closed_form_by_machine_runs_and_exact_analysis() {
    let (b, s) = parabola();
    let machine = Machine::new(&b, &s, &[]).expect("machine");
    check_every_kind(&machine, 1e-6, "machine runs");
    let model = Model::new(&b, &s, Vec::new()).expect("model");
    assert!(model.interpolated());
    check_every_kind(&model.at(&[]), 1e-9, "exact analysis");
}

fn cruise() -> (LoadedBoard, LoadedSheet) {
    let dir = root().join("patchboards");
    (
        board::load_board(&dir.join("airplane.ron")).expect("board"),
        board::load_sheet(&dir.join("cruise.ron")).expect("sheet"),
    )
}

/// The first unstable K1 below 0 by bisection on the eigenvalues of the
/// compiled board, independent of the evaluators.
fn eigen_crossing(b: &LoadedBoard, s: &LoadedSheet) -> f64 {
    let unstable = |k1: f64| {
        let p = compiler::compile(
            b,
            &Settings {
                sheet: Some(s),
                overrides: Vec::new(),
                sets: sets_of(&[k1, 0.0, 0.0, 0.0]),
                profile: None,
                seed: None,
            },
        )
        .expect("compiles");
        Stability::of(&p).unstable_mode().is_some()
    };
    let (mut stable, mut bad) = (0.0, -0.5);
    assert!(!unstable(stable) && unstable(bad));
    for _ in 0..60 {
        let m = 0.5 * (stable + bad);
        if unstable(m) {
            bad = m;
        } else {
            stable = m;
        }
    }
    0.5 * (stable + bad)
}

#[test]
fn a_stability_limit_agrees_with_the_eigenvalue_crossing() {
    let (b, s) = cruise();
    let crossing = eigen_crossing(&b, &s);
    let query = Query::Limit {
        gain: 0,
        fixed: [0.0; 4],
        stable: 0.0,
        toward: -0.5,
    };
    let machine = Machine::new(&b, &s, &[]).expect("machine");
    let model = Model::new(&b, &s, Vec::new()).expect("model");
    for (who, ev) in [
        ("machine", &machine as &dyn Evaluator),
        ("exact", &model.at(&[])),
    ] {
        let v = paper::answer(&query, ev, "n2").value;
        close(v, crossing, 1e-6, who);
    }
    // The paper's number is about −0.07; the equations put it near −0.05.
    assert!((-0.06..-0.04).contains(&crossing), "{crossing}");
}

/// The physical mean squares of the board compiled directly with `changes`.
fn direct(
    b: &LoadedBoard,
    s: &LoadedSheet,
    changes: &hypothesis::Changes,
    k: &[f64; 4],
) -> Vec<f64> {
    let (sheet, _) = hypothesis::apply(b, s, changes);
    let p = compiler::compile(
        b,
        &Settings {
            sheet: Some(&sheet),
            overrides: Vec::new(),
            sets: sets_of(k),
            profile: None,
            seed: None,
        },
    )
    .expect("compiles");
    let lin = LinearModel::extract(&p).expect("linear");
    linear::exact_physical(&p, &lin).expect("stable")
}

#[test]
fn the_exact_evaluator_interpolates_hypotheses_exactly() {
    let (b, s) = cruise();
    let cases: [(Vec<Element>, Vec<f64>); 4] = [
        (vec![Element::Pot("P_QQ".into())], vec![0.7]),
        (vec![Element::Parameter("T".into())], vec![0.3]),
        (vec![Element::Gain("K2".into())], vec![2.5]),
        (
            vec![Element::Pot("P_AE".into()), Element::Parameter("T".into())],
            vec![1.3, 0.6],
        ),
    ];
    for (elements, factors) in cases {
        let model = Model::new(&b, &s, elements.clone()).expect("model");
        assert!(model.interpolated(), "{elements:?}");
        let ev = model.at(&factors);
        let changes: Vec<(Element, f64)> = elements.iter().cloned().zip(factors.clone()).collect();
        let machine = Machine::new(&b, &s, &changes).expect("machine");
        for k in [
            [0.0; 4],
            [0.44, 0.40, 250.0, 0.0],
            [-0.03, 0.2, 0.0, 5000.0],
        ] {
            let exact = direct(&b, &s, &changes, &k);
            let point = ev.point(&k);
            let run = machine.point(&k);
            for (i, m) in ["n2", "q2", "eta2"].iter().enumerate() {
                close(
                    point.meter(m, true),
                    exact[i],
                    1e-9,
                    &format!("{elements:?} × {factors:?} at {k:?}: {m}, interpolated"),
                );
                // The run is RK4 at the board's step: a faster elevator
                // (T × 0.3) puts its truncation error near 3e-6.
                if run.valid {
                    close(
                        run.meter(m, true),
                        exact[i],
                        1e-5,
                        &format!("{elements:?} × {factors:?} at {k:?}: {m}, machine run"),
                    );
                }
            }
        }
    }
}

#[test]
fn every_paper_number_of_a_flight_condition_has_a_counterpart() {
    let dir = root().join("patchboards");
    let b = board::load_board(&dir.join("airplane.ron")).expect("board");
    for c in Condition::FLIGHT {
        let s = board::load_sheet(&dir.join(format!("{}.ron", c.key()))).expect("sheet");
        let model = Model::new(&b, &s, Vec::new()).expect("model");
        let ev = model.at(&[]);
        for n in paper::of(c) {
            let a = paper::answer(&n.query, &ev, c.quantity());
            // A limit may lie beyond the range searched, and a reduction
            // may be from a setting the equations make unstable; each
            // must say so.
            let beyond = matches!(n.query, Query::Limit { .. })
                && a.notes
                    .iter()
                    .any(|m| m.starts_with("no instability found"));
            let unstable = a.notes.iter().any(|m| m == "unstable");
            assert!(
                a.value.is_some() || beyond || unstable,
                "{}: {} has no value: {:?}",
                c.key(),
                n.what,
                a.notes
            );
        }
    }
    // The Fig. 3 rows: the exact ∫x² dt of x'' + 1.2x' + x = 10 e^(−0.1t).
    let fig3 = board::load_board(&dir.join("fig3_etkin.ron")).expect("fig3");
    let p = compiler::compile(&fig3, &Settings::default()).expect("compiles");
    let lin = LinearModel::extract(&p).expect("linear");
    let x2 = linear::exact_physical(&p, &lin).expect("stable")[0];
    let sheet =
        board::parse_sheet(r#"PotSheet(title: "as shipped")"#, Path::new("s.ron")).expect("sheet");
    let machine = Machine::new(&fig3, &sheet, &[]).expect("machine");
    let rows: Vec<_> = paper::of(Condition::Fig3).collect();
    assert_eq!(rows.len(), 2);
    close(
        paper::answer(&rows[0].query, &machine, "x2").value,
        x2,
        1e-6,
        "Fig. 3: ∫x² dt",
    );
    close(
        paper::answer(&rows[1].query, &machine, "x2").value,
        x2 / 2.0,
        1e-6,
        "Fig. 3: half",
    );
    assert!((x2 - 479.35).abs() < 0.01, "{x2}");
}

#[test]
fn the_report_tables_every_number_of_the_paper_from_the_data() {
    let dir = root().join("patchboards");
    let r = anacomp::paper::report::reproduce(&dir).expect("reproduces");
    let md = &r.markdown;
    let start = md
        .find("Every number the paper reports")
        .expect("the section");
    let table: Vec<&str> = md[start..]
        .lines()
        .skip_while(|l| !l.starts_with("| where |"))
        .skip(2)
        .take_while(|l| l.starts_with('|'))
        .collect();
    assert_eq!(table.len(), paper::NUMBERS.len());
    for (line, n) in table.iter().zip(paper::NUMBERS) {
        assert!(
            line.contains(&n.what.replace('|', "\\|")),
            "{line} should be {}",
            n.what
        );
    }
    assert!(md.contains("What the 1960 machine computed"));
}
