//! The observers of accepted steps: the overload watch, the recorder, the
//! settle rule and a caller's [`StopRule`].
//!
//! Each observer looks at the machine only at step boundaries (the end of
//! an accepted step, the start of the next), and each but the watch keeps a
//! countdown of steps to the next boundary it must see, so the run loop
//! ([`super::Machine`]) takes the quiet steps up to the nearest one with
//! nothing but the step and the stepper's quick range check. The watch
//! looks closer only where that check cannot clear a step, and at the end.

use super::folded::Source;
use super::{Extremes, Overload, Stepper, Stop, Trace};
use crate::machine::program::{Program, Row};

/// A countdown that never runs out within a run.
pub(super) const NEVER: u64 = u64::MAX / 2;

/// Rows over the basis, flattened into two arrays.
pub(super) struct FlatRows {
    /// `(start, end)` into `index`/`coef` of each row.
    spans: Vec<(usize, usize)>,
    index: Vec<usize>,
    coef: Vec<f64>,
}

impl FlatRows {
    pub(super) fn new<'a>(rows: impl Iterator<Item = &'a Row>) -> Self {
        let mut f = FlatRows {
            spans: Vec::new(),
            index: Vec::new(),
            coef: Vec::new(),
        };
        for row in rows {
            let start = f.index.len();
            for &(b, v) in &row.0 {
                f.index.push(b);
                f.coef.push(v);
            }
            f.spans.push((start, f.index.len()));
        }
        f
    }

    /// Row `i` evaluated on `basis`.
    #[inline]
    fn eval(&self, i: usize, basis: &[f64]) -> f64 {
        let (start, end) = self.spans[i];
        self.index[start..end]
            .iter()
            .zip(&self.coef[start..end])
            .map(|(&b, &k)| k * basis[b])
            .sum()
    }
}

/// The overload watch: every amplifier against ± reference, the first
/// overload of each and its peak; a value past the divergence limit (or
/// not finite) ends the run.
pub(super) struct OverloadWatch {
    /// `(component, state)` of each integrator.
    states: Vec<(usize, usize)>,
    /// Component of each row in `rows`: every other amplifier.
    components: Vec<usize>,
    /// Their output rows.
    rows: FlatRows,
    reference: f64,
    divergence_limit: f64,
    /// Amplifiers that overloaded, in order of first overload.
    pub(super) overloads: Vec<Overload>,
    /// Index into `overloads` of each component's record.
    overload_of: Vec<Option<usize>>,
}

impl OverloadWatch {
    pub(super) fn new(p: &Program, divergence_limit: f64) -> Self {
        let mut states = Vec::new();
        let mut components = Vec::new();
        for (i, c) in p.components.iter().enumerate() {
            match c.state {
                Some(state) => states.push((i, state)),
                None if c.amplifier => components.push(i),
                None => {}
            }
        }
        let rows = FlatRows::new(components.iter().map(|&i| &p.components[i].output));
        OverloadWatch {
            states,
            components,
            rows,
            reference: p.reference,
            divergence_limit,
            overloads: Vec::new(),
            overload_of: vec![None; p.components.len()],
        }
    }

    /// Forgets every overload.
    pub(super) fn clear(&mut self) {
        self.overloads.clear();
        self.overload_of.iter_mut().for_each(|o| *o = None);
    }

    /// Checks every amplifier at `time` on states `x` and their `basis`.
    /// On divergence the states are made finite (no NaN reaches a
    /// reading: an infinite state is held at ± the divergence limit, a NaN
    /// at 0 V) and the stop is returned.
    pub(super) fn check(&mut self, x: &mut [f64], basis: &[f64], time: f64) -> Result<(), Stop> {
        let mut diverged = None;
        for i in 0..self.states.len() {
            let (c, j) = self.states[i];
            let v = x[j];
            if !within(v, self.reference) {
                self.out_of_range(c, v, time, &mut diverged);
            }
        }
        for i in 0..self.components.len() {
            let c = self.components[i];
            let v = self.rows.eval(i, basis);
            if !within(v, self.reference) {
                self.out_of_range(c, v, time, &mut diverged);
            }
        }
        match diverged {
            None => Ok(()),
            Some(stop) => {
                self.sanitize(x);
                Err(stop)
            }
        }
    }

    /// Records an overload of component `c` at value `v`, and (the first
    /// time in a check) the divergence if `v` is beyond the divergence
    /// limit or not finite. A diverging amplifier has overloaded too, at
    /// the latest where it diverged (a value that left the range within
    /// one step, as a singular open amplifier's does, is seen only there).
    #[cold]
    fn out_of_range(&mut self, c: usize, v: f64, time: f64, diverged: &mut Option<Stop>) {
        let limit = self.divergence_limit;
        let mut v = v;
        if !v.is_finite() || v.abs() > limit {
            // A value that overflowed in one step is reported as the limit
            // it passed, with its sign (0 V for NaN).
            v = if v.is_finite() {
                v
            } else if v.is_nan() {
                0.0
            } else {
                limit.copysign(v)
            };
            diverged.get_or_insert(Stop::Diverged {
                at: time,
                component: c,
                value: v,
            });
            if v == 0.0 {
                return;
            }
        }
        match self.overload_of[c] {
            None => {
                self.overload_of[c] = Some(self.overloads.len());
                self.overloads.push(Overload {
                    component: c,
                    first_at: time,
                    peak: v,
                    peak_at: time,
                });
            }
            Some(k) => {
                let o = &mut self.overloads[k];
                if v.abs() > o.peak.abs() {
                    o.peak = v;
                    o.peak_at = time;
                }
            }
        }
    }

