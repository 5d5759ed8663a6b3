//! The Fig. 3 board against the exact solution of its physical equation.

use anacomp::machine::bookkeeping;
use anacomp::machine::engine::{self, Method, RunRequest, Stop};

use crate::exact::{second_order_integral_square, second_order_x};
use crate::helpers::{assert_rel, compile_with, fig3_path, load};

/// ∫x² dt of x'' + 1.2x' + x = 10e^(−0.1t), closed form.
fn exact_fig3() -> f64 {
    second_order_integral_square(1.2, 10.0, 0.1)
}

#[test]
fn fig3_reading_matches_the_exact_integral_square() {
    let b = load(&fig3_path());
    let p = compile_with(&b, &[]).unwrap();
    let run = engine::run(&p);
    assert!(matches!(run.stop, Stop::Settled { .. }), "{:?}", run.stop);
    assert!(run.overloads.is_empty(), "{:?}", run.overloads);
    let r = &bookkeeping::readings(&p, &run.meters)[0];
    assert_rel(r.integral_square.unwrap(), exact_fig3(), 1e-6, "∫x² dt");
    // The voltmeter itself: −g·k·s²/E_ref · ∫x² = −1·0.5·25/100 · ∫x².
    assert_rel(run.meters[0], -0.125 * exact_fig3(), 1e-6, "meter volts");
}

#[test]
fn exact_fig3_value_is_the_one_the_readme_states() {
    // README and report quote 479.351; the paper's graphical 2 × 235 = 470.
    assert!((exact_fig3() - 479.351).abs() < 5e-4, "{}", exact_fig3());
}

/// Error in e_X = 5x at τ = 10 for step h, against the closed form.
fn error_at_10(h: f64, method: Method) -> f64 {
    let b = load(&fig3_path());
    let p = compile_with(&b, &[]).unwrap();
    let mut request = RunRequest::new(&p);
    request.method = method;
    request.options.step = h;
    request.options.max_time = 10.0;
    request.options.settle_window = 1e9; // never settle: run to the end
    let run = engine::run_with(&p, &request);
    let x_state = p.components[p.find("X").unwrap()].state.unwrap();
    (run.states[x_state] - 5.0 * second_order_x(1.2, 10.0, 0.1, 10.0)).abs()
}

#[test]
fn rk4_is_fourth_order_on_fig3() {
    for method in [Method::Auto, Method::StageWise] {
        let e1 = error_at_10(0.2, method);
        let e2 = error_at_10(0.1, method);
        let e3 = error_at_10(0.05, method);
        for (a, b) in [(e1, e2), (e2, e3)] {
            let ratio = a / b;
            assert!(
                (15.0..17.5).contains(&ratio),
                "{method:?}: halving the step divided the error by {ratio} ({a:e} → {b:e})"
            );
        }
    }
}

#[test]
fn folded_and_stage_wise_steppers_agree_to_rounding() {
    let b = load(&fig3_path());
    let p = compile_with(&b, &[]).unwrap();
    let a = engine::run_with(&p, &RunRequest::new(&p));
    let s = engine::run_with(
        &p,
        &RunRequest {
            method: Method::StageWise,
            ..RunRequest::new(&p)
        },
    );
    assert_eq!(a.stats.steps, s.stats.steps);
    for (x, y) in a.states.iter().zip(&s.states) {
        assert!((x - y).abs() <= 1e-10 * (1.0 + y.abs()), "{x} vs {y}");
    }
}

#[test]
fn meter_pot_override_halves_the_reading_not_the_physics() {
    // Hand-derived: the meter reads −g·k·(s²/100)·∫x², so k 0.5 → 0.25 halves
    // the volts; the bookkeeping divides by k, so ∫x² stays the same.
    let b = load(&fig3_path());
    let p = compile_with(&b, &[("P_METER", 0.25)]).unwrap();
    let run = engine::run(&p);
    let r = &bookkeeping::readings(&p, &run.meters)[0];
    assert_rel(run.meters[0], -0.0625 * exact_fig3(), 1e-6, "meter volts");
    assert_rel(r.integral_square.unwrap(), exact_fig3(), 1e-6, "∫x² dt");
}

#[test]
fn damping_pot_override_changes_the_result_as_the_equation_says() {
    // P_DAMP feeds a gain-10 input: the damping coefficient is 10·k, so
    // k = 0.16 gives x'' + 1.6x' + x = 10e^(−0.1t).
    let b = load(&fig3_path());
    let p = compile_with(&b, &[("P_DAMP", 0.16)]).unwrap();
    let run = engine::run(&p);
    let r = &bookkeeping::readings(&p, &run.meters)[0];
    let expect = second_order_integral_square(1.6, 10.0, 0.1);
    assert_rel(
        r.integral_square.unwrap(),
        expect,
        1e-6,
        "∫x² dt at c = 1.6",
    );
    assert!(expect < exact_fig3(), "more damping, less response");
}

#[test]
fn meter_overload_is_reported_with_amplifier_time_and_peak() {
    // k = 1: the meter would read −0.25 · 479 = −120 V, beyond −100 V.
    let b = load(&fig3_path());
    let p = compile_with(&b, &[("P_METER", 1.0)]).unwrap();
    let run = engine::run(&p);
    assert!(!run.is_valid());
    let o = run.overloads.first().expect("an overload");
    assert_eq!(p.components[o.component].name, "M");
    assert!(o.peak < -100.0 && o.peak > -121.0, "{}", o.peak);
    // It crosses −100 V where 0.25 ∫₀^τ x² = 100: between τ = 5 and 60.
    assert!(o.first_at > 5.0 && o.first_at < 60.0, "{}", o.first_at);
}

#[test]
fn machine_modes_go_ic_op_hold_and_reset_restores_the_initial_conditions() {
    use anacomp::machine::engine::{Machine, Mode};
    let b = load(&fig3_path());
    let p = compile_with(&b, &[]).unwrap();
    let mut m = Machine::new(&p, &RunRequest::new(&p));
    assert_eq!(m.mode(), Mode::Ic);
    m.operate();
    assert_eq!(m.mode(), Mode::Hold, "the meters are read in HOLD");
    m.reset();
    assert_eq!(m.mode(), Mode::Ic);
    let run = m.finish();
    assert_eq!(run.states, p.ic, "IC puts every integrator back");
}
