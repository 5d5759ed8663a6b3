//! Numerical integration: adaptive Gauss–Kronrod (7/15 points), over a
//! finite range or over `[0, ∞)` cut into decades with a mapped tail.

/// Kronrod abscissae on [−1, 1] (the positive half, then 0; QUADPACK qk15).
const XGK: [f64; 8] = [
    0.991_455_371_120_812_6,
    0.949_107_912_342_758_5,
    0.864_864_423_359_769_1,
    0.741_531_185_599_394_4,
    0.586_087_235_467_691_1,
    0.405_845_151_377_397_2,
    0.207_784_955_007_898_5,
    0.0,
];
/// Kronrod weights.
const WGK: [f64; 8] = [
    0.022_935_322_010_529_22,
    0.063_092_092_629_978_55,
    0.104_790_010_322_250_2,
    0.140_653_259_715_525_9,
    0.169_004_726_639_267_9,
    0.190_350_578_064_785_4,
    0.204_432_940_075_298_9,
    0.209_482_141_084_727_8,
];
/// Gauss weights at `XGK[1]`, `XGK[3]`, `XGK[5]`, `XGK[7]`.
const WG: [f64; 4] = [
    0.129_484_966_168_869_7,
    0.279_705_391_489_276_7,
    0.381_830_050_505_118_9,
    0.417_959_183_673_469_4,
];

/// Kronrod estimate and error estimate of `∫ₐᵇ f`.
fn gk15(f: &dyn Fn(f64) -> f64, a: f64, b: f64) -> (f64, f64) {
    let c = 0.5 * (a + b);
    let h = 0.5 * (b - a);
    let fc = f(c);
    let mut k = WGK[7] * fc;
    let mut g = WG[3] * fc;
    for i in 0..7 {
        let x = h * XGK[i];
        let s = f(c - x) + f(c + x);
        k += WGK[i] * s;
        if i % 2 == 1 {
            g += WG[i / 2] * s;
        }
    }
    (k * h, ((k - g) * h).abs())
}

/// `∫₀^∞ f(ω) dω` to about 1e-11 relative, for `f` that decays at least as
/// fast as `ω^(−4/3)`, with features between the frequencies `lo` and `hi`.
///
/// The range is cut at `0, lo/10, lo, 10·lo, …` up to past `100·hi`, each
/// decade integrated adaptively; the tail `[W, ∞)` is mapped by
/// `ω = W/s³`, which turns a slowly decaying `ω⁻ᵖ` (`p > 4/3`: the von Kármán
/// spectrum falls as `ω^(−5/3)`) into a smooth integrand on `(0, 1]`.
pub fn integrate_0_inf(f: &dyn Fn(f64) -> f64, lo: f64, hi: f64) -> f64 {
    let lo = lo.min(hi).max(f64::MIN_POSITIVE);
    let mut cuts = vec![0.0, lo / 10.0];
    while *cuts.last().expect("cuts") < 100.0 * hi {
        let last = *cuts.last().expect("cuts");
        cuts.push(last * 10.0);
    }
    let mut total = 0.0;
    for w in cuts.windows(2) {
        total += integrate(f, w[0], w[1], 1e-12);
    }
    let big = *cuts.last().expect("cuts");
    let tail = |s: f64| {
        if s <= 0.0 {
            return 0.0;
        }
        let w = big / (s * s * s);
        let v = f(w) * 3.0 * big / (s * s * s * s);
        if v.is_finite() { v } else { 0.0 }
    };
    total + integrate(&tail, 0.0, 1.0, 1e-12)
}

/// `∫ₐᵇ f` by globally adaptive Gauss–Kronrod to relative tolerance `rel`.
pub fn integrate(f: &dyn Fn(f64) -> f64, a: f64, b: f64, rel: f64) -> f64 {
    // Start from 16 panels so narrow features are seen, then bisect the
    // panel with the largest error until the total error is small.
    let n0 = 16;
    let mut panels: Vec<(f64, f64, f64, f64)> = (0..n0)
        .map(|i| {
            let (x0, x1) = (
                a + (b - a) * i as f64 / n0 as f64,
                a + (b - a) * (i + 1) as f64 / n0 as f64,
            );
            let (v, e) = gk15(f, x0, x1);
            (x0, x1, v, e)
        })
        .collect();
    for _ in 0..4000 {
        let total: f64 = panels.iter().map(|p| p.2).sum();
        let err: f64 = panels.iter().map(|p| p.3).sum();
        if err <= rel * total.abs() || err < 1e-300 {
            break;
        }
        let (k, _) = panels
            .iter()
            .enumerate()
            .max_by(|x, y| x.1.3.total_cmp(&y.1.3))
            .expect("panels");
        let (x0, x1, _, _) = panels.swap_remove(k);
        let m = 0.5 * (x0 + x1);
        let (v0, e0) = gk15(f, x0, m);
        let (v1, e1) = gk15(f, m, x1);
        panels.push((x0, m, v0, e0));
        panels.push((m, x1, v1, e1));
    }
    panels.iter().map(|p| p.2).sum()
}
