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

/// `patchboards/examples/van_der_pol.ron`'s machine equations (μ = 0.1)
/// written out by hand as straight-line RK4: `X' = e_V`, `V' = −(0.1·(−V)
/// + X + 10·0.0625·(X²/100)·V/100)`, from `X = 20 V`, `V = 0`; returns
/// `[X, V]` after `steps` steps of `h` macsecs.
pub fn van_der_pol_hand_written_rk4(steps: usize, h: f64) -> [f64; 2] {
    #[inline(always)]
    fn f(s: [f64; 2]) -> [f64; 2] {
        let [x, v] = s;
        let sq = x * x / 100.0;
        let mul = sq * v / 100.0;
        [v, -(0.1 * -v + x + 10.0 * 0.0625 * mul)]
    }
    let mut s = [20.0, 0.0];
    for _ in 0..steps {
        let k1 = f(s);
        let k2 = f(std::array::from_fn(|i| s[i] + 0.5 * h * k1[i]));
        let k3 = f(std::array::from_fn(|i| s[i] + 0.5 * h * k2[i]));
        let k4 = f(std::array::from_fn(|i| s[i] + h * k3[i]));
        s = std::array::from_fn(|i| s[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]));
    }
    s
}

/// A machine-scaled Lorenz board (σ = 10, ρ = 28, β = 8/3; 1 V per unit,
/// machine time ten times problem time): `X' = Y − X`,
/// `Y' = 2.8 X − 0.1 Y − 10·XZ/100`, `Z' = 10·XY/100 − (0.8/3) Z`, from
/// `X = Y = Z = 1 V`; 10⁶ steps of 0.01 macsec.
pub const LORENZ_BOARD: &str = r#"Board(
    title: "Lorenz (sigma 10, rho 28, beta 8/3), 1 V per unit, machine time 10 x problem time",
    machine: (step: 0.01, max_time: 10000.0),
    components: [
        Integrator(name: "X", inputs: [1, 1], ic: Volts(1.0)),
        Integrator(name: "Y", inputs: [10, 1, 10], ic: Volts(1.0)),
        Integrator(name: "Z", inputs: [10, 1], ic: Volts(1.0)),
        Inverter(name: "NX"),
        Inverter(name: "NY"),
        Pot(name: "P_R"),
        Pot(name: "P_Y"),
        Pot(name: "P_B"),
        Multiplier(name: "MXZ"),
        Multiplier(name: "MXY"),
    ],
    wires: [
        ("NY", "X.in1"), ("X", "X.in2"),
        ("X", "NX.in"), ("Y", "NY.in"),
        ("NX", "P_R.in"), ("P_R", "Y.in1"), ("Y", "P_Y.in"), ("P_Y", "Y.in2"),
        ("X", "MXZ.in1"), ("Z", "MXZ.in2"), ("MXZ", "Y.in3"),
        ("NX", "MXY.in1"), ("Y", "MXY.in2"), ("MXY", "Z.in1"),
        ("Z", "P_B.in"), ("P_B", "Z.in2"),
    ],
    pots: { "P_R": 0.28, "P_Y": 0.1, "P_B": 0.2666666666666667 },
    recorder: ["X", "Y", "Z"],
)"#;

/// [`LORENZ_BOARD`]'s machine equations written out by hand as
/// straight-line RK4; returns `[X, Y, Z]` after `steps` steps of `h`.
pub fn lorenz_hand_written_rk4(steps: usize, h: f64) -> [f64; 3] {
    #[inline(always)]
    fn f(s: [f64; 3]) -> [f64; 3] {
        let [x, y, z] = s;
        let nx = -x;
        let mxz = x * z / 100.0;
        let mxy = nx * y / 100.0;
        [
            -(-y + x),
            -(10.0 * 0.28 * nx + 0.1 * y + 10.0 * mxz),
            -(10.0 * mxy + 0.2666666666666667 * z),
        ]
    }
    let mut s = [1.0, 1.0, 1.0];
    for _ in 0..steps {
        let k1 = f(s);
        let k2 = f(std::array::from_fn(|i| s[i] + 0.5 * h * k1[i]));
        let k3 = f(std::array::from_fn(|i| s[i] + 0.5 * h * k2[i]));
        let k4 = f(std::array::from_fn(|i| s[i] + h * k3[i]));
        s = std::array::from_fn(|i| s[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]));
    }
    s
}
