//! The tape compiled to native code with Cranelift: the same instructions
//! in the same order, each row's products summed left to right and each
//! op's law as the interpreter evaluates it, so the native pass gives the
//! interpreter's numbers bit for bit (no fused multiply-add, no
//! reassociation: Cranelift does neither unless asked).
//!
//! **What is native.** Rows, products, clamps and selects (on the piece
//! held, when the function is compiled for held pieces) are straight-line
//! machine code. Each register written is kept in a machine register for
//! the reads after it; a pass also stores it in the register file, the
//! other functions only where an instruction calls back (which may read
//! the file). Every other instruction (a table, a ramp, a held source, an
//! op called, an open loop) calls back into the interpreter for that one
//! instruction; after a call every register is read from memory again.
//! The exactness of the shortcuts (`1 · x` is `x`, `s + (−1 · x)` is
//! `s − x`) holds in the default floating-point environment, which the
//! crate never changes.
//!
//! **Panics.** A call back that panics is caught there, the native code
//! runs to its end, and the panic resumes from the [`Compiled`] method
//! that called it, so a panicking op unwinds as it would from the
//! interpreter.
//!
//! Together with [`super::kernel`], this module holds every `unsafe` of the
//! crate: calling the code Cranelift made, and the call back's view of the
//! register file.

use std::any::Any;
use std::collections::HashMap;
use std::panic::{AssertUnwindSafe, catch_unwind, resume_unwind};
use std::sync::{Arc, LazyLock, Mutex, OnceLock};

use cranelift_codegen::ir::condcodes::{FloatCC, IntCC};
use cranelift_codegen::ir::{AbiParam, BlockArg, InstBuilder, MemFlagsData, SigRef, Value, types};
use cranelift_codegen::isa::OwnedTargetIsa;
use cranelift_codegen::settings::{self, Configurable};
use cranelift_frontend::{FunctionBuilder, FunctionBuilderContext};
use cranelift_jit::{JITBuilder, JITModule};
use cranelift_module::{FuncId, Module, default_libcall_names};

/// One instruction as the native compiler sees it.
#[derive(Debug, Clone, Copy)]
pub enum NativeOp {
    /// `r[dst] = Σ c · r[a]` over the terms, left to right (no terms: −0).
    Row { dst: u32, terms: usize },
    /// `r[dst] = r[a] · r[b] / divisor`.
    Product {
        dst: u32,
        a: u32,
        b: u32,
        divisor: f64,
    },
    /// `r[u]` clamped to `lower..=upper` (as [`f64::clamp`]), or on the
    /// piece held at `dst`: 0 `lower`, 1 `r[u]`, any other `upper`.
    Clamp {
        dst: u32,
        u: u32,
        lower: f64,
        upper: f64,
    },
    /// `r[a]` if `r[ctl] ≥ 0` (or the piece held at `dst` is 0), else `r[b]`.
    Select { dst: u32, a: u32, b: u32, ctl: u32 },
    /// Instruction `index` of the tape, evaluated by the interpreter.
    Interpret { index: u32 },
}

impl NativeOp {
    /// Terms of the row.
    fn terms(&self) -> usize {
        match self {
            NativeOp::Row { terms, .. } => *terms,
            _ => 0,
        }
    }

    /// Its numbers besides row terms, in the order the code reads them
    /// from the data.
    fn numbers(&self) -> Vec<f64> {
        match *self {
            NativeOp::Product { divisor, .. } => vec![divisor],
            NativeOp::Clamp { lower, upper, .. } => vec![lower, upper],
            _ => Vec::new(),
        }
    }

    /// How many numbers besides row terms it reads from the data.
    fn data(&self) -> usize {
        match self {
            NativeOp::Product { .. } => 1,
            NativeOp::Clamp { .. } => 2,
            _ => 0,
        }
    }

    /// Its shape: a tag and its registers (and term count), no numbers.
    fn shape(&self, into: &mut Vec<u32>) {
        match *self {
            NativeOp::Row { dst, terms } => into.extend([0, dst, terms as u32]),
            NativeOp::Product { dst, a, b, .. } => into.extend([1, dst, a, b]),
            NativeOp::Clamp { dst, u, .. } => into.extend([2, dst, u]),
            NativeOp::Select { dst, a, b, ctl } => into.extend([3, dst, a, b, ctl]),
            NativeOp::Interpret { index } => into.extend([4, index]),
        }
    }
}

/// A tape as the native compiler reads it.
#[derive(Debug, Clone, Copy)]
pub struct Listing<'a> {
    /// The pass.
    pub code: &'a [NativeOp],
    /// The overload check's rows.
    pub check: &'a [NativeOp],
    /// The registers the overload check compares with the reference.
    pub checked: &'a [u32],
    /// The (register, coefficient) terms of the rows of `code`, then of
    /// `check`, in order.
    pub terms: &'a [(u32, f64)],
    /// The registers.
    pub layout: Layout,
}

