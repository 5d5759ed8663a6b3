//! Operating the machine in pieces: a run paused in HOLD (after any number
//! of steps, or one step at a time) and resumed ends bit for bit as one
//! uninterrupted run, on the airplane, Fig. 3, a switching board, a
//! diverging board and a recorder that thins; and a caller's own stop rule
//! holds a harmonic oscillator where its closed form says.

use std::f64::consts::PI;

use anacomp::machine::board;
use anacomp::machine::compiler::{self, Settings};
use anacomp::machine::engine::{
    self, Machine, Method, Mode, Moment, Progress, Run, RunPlan, RunRequest, Stop, StopRule,
};
use anacomp::machine::program::Program;

use crate::helpers::{airplane, compile_text, fig3_path, load, root, small_board};

fn bits(v: &[f64]) -> Vec<u64> {
    v.iter().map(|x| x.to_bits()).collect()
}

/// Asserts two runs are the same bit for bit.
fn assert_same(a: &Run, b: &Run, what: &str) {
    assert_eq!(
        format!("{:?}", a.stop),
        format!("{:?}", b.stop),
        "{what}: stop"
    );
    assert_eq!(a.time.to_bits(), b.time.to_bits(), "{what}: time");
    assert_eq!(a.stats, b.stats, "{what}: stats");
    assert_eq!(bits(&a.meters), bits(&b.meters), "{what}: meters");
    assert_eq!(bits(&a.states), bits(&b.states), "{what}: states");
    assert_eq!(
        format!("{:?}", a.overloads),
        format!("{:?}", b.overloads),
        "{what}: overloads"
    );
    assert_eq!(a.trace.channels, b.trace.channels, "{what}: channels");
    assert_eq!(
        bits(&a.trace.times),
        bits(&b.trace.times),
        "{what}: sample times"
    );
    for (x, y) in a.trace.values.iter().zip(&b.trace.values) {
        assert_eq!(bits(x), bits(y), "{what}: samples");
    }
}

/// The run operated in legs of the given numbers of steps (cycled), held
/// in HOLD between them, then operated to the end.
fn in_legs(p: &Program, request: &RunRequest, legs: &[u64]) -> Run {
    let mut m = Machine::new(p, request);
    for &n in legs.iter().cycle().take(200) {
        match m.operate_steps(n) {
            Progress::Running { at } => {
                assert_eq!(m.mode(), Mode::Op);
                assert_eq!(at, m.time());
                m.hold();
                assert_eq!(m.mode(), Mode::Hold, "paused in HOLD");
            }
            Progress::Stopped(stop) => {
                assert_eq!(m.mode(), Mode::Hold);
                assert_eq!(m.stop(), Some(stop));
                return m.finish();
            }
            Progress::Held { .. } => panic!("no rule was given"),
        }
    }
    m.operate();
    m.finish()
}

/// One step at a time to the end.
fn step_by_step(p: &Program, request: &RunRequest) -> Run {
    let mut m = Machine::new(p, request);
    let mut calls = 0u64;
    while let Progress::Running { .. } = m.step() {
        calls += 1;
    }
    let run = m.finish();
    // Each call took one step, but the last, which also took the partial
    // step to the end, if any.
    // The call that stops takes no step (a stop seen at a boundary), one,
    // or one and the partial step to the end.
    assert!((calls..=calls + 2).contains(&run.stats.steps));
    run
}

fn sheet_run(board_file: &str, sheet: &str, sets: &[(&str, f64)]) -> engine::Run {
    let b = load(&root().join(board_file));
    let s = board::load_sheet(&root().join(sheet)).unwrap();
    let settings = Settings {
        sheet: Some(&s),
        sets: sets.iter().map(|(k, v)| (k.to_string(), *v)).collect(),
        ..Settings::default()
    };
    let p = compiler::compile(&b, &settings).unwrap_or_else(|e| panic!("{e}"));
    let one = engine::run(&p);
    assert_same(
        &in_legs(&p, &RunRequest::new(&p), &[1, 997, 3, 10_000]),
        &one,
        board_file,
    );
    one
}

