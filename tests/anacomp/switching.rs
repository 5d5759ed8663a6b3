//! The comparator's switch and the noise generator against closed forms:
//! the bang-bang oscillator's parabolas, a piecewise-harmonic oscillator's
//! fourth-order convergence across switchings, a sliding relay's Filippov
//! average, the held Gaussian sequence's moments, and the exact variance of
//! filtered held noise; with their rejections and the linear analysis's
//! refusal.

use std::f64::consts::PI;

use anacomp::analysis::linear::LinearModel;
use anacomp::machine::engine::{self, Run, RunRequest};
use anacomp::machine::program::Program;
use anacomp::machine::setup::Compiled;

use crate::helpers::{channel, compile_text, compile_with, load, root, run_text, small_board};

/// Runs `p` for `time` macsecs at step `h`, never settling, recording
/// `channels` every `every` macsecs.
fn run_for(p: &Program, h: f64, time: f64, every: f64, channels: &[&str]) -> Run {
    let mut request = RunRequest::new(p);
    request.options.step = h;
    request.options.max_time = time;
    request.options.settle_window = 1e9;
    request.options.record_interval = every;
    request.channels = channels.iter().map(|c| p.find(c).expect(c)).collect();
    request.max_samples = 1 << 22;
    engine::run_with(p, &request)
}

/// The state held by integrator `name`.
fn state(p: &Program, name: &str) -> usize {
    p.components[p.find(name).expect(name)]
        .state
        .expect("an integrator")
}

// ---------------------------------------------------------------- relay

/// The shipped relay oscillator: `x'' = −A·sign(x)` with X = x volts,
/// V = −x'; A = 0.3 × 100 V per macsec², X0 = 0.5 × 100 V.
fn relay_oscillator() -> Compiled {
    compile_with(
        &load(&root().join("patchboards/examples/relay_oscillator.ron")),
        &[],
    )
    .unwrap()
}

const A: f64 = 30.0;
const X0: f64 = 50.0;

/// The bang-bang oscillator's closed form from `x(0) = X0`, `x'(0) = 0`:
/// `(x, x')` at `t`, a chain of parabolas of quarter period `q = √(2X0/A)`.
fn bang_bang(t: f64) -> (f64, f64) {
    let q = (2.0 * X0 / A).sqrt();
    let s = t.rem_euclid(4.0 * q);
    if s < q {
        (X0 - A * s * s / 2.0, -A * s)
    } else if s < 3.0 * q {
        let r = s - q;
        (-A * q * r + A * r * r / 2.0, -A * q + A * r)
    } else {
        let r = s - 3.0 * q;
        (A * q * r - A * r * r / 2.0, A * q - A * r)
    }
}

