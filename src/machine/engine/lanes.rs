//! Lanes: many independent runs stepped together, each bit for bit the run
//! it would be alone.
//!
//! The studies make thousands of runs of one board (sweeps, optimiser
//! trials, turbulence seeds), each a chain of dependent RK4 steps whose
//! cost is mostly the latency of one matrix product. [`run_lanes`] groups
//! the folded runs by the structure of their step ([`LaneShape`]: the same
//! board with other pots, gains, ICs, seeds or step), and steps each batch
//! of up to [`BATCH`] of them together, laid out by lane (structure of
//! arrays: every matrix entry, state and product row holds its lanes side
//! by side), four lanes to a vector ([`LaneKernel`]). Every lane's
//! arithmetic is its run's alone, operation for operation, so its numbers
//! are the same bits.
//!
//! **Boundaries.** A lane's own [`Machine`] takes every step at which an
//! observer of that run is due (recorder, settle window, the end) or its
//! quick range check fails: the lane's states are handed to it, it takes
//! that one step as alone (observing, recording, settling, watching and
//! stopping the run), and hands them back. A lane whose run stops retires
//! at once (settled, diverged, its end); the last lane takes its place, so
//! the vectors stay full. Batches run in parallel (rayon); a run on the
//! stage-wise stepper runs alone.

use rayon::prelude::*;

use super::folded::LaneShape;
use super::kernel::{LANES, LaneKernel};
use super::machine::{Machine, Progress};
use super::{RUNS, Run, RunRequest};
use crate::machine::program::Program;

/// Most runs stepped together in one batch (a multiple of [`LANES`]).
pub const BATCH: usize = 8;

/// Runs each `(program, request)` as [`super::run_with`] would, the folded
/// ones of one step structure stepped together in batches (in parallel);
/// the runs in the order given, each bit-identical to its run alone.
pub fn run_lanes(lanes: &[(&Program, &RunRequest)]) -> Vec<Run> {
    RUNS.fetch_add(lanes.len() as u64, std::sync::atomic::Ordering::Relaxed);
    let mut machines: Vec<Option<Machine>> = lanes
        .iter()
        .map(|(p, r)| Some(Machine::new(p, r)))
        .collect();
    let mut keys: Vec<(LaneShape, u64)> = Vec::new();
    let mut groups: Vec<Vec<usize>> = Vec::new();
    let mut alone = Vec::new();
    for (i, m) in machines.iter_mut().enumerate() {
        let reference = lanes[i].0.reference;
        match m
            .as_mut()
            .and_then(|m| m.folded_mut())
            .map(|f| f.lane_shape())
        {
            Some(shape) if shape.quick => {
                let key = (shape, reference.to_bits());
                match keys.iter().position(|k| *k == key) {
                    Some(g) => groups[g].push(i),
                    None => {
                        keys.push(key);
                        groups.push(vec![i]);
                    }
                }
            }
            _ => alone.push(i),
        }
    }
    let mut work: Vec<(Option<LaneShape>, Vec<usize>, Vec<Machine>)> = alone
        .into_iter()
        .map(|i| (None, vec![i], vec![machines[i].take().expect("a machine")]))
        .collect();
    for ((shape, _), members) in keys.into_iter().zip(groups) {
        for chunk in members.chunks(BATCH) {
            let batch = chunk
                .iter()
                .map(|&i| machines[i].take().expect("a machine"));
            work.push((Some(shape.clone()), chunk.to_vec(), batch.collect()));
        }
    }
    work.par_iter_mut()
        .for_each(|(shape, _, batch)| match shape {
            Some(shape) => Batch::new(shape.clone(), batch).run(),
            None => {
                for m in batch.iter_mut() {
                    m.operate();
                }
            }
        });
    for (_, indices, batch) in work {
        for (i, m) in indices.into_iter().zip(batch) {
            machines[i] = Some(m);
        }
    }
    machines
        .into_iter()
        .map(|m| m.expect("every machine comes back").finish())
        .collect()
}

/// A batch of runs of one [`LaneShape`], laid out by lane: slot `s` is
/// lane `s % 4` of group `s / 4`; the live slots come first.
struct Batch<'b, 'p> {
    machines: &'b mut [Machine<'p>],
    shape: LaneShape,
    kernel: LaneKernel,
    reference: f64,
    /// The machine of each slot.
    slots: Vec<usize>,
    /// Slots whose runs go on.
    live: usize,
    /// Per group: `rows × width × 4` matrix entries.
    matrix: Vec<f64>,
    /// Per group: `width × 4` entries of `z`.
    z: Vec<f64>,
    /// Per group: `rows × 4` entries of the product.
    out: Vec<f64>,
    /// Per group: `passive × 4` passive states.
    p: Vec<f64>,
    /// Per group: `terms × 4` product terms' coefficients.
    w: Vec<f64>,
    /// Steps the batch has taken.
    now: u64,
    /// Per slot: the step at which its machine last had its states.
    synced_at: Vec<u64>,
    /// Per slot: the step at which an observer of its run is due.
    due_at: Vec<u64>,
    /// Per slot: the machine's steps taken (as its float) when synced, and
    /// its step, for the held sources' times.
    clock: Vec<(f64, f64)>,
}