#[test]
fn the_airplane_paused_in_hold_and_resumed_reads_as_one_run() {
    let p = airplane("cruise", [0.0, 0.0, 250.0, 0.0]);
    for request in [
        RunRequest::new(&p),
        RunRequest::unrecorded(&p),
        RunRequest {
            method: Method::StageWise,
            ..RunRequest::new(&p)
        },
    ] {
        let one = engine::run_with(&p, &request);
        assert!(one.stats.steps > 1000, "a long enough run");
        for legs in [&[1, 2, 3, 5, 8][..], &[4999], &[12_345, 1]] {
            assert_same(&in_legs(&p, &request, legs), &one, "airplane in legs");
        }
    }
    // And with its settings from the files, K3 = 250 as the lead's check.
    let run = sheet_run(
        "patchboards/airplane.ron",
        "patchboards/cruise.ron",
        &[("K3", 250.0)],
    );
    assert!(matches!(run.stop, Stop::Settled { .. }), "{:?}", run.stop);
}

#[test]
fn fig3_one_step_at_a_time_settles_as_one_run() {
    let b = load(&fig3_path());
    let p = crate::helpers::compile_with(&b, &[]).unwrap();
    let one = engine::run(&p);
    assert!(matches!(one.stop, Stop::Settled { .. }), "{:?}", one.stop);
    assert_same(
        &step_by_step(&p, &RunRequest::new(&p)),
        &one,
        "fig3 step by step",
    );
    assert_same(
        &in_legs(&p, &RunRequest::new(&p), &[250, 1]),
        &one,
        "fig3 in legs",
    );
}

#[test]
fn a_switching_board_and_a_diverging_one_resume_bit_for_bit() {
    let relay = load(&root().join("patchboards/examples/relay_oscillator.ron"));
    let p = crate::helpers::compile_with(&relay, &[]).unwrap();
    let one = engine::run(&p);
    assert_same(
        &step_by_step(&p, &RunRequest::new(&p)),
        &one,
        "relay step by step",
    );
    assert_same(
        &in_legs(&p, &RunRequest::new(&p), &[77, 1]),
        &one,
        "relay in legs",
    );
    // The airplane with K1 = −0.5 diverges: the same step, amplifier, value.
    let run = sheet_run(
        "patchboards/airplane.ron",
        "patchboards/cruise.ron",
        &[("K1", -0.5)],
    );
    assert!(matches!(run.stop, Stop::Diverged { .. }), "{:?}", run.stop);
}

#[test]
fn a_recorder_that_thins_keeps_its_grid_across_pauses() {
    let p = airplane("cruise", [0.0, 0.0, 250.0, 0.0]);
    let request = RunRequest {
        max_samples: 64,
        ..RunRequest::new(&p)
    };
    let one = engine::run_with(&p, &request);
    assert!(one.trace.times.len() <= 64 && one.trace.times.len() > 16);
    assert_same(&in_legs(&p, &request, &[3, 41]), &one, "thinning recorder");
}

/// `X = A cos τ`, `V = −A sin τ`: two integrators and an inverter in a
/// loop, run without settling.
fn oscillator(amplitude: f64) -> Program {
    let text = small_board(
        &format!(
            r#"Integrator(name: "X", inputs: [1], ic: Volts({amplitude:?})),
               Integrator(name: "V", inputs: [1]),
               Inverter(name: "NV"),"#
        ),
        r#"("NV", "X.in1"), ("X", "V.in1"), ("V", "NV.in"),"#,
        "",
        r#""X", "V""#,
        20.0,
    );
    compile_text(&text).unwrap().program
}

/// Holds the machine at the first step boundary where a component's
/// output has changed sign, remembering the boundary before.
struct FirstZero {
    component: usize,
    before: Option<(f64, f64)>,
    after: Option<(f64, f64)>,
}

impl StopRule for FirstZero {
    fn holds(&mut self, m: &Moment<'_>) -> bool {
        let v = m.output(self.component);
        match self.before {
            Some((_, u)) if u.signum() != v.signum() => {
                self.after = Some((m.time, v));
                true
            }
            _ => {
                self.before = Some((m.time, v));
                false
            }
        }
    }
}

