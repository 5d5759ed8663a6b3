//! Our own fuzz driver, in process: the shipped boards and pot sheets
//! mutated at the byte, token and line level, and small random boards,
//! driven through [`anacomp::machine::board`] (parsing and includes),
//! [`anacomp::machine::compiler`], [`anacomp::machine::engine`], [`anacomp::machine::bookkeeping`] and, for
//! some cases, [`anacomp::present::render`].
//!
//! **Oracle.** No panic (each case runs under `catch_unwind`); every error
//! displays; every error that comes from a file carries its line:column;
//! no non-finite number in a reading of a valid run, in a meter voltage, or
//! in a value at τ = 0+. Each violation is a [`Finding`]; the case's
//! [`Outcome`] class is counted.
//!
//! **Determinism.** A case is a pure function of `(seed, index)`
//! ([`Fuzzer::case`]), so any case can be rebuilt from its number: a long
//! campaign can be resumed after a hang, and a hanging case printed by a
//! watchdog. `examples/fuzz.rs` runs campaigns; the tests run a seeded slice.
//!
//! **Budget.** Every case runs with a step budget ([`BUDGET_STEPS`], set as
//! the request's `max_steps`) and a recorder budget ([`BUDGET_SAMPLES`]);
//! a run that takes more steps than its budget is a finding.

use std::collections::BTreeMap;
use std::fmt;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use anacomp::machine::board::{self, LoadedBoard};
use anacomp::machine::bookkeeping;
use anacomp::machine::compiler::{self, Settings};
use anacomp::machine::diagnostics::{Problem, Problems};
use anacomp::machine::engine::{self, Run, RunRequest, Stop};
use anacomp::machine::program::Program;
use anacomp::machine::setup::Compiled;
use anacomp::present::render;

/// Most RK4 steps one case may take (its request's `max_steps`).
pub const BUDGET_STEPS: u64 = 200_000;

/// Most recorder samples per channel one case may keep.
pub const BUDGET_SAMPLES: usize = 2_000;

/// What became of one case.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Outcome {
    /// The board or sheet did not parse (or an include could not be read).
    ParseError,
    /// The compiler refused it, every problem placed in a file.
    CompileErrorLocated,
    /// The compiler refused it, some problem from a file without a place.
    CompileErrorUnlocated,
    /// The run settled, nothing overloaded.
    Settled,
    /// The run reached `max_time` unsettled, nothing overloaded.
    NotSettled,
    /// The run diverged.
    Diverged,
    /// An amplifier overloaded (and the run did not diverge).
    Overloaded,
    /// The run was stopped by the case's step budget.
    AtBudget,
    /// Something panicked.
    Panic,
    /// A command line ran (exit 0).
    CliRan,
    /// A command line was refused (exit 1 or 2) with a message.
    CliRefused,
    /// A command line's run or check failed (exit 3 or 4).
    CliRunFailed,
}

impl Outcome {
    /// Every class, in report order.
    pub const ALL: [Outcome; 12] = [
        Outcome::ParseError,
        Outcome::CompileErrorLocated,
        Outcome::CompileErrorUnlocated,
        Outcome::Settled,
        Outcome::NotSettled,
        Outcome::Diverged,
        Outcome::Overloaded,
        Outcome::AtBudget,
        Outcome::Panic,
        Outcome::CliRan,
        Outcome::CliRefused,
        Outcome::CliRunFailed,
    ];

    /// How the class is printed.
    pub fn label(self) -> &'static str {
        match self {
            Outcome::ParseError => "parse error",
            Outcome::CompileErrorLocated => "compile error with location",
            Outcome::CompileErrorUnlocated => "compile error without location",
            Outcome::Settled => "run settled",
            Outcome::NotSettled => "run not settled",
            Outcome::Diverged => "run diverged",
            Outcome::Overloaded => "overloaded",
            Outcome::AtBudget => "stopped by the step budget",
            Outcome::Panic => "panics",
            Outcome::CliRan => "command line ran (exit 0)",
            Outcome::CliRefused => "command line refused (exit 1, 2)",
            Outcome::CliRunFailed => "command line run failed (exit 3, 4)",
        }
    }
}

/// One violation of the oracle.
#[derive(Debug, Clone, PartialEq)]
pub struct Finding {
    /// The class, with numbers and names taken out (for grouping).
    pub class: String,
    /// The full message.
    pub detail: String,
}

impl Finding {
    fn new(kind: &str, detail: String) -> Self {
        Self {
            class: format!("{kind}: {}", normalize(&detail)),
            detail,
        }
    }
}

/// A case's outcome and what the oracle found.
#[derive(Debug, Clone)]
pub struct Verdict {
    /// The outcome class.
    pub outcome: Outcome,
    /// Oracle violations, empty when all is well.
    pub findings: Vec<Finding>,
}

/// One fuzz case: texts to parse and settings to compile with.
#[derive(Debug, Clone)]
pub struct Case {
    /// Its number in the campaign.
    pub index: u64,
    /// What kind of case: `fig3`, `airplane`, `part`, `sheet` or `random`.
    pub kind: &'static str,
    /// How it was made (source file and mutations).
    pub origin: String,
    /// File name of the board (in the fuzzer's scratch directory, beside
    /// the shipped parts).
    pub board_name: String,
    /// The board's text.
    pub board: String,
    /// A part file replaced for this case: (file name, text).
    pub part: Option<(String, String)>,
    /// The pot sheet's text, if any.
    pub sheet: Option<String>,
    /// `--pot NAME=VALUE` overrides.
    pub overrides: Vec<(String, f64)>,
    /// `--set NAME=VALUE` parameter values.
    pub sets: Vec<(String, f64)>,
    /// Whether to render the trace as PNG and CSV too.
    pub render: bool,
    /// A command line for the binary (`kind` `cli`): its arguments (the
    /// board text is written as `case.ron` in the scratch directory, the
    /// working directory) and what its stdin reads.
    pub argv: Option<(Vec<String>, String)>,
}

impl fmt::Display for Case {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "case {}: {}", self.index, self.origin)?;
        writeln!(f, "--- board {} ---\n{}", self.board_name, self.board)?;
        if let Some((name, text)) = &self.part {
            writeln!(f, "--- part {name} ---\n{text}")?;
        }
        if let Some(sheet) = &self.sheet {
            writeln!(f, "--- sheet ---\n{sheet}")?;
        }
        writeln!(
            f,
            "--- overrides {:?}, sets {:?} ---",
            self.overrides, self.sets
        )?;
        if let Some((argv, stdin)) = &self.argv {
            writeln!(f, "--- anacomp {argv:?} ---\n--- stdin ---\n{stdin}")?;
        }
        Ok(())
    }
}

/// Counts of a campaign.
#[derive(Debug, Clone, Default)]
pub struct Summary {
    /// Cases checked.
    pub cases: u64,
    /// Cases per outcome class.
    pub outcomes: BTreeMap<Outcome, u64>,
    /// Cases per kind of case and outcome class.
    pub by_kind: BTreeMap<(&'static str, Outcome), u64>,
    /// Per finding class: how many cases (a case counts once per class),
    /// and the first few cases' dumps.
    pub findings: BTreeMap<String, (u64, Vec<String>)>,
}

/// How many example cases are kept per finding class.
const EXAMPLES_KEPT: usize = 3;

impl Summary {
    /// Adds one checked case.
    pub fn add(&mut self, case: &Case, verdict: &Verdict) {
        self.cases += 1;
        *self.outcomes.entry(verdict.outcome).or_default() += 1;
        *self
            .by_kind
            .entry((case.kind, verdict.outcome))
            .or_default() += 1;
        // Each class counts once per case.
        let mut seen = std::collections::BTreeSet::new();
        for f in &verdict.findings {
            if !seen.insert(&f.class) {
                continue;
            }
            let (n, examples) = self.findings.entry(f.class.clone()).or_default();
            *n += 1;
            if examples.len() < EXAMPLES_KEPT {
                examples.push(format!("finding: {}\n{case}", f.detail));
            }
        }
    }

    /// Cases of one class.
    pub fn count(&self, outcome: Outcome) -> u64 {
        self.outcomes.get(&outcome).copied().unwrap_or(0)
    }

