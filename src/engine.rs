//! The engine: runs a compiled [`Program`] through the machine's modes
//! IC → OP → HOLD with fixed-step classical RK4, until every integral-square
//! meter settles, the longest run is reached, or the board diverges.
//!
//! **Settle rule.** At the end of every window of `settle_window` macsecs the
//! meter voltages are compared with their values one window earlier; the run
//! has settled when, for every meter, `|Δm| ≤ settle_tolerance · |m|`
//! (plus 1e-12 of the reference, so a meter that reads exactly 0 settles).
//!
//! **Overload.** After every step each amplifier output (integrators, summers,
//! inverters, squarers) is compared with ± reference; the first overload of
//! each amplifier (when, value) and its peak are kept. A voltage beyond the
//! divergence limit, or not finite, ends the run as diverged: no NaN reaches
//! a reading.
//!
//! **Two steppers, one method.** The general stepper evaluates the four RK4
//! stages from the program's sparse rows. When the board's dynamics are
//! linear and its squarers only feed meters (every board in this project),
//! the [`Folded`] stepper applies the same RK4 step in closed form: for
//! `ż = A z` one RK4 step is exactly `z ← (I + hA + (hA)²/2 + (hA)³/6 +
//! (hA)⁴/24) z`, and each meter's increment `h/6 Σ ωᵢ f(zᵢ)` is a sum of squares
//! of precomputed rows times `z`. Same arithmetic, folded at compile time;
//! the tests check the two agree to rounding. The inner loop allocates
//! nothing and looks nothing up by name.

use crate::compiler::{Program, RunOptions};

/// Machine mode.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mode {
    /// Integrators held at their initial conditions.
    Ic,
    /// Computing.
    Op,
    /// Integrators frozen; meters read.
    Hold,
}

/// Why a run stopped.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Stop {
    /// Every meter settled at this machine time (macsecs).
    Settled {
        /// Machine time of settling.
        at: f64,
    },
    /// The longest run was reached before the meters settled.
    TimeLimit {
        /// Machine time at the end.
        at: f64,
    },
    /// An amplifier's output left the divergence limit (or was not finite).
    Diverged {
        /// Machine time of divergence.
        at: f64,
        /// Component index.
        component: usize,
        /// Its last finite value, volts.
        value: f64,
    },
}

/// The overload record of one amplifier.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Overload {
    /// Component index.
    pub component: usize,
    /// Machine time of the first overload, macsecs.
    pub first_at: f64,
    /// Largest |output| seen, volts (signed value at the peak).
    pub peak: f64,
    /// Machine time of the peak.
    pub peak_at: f64,
}

/// Counters of work done.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Stats {
    /// RK4 steps taken.
    pub steps: u64,
    /// Derivative evaluations (4 per step; folded steps count their 4 stages).
    pub evaluations: u64,
}

/// Strip-chart recording of the recorder channels.
#[derive(Debug, Clone, Default)]
pub struct Trace {
    /// Component index of each channel.
    pub channels: Vec<usize>,
    /// Sample times, macsecs.
    pub times: Vec<f64>,
    /// `values[c][k]`: channel `c` at `times[k]`, volts.
    pub values: Vec<Vec<f64>>,
}

/// The outcome of one run.
#[derive(Debug, Clone)]
pub struct Run {
    /// Why it stopped.
    pub stop: Stop,
    /// Mode the machine was left in.
    pub mode: Mode,
    /// Machine time at the end, macsecs.
    pub time: f64,
    /// Meter voltages in [`Program::meters`] order, volts (NaN never appears:
    /// a diverged run keeps the last finite values, flagged by `stop`).
    pub meters: Vec<f64>,
    /// Every state at the end, volts.
    pub states: Vec<f64>,
    /// Amplifiers that overloaded, in order of first overload.
    pub overloads: Vec<Overload>,
    /// Recorder trace.
    pub trace: Trace,
    /// Work counters.
    pub stats: Stats,
}

impl Run {
    /// Whether the readings can be trusted: settled, nothing overloaded.
    pub fn is_valid(&self) -> bool {
        matches!(self.stop, Stop::Settled { .. }) && self.overloads.is_empty()
    }
}

