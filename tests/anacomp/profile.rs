//! The machine profile: each imperfection switched on alone on a board with
//! a closed form changes the result by the amount the closed form predicts;
//! the ideal profile changes nothing, bit for bit.

use std::path::Path;

use anacomp::machine::board;
use anacomp::machine::compiler::{self, Settings};
use anacomp::machine::engine::{self, RunRequest};
use anacomp::machine::profile::{PotLoading, Profile};
use anacomp::machine::program::Program;
use anacomp::machine::setup::Compiled;

use crate::helpers::{airplane, assert_rel};

fn compile(text: &str, profile: Profile) -> Compiled {
    let b = board::parse_board(text, Path::new("profile.ron")).unwrap();
    compiler::compile(
        &b,
        &Settings {
            profile: Some(profile),
            ..Settings::default()
        },
    )
    .unwrap_or_else(|e| panic!("{e}"))
}

/// Runs for exactly `time` macsecs and returns the final states.
fn states_after(p: &Program, time: f64) -> Vec<f64> {
    let mut request = RunRequest::unrecorded(p);
    request.options.max_time = time;
    request.options.settle_window = 1e9;
    engine::run_with(p, &request).states
}

/// The reference through pot P (setting `k`) into a gain-`gain` integrator.
fn ramp_board(k: f64, gain: u32) -> String {
    format!(
        r#"Board(
    title: "pot into an integrator",
    components: [Reference(name: "R", polarity: Plus), Pot(name: "P"),
                 Integrator(name: "I", inputs: [{gain}])],
    wires: [("R", "P.in"), ("P", "I.in1")],
    pots: {{ "P": {k} }},
)"#
    )
}

#[test]
fn a_loaded_pot_delivers_the_ratio_the_loading_formula_gives() {
    let loading = PotLoading {
        pot_ohms: 30e3,
        feedback_ohms: 1e6,
    };
    for (k, gain) in [(0.5, 1), (0.3, 10), (0.9, 10)] {
        let p = compile(
            &ramp_board(k, gain),
            Profile {
                pot_loading: Some(loading),
                ..Profile::default()
            },
        );
        // I' = −g · 100 · d, d = k / (1 + r k (1 − k)), r = R_pot · g / R_f.
        let r = 30e3 * f64::from(gain) / 1e6;
        let d = k / (1.0 + r * k * (1.0 - k));
        let x = states_after(&p, 1.0)[0];
        assert_rel(x, -f64::from(gain) * 100.0 * d, 1e-12, "loaded ramp");
        // The operator's correction: the dial that delivers k under load.
        let dial = Profile::dial_for(k, r);
        assert_rel(dial / (1.0 + r * dial * (1.0 - dial)), k, 1e-12, "dial");
    }
}

#[test]
fn pot_resolution_rounds_the_dial_and_the_error_stays_within_half_a_digit() {
    let p = compile(
        &ramp_board(0.123456, 1),
        Profile {
            pot_digits: Some(3),
            ..Profile::default()
        },
    );
    let x = states_after(&p, 1.0)[0];
    assert_rel(x, -100.0 * 0.123, 1e-12, "rounded pot");
    assert!((x / -100.0 - 0.123456).abs() <= 0.5e-3);
}

/// x' = −x from 50 V, with a squarer and meter on x.
const DECAY: &str = r#"Board(
    title: "x' = -x",
    components: [
        Integrator(name: "X", inputs: [1], ic: Volts(50.0)),
        Pot(name: "P_FB"),
        Squarer(name: "SQ"),
        Integrator(name: "M", inputs: [1]),
    ],
    wires: [("X", "P_FB.in"), ("P_FB", "X.in1"), ("X", "SQ.in"), ("SQ", "M.in1")],
    pots: { "P_FB": 1.0 },
    variables: [(name: "x", unit: "", at: "X", volts_per_unit: 50.0)],
    meters: [(name: "x2", integrator: "M")],
)"#;

