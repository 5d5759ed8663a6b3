//! The stage-wise stepper's tape against the program's own evaluation:
//! over random boards of every nonlinear kind (squarers, multipliers,
//! limiters, switches with and without a dead band, function generators,
//! time bases, noise, an open amplifier's loop), at random states, times
//! and held pieces, the tape fills the basis and the derivatives with the
//! numbers `Program::fill_basis` and the derivative rows give, bit for
//! bit, and its overload check says what the watch's rule says; and the
//! tape compiled to native code gives the interpreter's numbers bit for
//! bit, in a pass, at a step's start, over a whole RK4 step and over a run
//! of checked steps.

use anacomp::machine::engine::tape::Tape;
use anacomp::machine::program::{Clock, Program};
use proptest::prelude::*;

use crate::helpers::compile_text;
use crate::speed::reference;

/// One element of a random board: its kind, two settings in 0…1 and the
/// sources of its jacks (indices into the integrators and the elements
/// before it, taken modulo their number).
type Element = (usize, f64, f64, [usize; 3]);

/// The component text and jacks of element `j`.
fn element(j: usize, &(kind, a, b, _): &Element) -> (String, Vec<&'static str>) {
    let name = format!("E{j}");
    match kind {
        0 => (format!(r#"Pot(name: "{name}")"#), vec!["in"]),
        1 => (format!(r#"Inverter(name: "{name}")"#), vec!["in"]),
        2 => (
            format!(r#"Summer(name: "{name}", inputs: [1, 10])"#),
            vec!["in1", "in2"],
        ),
        3 => (format!(r#"Squarer(name: "{name}")"#), vec!["in"]),
        4 => (format!(r#"Multiplier(name: "{name}")"#), vec!["in1", "in2"]),
        5 => (
            format!(
                r#"Limiter(name: "{name}", inputs: [1], lower: {}, upper: {})"#,
                -90.0 * a - 1.0,
                90.0 * b + 1.0
            ),
            vec!["in1"],
        ),
        6 => (
            format!(
                r#"Switch(name: "{name}", dead_band: {})"#,
                if a < 0.5 { 0.0 } else { 40.0 * b }
            ),
            vec!["in1", "in2", "ctl"],
        ),
        7 => (
            format!(
                r#"FunctionGenerator(name: "{name}", breakpoints: [(-80.0, {}), (0.0, 0.0), ({}, {})])"#,
                90.0 * a - 45.0,
                10.0 + 60.0 * b,
                -70.0 * a
            ),
            vec!["in"],
        ),
        8 => (
            format!(
                r#"TimeBase(name: "{name}", rate: {}, start: {})"#,
                20.0 * a - 10.0,
                2.0 * b
            ),
            vec![],
        ),
        _ => (
            format!(
                r#"Noise(name: "{name}", rms: {}, interval: 0.05, seed: {})"#,
                1.0 + 20.0 * a,
                (b * 1e6) as u64
            ),
            vec![],
        ),
    }
}

/// A random board: `n` integrators (two unit inputs each, from any
/// integrator or element), the elements in order (each jack from an
/// integrator or an earlier element, so no algebraic loop), and, if
/// `open`, a divider: an open amplifier whose output times the first
/// integrator, through a multiplier, balances an element.
fn board(n: usize, elements: &[Element], feeds: &[usize], open: bool) -> String {
    let mut comps = Vec::new();
    let mut wires = Vec::new();
    let mut pots = Vec::new();
    let name = |k: usize| {
        if k < n {
            format!("I{k}")
        } else {
            format!("E{}", k - n)
        }
    };
    for i in 0..n {
        comps.push(format!(
            r#"Integrator(name: "I{i}", inputs: [1, 1], ic: Volts({}))"#,
            10.0 * i as f64 - 5.0
        ));
    }
    for (j, e) in elements.iter().enumerate() {
        let (text, jacks) = element(j, e);
        comps.push(text);
        if e.0 == 0 {
            pots.push(format!(r#""E{j}": {}"#, e.1));
        }
        for (jack, &s) in jacks.iter().zip(&e.3) {
            wires.push(format!(r#"("{}", "E{j}.{jack}")"#, name(s % (n + j))));
        }
    }
    let all = n + elements.len();
    for i in 0..n {
        for k in 0..2 {
            let s = feeds[(2 * i + k) % feeds.len()] % all;
            wires.push(format!(r#"("{}", "I{i}.in{}")"#, name(s), k + 1));
        }
    }
    if open {
        comps.push(r#"OpenAmplifier(name: "DIV", inputs: [1, 1], start: 3.0)"#.into());
        comps.push(r#"Multiplier(name: "DM")"#.into());
        wires.push(format!(r#"("{}", "DIV.in1")"#, name(all - 1)));
        wires.push(r#"("DIV", "DM.in1")"#.into());
        wires.push(r#"("I0", "DM.in2")"#.into());
        wires.push(r#"("DM", "DIV.in2")"#.into());
    }
    format!(
        r#"Board(
    title: "random nonlinear",
    machine: (step: 0.01, max_time: 10.0),
    components: [{}],
    wires: [{}],
    pots: {{{}}},
)"#,
        comps.join(", "),
        wires.join(", "),
        pots.join(", ")
    )
}

/// The program's own evaluation: the basis filled from a copy of `basis`
/// (the open amplifier's Newton solve starts from what it held) and the
/// derivative rows on it.
fn reference(p: &Program, x: &[f64], clock: Clock, held: &[u32], basis: &mut [f64]) -> Vec<f64> {
    let mut scratch = vec![0.0; p.scratch_len()];
    p.fill_basis(x, clock, basis, &mut scratch, held);
    p.derivatives.iter().map(|r| r.eval(basis)).collect()
}

/// The overload watch's rule on a filled basis: every state and every
/// other amplifier's output within ± reference.
fn within(p: &Program, basis: &[f64]) -> bool {
    let ok = |v: f64| v.abs() <= p.reference;
    basis[..p.n_states()].iter().all(|&v| ok(v))
        && p.components
            .iter()
            .filter(|c| c.amplifier && c.state.is_none())
            .all(|c| ok(c.output.eval(basis)))
}

/// A random board's elements ([`Element`]).
fn elements() -> impl Strategy<Value = Vec<Element>> {
    let jacks = [0usize..64, 0usize..64, 0usize..64];
    prop::collection::vec((0usize..10, 0.0f64..1.0, 0.0f64..1.0, jacks), 1..10)
}

/// A random board's integrator feeds (see [`board`]).
fn feeds() -> impl Strategy<Value = Vec<usize>> {
    prop::collection::vec(0usize..64, 1..8)
}

fn bits(v: &[f64]) -> Vec<u64> {
    v.iter().map(|x| x.to_bits()).collect()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(96))]

    #[test]
    fn the_tape_fills_the_basis_and_derivatives_bit_for_bit(
        n in 1usize..4,
        elements in elements(),
        feeds in feeds(),
        open in any::<bool>(),
        states in prop::collection::vec(-130.0f64..130.0, 12),
        times in prop::collection::vec(0.0f64..5.0, 3),
        held_everywhere in any::<bool>(),
    ) {
        let text = board(n, &elements, &feeds, open);
        let compiled = compile_text(&text).unwrap_or_else(|e| panic!("{e}\n{text}"));
        let p = &compiled.program;
        let mut tape = Tape::new(p);
        let mut basis = vec![0.0; p.basis_len()];
        let mut scratch = vec![0.0; p.scratch_len()];
        let n = p.n_states();
        for (k, &t) in times.iter().enumerate() {
            let x = &states[(k * 4) % 8..(k * 4) % 8 + n];
            // Twice at one step start (a held source is kept), then a later one.
            let clock = Clock { time: t, step_start: times[k.min(1)].min(t) };
            // Pieces held from other states: each piece's formula is
            // continued past its edges, as within a step.
            let other = &states[12 - n..];
            let held = if held_everywhere {
                p.pieces_at(other, clock, &mut vec![0.0; p.basis_len()])
            } else {
                Vec::new()
            };
            let expected = reference(p, x, clock, &held, &mut basis);
            tape.states_and_derivatives().0.copy_from_slice(x);
            tape.run(p, clock, &held, &mut scratch);
            prop_assert_eq!(bits(tape.basis()), bits(&basis), "basis\n{}", text);
            prop_assert_eq!(bits(tape.states_and_derivatives().1), bits(&expected));
            prop_assert_eq!(tape.within(p.reference), within(p, &basis));
        }
    }

    #[test]
    fn the_native_tape_gives_the_interpreters_numbers_bit_for_bit(
        n in 1usize..4,
        elements in elements(),
        feeds in feeds(),
        open in any::<bool>(),
        states in prop::collection::vec(-130.0f64..130.0, 12),
        times in prop::collection::vec(0.0f64..5.0, 3),
        h in 0.001f64..0.2,
        held_everywhere in any::<bool>(),
    ) {
        let text = board(n, &elements, &feeds, open);
        let compiled = compile_text(&text).unwrap_or_else(|e| panic!("{e}\n{text}"));
        let p = &compiled.program;
        let mut interpreted = Tape::new(p);
        let mut native = Tape::new(p);
        prop_assume!(native.compile_native(held_everywhere, true), "no native back end here");
        let mut scratch = vec![0.0; p.scratch_len()];
        let n = p.n_states();
        for (k, &t) in times.iter().enumerate() {
            let x = &states[(k * 4) % 8..(k * 4) % 8 + n];
            let clock = Clock { time: t, step_start: times[k.min(1)].min(t) };
            let held = if held_everywhere {
                p.pieces_at(&states[12 - n..], clock, &mut vec![0.0; p.basis_len()])
            } else {
                Vec::new()
            };
            // A pass.
            for tape in [&mut interpreted, &mut native] {
                tape.states_and_derivatives().0.copy_from_slice(x);
                tape.run(p, clock, &held, &mut scratch);
            }
            prop_assert_eq!(bits(native.basis()), bits(interpreted.basis()), "pass\n{}", text);
            let k1 = interpreted.states_and_derivatives().1.to_vec();
            prop_assert_eq!(bits(native.states_and_derivatives().1), bits(&k1));
            // A step's start: the pass, its derivatives and the check (the
            // interpreter's pass again too: an open loop's solve starts
            // from the basis it last solved).
            let mut native_k1 = vec![f64::NAN; n];
            let at = (clock, &held[..], &mut scratch[..]);
            let within = native.native_begin(p, at, (x, &mut native_k1), p.reference);
            interpreted.states_and_derivatives().0.copy_from_slice(x);
            interpreted.run(p, clock, &held, &mut scratch);
            prop_assert_eq!(within, Some(interpreted.within(p.reference)), "check\n{}", text);
            prop_assert_eq!(bits(&native_k1), bits(&k1));
            // The rest of an RK4 step, against the stepper's sums on the
            // interpreter's passes.
            let expected = rk4_on(&mut interpreted, p, (x, &k1), (clock, h), &held, &mut scratch);
            let mut end = vec![f64::NAN; n];
            let span = (clock.time, h, clock.step_start);
            let stepped = native.native_step(p, &held, &mut scratch, (x, &k1, &mut end), span);
            prop_assert!(stepped);
            prop_assert_eq!(bits(&end), bits(&expected), "step\n{}", text);
        }
        // Quiet steps, where the tape needs no call back and holds no
        // pieces: as many checked starts and steps, stopping at the first
        // start the check fails (a low reference makes some stop early).
        let calls_back = open || elements.iter().any(|e| e.0 >= 7);
        let reference = 20.0 + 10.0 * h * 1000.0;
        let mut x = states[..n].to_vec();
        let quiet = native.native_quiet(&mut x, (h, reference), 6);
        prop_assert_eq!(quiet.is_some(), !calls_back && !held_everywhere, "quiet\n{}", text);
        if let Some(done) = quiet {
            let (mut expected, mut steps) = (states[..n].to_vec(), 0);
            let clock = Clock::default();
            while steps < 6 {
                interpreted.states_and_derivatives().0.copy_from_slice(&expected);
                interpreted.run(p, clock, &[], &mut scratch);
                if !interpreted.within(reference) {
                    break;
                }
                let k1 = interpreted.states_and_derivatives().1.to_vec();
                expected = rk4_on(&mut interpreted, p, (&expected, &k1), (clock, h), &[], &mut scratch);
                steps += 1;
            }
            prop_assert_eq!(done, steps, "quiet steps\n{}", text);
            prop_assert_eq!(bits(&x), bits(&expected), "quiet states\n{}", text);
        }
    }

    /// The stepper's quick way to the pieces: where every piecewise op
    /// stays on its held piece on the basis filled on them, moving the
    /// pieces from there moves none and fills the same basis.
    #[test]
    fn pieces_that_hold_are_what_moving_them_leaves(
        n in 1usize..4,
        elements in elements(),
        feeds in feeds(),
        states in prop::collection::vec(-130.0f64..130.0, 8),
        t in 0.0f64..5.0,
        from_here in any::<bool>(),
    ) {
        let text = board(n, &elements, &feeds, false);
        let compiled = compile_text(&text).unwrap_or_else(|e| panic!("{e}\n{text}"));
        let p = &compiled.program;
        let n = p.n_states();
        let (x, other) = (&states[..n], &states[8 - n..]);
        let clock = Clock { time: t, step_start: t };
        let mut scratch = vec![0.0; p.scratch_len()];
        let mut basis = vec![0.0; p.basis_len()];
        let held = p.pieces_at(if from_here { x } else { other }, clock, &mut basis);
        let controls: Vec<usize> = p
            .nonlinear()
            .filter(|(_, op, _)| op.piecewise())
            .map(|(b, _, _)| b)
            .collect();
        p.fill_basis(x, clock, &mut basis, &mut scratch, &held);
        if p.pieces_hold(&controls, &basis, &mut scratch, &held) {
            let mut moved = held.clone();
            let mut refilled = vec![f64::NAN; p.basis_len()];
            p.update_pieces(x, clock, &mut refilled, &mut scratch, &mut moved);
            prop_assert_eq!(&moved, &held, "pieces\n{}", text);
            prop_assert_eq!(bits(&refilled), bits(&basis), "basis\n{}", text);
        }
    }
}

/// RK4's stages 2 to 4 and its end from `x` with first derivatives `k1`,
/// a step of `h` from `clock`, each stage a pass of `tape`: the stepper's
/// sums, written out.
fn rk4_on(
    tape: &mut Tape,
    p: &Program,
    (x, k1): (&[f64], &[f64]),
    (clock, h): (Clock, f64),
    held: &[u32],
    scratch: &mut [f64],
) -> Vec<f64> {
    let mut k = vec![k1.to_vec()];
    for (c, t) in [(0.5 * h, 0.5 * h), (0.5 * h, 0.5 * h), (h, h)] {
        let last = k.last().expect("a stage").clone();
        let (states, _) = tape.states_and_derivatives();
        for (s, (xi, ki)) in states.iter_mut().zip(x.iter().zip(&last)) {
            *s = xi + c * ki;
        }
        let at = Clock {
            time: clock.time + t,
            step_start: clock.step_start,
        };
        tape.run(p, at, held, scratch);
        k.push(tape.states_and_derivatives().1.to_vec());
    }
    (0..x.len())
        .map(|i| x[i] + h / 6.0 * (k[0][i] + 2.0 * k[1][i] + 2.0 * k[2][i] + k[3][i]))
        .collect()
}

/// Code compiled for one tape serves every tape of its shape with that
/// tape's own numbers: the Lorenz board with its pots changed, one of them
/// to 1 (a coefficient of 1 is of the shape, so that board has code of its
/// own), and the first board again after the others, 400 quiet steps each
/// against the interpreter's starts and steps.
#[test]
fn native_code_serves_each_tape_of_its_shape_with_its_own_numbers() {
    let original = r#"pots: { "P_R": 0.28, "P_Y": 0.1, "P_B": 0.2666666666666667 },"#;
    assert!(reference::LORENZ_BOARD.contains(original));
    let pots = [
        (0.28, 0.1, 0.2666666666666667),
        (0.5, 0.05, 0.9),
        (0.9, 0.3, 1.0),
    ];
    for &(r, y, b) in pots.iter().chain(&pots[..1]) {
        let changed = format!(r#"pots: {{ "P_R": {r}, "P_Y": {y}, "P_B": {b} }},"#);
        let text = reference::LORENZ_BOARD.replace(original, &changed);
        let p = &compile_text(&text).unwrap().program;
        let (mut interpreted, mut native) = (Tape::new(p), Tape::new(p));
        assert!(
            native.compile_native(false, true),
            "no native back end here"
        );
        let h = p.defaults.step;
        let mut x = p.ic.clone();
        assert_eq!(native.native_quiet(&mut x, (h, 1e9), 400), Some(400));
        let mut expected = p.ic.clone();
        let mut scratch = vec![0.0; p.scratch_len()];
        for _ in 0..400 {
            interpreted
                .states_and_derivatives()
                .0
                .copy_from_slice(&expected);
            interpreted.run(p, Clock::default(), &[], &mut scratch);
            let k1 = interpreted.states_and_derivatives().1.to_vec();
            let clock = Clock::default();
            expected = rk4_on(
                &mut interpreted,
                p,
                (&expected, &k1),
                (clock, h),
                &[],
                &mut scratch,
            );
        }
        assert_eq!(bits(&x), bits(&expected), "pots {r} {y} {b}");
    }
}