    /// The counts as a table, one line per class and a column per kind of
    /// case, then the finding classes.
    pub fn report(&self) -> String {
        const KINDS: [&str; 7] = [
            "fig3", "airplane", "part", "sheet", "random", "include", "cli",
        ];
        let mut out = format!("cases {}\n  {:<32} {:>8}", self.cases, "outcome", "all");
        for k in KINDS {
            out.push_str(&format!(" {k:>8}"));
        }
        out.push('\n');
        for o in Outcome::ALL {
            out.push_str(&format!("  {:<32} {:>8}", o.label(), self.count(o)));
            for k in KINDS {
                let n = self.by_kind.get(&(k, o)).copied().unwrap_or(0);
                out.push_str(&format!(" {n:>8}"));
            }
            out.push('\n');
        }
        out.push_str(&format!("finding classes {}\n", self.findings.len()));
        for (class, (n, _)) in &self.findings {
            out.push_str(&format!("  {n:>8}  {class}\n"));
        }
        out
    }
}

/// The last panic's message and place, when [`quiet_panics`] is in force.
static LAST_PANIC: std::sync::Mutex<Option<String>> = std::sync::Mutex::new(None);

/// Replaces the panic hook by one that prints nothing and keeps the
/// message and place for the case's finding. For campaigns; the tests keep
/// the default hook.
pub fn quiet_panics() {
    std::panic::set_hook(Box::new(|info| {
        if let Ok(mut last) = LAST_PANIC.lock() {
            *last = Some(info.to_string());
        }
    }));
}

/// Builds and checks cases against the shipped files, copied into a
/// scratch directory (removed on drop) so a case can replace a part.
pub struct Fuzzer {
    corpus: Vec<(String, String)>,
    scratch: PathBuf,
    /// The `anacomp` binary for command-line cases, and the share of
    /// cases that are command lines (none without a binary).
    binary: Option<(PathBuf, f64)>,
    /// The kinds of case drawn (all if empty).
    kinds: Vec<&'static str>,
}

/// The longest a command-line case may run before it counts as a hang.
pub const CLI_TIMEOUT: std::time::Duration = std::time::Duration::from_secs(120);

/// Distinguishes the scratch directories of fuzzers in one process.
static FUZZERS: AtomicU64 = AtomicU64::new(0);

/// The shipped main boards, parts and sheets by file name.
const MAIN_BOARDS: [&str; 2] = ["fig3_etkin.ron", "airplane.ron"];
const PARTS: [&str; 5] = [
    "fig6_gust.ron",
    "fig6_z_force.ron",
    "fig7_moment.ron",
    "fig8_autopilot.ron",
    "fig9_meters.ron",
];
const SHEETS: [&str; 2] = ["cruise.ron", "landing.ron"];

impl Fuzzer {
    /// Reads the shipped files from `patchboards` and copies them to a
    /// fresh scratch directory.
    pub fn new(patchboards: &Path) -> std::io::Result<Self> {
        let scratch = std::env::temp_dir().join(format!(
            "anacomp-fuzz-{}-{}",
            std::process::id(),
            FUZZERS.fetch_add(1, Ordering::Relaxed)
        ));
        std::fs::create_dir_all(&scratch)?;
        let mut corpus = Vec::new();
        for name in MAIN_BOARDS.iter().chain(&PARTS).chain(&SHEETS) {
            let text = std::fs::read_to_string(patchboards.join(name))?;
            std::fs::write(scratch.join(name), &text)?;
            corpus.push((name.to_string(), text));
        }
        Ok(Self {
            corpus,
            scratch,
            binary: None,
            kinds: Vec::new(),
        })
    }

    /// Command-line cases too: `share` of the cases run `binary` with a
    /// random argument list.
    pub fn with_binary(mut self, binary: &Path, share: f64) -> Self {
        self.binary = Some((binary.to_path_buf(), share));
        self
    }

    /// Only cases of these kinds (`fig3`, `airplane`, `part`, `sheet`,
    /// `random`, `include`, `cli`).
    pub fn only(mut self, kinds: &[&'static str]) -> Self {
        self.kinds = kinds.to_vec();
        self
    }

    /// The kind of the next case.
    fn kind(&self, rng: &mut Rng) -> &'static str {
        if !self.kinds.is_empty() {
            return self.kinds[rng.below(self.kinds.len())];
        }
        if let Some((_, share)) = self.binary
            && rng.chance(share)
        {
            return "cli";
        }
        match rng.below(100) {
            0..20 => "fig3",
            20..45 => "airplane",
            45..60 => "part",
            60..75 => "sheet",
            75..90 => "random",
            _ => "include",
        }
    }

    /// The scratch directory (removed when the fuzzer is dropped; a
    /// campaign that exits without dropping it should remove it).
    pub fn scratch_dir(&self) -> &Path {
        &self.scratch
    }

    fn text(&self, name: &str) -> &str {
        self.corpus
            .iter()
            .find(|(n, _)| n == name)
            .map_or("", |(_, t)| t)
    }

    /// Case `index` of the campaign with `seed`.
    pub fn case(&self, seed: u64, index: u64) -> Case {
        let mut rng = Rng::new(seed ^ index.wrapping_mul(0x9E37_79B9_7F4A_7C15));
        let sheet = *rng.pick(&SHEETS);
        let mut case = Case {
            index,
            kind: "airplane",
            origin: String::new(),
            board_name: "airplane.ron".into(),
            board: self.text("airplane.ron").into(),
            part: None,
            sheet: Some(self.text(sheet).into()),
            overrides: Vec::new(),
            sets: Vec::new(),
            render: rng.chance(1.0 / 32.0),
            argv: None,
        };
        match self.kind(&mut rng) {
            "fig3" => {
                case.kind = "fig3";
                case.board_name = "fig3_etkin.ron".into();
                let (text, how) = self.mutated("fig3_etkin.ron", &mut rng);
                case.board = text;
                case.origin = how;
                case.sheet = rng
                    .chance(0.3)
                    .then(|| random_sheet(&mut rng, &["P_IC", "P_DECAY", "P_DAMP", "P_METER"]));
            }
            "airplane" => {
                let (text, how) = self.mutated("airplane.ron", &mut rng);
                case.board = text;
                case.origin = how;
            }
            "part" => {
                case.kind = "part";
                let part = *rng.pick(&PARTS);
                let (text, how) = self.mutated(part, &mut rng);
                case.part = Some((part.into(), text));
                case.origin = how;
            }
            "sheet" => {
                case.kind = "sheet";
                let sheet = *rng.pick(&SHEETS);
                let (text, how) = self.mutated(sheet, &mut rng);
                case.sheet = Some(text);
                case.origin = how;
            }
            "include" => {
                case.kind = "include";
                let (board, pots) = random_board(&mut rng);
                let (main, part, how) = split_into_part(&board, &mut rng);
                case.board_name = "random.ron".into();
                case.board = main;
                case.part = Some((RANDOM_PART.into(), part));
                case.sheet = rng.chance(0.3).then(|| random_sheet(&mut rng, &pots));
                case.origin = format!("random board with a part: {how}");
            }
            "cli" => {
                case.kind = "cli";
                let (board, _) = random_board(&mut rng);
                case.board_name = "case.ron".into();
                case.board = if rng.chance(0.5) {
                    board
                } else {
                    self.mutated("fig3_etkin.ron", &mut rng).0
                };
                case.sheet = None;
                let argv = random_argv(&mut rng);
                case.origin = format!("anacomp {}", argv.0.join(" "));
                case.argv = Some(argv);
                return case;
            }
            _ => {
                case.kind = "random";
                let (board, pots) = random_board(&mut rng);
                case.board_name = "random.ron".into();
                case.board = board;
                case.sheet = rng.chance(0.4).then(|| random_sheet(&mut rng, &pots));
                case.origin = "random board".into();
            }
        }
        if rng.chance(0.15) {
            let names = pot_names(&case.board);
            for _ in 0..1 + rng.below(3) {
                let name = if names.is_empty() || rng.chance(0.1) {
                    "P_NOPE".to_string()
                } else {
                    rng.pick(&names).clone()
                };
                case.overrides.push((name, rng.value()));
            }
        }
        if rng.chance(0.15) {
            for _ in 0..1 + rng.below(3) {
                let name = *rng.pick(&["K1", "K2", "K3", "K4", "T", "K9"]);
                case.sets.push((name.into(), rng.value()));
            }
        }
        case
    }

