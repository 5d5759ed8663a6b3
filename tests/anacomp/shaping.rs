//! The shaping components — limiter, diode function generator, time base —
//! each against a closed form worked out here, their rejections with file
//! positions, the linear analysis refusing boards they make nonlinear, and
//! fourth-order convergence with their corners located inside the RK4 step
//! (against piecewise closed forms).

use std::f64::consts::PI;
use std::sync::Arc;

use anacomp::analysis::linear::LinearModel;
use anacomp::machine::bookkeeping;
use anacomp::machine::engine::{Run, RunRequest, Stop, run_with};
use anacomp::machine::program::{Clock, Op, Program, Term};

use crate::helpers::{
    assert_rel, channel, compile_text, compile_with, load, root, run_text, small_board,
};

/// Runs a program for exactly `time` macsecs (it never settles), recording
/// its board's channels.
fn run_for(p: &Program, time: f64) -> Run {
    let mut request = RunRequest::new(p);
    request.options.max_time = time;
    request.options.settle_window = 1e9;
    let r = run_with(p, &request);
    assert!(matches!(r.stop, Stop::TimeLimit { .. }), "{:?}", r.stop);
    r
}

/// The final voltage of an integrator.
fn state(p: &Program, r: &Run, name: &str) -> f64 {
    r.states[p.components[p.find(name).unwrap()].state.unwrap()]
}

/// A board with the given step and record interval.
fn board(step: f64, components: &str, wires: &str, pots: &str, extra: &str) -> String {
    format!(
        r#"Board(
    title: "shaping",
    machine: (step: {step}, record_interval: {step}),
    time: (problem_per_macsec: 1.0, problem_unit: "s", real_seconds_per_macsec: 1.0),
    components: [{components}],
    wires: [{wires}],
    pots: {{{pots}}},
    {extra}
)"#
    )
}

/// The oscillator `X = A cos τ`, `V = −A sin τ` (two integrators and an
/// inverter in a loop), as components and wires.
fn oscillator(amplitude: f64) -> (String, String) {
    (
        format!(
            r#"Integrator(name: "X", inputs: [1], ic: Volts({amplitude:?})),
               Integrator(name: "V", inputs: [1]),
               Inverter(name: "NV"),"#
        ),
        r#"("NV", "X.in1"), ("X", "V.in1"), ("V", "NV.in"),"#.to_string(),
    )
}

/// Simpson's rule (which RK4 is, on a function of time alone) over a step
/// of `h` containing a corner where the slope jumps by `jump` errs by at
/// most `|jump| h² / 24` (worst with the corner mid-step).
fn corner_error(jump: f64, h: f64) -> f64 {
    jump.abs() * h * h / 24.0
}

