//! The report's tables as a reader meets them (Issue 15, item 8): no
//! column with nothing in it, and a quantity that is exactly 0 printed as
//! 0 with no relative difference against it.

use anacomp::analysis::check;
use anacomp::paper::report::{linear, turbulence};
use anacomp::paper::table::{NONE, Table};

use crate::helpers::airplane;
use crate::presentation::reproduction;

/// A Markdown table row's cells, split at every `|` that is not escaped,
/// trimmed, without the outer pipes.
fn cells(line: &str) -> Vec<String> {
    let inner = line.trim();
    let inner = inner.strip_prefix('|').unwrap_or(inner);
    let inner = inner.strip_suffix('|').unwrap_or(inner);
    let mut out = vec![String::new()];
    let mut escaped = false;
    for c in inner.chars() {
        match c {
            '\\' if !escaped => {
                escaped = true;
                out.last_mut().expect("a cell").push(c);
            }
            '|' if !escaped => out.push(String::new()),
            _ => {
                escaped = false;
                out.last_mut().expect("a cell").push(c);
            }
        }
    }
    out.into_iter().map(|c| c.trim().to_string()).collect()
}

/// Every table of `md`: its header's cells and its rows' cells (the rule
/// line left out).
fn tables(md: &str) -> Vec<(Vec<String>, Vec<Vec<String>>)> {
    let mut out: Vec<(Vec<String>, Vec<Vec<String>>)> = Vec::new();
    let mut in_table = false;
    for line in md.lines() {
        if !line.starts_with('|') {
            in_table = false;
            continue;
        }
        if !in_table {
            out.push((cells(line), Vec::new()));
            in_table = true;
        } else if !line.starts_with("|---") {
            out.last_mut().expect("a table").1.push(cells(line));
        }
    }
    out
}

/// The rows of the first table whose header starts with `first` columns.
fn table_starting(md: &str, first: &[&str]) -> (Vec<String>, Vec<Vec<String>>) {
    tables(md)
        .into_iter()
        .find(|(h, _)| h.len() >= first.len() && h.iter().zip(first).all(|(a, b)| a == b))
        .unwrap_or_else(|| panic!("no table with columns {first:?}"))
}

/// The cell of `row` under the heading `column` (the first such heading).
fn at<'a>(header: &[String], row: &'a [String], column: &str) -> &'a str {
    let i = header
        .iter()
        .position(|h| h == column)
        .unwrap_or_else(|| panic!("no column {column}"));
    &row[i]
}

#[test]
fn no_report_table_has_a_column_with_nothing_in_it() {
    let md = &reproduction().markdown;
    let all = tables(md);
    assert!(all.len() > 10, "the report's tables: {}", all.len());
    for (header, rows) in &all {
        assert!(!rows.is_empty(), "a table without rows: {header:?}");
        for (c, name) in header.iter().enumerate() {
            let filled = rows
                .iter()
                .any(|r| r.get(c).is_some_and(|v| !v.is_empty() && v != NONE));
            assert!(
                filled,
                "column {name:?} of {header:?} is empty in every row"
            );
        }
    }
}

#[test]
fn the_linear_table_has_no_empty_gains_column_and_keeps_its_values() {
    let md = &reproduction().markdown;
    let (header, rows) = table_starting(md, &["board", "meter", "RK4"]);
    assert!(!header.iter().any(|h| h == "gains"), "{header:?}");
    // Fig. 3 and two settings of each flight condition, one row a meter.
    assert_eq!(rows.len(), 1 + 4 * 3);
    assert!(rows.iter().all(|r| r.len() == header.len()));
}

