//! How results are presented: the report's Markdown renders (every table
//! row has its header's column count, no negative zeros), charts keep the
//! interesting region in view, tick labels never read "-0", and a run's
//! banner says how it ended.

use std::sync::OnceLock;

use anacomp::machine::bookkeeping;
use anacomp::machine::engine;
use anacomp::paper::report::{self, Reproduction};
use anacomp::present::outcome;
use anacomp::present::plots::{self, YScale};
use anacomp::present::render::{self, Marker, Severity, Style};
use anacomp::study::Evaluation;
use anacomp::study::outcome::{Detail, FirstOverload, Outcome, Status};
use pulldown_cmark::{Event, Options, Parser, Tag, TagEnd};

use crate::helpers::{compile_with, fig3_path, load, root, run_text, small_board};

/// The one reproduction of this test binary (it takes a few seconds).
pub(crate) fn reproduction() -> &'static Reproduction {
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

/// A fig3 evaluation with mean square `y` and the given status.
fn evaluation(y: f64, status: Status) -> Evaluation {
    let detail = match status {
        Status::Overloaded => Detail::Overloaded(FirstOverload {
            component: "A3".into(),
            first_at: 1.0,
            peak: 120.0,
            peak_at: 1.0,
            reference: 100.0,
            others: 0,
        }),
        _ => Detail::None,
    };
    Evaluation {
        sets: vec![],
        outcome: Outcome {
            status,
            at: 1.0,
            detail,
        },
        mean_squares: vec![y],
        machine: vec![y],
        criteria: vec![],
        measured: None,
    }
}

#[test]
fn a_blow_up_near_a_stability_edge_does_not_squash_the_sweep() {
    let p = compile_with(&load(&fig3_path()), &[]).unwrap();
    let xs: Vec<f64> = (0..9).map(f64::from).collect();
    let ys = [1e6, 300.0, 50.0, 20.0, 10.0, 12.0, 30.0, 0.0, 0.0];
    let mut evals: Vec<Evaluation> = ys.iter().map(|&y| evaluation(y, Status::Settled)).collect();
    evals[7] = evaluation(0.0, Status::Diverged);
    evals[8] = evaluation(0.0, Status::Overloaded);
    let chart = plots::sweep_chart(&p, "K", "1", &[("K".into(), &xs, &evals)], "s".into());
    let panel = &chart.panels[0];
    let (lo, hi) = render::y_axis(panel).expect("a range");
    assert!((10.0..=40.0 + 1e-9).contains(&hi), "{lo}…{hi}");
    assert!(lo <= 0.0 && lo > -5.0, "{lo}…{hi}");
    assert!(
        panel.y_label.contains("clipped at 4× least"),
        "{}",
        panel.y_label
    );
    // Each cause its own mark, in the sweep's colour; the least value starred.
    let styles: Vec<Style> = panel.series.iter().map(|s| s.style).collect();
    assert!(styles.contains(&Style::Flagged(Marker::Triangle, Some(0))));
    assert!(styles.contains(&Style::Flagged(Marker::Square, Some(0))));
    let star = panel
        .series
        .iter()
        .find(|s| s.style == Style::Points(Marker::Star, Some(0)))
        .expect("optimum marked");
    assert_eq!((star.xs[0], star.ys[0]), (4.0, 10.0));
    // Full scale and log scale, by option.
    let full = plots::sweep_chart_with(
        &p,
        "K",
        "1",
        &[("K".into(), &xs, &evals)],
        "s".into(),
        YScale::Full,
        &[(0, "paper".into(), 5.0)],
    );
    let (_, hi) = render::y_axis(&full.panels[0]).unwrap();
    assert!(hi >= 1e6, "{hi}");
    assert!(
        full.panels[0]
            .series
            .iter()
            .any(|s| s.style == Style::Points(Marker::Diamond, None) && s.ys[0] == 12.0)
    );
    let log = plots::sweep_chart_with(
        &p,
        "K",
        "1",
        &[("K".into(), &xs, &evals)],
        "s".into(),
        YScale::Log,
        &[],
    );
    assert!(log.panels[0].log_y);
    for c in [chart, full, log] {
        render::render_png(&c).unwrap();
    }
}