impl Listing<'_> {
    /// The numbers the code reads from memory: the terms' coefficients,
    /// then the other instructions' numbers, in order. Code compiled once
    /// serves every tape of its shape with its own numbers.
    fn data(&self) -> Vec<f64> {
        let coefficients = self.terms.iter().map(|&(_, c)| c);
        let others = self
            .code
            .iter()
            .chain(self.check)
            .flat_map(NativeOp::numbers);
        coefficients.chain(others).collect()
    }

    /// Everything of the listing but its numbers, for the cache.
    fn shape(&self, held: bool) -> Vec<u32> {
        let l = self.layout;
        let mut shape = vec![
            l.registers as u32,
            l.states as u32,
            l.derivatives as u32,
            u32::from(held),
            self.code.len() as u32,
        ];
        self.code.iter().for_each(|c| c.shape(&mut shape));
        shape.push(self.check.len() as u32);
        self.check.iter().for_each(|c| c.shape(&mut shape));
        shape.push(self.checked.len() as u32);
        shape.extend(self.checked);
        // A coefficient of ±1 is no multiply, so it is of the shape.
        let unit = |c: f64| u32::from(c == 1.0) + 2 * u32::from(c == -1.0);
        shape.extend(self.terms.iter().flat_map(|&(r, c)| [r, unit(c)]));
        shape
    }
}

/// The compiled pass (one evaluation of the tape, as
/// [`super::tape::Tape::run`]): the register file, the held pieces (per
/// register; unread unless compiled for them), the tape's numbers (see
/// [`Listing::data`]), the call back's context and the call back.
type Pass = unsafe extern "C" fn(*mut f64, *const u32, *const f64, *mut Context, CallBack);

/// The compiled RK4 step from its first stage's derivatives: [`Pass`]'s
/// parameters, then the step's start states, those derivatives, the end
/// states to write and the step's length.
type Step = unsafe extern "C" fn(
    *mut f64,
    *const u32,
    *const f64,
    *mut Context,
    CallBack,
    *const f64,
    *const f64,
    *mut f64,
    f64,
);

/// The compiled start of a step: [`Pass`]'s parameters, then the states
/// to load, where to write their derivatives, and the overload reference;
/// returns whether every checked register is within it (1) or not (0), as
/// a 32-bit integer, which no calling convention leaves to be widened.
type Begin = unsafe extern "C" fn(
    *mut f64,
    *const u32,
    *const f64,
    *mut Context,
    CallBack,
    *const f64,
    *mut f64,
    f64,
) -> u32;

/// The compiled run of quiet steps: [`Pass`]'s parameters, then the
/// states (read, and written back), the step, the overload reference and
/// the most steps to take; returns the steps taken.
type Quiet = unsafe extern "C" fn(
    *mut f64,
    *const u32,
    *const f64,
    *mut Context,
    CallBack,
    *mut f64,
    f64,
    f64,
    u64,
) -> u64;

/// The interpreter's entry for one instruction: its index on the tape and
/// the RK4 stage (1 to 4) of the pass it is in; [`Compiled::run`]'s pass
/// says stage 1.
type CallBack = extern "C" fn(*mut Context, u32, u32);

/// An interpreter for the instructions the native code calls back for:
/// the register file, the instruction's index and the stage.
pub type Interpret<'a> = dyn FnMut(&mut [f64], u32, u32) + 'a;

/// What a call back needs: the register file and the interpreter.
pub struct Context<'a, 'b> {
    regs: *mut f64,
    len: usize,
    interpret: &'a mut Interpret<'b>,
    panic: Option<Box<dyn Any + Send>>,
}

/// The shape of the tape's registers the step needs: the states are
/// registers `0..states`, their derivatives `derivatives..+states`.
#[derive(Debug, Clone, Copy)]
pub struct Layout {
    /// Registers in the file.
    pub registers: usize,
    /// States.
    pub states: usize,
    /// The first derivative register.
    pub derivatives: usize,
}

/// A tape's native code with the numbers it reads: what the tape holds.
#[derive(Debug)]
pub struct Compiled {
    native: Arc<Native>,
    data: Vec<f64>,
}

/// Instructions and row terms of the largest tape compiled: the compile's
/// time grows with the code (30–90 µs an entry: a third of a second at
/// this size), and a larger board's run stays on the interpreter.
pub const MAX_NATIVE: usize = 4000;

/// Shapes of code kept for the process at most (the cache is emptied when
/// full: a study has a handful of boards).
const CACHED: usize = 64;

/// Native code by shape ([`Listing::shape`]); `None` for a shape Cranelift
/// could not compile, so it is not tried again.
type Cache = HashMap<Vec<u32>, Option<Arc<Native>>>;

