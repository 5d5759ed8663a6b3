//! Writing output files completely or not at all, and never through a
//! planted name: the bytes go to a temporary file beside the target,
//! created exclusively, which is then put in place ([`write`]) over a
//! regular file only. Before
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

impl WriteError {
    /// Whether a [`Replace::Nothing`] write found a file already at its
    /// target (the caller says how to replace it).
    pub fn target_exists(&self) -> bool {
        self.source.kind() == std::io::ErrorKind::AlreadyExists
            && std::fs::symlink_metadata(&self.path).is_ok()
    }
}

/// Writes `bytes` to `path` atomically (see [`write`]), replacing a
/// regular file already there: how every regenerated output is written.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), WriteError> {
    write(path, bytes, Replace::RegularFile)
}

/// What a write may do to a file already at its target.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Replace {
    /// Replace it if it is a regular file (outputs that are regenerated,
    /// and `--force`).
    RegularFile,
    /// Never: an existing file, of any kind, is refused, and the check is
    /// made by the step that puts the file in place (a hard link, which
    /// fails if the name exists), so a file created meanwhile is not lost.
    Nothing,
}

/// Writes `bytes` to `path` completely or not at all: into a temporary
/// file `.NAME.tmp-PID-N` beside it, created exclusively (`O_CREAT|O_EXCL`:
/// a planted file or symlink at that name is never opened), then put in
/// place. A target that is not a regular file (a symlink, a directory, a
/// device, a FIFO) is never replaced; with [`Replace::Nothing`] no existing
/// target is. On any failure the temporary file is removed and the target
/// left untouched. Temporary files of the same target left by a killed
/// write are removed first (see [`is_stale`]).
pub fn write(path: &Path, bytes: &[u8], replace: Replace) -> Result<(), WriteError> {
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
    let (tmp, mut f) =
        create_exclusive(&dir, &format!(".{name}.tmp-{}", std::process::id())).map_err(err)?;
    let result = (|| {
        f.write_all(bytes)?;
        f.sync_all()?;
        drop(f);
        match replace {
            Replace::RegularFile => {
                refuse_special(path)?;
                std::fs::rename(&tmp, path)
            }
            Replace::Nothing => {
                std::fs::hard_link(&tmp, path)?;
                std::fs::remove_file(&tmp)
            }
        }
    })();
    if let Err(e) = result {
        let _ = std::fs::remove_file(&tmp);
        return Err(err(e));
    }
    Ok(())
}

/// An error if something other than a regular file is at `path`.
fn refuse_special(path: &Path) -> std::io::Result<()> {
    match std::fs::symlink_metadata(path) {
        Ok(m) if !m.file_type().is_file() => Err(std::io::Error::new(
            std::io::ErrorKind::AlreadyExists,
            format!(
                "{} is there and is not a regular file (a {}); it is never replaced",
                path.display(),
                file_kind(&m.file_type())
            ),
        )),
        _ => Ok(()),
    }
}

/// What kind of file `t` is, in words.
#[cfg(unix)]
fn file_kind(t: &std::fs::FileType) -> &'static str {
    use std::os::unix::fs::FileTypeExt;
    if t.is_symlink() {
        "symbolic link"
    } else if t.is_dir() {
        "directory"
    } else if t.is_block_device() || t.is_char_device() {
        "device"
    } else if t.is_fifo() {
        "FIFO"
    } else if t.is_socket() {
        "socket"
    } else {
        "special file"
    }
}

/// What kind of file `t` is, in words.
#[cfg(not(unix))]
fn file_kind(t: &std::fs::FileType) -> &'static str {
    if t.is_symlink() {
        "symbolic link"
    } else if t.is_dir() {
        "directory"
    } else {
        "special file"
    }
}

/// Creates `dir/PREFIX-N` exclusively for the first free `N` (a name
/// taken, by anyone, is skipped, never opened).
fn create_exclusive(dir: &Path, prefix: &str) -> std::io::Result<(PathBuf, std::fs::File)> {
    let start = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.subsec_nanos());
    let mut last = None;
    for attempt in 0..64u32 {
        let path = dir.join(format!(
            "{prefix}-{}",
            start.wrapping_add(attempt) % 1_000_000
        ));
        match std::fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&path)
        {
            Ok(f) => return Ok((path, f)),
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => last = Some(e),
            Err(e) => return Err(e),
        }
    }
    Err(last.unwrap_or_else(|| std::io::Error::other("no free temporary name")))
}