/// Which stepper to use.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Method {
    /// Folded RK4 where the board allows it, else stage-wise.
    #[default]
    Auto,
    /// Always evaluate the four stages from the sparse rows.
    StageWise,
}

/// Runs a program IC → OP → HOLD with its own options.
pub fn run(program: &Program) -> Run {
    run_with(program, &program.options, Method::Auto)
}

/// Runs a program with given options and stepper.
pub fn run_with(program: &Program, options: &RunOptions, method: Method) -> Run {
    let mut machine = Machine::new(program, options, method);
    machine.operate();
    machine.finish()
}

/// The stage-wise RK4 stepper over the program's rows.
struct StageWise {
    k: [Vec<f64>; 4],
    tmp: Vec<f64>,
    basis: Vec<f64>,
}

impl StageWise {
    fn new(p: &Program) -> Self {
        let n = p.n_states();
        Self {
            k: [vec![0.0; n], vec![0.0; n], vec![0.0; n], vec![0.0; n]],
            tmp: vec![0.0; n],
            basis: vec![0.0; p.basis_len()],
        }
    }

    /// One RK4 step of size `h` in place.
    fn step(&mut self, p: &Program, x: &mut [f64], h: f64) {
        let [k1, k2, k3, k4] = &mut self.k;
        derivative(p, x, &mut self.basis, k1);
        for (t, (xi, ki)) in self.tmp.iter_mut().zip(x.iter().zip(k1.iter())) {
            *t = xi + 0.5 * h * ki;
        }
        derivative(p, &self.tmp, &mut self.basis, k2);
        for (t, (xi, ki)) in self.tmp.iter_mut().zip(x.iter().zip(k2.iter())) {
            *t = xi + 0.5 * h * ki;
        }
        derivative(p, &self.tmp, &mut self.basis, k3);
        for (t, (xi, ki)) in self.tmp.iter_mut().zip(x.iter().zip(k3.iter())) {
            *t = xi + h * ki;
        }
        derivative(p, &self.tmp, &mut self.basis, k4);
        for (i, xi) in x.iter_mut().enumerate() {
            *xi += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
    }
}

/// Fills `basis` from states `x` (squarers in order) and writes `dx/dτ`.
fn derivative(p: &Program, x: &[f64], basis: &mut [f64], out: &mut [f64]) {
    fill_basis(p, x, basis);
    for (o, row) in out.iter_mut().zip(&p.derivatives) {
        *o = row.eval(basis);
    }
}

/// `[states…, 1, squarer outputs…]` for states `x`.
fn fill_basis(p: &Program, x: &[f64], basis: &mut [f64]) {
    let n = x.len();
    basis[..n].copy_from_slice(x);
    basis[n] = 1.0;
    for (k, row) in p.squarer_inputs.iter().enumerate() {
        let e = row.eval(basis);
        basis[n + 1 + k] = e * e / p.reference;
    }
}

/// RK4 folded for linear dynamics with squarers that feed only meters.
pub struct Folded {
    /// States that the dynamics use (augmented with the constant last).
    active: Vec<usize>,
    /// States nothing reads (meters and other end-of-chain integrators).
    passive: Vec<usize>,
    /// Step matrix, `na × na` row-major, `na = active.len() + 1`.
    phi: Vec<f64>,
    /// Per squarer: its input row times stage matrices `S1…S4`, `4 × na`.
    stage_rows: Vec<f64>,
    /// Per passive state: `h/6 Σ ωᵢ c Sᵢ` for its linear part, `na`.
    passive_linear: Vec<f64>,
    /// Per passive state: `(squarer, h/6 · weight / reference)` terms.
    passive_squares: Vec<Vec<(usize, f64)>>,
    /// Current augmented active state.
    z: Vec<f64>,
    z_next: Vec<f64>,
    /// Per squarer: `Σ ωᵢ uᵢ²` and the stage-1 input `u₁`.
    sq_sum: Vec<f64>,
    sq_now: Vec<f64>,
}

impl Folded {
    /// Builds the folded stepper for step `h`, or `None` if the board's
    /// dynamics are not linear with meter-only squarers.
    pub fn new(p: &Program, h: f64) -> Option<Self> {
        let n = p.n_states();
        let nq = p.squarer_inputs.len();
        let used = |j: usize| {
            p.derivatives.iter().any(|r| r.coef(j) != 0.0)
                || p.squarer_inputs.iter().any(|r| r.coef(j) != 0.0)
        };
        let active: Vec<usize> = (0..n).filter(|&j| used(j)).collect();
        let passive: Vec<usize> = (0..n).filter(|&j| !used(j)).collect();
        let is_sq = |b: usize| b > n;
        if active
            .iter()
            .any(|&j| p.derivatives[j].0.iter().any(|&(b, _)| is_sq(b)))
        {
            return None;
        }
        if p.squarer_inputs
            .iter()
            .any(|r| r.0.iter().any(|&(b, _)| is_sq(b)))
        {
            return None;
        }
        let na = active.len() + 1;
        // Map basis index → augmented index.
        let aug = |b: usize| -> Option<usize> {
            if b == n {
                Some(na - 1)
            } else {
                active.iter().position(|&j| j == b)
            }
        };
        let to_aug = |row: &crate::compiler::Row| -> Vec<f64> {
            let mut v = vec![0.0; na];
            for &(b, c) in &row.0 {
                if let Some(i) = aug(b) {
                    v[i] += c;
                }
            }
            v
        };
        let mut a = nalgebra::DMatrix::<f64>::zeros(na, na);
        for (r, &j) in active.iter().enumerate() {
            for (c, v) in to_aug(&p.derivatives[j]).into_iter().enumerate() {
                a[(r, c)] = v;
            }
        }
        let id = nalgebra::DMatrix::<f64>::identity(na, na);
        let ha = &a * h;
        let ha2 = &ha * &ha;
        let ha3 = &ha2 * &ha;
        let ha4 = &ha3 * &ha;
        let phi = &id + &ha + &ha2 / 2.0 + &ha3 / 6.0 + &ha4 / 24.0;
        let s1 = id.clone();
        let s2 = &id + &a * (h / 2.0);
        let s3 = &id + &a * (h / 2.0) * &s2;
        let s4 = &id + &a * h * &s3;
        let stages = [s1, s2, s3, s4];
        let omega = [1.0, 2.0, 2.0, 1.0];
        let mut stage_rows = Vec::with_capacity(nq * 4 * na);
        for row in &p.squarer_inputs {
            let l = nalgebra::RowDVector::from_vec(to_aug(row));
            for s in &stages {
                stage_rows.extend((&l * s).iter().copied());
            }
        }
        let mut passive_linear = Vec::with_capacity(passive.len() * na);
        let mut passive_squares = Vec::with_capacity(passive.len());
        for &j in &passive {
            let row = &p.derivatives[j];
            let c = nalgebra::RowDVector::from_vec(to_aug(row));
            let mut acc = nalgebra::RowDVector::<f64>::zeros(na);
            for (s, w) in stages.iter().zip(omega) {
                acc += &c * s * (w * h / 6.0);
            }
            passive_linear.extend(acc.iter().copied());
            passive_squares.push(
                row.0
                    .iter()
                    .filter(|&&(b, _)| is_sq(b))
                    .map(|&(b, w)| (b - n - 1, w * h / 6.0 / p.reference))
                    .collect(),
            );
        }
        Some(Self {
            phi: phi.transpose().as_slice().to_vec(),
            active,
            passive,
            stage_rows,
            passive_linear,
            passive_squares,
            z: vec![0.0; na],
            z_next: vec![0.0; na],
            sq_sum: vec![0.0; nq],
            sq_now: vec![0.0; nq],
        })
    }

