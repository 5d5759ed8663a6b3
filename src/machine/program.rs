//! The compiled program: the one representation that the engine, the linear
//! analysis, the bookkeeping and the rendering share.
//!
//! Every component output is a sparse [`Row`] over the *basis*: a list of
//! [`Term`]s that is `[State…, Const, Nonlinear…]`. States are the
//! integrator outputs, `Const` is the number 1, and each nonlinear term is an
//! operation ([`Op`]: a squarer, a multiplier, a limiter, …) applied to rows
//! over the entries before it. So one basis vector, filled in order, gives
//! every voltage on the panel. The compiler ([`crate::machine::compiler`]) builds a
//! [`Program`]; nothing here knows the file format.

use std::fmt;
use std::sync::Arc;

use crate::machine::diagnostics::number;
use crate::machine::limits::MAX_STEPS_CEILING;

/// A sparse linear combination over the basis: `Σ coef · basis[index]`.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Row(pub Vec<(usize, f64)>);

impl Row {
    /// Evaluates the row on a basis vector.
    #[inline]
    pub fn eval(&self, basis: &[f64]) -> f64 {
        self.0.iter().map(|&(i, c)| c * basis[i]).sum()
    }

    /// The coefficient of one basis entry (0 if absent).
    pub fn coef(&self, index: usize) -> f64 {
        self.0
            .iter()
            .find(|(i, _)| *i == index)
            .map_or(0.0, |(_, c)| *c)
    }

    /// The row with the zero entries of a dense vector left out.
    pub fn from_dense(dense: &[f64]) -> Self {
        Row(dense
            .iter()
            .enumerate()
            .filter(|(_, c)| **c != 0.0)
            .map(|(i, c)| (i, *c))
            .collect())
    }

    /// Whether the row reads only basis entries below `end`.
    pub fn reads_only_below(&self, end: usize) -> bool {
        self.0.iter().all(|&(b, _)| b < end)
    }
}

/// The time at which a nonlinear term is evaluated.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Clock {
    /// Machine time of this evaluation (an RK4 stage), macsecs.
    pub time: f64,
    /// Machine time at the start of the step it belongs to, macsecs.
    pub step_start: f64,
}

/// If an operation is `scale · in_a · in_b`, that form. The folded stepper
/// and the Lyapunov analysis use it for terms that feed only meters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Product {
    /// Index of the first factor among the op's inputs.
    pub a: usize,
    /// Index of the second factor (the same as `a` for a square).
    pub b: usize,
    /// The constant factor (`1/reference` for the machine's squarer).
    pub scale: f64,
}

/// A nonlinear operation of the machine, defined by its component kind in
/// [`crate::machine::components`]. It is evaluated on its input voltages in order.
pub trait Op: fmt::Debug + Send + Sync {
    /// The operation's name in messages ("square", "limit").
    fn name(&self) -> &'static str;
    /// The output voltage for these input voltages.
    fn eval(&self, inputs: &[f64], clock: Clock) -> f64;
    /// `∂ output / ∂ input_j` at these inputs, into `slopes` (for
    /// linearising about an operating point).
    fn slopes(&self, inputs: &[f64], slopes: &mut [f64]);
    /// The product form, if the op is `scale · in_a · in_b`.
    fn product(&self) -> Option<Product> {
        None
    }
    /// Whether the output depends on the machine time (a source).
    fn depends_on_time(&self) -> bool {
        false
    }
    /// Whether the output is random (a noise source): a board driven by one
    /// runs its full length rather than settling.
    fn is_random(&self) -> bool {
        false
    }
    /// If the output is a held random sequence (a noise generator), its
    /// sample rms and hold interval, for the exact turbulence expectations.
    fn held_noise(&self) -> Option<HeldNoise> {
        None
    }
    /// Whether the op is a source held over each RK4 step: it has no
    /// inputs and its output is a function of [`Clock::step_start`] alone
    /// (a noise generator's held sample), so all four stages of a step see
    /// one constant value. The folded stepper takes such a term as an input
    /// column of its step, set at the start of every step.
    fn held_over_step(&self) -> bool {
        false
    }
    /// For a source held over each step that is a sequence of samples (a
    /// noise generator), the index of the sample in force for the step
    /// starting at `step_start`; `eval` is then [`Op::held_value`] of it,
    /// so a stepper may compute the coming samples ahead, in a batch.
    fn held_index(&self, _step_start: f64) -> Option<u64> {
        None
    }
    /// Sample `index` of a source with [`Op::held_index`].
    fn held_value(&self, _index: u64) -> f64 {
        f64::NAN
    }
    /// Whether the op is piecewise: one smooth formula per *piece* of its
    /// input range, with a jump (a switch's changeover) or a corner (a
    /// limiter's bound, a function generator's breakpoint) where the inputs
    /// pass from one piece to the next. The stage-wise stepper holds each
    /// such op on its piece for a whole step ([`Op::eval_on`]) and locates
    /// inside the step the instant the piece changes ([`Op::piece`]), so
    /// each stretch it integrates is smooth and RK4 keeps its order.
    fn piecewise(&self) -> bool {
        false
    }
    /// The piece these inputs lie in, for a piecewise op; `was` is the piece
    /// it was in (an op with memory, a comparator with hysteresis, stays
    /// there inside its dead band). `eval` is `eval_on` of this piece.
    fn piece(&self, _inputs: &[f64], _was: u32) -> u32 {
        0
    }
    /// The output of piece `piece`'s formula at these inputs, continued
    /// past the piece's edges (the stepper holds a piece for a whole step).
    fn eval_on(&self, inputs: &[f64], _piece: u32, clock: Clock) -> f64 {
        self.eval(inputs, clock)
    }
    /// Whether the op keeps its piece until its inputs, read with it on
    /// that piece, move it (a comparator with hysteresis, whose position is
    /// memory). Its control input may then read any basis entry, its own
    /// output's included: it is read for [`Op::piece`] only once the whole
    /// basis is filled, and [`Op::eval_on`] does not read it.
    fn latched(&self) -> bool {
        false
    }
    /// If the term is an open amplifier's output
    /// ([`crate::machine::components::open_amplifier`]), the voltage its
    /// solution starts from where the basis holds no earlier value: its one
    /// input is the sum the output makes zero, and the program solves for
    /// it ([`OpenLoop`]) instead of evaluating it.
    fn open_start(&self) -> Option<f64> {
        None
    }
    /// If the output jumps between two pieces when this input changes sign
    /// (a switch), that input's index: where both pieces drive it back to
    /// 0 the stepper slides along its zero (Filippov).
    fn switches_on(&self) -> Option<usize> {
        None
    }
    /// The op as one instruction of the stage-wise stepper's tape
    /// ([`crate::machine::engine::tape`]), if it is one of the closed set
    /// the tape evaluates inline; `None` (the default) has the tape call
    /// the op itself. The instruction computes what [`Op::eval`],
    /// [`Op::eval_on`] and [`Op::piece`] do, bit for bit.
    fn instruction(&self) -> Option<Instruction> {
        None
    }
}

