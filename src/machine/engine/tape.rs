//! The stage-wise stepper's straight-line form: the program's basis and
//! derivative rows compiled once into a flat tape of instructions over a
//! register file, so a derivative evaluation is one pass down the tape
//! with no per-term lookup, no row iterator and no call through `dyn Op`.
//!
//! **Registers.** `[basis | temporaries | derivatives | checks]`: the
//! first [`Program::basis_len`] registers are the basis vector itself (the
//! states, the constant 1, the nonlinear terms in order), so the
//! program's own fillings ([`Program::update_pieces`], the open
//! amplifier's Newton solve) work on it in place; an op input that is not
//! a single basis entry at coefficient 1 gets a temporary; each state's
//! derivative has a register, and so has each amplifier output the
//! overload check must compute.
//!
//! **Instructions** (a small closed set): rows of one, two or more terms
//! (one to four terms inline, more from flat arrays: `Σ coef · register`, in the row's order, so each sum is the row's
//! [`Row::eval`] bit for bit: a sum of floats starts from −0, which adding
//! the first product leaves that product), and one instruction per op in
//! straight-line form ([`Instruction`], emitted by each component kind
//! from its own file): a product, a clamp, a select, a table, a ramp. A
//! piecewise op is evaluated on the piece it is held on, as
//! [`Op::eval_on`] is. Three instructions keep the program's own code: a
//! source held over each step (a noise generator) is evaluated once per
//! step start and kept; an op with no straight-line form is called; an
//! open amplifier's loop is solved by the program's Newton iteration
//! ([`Program::solve_open`]) on the basis registers. So the tape fills
//! the basis and the derivatives with the numbers
//! [`Program::fill_basis`] and the rows give, bit for bit.
//!
//! **Native code.** [`Tape::compile_native`] hands the tape to
//! [`super::native`], after which its passes, a step's start
//! ([`Tape::native_begin`]) and the rest of an RK4 step
//! ([`Tape::native_step`]) run as machine code with the interpreter's
//! numbers; the instructions it has no code for call back into the
//! interpreter one by one.

use std::sync::Arc;

use super::native::{Compiled, Layout, Listing, NativeOp};
use crate::machine::components::function_generator::Table;
use crate::machine::program::{Clock, Instruction, Op, Program, Row, Term};

/// A register index.
type Reg = u32;

/// One instruction of the tape.
#[derive(Debug, Clone, Copy)]
enum Code {
    /// The short rows `start..end` of [`Tape::short`], one after another
    /// (no row reads a register a row writes).
    Rows { start: u32, end: u32 },
    /// `r[dst] = Σ coef[k] · r[index[k]]` over `start..end` of the flat
    /// row arrays.
    Row { dst: Reg, start: u32, end: u32 },
    /// `r[dst] = r[a] · r[b] / divisor`.
    Product {
        dst: Reg,
        a: Reg,
        b: Reg,
        divisor: f64,
    },
    /// [`Instruction::Clamp`] of `r[u]`.
    Clamp {
        dst: Reg,
        u: Reg,
        lower: f64,
        upper: f64,
    },
    /// [`Instruction::Select`] of `r[a]`, `r[b]` by `r[ctl]`.
    Select { dst: Reg, a: Reg, b: Reg, ctl: Reg },
    /// [`Instruction::Table`] `table` of `r[u]`.
    Table { dst: Reg, u: Reg, table: u32 },
    /// [`Instruction::Ramp`].
    Ramp { dst: Reg, rate: f64, start: f64 },
    /// Op `op`, held over each step, kept in `slot` of the step-start cache.
    Held { dst: Reg, op: u32, slot: u32 },
    /// Op `op` called on its inputs `r[args..args + len]`.
    Call {
        dst: Reg,
        op: u32,
        args: Reg,
        len: u32,
    },
    /// The program's open loop `open`, solved on the basis registers.
    Open { open: u32 },
}

/// A row of at most four terms, `r[dst] = Σ c[k] · r[a[k]]` left to
/// right, padded with terms that read the register holding −0 at
/// coefficient 1: a product of −0, which adding leaves every sum as it
/// was (−0 + −0 is −0), so the padded row is the row bit for bit.
#[derive(Debug, Clone, Copy)]
struct Short {
    dst: Reg,
    a: [Reg; 4],
    c: [f64; 4],
}