/// Where process ids cannot be checked, a temporary file this old is taken
/// to be left by a killed write.
const STALE_AFTER: Duration = Duration::from_secs(600);

/// Removes `dir/.NAME.tmp-PID[-N]` files (our naming, for this target) whose
/// writer is gone. Best effort: a file that cannot be removed stays.
fn remove_stale_temporaries(dir: &Path, name: &str) {
    for path in stale_temporaries(dir, name) {
        let _ = std::fs::remove_file(path);
    }
}

/// The entries `dir/.NAME.tmp-PID[-N]` (our naming) of another process
/// that are left over ([`is_stale`]).
fn stale_temporaries(dir: &Path, name: &str) -> Vec<PathBuf> {
    let prefix = format!(".{name}.tmp-");
    let Ok(entries) = std::fs::read_dir(dir) else {
        return Vec::new();
    };
    entries
        .flatten()
        .filter_map(|entry| {
            let file = entry.file_name();
            let rest = file.to_str()?.strip_prefix(&prefix)?;
            let pid = rest.split_once('-').map_or(rest, |(pid, _)| pid);
            if !pid.bytes().all(|b| b.is_ascii_digit()) {
                return None;
            }
            let pid: u32 = pid.parse().ok()?;
            let path = entry.path();
            (pid != std::process::id() && is_stale(pid, &path)).then_some(path)
        })
        .collect()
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
/// which is probed by creating (exclusively) and removing a file
/// `.anacomp-probe-PID-N` in it. A regular file given as the directory is an error naming it.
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
    let (probe, _) =
        create_exclusive(dir, &format!(".anacomp-probe-{}", std::process::id())).map_err(err)?;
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

/// A set of output files written together (`reproduce`'s report and its
/// charts): every file is written into a staging directory
/// `OUT/.NAME.tmp-PID-N` (created exclusively, so a planted name is never
/// entered), and [`Staged::commit`] puts the set in place: it removes the
/// old set's manifest `OUT/NAME.manifest`, renames each file into `OUT`
/// (over a regular file only), and writes the new manifest last. So the
/// directory holds the old set with its manifest, or the new set with its
/// own; a set whose manifest is missing or does not match (a commit cut
/// short by a power cut or `kill -9`) is refused by [`verify_set`].
/// Dropping a `Staged` that was not committed removes its staging
/// directory; one left by a killed process is removed by the next
/// [`Staged::new`] of the same name.
#[derive(Debug)]
pub struct Staged {
    /// The directory the set is put in.
    out: PathBuf,
    /// The set's name (the manifest is `NAME.manifest`).
    name: String,
    /// The staging directory.
    staging: PathBuf,
    /// The files written so far, in order.
    files: Vec<String>,
}

/// The first line of a set's manifest.
const MANIFEST_HEADER: &str = "anacomp output set 1";

impl Staged {
    /// A new staging directory in `out` for the set `name` (stale ones of
    /// the same set, left by killed processes, removed first).
    pub fn new(out: &Path, name: &str) -> Result<Self, WriteError> {
        let err = |source| WriteError {
            path: out.to_path_buf(),
            source,
        };
        ensure_dir(out)?;
        remove_stale_staging(out, name);
        let prefix = format!(".{name}.tmp-{}", std::process::id());
        let mut last = None;
        for n in 0..64u32 {
            let staging = out.join(format!("{prefix}-{n}"));
            match std::fs::create_dir(&staging) {
                Ok(()) => {
                    return Ok(Self {
                        out: out.to_path_buf(),
                        name: name.to_string(),
                        staging,
                        files: Vec::new(),
                    });
                }
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => last = Some(e),
                Err(e) => return Err(err(e)),
            }
        }
        Err(err(last.unwrap_or_else(|| {
            std::io::Error::other("no free staging name")
        })))
    }

    /// The staging directory (removed on drop, or emptied by the commit).
    pub fn staging(&self) -> &Path {
        &self.staging
    }

    /// The manifest's path in the output directory.
    pub fn manifest_path(&self) -> PathBuf {
        self.out.join(format!("{}.manifest", self.name))
    }

    /// Writes `file` (a plain name) of the set into the staging directory.
    pub fn write(&mut self, file: &str, bytes: &[u8]) -> Result<(), WriteError> {
        let target = self.out.join(file);
        let err = |source| WriteError {
            path: target.clone(),
            source,
        };
        if check_name(file).is_err() || self.files.iter().any(|f| f == file) {
            return Err(err(std::io::Error::new(
                std::io::ErrorKind::InvalidInput,
                format!("`{file}` is not a new plain file name of the set"),
            )));
        }
        let mut f = std::fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(self.staging.join(file))
            .map_err(err)?;
        f.write_all(bytes).map_err(err)?;
        f.sync_all().map_err(err)?;
        self.files.push(file.to_string());
        Ok(())
    }

    /// Puts the set in place (see [`Staged`]): the old manifest removed,
    /// each file renamed into the output directory in the order written,
    /// the new manifest last; the staging directory removed. The paths
    /// put in place, the manifest last.
    pub fn commit(self) -> Result<Vec<PathBuf>, WriteError> {
        let mut manifest = format!("{MANIFEST_HEADER}\n");
        for file in &self.files {
            let bytes = std::fs::read(self.staging.join(file)).map_err(|source| WriteError {
                path: self.staging.join(file),
                source,
            })?;
            manifest.push_str(&format!("{} {:016x} {file}\n", bytes.len(), fnv1a(&bytes)));
        }
        let manifest_path = self.manifest_path();
        match std::fs::symlink_metadata(&manifest_path) {
            Ok(m) if m.file_type().is_file() => {
                std::fs::remove_file(&manifest_path).map_err(|source| WriteError {
                    path: manifest_path.clone(),
                    source,
                })?;
            }
            Ok(_) => {
                return Err(WriteError {
                    path: manifest_path.clone(),
                    source: refuse_special(&manifest_path).unwrap_err(),
                });
            }
            Err(_) => {}
        }
        let mut placed = Vec::new();
        for file in &self.files {
            let target = self.out.join(file);
            let result = refuse_special(&target)
                .and_then(|()| std::fs::rename(self.staging.join(file), &target));
            result.map_err(|source| WriteError {
                path: target.clone(),
                source,
            })?;
            placed.push(target);
        }
        write_atomic(&manifest_path, manifest.as_bytes())?;
        placed.push(manifest_path);
        Ok(placed)
    }
}

impl Drop for Staged {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.staging);
    }
}