/// An op in straight-line form: one of the small closed set of operations
/// the stage-wise stepper's tape evaluates without calling the op. Each
/// component kind emits its own from its file ([`Op::instruction`]); the
/// inputs are the op's, in order.
#[derive(Debug, Clone, PartialEq)]
pub enum Instruction {
    /// `in_a · in_b / divisor` (a multiplier, a squarer with `a = b`).
    Product {
        /// Index of the first factor among the op's inputs.
        a: usize,
        /// Index of the second factor.
        b: usize,
        /// The divisor (the reference).
        divisor: f64,
    },
    /// Input 0 clamped to `[lower, upper]`; pieces 0 below, 1 between
    /// (the bounds included), 2 above, piece 0 the lower bound, 1 the
    /// input, 2 the upper bound.
    Clamp {
        /// Lower bound, volts.
        lower: f64,
        /// Upper bound, volts.
        upper: f64,
    },
    /// Input 0 on piece 0, input 1 on piece 1; unheld, input 0 while input
    /// 2 (the control) is at least 0. The piece moves from 0 when the
    /// control falls below `−half_band` and from 1 when it reaches
    /// `+half_band`.
    Select {
        /// Half the dead band, volts.
        half_band: f64,
    },
    /// A piecewise-linear table of input 0: piece `k` the line from
    /// breakpoint `k` with slope `slopes[min(k, last)]`; the piece is the
    /// last breakpoint at or below the input (the first below the first).
    /// The function generator's own table, evaluated by its
    /// [`Table::value`](crate::machine::components::function_generator::Table::value).
    Table(Arc<crate::machine::components::function_generator::Table>),
    /// `rate · max(0, time − start)` at the evaluation's machine time.
    Ramp {
        /// Volts per macsec.
        rate: f64,
        /// Start, macsecs.
        start: f64,
    },
}

/// A noise generator's held sequence: Gaussian samples of standard
/// deviation `rms` volts, each held for `interval` macsecs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HeldNoise {
    /// Sample standard deviation σ, volts.
    pub rms: f64,
    /// Hold interval Δ, macsecs.
    pub interval: f64,
}

/// One entry of the basis.
#[derive(Debug, Clone)]
pub enum Term {
    /// Integrator state `j`.
    State(usize),
    /// The number 1 (the reference supplies are multiples of it).
    Const,
    /// An operation on rows over earlier basis entries.
    Nonlinear {
        /// The operation.
        op: Arc<dyn Op>,
        /// One row per operation input.
        inputs: Vec<Row>,
        /// The component whose output it is.
        component: usize,
    },
}

/// One link of a meter's chain, upstream from the meter integrator.
#[derive(Debug, Clone, PartialEq)]
pub enum Link {
    /// The meter integrator's input gain.
    IntegratorGain(f64),
    /// A pot between squarer and meter, or between variable and squarer.
    Pot {
        /// Pot name.
        name: String,
        /// Its setting.
        setting: f64,
    },
    /// An inverter in the chain (factor −1).
    Inverter(String),
    /// The squarer: `e² / reference`.
    Squarer {
        /// Squarer name.
        name: String,
        /// Machine reference voltage.
        reference: f64,
    },
}