/// The code compiled in this process.
static CACHE: LazyLock<Mutex<Cache>> = LazyLock::new(|| Mutex::new(HashMap::new()));

/// The cache, locked (a panic elsewhere leaves it usable: every entry in it
/// is complete).
fn cache() -> std::sync::MutexGuard<'static, Cache> {
    CACHE
        .lock()
        .unwrap_or_else(|poisoned| poisoned.into_inner())
}

impl Compiled {
    /// The native code for `listing` from the code compiled in this process
    /// for tapes of its shape, if there is some; else, if `compile`, newly
    /// compiled (and kept for the next tape of its shape). `held`: the
    /// piecewise instructions read the held pieces. `None` where there is
    /// none, the tape is over [`MAX_NATIVE`], or Cranelift has no back end
    /// for this machine.
    pub fn new(listing: Listing<'_>, held: bool, compile: bool) -> Option<Self> {
        let size = listing.code.len() + listing.check.len() + listing.terms.len();
        if size > MAX_NATIVE {
            return None;
        }
        let shape = listing.shape(held);
        let data = listing.data();
        if let Some(known) = cache().get(&shape) {
            let native = Arc::clone(known.as_ref()?);
            return Some(Self { native, data });
        }
        if !compile {
            return None;
        }
        // Compiled without the lock, so other runs' look-ups do not wait;
        // a shape two runs compile at once is kept once.
        let compiled = Native::compile(listing, held, data.len()).map(Arc::new);
        let mut cache = cache();
        if cache.len() >= CACHED {
            cache.clear();
        }
        let native = cache.entry(shape).or_insert(compiled).clone()?;
        Some(Self { native, data })
    }

    /// Whether the code gives the interpreter's numbers with these held
    /// pieces: the interpreter evaluates a piecewise instruction on its
    /// held piece where there is one, so the code must read them exactly
    /// when they are given (and every one it reads must be there).
    pub fn serves(&self, held: &[u32]) -> bool {
        match (self.native.pieces, self.native.held) {
            (0, _) => true,
            (_, true) => held.len() >= self.native.pieces,
            (_, false) => held.is_empty(),
        }
    }

    /// One pass over `regs` (the register file compiled for) with pieces
    /// `held` (which [`Compiled::serves`]); `interpret` evaluates an
    /// instruction the pass calls back for.
    pub fn run(&self, regs: &mut [f64], held: &[u32], interpret: &mut Interpret<'_>) {
        let pass = self.native.pass;
        self.call(regs, held, interpret, |regs, held, data, context, back| {
            // SAFETY: see `call`.
            unsafe { pass(regs, held, data, context, back) }
        });
    }

    /// The start of a step at states `x`: a pass (stage 1) from them, its
    /// derivatives written into `k1`, and whether every state and checked
    /// amplifier output is within `±reference` (false for a NaN), as
    /// [`super::tape::Tape::within`] finds. The register file is written
    /// only where an instruction calls back (which may read it).
    pub fn begin(
        &self,
        regs: &mut [f64],
        held: &[u32],
        interpret: &mut Interpret<'_>,
        (x, k1): (&[f64], &mut [f64]),
        reference: f64,
    ) -> bool {
        let n = self.native.layout.states;
        assert!(x.len() == n && k1.len() == n);
        let (begin, k1) = (self.native.begin, k1.as_mut_ptr());
        let mut within = 0;
        self.call(regs, held, interpret, |regs, held, data, context, back| {
            // SAFETY: see `call`; the code reads `n` values from `x` and
            // writes `n` into `k1`, which the assertion checked they hold,
            // and which are not the register file.
            within = unsafe { begin(regs, held, data, context, back, x.as_ptr(), k1, reference) };
        });
        within != 0
    }

    /// RK4's stages 2 to 4 and its end from `src` with the first stage's
    /// derivatives `k1`, a step of `h`, into `dst` (each one value per
    /// state), as [`Compiled::run`] does each pass. Like
    /// [`Compiled::begin`], it keeps its stages' registers in machine
    /// registers: unless an instruction calls back, the register file
    /// holds no stage's basis after it (a pass fills it).
    pub fn step(
        &self,
        regs: &mut [f64],
        held: &[u32],
        interpret: &mut Interpret<'_>,
        (src, k1, dst): (&[f64], &[f64], &mut [f64]),
        h: f64,
    ) {
        let n = self.native.layout.states;
        assert!(src.len() == n && k1.len() == n && dst.len() == n);
        let (step, dst) = (self.native.step, dst.as_mut_ptr());
        self.call(regs, held, interpret, |regs, held, data, context, back| {
            // SAFETY: see `call`; the step reads `n` values from `src` and
            // `k1` and writes `n` into `dst`, which the assertion checked
            // they hold, and which are not the register file.
            unsafe {
                step(
                    regs,
                    held,
                    data,
                    context,
                    back,
                    src.as_ptr(),
                    k1.as_ptr(),
                    dst,
                    h,
                )
            }
        });
    }

