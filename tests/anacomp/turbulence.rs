//! Random turbulence on the machine (`anacomp::study::turbulence`): Etkin's theorem
//! by experiment on the Fig. 3 board, against the closed form; the exact
//! expectations of the noise-driven boards against closed forms and the
//! paper's physical equations; seeds; the Student-t points; refusals; and
//! the charts.

use std::path::Path;

use anacomp::analysis::linear::{FrequencyModel, LinearModel};
use anacomp::analysis::spectrum::Spectrum;
use anacomp::machine::board::{self, LoadedBoard, LoadedSheet};
use anacomp::machine::compiler::{self, Settings};
use anacomp::present::render;
use anacomp::present::turbulence as plots;
use anacomp::study::turbulence::{self, Request, TurbulenceError, student_t_quantile};

use crate::exact::{CRUISE, Flight, LANDING, airplane_exact, second_order_integral_square};
use crate::helpers::{assert_rel, load, root};

fn shipped(name: &str) -> LoadedBoard {
    load(&root().join("patchboards").join(name))
}

fn sheet(name: &str) -> LoadedSheet {
    board::load_sheet(&root().join("patchboards").join(name)).unwrap()
}

fn settings<'a>(sheet: Option<&'a LoadedSheet>, k: [f64; 4]) -> Settings<'a> {
    Settings {
        sheet,
        overrides: vec![],
        sets: ["K1", "K2", "K3", "K4"]
            .iter()
            .zip(k)
            .map(|(n, v)| (n.to_string(), v))
            .collect(),
        profile: None,
        seed: None,
    }
}

/// `∫x² dt` of `x'' + 1.2x' + x = 10 e^(−0.1t)`: by Etkin's theorem the
/// mean square of `x` in turbulence of the spectrum `100/(π(0.01 + ω²))`.
fn etkin_fig3() -> f64 {
    second_order_integral_square(1.2, 10.0, 0.1)
}

#[test]
fn fig3_turbulence_mean_square_is_the_exponential_gusts_integral_square() {
    // 16 runs of 6000 macsecs (9.6 million RK4 steps). One run's mean
    // square scatters by about √(20/L) ≈ 6 %, so the mean of 16 by 1.5 %.
    let b = shipped("fig3_turbulence.ron");
    let t = turbulence::run(&b, &Settings::default(), &Request::new(6000.0, 16, 1)).unwrap();
    let m = &t.meters[0];
    let se = m.standard_error.unwrap();
    let (lo, hi) = m.ci95.unwrap();
    let exact = etkin_fig3();
    // The interval is the runs' own: mean ± t₀.₉₇₅(15) s/√16.
    assert_rel(
        hi - m.mean,
        student_t_quantile(0.95, 15.0) * se,
        1e-12,
        "half-width",
    );
    assert!(
        lo <= exact && exact <= hi,
        "mean square of x {} ± {} (95 %) against Etkin's {exact}",
        m.mean,
        hi - m.mean
    );
    assert!(
        hi - m.mean < 0.04 * exact,
        "the interval is tight: ±{}",
        hi - m.mean
    );
    // The runs scatter as the Lyapunov analysis of the board predicts for
    // runs of this length (the sample sd of 16 is itself uncertain by 18 %).
    let e = t.exact.as_ref().unwrap();
    let predicted = e.scatter[0].unwrap() / t.averaged_problem_time().sqrt();
    let spread = se * 4.0;
    assert!(
        (0.6..1.6).contains(&(spread / predicted)),
        "spread {spread} against predicted {predicted}"
    );
    assert_eq!(m.per_run.len(), 16);
}

#[test]
fn the_default_warm_up_is_five_time_constants_on_the_record_grid() {
    // Fig. 3's slowest mode is the gust filter's pole at 0.1 per macsec
    // (its modes: 0.1 and 0.6 ± 0.8i), so five time constants are 50
    // macsecs; 5000 macsecs over 1000 points record every 5, and 50 is on
    // that grid. Computed as 5/0.09999999999999 it must not move to 55.
    let b = shipped("fig3_turbulence.ron");
    let mut r = Request::new(5000.0, 1, 1);
    r.points = 1000;
    let t = turbulence::run(&b, &Settings::default(), &r).unwrap();
    assert_eq!(t.warm_up, 50.0);
}

