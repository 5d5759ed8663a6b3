//! Reading an input file (a board, part, sheet, or a run's CSV) without
//! blocking or being fooled: anything but a regular file is refused before
//! a byte is read (a FIFO or a terminal device such as `/dev/ptmx` would
//! wait forever), the file is opened non-blocking and checked again once
//! open (so one swapped in meanwhile is caught), and reading stops one byte
//! past a limit. Text is UTF-8, a leading byte-order mark dropped; a byte
//! that is not UTF-8 is located by line and column.

use std::io::Read;
use std::path::Path;

/// Why an input file was not read; the text says why (the caller names
/// the file and what it should have been).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum Unreadable {
    /// Opening or reading it failed (missing, no permission, …).
    #[error("{0}")]
    Io(String),
    /// It is not a regular file.
    #[error("it is a {0}, not a regular file")]
    NotRegular(&'static str),
    /// It is longer than the limit, in bytes.
    #[error("it is larger than {} MiB", .0 >> 20)]
    TooLarge(u64),
    /// It is not UTF-8 text: the first bad byte's line and column (1-based,
    /// the column counted in characters).
    #[error("it is not UTF-8 text (line {line}, column {column} is not)")]
    NotUtf8 {
        /// Line of the first byte that is not UTF-8.
        line: usize,
        /// Its column, in characters.
        column: usize,
    },
}

/// What kind of file `t` is, in words.
pub fn kind(t: &std::fs::FileType) -> &'static str {
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        if t.is_block_device() || t.is_char_device() {
            return "device";
        }
        if t.is_fifo() {
            return "pipe (FIFO)";
        }
        if t.is_socket() {
            return "socket";
        }
    }
    if t.is_symlink() {
        "symbolic link"
    } else if t.is_dir() {
        "directory"
    } else if t.is_file() {
        "regular file"
    } else {
        "special file"
    }
}

/// The bytes of the regular file at `path` (a symlink to one is followed),
/// at most `limit` of them.
pub fn read_bytes(path: &Path, limit: u64) -> Result<Vec<u8>, Unreadable> {
    let io = |e: std::io::Error| Unreadable::Io(e.to_string());
    let meta = std::fs::metadata(path).map_err(io)?;
    if !meta.is_file() {
        return Err(Unreadable::NotRegular(kind(&meta.file_type())));
    }
    let mut options = std::fs::OpenOptions::new();
    options.read(true);
    #[cfg(unix)]
    {
        use std::os::unix::fs::OpenOptionsExt;
        options.custom_flags(libc::O_NONBLOCK);
    }
    let file = options.open(path).map_err(io)?;
    let meta = file.metadata().map_err(io)?;
    if !meta.is_file() {
        return Err(Unreadable::NotRegular(kind(&meta.file_type())));
    }
    let mut bytes = Vec::new();
    file.take(limit + 1).read_to_end(&mut bytes).map_err(io)?;
    if bytes.len() as u64 > limit {
        return Err(Unreadable::TooLarge(limit));
    }
    Ok(bytes)
}

/// The UTF-8 text of the regular file at `path`, at most `limit` bytes, a
/// leading byte-order mark dropped.
pub fn read_text(path: &Path, limit: u64) -> Result<String, Unreadable> {
    let bytes = read_bytes(path, limit)?;
    let text = String::from_utf8(bytes).map_err(|e| {
        let good = &e.as_bytes()[..e.utf8_error().valid_up_to()];
        // Valid up to there, so the prefix is text.
        let before = std::str::from_utf8(good).unwrap_or_default();
        let line = before.matches('\n').count() + 1;
        let column = before.rsplit('\n').next().unwrap_or("").chars().count() + 1;
        Unreadable::NotUtf8 { line, column }
    })?;
    Ok(match text.strip_prefix('\u{feff}') {
        Some(rest) => rest.to_string(),
        None => text,
    })
}