    /// Up to `quiet` steps of `h` from states `x` (written back with the
    /// states reached), each after the overload check of its start against
    /// `reference` and stopping at the first step it fails: as many
    /// [`Compiled::begin`]s and [`Compiled::step`]s, with the states kept
    /// in machine registers from step to step. The steps taken; `None`
    /// where the tape calls back or reads held pieces (its passes may
    /// depend on the clock).
    pub fn quiet(
        &self,
        regs: &mut [f64],
        x: &mut [f64],
        (h, reference): (f64, f64),
        quiet: u64,
    ) -> Option<u64> {
        let code = self.native.quiet?;
        assert_eq!(x.len(), self.native.layout.states);
        let x = x.as_mut_ptr();
        let mut done = 0;
        let mut none = |_: &mut [f64], _: u32, _: u32| {};
        self.call(regs, &[], &mut none, |regs, held, data, context, back| {
            // SAFETY: see `call`; the code reads and writes one value per
            // state at `x`, which the assertion checked it holds, and which
            // is not the register file.
            done = unsafe { code(regs, held, data, context, back, x, h, reference, quiet) };
        });
        Some(done)
    }

    /// Calls `code` with the register file, the pieces, the data, a
    /// context for the call back and the call back, then resumes a panic
    /// it caught.
    fn call(
        &self,
        regs: &mut [f64],
        held: &[u32],
        interpret: &mut Interpret<'_>,
        code: impl FnOnce(*mut f64, *const u32, *const f64, *mut Context, CallBack),
    ) {
        assert!(regs.len() == self.native.layout.registers && self.serves(held));
        let mut context = Context {
            regs: regs.as_mut_ptr(),
            len: regs.len(),
            interpret,
            panic: None,
        };
        // The code reads and writes registers of the layout, all within
        // `regs`, held pieces below `pieces`, which `serves` checked are
        // there, and the data of its shape, which `data` holds (it was made
        // from a listing of this shape); `context` outlives the call, and
        // nothing else refers to `regs` during it.
        let regs = context.regs;
        code(
            regs,
            held.as_ptr(),
            self.data.as_ptr(),
            &mut context,
            call_back,
        );
        if let Some(panic) = context.panic {
            resume_unwind(panic);
        }
    }
}

/// Native code for every tape of one shape.
struct Native {
    /// The module that owns the code, kept only to free it (behind a lock,
    /// which makes the whole `Sync`: the module is touched by nothing else).
    module: Mutex<Option<JITModule>>,
    pass: Pass,
    begin: Begin,
    step: Step,
    /// Quiet steps, for a tape with no call back and no held pieces.
    quiet: Option<Quiet>,
    /// Whether the code reads held pieces.
    held: bool,
    /// One past the last register whose held piece the code reads (0: it
    /// has no piecewise instruction).
    pieces: usize,
    layout: Layout,
}

impl std::fmt::Debug for Native {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Native")
            .field("held", &self.held)
            .field("pieces", &self.pieces)
            .field("layout", &self.layout)
            .finish_non_exhaustive()
    }
}

impl Drop for Native {
    fn drop(&mut self) {
        let module = self.module.get_mut().unwrap_or_else(|p| p.into_inner());
        if let Some(module) = module.take() {
            // SAFETY: the only pointers into the module's code are the
            // functions, dropped with `self`.
            unsafe { module.free_memory() };
        }
    }
}

/// Frees a module whose code is not used.
fn discard(module: JITModule) -> Option<Native> {
    // SAFETY: no pointer into the module's code was taken.
    unsafe { module.free_memory() };
    None
}

impl Native {
    /// Compiles the code for `listing`'s shape (see [`Compiled::new`]),
    /// whose data has `data` numbers.
    fn compile(listing: Listing<'_>, held: bool, data: usize) -> Option<Self> {
        let layout = listing.layout;
        i32::try_from(layout.registers.checked_mul(8)?).ok()?;
        i32::try_from(data.checked_mul(8)?).ok()?;
        let pieces = listing
            .code
            .iter()
            .filter_map(|c| match *c {
                NativeOp::Clamp { dst, .. } | NativeOp::Select { dst, .. } => {
                    Some(dst as usize + 1)
                }
                _ => None,
            })
            .max()
            .unwrap_or(0);
        let isa = host()?;
        let mut module = JITModule::new(JITBuilder::with_isa(isa, default_libcall_names()));
        let source = Source { listing, held };
        let Some(([pass, begin, step], quiet)) = source.define_all(&mut module) else {
            return discard(module);
        };
        if module.finalize_definitions().is_err() {
            return discard(module);
        }
        let [pass, begin, step] = [pass, begin, step].map(|id| module.get_finalized_function(id));
        let quiet = quiet.map(|id| module.get_finalized_function(id));
        // SAFETY: each function was built with its type's signature, in the
        // host's default calling convention, which is `extern "C"`.
        let (pass, begin, step, quiet) = unsafe {
            (
                std::mem::transmute::<*const u8, Pass>(pass),
                std::mem::transmute::<*const u8, Begin>(begin),
                std::mem::transmute::<*const u8, Step>(step),
                quiet.map(|q| std::mem::transmute::<*const u8, Quiet>(q)),
            )
        };
        Some(Self {
            module: Mutex::new(Some(module)),
            pass,
            begin,
            step,
            quiet,
            held,
            pieces,
            layout,
        })
    }
}

