//! Discrete ramp gusts (`anacomp::study::gusts`, `patchboards/airplane_ramp.ron`)
//! against solutions computed another way: the closed-form peak of a first-
//! order lag in a ramp gust, and the airplane's physical equations
//! (Eqs. 3.1, 4.1, `exact::airplane_rows`) driven by the ramp and solved by
//! matrix exponentials, with the peak located on the exact solution.

use nalgebra::{DMatrix, DVector};

use anacomp::machine::board;
use anacomp::study::gusts::{self, Condition, GustPoint};

use crate::exact::{CRUISE, Flight, LANDING, airplane_rows};
use crate::helpers::{assert_rel, compile_with, root};

/// A time base (1 V/macsec) through pot `P_L` into a gain-10 limiter bound
/// at ±20 V: `w_g = 20 min(τ/L, 1)` with `L = 2/P_L` macsecs, 1 V per unit;
/// into the lag `2 w' = w_g − w`; `E` carries `e = w_g − w` at 1 V per unit.
const FIRST_ORDER: &str = r#"Board(
    title: "ramp gust into a first-order lag",
    machine: (step: 0.01, max_time: 60.0),
    time: (problem_per_macsec: 1.0, problem_unit: "s", real_seconds_per_macsec: 1.0),
    components: [
        TimeBase(name: "T", rate: 1.0),
        Pot(name: "P_L"),
        Limiter(name: "G", inputs: [10], lower: -20.0, upper: 20.0),
        Pot(name: "P_IN"), Pot(name: "P_FB"),
        Integrator(name: "Y", inputs: [1, 1]),
        Summer(name: "E", inputs: [1, 1]),
    ],
    wires: [
        ("T", "P_L.in"), ("P_L", "G.in1"),
        ("G", "P_IN.in"), ("P_IN", "Y.in1"), ("Y", "P_FB.in"), ("P_FB", "Y.in2"),
        ("G", "E.in1"), ("Y", "E.in2"),
    ],
    pots: { "P_L": 1.0, "P_IN": 0.5, "P_FB": 0.5 },
    variables: [
        (name: "w_g", unit: "", at: "G", volts_per_unit: -1.0),
        (name: "e", unit: "", at: "E", volts_per_unit: 1.0),
    ],
)"#;

#[test]
fn a_first_order_lag_peaks_at_the_closed_form_for_every_ramp_length() {
    // T w' = w_g − w with w_g = U min(t/L, 1): during the ramp e = w_g − w
    // = (U/L) T (1 − e^(−t/T)) rises, after it e decays, so e peaks at the
    // ramp's end at U (T/L)(1 − e^(−L/T)).
    let b = board::parse_board(FIRST_ORDER, std::path::Path::new("first_order.ron")).unwrap();
    let (u, tc) = (20.0_f64, 2.0_f64);
    // Ramp ends on and off the board's 0.01-macsec grid.
    for l in [2.0, 3.3333, 7.77, 13.1, 25.0] {
        let p = compile_with(&b, &[("P_L", 2.0 / l)]).unwrap();
        let run = gusts::peaks(&p, l, &[0, 1]).unwrap();
        assert!(run.overloads.is_empty(), "{:?}", run.overloads);
        assert!(
            (l / run.step - (l / run.step).round()).abs() < 1e-9,
            "the ramp's end is on a step boundary"
        );
        let [gust, e] = [run.peaks[0], run.peaks[1]];
        assert_rel(gust.value, u, 1e-12, "the held gust");
        let exact = u * tc / l * (1.0 - (-l / tc).exp());
        assert_rel(e.value, exact, 1e-9, &format!("peak of e for L = {l}"));
        assert!(
            (e.at - l).abs() < 1e-9,
            "e peaks at the ramp's end, {}",
            e.at
        );
    }
}

/// The airplane's exact response to `α_g = U min(t/L, 1)` (t in airsecs):
/// state `z = (α, w, y, α_g, s)` with `Dα_g = s`, `s = U/L` during the ramp
/// and 0 after it, propagated by matrix exponentials.
struct ExactRamp {
    m: DMatrix<f64>,
    start: DVector<f64>,
    at_end: DVector<f64>,
    l: f64,
    outputs: [DVector<f64>; 3],
}