#[test]
fn fig3_turbulence_board_realises_etkins_spectrum_exactly() {
    // The continuous white-noise value of the board (its filter gain, noise
    // density σ²Δ/π and scale factors, one-sided) is the closed form; the
    // held samples lose only (ωΔ)²/12 of the spectrum where x has almost
    // none of its variance.
    let b = shipped("fig3_turbulence.ron");
    let p = compiler::compile(&b, &Settings::default()).unwrap();
    let e = turbulence::exact(&p).unwrap();
    assert_rel(e.white[0].unwrap(), etkin_fig3(), 1e-9, "white noise");
    assert_rel(e.held[0], etkin_fig3(), 2e-5, "held samples");
    assert!(e.held[0] < e.white[0].unwrap(), "holding loses variance");
    // The filter's output f has variance A²/(2a) = 500 (white), 0.5 V per
    // unit; nothing comes near ±100 V: every rms is below 12 V (8σ).
    let f = p.find("F").unwrap();
    let rms_f = e.amplifier_rms.iter().find(|(c, _)| *c == f).unwrap().1;
    assert_rel(rms_f * rms_f / 0.25, 500.0, 2e-3, "variance of f");
    assert!(
        e.amplifier_rms.iter().all(|(_, r)| *r < 12.0),
        "{:?}",
        e.amplifier_rms
    );
}

/// The held-noise mean square of `y' = (u − y)/T`, `u` held Gaussian of
/// variance `σ²` for `Δ`, in closed form: at the sample instants
/// `y_{k+1} = φ y_k + (1 − φ) u_k`, `φ = e^(−Δ/T)`, so the stationary
/// `P = σ²(1 − φ)/(1 + φ)`; inside an interval
/// `E y² = e^(−2s/T) P + (1 − e^(−s/T))² σ²`, averaged over `s ∈ [0, Δ)`.
fn held_first_order(sigma2: f64, delta: f64, t: f64) -> f64 {
    let phi = (-delta / t).exp();
    let p = sigma2 * (1.0 - phi) / (1.0 + phi);
    let decay = t * (1.0 - phi * phi) / (2.0 * delta);
    let drive = 1.0 - 2.0 * t * (1.0 - phi) / delta + decay;
    decay * p + drive * sigma2
}

#[test]
fn held_noise_expectation_matches_the_closed_form_of_a_first_order_filter() {
    // patchboards/examples/noise_filter.ron: σ = 20 V, Δ = 0.05, T = 1,
    // y at −20 V per unit.
    let b = load(&root().join("patchboards/examples/noise_filter.ron"));
    let p = compiler::compile(&b, &Settings::default()).unwrap();
    let e = turbulence::exact(&p).unwrap();
    let held = held_first_order(400.0, 0.05, 1.0) / 400.0;
    assert_rel(e.held[0], held, 1e-11, "held");
    assert_rel(
        e.white[0].unwrap(),
        400.0 * 0.05 / 2.0 / 400.0,
        1e-12,
        "white",
    );
    // The prediction of the scatter: Var(mean over L) = 2P²T/L for this
    // exponentially correlated process, P the white variance.
    let white = e.white[0].unwrap();
    assert_rel(
        e.scatter[0].unwrap(),
        (2.0 * white * white).sqrt(),
        1e-9,
        "scatter",
    );
}

/// The paper's gain sets: none, and the best of each flight condition.
const CRUISE_BEST: [f64; 4] = [0.44, 0.40, 250.0, 0.0];
const LANDING_BEST: [f64; 4] = [0.30, 0.25, 170.0, 0.0];

