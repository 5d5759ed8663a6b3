//! The speed work's yardsticks and fast paths, each against something
//! computed another way: the hand-written RK4 that `examples/step_cost`
//! times beside the boards integrates the boards' own machine equations;
//! a noise-driven linear board on the folded path gives the stage-wise
//! path's numbers.

use anacomp::machine::board;
use anacomp::machine::compiler::{self, Settings};
use anacomp::machine::engine::{self, Folded, Method, RunRequest};
use anacomp::machine::program::Program;

use crate::helpers::{compile_text, root};

#[allow(dead_code)]
#[path = "../support/reference.rs"]
pub mod reference;

/// `p` run stage-wise for `steps` steps of its own step, unrecorded.
fn stage_wise_states(p: &Program, steps: usize) -> Vec<f64> {
    let mut request = RunRequest::unrecorded(p);
    request.method = Method::StageWise;
    request.options.max_time = steps as f64 * request.options.step;
    let run = engine::run_with(p, &request);
    assert_eq!(run.stats.steps, steps as u64);
    run.states
}

fn assert_close(board: &[f64], hand: &[f64], rel: f64, what: &str) {
    for (i, (a, b)) in board.iter().zip(hand).enumerate() {
        let scale = b.abs().max(1.0);
        assert!(
            (a - b).abs() <= rel * scale,
            "{what} state {i}: board {a}, by hand {b}"
        );
    }
}

#[test]
fn the_hand_written_van_der_pol_is_the_example_boards_equations() {
    let text =
        std::fs::read_to_string(root().join("patchboards/examples/van_der_pol.ron")).unwrap();
    let p = compile_text(&text).unwrap();
    let h = p.defaults.step;
    let board = stage_wise_states(&p, 20_000);
    let hand = reference::van_der_pol_hand_written_rk4(20_000, h);
    assert_close(&board, &hand, 1e-10, "Van der Pol");
}

#[test]
fn the_hand_written_lorenz_is_the_lorenz_boards_equations() {
    let p = compile_text(reference::LORENZ_BOARD).unwrap();
    let h = p.defaults.step;
    // Chaotic: rounding grows, so compare before it has grown (20 problem
    // time units are ~ 20 Lyapunov times; 2 are not).
    let board = stage_wise_states(&p, 2_000);
    let hand = reference::lorenz_hand_written_rk4(2_000, h);
    assert_close(&board, &hand, 1e-9, "Lorenz");
}

/// `board` (with `sheet`, K3 = 250 where it has one) compiled with its
/// noise generators seeded from `seed`.
fn noisy(board_file: &str, sheet: Option<&str>, seed: u64) -> Program {
    let b = crate::helpers::load(&root().join("patchboards").join(board_file));
    let s = sheet.map(|f| board::load_sheet(&root().join("patchboards").join(f)).unwrap());
    let settings = Settings {
        sheet: s.as_ref(),
        overrides: vec![],
        sets: if s.is_some() {
            vec![("K3".into(), 250.0)]
        } else {
            vec![]
        },
        profile: None,
        seed: Some(seed),
    };
    compiler::compile(&b, &settings).unwrap().program
}

/// The noise-driven board run as `method` says for `max_time` macsecs,
/// recording its board's channels.
fn noisy_run(p: &Program, method: Method, max_time: f64) -> engine::Run {
    let mut request = RunRequest::new(p);
    request.method = method;
    request.options.max_time = max_time;
    engine::run_with(p, &request)
}

#[test]
fn a_noise_driven_linear_board_takes_the_folded_path_with_the_stage_wise_numbers() {
    for (board_file, sheet) in [
        ("fig3_turbulence.ron", None),
        ("airplane_turbulence.ron", Some("cruise_turbulence.ron")),
    ] {
        for seed in [1, 7, 123_456_789] {
            let p = noisy(board_file, sheet, seed);
            assert!(
                Folded::new(&p, p.defaults.step).is_some(),
                "{board_file} folds"
            );
            let folded = noisy_run(&p, Method::Auto, 500.0);
            let staged = noisy_run(&p, Method::StageWise, 500.0);
            assert_eq!(folded.stop, staged.stop, "{board_file}");
            assert_eq!(folded.overloads, staged.overloads, "{board_file}");
            assert_eq!(folded.trace.times, staged.trace.times);
            let what = format!("{board_file} seed {seed}");
            assert_close_rel(
                &folded.meters,
                &staged.meters,
                1e-12,
                &format!("{what} meters"),
            );
            assert_close_rel(
                &folded.states,
                &staged.states,
                1e-11,
                &format!("{what} states"),
            );
            for (a, b) in folded.trace.values.iter().zip(&staged.trace.values) {
                // Channels in volts against the reference (a state through
                // zero has no relative size).
                assert_close(a, b, 1e-11, &format!("{what} trace"));
            }
        }
    }
}

/// Each `a[i]` within `rel` of `b[i]`, relative.
fn assert_close_rel(a: &[f64], b: &[f64], rel: f64, what: &str) {
    assert_eq!(a.len(), b.len(), "{what}");
    for (x, y) in a.iter().zip(b) {
        assert!((x - y).abs() <= rel * y.abs(), "{what}: {x} against {y}");
    }
}