/// Why a set of output files is not whole.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum SetError {
    /// The manifest is missing or unreadable.
    #[error(
        "{0} is missing: the set beside it is not known to be whole (a write of it cut short, or a set written before anacomp wrote manifests)"
    )]
    NoManifest(PathBuf),
    /// The manifest is not one.
    #[error("{0} is not a manifest of an output set")]
    NotAManifest(PathBuf),
    /// A file of the set is missing, or not as the manifest says.
    #[error("{0} is not the file the manifest lists (missing, or another size or content)")]
    Mismatch(PathBuf),
}

/// The files of the set `name` in `dir` if its manifest is there and every
/// file it lists is as listed (size and FNV-1a hash); refused otherwise.
pub fn verify_set(dir: &Path, name: &str) -> Result<Vec<PathBuf>, SetError> {
    let manifest = dir.join(format!("{name}.manifest"));
    let text =
        std::fs::read_to_string(&manifest).map_err(|_| SetError::NoManifest(manifest.clone()))?;
    let mut lines = text.lines();
    if lines.next() != Some(MANIFEST_HEADER) {
        return Err(SetError::NotAManifest(manifest));
    }
    let mut files = Vec::new();
    for line in lines {
        let mut parts = line.splitn(3, ' ');
        let (Some(size), Some(hash), Some(file)) = (parts.next(), parts.next(), parts.next())
        else {
            return Err(SetError::NotAManifest(manifest));
        };
        let path = dir.join(file);
        let whole = std::fs::read(&path).is_ok_and(|bytes| {
            size.parse::<usize>() == Ok(bytes.len())
                && u64::from_str_radix(hash, 16) == Ok(fnv1a(&bytes))
        });
        if check_name(file).is_err() || !whole {
            return Err(SetError::Mismatch(path));
        }
        files.push(path);
    }
    Ok(files)
}

/// The 64-bit FNV-1a hash of `bytes` (a manifest's check of each file).
fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3)
    })
}

/// Removes `dir/.NAME.tmp-PID-N` staging directories whose process is gone
/// (best effort; never follows a symlink at such a name).
fn remove_stale_staging(dir: &Path, name: &str) {
    for path in stale_temporaries(dir, name) {
        if std::fs::symlink_metadata(&path).is_ok_and(|m| m.file_type().is_dir()) {
            let _ = std::fs::remove_dir_all(path);
        }
    }
}