#[test]
fn a_meter_reading_exactly_zero_has_no_relative_difference_in_the_report() {
    // At K = 0 the autopilot does not move the elevator: η ≡ 0, so its
    // meter reads exactly 0 by every method, and two zeros agreeing say
    // nothing about the methods.
    let md = &reproduction().markdown;
    let (header, rows) = table_starting(md, &["board", "meter", "RK4"]);
    let eta = rows
        .iter()
        .find(|r| r[0] == "cruise K = (0, 0, 0, 0)" && r[1] == "eta")
        .expect("cruise η at K = 0");
    assert_eq!(at(&header, eta, "RK4"), "0");
    assert_eq!(at(&header, eta, "Lyapunov"), "0");
    assert_eq!(at(&header, eta, "RK4 − Lyapunov"), NONE);
    assert_eq!(at(&header, eta, "FD − Lyapunov"), NONE);
    // A meter that reads something keeps its differences.
    let n = rows
        .iter()
        .find(|r| r[0] == "cruise K = (0, 0, 0, 0)" && r[1] == "n")
        .expect("cruise n at K = 0");
    let d: f64 = at(&header, n, "RK4 − Lyapunov").parse().expect("a number");
    assert!(d < 1e-6, "{d}");
    // The spectra table: no change against an exponential mean square of 0.
    let (header, rows) = table_starting(md, &["condition", "variable", "exponential"]);
    let zeros: Vec<&Vec<String>> = rows
        .iter()
        .filter(|r| at(&header, r, "exponential") == "0")
        .collect();
    assert_eq!(zeros.len(), 2, "η at K = 0 in cruise and landing");
    for r in zeros {
        assert!(r[4] == NONE && r[6] == NONE, "{r:?}");
    }
    // Etkin's theorem on the machine: an interval 0 … 0 tests nothing.
    let (header, rows) = table_starting(md, &["board", "meter", "runs × macsecs"]);
    for r in rows {
        if at(&header, &r, "95 % interval") == "0 … 0" {
            assert_eq!(at(&header, &r, "inside"), NONE, "{r:?}");
        } else {
            assert!(["yes", "no"].contains(&at(&header, &r, "inside")), "{r:?}");
        }
    }
    // In no table a relative difference of zeros or a non-number.
    for (_, rows) in tables(md) {
        for c in rows.iter().flatten() {
            let bad = ["0.0e0", "NaN", "nan", "inf"].iter().any(|b| c.contains(b));
            assert!(!bad, "a table shows {c}");
        }
    }
}

#[test]
fn the_linear_section_built_on_a_check_shows_zero_as_zero_without_a_difference() {
    let p = airplane("cruise", [0.0; 4]);
    let c = check::check(&p).expect("the cruise board checks");
    let eta = c.meters.iter().find(|m| m.variable == "eta").expect("η");
    // Independent of the report: the elevator is not driven at K = 0.
    assert_eq!(eta.rk4, 0.0);
    let section = linear::section(6, &[("cruise".into(), c.clone())]).expect("judged");
    let md = &section.markdown;
    assert!(
        md.contains("| cruise | eta | 0 | 0 | 0 | — | — |"),
        "η row:\n{md}"
    );
    assert_eq!(linear::relative(eta, Some(0.0)), NONE);
    let n = c.meters.iter().find(|m| m.variable == "n").expect("n");
    assert_ne!(linear::relative(n, Some(n.rk4)), NONE);
    // Twice the Lyapunov value: half the larger, to two digits.
    assert_eq!(linear::relative(n, Some(2.0 * n.lyapunov)), "0.50");
}

#[test]
fn a_table_leaves_out_a_column_with_nothing_in_it() {
    let mut t = Table::new(["a", "b", "c", "d"]);
    t.row(["1", "", NONE, "x"]);
    t.row(["2", NONE, "", ""]);
    assert_eq!(t.markdown(), "| a | d |\n|---|---|\n| 1 | x |\n| 2 |  |\n");
    // A column with a value in one row stays, with its empty cells.
    let mut t = Table::new(["a", "b"]);
    t.row(["1", ""]);
    t.row(["2", "y"]);
    assert_eq!(t.markdown(), "| a | b |\n|---|---|\n| 1 |  |\n| 2 | y |\n");
    // Without rows nothing is known to be empty: the header stays whole.
    assert_eq!(Table::new(["a", "b"]).markdown(), "| a | b |\n|---|---|\n");
}

#[test]
fn an_interval_of_no_width_tests_nothing() {
    assert_eq!(turbulence::inside(Some((0.0, 0.0)), Some(0.0)), NONE);
    assert_eq!(turbulence::inside(Some((1.0, 2.0)), Some(1.5)), "yes");
    assert_eq!(turbulence::inside(Some((1.0, 2.0)), Some(2.5)), "no");
    assert_eq!(turbulence::inside(None, Some(1.0)), NONE);
}
