//! `anacomp run … --watch`: run, then rerun whenever the board, one of its
//! parts (`include`) or the pot sheet changes on disk, until interrupted
//! (or, for tests, after `--watch-max N` reruns). The directories holding
//! those files are watched (notify), not the files themselves, so an editor
//! that saves by writing a new file and renaming it over the old one is
//! seen; events for other files in them (the run's own PNGs, say) are
//! ignored. A rerun whose board no longer loads or compiles prints the
//! error and goes on watching. The files are listed afresh before every
//! run, so a part added to `include` is watched from then on. A directory
//! removed (its watch goes with it) or replaced is noticed by a poll; a
//! file gone, with its directory or alone, is said with `lost` and waited
//! for, and its return with `regained` before the rerun.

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

/// How often the watched directories are looked at while no event comes:
/// one removed (the watch goes with it) or replaced by another is noticed
/// within this.
const POLL: Duration = Duration::from_millis(250);

/// Runs `args` now and after every change of its files. A directory of
/// them removed (and the watch with it) or replaced is noticed by a poll;
/// a file gone is waited for, said with `lost`, and its return with
/// `regained` before the rerun.
pub fn watch(args: &RunArgs) -> Result<ExitCode> {
    let (tx, rx) = mpsc::channel();
    let mut reruns: u64 = 0;
    loop {
        let files = watched_files(args);
        let dirs: Vec<(PathBuf, Option<Identity>)> = files
            .iter()
            .filter_map(|f| f.parent())
            .collect::<BTreeSet<_>>()
            .into_iter()
            .map(|d| (d.to_path_buf(), identity(d)))
            .collect();
        // Watching starts before the run, so a change made while it runs
        // is not missed.
        let mut watcher = notify::recommended_watcher(tx.clone())?;
        for (dir, _) in dirs.iter().filter(|(_, id)| id.is_some()) {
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
        let shown = names(&files);
        say(&format!("watching  {shown} for changes (Ctrl-C ends)\n"))?;
        let change = next_change(&rx, &files, &dirs)?;
        drop(watcher);
        reruns += 1;
        let missing = missing(args);
        match change {
            Change::File(path) if missing.is_empty() => {
                say(&format!("\nchanged   {}: rerun {reruns}\n", path.display()))?;
                continue;
            }
            // The directory went and came back (or was swapped) between
            // two looks: the files are there again.
            Change::Directory(why) if missing.is_empty() => {
                say(&format!(
                    "\nlost      {shown} ({why})\nregained  {shown}: rerun {reruns}\n"
                ))?;
                continue;
            }
            Change::File(path) => say(&format!(
                "\nlost      {} ({} was removed): waiting for {} to come back\n",
                names(&missing),
                path.display(),
                if missing.len() == 1 { "it" } else { "them" }
            ))?,
            Change::Directory(why) => say(&format!(
                "\nlost      {} ({why}): waiting for {} to come back\n",
                names(&missing),
                if missing.len() == 1 { "it" } else { "them" }
            ))?,
        }
        wait_for(args);
        say(&format!("regained  {}: rerun {reruns}\n", names(&missing)))?;
        // Events from before the loss are stale.
        while rx.try_recv().is_ok() {}
    }
}

/// The file names of `files`, once each, comma-separated.
fn names(files: &[PathBuf]) -> String {
    files
        .iter()
        .filter_map(|f| f.file_name())
        .map(|n| n.to_string_lossy().into_owned())
        .collect::<BTreeSet<_>>()
        .into_iter()
        .collect::<Vec<_>>()
        .join(", ")
}

/// What a run reads, as given: the board, the sheet and (as the board
/// last listed them) its parts; the ones missing now.
fn missing(args: &RunArgs) -> Vec<PathBuf> {
    let mut given = vec![args.board.clone()];
    given.extend(args.panel.setting.pots.clone());
    given.extend(last_parts(args));
    given.into_iter().filter(|f| !f.is_file()).collect()
}

/// The parts the board includes, if it loads.
fn last_parts(args: &RunArgs) -> Vec<PathBuf> {
    board::load_board(&args.board)
        .map(|b| b.parts.iter().map(|p| p.path.clone()).collect())
        .unwrap_or_default()
}

/// Waits until the board and the sheet are files again (the board's parts
/// are then read afresh), then for writes to them to settle.
fn wait_for(args: &RunArgs) {
    let mut given = vec![args.board.clone()];
    given.extend(args.panel.setting.pots.clone());
    while !given.iter().all(|f| f.is_file()) {
        std::thread::sleep(POLL);
    }
    while !missing(args).is_empty() {
        std::thread::sleep(POLL);
    }
    std::thread::sleep(QUIET);
}

/// What the watcher saw.
enum Change {
    /// A watched file changed (or went): its path, shortened.
    File(PathBuf),
    /// A watched directory went or was replaced: in words.
    Directory(String),
}

/// A directory's identity (device and inode), to tell a directory
/// recreated at the same path from the one watched.
#[cfg(unix)]
type Identity = (u64, u64);
#[cfg(not(unix))]
type Identity = ();

/// The identity of directory `dir`, or `None` if there is none.
fn identity(dir: &Path) -> Option<Identity> {
    let m = std::fs::metadata(dir).ok().filter(|m| m.is_dir())?;
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        Some((m.dev(), m.ino()))
    }
    #[cfg(not(unix))]
    {
        let _ = m;
        Some(())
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

/// Waits for an event that changes one of `files`, or for a watched
/// directory to go or be replaced (looked at every [`POLL`]), then for the
/// events after it to stop; what happened (a directory's loss over a
/// file's, the one explaining the other).
fn next_change(
    rx: &Receiver<notify::Result<Event>>,
    files: &[PathBuf],
    dirs: &[(PathBuf, Option<Identity>)],
) -> Result<Change> {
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
    let moved = || {
        dirs.iter()
            .find(|(d, id)| identity(d) != *id)
            .map(|(d, id)| match (id, identity(d)) {
                (_, None) => format!("its directory {} was removed", shorter(d).display()),
                _ => format!("its directory {} was replaced", shorter(d).display()),
            })
    };
    let change = loop {
        match rx.recv_timeout(POLL) {
            Ok(Ok(event)) => {
                if let Some(path) = touches(&event) {
                    break Change::File(shorter(&path));
                }
            }
            // A watch that ends with its directory may report an error:
            // the directory's loss is told by the poll.
            Ok(Err(_)) => {}
            Err(RecvTimeoutError::Timeout) => {
                if let Some(why) = moved() {
                    break Change::Directory(why);
                }
            }
            Err(RecvTimeoutError::Disconnected) => anyhow::bail!("the file watcher stopped"),
        }
    };
    loop {
        match rx.recv_timeout(QUIET) {
            Ok(_) => {}
            Err(RecvTimeoutError::Timeout) => return Ok(moved().map_or(change, Change::Directory)),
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