    /// A shipped file with one to a few mutations, and what they were.
    fn mutated(&self, name: &str, rng: &mut Rng) -> (String, String) {
        let mut text = self.text(name).to_string();
        let n = match rng.below(100) {
            0..60 => 1,
            60..85 => 2,
            _ => 3 + rng.below(3),
        };
        let mut how = Vec::new();
        for _ in 0..n {
            let other = &self.corpus[rng.below(self.corpus.len())].1;
            how.push(mutate(&mut text, other, rng));
        }
        (text, format!("{name} mutated: {}", how.join(", ")))
    }

    /// Checks one case against the oracle.
    pub fn check(&self, case: &Case) -> Verdict {
        let _part = case
            .part
            .as_ref()
            .map(|(name, text)| ReplacedPart::new(&self.scratch, name, text, self.text(name)));
        let mut findings = Vec::new();
        if let Ok(mut last) = LAST_PANIC.lock() {
            *last = None;
        }
        if let (Some((argv, stdin)), Some((binary, _))) = (&case.argv, &self.binary) {
            let outcome = self.command_line(binary, case, argv, stdin, &mut findings);
            return Verdict { outcome, findings };
        }
        let result = catch_unwind(AssertUnwindSafe(|| self.drive(case, &mut findings)));
        let outcome = match result {
            Ok(outcome) => outcome,
            Err(payload) => {
                let hooked = LAST_PANIC.lock().ok().and_then(|mut l| l.take());
                let message = hooked.unwrap_or_else(|| {
                    payload
                        .downcast_ref::<&str>()
                        .map(|s| s.to_string())
                        .or_else(|| payload.downcast_ref::<String>().cloned())
                        .unwrap_or_else(|| "a panic with no message".into())
                });
                findings.push(Finding::new("panic", message));
                Outcome::Panic
            }
        };
        Verdict { outcome, findings }
    }

    fn drive(&self, case: &Case, findings: &mut Vec<Finding>) -> Outcome {
        let board_path = self.scratch.join(&case.board_name);
        let board = match board::parse_board(&case.board, &board_path) {
            Ok(b) => b,
            Err(p) => {
                expect_placed(&p, "parse error without a location", findings);
                return Outcome::ParseError;
            }
        };
        let sheet = match &case.sheet {
            None => None,
            Some(text) => match board::parse_sheet(text, &self.scratch.join("sheet.ron")) {
                Ok(s) => Some(s),
                Err(p) => {
                    expect_placed(&p, "parse error without a location", findings);
                    return Outcome::ParseError;
                }
            },
        };
        let settings = Settings {
            sheet: sheet.as_ref(),
            overrides: case.overrides.clone(),
            sets: case.sets.clone(),
            profile: None,
            seed: None,
        };
        match compile_and_run(&board, &settings) {
            Err(problems) => compile_error(case, &problems, findings),
            Ok((program, run)) => {
                if run.stats.steps > BUDGET_STEPS + 1 {
                    findings.push(Finding::new(
                        "run past its step budget",
                        format!("{} steps", run.stats.steps),
                    ));
                }
                if run.trace.times.len() > BUDGET_SAMPLES {
                    findings.push(Finding::new(
                        "recorder past its sample budget",
                        format!("{} samples", run.trace.times.len()),
                    ));
                }
                if run.stats.steps >= BUDGET_STEPS {
                    return Outcome::AtBudget;
                }
                read(case, &program, &run, findings)
            }
        }
    }
}

impl Fuzzer {
    /// Runs one command line of the binary in the scratch directory (the
    /// case's board written as `case.ron`), killed past [`CLI_TIMEOUT`].
    /// The oracle: no panic (exit 101), no death by a signal, no hang, an
    /// exit code of the documented ones (0–4) with a message when not 0,
    /// and no `NaN` or `inf` printed by a command that succeeded.
    fn command_line(
        &self,
        binary: &Path,
        case: &Case,
        argv: &[String],
        stdin: &str,
        findings: &mut Vec<Finding>,
    ) -> Outcome {
        use std::io::Write as _;
        use std::process::{Command, Stdio};
        let _ = std::fs::write(self.scratch.join("case.ron"), &case.board);
        let spawned = Command::new(binary)
            .args(argv)
            .current_dir(&self.scratch)
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn();
        let mut child = match spawned {
            Ok(c) => c,
            Err(e) => {
                findings.push(Finding::new("cannot start the binary", e.to_string()));
                return Outcome::Panic;
            }
        };
        let mut input = child.stdin.take();
        let text = stdin.to_string();
        let feeder = std::thread::spawn(move || {
            if let Some(i) = input.as_mut() {
                let _ = i.write_all(text.as_bytes());
            }
        });
        let read = |r: Option<Box<dyn std::io::Read + Send>>| {
            std::thread::spawn(move || {
                let mut bytes = Vec::new();
                if let Some(mut r) = r {
                    let _ = r.read_to_end(&mut bytes);
                }
                String::from_utf8_lossy(&bytes).into_owned()
            })
        };
        let out = read(child.stdout.take().map(|o| Box::new(o) as _));
        let err = read(child.stderr.take().map(|e| Box::new(e) as _));
        let start = std::time::Instant::now();
        let status = loop {
            match child.try_wait() {
                Ok(Some(status)) => break Some(status),
                Ok(None) if start.elapsed() > CLI_TIMEOUT => {
                    let _ = child.kill();
                    let _ = child.wait();
                    break None;
                }
                Ok(None) => std::thread::sleep(std::time::Duration::from_millis(5)),
                Err(_) => break None,
            }
        };
        let _ = feeder.join();
        let (out, err) = (
            out.join().unwrap_or_default(),
            err.join().unwrap_or_default(),
        );
        let Some(status) = status else {
            findings.push(Finding::new(
                "hang",
                format!("no exit within {} s", CLI_TIMEOUT.as_secs()),
            ));
            return Outcome::Panic;
        };
        cli_verdict(status, &out, &err, findings)
    }
}

/// The oracle's verdict on a command line that ended.
fn cli_verdict(
    status: std::process::ExitStatus,
    out: &str,
    err: &str,
    findings: &mut Vec<Finding>,
) -> Outcome {
    let first_error = || err.lines().next().unwrap_or("").to_string();
    let Some(code) = status.code() else {
        findings.push(Finding::new("killed by a signal", format!("{status}")));
        return Outcome::Panic;
    };
    if code == 101 || err.contains("panicked at") {
        let at = err.lines().find(|l| l.contains("panicked")).unwrap_or("");
        findings.push(Finding::new("panic", at.to_string()));
        return Outcome::Panic;
    }
    let non_finite = out
        .split(|c: char| !(c.is_ascii_alphanumeric() || c == '-'))
        .find(|w| matches!(*w, "NaN" | "inf" | "-inf"));
    match code {
        0 => {
            if let Some(w) = non_finite {
                findings.push(Finding::new("non-finite number printed", w.to_string()));
            }
            Outcome::CliRan
        }
        1 | 2 => {
            if !err.contains("error") {
                findings.push(Finding::new("refusal without a message", first_error()));
            }
            Outcome::CliRefused
        }
        3 | 4 => Outcome::CliRunFailed,
        _ => {
            findings.push(Finding::new("undocumented exit code", format!("{code}")));
            Outcome::CliRefused
        }
    }
}

impl Drop for Fuzzer {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.scratch);
    }
}

/// A part file replaced for one case; the shipped text is put back on drop
/// (also after a panic).
struct ReplacedPart {
    path: PathBuf,
    original: String,
}

impl ReplacedPart {
    fn new(dir: &Path, name: &str, text: &str, original: &str) -> Self {
        let path = dir.join(name);
        // A failed write leaves the shipped part: the case is still a case.
        let _ = std::fs::write(&path, text);
        Self {
            path,
            original: original.to_string(),
        }
    }
}

