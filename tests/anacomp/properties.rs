//! Property tests: random linear boards run alike on both steppers, and the
//! portable and AVX2 product kernels agree bit for bit at every width, as
//! do the lane kernel and lanes of runs with the same runs alone.

use anacomp::machine::engine::kernel::{Avx2, Kernel, LaneKernel, UNROLLED, blocked};
use anacomp::machine::engine::{self, Method, RunRequest, Stop};
use proptest::prelude::*;

use crate::helpers::compile_text;

/// A random linear board: `n` integrators, each fed from random integrators
/// through pots (and an inverter for a minus sign), from random ICs, with
/// an integral-square meter on the first.
fn board(n: usize, feeds: &[(usize, usize, f64, bool)], ics: &[f64]) -> String {
    let mut comps = Vec::new();
    let mut wires = Vec::new();
    let mut pots = Vec::new();
    let mut inputs = vec![0usize; n];
    for &(to, _, _, _) in feeds {
        inputs[to % n] += 1;
    }
    for i in 0..n {
        let gains = vec!["1"; inputs[i].max(1)].join(", ");
        comps.push(format!(
            r#"Integrator(name: "I{i}", inputs: [{gains}], ic: Volts({}))"#,
            ics[i]
        ));
        comps.push(format!(r#"Inverter(name: "N{i}")"#));
        wires.push(format!(r#"("I{i}", "N{i}.in")"#));
    }
    let mut jack = vec![0usize; n];
    for (k, &(to, from, setting, invert)) in feeds.iter().enumerate() {
        let (to, from) = (to % n, from % n);
        jack[to] += 1;
        comps.push(format!(r#"Pot(name: "P{k}")"#));
        pots.push(format!(r#""P{k}": {setting}"#));
        let src = if invert {
            format!("N{from}")
        } else {
            format!("I{from}")
        };
        wires.push(format!(r#"("{src}", "P{k}.in")"#));
        wires.push(format!(r#"("P{k}", "I{to}.in{}")"#, jack[to]));
    }
    for (i, &fed) in jack.iter().enumerate() {
        if fed == 0 {
            // An unfed integrator holds its IC: feed it 0 through a pot at 0.
            comps.push(format!(r#"Pot(name: "Z{i}")"#));
            pots.push(format!(r#""Z{i}": 0.0"#));
            wires.push(format!(r#"("I{i}", "Z{i}.in")"#));
            wires.push(format!(r#"("Z{i}", "I{i}.in1")"#));
        }
    }
    comps.push(r#"Squarer(name: "SQ")"#.into());
    comps.push(r#"Integrator(name: "M", inputs: [1])"#.into());
    wires.push(r#"("I0", "SQ.in")"#.into());
    wires.push(r#"("SQ", "M.in1")"#.into());
    format!(
        r#"Board(
    title: "random",
    machine: (step: 0.01, max_time: 3.0, settle_window: 1000.0, record_interval: 0.5),
    components: [{}],
    wires: [{}],
    pots: {{{}}},
    variables: [(name: "x", unit: "", at: "I0", volts_per_unit: 1.0)],
    recorder: ["I0", "M"],
    meters: [(name: "x2", integrator: "M")],
)"#,
        comps.join(", "),
        wires.join(", "),
        pots.join(", ")
    )
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn random_linear_boards_agree_on_both_steppers(
        n in 1usize..5,
        feeds in prop::collection::vec((0usize..5, 0usize..5, 0.0f64..1.0, any::<bool>()), 1..8),
        ics in prop::collection::vec(-30.0f64..30.0, 5),
    ) {
        let p = compile_text(&board(n, &feeds, &ics)).unwrap();
        prop_assert!(engine::Folded::new(&p, 0.01).is_some(), "linear boards fold");
        let folded = engine::run_with(&p, &RunRequest::new(&p));
        let staged = engine::run_with(&p, &RunRequest { method: Method::StageWise, ..RunRequest::new(&p) });
        prop_assert_eq!(folded.stats.steps, staged.stats.steps);
        prop_assert_eq!(folded.overloads.len(), staged.overloads.len());
        if let (Stop::TimeLimit { .. }, Stop::TimeLimit { .. }) = (folded.stop, staged.stop) {
            let scale = staged.states.iter().fold(1.0f64, |m, v| m.max(v.abs()));
            for (a, b) in folded.states.iter().zip(&staged.states) {
                prop_assert!((a - b).abs() <= 1e-11 * scale, "{} vs {}", a, b);
            }
            for (ta, tb) in folded.trace.values.iter().zip(&staged.trace.values) {
                for (a, b) in ta.iter().zip(tb) {
                    prop_assert!((a - b).abs() <= 1e-11 * scale, "trace {} vs {}", a, b);
                }
            }
        } else {
            prop_assert_eq!(
                std::mem::discriminant(&folded.stop),
                std::mem::discriminant(&staged.stop)
            );
        }
    }

    #[test]
    fn portable_and_avx2_kernels_are_bit_identical_at_every_width(
        width in 1usize..=UNROLLED + 2,
        rows in 1usize..24,
        seed in prop::collection::vec(-1e3f64..1e3, 24 * 20 + 20),
        checked in 0usize..7,
    ) {
        let Some(token) = Avx2::detect() else { return Ok(()) };
        let matrix = blocked(&seed[..rows * width], width);
        let z = &seed[24 * 20..24 * 20 + width];
        let padded = rows.div_ceil(4) * 4;
        let (mut a, mut b) = (vec![0.0; padded], vec![0.0; padded]);
        let checked = checked.min(padded / 4);
        let ok_a = Kernel::portable(width).product(&matrix, z, &mut a, checked, 500.0);
        let ok_b = Kernel::avx2(width, token).product(&matrix, z, &mut b, checked, 500.0);
        prop_assert_eq!(ok_a, ok_b);
        for (x, y) in a.iter().zip(&b) {
            prop_assert_eq!(x.to_bits(), y.to_bits());
        }
        // And both are the plain row-by-row product.
        for r in 0..rows {
            let mut s = 0.0;
            for i in 0..width {
                s += seed[r * width + i] * z[i];
            }
            prop_assert!((a[r] - s).abs() <= 1e-9 * (1.0 + s.abs()));
        }
    }
}

/// Runs `a` and `b` are the same bit for bit: stop, time, meters, states,
/// overloads, trace and counters.
fn same_bits(a: &engine::Run, b: &engine::Run) -> Result<(), TestCaseError> {
    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    prop_assert_eq!(format!("{:?}", a.stop), format!("{:?}", b.stop));
    prop_assert_eq!(a.time.to_bits(), b.time.to_bits());
    prop_assert_eq!(bits(&a.meters), bits(&b.meters));
    prop_assert_eq!(bits(&a.states), bits(&b.states));
    prop_assert_eq!(format!("{:?}", a.overloads), format!("{:?}", b.overloads));
    prop_assert_eq!(bits(&a.trace.times), bits(&b.trace.times));
    for (x, y) in a.trace.values.iter().zip(&b.trace.values) {
        prop_assert_eq!(bits(x), bits(y));
    }
    prop_assert_eq!(a.stats, b.stats);
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    #[test]
    fn lanes_are_bit_identical_to_runs_alone(
        n in 1usize..5,
        feeds in prop::collection::vec((0usize..5, 0usize..5, any::<bool>()), 1..8),
        lanes in prop::collection::vec(
            (
                prop::collection::vec(0.0f64..1.0, 8),
                prop::collection::vec(-90.0f64..90.0, 5),
                0.2f64..20.0,
                any::<bool>(),
                0usize..3,
            ),
            1..11,
        ),
    ) {
        // One board structure; each lane its own pots, ICs, run length,
        // recorder and plan (settling, full length, a diverging start).
        let programs: Vec<_> = lanes
            .iter()
            .map(|(settings, ics, _, _, _)| {
                let f: Vec<_> = feeds
                    .iter()
                    .zip(settings)
                    .map(|(&(to, from, invert), &s)| (to, from, s, invert))
                    .collect();
                let text = board(n, &f, ics).replace("settle_window: 1000.0", "settle_window: 0.5");
                compile_text(&text).unwrap()
            })
            .collect();
        let requests: Vec<RunRequest> = programs
            .iter()
            .zip(&lanes)
            .map(|(p, (_, _, max_time, recorded, plan))| {
                let mut r = if *recorded { RunRequest::new(p) } else { RunRequest::unrecorded(p) };
                r.options.max_time = *max_time;
                r.options.divergence_limit = 1e3;
                r.plan = [engine::RunPlan::Settle, engine::RunPlan::FullLength, engine::RunPlan::ReadAt(max_time / 2.0)][*plan];
                r
            })
            .collect();
        let batch: Vec<_> = programs.iter().map(|c| &c.program).zip(&requests).collect();
        let together = engine::run_lanes(&batch);
        prop_assert_eq!(together.len(), batch.len());
        for ((p, r), t) in batch.iter().zip(&together) {
            same_bits(t, &engine::run_with(p, r))?;
        }
    }

    #[test]
    fn the_lane_kernel_is_four_single_products_bit_for_bit(
        width in 1usize..=UNROLLED + 2,
        rows in 1usize..24,
        seed in prop::collection::vec(-1e3f64..1e3, 4 * (24 * 18 + 18)),
        checked in 0usize..7,
    ) {
        let padded = rows.div_ceil(4) * 4;
        let checked = checked.min(padded / 4);
        let per = 24 * 18 + 18;
        // Lane l's row-major matrix and z.
        let lane = |l: usize| {
            let s = &seed[l * per..(l + 1) * per];
            (s[..rows * width].to_vec(), s[24 * 18..24 * 18 + width].to_vec())
        };
        let lanes: Vec<_> = (0..4).map(lane).collect();
        // Laid out by lane: entry (r, i) of lane l at (r·width + i)·4 + l.
        let mut matrix = vec![0.0; rows * width * 4];
        let mut z = vec![0.0; width * 4];
        for (l, (m, zl)) in lanes.iter().enumerate() {
            for (k, v) in m.iter().enumerate() {
                matrix[4 * k + l] = *v;
            }
            for (i, v) in zl.iter().enumerate() {
                z[4 * i + l] = *v;
            }
        }
        let mut kernels = vec![(LaneKernel::portable(width), Kernel::portable(width))];
        kernels.extend(Avx2::detect().map(|t| (LaneKernel::avx2(width, t), Kernel::avx2(width, t))));
        for (lane_kernel, kernel) in kernels {
            let mut out = vec![0.0; rows * 4];
            let ok = lane_kernel.product(&matrix, &z, &mut out, 4 * checked, 500.0);
            for (l, (m, zl)) in lanes.iter().enumerate() {
                let mut alone = vec![0.0; padded];
                let ok_alone = kernel.product(&blocked(m, width), zl, &mut alone, checked, 500.0);
                prop_assert_eq!(ok & (1 << l) != 0, ok_alone);
                for r in 0..rows {
                    prop_assert_eq!(out[4 * r + l].to_bits(), alone[r].to_bits());
                }
            }
        }
    }
}