    /// Loads the augmented state from `x` and evaluates the squarer inputs.
    #[inline]
    fn load(&mut self, x: &[f64]) {
        let na = self.z.len();
        for (zi, &j) in self.z.iter_mut().zip(&self.active) {
            *zi = x[j];
        }
        self.z[na - 1] = 1.0;
        for (k, rows) in self.stage_rows.chunks_exact(4 * na).enumerate() {
            let mut sum = 0.0;
            let mut first = 0.0;
            for (i, r) in rows.chunks_exact(na).enumerate() {
                let u: f64 = r.iter().zip(&self.z).map(|(a, b)| a * b).sum();
                if i == 0 {
                    first = u;
                    sum += u * u;
                } else if i == 3 {
                    sum += u * u;
                } else {
                    sum += 2.0 * u * u;
                }
            }
            self.sq_sum[k] = sum;
            self.sq_now[k] = first;
        }
    }

    /// One folded RK4 step of `x` in place (after [`Folded::load`]).
    #[inline]
    fn step(&mut self, x: &mut [f64]) {
        let na = self.z.len();
        for (zn, row) in self.z_next.iter_mut().zip(self.phi.chunks_exact(na)) {
            *zn = row.iter().zip(&self.z).map(|(a, b)| a * b).sum();
        }
        for (p, &j) in self.passive.iter().enumerate() {
            let lin: f64 = self.passive_linear[p * na..(p + 1) * na]
                .iter()
                .zip(&self.z)
                .map(|(a, b)| a * b)
                .sum();
            let sq: f64 = self.passive_squares[p]
                .iter()
                .map(|&(k, w)| w * self.sq_sum[k])
                .sum();
            x[j] += lin + sq;
        }
        for (&j, zn) in self.active.iter().zip(&self.z_next) {
            x[j] = *zn;
        }
    }
}

/// The machine: a program, its state and mode.
pub struct Machine<'p> {
    program: &'p Program,
    options: RunOptions,
    mode: Mode,
    time: f64,
    x: Vec<f64>,
    basis: Vec<f64>,
    general: StageWise,
    folded: Option<Folded>,
    overloads: Vec<Overload>,
    overload_of: Vec<Option<usize>>,
    amplifiers: Vec<usize>,
    trace: Trace,
    stats: Stats,
    stop: Option<Stop>,
}