#[test]
fn bang_bang_oscillator_follows_its_parabolas_to_rounding() {
    let p = relay_oscillator();
    assert_eq!(p.ic[state(&p, "X")], X0, "the board's X0");
    let q = (2.0 * X0 / A).sqrt();
    let period = 4.0 * q;
    for h in [0.01, 0.02, 0.0137] {
        let run = run_for(&p, h, 30.0, h, &["X", "V"]);
        let (xs, vs) = (&run.trace.values[0], &run.trace.values[1]);
        let times = &run.trace.times;
        // Every recorded state on the closed form: RK4 integrates each
        // parabola exactly, and the switchings are located inside steps.
        let worst = times
            .iter()
            .zip(xs.iter().zip(vs))
            .map(|(&t, (&x, &v))| {
                let (xe, de) = bang_bang(t);
                (x - xe).abs().max((-v - de).abs())
            })
            .fold(0.0, f64::max);
        assert!(worst < 1e-9 * X0, "h = {h}: worst state error {worst:e} V");
        // Zero crossings from the trace: from the sample before each, the
        // parabola with the acceleration of that side gives the instant.
        let mut crossings = Vec::new();
        for k in 0..times.len() - 1 {
            if (xs[k] >= 0.0) != (xs[k + 1] >= 0.0) {
                let (x, d) = (xs[k], -vs[k]);
                let a = if x >= 0.0 { -A } else { A };
                // x + d τ + a τ²/2 = 0, the root in (0, h].
                let disc = (d * d - 2.0 * a * x).sqrt();
                let tau = [(-d + disc) / a, (-d - disc) / a]
                    .into_iter()
                    .filter(|&r| r > -1e-12 && r <= h * (1.0 + 1e-9))
                    .fold(f64::INFINITY, f64::min);
                crossings.push(times[k] + tau);
            }
        }
        assert_eq!(crossings.len(), 8, "h = {h}: zero crossings in 30 macsecs");
        for (n, &t) in crossings.iter().enumerate() {
            let exact = (2 * n + 1) as f64 * q;
            let err = (t - exact).abs();
            assert!(
                err < 1e-9 * period,
                "h = {h}: crossing {n} at {t} vs {exact}: {err:e} macsecs (a step is {h})"
            );
        }
        // Amplitude: every extremum (x' = 0, at even multiples of q) is ±X0;
        // from the sample before it, x_ext = x − x'²/(2a).
        for k in 0..times.len() - 1 {
            let (d0, d1) = (-vs[k], -vs[k + 1]);
            if d0 != 0.0 && (d0 > 0.0) != (d1 > 0.0) {
                let a = if xs[k] >= 0.0 { -A } else { A };
                let peak = xs[k] - d0 * d0 / (2.0 * a);
                assert!(
                    (peak.abs() - X0).abs() < 1e-9 * X0,
                    "h = {h}: extremum {peak} V vs ±{X0} V"
                );
            }
        }
    }
}

/// `x'' = −ω₁² x` while `x ≥ 0`, `−ω₂² x` while `x < 0`: the switch picks
/// one of two pot-scaled feedbacks. X = x volts, V = −x'.
fn piecewise_harmonic() -> Compiled {
    let text = small_board(
        r#"Integrator(name: "X", inputs: [1], ic: Volts(50.0)),
           Integrator(name: "V", inputs: [1]),
           Inverter(name: "XN"),
           Pot(name: "P1"), Pot(name: "P2"),
           Switch(name: "SW")"#,
        r#"("V", "X.in1"), ("SW", "V.in1"), ("X", "XN.in"),
           ("XN", "P1.in"), ("XN", "P2.in"),
           ("P1", "SW.in1"), ("P2", "SW.in2"), ("X", "SW.ctl")"#,
        r#""P1": 0.81, "P2": 0.25"#,
        r#""X""#,
        30.0,
    );
    compile_text(&text).unwrap()
}

/// Its closed form: a quarter cosine of ω₁, a half sine of ω₂ (amplitude
/// X0·ω₁/ω₂), a quarter sine of ω₁; `(x, x')` at `t`.
fn piecewise_harmonic_exact(t: f64) -> (f64, f64) {
    let (w1, w2, x0) = (0.9, 0.5, 50.0);
    let q1 = PI / (2.0 * w1);
    let half2 = PI / w2;
    let s = t.rem_euclid(2.0 * q1 + half2);
    if s < q1 {
        (x0 * (w1 * s).cos(), -x0 * w1 * (w1 * s).sin())
    } else if s < q1 + half2 {
        let r = s - q1;
        let b = x0 * w1 / w2;
        (-b * (w2 * r).sin(), -b * w2 * (w2 * r).cos())
    } else {
        let r = s - q1 - half2;
        (x0 * (w1 * r).sin(), x0 * w1 * (w1 * r).cos())
    }
}

#[test]
fn switching_keeps_rk4_fourth_order() {
    let p = piecewise_harmonic();
    let (x, v) = (state(&p, "X"), state(&p, "V"));
    // 30 macsecs: three periods (9.7738 macsecs each), six switchings, none
    // on a step boundary.
    let error = |h: f64| {
        let run = run_for(&p, h, 30.0, 1.0, &[]);
        let (xe, de) = piecewise_harmonic_exact(30.0);
        (run.states[x] - xe).abs().max((-run.states[v] - de).abs())
    };
    let errors: Vec<f64> = [0.04, 0.02, 0.01].into_iter().map(error).collect();
    for pair in errors.windows(2) {
        let order = (pair[0] / pair[1]).log2();
        assert!(
            (3.7..=4.3).contains(&order),
            "observed order {order:.2} from errors {errors:?}"
        );
    }
    assert!(errors[2] < 1e-6, "{errors:?}");
}