    fn sanitize(&self, x: &mut [f64]) {
        let limit = self.divergence_limit;
        for v in x {
            if v.is_nan() {
                *v = 0.0;
            } else if v.is_infinite() {
                *v = limit.copysign(*v);
            }
        }
    }
}

/// `|v| ≤ reference`; false for NaN, so `!within` catches NaN too.
#[inline]
fn within(v: f64, reference: f64) -> bool {
    v.abs() <= reference
}

/// The recorder: it looks at its channels every `every` steps and keeps
/// at most `max_samples` samples; when full it keeps every other sample
/// and halves its rate, but goes on looking at the first rate: every
/// sample keeps the exact least and greatest value (with their times) of
/// each channel over every look in its interval ([`Trace::extremes`]), so
/// thinning never loses a peak.
pub(super) struct Recorder {
    pub(super) trace: Trace,
    /// The channels' output rows.
    rows: FlatRows,
    /// Where the stepper holds each channel, if it holds all.
    sources: Option<Vec<Source>>,
    /// Look every this many steps (the request's rate; never changes).
    every: u64,
    /// Looks per kept sample (doubles when the recorder is full).
    stride: u64,
    /// Looks folded into the last sample's interval since it was taken.
    since: u64,
    /// Steps to the next look (0: this boundary).
    pub(super) due: u64,
    max_samples: usize,
}

impl Recorder {
    /// A recorder of `channels` every `every` steps; `sources` says where
    /// the stepper holds them.
    pub(super) fn new(
        p: &Program,
        channels: &[usize],
        every: u64,
        max_samples: usize,
        sources: Option<Vec<Source>>,
    ) -> Self {
        Recorder {
            trace: Trace {
                values: vec![Vec::new(); channels.len()],
                extremes: vec![Vec::new(); channels.len()],
                times: Vec::new(),
                channels: channels.to_vec(),
            },
            rows: FlatRows::new(channels.iter().map(|&c| &p.components[c].output)),
            sources,
            every,
            stride: 1,
            since: 0,
            due: 0,
            max_samples,
        }
    }

    /// Empties the trace and restores the first rate.
    pub(super) fn clear(&mut self) {
        self.trace.times.clear();
        self.trace.values.iter_mut().for_each(Vec::clear);
        self.trace.extremes.iter_mut().for_each(Vec::clear);
        self.stride = 1;
        self.since = 0;
        self.due = 0;
    }

    /// Whether the stepper holds every channel.
    pub(super) fn held_by_stepper(&self) -> bool {
        self.sources.is_some()
    }

    /// A look at `time` read straight from the stepper (after
    /// [`Stepper::begin`]).
    #[inline]
    pub(super) fn sample_stepper<S: Stepper>(&mut self, time: f64, s: &S) {
        if self.stride == 1 {
            // Not thinned yet: every look is a sample, its own extremes.
            self.trace.times.push(time);
            let values = self.trace.values.iter_mut();
            for (values, &src) in values.zip(self.sources.iter().flatten()) {
                values.push(s.value(src));
            }
            return;
        }
        let look = (self.push_due(), true);
        let sources = self.sources.iter().flatten();
        for (c, &src) in sources.enumerate() {
            self.trace.take(c, time, s.value(src), look);
        }
        self.trace.end_look(time, look.0);
    }

    /// A look at `time` evaluated on the basis.
    pub(super) fn sample_basis(&mut self, time: f64, basis: &[f64]) {
        let look = (self.push_due(), self.stride > 1);
        for c in 0..self.trace.channels.len() {
            self.trace.take(c, time, self.rows.eval(c, basis), look);
        }
        self.trace.end_look(time, look.0);
    }

    /// The last look of a run, at its end: always a sample of its own.
    pub(super) fn sample_end(&mut self, time: f64, basis: &[f64]) {
        self.since = self.stride - 1;
        self.sample_basis(time, basis);
    }

    /// Whether this look starts a new sample (else it is folded into the
    /// last sample's extremes).
    #[inline]
    fn push_due(&self) -> bool {
        self.since + 1 >= self.stride
    }