/// Terms a [`Short`] row holds.
const SHORT: usize = 4;

/// The step start a held source was last evaluated at (as bits; none yet:
/// a NaN no clock holds) and its value there.
#[derive(Debug, Clone, Copy)]
struct Kept {
    at: u64,
    value: f64,
}

const NOT_KEPT: Kept = Kept {
    at: u64::MAX,
    value: f64::NAN,
};

/// The compiled tape with its register file.
#[derive(Debug)]
pub struct Tape {
    /// The basis and the derivatives.
    code: Vec<Code>,
    /// The amplifier outputs the overload check computes.
    check_code: Vec<Code>,
    /// Registers the overload check compares with the reference.
    checked: Vec<Reg>,
    /// The short rows of the [`Code::Rows`] blocks.
    short: Vec<Short>,
    /// Flat rows of the long [`Code::Row`]s.
    index: Vec<Reg>,
    coef: Vec<f64>,
    tables: Vec<Arc<Table>>,
    ops: Vec<Arc<dyn Op>>,
    kept: Vec<Kept>,
    regs: Vec<f64>,
    n: usize,
    basis_len: usize,
    /// The register holding −0 (the short rows' padding).
    zero: Reg,
    /// First derivative register.
    derivatives: usize,
    /// The tape compiled to native code, once [`Tape::compile_native`]
    /// has found or made some.
    native: Option<Compiled>,
}

/// The tape under construction.
struct Builder<'p> {
    p: &'p Program,
    t: Tape,
    /// Registers so far.
    len: usize,
}

impl Builder<'_> {
    fn register(&mut self) -> Reg {
        self.len += 1;
        (self.len - 1) as Reg
    }

    /// Appends to `code` the instruction that writes row `row` into
    /// `dst`: a short row joins the block of short rows just before it.
    fn row(&mut self, dst: Reg, row: &Row, check: bool) {
        let code = if check {
            &mut self.t.check_code
        } else {
            &mut self.t.code
        };
        if row.0.len() > SHORT {
            let start = self.t.index.len() as u32;
            for &(b, c) in &row.0 {
                self.t.index.push(b as Reg);
                self.t.coef.push(c);
            }
            let end = self.t.index.len() as u32;
            code.push(Code::Row { dst, start, end });
            return;
        }
        let mut short = Short {
            dst,
            a: [self.t.zero; SHORT],
            c: [1.0; SHORT],
        };
        for (k, &(b, c)) in row.0.iter().enumerate() {
            short.a[k] = b as Reg;
            short.c[k] = c;
        }
        self.t.short.push(short);
        let end = self.t.short.len() as u32;
        match code.last_mut() {
            Some(Code::Rows { end: last, .. }) if *last == end - 1 => *last = end,
            _ => code.push(Code::Rows {
                start: end - 1,
                end,
            }),
        }
    }

    /// The register holding op input `row`: its basis entry if it is one
    /// at coefficient 1 (whose product with 1 is itself), else a
    /// temporary the row is written into first.
    fn operand(&mut self, row: &Row) -> Reg {
        if let [(b, c)] = row.0[..]
            && c == 1.0
        {
            return b as Reg;
        }
        let t = self.register();
        self.row(t, row, false);
        t
    }

    /// The code of the nonlinear term at basis entry `b`.
    fn term(&mut self, b: usize, op: &Arc<dyn Op>, inputs: &[Row]) {
        let dst = b as Reg;
        if op.held_over_step() && inputs.is_empty() {
            let slot = self.t.kept.len() as u32;
            self.t.kept.push(NOT_KEPT);
            let op = self.op(op);
            self.t.code.push(Code::Held { dst, op, slot });
            return;
        }
        let Some(instruction) = op.instruction() else {
            self.call(dst, op, inputs);
            return;
        };
        let at: Vec<Reg> = inputs.iter().map(|row| self.operand(row)).collect();
        let code = match instruction {
            Instruction::Product { a, b, divisor } => Code::Product {
                dst,
                a: at[a],
                b: at[b],
                divisor,
            },
            Instruction::Clamp { lower, upper } => Code::Clamp {
                dst,
                u: at[0],
                lower,
                upper,
            },
            Instruction::Select { .. } => Code::Select {
                dst,
                a: at[0],
                b: at[1],
                ctl: at[2],
            },
            Instruction::Table(table) => {
                self.t.tables.push(table);
                Code::Table {
                    dst,
                    u: at[0],
                    table: self.t.tables.len() as u32 - 1,
                }
            }
            Instruction::Ramp { rate, start } => Code::Ramp { dst, rate, start },
        };
        self.t.code.push(code);
    }

    /// A call of op `op` at basis entry `dst`, its inputs in consecutive
    /// temporaries.
    fn call(&mut self, dst: Reg, op: &Arc<dyn Op>, inputs: &[Row]) {
        let args = self.len as Reg;
        let temps: Vec<Reg> = inputs.iter().map(|_| self.register()).collect();
        for (&t, row) in temps.iter().zip(inputs) {
            self.row(t, row, false);
        }
        let op = self.op(op);
        self.t.code.push(Code::Call {
            dst,
            op,
            args,
            len: inputs.len() as u32,
        });
    }

    fn op(&mut self, op: &Arc<dyn Op>) -> u32 {
        self.t.ops.push(Arc::clone(op));
        self.t.ops.len() as u32 - 1
    }

    /// The basis in order, each open loop as one solve of its entries.
    fn basis(&mut self) {
        let p = self.p;
        let mut b = p.n_states() + 1;
        while b < p.basis_len() {
            if let Some(k) = p.open_loops.iter().position(|o| o.term == b) {
                self.t.code.push(Code::Open { open: k as u32 });
                b = p.open_loops[k].end + 1;
                continue;
            }
            if let Term::Nonlinear { op, inputs, .. } = &p.basis[b] {
                self.term(b, op, inputs);
            }
            b += 1;
        }
    }

    /// The overload check: every state, and every other amplifier's
    /// output (a basis entry read directly where the output is one, at
    /// coefficient ±1, whose magnitude is the entry's).
    fn check(&mut self) {
        let p = self.p;
        let mut checked: Vec<Reg> = (0..p.n_states() as Reg).collect();
        for c in &p.components {
            if c.state.is_some() || !c.amplifier {
                continue;
            }
            let reg = match c.output.0[..] {
                [(b, k)] if k.abs() == 1.0 => b as Reg,
                _ => {
                    let r = self.register();
                    self.row(r, &c.output, true);
                    r
                }
            };
            if !checked.contains(&reg) {
                checked.push(reg);
            }
        }
        self.t.checked = checked;
    }
}

