//! Text on the charts: glyphs placed by their bearings (not from the pen,
//! as plotters' own path draws them), legends that show every series,
//! y labels fitted to their panel, log ticks that do not crowd.

use ab_glyph::{Font, FontRef, PxScale, ScaleFont};
use anacomp::present::render::{self, typeset};
use plotters::style::FontStyle;

/// Noto Sans as the font file has it, independently of the renderer.
fn noto() -> FontRef<'static> {
    FontRef::try_from_slice(notosans::REGULAR_TTF).unwrap()
}

/// The leftmost column with more than half coverage.
fn ink_start(pixels: &[(i32, i32, f32)]) -> i32 {
    pixels
        .iter()
        .filter(|p| p.2 > 0.5)
        .map(|p| p.0)
        .min()
        .expect("inked")
}

#[test]
fn each_glyph_stands_at_the_pen_plus_its_bearing() {
    let font = noto();
    let scaled = font.as_scaled(PxScale::from(40.0));
    for (first, second) in [('m', 'e'), ('t', 'i'), (')', 'g'), ('(', 'm')] {
        let a = scaled.glyph_id(first);
        let b = scaled.glyph_id(second);
        let both = typeset::layout(&format!("{first}{second}"), FontStyle::Normal, 40.0);
        let alone = typeset::layout(&first.to_string(), FontStyle::Normal, 40.0);
        let second_only: Vec<_> = both
            .pixels
            .iter()
            .copied()
            .filter(|p| !alone.pixels.contains(p))
            .collect();
        let expected = scaled.h_advance(a) + scaled.kern(a, b) + scaled.h_side_bearing(b);
        let start = ink_start(&second_only) as f32;
        assert!(
            (start - expected).abs() <= 1.5,
            "{first}{second}: the second glyph's ink starts at {start}, the font puts it at {expected}"
        );
    }
    // A glyph with a wide bearing is not drawn from the pen.
    let i = typeset::layout("i", FontStyle::Normal, 40.0);
    let bearing = scaled.h_side_bearing(scaled.glyph_id('i'));
    assert!(bearing > 2.0);
    assert!((ink_start(&i.pixels) as f32 - bearing).abs() <= 1.5);
}

#[test]
fn a_line_is_its_advances_wide_and_its_size_tall() {
    let font = noto();
    let scaled = font.as_scaled(PxScale::from(16.0));
    let text = "machine time τ (macsecs)";
    let advances: f32 = text
        .chars()
        .map(|c| scaled.h_advance(scaled.glyph_id(c)))
        .sum();
    let set = typeset::layout(text, FontStyle::Normal, 16.0);
    assert!(
        (set.width - advances).abs() <= 1e-3 * advances,
        "{} vs {advances}",
        set.width
    );
    assert!((typeset::width(text, FontStyle::Normal, 16.0) - set.width).abs() < 1e-3);
    assert!((set.height - 16.0).abs() < 0.5, "{}", set.height);
    assert!(set.pixels.iter().all(|&(x, y, _)| x >= -1
        && x as f32 <= set.width + 1.0
        && y >= 0
        && y as f32 <= set.height + 1.0));
    // Bold is its own, wider face.
    assert!(typeset::width(text, FontStyle::Bold, 16.0) > set.width);
    assert!(
        typeset::layout("", FontStyle::Normal, 16.0)
            .pixels
            .is_empty()
    );
}

/// The labels of a crowded sweep panel: two curves, each with its
/// invalid-point causes, least value and the paper's optimum.
fn crowded(series: usize) -> Vec<String> {
    (0..series)
        .flat_map(|k| {
            let name = format!("K1 with K2 = 0.{k}, K3 = 250");
            [
                name.clone(),
                format!("{name}: unstable"),
                format!("{name}: not settled"),
                format!("{name}: overload at I_Q"),
                format!("{name}: least 0.03647 at K1 = 0.2250"),
                format!("{name}: paper's optimum: K1 = 0.4400"),
            ]
        })
        .collect()
}