/// The host machine's code generator, made once: optimised for speed,
/// with Cranelift's IR verifier in builds with debug assertions (the
/// tests') and without it in release builds, where the compile is a cost
/// the run pays. `None` where Cranelift has no back end for it.
fn host() -> Option<OwnedTargetIsa> {
    static HOST: OnceLock<Option<OwnedTargetIsa>> = OnceLock::new();
    HOST.get_or_init(|| {
        let verifier = if cfg!(debug_assertions) {
            "true"
        } else {
            "false"
        };
        let mut flags = settings::builder();
        for (flag, value) in [
            ("opt_level", "speed"),
            ("is_pic", "false"),
            ("use_colocated_libcalls", "false"),
            ("enable_verifier", verifier),
        ] {
            flags.set(flag, value).ok()?;
        }
        cranelift_native::builder()
            .ok()?
            .finish(settings::Flags::new(flags))
            .ok()
    })
    .clone()
}

/// The call back: instruction `index` by the interpreter, on the register
/// file.
extern "C" fn call_back(context: *mut Context, index: u32, stage: u32) {
    // SAFETY: `context` is the one `Native::call` passed, alive and not
    // otherwise referred to while the code runs; its register file is the
    // slice `call` was given, which nothing else refers to meanwhile.
    let (context, regs) = unsafe {
        let context = &mut *context;
        let regs = std::slice::from_raw_parts_mut(context.regs, context.len);
        (context, regs)
    };
    if context.panic.is_some() {
        return;
    }
    let interpret = &mut context.interpret;
    if let Err(panic) = catch_unwind(AssertUnwindSafe(|| interpret(regs, index, stage))) {
        context.panic = Some(panic);
    }
}

/// The code to compile.
struct Source<'a> {
    listing: Listing<'a>,
    held: bool,
}

/// The functions compiled.
#[derive(Clone, Copy)]
enum Kind {
    Pass,
    Begin,
    Step,
    Quiet,
}

