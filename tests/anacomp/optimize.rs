//! The optimiser on known answers, and the outputs built on it: a board
//! whose criterion is a parabola in each gain (the vertex found to 1e-4,
//! an optimum beyond a search range flagged at its bound), named
//! objectives and their refusals, and the one procedure text of `optimize`
//! and the report.

use std::path::Path;
use std::process::Command;

use anacomp::machine::board::{self, LoadedBoard, LoadedSheet};
use anacomp::paper::report::optimisation;
use anacomp::present::optimize;
use anacomp::study::optimize::Bound;
use anacomp::study::{Objective, ObjectiveError, Ranges, Study, sets_of};

use crate::helpers::root;

/// The weight of the `a` meters and of the `b` meters in the bowl's
/// criterion.
pub const W_A: f64 = 1.0;
pub const W_B: f64 = 2.0;
/// The decay rate of every lag, per macsec.
pub const DECAY: f64 = 1.0;

/// Four cells, one per gain K_i: two first-order lags decaying at rate
/// [`DECAY`] from `a_i(0) = 100 K_i` and `b_i(0) = 100 (p_i − K_i)` volts,
/// each metered. `a_i(0)` is pot `PK_i` (set by K_i) of −100 V into `A_i`'s
/// IC; `b_i(0)` comes through a summer of `PP_i` (p_i of +100 V) and the
/// same pot. `∫a² dτ = 10⁴ K²/(2·DECAY)` and `∫b² dτ = 10⁴ (p − K)²/(2·DECAY)`
/// exactly (the run is linear in the ICs), so the criterion
/// `R = Σ W_A ∫a_i² + W_B ∫b_i²` is a parabola in each gain with its vertex
/// at `K_i = W_B p_i / (W_A + W_B)`.
pub fn bowl_board(p: [f64; 4]) -> String {
    let mut components = vec![
        r#"Reference(name: "REF+", polarity: Plus)"#.to_string(),
        r#"Reference(name: "REF-", polarity: Minus)"#.to_string(),
    ];
    let (mut wires, mut pots, mut variables, mut meters, mut parameters) =
        (vec![], vec![], vec![], vec![], vec![]);
    for i in 1..=4 {
        for c in [
            format!(r#"Pot(name: "PK{i}")"#),
            format!(r#"Integrator(name: "A{i}", inputs: [1], ic: Wired)"#),
            format!(r#"Pot(name: "PA{i}")"#),
            format!(r#"Pot(name: "PP{i}")"#),
            format!(r#"Summer(name: "S{i}", inputs: [1, 1])"#),
            format!(r#"Integrator(name: "B{i}", inputs: [1], ic: Wired)"#),
            format!(r#"Pot(name: "PB{i}")"#),
            format!(r#"Squarer(name: "QA{i}")"#),
            format!(r#"Integrator(name: "MA{i}", inputs: [1])"#),
            format!(r#"Squarer(name: "QB{i}")"#),
            format!(r#"Integrator(name: "MB{i}", inputs: [1])"#),
        ] {
            components.push(c);
        }
        for (from, to) in [
            ("REF-".to_string(), format!("PK{i}.in")),
            (format!("PK{i}"), format!("A{i}.ic")),
            (format!("A{i}"), format!("PA{i}.in")),
            (format!("PA{i}"), format!("A{i}.in1")),
            ("REF+".to_string(), format!("PP{i}.in")),
            (format!("PP{i}"), format!("S{i}.in1")),
            (format!("PK{i}"), format!("S{i}.in2")),
            (format!("S{i}"), format!("B{i}.ic")),
            (format!("B{i}"), format!("PB{i}.in")),
            (format!("PB{i}"), format!("B{i}.in1")),
            (format!("A{i}"), format!("QA{i}.in")),
            (format!("QA{i}"), format!("MA{i}.in1")),
            (format!("B{i}"), format!("QB{i}.in")),
            (format!("QB{i}"), format!("MB{i}.in1")),
        ] {
            wires.push(format!("({from:?}, {to:?})"));
        }
        pots.push(format!(
            r#""PA{i}": {DECAY:?}, "PB{i}": {DECAY:?}, "PP{i}": {:?}"#,
            p[i - 1]
        ));
        variables.push(format!(
            r#"(name: "a{i}", at: "A{i}", volts_per_unit: 1.0), (name: "b{i}", at: "B{i}", volts_per_unit: 1.0)"#
        ));
        meters.push(format!(
            r#"(name: "a{i}2", integrator: "MA{i}"), (name: "b{i}2", integrator: "MB{i}")"#
        ));
        parameters.push(format!(
            r#"(name: "K{i}", unit: "", pot: "PK{i}", value: 0.0, pot_per_unit: 1.0)"#
        ));
    }
    format!(
        r#"Board(
    title: "a parabola in each gain",
    machine: (step: 0.01, max_time: 200.0),
    components: [{}],
    wires: [{}],
    pots: {{{}}},
    variables: [{}],
    meters: [{}],
    parameters: [{}],
)"#,
        components.join(", "),
        wires.join(", "),
        pots.join(", "),
        variables.join(", "),
        meters.join(", "),
        parameters.join(", ")
    )
}

/// The bowl's sheet: search ranges, the criterion `R` and `objective`.
pub fn bowl_sheet(search: [(f64, f64); 4], objective: &str) -> String {
    let ranges: Vec<String> = (1..=4)
        .map(|i| {
            let (lo, hi) = search[i - 1];
            format!(r#""K{i}": ({lo:?}, {hi:?})"#)
        })
        .collect();
    let weights: Vec<String> = (1..=4)
        .map(|i| format!(r#""a{i}2": {W_A:?}, "b{i}2": {W_B:?}"#))
        .collect();
    format!(
        r#"PotSheet(
    title: "bowl",
    search: {{{}}},
    criteria: [(name: "R", source: "a parabola", machine_weights: {{{w}}}, physical_weights: {{{w}}})],
    objective: {objective:?},
)"#,
        ranges.join(", "),
        w = weights.join(", ")
    )
}

/// The bowl's criterion in closed form.
pub fn bowl_r(p: [f64; 4], k: [f64; 4]) -> f64 {
    (0..4)
        .map(|i| {
            let a = 100.0 * k[i];
            let b = 100.0 * (p[i] - k[i]);
            (W_A * a * a + W_B * b * b) / (2.0 * DECAY)
        })
        .sum()
}

pub const P: [f64; 4] = [0.45, 0.6, 0.3, 0.81];

/// The vertex of the bowl in each gain.
fn vertex() -> [f64; 4] {
    P.map(|p| W_B * p / (W_A + W_B))
}

fn bowl(search: [(f64, f64); 4]) -> (LoadedBoard, LoadedSheet) {
    let b = board::parse_board(&bowl_board(P), Path::new("bowl.ron")).unwrap();
    let s = board::parse_sheet(&bowl_sheet(search, "R"), Path::new("bowl_sheet.ron")).unwrap();
    (b, s)
}

/// `|a − b| / |b|`.
pub fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

#[test]
fn the_bowl_reads_its_closed_form() {
    let (b, s) = bowl([(0.0, 1.0); 4]);
    let st = Study::new(&b, Some(&s), None).unwrap();
    for k in [[0.1, 0.7, 0.0, 1.0], [0.3, 0.4, 0.2, 0.54]] {
        let r = st.objective(&k).expect("valid");
        assert!(rel(r, bowl_r(P, k)) < 1e-8, "{r} vs {}", bowl_r(P, k));
    }
}

#[test]
fn minimize_gain_finds_the_vertex_of_a_parabola() {
    let (b, s) = bowl([(0.0, 1.0); 4]);
    let st = Study::new(&b, Some(&s), None).unwrap();
    let v = vertex();
    for g in 0..4 {
        let (x, f) = st.minimize_gain(&[0.0; 4], g, (0.0, 1.0)).unwrap();
        assert!(
            (x - v[g]).abs() < 1e-4,
            "K{}: {x} vs the vertex {}",
            g + 1,
            v[g]
        );
        let mut k = [0.0; 4];
        k[g] = v[g];
        assert!(rel(f, bowl_r(P, k)) < 1e-8, "K{}: {f}", g + 1);
    }
}

#[test]
fn optimize_finds_every_vertex_and_flags_no_bound() {
    let (b, s) = bowl([(0.0, 1.0); 4]);
    let st = Study::new(&b, Some(&s), None).unwrap();
    let ranges = Ranges::from_sheet(Some(&s)).unwrap();
    let opt = st.optimize(&ranges);
    let v = vertex();
    assert_eq!(opt.objective.name(), "R");
    assert!(rel(opt.at_zero.unwrap(), bowl_r(P, [0.0; 4])) < 1e-8);
    let best = opt.procedure_best.as_ref().unwrap();
    let nm = &opt.nelder_mead.as_ref().unwrap().optimum;
    for o in [best, nm] {
        for g in 0..4 {
            assert!((o.k[g] - v[g]).abs() < 1e-4, "{:?} vs {v:?}", o.k);
        }
        assert_eq!(o.bounds, [None; 4]);
        assert!(rel(o.value, bowl_r(P, v)) < 1e-8);
    }
    // Every start ends at the vertex: the bowl is separable.
    assert_eq!(opt.procedures.len(), 4);
    for p in &opt.procedures {
        let k = p.result.as_ref().unwrap().k;
        assert!((0..4).all(|g| (k[g] - v[g]).abs() < 1e-4), "{k:?}");
    }
    let text = optimize::result_text(&opt);
    assert!(!text.contains("bound"), "{text}");
}

#[test]
fn an_optimum_beyond_its_search_range_is_flagged_at_the_bound() {
    // K3's vertex 0.2 is above (0, 0.15); K4's 0.54 below (0.6, 1).
    let search = [(0.0, 1.0), (0.0, 1.0), (0.0, 0.15), (0.6, 1.0)];
    let (b, s) = bowl(search);
    let st = Study::new(&b, Some(&s), None).unwrap();
    let (x, _) = st.minimize_gain(&[0.0; 4], 3, search[3]).unwrap();
    assert_eq!(x, 0.6, "the bound itself");
    let ranges = Ranges::from_sheet(Some(&s)).unwrap();
    let opt = st.optimize(&ranges);
    let v = vertex();
    let expect = [v[0], v[1], 0.15, 0.6];
    for o in [
        opt.procedure_best.as_ref().unwrap(),
        &opt.nelder_mead.as_ref().unwrap().optimum,
    ] {
        for (k, e) in o.k.iter().zip(expect) {
            assert!((k - e).abs() < 1e-4, "{:?}", o.k);
        }
        assert_eq!(
            o.bounds,
            [None, None, Some(Bound::Upper), Some(Bound::Lower)]
        );
        assert!(rel(o.value, bowl_r(P, expect)) < 1e-6);
    }
    let text = optimize::result_text(&opt);
    assert!(
        text.contains("K3 = 0.1500 (at the upper bound of the search range)"),
        "{text}"
    );
    assert!(
        text.contains("K4 = 0.6000 (at the lower bound of the search range)"),
        "{text}"
    );
    let section = optimisation::section(&opt, &[]);
    assert!(section.contains("0.6000 (lower bound)"), "{section}");
    assert!(
        section.contains("K4 = 0.6000 (at the lower bound of the search range)"),
        "{section}"
    );
}

#[test]
fn objectives_are_named_and_say_what_they_are() {
    let b = crate::helpers::load(&root().join("patchboards/airplane.ron"));
    let cruise = board::load_sheet(&root().join("patchboards/cruise.ron")).unwrap();
    let landing = board::load_sheet(&root().join("patchboards/landing.ron")).unwrap();
    // The sheets' own: cruise n2 (Sec. 3.3), landing R' (Sec. 4.2).
    let st = Study::new(&b, Some(&cruise), None).unwrap();
    assert_eq!(st.objective.name(), "n2");
    assert_eq!(
        st.objective.definition(),
        "n2: machine reading ∫e_n² dτ, V²·macsec"
    );
    assert_eq!(
        Study::new(&b, Some(&landing), None)
            .unwrap()
            .objective
            .name(),
        "R'"
    );
    // By name, regardless of case; criteria say their source.
    let st = Study::new(&b, Some(&cruise), Some("r")).unwrap();
    assert_eq!(st.objective.name(), "R");
    assert!(
        st.objective
            .definition()
            .starts_with("R (Eq. 3.9), from machine readings: 1·n2 + 4e-5·q2 + 0.04·eta2"),
        "{}",
        st.objective.definition()
    );
    let ev = st.evaluate(&sets_of(&[0.1, 0.2, 300.0, 0.0]));
    let r = ev.value(&st.objective).unwrap();
    assert!(
        rel(
            r,
            ev.machine[0] + 4e-5 * ev.machine[1] + 0.04 * ev.machine[2]
        ) < 1e-12
    );
    let n2 = Study::new(&b, Some(&cruise), Some("N2")).unwrap();
    assert_eq!(ev.value(&n2.objective), Some(ev.machine[0]));
    // A misspelt name: what it most likely means.
    let p = st.program(&[]).unwrap();
    let e = Objective::resolve(&p, "eta3").unwrap_err();
    let ObjectiveError::Unknown { name, guess, .. } = &e else {
        panic!("{e}")
    };
    assert_eq!((name.as_str(), guess.as_deref()), ("eta3", Some("eta2")));
    let e = e.to_string();
    assert!(e.contains("did you mean eta2?"), "{e}");
    assert!(e.contains("R, n2, q2, eta2"), "{e}");
    // No objective field: the first criterion.
    let text = std::fs::read_to_string(root().join("patchboards/landing.ron"))
        .unwrap()
        .replace("objective: \"R'\",", "");
    let s = board::parse_sheet(&text, Path::new("no_objective.ron")).unwrap();
    assert_eq!(
        Study::new(&b, Some(&s), None).unwrap().objective.name(),
        "R'"
    );
}

#[test]
fn a_misspelt_objective_in_a_sheet_is_refused_where_it_stands() {
    let text = std::fs::read_to_string(root().join("patchboards/cruise.ron"))
        .unwrap()
        .replace("objective: \"n2\"", "objective: \"eta\"");
    let (line, col) = text
        .lines()
        .enumerate()
        .find_map(|(i, l)| {
            l.trim_start()
                .starts_with("objective:")
                .then(|| (i + 1, l.find("\"eta\"").unwrap() + 1))
        })
        .unwrap();
    let dir = tempfile::tempdir().unwrap();
    let sheet = dir.path().join("misspelt.ron");
    std::fs::write(&sheet, &text).unwrap();
    let out = anacomp(&[
        "optimize",
        root().join("patchboards/airplane.ron").to_str().unwrap(),
        "--pots",
        sheet.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(1));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains(&format!(
            "misspelt.ron:{line}:{col}: `eta`: objective `eta` is neither a criterion of this sheet nor a meter of this board"
        )),
        "{stderr}"
    );
    assert!(stderr.contains("did you mean eta2?"), "{stderr}");
}

/// Runs the binary from the repository root.
pub fn anacomp(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_anacomp"))
        .args(args)
        .current_dir(root())
        .output()
        .unwrap()
}

#[test]
fn a_misspelt_objective_on_the_command_line_gets_did_you_mean() {
    let out = anacomp(&[
        "optimize",
        "patchboards/airplane.ron",
        "--pots",
        "patchboards/landing.ron",
        "--objective",
        "R''",
    ]);
    assert_eq!(out.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("--objective R'': `R''` is neither a criterion of the sheet nor a meter of the board; did you mean R'?"),
        "{stderr}"
    );
    assert!(out.stdout.is_empty());
}

#[test]
fn optimize_and_the_report_print_the_same_procedure_text() {
    let b = crate::helpers::load(&root().join("patchboards/airplane.ron"));
    let md = &crate::presentation::reproduction().markdown;
    for sheet in ["cruise", "landing"] {
        let s = board::load_sheet(&root().join(format!("patchboards/{sheet}.ron"))).unwrap();
        let st = Study::new(&b, Some(&s), None).unwrap();
        let opt = st.optimize(&Ranges::from_sheet(Some(&s)).unwrap());
        let text = optimize::procedure_text(&opt);
        assert_eq!(text.lines().count(), 4 * 9, "{text}");
        assert!(
            md.contains(&text),
            "{sheet}: the report's procedure text differs"
        );
        let out = anacomp(&[
            "optimize",
            "patchboards/airplane.ron",
            "--pots",
            &format!("patchboards/{sheet}.ron"),
        ]);
        assert_eq!(out.status.code(), Some(0));
        let stdout = String::from_utf8_lossy(&out.stdout);
        assert!(stdout.contains(&text), "{sheet}: optimize's text differs");
        // Named, never a bare R for what is not R.
        let name = st.objective.name();
        assert!(stdout.starts_with(&format!("objective: {}", st.objective.definition())));
        assert!(
            text.lines()
                .filter(|l| l.contains(" = ") && l.contains("step"))
                .all(|l| l.contains(&format!("{name} = ")) || l.contains("no valid")),
            "{text}"
        );
        if name != "R" {
            assert!(!stdout.contains(" R = "), "{stdout}");
        }
    }
}

#[test]
fn the_count_of_repeated_settings_does_not_depend_on_thread_timing() {
    // Eight threads on however many cores: trials of the procedures that
    // ask for one setting at once raced to run it, and the count of
    // repeats changed from run to run (369 or 370 on the airplane).
    let (b, s) = bowl([(0.0, 1.0); 4]);
    let st = Study::new(&b, Some(&s), None).unwrap();
    let ranges = Ranges::from_sheet(Some(&s)).unwrap();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(8)
        .build()
        .unwrap();
    let counts: Vec<(usize, usize)> = (0..4)
        .map(|_| {
            let opt = pool.install(|| st.optimize(&ranges));
            (opt.evaluated, opt.repeats)
        })
        .collect();
    assert!(counts.iter().all(|c| *c == counts[0]), "{counts:?}");
    // The four procedures all start from K = 0, so the procedures' first
    // grids share it with the objective at K = 0: at least four repeats.
    assert!(counts[0].1 >= 4, "{counts:?}");
}
