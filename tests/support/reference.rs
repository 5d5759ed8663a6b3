//! Reference computations written by hand, shared by the benchmark and the
//! timing example: the yardstick the compiled board is measured against.

/// The Fig. 3 machine equations written out by hand as straight-line RK4:
/// `F' = −0.1 F`, `V' = −(10·0.12·V − X + F)`, `X' = −V`,
/// `M' = −0.5 · X²/100`, from `F = 50 V`; returns `[F, V, X, M]` after
/// `steps` steps of `h` macsecs.
pub fn fig3_hand_written_rk4(steps: usize, h: f64) -> [f64; 4] {
    #[inline(always)]
    fn f(s: [f64; 4]) -> [f64; 4] {
        let [ef, ev, ex, _] = s;
        [
            -0.1 * ef,
            -(1.2 * ev - ex + ef),
            -ev,
            -0.5 * ex * ex / 100.0,
        ]
    }
    let mut s = [50.0, 0.0, 0.0, 0.0];
    for _ in 0..steps {
        let k1 = f(s);
        let k2 = f(std::array::from_fn(|i| s[i] + 0.5 * h * k1[i]));
        let k3 = f(std::array::from_fn(|i| s[i] + 0.5 * h * k2[i]));
        let k4 = f(std::array::from_fn(|i| s[i] + h * k3[i]));
        s = std::array::from_fn(|i| s[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]));
    }
    s
}
