//! `anacomp console BOARD [--pots SHEET]`: the operator's loop at the
//! machine. On a terminal, a rustyline prompt with history, line editing
//! and Tab completion of command, parameter, pot, channel and kept-run
//! names; otherwise the commands are read from stdin one line at a time,
//! each echoed after `> ` before its reply, so a script's transcript reads
//! like a session. The commands and their replies are
//! [`anacomp::console::session::Session`]'s; this file only reads lines and prints.
//! Errors go to stderr as `error: …` (with the line number when scripted)
//! and the session goes on, also past a line that is not UTF-8 or longer
//! than [`MAX_CONSOLE_LINE`] (read bounded: such a line is skipped without
//! being held); a script with any refused line exits 1 at its end.

use std::io::{IsTerminal, Write};
use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Result;
use clap::Args;
use rustyline::completion::Completer;
use rustyline::error::ReadlineError;
use rustyline::highlight::Highlighter;
use rustyline::hint::Hinter;
use rustyline::history::DefaultHistory;
use rustyline::validate::Validator;
use rustyline::{CompletionType, Config, Context, Editor, Helper};

use anacomp::console::session::{self, Reply, Session};
use anacomp::machine::input::{BadLine, BoundedLines};
use anacomp::machine::limits::MAX_CONSOLE_LINE;

/// The arguments of `anacomp console`.
#[derive(Args, Debug)]
pub struct ConsoleArgs {
    /// Patchboard file (RON).
    board: PathBuf,
    /// Pot sheet file with the dial settings (overrides the board's own).
    #[arg(long, value_name = "SHEET")]
    pots: Option<PathBuf>,
    /// Directory for the chart of the latest run, kept runs and sweep
    /// charts.
    #[arg(long, default_value = "out")]
    out: PathBuf,
    /// Reseed every noise generator (generator j of the board gets
    /// SEED + j·2³²; the `seed` command changes it later).
    #[arg(long, value_name = "SEED")]
    seed: Option<u64>,
}

/// Runs the console until `quit` or the end of the input.
pub fn console(args: &ConsoleArgs) -> Result<ExitCode> {
    super::common::check_out(&args.out)?;
    let mut session =
        Session::open(&args.board, args.pots.as_deref(), &args.out).map_err(anyhow::Error::msg)?;
    if let Some(seed) = args.seed {
        session = session.with_seed(seed).map_err(anyhow::Error::msg)?;
    }
    say(&session.banner())?;
    if std::io::stdin().is_terminal() {
        interactive(&mut session)
    } else {
        scripted(&mut session)
    }
}

/// Writes `text` to stdout at once (a reply ends in a newline, or is empty).
fn say(text: &str) -> std::io::Result<()> {
    let mut out = std::io::stdout().lock();
    out.write_all(text.as_bytes())?;
    out.flush()
}

/// Commands from a terminal, with line editing.
fn interactive(session: &mut Session) -> Result<ExitCode> {
    let config = Config::builder()
        .auto_add_history(true)
        .completion_type(CompletionType::List)
        .build();
    let mut editor: Editor<Names, DefaultHistory> = Editor::with_config(config)?;
    editor.set_helper(Some(Names(session.completer())));
    loop {
        match editor.readline("anacomp> ") {
            Ok(line) if line.len() > MAX_CONSOLE_LINE => {
                eprintln!("error: {}", BadLine::TooLong(MAX_CONSOLE_LINE));
            }
            Ok(line) => match session.execute(&line) {
                Ok(Reply::Text(text)) => say(&text)?,
                Ok(Reply::Quit) => break,
                Err(why) => eprintln!("error: {why}"),
            },
            // Ctrl-C drops the line being typed, as in a shell.
            Err(ReadlineError::Interrupted) => continue,
            Err(ReadlineError::Eof) => break,
            Err(e) => return Err(e.into()),
        }
        if let Some(names) = editor.helper_mut() {
            names.0 = session.completer();
        }
    }
    Ok(ExitCode::SUCCESS)
}

/// Commands from a pipe or file: each line echoed, then its reply. A line
/// longer than [`MAX_CONSOLE_LINE`] (skipped unread, never held in memory)
/// or not UTF-8 is refused by its number, and the lines after it still run.
fn scripted(session: &mut Session) -> Result<ExitCode> {
    let mut refused = 0;
    let lines = BoundedLines::new(std::io::stdin().lock(), MAX_CONSOLE_LINE);
    for (number, line) in lines {
        let line = match line {
            Ok(line) => line,
            Err(BadLine::Io(e)) => anyhow::bail!("cannot read line {number} of the input: {e}"),
            Err(why) => {
                refused += 1;
                eprintln!("error: line {number}: {why}");
                continue;
            }
        };
        if !line.trim().is_empty() {
            say(&format!("> {}\n", line.trim()))?;
        }
        match session.execute(&line) {
            Ok(Reply::Text(text)) => say(&text)?,
            Ok(Reply::Quit) => break,
            Err(why) => {
                refused += 1;
                eprintln!("error: line {number}: {why}");
            }
        }
    }
    Ok(if refused == 0 {
        ExitCode::SUCCESS
    } else {
        ExitCode::FAILURE
    })
}

/// The rustyline helper: completes the names a [`session::Completer`]
/// knows.
struct Names(session::Completer);

impl Completer for Names {
    type Candidate = String;

    fn complete(
        &self,
        line: &str,
        pos: usize,
        _ctx: &Context<'_>,
    ) -> rustyline::Result<(usize, Vec<String>)> {
        Ok(self.0.complete(line, pos))
    }
}

impl Hinter for Names {
    type Hint = String;
}

impl Highlighter for Names {}

impl Validator for Names {}

impl Helper for Names {}