impl<'p> Machine<'p> {
    /// A machine in IC mode with the program patched in.
    pub fn new(program: &'p Program, options: &RunOptions, method: Method) -> Self {
        let folded = match method {
            Method::Auto => Folded::new(program, options.step),
            Method::StageWise => None,
        };
        let steps_est = (options.max_time / options.record_interval).ceil() as usize + 2;
        let channels = program.recorder.clone();
        Self {
            program,
            options: options.clone(),
            mode: Mode::Ic,
            time: 0.0,
            x: program.ic.clone(),
            basis: vec![0.0; program.basis_len()],
            general: StageWise::new(program),
            folded,
            overloads: Vec::new(),
            overload_of: vec![None; program.components.len()],
            amplifiers: (0..program.components.len())
                .filter(|&i| program.components[i].kind.is_amplifier())
                .collect(),
            trace: Trace {
                values: vec![Vec::with_capacity(steps_est); channels.len()],
                times: Vec::with_capacity(steps_est),
                channels,
            },
            stats: Stats::default(),
            stop: None,
        }
    }

    /// Current mode.
    pub fn mode(&self) -> Mode {
        self.mode
    }

    /// IC mode: integrators back to their initial conditions.
    pub fn reset(&mut self) {
        self.mode = Mode::Ic;
        self.time = 0.0;
        self.x.copy_from_slice(&self.program.ic);
    }