#[test]
fn airplane_turbulence_boards_pair_with_the_exponential_gust() {
    // Etkin's pairing on the machine: the white-noise mean squares of the
    // noise-driven board are the integral squares of the paper's physical
    // equations in the exponential gust (exact.rs, no board); the held
    // samples lose at most 0.3 % here.
    let b = shipped("airplane_turbulence.ron");
    let cases: [(&str, Flight, [f64; 4]); 4] = [
        ("cruise_turbulence.ron", CRUISE, [0.0; 4]),
        ("cruise_turbulence.ron", CRUISE, CRUISE_BEST),
        ("landing_turbulence.ron", LANDING, [0.0; 4]),
        ("landing_turbulence.ron", LANDING, LANDING_BEST),
    ];
    for (name, flight, k) in cases {
        let s = sheet(name);
        let p = compiler::compile(&b, &settings(Some(&s), k)).unwrap();
        let e = turbulence::exact(&p).unwrap();
        let x = airplane_exact(flight, k);
        let what = format!("{name} K = {k:?}");
        for (i, want) in [x.n2, x.q2, x.eta2].into_iter().enumerate() {
            let white = e.white[i].unwrap();
            if k == [0.0; 4] && i == 2 {
                assert!(white.abs() < 1e-15, "no autopilot, no elevator");
                continue;
            }
            assert_rel(white, want, 1e-8, &format!("meter {i} white, {what}"));
            assert_rel(e.held[i], want, 3e-3, &format!("meter {i} held, {what}"));
        }
        // Scaled so nothing overloads: every rms is below a sixth of the
        // reference.
        let worst = e.amplifier_rms.iter().fold(0.0f64, |m, r| m.max(r.1));
        assert!(worst < p.reference / 6.0, "{what}: rms {worst} V");
    }
}

#[test]
fn airplane_dryden_board_realises_the_dryden_spectrum_of_the_gust() {
    // The Dryden board's white-noise mean squares against the frequency-
    // domain mean squares ∫|G|²Φ dω of the exponential-gust board in the
    // Dryden spectrum of the same variance and scale (its transfer
    // functions, quadrature).
    let b = shipped("airplane_dryden.ron");
    let gust = shipped("airplane.ron");
    let cases = [
        ("cruise_turbulence.ron", "cruise.ron", [0.0; 4]),
        ("landing_turbulence.ron", "landing.ron", LANDING_BEST),
    ];
    for (name, gust_sheet, k) in cases {
        let s = sheet(name);
        let gs = sheet(gust_sheet);
        let p = compiler::compile(&b, &settings(Some(&s), k)).unwrap();
        let e = turbulence::exact(&p).unwrap();
        let gp = compiler::compile(&gust, &settings(Some(&gs), k)).unwrap();
        let fm = FrequencyModel::new(&gp, &LinearModel::extract(&gp).unwrap()).unwrap();
        let dryden = Spectrum::dryden_of(&fm.exponential_spectrum()).unwrap();
        for i in 0..3 {
            let want = fm.mean_square(i, &dryden);
            if want == 0.0 {
                continue;
            }
            assert_rel(
                e.white[i].unwrap(),
                want,
                1e-7,
                &format!("{name} meter {i}"),
            );
        }
        let worst = e.amplifier_rms.iter().fold(0.0f64, |m, r| m.max(r.1));
        assert!(worst < p.reference / 5.0, "{name}: rms {worst} V");
    }
}

#[test]
fn a_seed_reproduces_its_runs_bit_for_bit() {
    let b = shipped("fig3_turbulence.ron");
    let run = |seed, runs| {
        let t =
            turbulence::run(&b, &Settings::default(), &Request::new(300.0, runs, seed)).unwrap();
        let bits: Vec<u64> = t.meters[0].per_run.iter().map(|v| v.to_bits()).collect();
        (t, bits)
    };
    let (a, bits_a) = run(7, 3);
    let (_, bits_b) = run(7, 3);
    assert_eq!(bits_a, bits_b, "the same study twice");
    // Run k of a study is the run of seed + k.
    let (c, bits_c) = run(8, 2);
    assert_eq!(
        bits_a[1..],
        bits_c[..],
        "runs 1, 2 from seed 7 are runs 0, 1 from seed 8"
    );
    assert_ne!(bits_a[0], bits_a[1], "seeds differ");
    // The strip chart is the first run's trajectory, and its seed is the
    // one its board carries.
    assert_eq!(a.strip.times[0], 0.0);
    assert_ne!(a.strip.values, c.strip.values);
    let seeded = Settings {
        seed: Some(8),
        ..Settings::default()
    };
    let p = compiler::compile(&b, &seeded).unwrap();
    assert_eq!(
        anacomp::machine::engine::run_with(&p, &{
            let mut r = anacomp::machine::engine::RunRequest::new(&p);
            r.options.max_time = c.strip.times.last().copied().unwrap();
            r.options.settle_window = 1e6;
            r
        })
        .trace
        .values,
        c.strip.values
    );
}