impl Drop for ReplacedPart {
    fn drop(&mut self) {
        let _ = std::fs::write(&self.path, &self.original);
    }
}

/// The only calls into the compiler and the engine: compile, then run
/// within the case's budget.
fn compile_and_run(board: &LoadedBoard, settings: &Settings) -> Result<(Compiled, Run), Problems> {
    let program = compiler::compile(board, settings)?;
    let run = engine::run_with(&program, &budget(&program));
    Ok((program, run))
}

/// The board's own request, within the case's step and recorder budgets.
pub fn budget(program: &Program) -> RunRequest {
    let mut request = RunRequest::new(program);
    request.options.max_steps = request.options.max_steps.min(BUDGET_STEPS);
    request.max_samples = BUDGET_SAMPLES;
    request
}

/// Records a finding if an error about a file has no line:column.
fn expect_placed(p: &Problem, kind: &str, findings: &mut Vec<Finding>) {
    let shown = p.to_string();
    if shown.is_empty() {
        findings.push(Finding::new("error displays as nothing", p.message.clone()));
    }
    if p.line_col.is_none() {
        findings.push(Finding::new(kind, p.message.clone()));
    }
}

/// Classifies a compile error: every problem from a file must be placed.
/// A problem about a `--pot` or `--set` name comes from the command line
/// and needs no place.
fn compile_error(case: &Case, problems: &Problems, findings: &mut Vec<Finding>) -> Outcome {
    if problems.to_string().is_empty() {
        findings.push(Finding::new("error displays as nothing", String::new()));
    }
    let from_command_line = |p: &Problem| {
        case.overrides
            .iter()
            .chain(&case.sets)
            .any(|(name, _)| p.component.as_deref() == Some(name) || p.message.contains(name))
    };
    let mut placed = true;
    for p in &problems.0 {
        if p.line_col.is_none() && !from_command_line(p) {
            placed = false;
            findings.push(Finding::new(
                "compile error without a location",
                p.message.clone(),
            ));
        }
    }
    if placed {
        Outcome::CompileErrorLocated
    } else {
        Outcome::CompileErrorUnlocated
    }
}

/// Reads a run as the CLI and the studies do, checking every number.
fn read(case: &Case, p: &Compiled, run: &Run, findings: &mut Vec<Finding>) -> Outcome {
    let mut bad = |what: &str, v: f64| {
        findings.push(Finding::new("non-finite number", format!("{what} = {v}")));
    };
    for &v in &run.meters {
        if !v.is_finite() {
            bad("meter volts", v);
        }
    }
    if let Stop::Diverged { value, .. } = run.stop
        && !value.is_finite()
    {
        bad("diverged: last finite value", value);
    }
    for o in &run.overloads {
        if !o.peak.is_finite() {
            bad("overload peak", o.peak);
        }
    }
    for (name, _, v) in bookkeeping::initial_values(p) {
        if !v.is_finite() {
            bad(&format!("value at 0+ of {name}"), v);
        }
    }
    let readings = bookkeeping::readings(p, &run.meters);
    let squares: Vec<f64> = readings
        .iter()
        .map(|r| r.integral_square.unwrap_or(f64::NAN))
        .collect();
    let machine = bookkeeping::machine_readings(p, &squares);
    let criteria = bookkeeping::criteria(p, &machine, &squares);
    if run.is_valid() {
        for ((r, &sq), &m) in readings.iter().zip(&squares).zip(&machine) {
            if r.integral_square.is_some() && !(sq.is_finite() && m.is_finite()) {
                bad(
                    &format!("valid reading of {}: ∫y² dt = {sq}, ∫e² dτ", r.meter),
                    m,
                );
            }
        }
        let all_read = readings.iter().all(|r| r.integral_square.is_some());
        let why = if all_read {
            "every meter read"
        } else {
            "some meter without a reading"
        };
        for c in &criteria {
            for (what, v) in [("machine", c.machine), ("physical", c.physical)] {
                // NaN is how a criterion says "no reading", allowed only
                // when a meter it weighs has none.
                if !v.is_finite() && (all_read || !v.is_nan()) {
                    // Grouped by the reason, not by the criterion's name.
                    findings.push(Finding {
                        class: format!("non-finite number: criterion, {why} = {v}"),
                        detail: format!("criterion {} ({what}), {why} = {v}", c.name),
                    });
                }
            }
        }
    }
    if case.render {
        let chart = render::trace_chart(p, &run.trace, format!("case {}", case.index));
        if let Err(e) = render::render_png(&chart) {
            findings.push(Finding::new("render failed", e.to_string()));
        }
        let _ = render::trace_csv(p, &run.trace, None);
    }
    match run.stop {
        Stop::Diverged { .. } => Outcome::Diverged,
        _ if !run.overloads.is_empty() => Outcome::Overloaded,
        Stop::Settled { .. } => Outcome::Settled,
        Stop::TimeLimit { .. } => Outcome::NotSettled,
    }
}

/// A message with names (in backticks or quotes) and numbers taken out, so
/// messages of one kind group together.
fn normalize(message: &str) -> String {
    let first = message.lines().next().unwrap_or("");
    let mut out = String::new();
    let mut quote = None;
    for c in first.chars() {
        match quote {
            Some(q) => {
                if c == q {
                    out.push(c);
                    quote = None;
                }
            }
            None if c == '`' || c == '"' => {
                out.push(c);
                out.push('_');
                quote = Some(c);
            }
            None if c.is_ascii_digit() => {
                if !out.ends_with('N') {
                    out.push('N');
                }
            }
            None => out.push(c),
        }
    }
    // "N.N", "Ne-N", "NeN" and "-N" are each one number.
    for (from, to) in [("N.N", "N"), ("Ne-N", "N"), ("NeN", "N"), ("-N", "N")] {
        while out.contains(from) {
            out = out.replace(from, to);
        }
    }
    out.chars().take(120).collect()
}

/// Names of the pots a board's text declares.
fn pot_names(text: &str) -> Vec<String> {
    text.match_indices("Pot(name: \"")
        .filter_map(|(i, m)| {
            let rest = &text[i + m.len()..];
            rest.find('"').map(|end| rest[..end].to_string())
        })
        .collect()
}

/// A small, fast, seedable generator (SplitMix64).
struct Rng(u64);

/// Numbers that break things: zero, signs, subnormals, the ends of f64 and
/// of the integers, and what RON reads as infinities and NaN.
const EXTREMES: [&str; 38] = [
    "0",
    "0.0",
    "-0.0",
    "-1",
    "-1.0",
    "1",
    "1.0",
    "10",
    "1.0000001",
    "0.99999999",
    "2.0",
    "1e-320",
    "5e-324",
    "1e-300",
    "1e-9",
    "1e300",
    "1e308",
    "1.8e308",
    "-1e308",
    "1e999",
    "inf",
    "-inf",
    "NaN",
    "nan",
    "4294967295",
    "4294967296",
    "18446744073709551616",
    "99999999999999999999999",
    "-9223372036854775809",
    "1e",
    "+inf",
    "-NaN",
    "infinity",
    "1e+400",
    ".5",
    "5.",
    "0x10",
    "1_000",
];