impl Source<'_> {
    /// Declares and defines the pass, the start and the step, and the quiet
    /// steps where the tape neither calls back nor holds pieces.
    fn define_all(&self, module: &mut JITModule) -> Option<([FuncId; 3], Option<FuncId>)> {
        let [pass, begin, step] = [Kind::Pass, Kind::Begin, Kind::Step];
        let ids = [pass, begin, step].map(|k| self.define(module, k));
        let [Some(pass), Some(begin), Some(step)] = ids else {
            return None;
        };
        let quiet = if self.held || self.calls() {
            None
        } else {
            Some(self.define(module, Kind::Quiet)?)
        };
        Some(([pass, begin, step], quiet))
    }

    /// Declares and defines one function, with the signature of its type
    /// ([`Pass`], [`Begin`], [`Step`], [`Quiet`]: the table below is theirs,
    /// and the tests call each).
    fn define(&self, module: &mut JITModule, kind: Kind) -> Option<FuncId> {
        let ptr = module.target_config().pointer_type();
        let mut sig = module.make_signature();
        let (pointers, reals) = match kind {
            Kind::Pass => (5, 0),
            Kind::Begin => (7, 1),
            Kind::Step => (8, 1),
            Kind::Quiet => (6, 2),
        };
        for _ in 0..pointers {
            sig.params.push(AbiParam::new(ptr));
        }
        for _ in 0..reals {
            sig.params.push(AbiParam::new(types::F64));
        }
        match kind {
            Kind::Begin => sig.returns.push(AbiParam::new(types::I32)),
            Kind::Quiet => {
                sig.params.push(AbiParam::new(types::I64));
                sig.returns.push(AbiParam::new(types::I64));
            }
            _ => {}
        }
        let mut back = module.make_signature();
        back.params.push(AbiParam::new(ptr));
        back.params.push(AbiParam::new(types::I32));
        back.params.push(AbiParam::new(types::I32));
        let id = module.declare_anonymous_function(&sig).ok()?;
        let mut ctx = module.make_context();
        ctx.func.signature = sig;
        let mut fctx = FunctionBuilderContext::new();
        let config = module.target_config();
        let mut b = FunctionBuilder::new(&mut ctx.func, &mut fctx);
        let entry = b.create_block();
        b.append_block_params_for_function_params(entry);
        b.switch_to_block(entry);
        b.seal_block(entry);
        let params = b.block_params(entry).to_vec();
        let back = b.import_signature(back);
        let mut e = Emitter {
            b,
            regs: params[0],
            held: params[1],
            data: params[2],
            context: params[3],
            call_back: params[4],
            back,
            known: vec![None; self.listing.layout.registers],
            store: true,
            flags: MemFlagsData::trusted(),
        };
        match kind {
            Kind::Pass => {
                self.pass(&mut e, 1);
                e.b.ins().return_(&[]);
            }
            Kind::Begin => {
                let within = self.begin(&mut e, [params[5], params[6]], params[7]);
                e.b.ins().return_(&[within]);
            }
            Kind::Step => {
                self.step(&mut e, [params[5], params[6], params[7]], params[8]);
                e.b.ins().return_(&[]);
            }
            Kind::Quiet => self.quiet(&mut e, params[5], (params[6], params[7], params[8])),
        }
        e.b.finalize(config);
        module.define_function(id, &mut ctx).ok()?;
        module.clear_context(&mut ctx);
        Some(id)
    }

    /// One pass down the tape, calling back with `stage`.
    fn pass(&self, e: &mut Emitter<'_>, stage: u32) {
        self.instructions(e, self.listing.code, (0, self.listing.terms.len()), stage);
    }

    /// `code`, its rows' terms from `next` on and its other numbers from
    /// `datum` on (in [`Listing::data`]), calling back with `stage`.
    fn instructions(
        &self,
        e: &mut Emitter<'_>,
        code: &[NativeOp],
        (mut next, mut datum): (usize, usize),
        stage: u32,
    ) {
        for &c in code {
            match c {
                NativeOp::Row { dst, terms } => {
                    e.row(dst, &self.listing.terms[next..next + terms], next);
                    next += terms;
                }
                NativeOp::Product { dst, a, b, .. } => {
                    let (a, b) = (e.read(a), e.read(b));
                    let d = e.datum(datum);
                    let ab = e.b.ins().fmul(a, b);
                    let v = e.b.ins().fdiv(ab, d);
                    e.write(dst, v);
                }
                NativeOp::Clamp { dst, u, .. } => e.clamp(dst, u, datum, self.held),
                NativeOp::Select { dst, a, b, ctl } => e.select((dst, a, b, ctl), self.held),
                NativeOp::Interpret { index } => e.call_back(index, stage),
            }
            datum += c.data();
        }
    }

    /// Whether an instruction calls back into the interpreter.
    fn calls(&self) -> bool {
        (self.listing.code.iter()).any(|c| matches!(c, NativeOp::Interpret { .. }))
    }

    /// A pass at the states at `x`, their derivatives into `k1`, and the
    /// overload check against `reference`.
    fn begin(&self, e: &mut Emitter<'_>, [x, k1]: [Value; 2], reference: Value) -> Value {
        e.store = self.calls();
        let x = self.load(e, x);
        let (derivatives, within) = self.start(e, &x, reference);
        for (i, &d) in derivatives.iter().enumerate() {
            e.b.ins().store(e.flags, d, k1, offset(i as u32, 8));
        }
        e.b.ins().uextend(types::I32, within)
    }

    /// The states' values at `at`.
    fn load(&self, e: &mut Emitter<'_>, at: Value) -> Vec<Value> {
        (0..self.listing.layout.states as u32)
            .map(|i| e.b.ins().load(types::F64, e.flags, at, offset(i, 8)))
            .collect()
    }

    /// The start of a step at states `x`: the first stage's derivatives and
    /// whether the overload check against `reference` passes.
    fn start(&self, e: &mut Emitter<'_>, x: &[Value], reference: Value) -> (Vec<Value>, Value) {
        for (i, &v) in x.iter().enumerate() {
            e.write(i as u32, v);
        }
        self.pass(e, 1);
        let derivatives = self.derivatives(e);
        let listing = &self.listing;
        let next = listing.code.iter().map(NativeOp::terms).sum();
        let datum = listing.terms.len() + listing.code.iter().map(NativeOp::data).sum::<usize>();
        self.instructions(e, listing.check, (next, datum), 1);
        let mut within = e.b.ins().iconst(types::I8, 1);
        for &r in listing.checked {
            let v = e.read(r);
            let magnitude = e.b.ins().fabs(v);
            let ok =
                e.b.ins()
                    .fcmp(FloatCC::LessThanOrEqual, magnitude, reference);
            within = e.b.ins().band(within, ok);
        }
        (derivatives, within)
    }

    /// The derivatives the last pass wrote.
    fn derivatives(&self, e: &mut Emitter<'_>) -> Vec<Value> {
        let (first, n) = (self.listing.layout.derivatives, self.listing.layout.states);
        (first..first + n).map(|r| e.read(r as u32)).collect()
    }

    /// RK4's stages 2 to 4 from the start states and first derivatives at
    /// `[src, k1, dst]`, and its end into `dst`, as the stage-wise
    /// stepper's `rk4_on` computes them.
    fn step(&self, e: &mut Emitter<'_>, [src, k1, dst]: [Value; 3], h: Value) {
        // The register file is written only if an instruction called back
        // may read it.
        e.store = self.calls();
        let src = self.load(e, src);
        let k1 = self.load(e, k1);
        let end = self.stages(e, &src, k1, h);
        for (i, &x) in end.iter().enumerate() {
            e.b.ins().store(e.flags, x, dst, offset(i as u32, 8));
        }
    }

    /// RK4's stages 2 to 4 from states `src` with first derivatives `k1`,
    /// a step of `h`: the states at the step's end.
    fn stages(&self, e: &mut Emitter<'_>, src: &[Value], k1: Vec<Value>, h: Value) -> Vec<Value> {
        let mut k = vec![k1];
        let half = e.constant(0.5);
        let half_h = e.b.ins().fmul(half, h);
        for (stage, c) in [(2, half_h), (3, half_h), (4, h)] {
            let last = k.last().expect("a stage").clone();
            for (i, (&s, &d)) in src.iter().zip(&last).enumerate() {
                let cd = e.b.ins().fmul(c, d);
                let x = e.b.ins().fadd(s, cd);
                e.write(i as u32, x);
            }
            self.pass(e, stage);
            k.push(self.derivatives(e));
        }
        let (two, six) = (e.constant(2.0), e.constant(6.0));
        let h6 = e.b.ins().fdiv(h, six);
        (0..src.len())
            .map(|i| {
                let k2 = e.b.ins().fmul(two, k[1][i]);
                let k3 = e.b.ins().fmul(two, k[2][i]);
                let sum = e.b.ins().fadd(k[0][i], k2);
                let sum = e.b.ins().fadd(sum, k3);
                let sum = e.b.ins().fadd(sum, k[3][i]);
                let increment = e.b.ins().fmul(h6, sum);
                e.b.ins().fadd(src[i], increment)
            })
            .collect()
    }

    /// Up to `quiet` steps of `h` from the states at `x`, each after its
    /// start's overload check against `reference` and stopping at the
    /// first that fails; the states reached written back into `x`, and the
    /// steps taken returned. Only for a tape with no call back and no held
    /// pieces: its passes do not depend on the clock or the register file.
    fn quiet(&self, e: &mut Emitter<'_>, x: Value, (h, reference, quiet): (Value, Value, Value)) {
        e.store = false;
        let n = self.listing.layout.states;
        let states = self.load(e, x);
        let zero = e.b.ins().iconst(types::I64, 0);
        let (header, body, exit) = (e.b.create_block(), e.b.create_block(), e.b.create_block());
        for block in [header, exit] {
            for _ in 0..n {
                e.b.append_block_param(block, types::F64);
            }
            e.b.append_block_param(block, types::I64);
        }
        let args = |values: &[Value], done: Value| -> Vec<BlockArg> {
            values
                .iter()
                .chain([&done])
                .map(|&v| BlockArg::Value(v))
                .collect()
        };
        e.b.ins().jump(header, &args(&states, zero));
        // The header: stop when `quiet` steps are done.
        e.b.switch_to_block(header);
        let params = e.b.block_params(header).to_vec();
        let (x_now, done) = (params[..n].to_vec(), params[n]);
        let enough =
            e.b.ins()
                .icmp(IntCC::UnsignedGreaterThanOrEqual, done, quiet);
        e.b.ins().brif(enough, exit, &args(&x_now, done), body, &[]);
        // The body: the step's start and its check, then the step.
        e.b.switch_to_block(body);
        e.known.iter_mut().for_each(|k| *k = None);
        let (k1, within) = self.start(e, &x_now, reference);
        let step = e.b.create_block();
        e.b.ins().brif(within, step, &[], exit, &args(&x_now, done));
        e.b.switch_to_block(step);
        let end = self.stages(e, &x_now, k1, h);
        let one = e.b.ins().iconst(types::I64, 1);
        let next = e.b.ins().iadd(done, one);
        e.b.ins().jump(header, &args(&end, next));
        // The exit: the states reached, and the steps taken.
        e.b.switch_to_block(exit);
        let params = e.b.block_params(exit).to_vec();
        for (i, &v) in params[..n].iter().enumerate() {
            e.b.ins().store(e.flags, v, x, offset(i as u32, 8));
        }
        e.b.ins().return_(&[params[n]]);
        e.b.seal_all_blocks();
    }
}