#[test]
fn student_t_points_match_the_table() {
    // Two-sided 95 % points t₀.₉₇₅(df) to ten digits (Abramowitz & Stegun
    // Table 26.10; df = 60, 63 by integrating the density).
    for (df, t) in [
        (1.0, 12.706_204_736),
        (2.0, 4.302_652_730),
        (3.0, 3.182_446_305),
        (4.0, 2.776_445_105),
        (5.0, 2.570_581_836),
        (10.0, 2.228_138_852),
        (30.0, 2.042_272_456),
        (60.0, 2.000_297_822),
        (63.0, 1.998_340_543),
    ] {
        assert_rel(student_t_quantile(0.95, df), t, 1e-9, &format!("df = {df}"));
    }
    // 99 %, and the normal limit.
    assert_rel(
        student_t_quantile(0.99, 10.0),
        3.169_272_673,
        1e-9,
        "99 %, df 10",
    );
    assert_rel(
        student_t_quantile(0.95, 1e5),
        1.959_963_985 * (1.0 + 1.2e-5),
        2e-6,
        "large df",
    );
}

#[test]
fn a_meter_that_would_overload_or_a_board_without_noise_is_refused() {
    let b = shipped("fig3_turbulence.ron");
    let err = turbulence::run(&b, &Settings::default(), &Request::new(40000.0, 2, 1)).unwrap_err();
    let msg = err.to_string();
    assert!(matches!(err, TurbulenceError::Request(_)), "{msg}");
    assert!(
        msg.contains("meter `x2` would read about -119.8 V"),
        "{msg}"
    );
    assert!(msg.contains("run at most 30"), "{msg}");
    let gust = shipped("fig3_etkin.ron");
    let err = turbulence::run(&gust, &Settings::default(), &Request::new(100.0, 2, 1)).unwrap_err();
    assert!(err.to_string().contains("has no noise generator"), "{err}");
    let err = turbulence::run(&b, &Settings::default(), &Request::new(100.0, 0, 1)).unwrap_err();
    assert!(err.to_string().contains("runs must be at least 1"), "{err}");
}

#[test]
fn the_charts_show_the_run_and_its_convergence() {
    let b = shipped("fig3_turbulence.ron");
    let mut r = Request::new(2000.0, 2, 1);
    r.strip = Some(50.0);
    let t = turbulence::run(&b, &Settings::default(), &r).unwrap();
    let strip = plots::strip_chart(&t);
    assert_eq!(strip.panels.len(), t.program.recorder.len());
    let conv = plots::convergence_chart(&t);
    assert_eq!(conv.panels.len(), 1);
    let labels: Vec<&str> = conv.panels[0]
        .series
        .iter()
        .map(|s| s.label.as_str())
        .collect();
    assert_eq!(labels.len(), 5, "{labels:?}");
    assert!(
        labels[2].starts_with("exact (held noise) 479"),
        "{labels:?}"
    );
    assert!(!render::render_png(&strip).unwrap().is_empty());
    assert!(!render::render_png(&conv).unwrap().is_empty());
    // The pairing of shipped boards with their exponential-gust boards.
    let (g, s) = turbulence::paired_gust(
        Path::new("patchboards/airplane_dryden.ron"),
        Some(Path::new("patchboards/landing_turbulence.ron")),
    )
    .unwrap();
    assert_eq!(g, Path::new("patchboards/airplane.ron"));
    assert_eq!(s.as_deref(), Some(Path::new("patchboards/landing.ron")));
}