impl Rng {
    fn new(seed: u64) -> Self {
        Self(seed)
    }

    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in `0..n` (`n > 0`).
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }

    /// Uniform in `[0, 1)`.
    fn unit(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }

    fn chance(&mut self, p: f64) -> bool {
        self.unit() < p
    }

    fn pick<'a, T>(&mut self, items: &'a [T]) -> &'a T {
        &items[self.below(items.len())]
    }

    /// A number as RON text: an extreme, a plain value, or a random one over
    /// the whole range of f64.
    fn number(&mut self) -> String {
        match self.below(3) {
            0 => (*self.pick(&EXTREMES)).to_string(),
            1 => format!("{}", (self.unit() * 20.0 - 10.0) as f32),
            _ => {
                let sign = if self.chance(0.5) { "-" } else { "" };
                let exp = self.below(660) as i32 - 330;
                format!("{sign}{}e{exp}", 1.0 + 9.0 * self.unit())
            }
        }
    }

    /// A value for a `--pot` or `--set`, extreme or ordinary.
    fn value(&mut self) -> f64 {
        match self.below(4) {
            0 => [
                0.0,
                -1.0,
                1.5,
                f64::NAN,
                f64::INFINITY,
                f64::NEG_INFINITY,
                1e-320,
                1e308,
                -0.0,
                f64::MIN_POSITIVE,
            ][self.below(10)],
            1 => self.unit(),
            2 => self.unit() * 6000.0 - 1000.0,
            _ => {
                let exp = self.below(600) as i32 - 300;
                10f64.powi(exp) * (self.unit() - 0.5)
            }
        }
    }

    /// A setting in 0…1, or with probability `faults` any number.
    fn setting(&mut self, faults: f64) -> String {
        if self.chance(faults) {
            self.number()
        } else {
            format!("{:.4}", self.unit())
        }
    }

    /// One of `usual`, or with probability `faults` one of `odd` or (if
    /// `odd` is empty) any number.
    fn usual_or(&mut self, faults: f64, usual: &[&str], odd: &[&str]) -> String {
        if !self.chance(faults) {
            (*self.pick(usual)).to_string()
        } else if odd.is_empty() {
            self.number()
        } else {
            (*self.pick(odd)).to_string()
        }
    }
}

/// A token of RON text: its byte range and kind.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Tok {
    Number,
    Str,
    Ident,
    Punct,
}

/// The tokens of `text` (comments and white space left out), as byte ranges.
fn tokens(text: &str) -> Vec<(usize, usize, Tok)> {
    let b = text.as_bytes();
    let mut out = Vec::new();
    let mut i = 0;
    while i < b.len() {
        let c = b[i];
        let start = i;
        if c == b'/' && b.get(i + 1) == Some(&b'/') {
            while i < b.len() && b[i] != b'\n' {
                i += 1;
            }
            continue;
        }
        if c.is_ascii_whitespace() {
            i += 1;
            continue;
        }
        let starts_number = c.is_ascii_digit()
            || (matches!(c, b'-' | b'+' | b'.') && b.get(i + 1).is_some_and(u8::is_ascii_digit));
        let kind = if c == b'"' {
            i += 1;
            while i < b.len() && b[i] != b'"' {
                i += if b[i] == b'\\' { 2 } else { 1 };
            }
            i = (i + 1).min(b.len());
            Tok::Str
        } else if starts_number {
            i += 1;
            while i < b.len()
                && (b[i].is_ascii_alphanumeric()
                    || b[i] == b'.'
                    || b[i] == b'_'
                    || (matches!(b[i], b'-' | b'+') && matches!(b[i - 1], b'e' | b'E')))
            {
                i += 1;
            }
            Tok::Number
        } else if c.is_ascii_alphabetic() || c == b'_' {
            while i < b.len() && (b[i].is_ascii_alphanumeric() || b[i] == b'_') {
                i += 1;
            }
            Tok::Ident
        } else {
            // One character (UTF-8 aware).
            i += text[i..].chars().next().map_or(1, char::len_utf8);
            Tok::Punct
        };
        out.push((start, i, kind));
    }
    out
}

/// Strings that are odd as names, units, paths or includes.
const ODD_STRINGS: [&str; 14] = [
    "",
    " ",
    "X.in",
    "X.in99",
    "a.b.c",
    "K=1",
    "µ/s²",
    "/dev/zero",
    ".",
    "nowhere.ron",
    "cruise.ron",
    "airplane.ron",
    "fig6_z_force.ron",
    "\\u{0}",
];

/// Identifiers a mutation may put in place of another.
const IDENTS: [&str; 18] = [
    "Pot",
    "Squarer",
    "Integrator",
    "Summer",
    "Inverter",
    "Reference",
    "Plus",
    "Minus",
    "Wired",
    "Zero",
    "Volts",
    "Some",
    "None",
    "Reciprocal",
    "Proportional",
    "true",
    "Board",
    "PotSheet",
];

/// Applies one random mutation to `text` (`other` is a file to splice
/// lines from) and says what it was: at the level of characters, tokens
/// (numbers, strings, identifiers, punctuation) or lines.
fn mutate(text: &mut String, other: &str, rng: &mut Rng) -> String {
    let toks = tokens(text);
    if toks.is_empty() {
        return "nothing left to mutate".into();
    }
    let of = |kind: Tok| -> Vec<(usize, usize)> {
        toks.iter()
            .filter(|t| t.2 == kind)
            .map(|t| (t.0, t.1))
            .collect()
    };
    let lines: Vec<(usize, usize)> = line_spans(text);
    let replace = |text: &mut String, (s, e): (usize, usize), with: &str| {
        text.replace_range(s..e, with);
    };
    const WEIGHTED: [u8; 24] = [
        0, 0, 0, 0, 0, 1, 3, 3, 4, 4, 5, 6, 7, 7, 8, 8, 9, 10, 11, 12, 13, 14, 15, 16,
    ];
    match WEIGHTED[rng.below(WEIGHTED.len())] {
        0 => {
            let nums = of(Tok::Number);
            if nums.is_empty() {
                return "no number".into();
            }
            let at = *rng.pick(&nums);
            let with = rng.number();
            replace(text, at, &with);
            format!("number → {with}")
        }
        1 => {
            let nums = of(Tok::Number);
            if nums.is_empty() {
                return "no number".into();
            }
            let (s, e) = *rng.pick(&nums);
            let with = text[s..e].to_string();
            let at = *rng.pick(&nums);
            replace(text, at, &with);
            format!("number → {with} (copied)")
        }
        3 => {
            let l = *rng.pick(&lines);
            replace(text, l, "");
            "delete a line".into()
        }
        4 => {
            let (s, e) = *rng.pick(&lines);
            let line = text[s..e].to_string();
            let at = rng.pick(&lines).0;
            text.insert_str(at, &line);
            "duplicate a line".into()
        }
        5 => {
            let (s, e, _) = *rng.pick(&toks);
            replace(text, (s, e), "");
            "delete a token".into()
        }
        6 => {
            let (s, e, _) = *rng.pick(&toks);
            let tok = text[s..e].to_string();
            text.insert_str(e, &format!(" {tok}"));
            "duplicate a token".into()
        }
        7 => {
            let strs = of(Tok::Str);
            if strs.len() < 2 {
                return "no strings".into();
            }
            let (a, b) = (*rng.pick(&strs), *rng.pick(&strs));
            let (first, second) = if a.0 <= b.0 { (a, b) } else { (b, a) };
            if first == second {
                return "swap a string with itself".into();
            }
            let (x, y) = (
                text[first.0..first.1].to_string(),
                text[second.0..second.1].to_string(),
            );
            replace(text, second, &x);
            replace(text, first, &y);
            format!("swap {x} and {y}")
        }
        8 => {
            let strs = of(Tok::Str);
            if strs.is_empty() {
                return "no strings".into();
            }
            let (s, e) = *rng.pick(&strs);
            let with = text[s..e].to_string();
            let at = *rng.pick(&strs);
            replace(text, at, &with);
            format!("string → {with}")
        }
        9 => {
            let strs = of(Tok::Str);
            if strs.is_empty() {
                return "no strings".into();
            }
            let at = *rng.pick(&strs);
            let with = if rng.chance(0.05) {
                "u".repeat(10_000)
            } else {
                (*rng.pick(&ODD_STRINGS)).to_string()
            };
            replace(text, at, &format!("\"{with}\""));
            format!("string → {:?}", with.chars().take(20).collect::<String>())
        }
        10 => {
            let ids = of(Tok::Ident);
            if ids.is_empty() {
                return "no identifiers".into();
            }
            let at = *rng.pick(&ids);
            let with = *rng.pick(&IDENTS);
            replace(text, at, with);
            format!("identifier → {with}")
        }
        11 => {
            let (s, _, _) = *rng.pick(&toks);
            text.truncate(s);
            "truncate".into()
        }
        12 => {
            let (s, _, _) = *rng.pick(&toks);
            let with = *rng.pick(&["(", ")", "[", "]", "{", "}", ",", ":", "\"", "//"]);
            text.insert_str(s, with);
            format!("insert {with}")
        }
        13 => {
            let other_lines = line_spans(other);
            let (s, e) = *rng.pick(&other_lines);
            let at = rng.pick(&lines).0;
            text.insert_str(at, &other[s..e]);
            "splice a line of another file".into()
        }
        15 => {
            let at = char_boundary(text, rng.below(text.len() + 1));
            let c = *rng.pick(&[
                '\0', '\u{7f}', '\r', '\t', '\u{feff}', 'é', '€', '"', '\\', '9',
            ]);
            text.insert(at, c);
            format!("insert {c:?}")
        }
        16 => {
            let at = char_boundary(text, rng.below(text.len().max(1)));
            if at < text.len() {
                text.remove(at);
            }
            "delete a character".into()
        }
        _ => {
            if lines.len() < 2 {
                return "one line".into();
            }
            let k = rng.below(lines.len() - 1);
            let (a, b) = (lines[k], lines[k + 1]);
            let joined = format!("{}{}", &text[b.0..b.1], &text[a.0..a.1]);
            replace(text, (a.0, b.1), &joined);
            "swap two lines".into()
        }
    }
}