#[test]
fn a_clipped_sine_has_the_closed_form_integral_square() {
    // x = A cos τ clipped at ±c: over whole periods ∫clip² dτ is, per
    // quarter period, A² ∫₀^τ₁ sin² + c² (π/2 − τ₁), τ₁ = asin(c/A).
    let (a, c, periods, h) = (80.0_f64, 50.0_f64, 3.0, 0.01);
    let (osc, osc_wires) = oscillator(a);
    let text = board(
        h,
        &format!(
            r#"{osc}
            Limiter(name: "L", inputs: [1], lower: {lo:?}, upper: {c:?}),
            Squarer(name: "SQ"),
            Integrator(name: "M", inputs: [1]),"#,
            lo = -c
        ),
        &format!(r#"{osc_wires} ("X", "L.in1"), ("L", "SQ.in"), ("SQ", "M.in1"),"#),
        "",
        r#"variables: [(name: "clip", unit: "V", at: "L", volts_per_unit: -1.0)],
    meters: [(name: "clip2", integrator: "M")],
    recorder: ["X", "L"],"#,
    );
    let p = compile_text(&text).unwrap();
    let r = run_for(&p, periods * 2.0 * PI);
    let got = bookkeeping::readings(&p, &r.meters)[0]
        .integral_square
        .unwrap();
    let t1 = (c / a).asin();
    let quarter = a * a * (t1 / 2.0 - (2.0 * t1).sin() / 4.0) + c * c * (PI / 2.0 - t1);
    let exact = 4.0 * periods * quarter;
    // The integrand clip² has a corner at each of the 4 clip instants per
    // period, its slope jumping by 2c·√(A² − c²).
    let jump = 2.0 * c * (a * a - c * c).sqrt();
    let bound = 4.0 * periods * corner_error(jump, h);
    let err = (got - exact).abs();
    assert!(
        err <= bound,
        "∫clip² = {got} vs {exact}: error {err:e} > bound {bound:e}"
    );
    assert_rel(got, exact, 2e-6, "clipped sine ∫clip² dτ");
    // It did clip, at the set bounds and nowhere else.
    let l = channel(&p, &r, "L");
    let (lo, hi) = l
        .iter()
        .fold((0.0_f64, 0.0_f64), |(lo, hi), &v| (lo.min(v), hi.max(v)));
    assert_eq!((lo, hi), (-c, c));
    for (&x, &v) in channel(&p, &r, "X").iter().zip(l) {
        assert_eq!(v, (-x).clamp(-c, c));
    }
}

/// The board that sweeps `x = 10τ − 100` V through a table of `x²/100` at
/// every 25 V (exact in binary), the time base listed after what it feeds.
fn square_law_sweep(h: f64) -> String {
    let points: Vec<String> = (-4..=4)
        .map(|k| {
            let x = 25.0 * f64::from(k);
            format!("({x:?}, {:?})", x * x / 100.0)
        })
        .collect();
    board(
        h,
        &format!(
            r#"Summer(name: "S", inputs: [10, 1]),
            FunctionGenerator(name: "DFG", breakpoints: [{}]),
            Reference(name: "REF+", polarity: Plus),
            TimeBase(name: "T", rate: -1.0, start: 0.0),"#,
            points.join(", ")
        ),
        r#"("T", "S.in1"), ("REF+", "S.in2"), ("S", "DFG.in"),"#,
        "",
        r#"recorder: ["S", "DFG"],"#,
    )
}

#[test]
fn a_square_law_table_is_exact_at_its_breakpoints_and_the_chord_between() {
    // Step 1/128: every sample time, ramp voltage and breakpoint is exact
    // in binary, so the sweep lands on each breakpoint exactly.
    let p = compile_text(&square_law_sweep(1.0 / 128.0)).unwrap();
    let r = run_for(&p, 20.0);
    let (xs, ys) = (channel(&p, &r, "S"), channel(&p, &r, "DFG"));
    assert_eq!(xs.len(), 20 * 128 + 1);
    let mut on_breakpoints = 0;
    let mut widest = 0.0_f64;
    for (k, (&x, &y)) in xs.iter().zip(ys).enumerate() {
        assert_eq!(x, 10.0 * k as f64 / 128.0 - 100.0, "the ramp at sample {k}");
        if x % 25.0 == 0.0 {
            assert_eq!(y, x * x / 100.0, "at the breakpoint x = {x}");
            on_breakpoints += 1;
        }
        // The chord through the neighbouring breakpoints.
        let left = (x / 25.0).floor().min(3.0) * 25.0;
        let right = left + 25.0;
        let chord = (left * left * (right - x) + right * right * (x - left)) / (25.0 * 100.0);
        assert!((y - chord).abs() <= 1e-12, "x = {x}: {y} vs chord {chord}");
        widest = widest.max(y - x * x / 100.0);
    }
    assert_eq!(on_breakpoints, 9);
    // The chord lies above the parabola by at most (25/2)²/100 at mid-segment.
    assert!((widest - 1.5625).abs() < 1e-12, "{widest}");
    assert!(r.overloads.is_empty(), "{:?}", r.overloads);
}

#[test]
fn beyond_its_table_the_function_generator_extrapolates_and_overloads() {
    // Past x = 100 V the last segment (slope (100 − 56.25)/25 = 1.75)
    // continues: at x = 110 V, y = 117.5 V, past the reference.
    let p = compile_text(&square_law_sweep(1.0 / 128.0)).unwrap();
    let r = run_for(&p, 21.0);
    let (x, y) = (channel(&p, &r, "S"), channel(&p, &r, "DFG"));
    assert_eq!(*x.last().unwrap(), 110.0);
    assert_eq!(*y.last().unwrap(), 117.5);
    let dfg = p.find("DFG").unwrap();
    let o = r
        .overloads
        .iter()
        .find(|o| o.component == dfg)
        .expect("overload");
    // y = 100 + 1.75 (10τ − 200) passes 100 V just after τ = 20.
    assert!(
        o.first_at > 20.0 && o.first_at <= 20.0 + 1.0 / 128.0,
        "{o:?}"
    );
}

#[test]
fn an_absolute_value_table_integrates_a_sine_to_four_a_per_period() {
    // y = |x| from three breakpoints, x = A cos τ: ∫|x| dτ = 4A per period.
    let (a, periods, h) = (80.0_f64, 3.0, 0.01);
    let (osc, osc_wires) = oscillator(a);
    let text = board(
        h,
        &format!(
            r#"{osc}
            FunctionGenerator(name: "ABS", breakpoints: [(-100.0, 100.0), (0.0, 0.0), (100.0, 100.0)]),
            Integrator(name: "I", inputs: [1]),"#
        ),
        &format!(r#"{osc_wires} ("X", "ABS.in"), ("ABS", "I.in1"),"#),
        "",
        "",
    );
    let p = compile_text(&text).unwrap();
    let r = run_for(&p, periods * 2.0 * PI);
    let got = -state(&p, &r, "I");
    let exact = 4.0 * a * periods;
    // Two corners per period, where the slope jumps by 2A.
    let bound = 2.0 * periods * corner_error(2.0 * a, h);
    let err = (got - exact).abs();
    assert!(err <= bound, "∫|x| = {got} vs {exact}: {err:e} > {bound:e}");
    assert_rel(got, exact, 1e-6, "∫|A cos τ| dτ");
}

#[test]
fn a_ramp_through_a_first_order_lag_follows_the_closed_form() {
    // T y' = r τ − y, y(0) = 0: y = r (τ − T + T e^(−τ/T)). The ramp is
    // carried inverted (rate −r) so the integrator's inversion restores it.
    let (rate, tc, h) = (5.0_f64, 2.0_f64, 0.01);
    let text = small_board(
        &format!(
            r#"TimeBase(name: "R", rate: {:?}, start: 0.0),
            Pot(name: "P_IN"), Pot(name: "P_FB"),
            Integrator(name: "Y", inputs: [1, 1])"#,
            -rate
        ),
        r#"("R", "P_IN.in"), ("P_IN", "Y.in1"), ("Y", "P_FB.in"), ("P_FB", "Y.in2")"#,
        &format!(r#""P_IN": {k:?}, "P_FB": {k:?}"#, k = 1.0 / tc),
        r#""R", "Y""#,
        10.0,
    );
    let (p, r) = run_text(&text);
    assert!(r.overloads.is_empty(), "{:?}", r.overloads);
    let (ramp, y) = (channel(&p, &r, "R"), channel(&p, &r, "Y"));
    let mut checked = 0;
    for (k, &t) in r.trace.times.iter().enumerate() {
        assert_eq!(ramp[k], -rate * t, "the ramp at τ = {t}");
        let exact = rate * (t - tc + tc * (-t / tc).exp());
        assert!(
            (y[k] - exact).abs() <= 1e-9 * rate * t.max(h),
            "y({t}) = {} vs {exact}",
            y[k]
        );
        checked += 1;
    }
    assert_eq!(checked, 1001);
}

#[test]
fn the_ramp_gust_peak_and_integral_square_on_a_first_order_lag() {
    // patchboards/examples/ramp_gust.ron: w_g = U min(τ/L, 1) into T w' =
    // w_g − w. During the ramp (slope a = U/L) e = w_g − w = aT(1 −
    // e^(−τ/T)); after it e decays from its peak aT(1 − e^(−L/T)) at τ = L
    // as e^(−(τ − L)/T). The board carries e at 10 V per ft/s on E.
    let (u, l, tc) = (20.0_f64, 10.0_f64, 2.0_f64);
    let a = u / l;
    let b = load(&root().join("patchboards/examples/ramp_gust.ron"));
    let p = compile_with(&b, &[]).unwrap();
    let r = anacomp::machine::engine::run(&p);
    assert!(r.is_valid(), "{:?} {:?}", r.stop, r.overloads);
    let e_of = |t: f64| {
        if t <= l {
            a * tc * (1.0 - (-t / tc).exp())
        } else {
            a * tc * (1.0 - (-l / tc).exp()) * (-(t - l) / tc).exp()
        }
    };
    let peak_exact = e_of(l);
    let (e, w, g) = (
        channel(&p, &r, "E"),
        channel(&p, &r, "Y"),
        channel(&p, &r, "G"),
    );
    let (k_peak, peak) = e
        .iter()
        .enumerate()
        .fold((0, f64::MIN), |m, (k, &v)| if v > m.1 { (k, v) } else { m });
    assert!(
        (r.trace.times[k_peak] - l).abs() < 1e-9,
        "peak at τ = {}",
        r.trace.times[k_peak]
    );
    assert_rel(peak / 10.0, peak_exact, 1e-9, "peak of w_g − w");
    // The gust alleviation factor: the peak is U·(T/L)(1 − e^(−L/T)).
    assert_rel(
        peak_exact,
        u * tc / l * (1.0 - (-l / tc).exp()),
        1e-15,
        "factor",
    );
    for (k, &t) in r.trace.times.iter().enumerate() {
        assert_eq!(-g[k], (a * t).min(u), "the ramp gust at τ = {t}");
        let w_exact = (a * t).min(u) - e_of(t);
        assert!(
            (w[k] - w_exact).abs() <= 1e-9 * u,
            "w({t}) = {} vs {w_exact}",
            w[k]
        );
    }
    // ∫e² dt: the ramp's part a²T²[L − 2T(1 − e^(−L/T)) + T/2 (1 −
    // e^(−2L/T))], and the tail's peak² T/2.
    let ramp = a
        * a
        * tc
        * tc
        * (l - 2.0 * tc * (1.0 - (-l / tc).exp()) + tc / 2.0 * (1.0 - (-2.0 * l / tc).exp()));
    let exact = ramp + peak_exact * peak_exact * tc / 2.0;
    let got = bookkeeping::readings(&p, &r.meters)[0]
        .integral_square
        .unwrap();
    assert_rel(got, exact, 1e-9, "∫(w_g − w)² dt");
}

/// A small board around one component to reject.
fn reject(component: &str, wires: &str) -> String {
    let e = compile_text(&format!(
        r#"Board(
    title: "reject",
    time: (problem_per_macsec: 1.0, problem_unit: "s", real_seconds_per_macsec: 1.0),
    components: [
        Reference(name: "R", polarity: Plus),
        {component},
    ],
    wires: [{wires}],
)"#
    ))
    .expect_err("should be rejected");
    e.to_string()
}

#[test]
fn a_reversed_limiter_is_rejected_where_it_stands() {
    let e = reject(
        r#"Limiter(name: "L", inputs: [1], lower: 50.0, upper: -50.0)"#,
        r#"("R", "L.in1")"#,
    );
    assert!(
        e.contains("test.ron:6:23: `L`: lower limit 50 V is not below upper limit -50 V"),
        "{e}"
    );
    assert!(e.contains("hint: set lower < upper"), "{e}");
}

#[test]
fn a_limiter_bound_beyond_the_reference_is_rejected() {
    let e = reject(
        r#"Limiter(name: "L", inputs: [1], lower: -150.0, upper: 50.0)"#,
        r#"("R", "L.in1")"#,
    );
    assert!(
        e.contains("test.ron:6:23: `L`: lower limit -150 V is beyond the ±100 V reference"),
        "{e}"
    );
}

#[test]
fn an_unsorted_function_table_is_rejected_where_it_stands() {
    let e = reject(
        r#"FunctionGenerator(name: "DFG", breakpoints: [(0.0, 0.0), (-50.0, 25.0), (100.0, 100.0)])"#,
        r#"("R", "DFG.in")"#,
    );
    assert!(
        e.contains(
            "test.ron:6:33: `DFG`: breakpoints are not in increasing x: point 2 (x = -50) does not exceed point 1 (x = 0)"
        ),
        "{e}"
    );
    assert!(
        e.contains("hint: list the breakpoints from the most negative x"),
        "{e}"
    );
}

#[test]
fn a_function_table_of_one_point_is_rejected_where_it_stands() {
    let e = reject(
        r#"FunctionGenerator(name: "DFG", breakpoints: [(0.0, 0.0)])"#,
        r#"("R", "DFG.in")"#,
    );
    assert!(
        e.contains(
            "test.ron:6:33: `DFG`: function generator `DFG` has 1 breakpoint; a table needs at least 2"
        ),
        "{e}"
    );
}

#[test]
fn a_time_base_that_is_not_finite_is_rejected() {
    let e = reject(r#"TimeBase(name: "T", rate: inf, start: 0.0)"#, "");
    assert!(
        e.contains("test.ron:6:24: `T`: ramp rate inf V per macsec is not finite"),
        "{e}"
    );
}

#[test]
fn the_linear_analysis_refuses_each_shaping_element_in_the_dynamics_by_name() {
    for (file, kind, name) in [
        ("limiter", "limiter", "L"),
        ("function_generator", "function generator", "DFG"),
        ("ramp_gust", "limiter", "G"),
    ] {
        let b = load(&root().join(format!("patchboards/examples/{file}.ron")));
        let p = compile_with(&b, &[]).unwrap();
        let err = LinearModel::extract(&p).unwrap_err().to_string();
        assert!(
            err.contains(&format!("through a {kind} (`{name}`)")),
            "{file}: {err}"
        );
    }
    // A time base straight into a lag, Y' = −(τ + Y/2): the ramp forces
    // the dynamics, so it is no linear time-invariant board either.
    let text = small_board(
        r#"TimeBase(name: "T", rate: 1.0), Integrator(name: "Y", inputs: [1, 1]), Pot(name: "P")"#,
        r#"("T", "Y.in1"), ("Y", "P.in"), ("P", "Y.in2")"#,
        r#""P": 0.5"#,
        r#""Y""#,
        1.0,
    );
    let (p, r) = run_text(&text);
    // Y = −2τ + 4(1 − e^(−τ/2)).
    let exact = -2.0 + 4.0 * (1.0 - (-0.5_f64).exp());
    assert!(
        (r.states[0] - exact).abs() < 1e-10,
        "{} vs {exact}",
        r.states[0]
    );
    let err = LinearModel::extract(&p).unwrap_err().to_string();
    assert!(
        err.contains("`Y` feeds the board's dynamics through a time base (`T`)"),
        "{err}"
    );
}

#[test]
fn linearised_slopes_are_the_local_ones() {
    // Around x: the limiter passes −1 inside its bounds and 0 beyond; the
    // table's slope is that of the segment x is on.
    let text = small_board(
        r#"Integrator(name: "X", inputs: [1], ic: Volts(20.0)), Pot(name: "P"),
        Limiter(name: "L", inputs: [1], lower: -30.0, upper: 30.0),
        FunctionGenerator(name: "DFG", breakpoints: [(-100.0, 0.0), (0.0, 0.0), (50.0, 25.0), (100.0, 100.0)])"#,
        r#"("X", "P.in"), ("P", "X.in1"), ("X", "L.in1"), ("X", "DFG.in")"#,
        r#""P": 0.0"#,
        r#""X""#,
        1.0,
    );
    let p = compile_text(&text).unwrap();
    let slope = |x: f64, name: &str| {
        let term = p.components[p.find(name).unwrap()].term.unwrap();
        p.basis_jacobian(&[x])[term][0]
    };
    assert_eq!(slope(20.0, "L"), -1.0);
    assert_eq!(slope(-30.0, "L"), -1.0);
    assert_eq!(slope(40.0, "L"), 0.0);
    assert_eq!(slope(-40.0, "L"), 0.0);
    assert_eq!(slope(-120.0, "DFG"), 0.0);
    assert_eq!(slope(20.0, "DFG"), 0.5);
    assert_eq!(slope(50.0, "DFG"), 1.5);
    assert_eq!(slope(120.0, "DFG"), 1.5);
}

// ------------------------------------------- corners inside the RK4 step

/// `x'' = a(x)` with `a` piecewise linear through `(xs, ys)` (end segments
/// extrapolated), from `(x0, v0)` to `t_end`, exactly: on each segment the
/// motion is a closed form (harmonic, hyperbolic or a parabola), and the
/// instant it leaves the segment is found by bisection on that closed form
/// to rounding. Independent of the emulator's stepper.
fn piecewise_oscillator(xs: &[f64], ys: &[f64], x0: f64, v0: f64, t_end: f64) -> (f64, f64) {
    let (mut x, mut v, mut t) = (x0, v0, 0.0_f64);
    let slope = |k: usize| (ys[k + 1] - ys[k]) / (xs[k + 1] - xs[k]);
    let accel = |k: usize, x: f64| ys[k] + (x - xs[k]) * slope(k);
    let last = xs.len() - 2;
    while t < t_end {
        // The segment the motion is on: the one containing x, at a
        // breakpoint the one it moves into.
        let rising =
            v > 0.0 || (v == 0.0 && accel(xs[1..].partition_point(|&b| b <= x).min(last), x) > 0.0);
        let k = if rising {
            xs[1..].partition_point(|&b| b <= x)
        } else {
            xs[1..].partition_point(|&b| b < x)
        }
        .min(last);
        let (lo, hi) = (
            if k == 0 { f64::NEG_INFINITY } else { xs[k] },
            if k == last { f64::INFINITY } else { xs[k + 1] },
        );
        let (s, a0) = (slope(k), accel(k, x));
        // u = x − x*, u'' = s u about the segment line's zero x*; s = 0 is
        // a constant acceleration.
        let path = |tau: f64| -> (f64, f64) {
            if s == 0.0 {
                return (x + v * tau + 0.5 * a0 * tau * tau, v + a0 * tau);
            }
            let (w, u0) = (s.abs().sqrt(), a0 / s);
            let (c, sn, dsn) = if s < 0.0 {
                ((w * tau).cos(), (w * tau).sin(), -(w * tau).sin())
            } else {
                ((w * tau).cosh(), (w * tau).sinh(), (w * tau).sinh())
            };
            (x - u0 + u0 * c + v / w * sn, u0 * w * dsn + v * c)
        };
        let inside = |tau: f64| (lo..=hi).contains(&path(tau).0);
        let left = t_end - t;
        let dt = 1e-3;
        let mut a = 0.0_f64;
        let exit = loop {
            let b = (a + dt).min(left);
            if !inside(b) {
                break Some((a, b));
            }
            if b >= left {
                break None;
            }
            a = b;
        };
        let Some((mut a, mut b)) = exit else {
            (x, v) = path(left);
            break;
        };
        for _ in 0..200 {
            let mid = 0.5 * (a + b);
            if inside(mid) { a = mid } else { b = mid }
        }
        let (_, vb) = path(b);
        x = if path(b).0 > hi { hi } else { lo };
        v = vb;
        t += b;
    }
    (x, v)
}

/// The worst error, over `X` and `V` at `t_end`, of `board` at steps
/// 1/32 … 1/256 macsec against `exact` (`(x, x')` there; `V` = −x'), and
/// the convergence orders between successive halvings.
fn orders(p: &Program, t_end: f64, exact: (f64, f64)) -> (Vec<f64>, Vec<f64>) {
    let errors: Vec<f64> = [32.0, 64.0, 128.0, 256.0]
        .iter()
        .map(|n| {
            let mut request = RunRequest::unrecorded(p);
            request.options.step = 1.0 / n;
            request.options.max_time = t_end;
            request.options.settle_window = 1e9;
            let r = run_with(p, &request);
            assert!(matches!(r.stop, Stop::TimeLimit { .. }), "{:?}", r.stop);
            let (x, v) = (state(p, &r, "X"), state(p, &r, "V"));
            (x - exact.0).abs().max((v + exact.1).abs())
        })
        .collect();
    let orders = errors.windows(2).map(|e| (e[0] / e[1]).log2()).collect();
    (errors, orders)
}

#[test]
fn a_pendulum_through_a_ten_segment_sine_generator_converges_at_fourth_order() {
    // patchboards/examples/pendulum.ron: x'' = f(x), f the DFG's table.
    let p = compile_with(
        &load(&root().join("patchboards/examples/pendulum.ron")),
        &[],
    )
    .unwrap();
    let xs: Vec<f64> = (0..=10).map(|k| -100.0 + 20.0 * f64::from(k)).collect();
    let ys = [
        0.0, 29.3893, 47.5528, 47.5528, 29.3893, 0.0, -29.3893, -47.5528, -47.5528, -29.3893, 0.0,
    ];
    // The board's generator is this table, at every breakpoint and between.
    let term = p.components[p.find("SIN").unwrap()].term.unwrap();
    let Term::Nonlinear { op, .. } = &p.basis[term] else {
        panic!("the generator is a nonlinear term")
    };
    for (k, (&x, &y)) in xs.iter().zip(&ys).enumerate() {
        assert_eq!(op.eval(&[x], Clock::default()), y, "breakpoint {k}");
    }
    // Three and a half swings, through 60 corners.
    let t_end = 20.0;
    let exact = piecewise_oscillator(&xs, &ys, 70.0, 0.0, t_end);
    let (errors, orders) = orders(&p, t_end, exact);
    for o in &orders {
        assert!(
            (3.5..=4.5).contains(o),
            "errors {errors:?}, orders {orders:?}"
        );
    }
    // Within 1e-9 of the swing at h = 1/128 macsec.
    assert!(errors[2] < 70e-9, "error at h = 1/128: {:e}", errors[2]);
}

#[test]
fn an_oscillator_with_a_saturating_spring_through_a_limiter_converges_at_fourth_order() {
    // x'' = −sat(x), sat bound at ±30 V: parabolas outside, harmonic inside.
    let text = board(
        0.01,
        r#"Integrator(name: "V", inputs: [1]),
           Integrator(name: "X", inputs: [1], ic: Volts(70.0)),
           Limiter(name: "L", inputs: [1], lower: -30.0, upper: 30.0),"#,
        r#"("L", "V.in1"), ("V", "X.in1"), ("X", "L.in1"),"#,
        "",
        r#"recorder: ["X"],"#,
    );
    let p = compile_text(&text).unwrap();
    let t_end = 20.0;
    let exact = piecewise_oscillator(
        &[-100.0, -30.0, 30.0, 100.0],
        &[30.0, 30.0, -30.0, -30.0],
        70.0,
        0.0,
        t_end,
    );
    let (errors, orders) = orders(&p, t_end, exact);
    for o in &orders {
        assert!(
            (3.5..=4.5).contains(o),
            "errors {errors:?}, orders {orders:?}"
        );
    }
    // Within 1e-9 of the swing at h = 1/128 macsec.
    assert!(errors[2] < 70e-9, "error at h = 1/128: {:e}", errors[2]);
}

/// A piecewise op seen as a plain one: evaluated at every stage, its
/// corners not located (what the stepper did before).
#[derive(Debug)]
struct Unlocated(Arc<dyn Op>);

impl Op for Unlocated {
    fn name(&self) -> &'static str {
        self.0.name()
    }

    fn eval(&self, inputs: &[f64], clock: Clock) -> f64 {
        self.0.eval(inputs, clock)
    }

    fn slopes(&self, inputs: &[f64], slopes: &mut [f64]) {
        self.0.slopes(inputs, slopes)
    }
}

#[test]
fn without_its_corners_located_the_pendulum_loses_its_order() {
    // The guard on the test above: the same board with the generator's
    // corners not located errs by orders of magnitude more, irregularly.
    let located = compile_with(
        &load(&root().join("patchboards/examples/pendulum.ron")),
        &[],
    )
    .unwrap()
    .program;
    let mut plain = located.clone();
    for term in &mut plain.basis {
        if let Term::Nonlinear { op, .. } = term {
            *op = Arc::new(Unlocated(op.clone()));
        }
    }
    let xs: Vec<f64> = (0..=10).map(|k| -100.0 + 20.0 * f64::from(k)).collect();
    let ys = [
        0.0, 29.3893, 47.5528, 47.5528, 29.3893, 0.0, -29.3893, -47.5528, -47.5528, -29.3893, 0.0,
    ];
    let exact = piecewise_oscillator(&xs, &ys, 70.0, 0.0, 20.0);
    let (fine, _) = orders(&located, 20.0, exact);
    let (coarse, plain_orders) = orders(&plain, 20.0, exact);
    for (f, c) in fine.iter().zip(&coarse) {
        assert!(*c > 1000.0 * f, "located {fine:?}, not located {coarse:?}");
    }
    assert!(
        plain_orders.iter().any(|o| *o < 3.0),
        "not located: orders {plain_orders:?}"
    );
}
