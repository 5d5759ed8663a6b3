//! A part file run alone: one figure of a board that other boards in its
//! directory `include`. Alone it has open inputs (wired on the whole board),
//! pots with no setting (set by the whole board's sheet) and a sheet made
//! for the whole board; rather than listing each, the compiler says once
//! that this is a part and which board to run. The directory is read only
//! when a compile has failed with such problems.

use std::path::Path;

use super::{Compiler, Settings};
use crate::machine::board::{self, LoadedBoard};
use crate::machine::diagnostics::{Problem, Problems};

/// What the rest of a board would supply to a part run alone: the kinds
/// of problem that being a part explains.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub(super) enum Missing {
    /// An input wired on the whole board, open on the part.
    Input,
    /// A pot the whole board or its sheet sets.
    Setting,
    /// A sheet made for the whole board (its pots not on the part).
    Sheet,
}

impl Missing {
    fn describe(self) -> &'static str {
        match self {
            Self::Input => "its inputs from the rest of the board are open",
            Self::Setting => "pots have no setting",
            Self::Sheet => "the sheet is for the whole board",
        }
    }
}

impl Compiler<'_> {
    /// Marks the problem just recorded as one a part alone has.
    pub(super) fn missing(&mut self, what: Missing) {
        if let Some(last) = self.problems.0.len().checked_sub(1) {
            self.incomplete.push((last, what));
        }
    }

    /// The problems to report: as found, or, when the board is a part that
    /// sibling boards include and some problems come from running it alone,
    /// one problem saying so first, then only the problems the whole board
    /// would not explain.
    pub(super) fn failed(self, settings: &Settings) -> Problems {
        if self.incomplete.is_empty() {
            return self.problems;
        }
        let main = self.srcs[0];
        let boards = board::including_boards(&main.path);
        if boards.is_empty() {
            return self.problems;
        }
        let mut kinds: Vec<Missing> = self.incomplete.iter().map(|&(_, m)| m).collect();
        kinds.sort();
        kinds.dedup();
        let alone: Vec<&str> = kinds.iter().map(|m| m.describe()).collect();
        let names: Vec<String> = boards
            .iter()
            .filter_map(|b| b.file_name())
            .map(|n| n.display().to_string())
            .collect();
        let suggested = suggest(&boards, settings);
        let command = match settings.sheet_path() {
            Some(sheet) => format!(
                "anacomp run {} --pots {}",
                suggested.display(),
                sheet.display()
            ),
            None => format!("anacomp run {}", suggested.display()),
        };
        let (l, c) = main.position(main.text.find("Board").unwrap_or(0));
        let part = Problem::new(format!(
            "this is a part file of {}, not a board to run alone: {}",
            list(&names),
            list(&alone)
        ))
        .at(main, l, c)
        .with_hint(format!("run the whole board: `{command}`"));
        let explained: Vec<usize> = self.incomplete.iter().map(|&(i, _)| i).collect();
        let rest = self
            .problems
            .0
            .into_iter()
            .enumerate()
            .filter(|(i, _)| !explained.contains(i))
            .map(|(_, p)| p);
        Problems(std::iter::once(part).chain(rest).collect())
    }
}

/// The board to run: the first whose pots take every pot of the sheet in
/// use (a sheet fits one of the boards sharing a part), else the first.
fn suggest<'p>(boards: &'p [std::path::PathBuf], settings: &Settings) -> &'p Path {
    let fits = |whole: &LoadedBoard| {
        settings.sheet.is_none_or(|s| {
            s.sheet.pots.keys().all(|name| {
                whole
                    .file
                    .components
                    .iter()
                    .any(|c| c.as_pot().is_some_and(|p| &p.name == name))
            })
        })
    };
    boards
        .iter()
        .find(|b| board::load_board(b).is_ok_and(|whole| fits(&whole)))
        .unwrap_or(&boards[0])
}

/// `a`, `a and b`, `a, b and c`.
fn list<S: AsRef<str>>(items: &[S]) -> String {
    match items {
        [] => String::new(),
        [one] => one.as_ref().to_string(),
        [init @ .., last] => format!(
            "{} and {}",
            init.iter()
                .map(AsRef::as_ref)
                .collect::<Vec<_>>()
                .join(", "),
            last.as_ref()
        ),
    }
}
