//! Problems found in a user's input, with the file, line:column and component
//! they concern and a hint on what to do.
//!
//! The compiler gathers every problem of a board at once ([`Problems`])
//! instead of stopping at the first.

use std::collections::BTreeMap;
use std::fmt;
use std::path::PathBuf;

use crate::machine::limits::MAX_PROBLEMS_LISTED;

/// The text of an input file and its path, used to point at lines.
#[derive(Debug, Clone)]
pub struct SourceText {
    /// Path as the user gave it.
    pub path: PathBuf,
    /// Whole file contents.
    pub text: String,
}

impl SourceText {
    /// Wraps a file's text.
    pub fn new(path: PathBuf, text: String) -> Self {
        Self { path, text }
    }

    /// Line and column (1-based) of a byte offset.
    pub fn position(&self, offset: usize) -> (usize, usize) {
        let before = &self.text[..offset.min(self.text.len())];
        let line = before.matches('\n').count() + 1;
        let col = before.rsplit('\n').next().map_or(0, |s| s.chars().count()) + 1;
        (line, col)
    }

    /// Position of the `nth` (0-based) occurrence of the quoted string
    /// `"word"` at or after the first occurrence of `section` (a key such as
    /// `wires:`), falling back to the start of the section or file.
    pub fn locate(&self, section: &str, word: &str, nth: usize) -> (usize, usize) {
        let start = self.text.find(section).unwrap_or(0);
        let hit = literals_reading(&self.text, start, word)
            .get(nth)
            .copied()
            .unwrap_or(start);
        self.position(hit)
    }
}

/// The byte offsets, at or after `start`, of the string literals of `text`
/// that read as `word`: written plainly, `"word"`, or, for a word holding
/// a quote, a backslash or a control character, with escapes (a name
/// holding a newline is written `"S\nX"`), each literal read as RON reads
/// it.
fn literals_reading(text: &str, start: usize, word: &str) -> Vec<usize> {
    let start = start.min(text.len());
    let plain = !word
        .chars()
        .any(|c| c.is_control() || c == '"' || c == '\\');
    if plain {
        let quoted = format!("\"{word}\"");
        return text[start..]
            .match_indices(&quoted)
            .map(|(i, _)| start + i)
            .collect();
    }
    let bytes = text.as_bytes();
    let mut hits = Vec::new();
    let mut i = start;
    while let Some(q) = text.get(i..).and_then(|rest| rest.find('"')) {
        let open = i + q;
        let mut j = open + 1;
        while j < bytes.len() && bytes[j] != b'"' {
            j += if bytes[j] == b'\\' { 2 } else { 1 };
        }
        let Some(literal) = text.get(open..=j) else {
            break;
        };
        if ron::from_str::<String>(literal).is_ok_and(|s| s == word) {
            hits.push(open);
        }
        i = j + 1;
    }
    hits
}

/// Finds the `nth` (0-based) occurrence of `"word"` after `section` across
/// several files in order (a board and its parts); falls back to the start
/// of `section` in the first file.
pub fn locate_in<'a>(
    sources: &[&'a SourceText],
    section: &str,
    word: &str,
    nth: usize,
) -> (&'a SourceText, (usize, usize)) {
    let mut left = nth;
    for src in sources {
        let start = src.text.find(section).unwrap_or(0);
        let hits = literals_reading(&src.text, start, word);
        if left < hits.len() {
            return (src, src.position(hits[left]));
        }
        left -= hits.len();
    }
    let first = sources[0];
    (first, first.position(first.text.find(section).unwrap_or(0)))
}

/// One problem with the input, as the user should read it.
#[derive(Debug, Clone, PartialEq)]
pub struct Problem {
    /// File the problem is in, if any.
    pub file: Option<PathBuf>,
    /// Line and column (1-based), if known.
    pub line_col: Option<(usize, usize)>,
    /// Component (or pot, wire, meter) concerned, if any.
    pub component: Option<String>,
    /// What is wrong.
    pub message: String,
    /// What to do about it.
    pub hint: Option<String>,
}

impl Problem {
    /// A problem with just a message.
    pub fn new(message: impl Into<String>) -> Self {
        Self {
            file: None,
            line_col: None,
            component: None,
            message: message.into(),
            hint: None,
        }
    }

    /// Places the problem at a line and column of a file.
    pub fn at(mut self, source: &SourceText, line: usize, col: usize) -> Self {
        self.file = Some(source.path.clone());
        self.line_col = Some((line, col));
        self
    }

    /// Names the component concerned.
    pub fn component(mut self, name: impl Into<String>) -> Self {
        self.component = Some(name.into());
        self
    }

    /// Adds a hint on what to do.
    pub fn with_hint(mut self, hint: impl Into<String>) -> Self {
        self.hint = Some(hint.into());
        self
    }
}

impl fmt::Display for Problem {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match (&self.file, self.line_col) {
            (Some(file), Some((l, c))) => write!(f, "{}:{l}:{c}: ", file.display())?,
            (Some(file), None) => write!(f, "{}: ", file.display())?,
            _ => {}
        }
        if let Some(c) = &self.component {
            write!(f, "`{c}`: ")?;
        }
        write!(f, "{}", self.message)?;
        if let Some(h) = &self.hint {
            write!(f, "\n    hint: {h}")?;
        }
        Ok(())
    }
}

impl std::error::Error for Problem {}

/// Every problem found in one input, reported together.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Problems(pub Vec<Problem>);

impl Problems {
    /// Adds a problem.
    pub fn push(&mut self, p: Problem) {
        self.0.push(p);
    }

    /// `Ok(value)` if nothing was found, else all the problems.
    pub fn into_result<T>(self, value: T) -> Result<T, Problems> {
        if self.0.is_empty() {
            Ok(value)
        } else {
            Err(self)
        }
    }
}

impl From<Problem> for Problems {
    fn from(p: Problem) -> Self {
        Self(vec![p])
    }
}

/// Components named in the count of the problems not listed.
const COMPONENTS_COUNTED: usize = 10;

impl fmt::Display for Problems {
    /// The first [`MAX_PROBLEMS_LISTED`] in full, the rest counted by the
    /// component they concern.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let n = self.0.len();
        for (i, p) in self.0.iter().take(MAX_PROBLEMS_LISTED).enumerate() {
            if i > 0 {
                writeln!(f)?;
            }
            write!(f, "{p}")?;
        }
        if n > MAX_PROBLEMS_LISTED {
            let mut by_component: BTreeMap<&str, usize> = BTreeMap::new();
            for p in &self.0[MAX_PROBLEMS_LISTED..] {
                *by_component
                    .entry(p.component.as_deref().unwrap_or("the board"))
                    .or_default() += 1;
            }
            let mut counts: Vec<String> = by_component
                .iter()
                .take(COMPONENTS_COUNTED)
                .map(|(c, k)| format!("{k} at `{c}`"))
                .collect();
            if by_component.len() > COMPONENTS_COUNTED {
                let rest: usize = by_component.values().skip(COMPONENTS_COUNTED).sum();
                counts.push(format!(
                    "{rest} at {} other components",
                    by_component.len() - COMPONENTS_COUNTED
                ));
            }
            write!(
                f,
                "\n… and {} more problems, not listed: {}",
                n - MAX_PROBLEMS_LISTED,
                counts.join(", ")
            )?;
        }
        if n > 1 {
            write!(f, "\n({n} problems)")?;
        }
        Ok(())
    }
}

impl std::error::Error for Problems {}

pub use super::number::number;