#[test]
fn a_callers_stop_rule_holds_the_oscillator_at_its_first_zero() {
    let a = 80.0;
    let p = oscillator(a);
    let x = p.find("X").unwrap();
    let request = RunRequest {
        plan: RunPlan::FullLength,
        ..RunRequest::new(&p)
    };
    let mut rule = FirstZero {
        component: x,
        before: None,
        after: None,
    };
    let mut m = Machine::new(&p, &request);
    let Progress::Held { at } = m.operate_until(&mut rule) else {
        panic!("the rule holds the machine")
    };
    assert_eq!(m.mode(), Mode::Hold);
    // cos τ first crosses 0 at π/2 = 1.5708: the first boundary past it,
    // on the 0.01 grid, is 1.58.
    let h = p.defaults.step;
    assert!(at - h < PI / 2.0 && PI / 2.0 <= at, "held at {at}");
    assert_eq!(at, 158.0 * h);
    let (t0, v0) = rule.before.unwrap();
    let (t1, v1) = rule.after.unwrap();
    assert_eq!((t0, t1), (157.0 * h, at));
    // The states there are the closed form's, to RK4's error.
    let sx = p.components[x].state.unwrap();
    let sv = p.components[p.find("V").unwrap()].state.unwrap();
    assert!(
        (m.states()[sx] - a * at.cos()).abs() < 1e-7,
        "{}",
        m.states()[sx]
    );
    assert!(
        (m.states()[sv] + a * at.sin()).abs() < 1e-7,
        "{}",
        m.states()[sv]
    );
    // Between the two boundaries the zero, by the secant, is π/2 to the
    // secant's error: |x''| ≤ A·h there, so the chord is within A·h³/8 of
    // x and its zero within h³/8 (with |x'| ≈ A) of π/2.
    let zero = t0 - v0 * (t1 - t0) / (v1 - v0);
    assert!((zero - PI / 2.0).abs() < h.powi(3) / 8.0, "zero at {zero}");
    // Resumed, the run ends as one uninterrupted run.
    assert!(matches!(
        m.operate(),
        Progress::Stopped(Stop::TimeLimit { .. })
    ));
    assert_same(
        &m.finish(),
        &engine::run_with(&p, &request),
        "held and resumed",
    );
}

#[test]
fn a_stop_rule_at_a_given_time_reads_the_closed_form_through_run_until() {
    let a = 60.0;
    let p = oscillator(a);
    let request = RunRequest {
        plan: RunPlan::FullLength,
        ..RunRequest::unrecorded(&p)
    };
    let t = 2.5;
    let mut at_t = |m: &Moment<'_>| m.time >= t - 1e-9;
    let run = engine::run_until(&p, &request, &mut at_t);
    let Stop::TimeLimit { at } = run.stop else {
        panic!("{:?}", run.stop)
    };
    assert!((at - t).abs() < 1e-12, "held at {at}");
    assert_eq!(run.stats.steps, 250);
    assert!(
        run.is_valid(),
        "a full-length plan held by its rule is read"
    );
    let sx = p.components[p.find("X").unwrap()].state.unwrap();
    let sv = p.components[p.find("V").unwrap()].state.unwrap();
    assert!(
        (run.states[sx] - a * t.cos()).abs() < 1e-7,
        "{}",
        run.states[sx]
    );
    assert!(
        (run.states[sv] + a * t.sin()).abs() < 1e-7,
        "{}",
        run.states[sv]
    );
}

#[test]
fn a_rule_that_looks_every_fifty_steps_sees_only_those_boundaries() {
    let p = oscillator(50.0);
    struct Every50(Vec<u64>);
    impl StopRule for Every50 {
        fn every(&self) -> u64 {
            50
        }
        fn holds(&mut self, m: &Moment<'_>) -> bool {
            self.0.push(m.step);
            m.step >= 300
        }
    }
    let mut rule = Every50(Vec::new());
    let mut m = Machine::new(&p, &RunRequest::new(&p));
    assert!(matches!(m.operate_until(&mut rule), Progress::Held { .. }));
    assert_eq!(rule.0, [0, 50, 100, 150, 200, 250, 300]);
    // A stopped run stays stopped until reset.
    let stop = m.operate();
    assert!(matches!(stop, Progress::Stopped(_)));
    assert_eq!(m.operate(), stop);
    m.reset();
    assert_eq!((m.mode(), m.time(), m.stop()), (Mode::Ic, 0.0, None));
}

#[test]
fn an_open_amplifier_board_resumes_bit_for_bit() {
    // The square-rooter's Newton starts from the value it last found: that
    // memory is the stepper's own and survives a pause unchanged.
    let b = load(&root().join("patchboards/examples/square_root.ron"));
    let p = crate::helpers::compile_with(&b, &[]).unwrap();
    let one = engine::run(&p);
    assert!(one.is_valid(), "{:?}", one.stop);
    let request = RunRequest::new(&p);
    assert_same(
        &step_by_step(&p, &request),
        &one,
        "square root step by step",
    );
    assert_same(
        &in_legs(&p, &request, &[77, 1, 5]),
        &one,
        "square root in legs",
    );
}