/// The nearest character boundary of `text` at or before byte `at`.
fn char_boundary(text: &str, at: usize) -> usize {
    (0..=at.min(text.len()))
        .rev()
        .find(|&i| text.is_char_boundary(i))
        .unwrap_or(0)
}

/// Byte ranges of the lines of `text`, each with its newline.
fn line_spans(text: &str) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    let mut start = 0;
    for (i, c) in text.char_indices() {
        if c == '\n' {
            out.push((start, i + 1));
            start = i + 1;
        }
    }
    if start < text.len() || out.is_empty() {
        out.push((start, text.len()));
    }
    out
}

/// A small random board as RON text, and the names of its pots. Most
/// boards are clean (every value usual, every jack wired once); the rest
/// have each choice go wrong with a small probability.
fn random_board(rng: &mut Rng) -> (String, Vec<String>) {
    let faults = if rng.chance(0.6) { 0.0 } else { 0.1 };
    let gains = |rng: &mut Rng| -> String {
        let g: Vec<String> = (0..1 + rng.below(3))
            .map(|_| rng.usual_or(faults, &["1", "1", "10"], &["0", "5", "4294967295"]))
            .collect();
        format!("[{}]", g.join(", "))
    };
    // (name, spec, input jacks)
    let mut comps: Vec<(String, String, Vec<String>)> = vec![
        (
            "RP".into(),
            "Reference(name: \"RP\", polarity: Plus)".into(),
            vec![],
        ),
        (
            "RM".into(),
            "Reference(name: \"RM\", polarity: Minus)".into(),
            vec![],
        ),
    ];
    let mut pots = Vec::new();
    let mut amplifiers = Vec::new();
    let jacks_of = |g: &str| -> Vec<String> {
        (1..=g.matches(',').count() + 1)
            .map(|j| format!("in{j}"))
            .collect()
    };
    for k in 0..1 + rng.below(4) {
        let name = format!("I{k}");
        let g = gains(rng);
        let mut jacks = jacks_of(&g);
        let ic = match rng.below(10) {
            0..6 => "Zero".to_string(),
            6..9 => format!(
                "Volts({})",
                if rng.chance(faults) {
                    rng.number()
                } else {
                    format!("{:.1}", rng.unit() * 100.0 - 50.0)
                }
            ),
            _ => {
                jacks.push("ic".into());
                "Wired".to_string()
            }
        };
        comps.push((
            name.clone(),
            format!("Integrator(name: \"{name}\", inputs: {g}, ic: {ic})"),
            jacks,
        ));
        amplifiers.push(name);
    }
    for k in 0..rng.below(3) {
        let name = format!("S{k}");
        let g = gains(rng);
        let jacks = jacks_of(&g);
        comps.push((
            name.clone(),
            format!("Summer(name: \"{name}\", inputs: {g})"),
            jacks,
        ));
        amplifiers.push(name);
    }
    for (prefix, kind, n) in [
        ("N", "Inverter", rng.below(3)),
        ("P", "Pot", 1 + rng.below(5)),
        ("Q", "Squarer", rng.below(2)),
    ] {
        for k in 0..n {
            let name = format!("{prefix}{k}");
            comps.push((
                name.clone(),
                format!("{kind}(name: \"{name}\")"),
                vec!["in".into()],
            ));
            if kind == "Pot" {
                pots.push(name);
            } else {
                amplifiers.push(name);
            }
        }
    }
    // The other kinds, a few per board (most boards none).
    if rng.chance(0.5) {
        for k in 0..1 + rng.below(4) {
            let name = format!("X{k}");
            let (spec, jacks, amplifier) = other_kind(rng, &name, faults);
            if amplifier {
                amplifiers.push(name.clone());
            }
            comps.push((name, spec, jacks));
        }
    }
    let sources: Vec<String> = comps.iter().map(|c| c.0.clone()).collect();
    let mut wires = Vec::new();
    for (name, _, jacks) in &comps {
        for jack in jacks {
            if rng.chance(faults / 4.0) {
                continue;
            }
            // A wired IC comes from the reference (through a pot, which is
            // then fed from anywhere: sometimes not the reference).
            let from = if jack == "ic" {
                (*rng.pick(&["RP", "RM"])).to_string()
            } else if rng.chance(faults / 10.0) {
                "NOPE".into()
            } else {
                rng.pick(&sources).clone()
            };
            wires.push(format!("(\"{from}\", \"{name}.{jack}\")"));
            if rng.chance(faults / 4.0) {
                wires.push(format!("(\"{}\", \"{name}.{jack}\")", rng.pick(&sources)));
            }
        }
    }
    let mut variables = Vec::new();
    let mut metered = amplifiers[0].clone();
    for k in 0..1 + rng.below(3) {
        let at = rng.pick(&amplifiers).clone();
        if k == 0 {
            metered = at.clone();
        }
        let vpu = rng.usual_or(faults, &["1.0", "5.0", "10.0", "50.0", "-5.0"], &[]);
        let unit = *rng.pick(&["", "m", "rad/s", "g"]);
        variables.push(format!(
            "(name: \"v{k}\", unit: \"{unit}\", at: \"{at}\", volts_per_unit: {vpu})"
        ));
    }
    let mut meters = Vec::new();
    if rng.chance(0.8) {
        comps.push(("MQ".into(), "Squarer(name: \"MQ\")".into(), vec![]));
        comps.push((
            "MI".into(),
            "Integrator(name: \"MI\", inputs: [1])".into(),
            vec![],
        ));
        // Usually from the metered variable; sometimes from anywhere.
        let from = if rng.chance(0.1) {
            rng.pick(&sources).clone()
        } else {
            metered
        };
        wires.push(format!("(\"{from}\", \"MQ.in\")"));
        if rng.chance(0.5) {
            comps.push(("MP".into(), "Pot(name: \"MP\")".into(), vec![]));
            pots.push("MP".into());
            wires.push("(\"MQ\", \"MP.in\")".into());
            wires.push("(\"MP\", \"MI.in1\")".into());
        } else {
            wires.push("(\"MQ\", \"MI.in1\")".into());
        }
        meters.push("(name: \"m\", integrator: \"MI\")".to_string());
    }
    let mut pot_values = Vec::new();
    for p in &pots {
        if !rng.chance(faults / 2.0) {
            pot_values.push(format!("\"{p}\": {}", rng.setting(faults)));
        }
    }
    let recorder: Vec<String> = (0..rng.below(4))
        .map(|_| format!("\"{}\"", rng.pick(&sources)))
        .collect();
    let parameters = if rng.chance(0.3) {
        let law = *rng.pick(&["Proportional", "Reciprocal"]);
        let negative = if rng.chance(0.3) {
            format!("negative_pot: Some(\"{}\"), ", rng.pick(&pots))
        } else {
            String::new()
        };
        format!(
            "(name: \"K1\", unit: \"u\", pot: \"{}\", {negative}law: {law}, value: {}, pot_per_unit: {})",
            rng.pick(&pots),
            rng.usual_or(faults, &["0.0", "0.5", "2.0", "-0.5"], &[]),
            rng.usual_or(faults, &["0.1", "0.5", "1.0"], &[]),
        )
    } else {
        String::new()
    };
    let machine = format!(
        "(reference: {}, step: {}, max_time: {}, settle_tolerance: {}, settle_window: {}, record_interval: {})",
        rng.usual_or(faults, &["100.0"], &[]),
        rng.usual_or(faults, &["0.01", "0.02", "0.05", "0.1"], &[]),
        rng.usual_or(faults, &["5.0", "10.0", "50.0", "100.0"], &[]),
        rng.usual_or(faults, &["1e-10", "1e-6", "1e-3"], &[]),
        rng.usual_or(faults, &["0.5", "1.0", "5.0", "10.0"], &[]),
        rng.usual_or(faults, &["0.1", "0.5", "1.0"], &[]),
    );
    let time = format!(
        "(problem_per_macsec: {}, problem_unit: \"s\", real_seconds_per_macsec: {})",
        rng.usual_or(faults, &["1.0", "10.0", "0.1"], &[]),
        rng.usual_or(faults, &["1.0"], &[]),
    );
    let specs: Vec<&str> = comps.iter().map(|c| c.1.as_str()).collect();
    let board = format!(
        "Board(\n    title: \"random\",\n    machine: {machine},\n    time: {time},\n    components: [\n        {}\n    ],\n    wires: [\n        {}\n    ],\n    pots: {{ {} }},\n    variables: [{}],\n    recorder: [{}],\n    meters: [{}],\n    parameters: [{parameters}],\n)\n",
        specs.join(",\n        "),
        wires.join(",\n        "),
        pot_values.join(", "),
        variables.join(", "),
        recorder.join(", "),
        meters.join(", "),
    );
    (board, pots)
}