/// How a component's output scales when the operator rescales amplitudes
/// (the rescaling study): every output's volts become `s ×` its old volts,
/// each output with its own factor `s`, and the physical results must not
/// change. Jacks are numbered in the kind's jack order
/// ([`crate::machine::components::Kind::jacks`]).
#[derive(Debug, Clone, PartialEq)]
pub enum Scaling {
    /// The output and these input jacks carry one factor: a fixed-gain
    /// linear element (summer, inverter, integrator with its IC jack), or
    /// a switch's signal jacks. Jacks not listed matter only by their sign
    /// (a switch's control) and take any factor.
    Shared(Vec<usize>),
    /// The output takes any factor: its setting absorbs the ratio of the
    /// output's factor to that of its one input (a coefficient pot, set
    /// from the sheet).
    Adjustable,
    /// The output's factor is the product of these jacks' factors (a jack
    /// twice for a square): `e²/reference` scales as `s²`, `e₁e₂/reference`
    /// as `s₁s₂`.
    Product(Vec<usize>),
    /// The output and every input at factor 1: something set on the board
    /// that a sheet cannot change (the reference, a limiter's bounds, a
    /// function table, a ramp rate, a noise level, an IC in volts).
    Fixed,
}

/// One component after compilation.
#[derive(Debug, Clone)]
pub struct Component {
    /// Panel name.
    pub name: String,
    /// Operator's name for its kind ("integrator", "squarer").
    pub kind: &'static str,
    /// The state it holds, if it is an integrator.
    pub state: Option<usize>,
    /// The basis entry of its nonlinear term, if it has one.
    pub term: Option<usize>,
    /// Whether its output can overload (pots and switches pass voltages on
    /// and cannot).
    pub amplifier: bool,
    /// Its output voltage as a row over the basis.
    pub output: Row,
    /// For each input jack in order: source component index and gain (pots:
    /// their setting; unit-gain jacks: 1).
    pub inputs: Vec<(usize, f64)>,
    /// The source component of every jack, in the kind's jack order
    /// ([`crate::machine::components::Kind::jacks`], an integrator's IC jack
    /// included).
    pub feeds: Vec<usize>,
    /// How its output scales when amplitudes are rescaled.
    pub scaling: Scaling,
    /// What it contributes to a meter chain that passes through it.
    pub link: Option<Link>,
}

/// A declared scale factor: `voltage(at) = volts_per_unit × variable`.
#[derive(Debug, Clone)]
pub struct Variable {
    /// Physical variable name.
    pub name: String,
    /// Its unit ("" for a pure number).
    pub unit: String,
    /// Component index whose output carries it.
    pub at: usize,
    /// Volts per unit.
    pub volts_per_unit: f64,
}

/// An integral-square meter: its state and the chain of factors between the
/// metered variable and the reading.
#[derive(Debug, Clone)]
pub struct Meter {
    /// Meter label.
    pub name: String,
    /// Component index of the meter integrator.
    pub component: usize,
    /// State index of the meter integrator.
    pub state: usize,
    /// Index into [`Program::variables`] of the metered variable.
    pub variable: usize,
    /// Factors from the integrator input back to the squarer, in order.
    pub after_squarer: Vec<Link>,
    /// The squarer.
    pub squarer: Link,
    /// Component index of the squarer.
    pub squarer_component: usize,
    /// Factors between the variable's amplifier and the squarer input.
    pub before_squarer: Vec<Link>,
}

/// Time scale of the board.
#[derive(Debug, Clone)]
pub struct TimeScale {
    /// Problem-time units per macsec.
    pub problem_per_macsec: f64,
    /// Problem-time unit name.
    pub problem_unit: String,
    /// Real seconds per macsec.
    pub real_seconds_per_macsec: f64,
    /// Whether the board or its sheet declares the time scale; if not, one
    /// macsec is taken as one second of problem time and the real time is
    /// not known.
    pub declared: bool,
}

/// Machine settings that govern a run; every field documents its default.
#[derive(Debug, Clone, PartialEq)]
pub struct RunOptions {
    /// RK4 step, macsecs (board `machine.step`, default 0.01).
    pub step: f64,
    /// Longest run, macsecs (board `machine.max_time`, default 1000).
    pub max_time: f64,
    /// Relative change of every meter over one window below which the run
    /// has settled (default 1e-10).
    pub settle_tolerance: f64,
    /// Settle window, macsecs (default 10).
    pub settle_window: f64,
    /// Recorder sample interval, macsecs (default 0.1).
    pub record_interval: f64,
    /// Any voltage beyond this many volts ends the run as diverged
    /// (default 10⁴ × reference).
    pub divergence_limit: f64,
    /// Most RK4 steps one run may take (board `machine.max_steps`, default
    /// 10 000 000).
    pub max_steps: u64,
}

/// An open amplifier's loop in the basis: its output's term, the last
/// entry its sum reads (every entry between is filled again with each
/// Newton iterate) and the voltage its solution starts from.
#[derive(Debug, Clone, PartialEq)]
pub struct OpenLoop {
    /// Basis index of the amplifier's output term.
    pub term: usize,
    /// The last basis entry the loop's sum reads (`term` if none after it).
    pub end: usize,
    /// Volts the solution starts from where the basis holds no earlier
    /// value ([`Op::open_start`]).
    pub start: f64,
}