#[test]
fn a_sliding_relay_averages_its_positions_as_filippov() {
    // x' = −SW + 10 with SW = +30 while x ≥ 0, −30 while x < 0: from
    // x(0) = 47.3 V, x falls at 20 V/macsec to 0 at t* = 2.365 macsecs, where
    // both positions drive it back (−20 and +40 V/macsec): it slides at 0,
    // the relay spending the fractions that make its mean output 10 V.
    // Z = −∫SW dτ records that mean: Z(T) = −(30 t* + 10 (T − t*)).
    let text = small_board(
        r#"Reference(name: "R+", polarity: Plus), Reference(name: "R-", polarity: Minus),
           Pot(name: "PA"), Pot(name: "PB"), Pot(name: "PBIAS"),
           Switch(name: "SW", realisation: Relay),
           Integrator(name: "X", inputs: [1, 1], ic: Volts(47.3)),
           Integrator(name: "Z", inputs: [1])"#,
        r#"("R+", "PA.in"), ("PA", "SW.in1"), ("R-", "PB.in"), ("PB", "SW.in2"),
           ("X", "SW.ctl"), ("SW", "X.in1"), ("R-", "PBIAS.in"), ("PBIAS", "X.in2"),
           ("SW", "Z.in1")"#,
        r#""PA": 0.3, "PB": 0.3, "PBIAS": 0.1"#,
        r#""X""#,
        4.0,
    );
    let p = compile_text(&text).unwrap();
    let t_star = 47.3 / 20.0;
    for h in [0.01, 0.0137] {
        let run = run_for(&p, h, 4.0, h, &["X"]);
        for (&t, &x) in run.trace.times.iter().zip(&run.trace.values[0]) {
            let exact = (47.3 - 20.0 * t).max(0.0);
            assert!(
                (x - exact).abs() < 1e-11,
                "h = {h}: x({t}) = {x} vs {exact}"
            );
        }
        let z = run.states[state(&p, "Z")];
        let exact = -(30.0 * t_star + 10.0 * (4.0 - t_star));
        assert!((z - exact).abs() < 1e-10, "h = {h}: Z = {z} vs {exact}");
    }
}

#[test]
fn linear_analysis_refuses_a_switch_in_the_dynamics() {
    let err = LinearModel::extract(&relay_oscillator())
        .unwrap_err()
        .to_string();
    assert!(err.contains("through a switch (`RELAY`)"), "{err}");
    assert!(err.contains("not linear"), "{err}");
}

// ---------------------------------------------------------------- noise

/// The shipped noise filter board with another seed.
fn noise_filter(seed: u64) -> Compiled {
    let path = root().join("patchboards/examples/noise_filter.ron");
    let text = std::fs::read_to_string(path).unwrap();
    compile_text(&text.replace("seed: 1)", &format!("seed: {seed})"))).unwrap()
}

#[test]
fn a_seed_reproduces_its_run_bit_for_bit() {
    let bits = |r: &Run| -> Vec<u64> {
        r.states
            .iter()
            .chain(r.trace.values.iter().flatten())
            .map(|v| v.to_bits())
            .collect()
    };
    let run = |seed| run_for(&noise_filter(seed), 0.01, 50.0, 0.01, &["N", "Y"]);
    let (a, b, c) = (run(1), run(1), run(2));
    assert_eq!(bits(&a), bits(&b), "the same seed twice");
    assert_ne!(a.states, c.states, "another seed");
    let (na, nc) = (&a.trace.values[0], &c.trace.values[0]);
    let same = na.iter().zip(nc).filter(|(x, y)| x == y).count();
    assert_eq!(same, 0, "seeds 1 and 2 share {same} samples");
}