/// A random pot sheet over the given pots, meter `m` and variable `v0`.
fn random_sheet(rng: &mut Rng, pots: &[impl AsRef<str>]) -> String {
    let faults = if rng.chance(0.6) { 0.0 } else { 0.2 };
    let mut settings = Vec::new();
    for p in pots {
        if rng.chance(0.5) {
            settings.push(format!("\"{}\": {}", p.as_ref(), rng.setting(faults)));
        }
    }
    let mut sections = vec![format!("pots: {{ {} }}", settings.join(", "))];
    if rng.chance(0.3) {
        let v = rng.usual_or(faults, &["1.0", "5.0", "-10.0"], &[]);
        sections.push(format!("scales: {{ \"v0\": {v} }}"));
    }
    if rng.chance(0.3) {
        sections.push(format!(
            "parameters: {{ \"K1\": (value: {}, pot_per_unit: {}) }}",
            rng.usual_or(faults, &["0.0", "0.5", "-0.5", "3.0"], &[]),
            rng.usual_or(faults, &["0.1", "0.5"], &[]),
        ));
    }
    if rng.chance(0.2) {
        sections.push(format!(
            "search: {{ \"K1\": ({}, {}) }}",
            rng.usual_or(faults, &["-1.0", "0.0"], &[]),
            rng.usual_or(faults, &["1.0", "2.0"], &[]),
        ));
    }
    if rng.chance(0.2) {
        sections.push(format!(
            "time: (problem_per_macsec: {}, problem_unit: \"s\", real_seconds_per_macsec: 1.0)",
            rng.usual_or(faults, &["1.0", "10.0"], &[]),
        ));
    }
    if rng.chance(0.4) {
        let meter = rng.usual_or(faults, &["m", "x2"], &["nope"]);
        sections.push(format!(
            "criteria: [(name: \"R\", source: \"fuzz\", machine_weights: {{ \"{meter}\": {} }}, physical_weights: {{ \"{meter}\": {} }})]",
            rng.setting(faults),
            rng.setting(faults),
        ));
    }
    format!(
        "PotSheet(\n    title: \"random\",\n    {},\n)\n",
        sections.join(",\n    ")
    )
}

/// The file name of an `include` case's part (in the scratch directory).
const RANDOM_PART: &str = "rpart.ron";

/// A random board's text split in two: some of its components (and the
/// wires into them) moved into a part file that the board includes; the
/// include list sometimes names the part twice, a file that is not there,
/// a device, a shipped part, or more entries than a board may have.
fn split_into_part(board: &str, rng: &mut Rng) -> (String, String, String) {
    let section = |text: &str, key: &str| -> Option<(usize, usize)> {
        let start = text.find(&format!("    {key}: [\n"))? + key.len() + 8;
        let end = start + text[start..].find("\n    ],")?;
        Some((start, end))
    };
    let (Some((cs, ce)), Some((ws, we))) = (section(board, "components"), section(board, "wires"))
    else {
        return (board.to_string(), String::new(), "nothing to split".into());
    };
    let comps: Vec<&str> = board[cs..ce].split(",\n").map(str::trim).collect();
    let wires: Vec<&str> = board[ws..we].split(",\n").map(str::trim).collect();
    let (mut kept, mut moved) = (Vec::new(), Vec::new());
    for c in comps.iter().filter(|c| !c.is_empty()) {
        if rng.chance(0.4) {
            moved.push(*c)
        } else {
            kept.push(*c)
        }
    }
    let name_of = |c: &str| c.split('"').nth(1).unwrap_or("").to_string();
    let moved_names: Vec<String> = moved.iter().map(|c| name_of(c)).collect();
    let (mut kept_wires, mut moved_wires) = (Vec::new(), Vec::new());
    for w in wires.iter().filter(|w| !w.is_empty()) {
        let to = w.split('"').nth(3).unwrap_or("");
        let owner = to.split('.').next().unwrap_or("");
        if moved_names.iter().any(|n| n == owner) {
            moved_wires.push(*w)
        } else {
            kept_wires.push(*w)
        }
    }
    let part = format!(
        "Board(\n    title: \"random part\",\n    components: [\n        {}\n    ],\n    wires: [\n        {}\n    ],\n)\n",
        moved.join(",\n        "),
        moved_wires.join(",\n        ")
    );
    let quoted = |n: &str| format!("\"{n}\"");
    let (list, how) = match rng.below(20) {
        0 => (vec![quoted(RANDOM_PART); 2], "included twice"),
        1 => (vec![quoted("nowhere.ron")], "a missing part"),
        2 => (vec![quoted("/dev/zero")], "a device"),
        3 => (
            vec![quoted(RANDOM_PART), quoted("fig6_gust.ron")],
            "and a shipped part",
        ),
        4 => (vec![quoted(RANDOM_PART); 101], "101 entries"),
        5 => (vec![quoted("random.ron")], "itself"),
        _ => (vec![quoted(RANDOM_PART)], "one part"),
    };
    let main = format!(
        "{}{}{}{}",
        &board[..cs],
        kept.join(",\n        "),
        &board[ce..ws],
        kept_wires.join(",\n        ")
    ) + &board[we..];
    let main = main.replacen(
        "    title: \"random\",\n",
        &format!(
            "    title: \"random\",\n    include: [{}],\n",
            list.join(", ")
        ),
        1,
    );
    (
        main,
        part,
        format!("{} of {} components moved, {how}", moved.len(), comps.len()),
    )
}

/// The subcommands a command-line case draws from (`reproduce`, `gusts`
/// and `optimize` take minutes; `run --watch`, `console` on a terminal and
/// `scope` wait for a person; a made-up one and none are refused).
const SUBCOMMANDS: [&str; 14] = [
    "run",
    "run",
    "run",
    "show",
    "check",
    "diagram",
    "sweep",
    "transient",
    "bode",
    "scale",
    "console",
    "turbulence",
    "man",
    "frobnicate",
];

/// Boards a command line may name (in the scratch directory).
const CLI_BOARDS: [&str; 7] = [
    "case.ron",
    "case.ron",
    "fig3_etkin.ron",
    "airplane.ron",
    "fig6_gust.ron",
    "nowhere.ron",
    "/dev/null",
];