/// Where an open amplifier's loop that the run diverged on comes nearest
/// to solved ([`Program::open_saturation`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OpenSaturation {
    /// The output there, volts.
    pub output: f64,
    /// The sum of its inputs there, volts: the residual (0 if solved).
    pub sum: f64,
    /// The sum's slope per volt of output there.
    pub slope: f64,
}

/// Newton iterations an open amplifier's loop may take at one filling.
pub const NEWTON_ITERATIONS: usize = 30;

/// An open amplifier's loop is solved when `|Σ gᵢeᵢ|` is at most this many
/// times the reference.
pub const OPEN_TOLERANCE: f64 = 1e-13;

/// Passes of [`Program::update_pieces`] that may move latched ops.
pub const LATCH_PASSES: usize = 4;

/// Shortest RK4 step the machine accepts, macsecs: below it rounding in
/// `τ + h` loses the step.
pub const MIN_STEP: f64 = 1e-6;

/// Why a set of [`RunOptions`] cannot be run, with the values at fault and
/// what to do.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum OptionsError {
    /// The step is not finite or below [`MIN_STEP`].
    #[error(
        "step {} macsec is not usable: it must be a finite number of at least {MIN_STEP:e} macsec",
        number(*.step)
    )]
    Step {
        /// The step given, macsecs.
        step: f64,
    },
    /// The run is not finite or shorter than one step.
    #[error(
        "max_time {} macsecs must be finite and at least one step ({} macsec)",
        number(*.max_time),
        number(*.step)
    )]
    MaxTime {
        /// The length given, macsecs.
        max_time: f64,
        /// The step, macsecs.
        step: f64,
    },
    /// A window, interval or tolerance that is not a positive, finite number.
    #[error("{option} = {} must be a positive, finite number", number(*.value))]
    NotPositive {
        /// The option (`settle_window`, `record_interval`, `settle_tolerance`).
        option: &'static str,
        /// The value given.
        value: f64,
    },
    /// `max_steps` is above [`MAX_STEPS_CEILING`].
    #[error(
        "max_steps = {max_steps} is above the ceiling of {MAX_STEPS_CEILING} steps a run may take: lower machine.max_steps (and lengthen the step or shorten the run if it needs more)"
    )]
    MaxStepsCeiling {
        /// The value given.
        max_steps: u64,
    },
    /// The run takes more steps than `max_steps` allows.
    #[error(
        "a run of {} macsecs in steps of {} macsec takes {} steps, more than max_steps = {max_steps}: lengthen the step, shorten the run, or raise machine.max_steps",
        number(*.max_time),
        number(*.step),
        number(*.steps)
    )]
    TooManySteps {
        /// The length, macsecs.
        max_time: f64,
        /// The step, macsecs.
        step: f64,
        /// The steps the run would take.
        steps: f64,
        /// The most steps allowed.
        max_steps: u64,
    },
}

impl RunOptions {
    /// The number of steps a run of `max_time` takes, if the options are
    /// usable; otherwise what is wrong and what to do.
    pub fn check(&self) -> Result<u64, OptionsError> {
        let positive = |v: f64| v.is_finite() && v > 0.0;
        if !(positive(self.step) && self.step >= MIN_STEP) {
            return Err(OptionsError::Step { step: self.step });
        }
        if !positive(self.max_time) || self.max_time < self.step {
            return Err(OptionsError::MaxTime {
                max_time: self.max_time,
                step: self.step,
            });
        }
        for (option, value) in [
            ("settle_window", self.settle_window),
            ("record_interval", self.record_interval),
            ("settle_tolerance", self.settle_tolerance),
        ] {
            if !positive(value) {
                return Err(OptionsError::NotPositive { option, value });
            }
        }
        if self.max_steps > MAX_STEPS_CEILING {
            return Err(OptionsError::MaxStepsCeiling {
                max_steps: self.max_steps,
            });
        }
        let steps = (self.max_time / self.step).ceil();
        if steps > self.max_steps as f64 {
            return Err(OptionsError::TooManySteps {
                max_time: self.max_time,
                step: self.step,
                steps,
                max_steps: self.max_steps,
            });
        }
        Ok(steps as u64)
    }
}