/// A board with only a noise generator.
fn noise_alone(rms: f64, interval: f64, seed: u64) -> Compiled {
    compile_text(&small_board(
        &format!(r#"Noise(name: "N", rms: {rms:?}, interval: {interval:?}, seed: {seed})"#),
        "",
        "",
        r#""N""#,
        1.0,
    ))
    .unwrap()
}

#[test]
fn samples_are_held_and_independent_of_the_step() {
    let p = noise_alone(20.0, 0.05, 7);
    // One sample per step, then five steps per sample, then two.
    let coarse = run_for(&p, 0.05, 10.0, 0.05, &["N"]);
    let fine = run_for(&p, 0.01, 10.0, 0.01, &["N"]);
    let half = run_for(&p, 0.025, 10.0, 0.025, &["N"]);
    let c = &coarse.trace.values[0];
    let f = &fine.trace.values[0];
    let h = &half.trace.values[0];
    assert_eq!(c.len(), 201);
    assert_eq!(f.len(), 1001);
    for (k, &v) in c.iter().enumerate().take(200) {
        // Sample k is in force from 0.05 k to 0.05 (k + 1), bit for bit.
        for j in 0..5 {
            assert_eq!(f[5 * k + j].to_bits(), v.to_bits(), "k = {k}, step {j}");
        }
        for j in 0..2 {
            assert_eq!(
                h[2 * k + j].to_bits(),
                v.to_bits(),
                "k = {k}, half step {j}"
            );
        }
    }
    assert!(
        c.windows(2).all(|w| w[0] != w[1]),
        "a new value each sample"
    );
}

#[test]
fn samples_have_zero_mean_the_given_rms_and_gaussian_tails() {
    let sigma = 20.0;
    let p = noise_alone(sigma, 0.05, 3);
    let n = 200_000;
    let run = run_for(&p, 0.05, 0.05 * (n - 1) as f64, 0.05, &["N"]);
    let z = &run.trace.values[0];
    assert_eq!(z.len(), n);
    let nf = n as f64;
    let mean = z.iter().sum::<f64>() / nf;
    let square = z.iter().map(|v| v * v).sum::<f64>() / nf;
    let fourth = z.iter().map(|v| v.powi(4)).sum::<f64>() / nf;
    let lag1 = z.windows(2).map(|w| w[0] * w[1]).sum::<f64>() / (nf - 1.0);
    let beyond_2sigma = z.iter().filter(|v| v.abs() > 2.0 * sigma).count() as f64 / nf;
    // 4σ bands of each estimate for independent N(0, σ²) samples:
    // Var z = σ², Var z² = 2σ⁴, Var z⁴ = (105 − 9)σ⁸, Var z_k z_{k+1} = σ⁴
    // (lag products are uncorrelated with one another too).
    let s2 = sigma * sigma;
    let band = |sd: f64| 4.0 * sd / nf.sqrt();
    assert!(mean.abs() < band(sigma), "mean {mean} V");
    assert!(
        (square - s2).abs() < band(2f64.sqrt() * s2),
        "mean square {square} V² vs {s2}"
    );
    assert!(
        (fourth - 3.0 * s2 * s2).abs() < band(96f64.sqrt() * s2 * s2),
        "fourth moment {fourth} vs 3σ⁴ = {}",
        3.0 * s2 * s2
    );
    assert!(lag1.abs() < band(s2), "lag-1 mean product {lag1} V²");
    // P(|z| > 2σ) = erfc(√2).
    let p2 = 0.045_500_263_896_358_41;
    assert!(
        (beyond_2sigma - p2).abs() < band((p2 * (1.0 - p2)).sqrt()),
        "fraction beyond 2σ {beyond_2sigma} vs {p2}"
    );
}

/// The exact expected mean square of `y` over `[0, NΔ]` for `y' = (u − y)/T`,
/// `y(0) = 0`, `u` held Gaussian samples of variance `σ²` for `Δ` each.
///
/// At the sample instants `y_{k+1} = φ y_k + γ u_k` (`φ = e^{−Δ/T}`,
/// `γ = 1 − φ`), so `P_{k+1} = φ² P_k + γ² σ²` from `P_0 = 0`, the discrete
/// Lyapunov recursion (stationary `P = σ²(1 − φ)/(1 + φ)`). Inside a sample,
/// `y(kΔ + s) = e^{−s/T} y_k + (1 − e^{−s/T}) u_k` with `y_k` independent of
/// `u_k`, so `E y² = e^{−2s/T} P_k + (1 − e^{−s/T})² σ²`, averaged over the
/// interval in closed form (and checked here by Simpson's rule).
fn filtered_mean_square(sigma2: f64, delta: f64, t: f64, samples: usize) -> f64 {
    let phi = (-delta / t).exp();
    let gamma = 1.0 - phi;
    let avg_decay = t * (1.0 - phi * phi) / (2.0 * delta);
    let avg_drive = 1.0 - 2.0 * t * (1.0 - phi) / delta + avg_decay;
    let simpson = |f: &dyn Fn(f64) -> f64| {
        let m = 1000;
        let w = delta / m as f64;
        (0..=m)
            .map(|i| {
                let c = if i == 0 || i == m {
                    1.0
                } else if i % 2 == 1 {
                    4.0
                } else {
                    2.0
                };
                c * f(i as f64 * w)
            })
            .sum::<f64>()
            * w
            / 3.0
            / delta
    };
    let decay = simpson(&|s| (-2.0 * s / t).exp());
    let drive = simpson(&|s| (1.0 - (-s / t).exp()).powi(2));
    assert!((decay - avg_decay).abs() < 1e-12 && (drive - avg_drive).abs() < 1e-12);
    let mut p = 0.0;
    let mut sum = 0.0;
    for _ in 0..samples {
        sum += avg_decay * p + avg_drive * sigma2;
        p = phi * phi * p + gamma * gamma * sigma2;
    }
    let stationary = sigma2 * (1.0 - phi) / (1.0 + phi);
    assert!(
        (p - stationary).abs() < 1e-9 * stationary,
        "recursion converged"
    );
    sum / samples as f64
}

#[test]
fn filtered_noise_has_the_exact_mean_square_within_its_confidence_interval() {
    // y' = (u − y)/T on the machine: Y = −∫(N + Y)/T, T = 1 macsec, so
    // Y = −y; the meter integrates 0.1·Y²/100 (a pot keeps it in range).
    // Two steps per sample; 32 seeds of 4000 macsecs each.
    let (sigma, delta, t, length, h) = (20.0, 0.05, 1.0, 4000.0, 0.025);
    let board = |seed: u64| {
        small_board(
            &format!(
                r#"Noise(name: "N", rms: {sigma:?}, interval: {delta:?}, seed: {seed}),
                   Integrator(name: "Y", inputs: [1, 1]),
                   Squarer(name: "SQ"), Pot(name: "PM"),
                   Integrator(name: "M", inputs: [1])"#
            ),
            r#"("N", "Y.in1"), ("Y", "Y.in2"), ("Y", "SQ.in"), ("SQ", "PM.in"), ("PM", "M.in1")"#,
            r#""PM": 0.1"#,
            "",
            length,
        )
    };
    let exact = filtered_mean_square(sigma * sigma, delta, t, (length / delta).round() as usize);
    let seeds = 32;
    let estimates: Vec<f64> = (1..=seeds)
        .map(|seed| {
            let p = compile_text(&board(seed)).unwrap();
            let run = run_for(&p, h, length, length, &[]);
            assert!(run.overloads.is_empty(), "{:?}", run.overloads);
            -run.states[state(&p, "M")] * 100.0 / 0.1 / length
        })
        .collect();
    let m = seeds as f64;
    let mean = estimates.iter().sum::<f64>() / m;
    let var = estimates.iter().map(|e| (e - mean).powi(2)).sum::<f64>() / (m - 1.0);
    let se = (var / m).sqrt();
    // The run-to-run spread against the one a correlation time predicts:
    // for a process of correlation time T, Var(mean of y² over L) ≈
    // 2P²T/L; the seeds' spread must agree within its own uncertainty.
    let predicted = (2.0 * exact * exact * t / length).sqrt();
    let spread = var.sqrt();
    assert!(
        (0.5..2.0).contains(&(spread / predicted)),
        "spread {spread} vs predicted {predicted}"
    );
    assert!(
        (mean - exact).abs() < 4.0 * se,
        "mean square {mean} V² vs exact {exact} V² (4σ = {})",
        4.0 * se
    );
    assert!(4.0 * se < 0.03 * exact, "the band is tight: ±{}", 4.0 * se);
}

// ------------------------------------------------- hysteresis

/// `patchboards/examples/hysteresis_relay.ron` with `P_K` at `k`: X' = −S,
/// S = ±A from a relay whose control is X + k·S, dead band D.
fn hysteresis_relay(k: f64) -> Compiled {
    compile_with(
        &load(&root().join("patchboards/examples/hysteresis_relay.ron")),
        &[("P_K", k)],
    )
    .unwrap()
}

/// The relay's dead band, volts, and its rate, volts per macsec.
const D: f64 = 20.0;
const RATE: f64 = 10.0;

/// The triangle X(t) from X(0) = 0, falling first: it turns at
/// `±a`, `a = D/2 + k·A`, the first time at `a/A`, period `4a/A`.
fn triangle(k: f64, t: f64) -> f64 {
    let a = D / 2.0 + k * RATE;
    let (t1, period) = (a / RATE, 4.0 * a / RATE);
    if t < t1 {
        return -RATE * t;
    }
    let s = (t - t1).rem_euclid(period);
    if s < period / 2.0 {
        -a + RATE * s
    } else {
        a - RATE * (s - period / 2.0)
    }
}

#[test]
fn a_relay_with_hysteresis_oscillates_at_the_closed_form_period() {
    // k = 0: the dead band alone, thresholds ±D/2 on X, period 2D/A = 4;
    // k = 0.5: the relay also drives its own control, ±(D/2 + kA), period 6.
    for (k, period) in [
        (0.0, 2.0 * D / RATE),
        (0.5, 4.0 * (D / 2.0 + 0.5 * RATE) / RATE),
    ] {
        let p = hysteresis_relay(k);
        for h in [0.01, 0.0137] {
            let run = run_for(&p, h, 30.0, h, &["X", "RELAY"]);
            let (xs, times) = (&run.trace.values[0], &run.trace.times);
            // Rising zero crossings, interpolated: X is a straight line
            // there (the turns are at ±a, far from 0).
            let ups: Vec<f64> = (0..times.len() - 1)
                .filter(|&i| xs[i] < 0.0 && xs[i + 1] >= 0.0)
                .map(|i| times[i] - xs[i] * (times[i + 1] - times[i]) / (xs[i + 1] - xs[i]))
                .collect();
            let cycles = ups.len() - 1;
            assert!(
                cycles >= 4,
                "k = {k}, h = {h}: {} rising crossings",
                ups.len()
            );
            let measured = (ups[cycles] - ups[0]) / cycles as f64;
            assert!(
                ((measured - period) / period).abs() < 1e-8,
                "k = {k}, h = {h}: period {measured} vs {period}"
            );
            // Every recorded X on the triangle, and the relay's position with it.
            let a = D / 2.0 + k * RATE;
            for (i, &t) in times.iter().enumerate() {
                let exact = triangle(k, t);
                assert!(
                    (xs[i] - exact).abs() < 1e-9 * a,
                    "k = {k}, h = {h}: X({t}) = {} vs {exact}",
                    xs[i]
                );
            }
        }
    }
}

#[test]
fn a_switch_driving_its_own_control_needs_a_dead_band() {
    let board = |band: &str, feedback: &str| {
        small_board(
            &format!(
                r#"Reference(name: "R", polarity: Plus), Reference(name: "RN", polarity: Minus),
                Switch(name: "SW"{band}), Inverter(name: "N")"#
            ),
            &format!(r#"("R", "SW.in1"), ("RN", "SW.in2"), ("SW", "N.in"), {feedback}"#),
            "",
            r#""SW""#,
            1.0,
        )
    };
    let e = rejection(&board("", r#"("N", "SW.ctl")"#));
    assert!(
        e.contains("loop through switch with no integrator in it: SW → N → SW"),
        "{e}"
    );
    let e = rejection(&board(", dead_band: -1.0", r#"("N", "SW.ctl")"#));
    assert!(
        e.contains(
            "dead band -1 V must be a finite number of volts from 0 to 2 × reference (200 V)"
        ),
        "{e}"
    );
    // With a dead band its position is memory: fed its own output (a
    // latch), it rests at in1 (+100 V, ctl = +100 V) and stays there.
    let (p, r) = run_text(&board(", dead_band: 20.0", r#"("SW", "SW.ctl")"#));
    let sw = p.find("SW").unwrap();
    assert_eq!(p.outputs_at(&p.ic)[sw], 100.0);
    assert!(channel(&p, &r, "SW").iter().all(|&v| v == 100.0));
}

// ------------------------------------------------------- ground

#[test]
fn a_switch_to_ground_rectifies_a_cosine() {
    // patchboards/examples/half_wave.ron: x = 80 cos τ with a grounded spare
    // summer input; RECT = x while x ≥ 0, else the 0 V of GND.
    let p = compile_with(
        &load(&root().join("patchboards/examples/half_wave.ron")),
        &[],
    )
    .unwrap();
    let run = run_for(&p, 0.01, 20.0, 0.05, &["X", "RECT", "GND"]);
    let (xs, rs) = (&run.trace.values[0], &run.trace.values[1]);
    assert!(
        run.trace.values[2].iter().all(|&g| g == 0.0),
        "ground is 0 V"
    );
    let mut grounded = 0;
    for (k, &t) in run.trace.times.iter().enumerate() {
        let exact = 80.0 * t.cos();
        // RK4's phase error at this step: A·τ·h⁴/120 ≤ 1.4e-7 V.
        let bound = 80.0 * t * 1e-8 / 120.0 + 1e-12;
        assert!(
            (xs[k] - exact).abs() < bound,
            "X({t}) = {} vs {exact}",
            xs[k]
        );
        let want = if xs[k] >= 0.0 { xs[k] } else { 0.0 };
        assert_eq!(rs[k], want, "RECT at τ = {t}");
        grounded += usize::from(xs[k] < 0.0);
    }
    // About half the samples are on the grounded side.
    assert!(
        (150..250).contains(&grounded),
        "{grounded} of 400 samples grounded"
    );
}

// ---------------------------------------------------------- rejections

fn rejection(text: &str) -> String {
    compile_text(text)
        .expect_err("should be rejected")
        .to_string()
}

#[test]
fn noise_generator_rejects_negative_rms_and_zero_interval() {
    let text = small_board(
        r#"
        Noise(name: "N", rms: -1.0, interval: 0.0, seed: 1)"#,
        "",
        "",
        "",
        1.0,
    );
    let e = rejection(&text);
    assert!(
        e.contains(
            "test.ron:6:21: `N`: noise generator `N` has rms -1 V; it must be a positive number of volts"
        ),
        "{e}"
    );
    assert!(
        e.contains(
            "test.ron:6:21: `N`: noise generator `N` has interval 0 macsecs; it must be a positive time"
        ),
        "{e}"
    );
    let loud = rejection(&small_board(
        r#"Noise(name: "N", rms: 30.0, interval: 0.05, seed: 1)"#,
        "",
        "",
        "",
        1.0,
    ));
    assert!(
        loud.contains("more than a quarter of the ±100 V reference") && loud.contains("3.33σ"),
        "{loud}"
    );
}

#[test]
fn switch_with_a_jack_missing_is_rejected() {
    let text = small_board(
        r#"
        Reference(name: "R", polarity: Plus),
        Switch(name: "SW")"#,
        r#"("R", "SW.in1"), ("R", "SW.in2")"#,
        "",
        "",
        1.0,
    );
    let e = rejection(&text);
    assert!(
        e.contains("test.ron:7:22: `SW`: input `SW.ctl` is wired to nothing"),
        "{e}"
    );
}