impl Tape {
    /// The tape of program `p`.
    pub fn new(p: &Program) -> Self {
        let (n, basis_len) = (p.n_states(), p.basis_len());
        let mut builder = Builder {
            p,
            t: Tape {
                code: Vec::new(),
                check_code: Vec::new(),
                checked: Vec::new(),
                short: Vec::new(),
                index: Vec::new(),
                coef: Vec::new(),
                tables: Vec::new(),
                ops: Vec::new(),
                kept: Vec::new(),
                regs: Vec::new(),
                n,
                basis_len,
                zero: basis_len as Reg,
                derivatives: 0,
                native: None,
            },
            len: basis_len + 1,
        };
        builder.basis();
        let derivatives = builder.len;
        builder.len += n;
        for (j, row) in p.derivatives.iter().enumerate() {
            builder.row((derivatives + j) as Reg, row, false);
        }
        builder.check();
        let mut t = builder.t;
        t.derivatives = derivatives;
        t.regs = vec![0.0; builder.len];
        t.clear();
        t
    }

    /// The basis registers.
    pub fn basis(&self) -> &[f64] {
        &self.regs[..self.basis_len]
    }

    /// The basis registers, to be filled by the program.
    pub fn basis_mut(&mut self) -> &mut [f64] {
        &mut self.regs[..self.basis_len]
    }

    /// The basis emptied (every entry 0 but the constant 1), as for a new
    /// run: an open amplifier's solution starts from its `start` again.
    pub fn clear(&mut self) {
        self.regs.iter_mut().for_each(|v| *v = 0.0);
        self.regs[self.n] = 1.0;
        self.regs[self.zero as usize] = -0.0;
    }