#[test]
fn turbulence_seeds_in_lanes_are_their_runs_alone_bit_for_bit() {
    let programs: Vec<Program> = (1..=6)
        .map(|seed| noisy("fig3_turbulence.ron", None, seed))
        .collect();
    let mut request = RunRequest::new(&programs[0]);
    request.options.max_time = 200.0;
    let batch: Vec<_> = programs.iter().map(|p| (p, &request)).collect();
    let lanes = engine::run_lanes(&batch);
    for ((p, r), lane) in batch.iter().zip(&lanes) {
        let alone = engine::run_with(p, r);
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&lane.meters), bits(&alone.meters));
        assert_eq!(bits(&lane.states), bits(&alone.states));
        assert_eq!(lane.trace.values.len(), alone.trace.values.len());
        for (a, b) in lane.trace.values.iter().zip(&alone.trace.values) {
            assert_eq!(bits(a), bits(b));
        }
        assert_eq!(lane.stats, alone.stats);
    }
    // Different seeds, different runs.
    assert_ne!(lanes[0].meters, lanes[1].meters);
}

#[test]
fn the_folded_paths_samples_computed_ahead_are_the_noise_generators_own() {
    let p = noisy("fig3_turbulence.ron", None, 3);
    let (noise, _, held) = p.noise_generators()[0];
    let run = |method| {
        let mut request = RunRequest::new(&p);
        request.method = method;
        request.channels = vec![noise];
        request.options.record_interval = held.interval.min(request.options.step);
        request.options.max_time = 50.0;
        engine::run_with(&p, &request).trace.values[0].clone()
    };
    let (folded, staged) = (run(Method::Auto), run(Method::StageWise));
    assert!(folded.len() > 1000);
    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    assert_eq!(bits(&folded), bits(&staged));
}

#[test]
fn a_sweep_in_lanes_is_its_settings_evaluated_one_at_a_time_bit_for_bit() {
    // The airplane on the cruise sheet over K3 (some settings unstable,
    // so refused before running) and over a pot, each point against
    // `Study::evaluate_with` alone: the same outcome and the same bits.
    let b = board::load_board(&root().join("patchboards/airplane.ron")).unwrap();
    let s = board::load_sheet(&root().join("patchboards/cruise.ron")).unwrap();
    let st = anacomp::study::Study::new(&b, Some(&s), None).unwrap();
    let values: Vec<f64> = (0..19).map(|i| -100.0 + 60.0 * i as f64).collect();
    let fixed = vec![("K1".to_string(), 0.3)];
    let swept = st.sweep("K3", &values, &fixed, &|| {});
    let pots: Vec<f64> = (0..11).map(|i| 0.05 + 0.09 * i as f64).collect();
    let pot_swept = st.sweep_pot("P_QQ", &pots, &fixed, &|| {});
    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    let alone: Vec<_> = values
        .iter()
        .map(|&v| st.evaluate(&[fixed[0].clone(), ("K3".to_string(), v)]))
        .chain(
            pots.iter()
                .map(|&v| st.evaluate_with(&fixed, &[("P_QQ".to_string(), v)])),
        )
        .collect();
    let mut ran = 0;
    for (a, b) in swept.iter().chain(&pot_swept).zip(&alone) {
        assert_eq!(format!("{:?}", a.outcome), format!("{:?}", b.outcome));
        assert_eq!(bits(&a.mean_squares), bits(&b.mean_squares));
        assert_eq!(bits(&a.machine), bits(&b.machine));
        assert_eq!(format!("{:?}", a.criteria), format!("{:?}", b.criteria));
        ran += usize::from(!a.mean_squares.is_empty());
    }
    assert_eq!(swept.len() + pot_swept.len(), alone.len());
    // Most points ran (in lanes of more than one).
    assert!(ran > 20, "{ran} points ran");
}

/// A ramp that passes the reference while the stage-wise run is in its
/// native quiet steps (the tape is compiled at step 8192; the ramp passes
/// 100 V at step 14 286): the overload is seen at the first step boundary
/// past it, and the states end where the closed forms put them.
/// `X = −0.7 τ` (the pot's 0.7 V/macsec), `Y = −0.001 ∫ X²/100 dτ =
/// −0.001 · 0.49 τ³/300`, which RK4 integrates exactly (a quadratic rate).
#[test]
fn an_overload_inside_native_quiet_steps_is_seen_at_its_step() {
    let p = compile_text(
        r#"Board(
    title: "a ramp past the reference, a squarer in the dynamics",
    machine: (step: 0.01, max_time: 150.0),
    components: [
        Reference(name: "REF+", polarity: Plus),
        Pot(name: "P"),
        Pot(name: "Q"),
        Integrator(name: "X", inputs: [1]),
        Integrator(name: "Y", inputs: [1]),
        Squarer(name: "SQ"),
    ],
    wires: [("REF+", "P.in"), ("P", "X.in1"), ("X", "SQ.in"), ("SQ", "Q.in"), ("Q", "Y.in1")],
    pots: {"P": 0.007, "Q": 0.001},
)"#,
    )
    .unwrap();
    let mut request = RunRequest::unrecorded(&p);
    request.method = Method::StageWise;
    let run = engine::run_with(&p, &request);
    assert_eq!(run.stats.steps, 15_000);
    let x = p.components.iter().position(|c| c.name == "X").unwrap();
    let first = run.overloads.first().expect("X overloads");
    assert_eq!(first.component, x, "{:?}", run.overloads);
    // 0.7 · 142.85 = 99.995 V, 0.7 · 142.86 = 100.002 V.
    assert!((first.first_at - 142.86).abs() < 1e-9, "{first:?}");
    let tau: f64 = 150.0;
    assert_close(
        &run.states,
        &[-0.7 * tau, -0.001 * 0.49 * tau.powi(3) / 300.0],
        1e-11,
        "ramp",
    );
}
