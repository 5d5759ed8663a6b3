//! Writing output files completely or not at all: the bytes go to a
//! temporary file beside the target, which is then renamed over it. Before
//! any work starts, [`check_name`] checks a `--name` and [`check_out_dir`]
//! an `--out` directory, so a bad one is refused at once, not after the
//! computation.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Duration;

/// Why an output file could not be written.
#[derive(Debug, thiserror::Error)]
#[error(
    "cannot write {path}: {source}\n    hint: check that the directory exists and is writable, or choose another with --out"
)]
pub struct WriteError {
    /// The target path.
    pub path: PathBuf,
    /// The underlying I/O error.
    #[source]
    pub source: std::io::Error,
}

/// Writes `bytes` to `path` atomically (temporary file `.NAME.tmp-PID`, then
/// rename). On any failure the temporary file is removed and the target left
/// untouched. Temporary files of the same target left by an earlier write
/// that was killed are removed first (see [`is_stale`]).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), WriteError> {
    let err = |source| WriteError {
        path: path.to_path_buf(),
        source,
    };
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    remove_stale_temporaries(&dir, &name);
    let tmp = dir.join(format!(".{name}.tmp-{}", std::process::id()));
    let result = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if let Err(e) = result {
        let _ = std::fs::remove_file(&tmp);
        return Err(err(e));
    }
    Ok(())
}

/// Where process ids cannot be checked, a temporary file this old is taken
/// to be left by a killed write.
const STALE_AFTER: Duration = Duration::from_secs(600);

/// Removes `dir/.NAME.tmp-PID` files (our naming, for this target) whose
/// writer is gone. Best effort: a file that cannot be removed stays.
fn remove_stale_temporaries(dir: &Path, name: &str) {
    let prefix = format!(".{name}.tmp-");
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for entry in entries.flatten() {
        let file = entry.file_name();
        let Some(pid) = file
            .to_str()
            .and_then(|f| f.strip_prefix(&prefix))
            .filter(|p| !p.is_empty() && p.bytes().all(|b| b.is_ascii_digit()))
            .and_then(|p| p.parse::<u32>().ok())
        else {
            continue;
        };
        if pid != std::process::id() && is_stale(pid, &entry.path()) {
            let _ = std::fs::remove_file(entry.path());
        }
    }
}

/// Whether the temporary file `tmp` of process `pid` is left over: where
/// `/proc` lists processes (Linux), when `pid` is not running; elsewhere,
/// when the file is older than [`STALE_AFTER`]. A temporary file of a write
/// still in progress is never removed.
fn is_stale(pid: u32, tmp: &Path) -> bool {
    let proc = Path::new("/proc");
    if proc.join("self").exists() {
        return !proc.join(pid.to_string()).exists();
    }
    std::fs::metadata(tmp)
        .and_then(|m| m.modified())
        .ok()
        .and_then(|t| t.elapsed().ok())
        .is_some_and(|age| age >= STALE_AFTER)
}

/// Creates the output directory (and parents) if it is missing.
pub fn ensure_dir(dir: &Path) -> Result<(), WriteError> {
    std::fs::create_dir_all(dir).map_err(|source| WriteError {
        path: dir.to_path_buf(),
        source,
    })
}

/// Checks, before any work starts, that `dir` (an `--out`) can take output
/// files: created with its parents if missing, a directory, and writable,
/// which is probed by creating and removing a file `.anacomp-probe-PID` in
/// it. A regular file given as the directory is an error naming it.
pub fn check_out_dir(dir: &Path) -> Result<(), WriteError> {
    let err = |source| WriteError {
        path: dir.to_path_buf(),
        source,
    };
    if dir.exists() && !dir.is_dir() {
        return Err(err(std::io::Error::new(
            std::io::ErrorKind::NotADirectory,
            "it exists and is not a directory",
        )));
    }
    ensure_dir(dir)?;
    let probe = dir.join(format!(".anacomp-probe-{}", std::process::id()));
    std::fs::File::create(&probe).map_err(err)?;
    std::fs::remove_file(&probe).map_err(err)
}

/// Longest output name accepted by [`check_name`], in bytes (file systems
/// allow 255; this leaves room for an extension and `.NAME.tmp-PID`).
pub const MAX_NAME_BYTES: usize = 200;

/// Why an output name (`--name`) was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error(
    "--name {shown:?} is not a plain file name: {reason}\n    hint: give a short name such as `sweep_K3`, without a directory (choose the directory with --out)"
)]
pub struct NameError {
    /// The name as given, cut to 60 characters for the message.
    pub shown: String,
    /// What is wrong with it.
    pub reason: String,
}

/// Checks an output file name given with `--name`: a plain file name in
/// the `--out` directory, never a path. Refused: empty; containing `/` or
/// `\`; starting with `.` (hidden files, `.` and `..`); containing NUL or
/// another control character; longer than [`MAX_NAME_BYTES`].
pub fn check_name(name: &str) -> Result<(), NameError> {
    let reason = if name.is_empty() {
        Some("it is empty".to_string())
    } else if name.contains(['/', '\\']) {
        Some("it contains a path separator (`/` or `\\`)".to_string())
    } else if name.starts_with('.') {
        Some("it starts with `.` (a hidden file, or `.` or `..`)".to_string())
    } else if name.chars().any(char::is_control) {
        Some("it contains a control character".to_string())
    } else if name.len() > MAX_NAME_BYTES {
        Some(format!("it is longer than {MAX_NAME_BYTES} bytes"))
    } else {
        None
    };
    match reason {
        None => Ok(()),
        Some(reason) => Err(NameError {
            shown: name.chars().take(60).collect(),
            reason,
        }),
    }
}