/// A compiled board's equations: flat arrays and indices, no names in the
/// hot path. What the operator set up (title, pots, parameters, criteria)
/// is the compiler's other product, [`crate::machine::setup::Setup`].
#[derive(Debug, Clone)]
pub struct Program {
    /// Reference voltage.
    pub reference: f64,
    /// The board's own run settings (a run request starts from them).
    pub defaults: RunOptions,
    /// Time scale.
    pub time: TimeScale,
    /// Every component, in file order.
    pub components: Vec<Component>,
    /// Component index of each state (integrator).
    pub state_owner: Vec<usize>,
    /// Initial condition of each state, volts.
    pub ic: Vec<f64>,
    /// `d state / dτ` as rows over the basis.
    pub derivatives: Vec<Row>,
    /// The basis: `[State(0)…, Const, Nonlinear…]`, each nonlinear term
    /// reading only entries before it (but a latched op's control,
    /// [`Op::latched`], read once the basis is filled).
    pub basis: Vec<Term>,
    /// The open amplifiers' loops, in basis order and not overlapping
    /// (empty on most boards): each solved by Newton at every filling.
    pub open_loops: Vec<OpenLoop>,
    /// Declared scale factors.
    pub variables: Vec<Variable>,
    /// Integral-square meters.
    pub meters: Vec<Meter>,
    /// The board's recorder channels (component indices).
    pub recorder: Vec<usize>,
    /// The machine's imperfections compiled in (the meter's reading
    /// resolution is applied by the bookkeeping).
    pub profile: crate::machine::profile::Profile,
    /// `det(I − M)` of the linear algebraic network solved at compile time
    /// (1 with no linear elements). Every row of the program times it is a
    /// polynomial of degree at most one in each pot's setting, which lets
    /// studies interpolate a board exactly in its pots
    /// (`forensics::exact`).
    pub network_determinant: f64,
}

impl Program {
    /// Number of integrator states.
    pub fn n_states(&self) -> usize {
        self.state_owner.len()
    }

    /// Length of the basis vector.
    pub fn basis_len(&self) -> usize {
        self.basis.len()
    }

    /// Basis index of the constant 1.
    pub fn constant(&self) -> usize {
        self.n_states()
    }

    /// Component index by name.
    pub fn find(&self, name: &str) -> Option<usize> {
        self.components.iter().position(|c| c.name == name)
    }

    /// The variable carried by a component, if one is declared.
    pub fn variable_at(&self, component: usize) -> Option<&Variable> {
        self.variables.iter().find(|v| v.at == component)
    }

    /// The nonlinear terms with their basis indices.
    pub fn nonlinear(&self) -> impl Iterator<Item = (usize, &Arc<dyn Op>, &[Row])> {
        self.basis.iter().enumerate().filter_map(|(b, t)| match t {
            Term::Nonlinear { op, inputs, .. } => Some((b, op, inputs.as_slice())),
            _ => None,
        })
    }

    /// The largest number of inputs of any nonlinear term.
    fn max_op_inputs(&self) -> usize {
        self.nonlinear().map(|(_, _, i)| i.len()).max().unwrap_or(0)
    }

    /// The scratch [`Program::fill_basis`] needs: the inputs of the widest
    /// term, and for a board with open amplifiers room for their Newton
    /// iteration (a derivative per basis entry and the widest term's slopes).
    pub fn scratch_len(&self) -> usize {
        let k = self.max_op_inputs();
        if self.open_loops.is_empty() {
            k
        } else {
            2 * k + self.basis_len()
        }
    }

    /// Fills `basis` from states `x` at `clock`, nonlinear terms in order;
    /// `scratch` holds at least [`Program::scratch_len`] values. `held`
    /// is empty (every op evaluated on its inputs), or holds per basis
    /// entry the piece a piecewise op is held on during a step
    /// ([`Op::eval_on`]; entries of other terms are ignored).
    #[inline]
    pub fn fill_basis(
        &self,
        x: &[f64],
        clock: Clock,
        basis: &mut [f64],
        scratch: &mut [f64],
        held: &[u32],
    ) {
        let n = x.len();
        basis[..n].copy_from_slice(x);
        basis[n] = 1.0;
        if self.open_loops.is_empty() {
            self.fill_range(n + 1..self.basis.len(), clock, basis, scratch, held);
            return;
        }
        let mut from = n + 1;
        for open in &self.open_loops {
            self.fill_range(from..open.term, clock, basis, scratch, held);
            self.solve_open(open, clock, basis, scratch, held);
            from = open.end + 1;
        }
        self.fill_range(from..self.basis.len(), clock, basis, scratch, held);
    }

    /// Evaluates the nonlinear terms of basis entries `range` in order.
    #[inline]
    fn fill_range(
        &self,
        range: std::ops::Range<usize>,
        clock: Clock,
        basis: &mut [f64],
        scratch: &mut [f64],
        held: &[u32],
    ) {
        for b in range {
            if let Term::Nonlinear { op, inputs, .. } = &self.basis[b] {
                let args = &mut scratch[..inputs.len()];
                for (a, row) in args.iter_mut().zip(inputs) {
                    *a = row.eval(basis);
                }
                basis[b] = match held.get(b) {
                    Some(&piece) => op.eval_on(args, piece, clock),
                    None => op.eval(args, clock),
                };
            }
        }
    }