#[test]
fn a_strip_far_beyond_the_machines_range_is_clipped_near_it() {
    let ys: Vec<f64> = (0..100).map(|i| f64::from(i).exp()).collect();
    assert_eq!(render::machine_range(&ys, 100.0), Some((-5.0, 120.0)));
    let inside: Vec<f64> = (0..100).map(|i| f64::from(i) - 50.0).collect();
    assert_eq!(render::machine_range(&inside, 100.0), None);
}

#[test]
fn tick_labels_never_read_minus_zero() {
    for span in [1e-9, 1e-3, 0.14, 1.0, 2.0, 200.0, 1e5, 1e9] {
        for v in [
            -0.0,
            -1e-17,
            -1e-12 * span,
            -0.04 * span,
            -0.004 * span,
            -0.0004 * span,
        ] {
            let t = render::tick_label(v, span);
            assert!(
                !(t.starts_with('-') && t[1..].chars().all(|c| c == '0' || c == '.')),
                "{v} over {span}: {t}"
            );
            assert!(!t.starts_with("-0e") && t != "-0", "{v}: {t}");
        }
    }
    assert_eq!(render::tick_label(-50.0, 200.0), "-50");
    assert_eq!(render::tick_label(0.12, 0.14), "0.12");
    assert_eq!(render::log_tick_label(0.01), "0.01");
    assert_eq!(render::log_tick_label(1e-5), "1e-5");
    assert_eq!(render::log_tick_label(200.0), "200");
}

/// The banner of a small board's run.
fn banner_of(components: &str, wires: &str, pots: &str, time: f64) -> (String, Severity) {
    let (p, r) = run_text(&small_board(components, wires, pots, r#""I""#, time));
    outcome::banner(&Outcome::of(&p, &r))
}

#[test]
fn the_banner_says_how_the_run_ended() {
    let refs = r#"Reference(name: "P100", polarity: Plus), Pot(name: "K"), Integrator(name: "I", inputs: [1])"#;
    // dI/dτ = I from 1 V: diverges.
    let (text, severity) = banner_of(
        r#"Integrator(name: "I", inputs: [1], ic: Volts(1.0)), Inverter(name: "N")"#,
        r#"("I", "N.in"), ("N", "I.in1")"#,
        "",
        100.0,
    );
    assert!(text.starts_with("DIVERGED at τ = "), "{text}");
    assert!(text.ends_with("; readings invalid"), "{text}");
    assert!(text.contains("at τ = "), "{text}");
    assert_eq!(severity, Severity::Failure);
    // A ramp of −100 V per macsec for 1.5 macsecs: overloads at τ = 1.
    let (text, severity) = banner_of(
        refs,
        r#"("P100", "K.in"), ("K", "I.in1")"#,
        r#""K": 1.0"#,
        1.5,
    );
    assert!(text.starts_with("OVERLOAD I first at τ = 1.0"), "{text}");
    assert!(text.contains("peak -150"), "{text}");
    assert_eq!(severity, Severity::Failure);
    // No meters and nothing wrong: runs its full length, as it means to.
    let (text, severity) = banner_of(
        refs,
        r#"("P100", "K.in"), ("K", "I.in1")"#,
        r#""K": 0.1"#,
        0.5,
    );
    assert_eq!(text, "ran its full length to τ = 0.5 macsecs");
    assert_eq!(severity, Severity::Ok);
    // Fig. 3 settles; its chart labels the meter with its reading.
    let p = compile_with(&load(&fig3_path()), &[]).unwrap();
    let run = engine::run(&p);
    let o = Outcome::of(&p, &run);
    let (text, severity) = outcome::banner(&o);
    assert!(text.starts_with("settled at τ = "), "{text}");
    assert_eq!(severity, Severity::Ok);
    let readings = bookkeeping::readings(&p, &run.meters);
    let chart = plots::run_chart(
        &p,
        (&run, &o),
        &readings,
        "Fig. 3".into(),
        "as shipped".into(),
    );
    assert_eq!(chart.banner, Some((text, severity)));
    let labels: Vec<&str> = chart
        .panels
        .iter()
        .flat_map(|panel| panel.series.iter().map(|s| s.label.as_str()))
        .collect();
    assert!(
        labels
            .iter()
            .any(|l| l.starts_with("M = -59.9") && l.contains("(∫x² dt = 479.3")),
        "{labels:?}"
    );
    render::render_png(&chart).unwrap();
}