impl ExactRamp {
    fn new(f: Flight, k: [f64; 4], u: f64, l: f64) -> Self {
        let (rows, outputs) = airplane_rows(f, k);
        let mut m = DMatrix::<f64>::zeros(5, 5);
        m.view_mut((0, 0), (3, 4)).copy_from(&rows);
        m[(3, 4)] = 1.0;
        let start = DVector::from_vec(vec![0.0, 0.0, 0.0, 0.0, u / l]);
        let mut at_end = (&m * l).exp() * &start;
        at_end[4] = 0.0;
        ExactRamp {
            m,
            start,
            at_end,
            l,
            outputs,
        }
    }

    /// Output `i` (n, q̂, η) at `t` airsecs.
    fn output(&self, i: usize, t: f64) -> f64 {
        let z = if t <= self.l {
            (&self.m * t).exp() * &self.start
        } else {
            (&self.m * (t - self.l)).exp() * &self.at_end
        };
        self.outputs[i].dot(&z.rows(0, 4))
    }

    /// `(max |output i|, when)` over `0…horizon` airsecs: on a grid of
    /// 0.05 airsec (with the ramp's end on it), then by golden section on
    /// the exact solution around the largest sample.
    fn peak(&self, i: usize, horizon: f64) -> (f64, f64) {
        let pieces = (self.l / 0.05).ceil();
        let mut times: Vec<f64> = (0..=pieces as usize)
            .map(|j| self.l * j as f64 / pieces)
            .collect();
        let mut t = self.l;
        while t < horizon {
            t += 0.05;
            times.push(t);
        }
        let values: Vec<f64> = times.iter().map(|&t| self.output(i, t).abs()).collect();
        let j = (0..values.len())
            .max_by(|&a, &b| values[a].total_cmp(&values[b]))
            .unwrap();
        let (mut a, mut b) = (
            times[j.saturating_sub(1)],
            times[(j + 1).min(times.len() - 1)],
        );
        let phi = 0.5 * (5f64.sqrt() - 1.0);
        let f = |t: f64| self.output(i, t).abs();
        let (mut c, mut d) = (b - phi * (b - a), a + phi * (b - a));
        for _ in 0..80 {
            if f(c) > f(d) {
                b = d;
            } else {
                a = c;
            }
            c = b - phi * (b - a);
            d = a + phi * (b - a);
        }
        let t = 0.5 * (a + b);
        (f(t).max(values[j]), t)
    }
}

/// The ramp-gust board on a shipped sheet.
fn condition_points(sheet: &str, speed: f64, k: [f64; 4], lengths: &[f64]) -> Vec<GustPoint> {
    let b = board::load_board(&root().join("patchboards/airplane_ramp.ron")).unwrap();
    let s = board::load_sheet(&root().join(format!("patchboards/{sheet}.ron"))).unwrap();
    let c = Condition {
        name: sheet,
        board: &b,
        sheet: Some(&s),
        speed,
    };
    c.ramp_peaks(k, lengths).unwrap()
}

#[test]
fn the_airplane_peaks_agree_with_the_physical_equations_in_a_ramp_gust() {
    // Flight speeds and time scales of Eqs. 3.1 and 4.1: 500 and 200 mph,
    // t^ = 95.3 t and 38.2 t; the gust peaks are half the sheets' exponential
    // gusts, 0.00208 and 0.00517 rad.
    let mph = 5280.0 / 3600.0;
    let lengths = [0.0, 60.0, 150.0, 300.0];
    let cases = [
        (
            "cruise",
            CRUISE,
            500.0 * mph,
            0.00104,
            [0.44, 0.40, 250.0, 0.0],
        ),
        (
            "landing",
            LANDING,
            200.0 * mph,
            0.002585,
            [0.30, 0.25, 170.0, 0.0],
        ),
    ];
    let mut worst = [0.0_f64; 3];
    for (sheet, flight, speed, u, best) in cases {
        for k in [[0.0; 4], best] {
            let points = condition_points(sheet, speed, k, &lengths);
            for (p, &length) in points.iter().zip(&lengths) {
                // Feet to airsecs: length / V seconds, times airsecs per second;
                // the shortest ramp the patch makes is 0.05 airsec. (The sheets
                // give the time scale to ten digits.)
                let ramp = (length / speed * flight.airsec_per_s).max(0.05);
                assert_rel(p.ramp, ramp, 1e-9, "ramp length in airsecs");
                assert_rel(p.alpha_g, u, 1e-12, "held gust");
                assert_rel(p.gust_velocity, speed * u, 1e-12, "gust velocity");
                assert!(
                    p.overloads.is_empty(),
                    "{sheet} {k:?} {length}: {:?}",
                    p.overloads
                );
                let exact = ExactRamp::new(flight, k, u, p.ramp);
                // q on the board is per second of real time: q^ × airsecs per second.
                let scale = [1.0, flight.airsec_per_s, 1.0];
                for i in 0..3 {
                    let (value, at) = exact.peak(i, 450.0);
                    let what = format!(
                        "{sheet} K = {k:?}, {length} ft: peak {}",
                        gusts::QUANTITIES[i]
                    );
                    let got = p.peaks[i];
                    if k[0] == 0.0 && i == 2 {
                        // The unalleviated airplane never moves its elevator.
                        assert_eq!(got.value, 0.0, "{what}");
                        assert!(value < 1e-15, "{what}");
                        continue;
                    }
                    // RK4 at 0.1 airsec: the worst, 6.8e-7, is η on the approach
                    // (its elevator lag is 4 airsecs); it falls 15-fold when the
                    // step is halved.
                    assert_rel(got.value, value * scale[i], 2e-6, &what);
                    assert_rel(p.per_gust[i], value * scale[i] / (speed * u), 2e-6, &what);
                    assert!((got.at - at).abs() < 0.05, "{what}: at {} vs {at}", got.at);
                    worst[i] = worst[i].max((got.value / (value * scale[i]) - 1.0).abs());
                }
            }
        }
    }
    // The bar set for the peak load factor is 1e-4; the step-aligned RK4
    // and the parabola through the top samples do far better (1.2e-7; the
    // largest sample alone misses by up to 9.5e-6).
    assert!(worst[0] < 1e-6, "{worst:?}");
}

