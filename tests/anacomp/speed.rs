//! The speed work's yardsticks and fast paths, each against something
//! computed another way: the hand-written RK4 that `examples/step_cost`
//! times beside the boards integrates the boards' own machine equations.

use anacomp::machine::engine::{self, Method, RunRequest};
use anacomp::machine::program::Program;

use crate::helpers::{compile_text, root};

#[allow(dead_code)]
#[path = "../support/reference.rs"]
mod reference;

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