    /// Solves an open amplifier's loop by Newton's method: its output, and
    /// every entry up to the last its sum reads, filled so that the sum is
    /// within [`OPEN_TOLERANCE`] of the reference of 0. It starts from the
    /// output the basis last held (continuity from one RK4 stage to the
    /// next), or the amplifier's `start` where that is 0 or not finite.
    /// Where the loop's slope is 0 or the iteration does not converge the
    /// loop is singular: the output saturates as a real open amplifier's
    /// would, to an infinite voltage against the sum's sign, which the
    /// overload watch stops the run on (naming the amplifier).
    pub(crate) fn solve_open(
        &self,
        open: &OpenLoop,
        clock: Clock,
        basis: &mut [f64],
        scratch: &mut [f64],
        held: &[u32],
    ) {
        let last = basis[open.term];
        let mut y = if last.is_finite() && last != 0.0 {
            last
        } else {
            open.start
        };
        let tolerance = OPEN_TOLERANCE * self.reference;
        let mut sum = 0.0;
        for _ in 0..NEWTON_ITERATIONS {
            basis[open.term] = y;
            let (s, slope) = self.open_sum(open, clock, basis, scratch, held);
            sum = s;
            if s.abs() <= tolerance {
                return;
            }
            if !(slope.is_finite() && slope != 0.0 && s.is_finite()) {
                break;
            }
            y -= s / slope;
        }
        // Singular: the amplifier saturates against the sum's sign.
        basis[open.term] = if sum < 0.0 {
            f64::INFINITY
        } else {
            f64::NEG_INFINITY
        };
        self.fill_range(open.term + 1..open.end + 1, clock, basis, scratch, held);
    }

    /// The sum an open amplifier holds at 0 and its derivative with
    /// respect to the amplifier's output, with the entries after the output
    /// up to the loop's end filled from it (the derivative carried forward
    /// through each term's [`Op::slopes`]).
    fn open_sum(
        &self,
        open: &OpenLoop,
        clock: Clock,
        basis: &mut [f64],
        scratch: &mut [f64],
        held: &[u32],
    ) -> (f64, f64) {
        let k = self.max_op_inputs();
        let (args, rest) = scratch.split_at_mut(k);
        let (d, slopes) = rest.split_at_mut(self.basis.len());
        d[..=open.end].iter_mut().for_each(|v| *v = 0.0);
        d[open.term] = 1.0;
        for b in open.term + 1..=open.end {
            if let Term::Nonlinear { op, inputs, .. } = &self.basis[b] {
                let args = &mut args[..inputs.len()];
                for (a, row) in args.iter_mut().zip(inputs) {
                    *a = row.eval(basis);
                }
                basis[b] = match held.get(b) {
                    Some(&piece) => op.eval_on(args, piece, clock),
                    None => op.eval(args, clock),
                };
                let slopes = &mut slopes[..inputs.len()];
                op.slopes(args, slopes);
                d[b] = inputs
                    .iter()
                    .zip(slopes.iter())
                    .map(|(r, s)| s * r.eval(d))
                    .sum();
            }
        }
        let Term::Nonlinear { inputs, .. } = &self.basis[open.term] else {
            return (f64::NAN, 0.0);
        };
        (inputs[0].eval(basis), inputs[0].eval(d))
    }

    /// Fills `basis` as [`Program::fill_basis`] does and moves every
    /// piecewise op to the piece its inputs now lie in, from the piece in
    /// `pieces` (one entry per basis entry), in basis order: each op's
    /// inputs are read with the ops before it on their new pieces. A
    /// latched op ([`Op::latched`]) is moved once the whole basis is filled,
    /// and the basis filled again after it moves (at most
    /// [`LATCH_PASSES`] times: a relay whose changeover carries its own
    /// control past its other threshold stays where the last pass left it).
    pub fn update_pieces(
        &self,
        x: &[f64],
        clock: Clock,
        basis: &mut [f64],
        scratch: &mut [f64],
        pieces: &mut [u32],
    ) {
        for pass in 0..=LATCH_PASSES {
            self.fill_moving(x, clock, basis, scratch, pieces);
            if pass == LATCH_PASSES || !self.move_latches(basis, scratch, pieces) {
                break;
            }
        }
    }

    /// One pass of [`Program::update_pieces`]: the basis in order, each
    /// piecewise op but a latched one moved to its inputs' piece.
    fn fill_moving(
        &self,
        x: &[f64],
        clock: Clock,
        basis: &mut [f64],
        scratch: &mut [f64],
        pieces: &mut [u32],
    ) {
        let n = x.len();
        basis[..n].copy_from_slice(x);
        basis[n] = 1.0;
        let mut b = n + 1;
        while b < self.basis.len() {
            if let Some(open) = self.open_loops.iter().find(|o| o.term == b) {
                // Solved on the pieces held, then again while the solution
                // moves a piece inside the loop. Pieces held where the loop
                // has no solution (a limiter held at a bound it is not at:
                // every piece starts at 0) are left for the pieces of the
                // loop solved with every piece free.
                for _ in 0..=LATCH_PASSES {
                    self.solve_open(open, clock, basis, scratch, pieces);
                    if !basis[open.term].is_finite() {
                        self.solve_open(open, clock, basis, scratch, &[]);
                    }
                    if !self.move_pieces(open.term + 1..open.end + 1, basis, scratch, pieces) {
                        break;
                    }
                }
                b = open.end + 1;
                continue;
            }
            if let Term::Nonlinear { op, inputs, .. } = &self.basis[b] {
                let args = &mut scratch[..inputs.len()];
                for (a, row) in args.iter_mut().zip(inputs) {
                    *a = row.eval(basis);
                }
                if op.piecewise() && !op.latched() {
                    pieces[b] = op.piece(args, pieces[b]);
                }
                basis[b] = op.eval_on(args, pieces[b], clock);
            }
            b += 1;
        }
    }