    /// The state registers (the stage's states, to be written before
    /// [`Tape::run`]) and the derivatives the last run wrote.
    #[inline]
    pub fn states_and_derivatives(&mut self) -> (&mut [f64], &[f64]) {
        let (lower, upper) = self.regs.split_at_mut(self.derivatives);
        (&mut lower[..self.n], &upper[..self.n])
    }

    /// Fills the basis from the state registers at `clock`, each piecewise
    /// op on its piece in `held` (per basis entry; empty: every op on its
    /// inputs), and the derivatives; `scratch` holds at least
    /// [`Program::scratch_len`] values. Runs the native code where
    /// [`Tape::compile_native`] made some for held pieces like these, the
    /// interpreter otherwise: the same numbers.
    #[inline(always)]
    pub fn run(&mut self, p: &Program, clock: Clock, held: &[u32], scratch: &mut [f64]) {
        let Split {
            regs,
            native,
            mut calls,
        } = self.split();
        let instructions = calls.code.len() as u32;
        let mut one = |r: &mut [f64], i| calls.one(i, p, r, (clock, held, &mut *scratch));
        match native {
            Some(native) if native.serves(held) => native.run(regs, held, &mut |r, i, _| one(r, i)),
            _ => (0..instructions).for_each(|i| one(regs, i)),
        }
    }

