//! Sections 4 and 5 of the report: every number the paper reports beside
//! the emulator's, and the forensic search for what the 1960 machine
//! computed ([`crate::paper::forensics::section`] writes their text).

use crate::paper;
use crate::paper::forensics::section::{self, Compared};

use super::{Boards, ReportError, Section};

/// The machine's answer to every number of the paper, on the shipped
/// sheets (Fig. 3 with its pots as shipped), in [`paper::NUMBERS`] order.
pub(super) fn stated(boards: &Boards) -> Result<Vec<Compared>, ReportError> {
    let numbers_of =
        |c: paper::Condition| -> Vec<paper::PaperNumber> { paper::of(c).copied().collect() };
    let mut stated = section::answer_all(
        &boards.fig3,
        &boards.as_shipped,
        &[],
        &numbers_of(paper::Condition::Fig3),
    )?;
    for (c, sheet) in [
        (paper::Condition::Cruise, &boards.cruise),
        (paper::Condition::Landing, &boards.landing),
    ] {
        stated.extend(section::answer_all(
            &boards.airplane,
            sheet,
            &[],
            &numbers_of(c),
        )?);
    }
    Ok(stated)
}

/// The section `number`: the table of the paper's numbers.
pub(super) fn section(number: usize, stated: &[Compared]) -> Section {
    Section::text(format!(
        "## {number}. Every number the paper reports, beside the emulator's\n\n{}\n",
        section::comparison(stated)
    ))
}

/// The section `number`: the forensic search.
pub(super) fn forensics(
    number: usize,
    boards: &Boards,
    stated: &[Compared],
    studies: &[crate::study::imperfections::Study],
) -> Result<Section, ReportError> {
    Ok(Section::text(format!(
        "## {number}. What the 1960 machine computed\n\n{}\n",
        section::forensics(
            &boards.airplane,
            &boards.cruise,
            &boards.landing,
            stated,
            studies
        )?
    )))
}