    /// Moves each piecewise op (but a latched one) of basis entries `range`
    /// to the piece its inputs lie in on the filled basis; whether any moved.
    fn move_pieces(
        &self,
        range: std::ops::Range<usize>,
        basis: &[f64],
        scratch: &mut [f64],
        pieces: &mut [u32],
    ) -> bool {
        let mut moved = false;
        for b in range {
            if let Term::Nonlinear { op, inputs, .. } = &self.basis[b]
                && op.piecewise()
                && !op.latched()
            {
                let args = &mut scratch[..inputs.len()];
                for (a, row) in args.iter_mut().zip(inputs) {
                    *a = row.eval(basis);
                }
                let piece = op.piece(args, pieces[b]);
                moved |= piece != pieces[b];
                pieces[b] = piece;
            }
        }
        moved
    }

    /// Moves each latched op to the piece its inputs give on the filled
    /// basis; whether any moved.
    fn move_latches(&self, basis: &[f64], scratch: &mut [f64], pieces: &mut [u32]) -> bool {
        let mut moved = false;
        for (b, op, inputs) in self.nonlinear() {
            if op.latched() {
                let args = &mut scratch[..inputs.len()];
                for (a, row) in args.iter_mut().zip(inputs) {
                    *a = row.eval(basis);
                }
                let piece = op.piece(args, pieces[b]);
                moved |= piece != pieces[b];
                pieces[b] = piece;
            }
        }
        moved
    }

    /// Whether every piecewise op at `controls` (basis indices) is on the
    /// piece its inputs give on `basis`, filled with every op on its piece
    /// in `pieces`: then [`Program::update_pieces`] from `pieces` moves none
    /// (each op's inputs read only the entries before it, on the same
    /// pieces) and fills this same basis. A board with an open amplifier is
    /// never said to hold: its loop's solution may move a piece inside it.
    pub fn pieces_hold(
        &self,
        controls: &[usize],
        basis: &[f64],
        scratch: &mut [f64],
        pieces: &[u32],
    ) -> bool {
        self.open_loops.is_empty()
            && controls.iter().all(|&b| match &self.basis[b] {
                Term::Nonlinear { op, inputs, .. } => {
                    let args = &mut scratch[..inputs.len()];
                    for (a, row) in args.iter_mut().zip(inputs) {
                        *a = row.eval(basis);
                    }
                    op.piece(args, pieces[b]) == pieces[b]
                }
                _ => true,
            })
    }

    /// The piece of every piecewise op at states `x`, each latched one
    /// moved from its rest piece 0 (a relay rests in its `in1` position),
    /// with `basis` filled there.
    pub fn pieces_at(&self, x: &[f64], clock: Clock, basis: &mut [f64]) -> Vec<u32> {
        let mut pieces = vec![0; self.basis_len()];
        let mut scratch = vec![0.0; self.scratch_len()];
        self.update_pieces(x, clock, basis, &mut scratch, &mut pieces);
        pieces
    }

    /// Every component's output voltage at states `x` and time 0 (e.g. the
    /// initial conditions: the values at τ = 0+).
    pub fn outputs_at(&self, x: &[f64]) -> Vec<f64> {
        let mut basis = vec![0.0; self.basis_len()];
        self.pieces_at(x, Clock::default(), &mut basis);
        self.components
            .iter()
            .map(|c| c.output.eval(&basis))
            .collect()
    }

    /// `∂ basis / ∂ x` at states `x` and time 0: one row per basis entry,
    /// one column per state (the chain rule through the nonlinear terms in
    /// order). Linear boards give the same matrix everywhere.
    pub fn basis_jacobian(&self, x: &[f64]) -> Vec<Vec<f64>> {
        let n = x.len();
        let mut basis = vec![0.0; self.basis_len()];
        let mut scratch = vec![0.0; self.scratch_len()];
        self.fill_basis(x, Clock::default(), &mut basis, &mut scratch, &[]);
        let mut jac = vec![vec![0.0; n]; self.basis_len()];
        for (j, row) in jac.iter_mut().enumerate().take(n) {
            row[j] = 1.0;
        }
        for b in n + 1..self.basis.len() {
            if let Some(open) = self.open_loops.iter().find(|o| o.term == b) {
                jac[b] = self.open_jacobian(open, &mut basis, &mut scratch, &mut jac);
            } else if let Some(d) = self.term_jacobian(b, &basis, &jac) {
                jac[b] = d;
            }
        }
        jac
    }

    /// `∂ term / ∂ x` of the nonlinear term at basis entry `b` by the chain
    /// rule over the rows of its inputs (`None` for other entries).
    fn term_jacobian(&self, b: usize, basis: &[f64], jac: &[Vec<f64>]) -> Option<Vec<f64>> {
        let Term::Nonlinear { op, inputs, .. } = &self.basis[b] else {
            return None;
        };
        let args: Vec<f64> = inputs.iter().map(|r| r.eval(basis)).collect();
        let mut slopes = vec![0.0; inputs.len()];
        op.slopes(&args, &mut slopes);
        let mut d = vec![0.0; self.n_states()];
        for (row, s) in inputs.iter().zip(&slopes) {
            for &(e, c) in &row.0 {
                for (dj, je) in d.iter_mut().zip(&jac[e]) {
                    *dj += s * c * je;
                }
            }
        }
        Some(d)
    }