#[test]
fn leaky_integrators_give_the_leaky_closed_form() {
    let eps = 0.01;
    let p = compile(
        DECAY,
        Profile {
            integrator_leak: Some(eps),
            ..Profile::default()
        },
    );
    let t = 10.0;
    let s = states_after(&p, t);
    // X = 50 e^(−(1+ε)τ); M' = −X²/100 − ε M.
    assert_rel(s[0], 50.0 * (-(1.0 + eps) * t).exp(), 1e-8, "leaky X");
    let a = 2.0 * (1.0 + eps);
    let m = -25.0 * (-eps * t).exp() * (1.0 - (-(a - eps) * t).exp()) / (a - eps);
    assert_rel(s[1], m, 1e-9, "leaky meter");
}

#[test]
fn a_segmented_squarer_follows_its_chords() {
    // A constant 30 V into a squarer of 4 segments over 0…100 V: the chord
    // from 25 V (6.25) to 50 V (25) gives 10 V, against the exact 9 V.
    let text = r#"Board(
    title: "squarer of a constant",
    components: [Reference(name: "R", polarity: Plus), Pot(name: "P"),
                 Squarer(name: "SQ"), Integrator(name: "M", inputs: [1])],
    wires: [("R", "P.in"), ("P", "SQ.in"), ("SQ", "M.in1")],
    pots: { "P": 0.3 },
)"#;
    let p = compile(
        text,
        Profile {
            squarer_segments: Some(4),
            ..Profile::default()
        },
    );
    assert_rel(states_after(&p, 2.0)[0], -20.0, 1e-12, "chord");
    // The error bound (reference/N)²/(4·reference) holds everywhere.
    let ideal = compile(text, Profile::default());
    assert_rel(states_after(&ideal, 2.0)[0], -18.0, 1e-12, "exact law");
    assert!((10.0f64 - 9.0).abs() <= 25.0 * 25.0 / 400.0);
}

#[test]
fn finite_amplifier_gain_scales_a_summer_by_its_closed_loop_factor() {
    let text = r#"Board(
    title: "inverter of a constant",
    components: [Reference(name: "R", polarity: Plus), Inverter(name: "N"),
                 Integrator(name: "I", inputs: [1])],
    wires: [("R", "N.in"), ("N", "I.in1")],
)"#;
    let a = 1e4;
    let p = compile(
        text,
        Profile {
            amplifier_gain: Some(a),
            ..Profile::default()
        },
    );
    // N = −100/(1 + 2/A); I' = −N.
    assert_rel(
        states_after(&p, 1.0)[0],
        100.0 / (1.0 + 2.0 / a),
        1e-12,
        "finite gain",
    );
}

#[test]
fn drifts_and_offsets_are_drawn_from_the_seed_within_their_spread() {
    let with = |seed| Profile {
        integrator_drift: Some(0.01),
        amplifier_offset: Some(0.05),
        seed,
        ..Profile::default()
    };
    let a = states_after(&compile(DECAY, with(1)), 5.0);
    let b = states_after(&compile(DECAY, with(1)), 5.0);
    let c = states_after(&compile(DECAY, with(2)), 5.0);
    assert_eq!(a, b, "one seed, one machine");
    assert_ne!(a, c, "another seed, another machine");
    let ideal = states_after(&compile(DECAY, Profile::default()), 5.0);
    // X' = −X + d with |d| ≤ 0.01: |ΔX(5)| ≤ 0.01 (1 − e^(−5)).
    assert!((a[0] - ideal[0]).abs() <= 0.01 * (1.0 - (-5.0f64).exp()) + 1e-12);
}

#[test]
fn the_meter_is_read_to_its_resolution() {
    let p = compile(
        DECAY,
        Profile {
            meter_resolution: Some(0.1),
            ..Profile::default()
        },
    );
    let run = engine::run(&p);
    let r = anacomp::machine::bookkeeping::readings(&p, &run.meters);
    // −12.5 V exactly (x2 = 1/2): read as −12.5; the reading is a multiple of 0.1.
    assert!((r[0].volts / 0.1 - (r[0].volts / 0.1).round()).abs() < 1e-9);
    assert!((r[0].volts - run.meters[0]).abs() <= 0.05 + 1e-12);
}