    /// OP mode until the meters settle, the longest run ends or the board
    /// diverges; then HOLD.
    pub fn operate(&mut self) {
        self.mode = Mode::Op;
        let p = self.program;
        let h = self.options.step;
        let full_steps = ((self.options.max_time / h) * (1.0 + 1e-12)).floor() as u64;
        let remainder = self.options.max_time - full_steps as f64 * h;
        let record_every = ((self.options.record_interval / h).round() as u64).max(1);
        let window = ((self.options.settle_window / h).round() as u64).max(1);
        let mut last_meters: Option<Vec<f64>> = None;
        let mut meters_now = vec![0.0; p.meters.len()];
        for step in 0..full_steps {
            if let Some(f) = &mut self.folded {
                f.load(&self.x);
                fill_basis_from(p, &self.x, &f.sq_now, &mut self.basis);
            } else {
                fill_basis(p, &self.x, &mut self.basis);
            }
            if !self.watch(step % record_every == 0) {
                return self.hold();
            }
            if step > 0 && step % window == 0 {
                for (m, meter) in meters_now.iter_mut().zip(&p.meters) {
                    *m = self.x[meter.state];
                }
                if let Some(prev) = &last_meters
                    && settled(
                        prev,
                        &meters_now,
                        self.options.settle_tolerance,
                        p.reference,
                    )
                {
                    self.stop = Some(Stop::Settled { at: self.time });
                    return self.hold();
                }
                last_meters = Some(meters_now.clone());
            }
            match &mut self.folded {
                Some(f) => f.step(&mut self.x),
                None => self.general.step(p, &mut self.x, h),
            }
            self.stats.steps += 1;
            self.stats.evaluations += 4;
            self.time = (step + 1) as f64 * h;
        }
        if remainder > 1e-9 * h {
            self.general.step(p, &mut self.x, remainder);
            self.stats.steps += 1;
            self.stats.evaluations += 4;
            self.time = self.options.max_time;
        }
        fill_basis(p, &self.x, &mut self.basis);
        if self.watch(true) {
            self.stop = Some(Stop::TimeLimit { at: self.time });
        }
        self.hold();
    }

    /// HOLD: integrators frozen.
    pub fn hold(&mut self) {
        self.mode = Mode::Hold;
    }

    /// Checks overloads and divergence on the current basis and records a
    /// sample if asked. Returns false if the run diverged.
    fn watch(&mut self, record: bool) -> bool {
        let p = self.program;
        for &i in &self.amplifiers {
            let v = p.components[i].output.eval(&self.basis);
            if !v.is_finite() || v.abs() > self.options.divergence_limit {
                let value = if v.is_finite() { v } else { f64::NAN };
                self.stop = Some(Stop::Diverged {
                    at: self.time,
                    component: i,
                    value,
                });
                self.sanitize();
                return false;
            }
            if v.abs() > p.reference {
                match self.overload_of[i] {
                    None => {
                        self.overload_of[i] = Some(self.overloads.len());
                        self.overloads.push(Overload {
                            component: i,
                            first_at: self.time,
                            peak: v,
                            peak_at: self.time,
                        });
                    }
                    Some(k) => {
                        let o = &mut self.overloads[k];
                        if v.abs() > o.peak.abs() {
                            o.peak = v;
                            o.peak_at = self.time;
                        }
                    }
                }
            }
        }
        if record {
            self.trace.times.push(self.time);
            for (c, &i) in self.trace.channels.iter().enumerate() {
                self.trace.values[c].push(p.components[i].output.eval(&self.basis));
            }
        }
        true
    }

    /// After divergence: keep states finite so no NaN reaches a reading.
    fn sanitize(&mut self) {
        for v in &mut self.x {
            if !v.is_finite() {
                *v = v.signum() * f64::MAX;
            }
        }
    }

    /// Ends the run and hands over the results.
    pub fn finish(self) -> Run {
        let meters = self
            .program
            .meters
            .iter()
            .map(|m| self.x[m.state])
            .collect();
        Run {
            stop: self.stop.unwrap_or(Stop::TimeLimit { at: self.time }),
            mode: self.mode,
            time: self.time,
            meters,
            states: self.x,
            overloads: self.overloads,
            trace: self.trace,
            stats: self.stats,
        }
    }
}

/// Basis from states and already-computed squarer inputs (folded stepper).
fn fill_basis_from(p: &Program, x: &[f64], squarer_inputs: &[f64], basis: &mut [f64]) {
    let n = x.len();
    basis[..n].copy_from_slice(x);
    basis[n] = 1.0;
    for (b, e) in basis[n + 1..].iter_mut().zip(squarer_inputs) {
        *b = e * e / p.reference;
    }
}

fn settled(prev: &[f64], now: &[f64], tol: f64, reference: f64) -> bool {
    prev.iter()
        .zip(now)
        .all(|(a, b)| (b - a).abs() <= tol * b.abs() + 1e-12 * reference)
}