impl<'b, 'p> Batch<'b, 'p> {
    /// The batch of `machines` (all of `shape`, on one reference), each
    /// loaded into its slot.
    fn new(shape: LaneShape, machines: &'b mut [Machine<'p>]) -> Self {
        let n = machines.len();
        let groups = n.div_ceil(LANES);
        let reference = machines[0].reference();
        let (w, r) = (shape.width, shape.rows);
        let mut batch = Batch {
            kernel: LaneKernel::best(w),
            reference,
            slots: (0..n).collect(),
            live: n,
            matrix: vec![0.0; groups * r * w * LANES],
            z: vec![0.0; groups * w * LANES],
            out: vec![0.0; groups * r * LANES],
            p: vec![0.0; groups * shape.passive * LANES],
            w: vec![0.0; groups * shape.terms.len() * LANES],
            now: 0,
            synced_at: vec![0; n],
            due_at: vec![0; n],
            clock: vec![(0.0, 0.0); n],
            shape,
            machines,
        };
        for s in 0..n {
            batch.fill_numbers(s);
            batch.take_state(s);
        }
        batch
    }

    /// The offset of slot `s` in a per-group array of `per` entries a lane.
    #[inline]
    fn at(s: usize, per: usize, k: usize) -> usize {
        ((s / LANES) * per + k) * LANES + s % LANES
    }

    /// Slot `s`'s matrix and coefficients, from its machine's stepper.
    fn fill_numbers(&mut self, s: usize) {
        let (w, rows) = (self.shape.width, self.shape.rows);
        let f = self.machines[self.slots[s]]
            .folded_mut()
            .expect("a lane has a folded stepper");
        for r in 0..rows {
            for i in 0..w {
                self.matrix[Self::at(s, rows * w, r * w + i)] = f.entry(r, i);
            }
        }
        for (t, c) in f.term_weights().enumerate() {
            self.w[Self::at(s, self.shape.terms.len(), t)] = c;
        }
        self.z[Self::at(s, w, self.shape.active)] = 1.0;
    }

    /// Loads slot `s`'s states from its machine (at a step boundary) and
    /// when its next observer is due.
    fn take_state(&mut self, s: usize) {
        let (w, np) = (self.shape.width, self.shape.passive);
        let m = &mut self.machines[self.slots[s]];
        let room = m.start_lane().expect("a lane has a folded stepper");
        self.clock[s] = m.clock();
        let (z, p) = m.folded_mut().expect("folded").lane_state();
        for (i, v) in z.iter().enumerate() {
            self.z[Self::at(s, w, i)] = *v;
        }
        for (j, v) in p.iter().enumerate() {
            self.p[Self::at(s, np, j)] = *v;
        }
        self.synced_at[s] = self.now;
        self.due_at[s] = self.now + room;
    }

    /// Hands slot `s`'s states (at the current step) to its machine.
    fn give_state(&mut self, s: usize) {
        let (w, np) = (self.shape.width, self.shape.passive);
        let m = &mut self.machines[self.slots[s]];
        let (z, p) = m.folded_mut().expect("folded").lane_state_mut();
        for (i, v) in z.iter_mut().enumerate() {
            *v = self.z[Self::at(s, w, i)];
        }
        for (j, v) in p.iter_mut().enumerate() {
            *v = self.p[Self::at(s, np, j)];
        }
        m.took_quiet(self.now - self.synced_at[s]);
    }

    /// Steps the batch until every run has stopped.
    fn run(mut self) {
        let mut next = self.next_due();
        while self.live > 0 {
            let due = self.now == next;
            if self.step(due) || due {
                next = self.next_due();
            }
        }
    }

    /// The first step at which some live slot's observer is due.
    fn next_due(&self) -> u64 {
        self.due_at[..self.live]
            .iter()
            .copied()
            .min()
            .unwrap_or(u64::MAX)
    }

    /// One step of every live slot; the slots whose check fails, or whose
    /// observer is due (if `due`), take it through their machines. Returns
    /// whether any did.
    fn step(&mut self, due: bool) -> bool {
        if self.shape.held > 0 {
            self.hold_sources();
        }
        let mut slow: Vec<usize> = Vec::new();
        for g in 0..self.live.div_ceil(LANES) {
            let mask = self.product(g);
            for l in 0..LANES {
                let s = g * LANES + l;
                if s < self.live && (mask & (1 << l) == 0 || (due && self.due_at[s] == self.now)) {
                    self.give_state(s);
                    slow.push(s);
                }
            }
            self.advance(g);
        }
        self.now += 1;
        // Last slot first: a retiring slot takes the last live one's place.
        for &s in slow.iter().rev() {
            match self.machines[self.slots[s]].step() {
                Progress::Stopped(_) => self.retire(s),
                _ => self.take_state(s),
            }
        }
        !slow.is_empty()
    }

    /// Each live slot's held sources for its coming step.
    fn hold_sources(&mut self) {
        let (w, first) = (self.shape.width, self.shape.active + 1);
        for s in 0..self.live {
            let (steps, h) = self.clock[s];
            let time = (steps + (self.now - self.synced_at[s]) as f64) * h;
            let f = self.machines[self.slots[s]].folded_mut().expect("folded");
            for (k, v) in f.held_at(time).iter().enumerate() {
                self.z[Self::at(s, w, first + k)] = *v;
            }
        }
    }

    /// Group `g`'s product and quick range check: the mask of its lanes
    /// cleared.
    #[inline]
    fn product(&mut self, g: usize) -> u8 {
        let (w, rows, np) = (self.shape.width, self.shape.rows, self.shape.passive);
        let m = &self.matrix[g * rows * w * LANES..(g + 1) * rows * w * LANES];
        let z = &self.z[g * w * LANES..(g + 1) * w * LANES];
        let out = &mut self.out[g * rows * LANES..(g + 1) * rows * LANES];
        let mask = self
            .kernel
            .product(m, z, out, self.shape.checked_rows, self.reference);
        let p = &self.p[g * np * LANES..(g + 1) * np * LANES];
        let mut ok = [true; LANES];
        for v in p.chunks_exact(LANES) {
            for (o, x) in ok.iter_mut().zip(v) {
                *o &= x.abs() <= self.reference;
            }
        }
        ok.iter()
            .enumerate()
            .fold(mask, |m, (l, &o)| if o { m } else { m & !(1 << l) })
    }

    /// Group `g`'s folded step after its product, as [`super::Stepper::advance`]
    /// takes it for each lane.
    #[inline]
    fn advance(&mut self, g: usize) {
        let sh = &self.shape;
        let (w, rows, np, nt) = (sh.width, sh.rows, sh.passive, sh.terms.len());
        let out = &self.out[g * rows * LANES..(g + 1) * rows * LANES];
        let p = &mut self.p[g * np * LANES..(g + 1) * np * LANES];
        let coef = &self.w[g * nt * LANES..(g + 1) * nt * LANES];
        let lane = |row: usize| &out[row * LANES..(row + 1) * LANES];
        for &(j, row) in &sh.linear {
            for (pj, o) in p[j * LANES..(j + 1) * LANES].iter_mut().zip(lane(row)) {
                *pj += *o;
            }
        }
        let (now, later) = (sh.active, sh.checked_end);
        for (t, &(j, a, b)) in sh.terms.iter().enumerate() {
            let (na, nb) = (lane(now + a), lane(now + b));
            let ua = [0, 1, 2].map(|k| lane(later + 3 * a + k));
            let ub = [0, 1, 2].map(|k| lane(later + 3 * b + k));
            for l in 0..LANES {
                p[j * LANES + l] += coef[t * LANES + l]
                    * (na[l] * nb[l]
                        + 2.0 * (ua[0][l] * ub[0][l] + ua[1][l] * ub[1][l])
                        + ua[2][l] * ub[2][l]);
            }
        }
        let nz = sh.active * LANES;
        self.z[g * w * LANES..g * w * LANES + nz].copy_from_slice(&out[..nz]);
    }

    /// Slot `s`'s run has stopped: the last live slot moves into it.
    fn retire(&mut self, s: usize) {
        let last = self.live - 1;
        if s != last {
            self.slots.swap(s, last);
            self.synced_at[s] = self.synced_at[last];
            self.due_at[s] = self.due_at[last];
            self.clock[s] = self.clock[last];
            for (data, per) in self.per_slot() {
                for k in 0..per {
                    data[Self::at(s, per, k)] = data[Self::at(last, per, k)];
                }
            }
        }
        self.clear(last);
        self.live = last;
    }

    /// Every per-slot array with its entries per lane: what moves with a
    /// slot and what an empty slot clears.
    fn per_slot(&mut self) -> [(&mut Vec<f64>, usize); 4] {
        let sh = &self.shape;
        let (w, rows, np, nt) = (sh.width, sh.rows, sh.passive, sh.terms.len());
        [
            (&mut self.matrix, rows * w),
            (&mut self.z, w),
            (&mut self.p, np),
            (&mut self.w, nt),
        ]
    }

    /// An empty slot: zeros, so its lane's product is 0 and clears.
    fn clear(&mut self, s: usize) {
        for (data, per) in self.per_slot() {
            for k in 0..per {
                data[Self::at(s, per, k)] = 0.0;
            }
        }
    }
}