#[test]
fn a_zero_length_ramp_is_made_as_the_shortest_and_is_close_to_a_step() {
    // The exact responses to a true step gust (L → 0) against the 0-ft
    // point (a ramp of 0.05 airsec): the load factor peaks after the ramp
    // and barely notices; the pitch rate, which a step makes jump to its
    // peak q^(0+) = 18.7 α_g / i_q, is a ramp's length over twice its decay
    // time below.
    let mph = 5280.0 / 3600.0;
    let u = 0.00104;
    let p = &condition_points("cruise", 500.0 * mph, [0.0; 4], &[0.0])[0];
    assert_rel(p.ramp, 0.05, 1e-12, "shortest ramp");
    assert_rel(p.ramp_ft, 0.05 * 500.0 * mph / 95.3, 1e-9, "in feet");
    let (rows, outputs) = airplane_rows(CRUISE, [0.0; 4]);
    let mut m = DMatrix::<f64>::zeros(4, 4);
    m.view_mut((0, 0), (3, 4)).copy_from(&rows);
    let step = DVector::from_vec(vec![0.0, 0.0, 0.0, u]);
    let n_step = (0..4000)
        .map(|j| {
            outputs[0]
                .dot(&((&m * (0.01 * j as f64)).exp() * &step))
                .abs()
        })
        .fold(0.0, f64::max);
    let q_step = 18.7 * u / CRUISE.i_q * CRUISE.airsec_per_s;
    assert_rel(
        outputs[1].dot(&step) * CRUISE.airsec_per_s,
        q_step,
        1e-12,
        "q(0+)",
    );
    let dn = 1.0 - p.peaks[0].value / n_step;
    let dq = 1.0 - p.peaks[1].value / q_step;
    // Measured: 3.4e-8 and 9.6e-4.
    assert!(dn.abs() < 1e-6, "n: {dn:e} of the step's peak");
    assert!(dq > 0.0 && dq < 2e-3, "q: {dq:e} of the step's peak");
}

#[test]
fn no_amplifier_overloads_for_ramps_of_0_to_300_ft() {
    let s = gusts::study(&root().join("patchboards"), &gusts::rae_lengths()).unwrap();
    assert_eq!(s.conditions.len(), 2);
    for c in &s.conditions {
        for curve in [&c.unalleviated, &c.best] {
            assert_eq!(curve.points.len(), 31);
            for p in &curve.points {
                assert!(
                    p.overloads.is_empty(),
                    "{} {:?} {} ft: {:?}",
                    c.name,
                    curve.gains,
                    p.length_ft,
                    p.overloads
                );
            }
        }
    }
    // The chart renders: six panels (three quantities, two conditions).
    let chart = anacomp::present::gusts::chart(&s);
    assert_eq!(chart.panels.len(), 6);
    let png = anacomp::present::render::render_png(&chart).unwrap();
    assert_eq!(&png[1..4], b"PNG");
}