#[test]
fn a_legend_shows_every_entry_shrinking_and_wrapping_to_columns() {
    let (width, height) = (render::LEGEND_WIDTH as i32 - 4, 280);
    for series in [1, 2, 3, 4, 5] {
        let labels = crowded(series);
        let refs: Vec<&str> = labels.iter().map(String::as_str).collect();
        let fit = render::legend_layout(&refs, width, height);
        assert_eq!(fit.left_out, 0, "{series} series: {fit:?}");
        assert_eq!(fit.entries.len(), labels.len());
        // Every word of every label is drawn (a mark's without its series'
        // name when the series has an entry, the colour saying which), each
        // line within its column and every entry within the box.
        let column = (width / fit.columns as i32 - 36) as f32;
        for ((lines, col, top), label) in fit.entries.iter().zip(&labels) {
            let shown = lines.join(" ");
            assert!(
                shown == *label || label.ends_with(&format!(": {shown}")),
                "{shown} for {label}"
            );
            assert!(*col < fit.columns);
            assert!(top + (1.2 * fit.size).round() as i32 * lines.len() as i32 <= height);
            for l in lines {
                assert!(
                    typeset::width(l, FontStyle::Normal, fit.size) <= column,
                    "{l}"
                );
            }
        }
    }
    // A short legend keeps the largest type in one column.
    let fit = render::legend_layout(&["seed 1", "mean of 8 runs"], width, height);
    assert_eq!((fit.size, fit.columns), (15.0, 1));
    // Far more than a panel can hold: as many as fit, and the count of the rest.
    let labels = crowded(20);
    let refs: Vec<&str> = labels.iter().map(String::as_str).collect();
    let fit = render::legend_layout(&refs, width, height);
    assert!(fit.left_out > 0);
    assert_eq!(fit.entries.len() + fit.left_out, labels.len());
}

#[test]
fn a_long_y_label_shrinks_then_wraps_to_fit_its_panel() {
    let (size, lines) = render::y_label_lines("S_N output (V)", 230);
    assert_eq!((size, lines.len()), (18.0, 1));
    let long = "mean square of q in (rad/s)², clipped at 4× least";
    let (size, lines) = render::y_label_lines(long, 230);
    assert!(size >= 12.0 && lines.len() <= 2, "{size} {lines:?}");
    assert_eq!(lines.join(" "), long);
    for l in &lines {
        assert!(typeset::width(l, FontStyle::Normal, size) <= 230.0, "{l}");
    }
    let absurd = "x".repeat(20) + &" very long words".repeat(20);
    let (_, lines) = render::y_label_lines(&absurd, 230);
    assert_eq!(lines.len(), 2);
    assert!(lines[1].ends_with('…'));
}

#[test]
fn log_ticks_are_labelled_at_one_two_five_or_at_powers_of_ten() {
    // One decade: 1, 2, 5, 10 of the digits plotters ticks.
    let labelled: Vec<f64> = (1..=10)
        .map(f64::from)
        .filter(|&v| render::labels_log_tick(v, 1.0, 10.0))
        .collect();
    assert_eq!(labelled, [1.0, 2.0, 5.0, 10.0]);
    // Many decades: only the powers of ten.
    assert!(render::labels_log_tick(1e-5, 1e-7, 1e-1));
    assert!(render::labels_log_tick(1000.0, 1e-7, 1e4));
    assert!(!render::labels_log_tick(2e-5, 1e-7, 1e-1));
    assert!(!render::labels_log_tick(0.0, 1e-7, 1e-1));
}

mod time_axis {
    use std::path::Path;

    use anacomp::machine::board;
    use anacomp::machine::bookkeeping;
    use anacomp::machine::engine;
    use anacomp::present::plots;
    use anacomp::present::render::{self, TimeAxis};
    use anacomp::study;

    use crate::helpers::{airplane, compile_text, root};

    /// `x`, within rounding of `y`.
    fn close(x: f64, y: f64) -> bool {
        (x - y).abs() <= 1e-12 * y.abs().max(1.0)
    }

    #[test]
    fn a_run_chart_spans_the_runs_end_times_the_axis_factor() {
        let p = airplane("cruise", [0.0; 4]);
        let run = engine::run(&p);
        let readings = bookkeeping::readings(&p, &run.meters);
        assert!(run.time > 100.0, "{}", run.time);
        // Cruise: 10 airsecs and 1/9.53 s per macsec.
        for (axis, factor, label) in [
            (TimeAxis::Machine, 1.0, "machine time τ (macsecs)"),
            (TimeAxis::Problem, 10.0, "problem time (airsec)"),
            (TimeAxis::Real, 0.1049317943, "real time (s)"),
        ] {
            let scale = axis.scale(&p.time).unwrap();
            assert_eq!(scale.per_macsec, factor);
            let chart = scale.applied(plots::run_chart(
                &p,
                (&run, &anacomp::study::Outcome::of(&p, &run)),
                &readings,
                "t".into(),
                "s".into(),
            ));
            let (lo, hi) = render::x_axis(&chart);
            assert_eq!(lo, 0.0);
            assert!(
                close(hi, run.time * factor),
                "{axis:?}: {hi} vs {}",
                run.time * factor
            );
            assert_eq!(chart.x_label, label);
            // The meters' panels move with the rest.
            assert!(chart.panels.iter().all(|panel| {
                panel
                    .series
                    .iter()
                    .all(|s| s.xs.last().is_some_and(|&x| close(x, run.time * factor)))
            }));
        }
    }