/// A random command line: a subcommand, a board, and flags with values
/// ordinary, extreme or nonsense; for `console`, a script on stdin.
fn random_argv(rng: &mut Rng) -> (Vec<String>, String) {
    let sub = *rng.pick(&SUBCOMMANDS);
    let mut argv = vec![sub.to_string()];
    if sub != "man" {
        argv.push((*rng.pick(&CLI_BOARDS)).to_string());
    }
    let value = |rng: &mut Rng| -> String {
        match rng.below(4) {
            0 => rng.number(),
            1 => format!("{}", rng.below(1000)),
            2 => (*rng.pick(&ODD_STRINGS)).to_string(),
            _ => format!("{:.3}", rng.unit()),
        }
    };
    for _ in 0..rng.below(6) {
        let flag = *rng.pick(&CLI_FLAGS);
        argv.push(flag.to_string());
        let v = match flag {
            "--pots" => {
                (*rng.pick(&["cruise.ron", "landing.ron", "nowhere.ron", "case.ron"])).to_string()
            }
            "--pot" => format!(
                "{}={}",
                rng.pick(&["P_METER", "P_K3", "P0", "NOPE"]),
                value(rng)
            ),
            "--set" => format!("{}={}", rng.pick(&["K1", "K3", "T", "K9"]), value(rng)),
            "--vary" => {
                // Mostly a few points (a sweep of thousands of runs is
                // work, not a hang); sometimes any range.
                let name = *rng.pick(&["K3", "K1", "P_METER"]);
                if rng.chance(0.2) {
                    format!("{name}={}:{}:{}", value(rng), value(rng), value(rng))
                } else {
                    let from = rng.below(10);
                    let step = *rng.pick(&["1", "0.5", "2"]);
                    format!("{name}={from}:{}:{step}", from + rng.below(5))
                }
            }
            "--machine" => (*rng.pick(&["ideal", "1960", "1961"])).to_string(),
            "--from" | "--to" => (*rng.pick(&["G", "I0", "X.in1", "NOPE", "S0"])).to_string(),
            "--omega" | "--xy" => format!("{}:{}", value(rng), value(rng)),
            "--measure" => format!(
                "{}({})",
                rng.pick(&["peak", "rms", "cross", "at"]),
                rng.pick(&["x", "I0", "M"])
            ),
            "--units" => (*rng.pick(&["volts", "physical", "furlongs"])).to_string(),
            "--time-axis" => (*rng.pick(&["machine", "problem", "real", "sideways"])).to_string(),
            "--name" => (*rng.pick(&["n", "../up", ".hidden", "a/b", "ok_name"])).to_string(),
            "--out" => (*rng.pick(&["out", "out/sub", "case.ron", "/dev/null"])).to_string(),
            "--json" | "--csv" | "--no-plot" | "--explain" | "--step-check" | "--loaded"
            | "--force" => continue,
            _ => value(rng),
        };
        argv.push(v);
    }
    if matches!(sub, "run" | "check" | "transient") && rng.chance(0.7) {
        argv.push("--no-plot".into());
    }
    if sub == "turbulence" {
        // Within a quick study: the work limit refuses the rest.
        argv.extend(["--max-work".into(), "2000000".into()]);
    }
    let out_given = argv.iter().any(|a| a == "--out");
    if !out_given && sub != "man" && sub != "frobnicate" {
        argv.extend(["--out".into(), "out".into()]);
    }
    let stdin = if sub == "console" {
        (0..rng.below(6))
            .map(|_| {
                let line = *rng.pick(&CONSOLE_LINES);
                line.replace("V", &value(rng))
            })
            .collect::<Vec<_>>()
            .join("\n")
    } else {
        String::new()
    };
    (argv, stdin)
}

/// Flags of the commands (each command refuses the ones it has not).
const CLI_FLAGS: [&str; 32] = [
    "--pots",
    "--pot",
    "--set",
    "--set",
    "--machine",
    "--seed",
    "--json",
    "--step",
    "--max-time",
    "--csv",
    "--no-plot",
    "--explain",
    "--name",
    "--vary",
    "--time",
    "--tolerance",
    "--from",
    "--to",
    "--omega",
    "--points",
    "--duration",
    "--runs",
    "--measure",
    "--xy",
    "--units",
    "--time-axis",
    "--step-check",
    "--loaded",
    "--force",
    "--out",
    "--max-work",
    "--bogus",
];

/// Console lines (`V` is replaced by a value).
const CONSOLE_LINES: [&str; 14] = [
    "run",
    "show",
    "set K3 V",
    "pot P_METER V",
    "pot P0 V",
    "undo",
    "seed V",
    "keep a",
    "diff a",
    "sweep K3 0:V:1",
    "xy X V",
    "save s.ron",
    "help",
    "\u{0}\u{7f}",
];

/// A component of one of the kinds beyond the linear core, as RON text:
/// its spec, its input jacks and whether it is an amplifier (a variable
/// may be declared at it).
fn other_kind(rng: &mut Rng, name: &str, faults: f64) -> (String, Vec<String>, bool) {
    let volts = |rng: &mut Rng, usual: &[&str]| rng.usual_or(faults, usual, &[]);
    let gains = |rng: &mut Rng| -> (String, Vec<String>) {
        let n = 1 + rng.below(2);
        let g: Vec<String> = (0..n)
            .map(|_| rng.usual_or(faults, &["1", "10"], &["0", "3"]))
            .collect();
        (
            format!("[{}]", g.join(", ")),
            (1..=n).map(|j| format!("in{j}")).collect(),
        )
    };
    match rng.below(9) {
        0 => {
            let (g, jacks) = gains(rng);
            let lower = volts(rng, &["-30.0", "-50.0", "-100.0", "0.0"]);
            let upper = volts(rng, &["30.0", "50.0", "100.0"]);
            (
                format!("Limiter(name: \"{name}\", inputs: {g}, lower: {lower}, upper: {upper})"),
                jacks,
                true,
            )
        }
        1 => {
            let r = *rng.pick(&["QuarterSquare", "Servo"]);
            (
                format!("Multiplier(name: \"{name}\", realisation: {r})"),
                vec!["in1".into(), "in2".into()],
                true,
            )
        }
        2 => {
            let r = *rng.pick(&["Electronic", "Relay"]);
            let band = volts(rng, &["0.0", "10.0", "20.0"]);
            (
                format!("Switch(name: \"{name}\", realisation: {r}, dead_band: {band})"),
                vec!["in1".into(), "in2".into(), "ctl".into()],
                false,
            )
        }
        3 => {
            let n = 2 + rng.below(5);
            let mut x = -100.0;
            let points: Vec<String> = (0..n)
                .map(|_| {
                    let p = if rng.chance(faults) {
                        format!("({}, {})", rng.number(), rng.number())
                    } else {
                        format!("({x:.1}, {:.1})", rng.unit() * 200.0 - 100.0)
                    };
                    x += 200.0 / n as f64;
                    p
                })
                .collect();
            (
                format!(
                    "FunctionGenerator(name: \"{name}\", breakpoints: [{}])",
                    points.join(", ")
                ),
                vec!["in".into()],
                false,
            )
        }
        4 => {
            let rate = volts(rng, &["1.0", "-2.0", "0.5"]);
            let start = volts(rng, &["0.0", "1.0"]);
            (
                format!("TimeBase(name: \"{name}\", rate: {rate}, start: {start})"),
                vec![],
                true,
            )
        }
        5 => {
            let rms = volts(rng, &["5.0", "20.0"]);
            let interval = volts(rng, &["0.05", "0.1", "0.01"]);
            let seed = rng.below(1000);
            (
                format!("Noise(name: \"{name}\", rms: {rms}, interval: {interval}, seed: {seed})"),
                vec![],
                false,
            )
        }
        6 => (format!("Ground(name: \"{name}\")"), vec![], false),
        7 => {
            let (g, jacks) = gains(rng);
            let start = volts(rng, &["0.0", "10.0", "-18.75"]);
            (
                format!("OpenAmplifier(name: \"{name}\", inputs: {g}, start: {start})"),
                jacks,
                true,
            )
        }
        _ => (
            format!("Squarer(name: \"{name}\")"),
            vec!["in".into()],
            true,
        ),
    }
}