#[test]
fn the_ideal_profile_reproduces_the_ideal_machine_bit_for_bit() {
    let plain = airplane("cruise", [0.44, 0.0, 250.0, 0.0]);
    let b = board::load_board(&crate::helpers::root().join("patchboards/airplane.ron")).unwrap();
    let s = board::load_sheet(&crate::helpers::root().join("patchboards/cruise.ron")).unwrap();
    let sets = ["K1", "K2", "K3", "K4"]
        .iter()
        .zip([0.44, 0.0, 250.0, 0.0])
        .map(|(n, v)| (n.to_string(), v))
        .collect();
    let ideal = compiler::compile(
        &b,
        &Settings {
            sheet: Some(&s),
            sets,
            profile: Some(Profile::default()),
            ..Settings::default()
        },
    )
    .unwrap();
    let (x, y) = (engine::run(&plain), engine::run(&ideal));
    assert_eq!(x.stats.steps, y.stats.steps);
    for (a, b) in x.states.iter().zip(&y.states) {
        assert_eq!(a.to_bits(), b.to_bits());
    }
}

#[test]
fn the_1960_machine_is_reproducible() {
    let ideal = airplane("cruise", [0.0; 4]);
    let b = board::load_board(&crate::helpers::root().join("patchboards/airplane.ron")).unwrap();
    let s = board::load_sheet(&crate::helpers::root().join("patchboards/cruise.ron")).unwrap();
    let real = |seed| {
        compiler::compile(
            &b,
            &Settings {
                sheet: Some(&s),
                profile: Some(Profile::machine_1960(seed)),
                ..Settings::default()
            },
        )
        .unwrap()
    };
    let (a, a2, c) = (
        engine::run(&real(3)),
        engine::run(&real(3)),
        engine::run(&real(4)),
    );
    assert_eq!(a.meters, a2.meters, "one seed, one machine");
    assert_ne!(a.meters, c.meters, "another seed, other offsets and drifts");
    let i = engine::run(&ideal);
    assert_ne!(a.meters, i.meters, "the imperfections show in the readings");
}

#[test]
fn the_loaded_pot_table_gives_the_dial_that_delivers_the_intended_ratio() {
    let b = board::parse_board(&ramp_board(0.5, 10), Path::new("ramp.ron")).unwrap();
    let settings = Settings {
        profile: Some(Profile::machine_1960(0)),
        ..Settings::default()
    };
    let (profile, loads) = compiler::pot_loads(&b, &settings);
    // A 30 kΩ pot into a gain-10 input of a 1 MΩ-feedback amplifier.
    assert_eq!(loads, vec![("P".to_string(), 0.3)]);
    let pots = compiler::pot_table(&b.file, &settings)
        .into_iter()
        .map(|(k, (v, o))| (k, (v, o.describe(None))))
        .collect();
    let text = anacomp::present::sheet::loaded_dials(&profile, &loads, &pots);
    // d(0.5) = 0.5/(1 + 0.3·0.25) = 0.465116; the dial for 0.5 solves d(k) = 0.5.
    let dial = Profile::dial_for(0.5, 0.3);
    assert!(text.contains("0.465116"), "{text}");
    assert!(text.contains(&format!("{dial:.4}")), "{text}");
    assert_rel(dial / (1.0 + 0.3 * dial * (1.0 - dial)), 0.5, 1e-12, "dial");
}

#[test]
fn run_on_the_1960_machine_reads_when_the_ideal_machine_settles() {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_anacomp"))
        .args([
            "run",
            "patchboards/fig3_etkin.ron",
            "--machine",
            "1960",
            "--seed",
            "2",
            "--no-plot",
        ])
        .current_dir(crate::helpers::root())
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert_eq!(out.status.code(), Some(0), "{text}");
    // The ideal Fig. 3 board settles at τ = 140 macsecs.
    assert!(
        text.contains("at τ = 140 macsecs, when the ideal machine's meters settle"),
        "{text}"
    );
    assert!(
        text.contains("read at τ = 140 macsecs, as planned (HOLD)"),
        "{text}"
    );
}
