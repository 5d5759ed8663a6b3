//! `anacomp run … --watch`: run, then rerun whenever the board, one of its
//! parts (`include`) or the pot sheet changes on disk, until interrupted
//! (or, for tests, after `--watch-max N` reruns). The directories holding
//! those files are watched (notify), not the files themselves, so an editor
//! that saves by writing a new file and renaming it over the old one is
//! seen; events for other files in them (the run's own PNGs, say) are
//! ignored. A rerun whose board no longer loads or compiles prints the
//! error and goes on watching. The files are listed afresh before every
//! run, so a part added to `include` is watched from then on.

use std::collections::BTreeSet;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::mpsc::{self, Receiver, RecvTimeoutError};
use std::time::Duration;

use anyhow::Result;
use notify::{Event, EventKind, RecursiveMode, Watcher};

use anacomp::machine::board;

use super::run::RunArgs;

/// After a change, further events are gathered until none comes for this
/// long (an editor's save is often several events), so one save is one
/// rerun.
const QUIET: Duration = Duration::from_millis(200);

/// Runs `args` now and after every change of its files.
pub fn watch(args: &RunArgs) -> Result<ExitCode> {
    let (tx, rx) = mpsc::channel();
    let mut reruns: u64 = 0;
    loop {
        let files = watched_files(args);
        // Watching starts before the run, so a change made while it runs
        // is not missed.
        let mut watcher = notify::recommended_watcher(tx.clone())?;
        for dir in files
            .iter()
            .filter_map(|f| f.parent())
            .collect::<BTreeSet<_>>()
        {
            watcher.watch(dir, RecursiveMode::NonRecursive)?;
        }
        let code = match super::run::run(args) {
            Ok(code) => code,
            Err(e) if super::common::is_broken_pipe(&e) => return Err(e),
            Err(e) => {
                eprintln!("error: {e:#}");
                ExitCode::FAILURE
            }
        };
        if args.watch_max.is_some_and(|n| reruns >= n) {
            return Ok(code);
        }
        let shown: Vec<String> = files
            .iter()
            .filter_map(|f| f.file_name())
            .map(|n| n.to_string_lossy().into_owned())
            .collect::<BTreeSet<_>>()
            .into_iter()
            .collect();
        say(&format!(
            "watching  {} for changes (Ctrl-C ends)\n",
            shown.join(", ")
        ))?;
        let changed = next_change(&rx, &files)?;
        reruns += 1;
        say(&format!(
            "\nchanged   {}: rerun {reruns}\n",
            changed.display()
        ))?;
        drop(watcher);
    }
}

/// Writes `text` to stdout at once.
fn say(text: &str) -> std::io::Result<()> {
    let mut out = std::io::stdout().lock();
    out.write_all(text.as_bytes())?;
    out.flush()
}

/// The files a run reads, each in the forms an event may name it by: the
/// board, its parts (if it loads) and the sheet, as given under their
/// directory made absolute, and with links resolved.
fn watched_files(args: &RunArgs) -> Vec<PathBuf> {
    let mut given = vec![args.board.clone()];
    given.extend(args.panel.setting.pots.clone());
    if let Ok(b) = board::load_board(&args.board) {
        given.extend(b.parts.iter().map(|p| p.path.clone()));
    }
    let mut files = BTreeSet::new();
    for f in &given {
        let dir = match f.parent() {
            Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
            _ => PathBuf::from("."),
        };
        if let (Ok(dir), Some(name)) = (std::fs::canonicalize(&dir), f.file_name()) {
            files.insert(dir.join(name));
        }
        if let Ok(target) = std::fs::canonicalize(f) {
            files.insert(target);
        }
    }
    files.into_iter().collect()
}

/// Waits for an event that changes one of `files`, then for the events
/// after it to stop; returns the file changed.
fn next_change(rx: &Receiver<notify::Result<Event>>, files: &[PathBuf]) -> Result<PathBuf> {
    let touches = |event: &Event| -> Option<PathBuf> {
        if matches!(event.kind, EventKind::Access(_)) {
            return None;
        }
        event
            .paths
            .iter()
            .find(|p| files.iter().any(|f| f == *p))
            .cloned()
    };
    let changed = loop {
        if let Some(path) = touches(&rx.recv()??) {
            break path;
        }
    };
    loop {
        match rx.recv_timeout(QUIET) {
            Ok(event) => {
                event?;
            }
            Err(RecvTimeoutError::Timeout) => return Ok(shorter(&changed)),
            Err(RecvTimeoutError::Disconnected) => anyhow::bail!("the file watcher stopped"),
        }
    }
}

/// `path` relative to the working directory where it is under it.
fn shorter(path: &Path) -> PathBuf {
    std::env::current_dir()
        .ok()
        .and_then(|here| path.strip_prefix(here).ok().map(Path::to_path_buf))
        .unwrap_or_else(|| path.to_path_buf())
}
