//! The limits on what one input may ask of the machine, each refused with
//! a message that names it, before the work it bounds starts. They sit
//! well above every shipped board and every machine of the period (a large
//! 1960 installation had about a hundred amplifiers), and well inside what
//! compiles and analyses in a second or two.

/// The largest board, part or pot sheet that is read, in bytes (4 MiB; the
/// shipped files are a few kB). Reading stops one byte past it, so a huge
/// file or an endless device such as `/dev/zero` is refused, not exhausted.
pub const MAX_FILE_BYTES: u64 = 4 * 1024 * 1024;

/// Components on one board, its parts included. The compiler's cost grows
/// with the wires, so 20 000 compile in a fraction of a second.
pub const MAX_COMPONENTS: usize = 20_000;

/// Summers and pots in one algebraic loop (a strongly connected block of
/// the network, solved densely: its cost is the cube of this count; the
/// airplane's K2 loop has four).
pub const MAX_LOOP_ELEMENTS: usize = 1000;

/// Terms of the compiled program: the entries of the rows over the basis
/// (states, the constant, the nonlinear units' outputs) that give each
/// linear element's output, each nonlinear unit's inputs and each
/// integrator's derivative. A long chain of summers each reading a
/// nonlinear unit makes every summer's row hold every unit before it, so
/// this grows as the square of such a board; 10⁶ terms hold some tens of MB
/// and cost a few ms a step on the stage-wise path (the airplane has 206).
pub const MAX_PROGRAM_TERMS: usize = 1_000_000;

/// Integrators on one board: each is a state, and the linear analysis
/// (eigenvalues, Lyapunov) costs the cube of their number (250: some tens
/// of milliseconds).
pub const MAX_INTEGRATORS: usize = 250;

/// Components `anacomp diagram` draws in one diagram, its parts included
/// (the layered layout's crossing reduction grows faster than the board:
/// 300 components take about a second; the shipped figures have 10 to 40).
pub const MAX_DIAGRAM_COMPONENTS: usize = 300;

/// Entries in a board's `include` list.
pub const MAX_INCLUDES: usize = 100;

/// Bytes read for a board's parts in all, a part counted each time it is
/// included (16 MiB).
pub const MAX_INCLUDED_BYTES: u64 = 16 * 1024 * 1024;

/// Breakpoints in one function generator's table (the 1960 units had ten
/// to twenty segments).
pub const MAX_BREAKPOINTS: usize = 1000;

/// Problems listed in full for one input; the rest are counted.
pub const MAX_PROBLEMS_LISTED: usize = 100;

/// The ceiling on `machine.max_steps`: steps one run may take (10⁹, some
/// minutes of the machine's time on a nonlinear board).
pub const MAX_STEPS_CEILING: u64 = 1_000_000_000;

/// Steps a turbulence study may take in all (runs × steps per run, 10¹⁰:
/// some minutes to an hour, by the board), unless the request raises it
/// (`anacomp turbulence --max-work STEPS`). Checked before any run starts.
pub const MAX_TURBULENCE_WORK: u64 = 10_000_000_000;

/// Bytes of one console line (64 KiB; a command is a few dozen): a longer
/// line is refused, and skipped without being held in memory.
pub const MAX_CONSOLE_LINE: usize = 64 * 1024;