    /// The tape taken apart for a pass.
    fn split(&mut self) -> Split<'_> {
        Split {
            regs: &mut self.regs,
            native: self.native.as_ref(),
            calls: Instructions {
                tape: Interpreter {
                    short: &self.short,
                    index: &self.index,
                    coef: &self.coef,
                    tables: &self.tables,
                    ops: &self.ops,
                },
                code: &self.code,
                kept: &mut self.kept,
                basis_len: self.basis_len,
            },
        }
    }

    /// RK4's stages 2 to 4 and its end from states `src` at the clock
    /// `time` of the machine step that began at `step_start`, with the
    /// first stage's derivatives `k1`, a step of `h`, into `dst`, in
    /// native code (the numbers of [`Tape::run`]'s passes and the
    /// stepper's sums); false, and nothing done, where there is none for
    /// these held pieces. Like [`Tape::native_begin`], it leaves the basis
    /// registers as no stage in particular filled them: they are
    /// [`Tape::run`]'s.
    #[inline]
    pub fn native_step(
        &mut self,
        p: &Program,
        held: &[u32],
        scratch: &mut [f64],
        (src, k1, dst): (&[f64], &[f64], &mut [f64]),
        (time, h, step_start): (f64, f64, f64),
    ) -> bool {
        let Split {
            regs,
            native,
            mut calls,
        } = self.split();
        let Some(native) = native.filter(|n| n.serves(held)) else {
            return false;
        };
        // The stages' clocks, as the stepper's own sums give them.
        let at = |stage: u32| Clock {
            time: if stage == 4 { time + h } else { time + 0.5 * h },
            step_start,
        };
        let mut one =
            |r: &mut [f64], i, stage| calls.one(i, p, r, (at(stage), held, &mut *scratch));
        native.step(regs, held, &mut one, (src, k1, dst), h);
        true
    }

    /// Compiles the tape to native code ([`super::native`]), for passes
    /// with held pieces if `held`, without if not, unless code for tapes of
    /// its shape was compiled before in this process (then that is used);
    /// with `compile` false, only that. Later passes of that kind run it.
    /// Whether there is native code now (Cranelift may have no back end
    /// for this machine).
    pub fn compile_native(&mut self, held: bool, compile: bool) -> bool {
        // The check is rows only: a call back indexes the pass's code.
        debug_assert!(
            (self.check_code.iter()).all(|c| matches!(c, Code::Rows { .. } | Code::Row { .. }))
        );
        if self.native.is_none() {
            let mut terms = Vec::new();
            let code = self.native_code(&self.code, &mut terms);
            let check = self.native_code(&self.check_code, &mut terms);
            let listing = Listing {
                code: &code,
                check: &check,
                checked: &self.checked,
                terms: &terms,
                layout: Layout {
                    registers: self.regs.len(),
                    states: self.n,
                    derivatives: self.derivatives,
                },
            };
            self.native = Compiled::new(listing, held, compile);
        }
        self.native.is_some()
    }

    /// `codes` as the native compiler sees them, their rows' terms pushed
    /// onto `terms`.
    fn native_code(&self, codes: &[Code], terms: &mut Vec<(Reg, f64)>) -> Vec<NativeOp> {
        let mut code = Vec::with_capacity(codes.len());
        let mut row =
            |code: &mut Vec<NativeOp>, dst: Reg, new: &mut dyn Iterator<Item = (Reg, f64)>| {
                let before = terms.len();
                terms.extend(new);
                let terms = terms.len() - before;
                code.push(NativeOp::Row { dst, terms });
            };
        for (at, &c) in codes.iter().enumerate() {
            let one = match c {
                Code::Rows { start, end } => {
                    for short in &self.short[start as usize..end as usize] {
                        // The padding (−0 at 1) leaves every sum as it was.
                        let real = short
                            .a
                            .iter()
                            .zip(short.c)
                            .filter(|(a, _)| **a != self.zero);
                        row(&mut code, short.dst, &mut real.map(|(&a, c)| (a, c)));
                    }
                    continue;
                }
                Code::Row { dst, start, end } => {
                    let (start, end) = (start as usize, end as usize);
                    let index = self.index[start..end].iter().copied();
                    row(
                        &mut code,
                        dst,
                        &mut index.zip(self.coef[start..end].iter().copied()),
                    );
                    continue;
                }
                Code::Product { dst, a, b, divisor } => NativeOp::Product { dst, a, b, divisor },
                Code::Clamp {
                    dst,
                    u,
                    lower,
                    upper,
                } => NativeOp::Clamp {
                    dst,
                    u,
                    lower,
                    upper,
                },
                Code::Select { dst, a, b, ctl } => NativeOp::Select { dst, a, b, ctl },
                _ => NativeOp::Interpret { index: at as u32 },
            };
            code.push(one);
        }
        code
    }

    /// Up to `quiet` steps of `h` from states `x` in native code, each after
    /// the overload check of its start against `reference` ([`Tape::within`])
    /// and stopping at the first it fails; `x` becomes the states reached.
    /// The steps taken, as many [`Tape::native_begin`]s and
    /// [`Tape::native_step`]s would take them, bit for bit; `None`, and
    /// nothing done, where the tape has no such code (an instruction that
    /// calls back, whose pass may depend on the clock, or held pieces).
    #[inline]
    pub fn native_quiet(
        &mut self,
        x: &mut [f64],
        (h, reference): (f64, f64),
        quiet: u64,
    ) -> Option<u64> {
        let native = self.native.as_ref()?;
        native.quiet(&mut self.regs, x, (h, reference), quiet)
    }

    /// The start of a step at states `x` and `clock` in native code: the
    /// first stage's pass with its derivatives into `k1`, and
    /// [`Tape::within`] `reference` on the basis it fills (kept in machine
    /// registers, not in the basis registers, unless an instruction calls
    /// back); `None`, and nothing done, where there is no native code for
    /// these held pieces.
    #[inline]
    pub fn native_begin(
        &mut self,
        p: &Program,
        (clock, held, scratch): (Clock, &[u32], &mut [f64]),
        (x, k1): (&[f64], &mut [f64]),
        reference: f64,
    ) -> Option<bool> {
        let Split {
            regs,
            native,
            mut calls,
        } = self.split();
        let native = native.filter(|n| n.serves(held))?;
        let mut one = |r: &mut [f64], i, _| calls.one(i, p, r, (clock, held, &mut *scratch));
        Some(native.begin(regs, held, &mut one, (x, k1), reference))
    }

    /// Whether every state and amplifier output of the basis last filled
    /// is within `±reference` (false for a NaN): what the overload watch
    /// finds nothing in.
    #[inline]
    pub fn within(&mut self, reference: f64) -> bool {
        let tape = Interpreter {
            short: &self.short,
            index: &self.index,
            coef: &self.coef,
            tables: &self.tables,
            ops: &self.ops,
        };
        let regs = &mut self.regs;
        for &c in &self.check_code {
            tape.row(c, regs);
        }
        self.checked
            .iter()
            .all(|&r| regs[r as usize].abs() <= reference)
    }
}

