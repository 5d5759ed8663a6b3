//! Lanes: many independent runs stepped together, each bit for bit the run
//! it would be alone.
//!
//! The studies make thousands of runs of one board (sweeps, optimiser
//! trials, turbulence seeds), each a chain of dependent RK4 steps whose
//! cost is mostly the latency of one matrix product. [`run_lanes`] steps
//! the folded runs of a batch together: during the quiet steps that every
//! lane may take (no observer due, the quick range check clearing it), the
//! products of four lanes of one shape are formed at once
//! ([`Folded::begin_four`], bit-identical to each lane's own), so four
//! independent chains fill the pipeline. At each boundary every lane takes
//! one step through its own [`Machine`]'s run loop, which observes, records,
//! settles, watches and stops it exactly as alone; a lane whose quick check
//! fails leaves the batch until that step is taken. Each lane retires on
//! its own (settled, overloaded, diverged, its end). A lane on the
//! stage-wise method runs alone.

use super::folded::Folded;
use super::machine::{Lane, Machine, Progress};
use super::{RUNS, Run, RunRequest, Stepper};
use crate::machine::program::Program;

/// Runs each `(program, request)` as [`super::run_with`] would, the folded
/// ones stepped together; the runs in the order given, each bit-identical
/// to its run alone.
pub fn run_lanes(lanes: &[(&Program, &RunRequest)]) -> Vec<Run> {
    RUNS.fetch_add(lanes.len() as u64, std::sync::atomic::Ordering::Relaxed);
    let mut machines: Vec<Machine> = lanes.iter().map(|(p, r)| Machine::new(p, r)).collect();
    let mut live: Vec<bool> = machines.iter_mut().map(|m| m.lane().is_some()).collect();
    for (m, &folded) in machines.iter_mut().zip(&live) {
        if !folded {
            m.operate();
        }
    }
    while live.iter().any(|&l| l) {
        quiet_stretch(&mut machines, &live);
        for (m, l) in machines.iter_mut().zip(live.iter_mut()) {
            if *l && matches!(m.step(), Progress::Stopped(_)) {
                *l = false;
            }
        }
    }
    machines.into_iter().map(Machine::finish).collect()
}

/// The quiet steps every live lane may take, taken together (a lane whose
/// quick check fails stops there); each machine's counters follow.
fn quiet_stretch(machines: &mut [Machine], live: &[bool]) {
    let mut going: Vec<&mut Machine> = machines
        .iter_mut()
        .zip(live)
        .filter(|(_, l)| **l)
        .map(|(m, _)| m)
        .collect();
    let room = going
        .iter_mut()
        .filter_map(|m| m.start_lane())
        .min()
        .unwrap_or(0);
    let mut done = vec![0u64; going.len()];
    let mut open: Vec<usize> = (0..going.len()).collect();
    let mut step = 0;
    while step < room && !open.is_empty() {
        let before = open.len();
        let taken = {
            let mut lanes: Vec<Lane> = going
                .iter_mut()
                .enumerate()
                .filter(|(i, _)| open.contains(i))
                .filter_map(|(_, m)| m.lane())
                .collect();
            steps_together(&mut lanes, step, room, &mut done, &open)
        };
        step += taken;
        open.retain(|&i| done[i] == step);
        if open.len() == before && taken == 0 {
            break;
        }
    }
    for (m, d) in going.iter_mut().zip(done) {
        m.took_quiet(d);
    }
}

/// Steps `lanes` (the machines `open` of the batch, whose quiet steps so
/// far are `done`) from quiet step `from` towards `room`, all together,
/// until one lane's quick check fails (that lane is left where it is) or
/// `room` is reached; returns the steps the others took.
fn steps_together(
    lanes: &mut [Lane],
    from: u64,
    room: u64,
    done: &mut [u64],
    open: &[usize],
) -> u64 {
    let mut step = from;
    while step < room {
        let mut all = true;
        for (k, group) in lanes.chunks_mut(4).enumerate() {
            let cleared = begin_group(group, step);
            for (j, (lane, ok)) in group.iter_mut().zip(cleared).enumerate() {
                let i = open[4 * k + j];
                if done[i] != step {
                    continue;
                }
                if ok {
                    let t = (lane.steps_done + step as f64) * lane.h;
                    lane.folded.advance(lane.program, t, lane.h);
                    done[i] += 1;
                } else {
                    all = false;
                }
            }
        }
        step += 1;
        if !all {
            break;
        }
    }
    step - from
}

/// The quick checks of a group of up to four lanes at quiet step `step`
/// of the stretch, their products formed together where the group is four
/// lanes of one shape.
#[inline]
fn begin_group(group: &mut [Lane], step: u64) -> [bool; 4] {
    let time = |l: &Lane| (l.steps_done + step as f64) * l.h;
    if let [a, b, c, d] = group {
        let shape = a.folded.shape();
        let same = [&b, &c, &d].iter().all(|l| l.folded.shape() == shape);
        let reference = a.reference;
        let one_reference = [&b, &c, &d].iter().all(|l| l.reference == reference);
        if same && one_reference {
            let times = [time(a), time(b), time(c), time(d)];
            return Folded::begin_four(
                [
                    &mut *a.folded,
                    &mut *b.folded,
                    &mut *c.folded,
                    &mut *d.folded,
                ],
                reference,
                times,
            );
        }
    }
    let mut ok = [false; 4];
    for (o, l) in ok.iter_mut().zip(group.iter_mut()) {
        let t = time(l);
        *o = l.folded.begin(l.reference, t);
    }
    ok
}
