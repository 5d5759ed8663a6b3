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

/// Why one line of a stream of commands was not taken; the stream goes on
/// at the next line.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum BadLine {
    /// The line is longer than the limit, in bytes: skipped unread.
    #[error("the line is longer than {} KiB, the limit of a command line; it was skipped", .0 >> 10)]
    TooLong(usize),
    /// The line is not UTF-8 text: the first bad byte's column (1-based, in
    /// characters).
    #[error("the line is not UTF-8 text (column {0} is not)")]
    NotUtf8(usize),
    /// Reading failed; the stream ends.
    #[error("{0}")]
    Io(String),
}

/// The lines of a stream (a console script, stdin), each at most `limit`
/// bytes: a longer line is consumed to its end without being held (so a
/// line of gigabytes costs no memory) and reported as [`BadLine::TooLong`];
/// a line that is not UTF-8 is reported with its column; the lines after
/// either are read as usual. Items are `(line number, line)`, 1-based,
/// without the newline (and a `\r` before it); a leading byte-order mark
/// is dropped.
pub struct BoundedLines<R> {
    reader: R,
    limit: usize,
    number: usize,
    done: bool,
}

impl<R: std::io::BufRead> BoundedLines<R> {
    /// The lines of `reader`, each at most `limit` bytes.
    pub fn new(reader: R, limit: usize) -> Self {
        Self {
            reader,
            limit,
            number: 0,
            done: false,
        }
    }

    /// Reads to the end of the line: its bytes (if within the limit) and
    /// whether anything was read at all.
    fn raw_line(&mut self) -> std::io::Result<(Option<Vec<u8>>, bool)> {
        let mut line = Some(Vec::new());
        let mut any = false;
        loop {
            let buf = match self.reader.fill_buf() {
                Ok(b) => b,
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
                Err(e) => return Err(e),
            };
            if buf.is_empty() {
                return Ok((line, any));
            }
            any = true;
            let (chunk, used, end) = match buf.iter().position(|&b| b == b'\n') {
                Some(i) => (&buf[..i], i + 1, true),
                None => (buf, buf.len(), false),
            };
            if let Some(l) = &mut line {
                if l.len() + chunk.len() > self.limit {
                    line = None;
                } else {
                    l.extend_from_slice(chunk);
                }
            }
            self.reader.consume(used);
            if end {
                return Ok((line, any));
            }
        }
    }
}

impl<R: std::io::BufRead> Iterator for BoundedLines<R> {
    type Item = (usize, Result<String, BadLine>);

    fn next(&mut self) -> Option<Self::Item> {
        if self.done {
            return None;
        }
        let (line, any) = match self.raw_line() {
            Ok(r) => r,
            Err(e) => {
                self.done = true;
                self.number += 1;
                return Some((self.number, Err(BadLine::Io(e.to_string()))));
            }
        };
        if !any {
            self.done = true;
            return None;
        }
        self.number += 1;
        let Some(mut bytes) = line else {
            return Some((self.number, Err(BadLine::TooLong(self.limit))));
        };
        if bytes.last() == Some(&b'\r') {
            bytes.pop();
        }
        if self.number == 1 && bytes.starts_with("\u{feff}".as_bytes()) {
            bytes.drain(..3);
        }
        let text = String::from_utf8(bytes).map_err(|e| {
            let good = &e.as_bytes()[..e.utf8_error().valid_up_to()];
            BadLine::NotUtf8(
                std::str::from_utf8(good)
                    .unwrap_or_default()
                    .chars()
                    .count()
                    + 1,
            )
        });
        Some((self.number, text))
    }
}