    #[test]
    fn a_transient_chart_spans_its_time_times_the_axis_factor() {
        let p = airplane("landing", [0.0; 4]);
        let request = study::transient_request(&p, 30.0).unwrap();
        let runs: Vec<plots::TransientRun> = (0..2)
            .map(|k| {
                let run = engine::run_with(&p, &request);
                let outcome = anacomp::study::outcome::Outcome::of(&p, &run);
                (format!("run {k}"), run.trace, outcome)
            })
            .collect();
        for axis in [TimeAxis::Machine, TimeAxis::Problem, TimeAxis::Real] {
            let scale = axis.scale(&p.time).unwrap();
            let chart = scale.applied(plots::transient_chart(&p, &runs, String::new()));
            let (lo, hi) = render::x_axis(&chart);
            assert_eq!(lo, 0.0);
            assert!(close(hi, 30.0 * scale.per_macsec), "{axis:?}: {hi}");
            assert_eq!(chart.x_label, scale.label);
        }
    }

    const NO_TIME: &str = r#"Board(
    title: "no time scale",
    components: [Reference(name: "R", polarity: Plus), Pot(name: "K"), Integrator(name: "I", inputs: [1])],
    wires: [("R", "K.in"), ("K", "I.in1")],
    pots: { "K": 0.5 },
    machine: (max_time: 10.0),
)"#;

    #[test]
    fn real_time_is_refused_for_a_board_that_declares_no_time_scale() {
        let p = compile_text(NO_TIME).unwrap();
        assert!(!p.time.declared);
        let why = TimeAxis::Real.scale(&p.time).unwrap_err();
        assert_eq!(why, render::AxisError::NoTimeScale);
        assert!(
            why.to_string()
                .contains("--time-axis real: the board declares no time scale"),
            "{why}"
        );
        // Machine and problem time (one second per macsec, by default) serve.
        assert_eq!(TimeAxis::Problem.scale(&p.time).unwrap().per_macsec, 1.0);
        // A sheet's time scale declares it.
        let b = board::parse_board(NO_TIME, Path::new("t.ron")).unwrap();
        let s = board::parse_sheet(
            r#"PotSheet(title: "s", time: (problem_per_macsec: 2.0, problem_unit: "s", real_seconds_per_macsec: 0.5))"#,
            Path::new("s.ron"),
        )
        .unwrap();
        let p = anacomp::machine::compiler::compile(
            &b,
            &anacomp::machine::compiler::Settings {
                sheet: Some(&s),
                ..Default::default()
            },
        )
        .unwrap();
        assert_eq!(TimeAxis::Real.scale(&p.time).unwrap().per_macsec, 0.5);
    }

    #[test]
    fn the_command_line_refuses_real_time_before_running_and_takes_the_others() {
        let dir = tempfile::tempdir().unwrap();
        let board = dir.path().join("no_time.ron");
        std::fs::write(&board, NO_TIME).unwrap();
        let out = assert_cmd::Command::cargo_bin("anacomp")
            .unwrap()
            .args([
                "run",
                board.to_str().unwrap(),
                "--time-axis",
                "real",
                "--out",
            ])
            .arg(dir.path())
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(2));
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(
            stderr.contains("the board declares no time scale"),
            "{stderr}"
        );
        assert!(out.stdout.is_empty(), "nothing ran");
        let airplane = root().join("patchboards/airplane.ron");
        for axis in ["problem", "real"] {
            assert_cmd::Command::cargo_bin("anacomp")
                .unwrap()
                .args([
                    "transient",
                    airplane.to_str().unwrap(),
                    "--vary",
                    "K3=0,250",
                ])
                .args(["--time-axis", axis, "--out"])
                .arg(dir.path())
                .assert()
                .success();
        }
    }
}