/// The tape taken apart for a pass: the register file, the native code
/// and the instructions one by one.
struct Split<'t> {
    regs: &'t mut [f64],
    native: Option<&'t Compiled>,
    calls: Instructions<'t>,
}

/// The tape's instructions one at a time, by the interpreter: a pass's
/// every instruction, or one the native code calls back for.
struct Instructions<'t> {
    tape: Interpreter<'t>,
    code: &'t [Code],
    kept: &'t mut [Kept],
    basis_len: usize,
}

impl Instructions<'_> {
    /// Instruction `i` on the registers `r` at `clock`, with pieces `held`.
    #[inline(always)]
    fn one(&mut self, i: u32, p: &Program, r: &mut [f64], (clock, held, scratch): At<'_>) {
        let c = self.code[i as usize];
        self.tape
            .step(c, p, r, self.kept, (clock, held, scratch, self.basis_len));
    }
}

/// A pass's clock, held pieces and scratch.
type At<'a> = (Clock, &'a [u32], &'a mut [f64]);

/// The tape's read-only parts, for the interpreter loop.
struct Interpreter<'t> {
    short: &'t [Short],
    index: &'t [Reg],
    coef: &'t [f64],
    tables: &'t [Arc<Table>],
    ops: &'t [Arc<dyn Op>],
}

impl Interpreter<'_> {
    /// A row instruction.
    #[inline(always)]
    fn row(&self, code: Code, r: &mut [f64]) {
        match code {
            Code::Rows { start, end } => {
                for row in &self.short[start as usize..end as usize] {
                    let t = |k: usize| row.c[k] * r[row.a[k] as usize];
                    r[row.dst as usize] = t(0) + t(1) + t(2) + t(3);
                }
            }
            Code::Row { dst, start, end } => {
                let (start, end) = (start as usize, end as usize);
                r[dst as usize] = self.index[start..end]
                    .iter()
                    .zip(&self.coef[start..end])
                    .map(|(&b, &c)| c * r[b as usize])
                    .sum();
            }
            _ => {}
        }
    }

    /// One instruction.
    #[inline(always)]
    fn step(
        &self,
        code: Code,
        p: &Program,
        r: &mut [f64],
        kept: &mut [Kept],
        (clock, held, scratch, basis_len): (Clock, &[u32], &mut [f64], usize),
    ) {
        let piece = |dst: Reg| held.get(dst as usize).copied();
        match code {
            Code::Rows { .. } | Code::Row { .. } => self.row(code, r),
            Code::Product { dst, a, b, divisor } => {
                r[dst as usize] = r[a as usize] * r[b as usize] / divisor;
            }
            Code::Clamp {
                dst,
                u,
                lower,
                upper,
            } => {
                let u = r[u as usize];
                r[dst as usize] = match piece(dst) {
                    None => u.clamp(lower, upper),
                    Some(0) => lower,
                    Some(1) => u,
                    Some(_) => upper,
                };
            }
            Code::Select { dst, a, b, ctl } => {
                let first = match piece(dst) {
                    None => r[ctl as usize] >= 0.0,
                    Some(k) => k == 0,
                };
                r[dst as usize] = if first { r[a as usize] } else { r[b as usize] };
            }
            Code::Table { dst, u, table } => {
                r[dst as usize] = self.tables[table as usize].value(r[u as usize], piece(dst));
            }
            Code::Ramp { dst, rate, start } => {
                r[dst as usize] = rate * (clock.time - start).max(0.0);
            }
            Code::Held { dst, op, slot } => {
                let k = &mut kept[slot as usize];
                if k.at != clock.step_start.to_bits() {
                    *k = Kept {
                        at: clock.step_start.to_bits(),
                        value: self.ops[op as usize].eval(&[], clock),
                    };
                }
                r[dst as usize] = k.value;
            }
            Code::Call { dst, op, args, len } => {
                let op = &self.ops[op as usize];
                let args = &r[args as usize..(args + len) as usize];
                r[dst as usize] = match piece(dst) {
                    Some(k) => op.eval_on(args, k, clock),
                    None => op.eval(args, clock),
                };
            }
            Code::Open { open } => {
                let open = &p.open_loops[open as usize];
                p.solve_open(open, clock, &mut r[..basis_len], scratch, held);
            }
        }
    }
}
