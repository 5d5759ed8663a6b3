//! How results are presented: the report's Markdown renders (every table
//! row has its header's column count, no negative zeros), charts keep the
//! interesting region in view, tick labels never read "-0", and a run's
//! banner says how it ended.

use std::sync::OnceLock;

use anacomp::report::{self, Reproduction};
use pulldown_cmark::{Event, Options, Parser, Tag, TagEnd};

use crate::helpers::root;

/// The one reproduction of this test binary (it takes a few seconds).
fn reproduction() -> &'static Reproduction {
    static REPRO: OnceLock<Reproduction> = OnceLock::new();
    REPRO.get_or_init(|| report::reproduce(&root().join("patchboards")).expect("reproduce"))
}

/// Cells of one table row as written: split at every `|` that is not
/// escaped, without the outer pipes.
fn raw_cells(line: &str) -> usize {
    let line = line.trim();
    let mut cells = 1;
    let mut escaped = false;
    let inner = line.strip_prefix('|').unwrap_or(line);
    let inner = inner.strip_suffix('|').unwrap_or(inner);
    for c in inner.chars() {
        match c {
            '\\' if !escaped => escaped = true,
            '|' if !escaped => cells += 1,
            _ => escaped = false,
        }
    }
    cells
}

/// Every table row's problem: its cell count (as the parser sees it, and
/// as written) against its header's.
fn table_problems(md: &str) -> Vec<String> {
    let mut problems = Vec::new();
    let mut columns = 0;
    let mut cells = 0;
    let mut tables = 0;
    let mut in_tables = Vec::new();
    for (event, range) in Parser::new_ext(md, Options::ENABLE_TABLES).into_offset_iter() {
        match event {
            Event::Start(Tag::Table(aligns)) => {
                in_tables.push(range.clone());
                columns = aligns.len();
                tables += 1;
            }
            Event::Start(Tag::TableHead | Tag::TableRow) => cells = 0,
            Event::Start(Tag::TableCell) => cells += 1,
            Event::End(TagEnd::TableHead | TagEnd::TableRow) => {
                let line = md[range].lines().next().unwrap_or("");
                let written = raw_cells(line);
                if cells != columns || written != columns {
                    problems.push(format!(
                        "table {tables}: {written} cells written ({cells} parsed) \
                         for {columns} columns: {line}"
                    ));
                }
            }
            _ => {}
        }
    }
    if tables == 0 {
        problems.push("no table parsed".into());
    }
    // A line that looks like a table row but is not in a table: its
    // header and delimiter row disagree.
    let mut offset = 0;
    for line in md.split_inclusive('\n') {
        if line.starts_with('|') && !in_tables.iter().any(|r| r.contains(&offset)) {
            problems.push(format!("not part of a table: {}", line.trim_end()));
        }
        offset += line.len();
    }
    problems
}

#[test]
fn every_report_table_row_has_its_headers_column_count() {
    let problems = table_problems(&reproduction().markdown);
    assert!(problems.is_empty(), "{}", problems.join("\n"));
}

#[test]
fn the_table_check_catches_an_unescaped_bar() {
    let bad = "| a | b |\n|---|---|\n| `|G|` | 1 |\n";
    assert!(!table_problems(bad).is_empty());
    let good = "| a | b |\n|---|---|\n| `\\|G\\|` | 1 |\n";
    let broken_header = "| a `|G|` | b |\n|---|---|\n| 1 | 2 |\n";
    assert!(!table_problems(broken_header).is_empty());
    assert!(
        table_problems(good).is_empty(),
        "{:?}",
        table_problems(good)
    );
}

/// Whether `text` shows a negative zero: "-0", "−0.000", "-0.0e0" …
fn negative_zeros(text: &str) -> Vec<String> {
    let chars: Vec<char> = text.chars().collect();
    let mut found = Vec::new();
    for i in 0..chars.len() {
        if chars[i] != '-' && chars[i] != '−' {
            continue;
        }
        // A minus as a sign: not after a letter or digit.
        if i > 0 && chars[i - 1].is_alphanumeric() {
            continue;
        }
        let mut j = i + 1;
        let mut digits = String::new();
        while j < chars.len() && (chars[j].is_ascii_digit() || chars[j] == '.') {
            digits.push(chars[j]);
            j += 1;
        }
        if j < chars.len() && chars[j] == 'e' {
            // Exponent: the mantissa decides.
        }
        if !digits.is_empty()
            && digits.chars().any(|c| c.is_ascii_digit())
            && digits.chars().all(|c| c == '0' || c == '.')
        {
            let end = (j + 12).min(chars.len());
            found.push(chars[i.saturating_sub(20)..end].iter().collect());
        }
    }
    found
}

#[test]
fn the_report_shows_no_negative_zero() {
    let found = negative_zeros(&reproduction().markdown);
    assert!(found.is_empty(), "negative zeros: {found:?}");
    assert_eq!(
        negative_zeros("x = -0.000 V"),
        vec!["x = -0.000 V".to_string()]
    );
    assert!(negative_zeros("K1=-0.2, K3 = 0, a-0 b").is_empty());
}