/// The function being built: its parameters and the value each register
/// holds since it was last written or read.
struct Emitter<'b> {
    b: FunctionBuilder<'b>,
    regs: Value,
    held: Value,
    data: Value,
    context: Value,
    call_back: Value,
    back: SigRef,
    known: Vec<Option<Value>>,
    /// Whether a register written is stored in the register file too.
    store: bool,
    flags: MemFlagsData,
}

impl Emitter<'_> {
    fn read(&mut self, r: u32) -> Value {
        if let Some(v) = self.known[r as usize] {
            return v;
        }
        let v = self
            .b
            .ins()
            .load(types::F64, self.flags, self.regs, offset(r, 8));
        self.known[r as usize] = Some(v);
        v
    }

    fn write(&mut self, r: u32, v: Value) {
        if self.store {
            self.b.ins().store(self.flags, v, self.regs, offset(r, 8));
        }
        self.known[r as usize] = Some(v);
    }

    fn constant(&mut self, c: f64) -> Value {
        self.b.ins().f64const(c)
    }

    /// Number `k` of the tape's data.
    fn datum(&mut self, k: usize) -> Value {
        self.b
            .ins()
            .load(types::F64, self.flags, self.data, offset(k as u32, 8))
    }

    /// The interpreter for instruction `index` in `stage`; every register
    /// is read from memory after it.
    fn call_back(&mut self, index: u32, stage: u32) {
        let index = self.b.ins().iconst(types::I32, i64::from(index));
        let stage = self.b.ins().iconst(types::I32, i64::from(stage));
        self.b
            .ins()
            .call_indirect(self.back, self.call_back, &[self.context, index, stage]);
        self.known.iter_mut().for_each(|k| *k = None);
    }

    /// The piece held at register `dst`.
    fn piece(&mut self, dst: u32) -> Value {
        self.b
            .ins()
            .load(types::I32, self.flags, self.held, offset(dst, 4))
    }
    /// A row whose coefficients are the data from `first` on (a
    /// coefficient of 1, or of −1 after the first term, is no multiply;
    /// which they are is of the code's shape).
    fn row(&mut self, dst: u32, terms: &[(u32, f64)], first: usize) {
        let mut sum: Option<Value> = None;
        for (k, &(r, c)) in terms.iter().enumerate() {
            let x = self.read(r);
            sum = Some(match (sum, c) {
                // `1 · x` is `x`, and `s + (−1 · x)` is `s − x`, bit for bit.
                (None, 1.0) => x,
                (Some(s), 1.0) => self.b.ins().fadd(s, x),
                (Some(s), -1.0) => self.b.ins().fsub(s, x),
                (sum, _) => {
                    let c = self.datum(first + k);
                    let product = self.b.ins().fmul(c, x);
                    match sum {
                        None => product,
                        Some(s) => self.b.ins().fadd(s, product),
                    }
                }
            });
        }
        let v = match sum {
            Some(v) => v,
            None => self.constant(-0.0),
        };
        self.write(dst, v);
    }

    /// A clamp whose bounds are the data at `datum` and after it.
    fn clamp(&mut self, dst: u32, u: u32, datum: usize, held: bool) {
        let u = self.read(u);
        let (lo, hi) = (self.datum(datum), self.datum(datum + 1));
        let v = if held {
            let piece = self.piece(dst);
            let on_lower = self.b.ins().icmp_imm_u(IntCC::Equal, piece, 0);
            let on_u = self.b.ins().icmp_imm_u(IntCC::Equal, piece, 1);
            let not_lower = self.b.ins().select(on_u, u, hi);
            self.b.ins().select(on_lower, lo, not_lower)
        } else {
            let below = self.b.ins().fcmp(FloatCC::LessThan, u, lo);
            let v = self.b.ins().select(below, lo, u);
            let above = self.b.ins().fcmp(FloatCC::GreaterThan, v, hi);
            self.b.ins().select(above, hi, v)
        };
        self.write(dst, v);
    }

    fn select(&mut self, (dst, a, b, ctl): (u32, u32, u32, u32), held: bool) {
        let (a, b) = (self.read(a), self.read(b));
        let first = if held {
            let piece = self.piece(dst);
            self.b.ins().icmp_imm_u(IntCC::Equal, piece, 0)
        } else {
            let ctl = self.read(ctl);
            let zero = self.constant(0.0);
            self.b.ins().fcmp(FloatCC::GreaterThanOrEqual, ctl, zero)
        };
        let v = self.b.ins().select(first, a, b);
        self.write(dst, v);
    }
}

/// The byte offset of element `r` of `size` bytes.
fn offset(r: u32, size: i32) -> i32 {
    r as i32 * size
}