    /// `∂ y / ∂ x` of an open amplifier's output `y` by the implicit
    /// function theorem: with the output held, the loop's entries give the
    /// sum's derivative `P` in the states; the sum's slope in `y` is `q`
    /// ([`Program::open_sum`]); so `∂y/∂x = −P/q`. The basis is filled at
    /// the solution; `jac` holds the rows of the entries before the output.
    fn open_jacobian(
        &self,
        open: &OpenLoop,
        basis: &mut [f64],
        scratch: &mut [f64],
        jac: &mut [Vec<f64>],
    ) -> Vec<f64> {
        let n = self.n_states();
        jac[open.term] = vec![0.0; n];
        for e in open.term + 1..=open.end {
            if let Some(d) = self.term_jacobian(e, basis, jac) {
                jac[e] = d;
            }
        }
        let (_, q) = self.open_sum(open, Clock::default(), basis, scratch, &[]);
        let Term::Nonlinear { inputs, .. } = &self.basis[open.term] else {
            return vec![0.0; n];
        };
        let mut p = vec![0.0; n];
        for &(e, c) in &inputs[0].0 {
            for (pj, je) in p.iter_mut().zip(&jac[e]) {
                *pj += c * je;
            }
        }
        p.iter().map(|pj| -pj / q).collect()
    }

    /// The nonlinear terms that the dynamics read (directly or through
    /// other terms), with their components: empty for a linear board whose
    /// nonlinear elements feed only meters.
    pub fn nonlinear_in_dynamics(&self) -> Vec<usize> {
        let n = self.n_states();
        let mut needed = vec![false; self.basis_len()];
        let passive = self.passive_states();
        for (j, row) in self.derivatives.iter().enumerate() {
            if passive.contains(&j) {
                continue;
            }
            for &(b, _) in &row.0 {
                needed[b] = true;
            }
        }
        for b in (n + 1..self.basis_len()).rev() {
            if needed[b]
                && let Term::Nonlinear { inputs, .. } = &self.basis[b]
            {
                for r in inputs {
                    for &(e, _) in &r.0 {
                        needed[e] = true;
                    }
                }
            }
        }
        (n + 1..self.basis_len()).filter(|&b| needed[b]).collect()
    }

    /// States that nothing reads: no derivative and no nonlinear term uses
    /// them (meters and other end-of-chain integrators).
    pub fn passive_states(&self) -> Vec<usize> {
        (0..self.n_states())
            .filter(|&j| {
                !self.derivatives.iter().any(|r| r.coef(j) != 0.0)
                    && !self
                        .nonlinear()
                        .any(|(_, _, ins)| ins.iter().any(|r| r.coef(j) != 0.0))
            })
            .collect()
    }

    /// The noise generators, in file order: component index, basis index
    /// of its term, and its held sequence.
    pub fn noise_generators(&self) -> Vec<(usize, usize, HeldNoise)> {
        self.components
            .iter()
            .enumerate()
            .filter_map(|(i, c)| {
                let b = c.term?;
                match &self.basis[b] {
                    Term::Nonlinear { op, .. } => Some((i, b, op.held_noise()?)),
                    _ => None,
                }
            })
            .collect()
    }

    /// Where an open amplifier's loop comes nearest to solved at states `x`
    /// and machine time `time` (where the run diverged on it): Newton's
    /// iteration from `output` (the value it reached) and from its `start`,
    /// keeping the iterate with the least sum of its inputs. `None` if
    /// `component` is not an open amplifier.
    pub fn open_saturation(
        &self,
        component: usize,
        x: &[f64],
        time: f64,
        output: f64,
    ) -> Option<OpenSaturation> {
        let open = self
            .open_loops
            .iter()
            .find(|o| self.owner_of(o.term) == Some(component))?;
        let clock = Clock {
            time,
            step_start: time,
        };
        let mut basis = vec![0.0; self.basis_len()];
        let mut scratch = vec![0.0; self.scratch_len()];
        self.pieces_at(x, clock, &mut basis);
        let mut best: Option<OpenSaturation> = None;
        for first in [output, open.start] {
            let mut y = first;
            for _ in 0..NEWTON_ITERATIONS {
                basis[open.term] = y;
                let (sum, slope) = self.open_sum(open, clock, &mut basis, &mut scratch, &[]);
                if sum.is_finite() && best.is_none_or(|b| sum.abs() < b.sum.abs()) {
                    best = Some(OpenSaturation {
                        output: y,
                        sum,
                        slope,
                    });
                }
                y -= sum / slope;
                if !y.is_finite() {
                    break;
                }
            }
        }
        best
    }

    /// The component whose output a basis entry is.
    pub fn owner_of(&self, basis_index: usize) -> Option<usize> {
        match self.basis.get(basis_index)? {
            Term::State(j) => Some(self.state_owner[*j]),
            Term::Const => None,
            Term::Nonlinear { component, .. } => Some(*component),
        }
    }
}