    /// After a look: the next is due at the request's rate; then, if the
    /// recorder is full, keeps every other sample (each kept one taking
    /// the extremes of the one after it) and doubles the looks per sample
    /// (the next sample falls on the new grid).
    #[inline]
    pub(super) fn sampled(&mut self) {
        self.due = self.every;
        if self.stride > 1 {
            if !self.push_due() {
                self.since += 1;
                return;
            }
            self.since = 0;
        }
        if self.trace.times.len() >= self.max_samples.max(2) {
            self.thin();
        }
    }

    /// The recorder is full: keeps every other sample, each taking the
    /// extremes of the one after it, and doubles the looks per sample.
    #[cold]
    fn thin(&mut self) {
        let len = self.trace.times.len();
        fn halve<T: Copy>(v: &mut Vec<T>, merge: impl Fn(T, T) -> T) {
            let mut k = 0;
            for i in (0..v.len()).step_by(2) {
                v[k] = match v.get(i + 1) {
                    Some(&next) => merge(v[i], next),
                    None => v[i],
                };
                k += 1;
            }
            v.truncate(k);
        }
        if self.stride == 1 {
            self.trace.start_extremes();
        }
        halve(&mut self.trace.times, |a, _| a);
        self.trace
            .values
            .iter_mut()
            .for_each(|v| halve(v, |a, _| a));
        let extremes = self.trace.extremes.iter_mut();
        extremes.for_each(|v| halve(v, Extremes::merge));
        // The last kept sample now also covers the one after it when the
        // count was even.
        if len.is_multiple_of(2) {
            self.since = self.stride;
        }
        self.stride *= 2;
    }
}

/// The settle rule: at the end of every window of `window` steps the meter
/// voltages are compared with their values one window earlier; the run has
/// settled when, for every meter, `|Δm| ≤ tolerance · |m|` (plus 1e-12 of
/// the reference, so a meter that reads exactly 0 settles).
pub(super) struct SettleRule {
    /// Steps per window ([`NEVER`] when the plan does not settle).
    window: u64,
    /// Steps to the next window end (0: this boundary).
    pub(super) due: u64,
    tolerance: f64,
    reference: f64,
    previous: Vec<f64>,
    current: Vec<f64>,
    windows_seen: u32,
}

impl SettleRule {
    /// The rule for `p` with `window` steps (or [`NEVER`]).
    pub(super) fn new(p: &Program, window: u64, tolerance: f64) -> Self {
        SettleRule {
            window,
            due: window,
            tolerance,
            reference: p.reference,
            previous: vec![0.0; p.meters.len()],
            current: vec![0.0; p.meters.len()],
            windows_seen: 0,
        }
    }

    /// Back to before the first window.
    pub(super) fn clear(&mut self) {
        self.due = self.window;
        self.windows_seen = 0;
    }

    /// At a window's end: whether the meters in `x` have settled since the
    /// last one.
    pub(super) fn settled(&mut self, p: &Program, x: &[f64]) -> bool {
        self.due = self.window;
        for (m, meter) in self.current.iter_mut().zip(&p.meters) {
            *m = x[meter.state];
        }
        self.windows_seen += 1;
        if self.windows_seen > 1 {
            let (tol, reference) = (self.tolerance, self.reference);
            let settled = self
                .previous
                .iter()
                .zip(&self.current)
                .all(|(a, b)| (b - a).abs() <= tol * b.abs() + 1e-12 * reference);
            if settled {
                return true;
            }
        }
        std::mem::swap(&mut self.previous, &mut self.current);
        false
    }
}

/// What a [`StopRule`] sees of the machine at a step boundary.
pub struct Moment<'a> {
    /// Machine time, macsecs.
    pub time: f64,
    /// Steps taken so far.
    pub step: u64,
    /// Every state, volts.
    pub states: &'a [f64],
    program: &'a Program,
    basis: &'a [f64],
}

impl<'a> Moment<'a> {
    pub(super) fn new(
        program: &'a Program,
        time: f64,
        step: u64,
        states: &'a [f64],
        basis: &'a [f64],
    ) -> Self {
        Moment {
            time,
            step,
            states,
            program,
            basis,
        }
    }

    /// The output of component `component` (an index into
    /// [`Program::components`]), volts.
    pub fn output(&self, component: usize) -> f64 {
        self.program.components[component].output.eval(self.basis)
    }
}

/// A caller's own stop rule, an observer of accepted steps beside the
/// settle rule, the overload watch and the recorder: it looks at the
/// machine every [`StopRule::every`] steps (first at the first boundary
/// the call reaches that no observer has seen yet) and may hold it there
/// ([`super::Machine::operate_until`], [`super::run_until`]). A closure
/// `FnMut(&Moment) -> bool` is a rule that looks at every step.
pub trait StopRule {
    /// Steps between looks (at least 1; default 1).
    fn every(&self) -> u64 {
        1
    }

    /// Whether to hold the machine at this moment.
    fn holds(&mut self, moment: &Moment<'_>) -> bool;
}

impl<F: FnMut(&Moment<'_>) -> bool> StopRule for F {
    fn holds(&mut self, moment: &Moment<'_>) -> bool {
        self(moment)
    }
}
