//! Hostile inputs: maps with a key given twice, files too large or not
//! files at all, charts with nothing finite to draw or absurd text, output
//! names and directories, stale temporary files, and a seeded slice of the
//! fuzz driver. Every test checks the message the user would read.

use std::path::{Path, PathBuf};

use anacomp::machine::board::{self, MAX_FILE_BYTES};

/// Line and column (1-based, columns in characters) of byte `offset` of
/// `text`, counted here independently of the library.
fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let before = &text[..offset];
    let line = before.lines().count().max(1) + usize::from(before.ends_with('\n'));
    let col = before.chars().rev().take_while(|&c| c != '\n').count() + 1;
    (line, col)
}

/// Asserts that `message` is placed at `file:line:col` where the column is
/// at the last occurrence of the key in `text` (the duplicate) or at most
/// its length past it (the parser reports the key it has just read).
fn assert_at_duplicate(message: &str, file: &str, text: &str, key: &str) {
    let quoted = format!("\"{key}\"");
    let (line, col) = line_col(text, text.rfind(&quoted).expect("the key"));
    let prefix = format!("{file}:{line}:");
    let rest = message
        .strip_prefix(&prefix)
        .unwrap_or_else(|| panic!("expected {prefix}…, got: {message}"));
    let reported: usize = rest
        .split(':')
        .next()
        .and_then(|c| c.parse().ok())
        .unwrap_or_else(|| panic!("no column in: {message}"));
    assert!(
        (col..=col + quoted.len()).contains(&reported),
        "column {reported} is not at the duplicate key (column {col}): {message}"
    );
    assert!(
        message.contains(&format!("duplicate key {quoted}")),
        "the key is not named: {message}"
    );
}

const BOARD: &str = r#"Board(
    title: "dup",
    components: [Reference(name: "R", polarity: Plus), Pot(name: "F")],
    wires: [("R", "F.in")],
    pots: {"F": 1.0, "F": 0.25},
)"#;

#[test]
fn a_pot_given_twice_on_a_board_is_refused_at_the_second() {
    let e = board::parse_board(BOARD, Path::new("dup.ron"))
        .expect_err("duplicate pot")
        .to_string();
    assert_at_duplicate(&e, "dup.ron", BOARD, "F");
    assert!(e.starts_with("dup.ron:5:"), "{e}");
}

/// A valid sheet with every kind of map, one entry per line.
const SHEET: &str = r#"PotSheet(
    title: "every map",
    pots: {
        "P1": 0.5,
        "P2": 0.25,
    },
    scales: {
        "x": 5.0,
        "v": -5.0,
    },
    parameters: {
        "K1": (value: 0.0, pot_per_unit: 0.5),
        "K2": (value: 1.0, pot_per_unit: 0.1),
    },
    search: {
        "K1": (0.0, 1.0),
        "K2": (-1.0, 1.0),
    },
    criteria: [(
        name: "R",
        source: "test",
        machine_weights: {
            "m1": 1.0,
            "m2": 2.0,
        },
        physical_weights: {
            "m1": 3.0,
            "m2": 4.0,
        },
    )],
)"#;

#[test]
fn every_map_of_a_sheet_refuses_a_key_given_twice() {
    board::parse_sheet(SHEET, Path::new("sheet.ron")).expect("the sheet as written is valid");
    // In each map in turn, the second key is renamed to the first.
    for (first, second_key) in [
        ("\"P1\": 0.5", "\"P2\": 0.25"),
        ("\"x\": 5.0", "\"v\": -5.0"),
        ("\"K1\": (value: 0.0", "\"K2\": (value: 1.0"),
        ("\"K1\": (0.0, 1.0)", "\"K2\": (-1.0, 1.0)"),
        ("\"m1\": 1.0", "\"m2\": 2.0"),
        ("\"m1\": 3.0", "\"m2\": 4.0"),
    ] {
        let key = first.split('"').nth(1).unwrap();
        let other = second_key.split('"').nth(1).unwrap();
        let renamed = second_key.replace(other, key);
        let text = SHEET.replacen(second_key, &renamed, 1);
        let e = board::parse_sheet(&text, Path::new("sheet.ron"))
            .expect_err("duplicate key")
            .to_string();
        // The duplicate is the occurrence on the renamed line.
        let at = text.find(&renamed).unwrap();
        let (line, col) = line_col(&text, at);
        assert!(
            e.starts_with(&format!("sheet.ron:{line}:")),
            "{renamed}: expected line {line}: {e}"
        );
        let reported: usize = e.split(':').nth(2).unwrap().parse().unwrap();
        assert!(
            (col..=col + key.len() + 2).contains(&reported),
            "{renamed}: column {reported}, key at {col}: {e}"
        );
        assert!(e.contains(&format!("duplicate key \"{key}\"")), "{e}");
        assert!(e.contains("not a valid pot sheet"), "{e}");
    }
}

#[test]
fn a_field_given_twice_is_refused_too() {
    let text = BOARD.replace(
        r#"title: "dup","#,
        "title: \"dup\",\n    machine: (step: 0.01, step: 0.02),",
    );
    let text = text.replace(r#""F": 0.25"#, r#""G": 0.25"#);
    let e = board::parse_board(&text, Path::new("dup.ron"))
        .expect_err("duplicate field")
        .to_string();
    let (line, col) = line_col(&text, text.rfind("step").unwrap());
    assert!(e.starts_with(&format!("dup.ron:{line}:{col}:")), "{e}");
    assert!(
        e.contains("duplicate field named `step` in `MachineSpec`"),
        "{e}"
    );
}

/// Writes `files` (name, text) into a fresh directory.
fn files(list: &[(&str, &str)]) -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    for (name, text) in list {
        std::fs::write(dir.path().join(name), text).unwrap();
    }
    dir
}

const MAIN: &str = r#"Board(
    title: "main",
    include: ["a.ron", "b.ron"],
    components: [Reference(name: "R", polarity: Plus)],
    pots: {
        "PA": 0.5,
    },
)"#;

fn part(pot: &str) -> String {
    format!(
        "Board(\n    title: \"part\",\n    components: [Pot(name: \"X{pot}\")],\n    pots: {{\n        \"{pot}\": 0.1,\n    }},\n)"
    )
}

#[test]
fn a_pot_set_in_the_board_and_in_a_part_names_both_files() {
    let dir = files(&[
        ("main.ron", MAIN),
        ("a.ron", &part("PA")),
        ("b.ron", &part("PB")),
    ]);
    let e = board::load_board(&dir.path().join("main.ron"))
        .expect_err("pot in two files")
        .to_string();
    let a = dir.path().join("a.ron");
    let main = dir.path().join("main.ron");
    // The part's entry is on line 5, column 9; the board's on line 6, column 9.
    assert!(
        e.starts_with(&format!(
            "{}:5:9: `PA`: pot `PA` is set here and also in {}:6:9",
            a.display(),
            main.display()
        )),
        "{e}"
    );
    assert!(e.contains("hint: set each pot in one file"), "{e}");
}

#[test]
fn a_pot_set_in_two_parts_names_both_parts() {
    let dir = files(&[
        ("main.ron", MAIN),
        ("a.ron", &part("PC")),
        ("b.ron", &part("PC")),
    ]);
    let e = board::load_board(&dir.path().join("main.ron"))
        .expect_err("pot in two parts")
        .to_string();
    let (a, b) = (dir.path().join("a.ron"), dir.path().join("b.ron"));
    assert!(
        e.starts_with(&format!(
            "{}:5:9: `PC`: pot `PC` is set here and also in {}:5:9",
            b.display(),
            a.display()
        )),
        "{e}"
    );
}

#[test]
fn a_measure_declared_in_the_board_and_in_a_part_names_both_files() {
    // It used to be replaced silently by the part's.
    let main = "Board(\n    title: \"main\",\n    include: [\"a.ron\"],\n    components: [Reference(name: \"R\", polarity: Plus)],\n    measures: {\n        \"top\": \"peak(R)\",\n    },\n)";
    let part =
        "Board(\n    title: \"part\",\n    measures: {\n      \"top\": \"final(R)\",\n    },\n)";
    let dir = files(&[("main.ron", main), ("a.ron", part)]);
    let e = board::load_board(&dir.path().join("main.ron"))
        .expect_err("measure in two files")
        .to_string();
    let (a, m) = (dir.path().join("a.ron"), dir.path().join("main.ron"));
    assert!(
        e.starts_with(&format!(
            "{}:4:7: `top`: measure `top` is declared here and also in {}:6:9",
            a.display(),
            m.display()
        )),
        "{e}"
    );
    assert!(e.contains("hint: declare each measure in one file"), "{e}");
}

#[test]
fn parts_with_distinct_pots_merge() {
    let dir = files(&[
        ("main.ron", MAIN),
        ("a.ron", &part("PB")),
        ("b.ron", &part("PC")),
    ]);
    let b = board::load_board(&dir.path().join("main.ron")).unwrap_or_else(|e| panic!("{e}"));
    let pots: Vec<(&str, f64)> = b.file.pots.iter().map(|(k, v)| (k.as_str(), *v)).collect();
    assert_eq!(pots, [("PA", 0.5), ("PB", 0.1), ("PC", 0.1)]);
}

/// A board that includes `include`, from a file in a fresh directory.
fn including(include: &str) -> (tempfile::TempDir, PathBuf, String) {
    let text = format!("Board(\n    title: \"inc\",\n    include: [{include:?}],\n)");
    let dir = files(&[("main.ron", &text)]);
    let path = dir.path().join("main.ron");
    (dir, path, text)
}

#[test]
fn an_endless_include_is_refused_before_it_is_read() {
    assert_eq!(MAX_FILE_BYTES, 4 << 20);
    // A device is refused before a byte is read (it would never end).
    let (_dir, path, _) = including("/dev/zero");
    let e = board::load_board(&path).expect_err("/dev/zero").to_string();
    assert!(
        e.starts_with(&format!(
            "{}:3:15: cannot read /dev/zero: it is a device, not a patchboard part",
            path.display()
        )),
        "{e}"
    );
}

#[test]
fn an_endless_board_or_sheet_is_refused_before_it_is_read() {
    // /dev/zero never ends: a device is refused before a byte is read.
    let e = board::load_board(Path::new("/dev/zero"))
        .unwrap_err()
        .to_string();
    assert!(
        e.starts_with("cannot read /dev/zero: it is a device, not a patchboard"),
        "{e}"
    );
    let e = board::load_sheet(Path::new("/dev/zero"))
        .unwrap_err()
        .to_string();
    assert!(
        e.starts_with("cannot read /dev/zero: it is a device, not a pot sheet"),
        "{e}"
    );
}

#[test]
fn the_size_limit_is_exact() {
    // A valid board padded with a comment to exactly the limit loads; one
    // byte more is refused.
    let body = "Board(title: \"big\")\n//";
    let fill = MAX_FILE_BYTES as usize - body.len() - 1;
    let at_limit = format!("{body}{}\n", "x".repeat(fill));
    assert_eq!(at_limit.len() as u64, MAX_FILE_BYTES);
    let dir = files(&[
        ("limit.ron", &at_limit),
        ("over.ron", &format!("{at_limit} ")),
    ]);
    board::load_board(&dir.path().join("limit.ron")).unwrap_or_else(|e| panic!("{e}"));
    let over = dir.path().join("over.ron");
    let e = board::load_board(&over).unwrap_err().to_string();
    assert!(
        e.starts_with(&format!(
            "{} is larger than 4 MiB: not a patchboard",
            over.display()
        )),
        "{e}"
    );
}

#[test]
fn a_directory_is_not_a_board() {
    let dir = tempfile::tempdir().unwrap();
    let e = board::load_board(dir.path()).unwrap_err().to_string();
    assert!(
        e.starts_with(&format!(
            "cannot read {}: it is a directory, not a patchboard",
            dir.path().display()
        )),
        "{e}"
    );
    let (_d, path, _) = including(".");
    let e = board::load_board(&path).unwrap_err().to_string();
    assert!(
        e.contains(&format!(
            "{}:3:15: cannot read {}: it is a directory, not a patchboard part",
            path.display(),
            path.parent().unwrap().join(".").display()
        )),
        "{e}"
    );
}

#[cfg(unix)]
#[test]
fn a_pipe_is_refused_without_waiting_for_a_writer() {
    let dir = tempfile::tempdir().unwrap();
    let fifo = dir.path().join("pipe.ron");
    let made = std::process::Command::new("mkfifo")
        .arg(&fifo)
        .status()
        .expect("mkfifo runs");
    assert!(made.success());
    let e = board::load_sheet(&fifo).unwrap_err().to_string();
    assert!(
        e.starts_with(&format!(
            "cannot read {}: it is a pipe (FIFO), not a pot sheet",
            fifo.display()
        )),
        "{e}"
    );
}

#[test]
fn a_missing_or_binary_include_is_placed_at_its_entry() {
    let (dir, path, _) = including("nowhere.ron");
    let e = board::load_board(&path).unwrap_err().to_string();
    let missing = dir.path().join("nowhere.ron");
    assert!(
        e.starts_with(&format!(
            "{}:3:15: cannot read {}: No such file or directory",
            path.display(),
            missing.display()
        )),
        "{e}"
    );
    std::fs::write(dir.path().join("binary.ron"), b"Board(title: \"\xff\")").unwrap();
    let (_d2, path, _) = including(dir.path().join("binary.ron").to_str().unwrap());
    let e = board::load_board(&path).unwrap_err().to_string();
    assert!(
        e.contains(
            "binary.ron: it is not UTF-8 text (line 1, column 15 is not), so not a patchboard part"
        ),
        "{e}"
    );
}

mod charts {
    //! Charts with nothing finite, absurd ranges, huge strings and many
    //! panels: each renders (no hang, no panic) to an image of the right
    //! size.

    use anacomp::machine::board;
    use anacomp::machine::compiler::{self, Settings};
    use anacomp::machine::engine::Trace;
    use anacomp::present::plots;
    use anacomp::present::render::{
        self, Chart, MAX_PANELS, MAX_TEXT_CHARS, PANEL_HEIGHT, Panel, Series, Style, TITLE_HEIGHT,
        WIDTH,
    };
    use anacomp::study::{Evaluation, Outcome};
    use image::RgbImage;

    use crate::helpers::fig3_path;

    fn chart(panels: Vec<Panel>) -> Chart {
        Chart {
            title: "robustness".into(),
            subtitle: "test".into(),
            x_label: "x".into(),
            panels,
            ..Chart::default()
        }
    }

    fn panel(series: Vec<Series>) -> Panel {
        Panel {
            y_label: "y".into(),
            series,
            limits: vec![100.0, -100.0],
            ..Panel::default()
        }
    }

    /// Renders and decodes; checks the image size for `panels` strips.
    fn render(c: &Chart, panels: usize) -> RgbImage {
        let png = render::render_png(c).unwrap_or_else(|e| panic!("{e}"));
        let img = image::load_from_memory_with_format(&png, image::ImageFormat::Png)
            .expect("a PNG")
            .to_rgb8();
        assert_eq!(img.width(), WIDTH);
        assert_eq!(img.height(), TITLE_HEIGHT + PANEL_HEIGHT * panels as u32);
        img
    }

    /// Near-black pixels in the middle of the first panel's plotting area,
    /// where the "no finite data" note is written and nothing else black is
    /// drawn (grid lines are light grey, series coloured, the legend sits
    /// in the upper right).
    fn dark_pixels_mid_panel(img: &RgbImage) -> usize {
        let (x0, x1) = (WIDTH * 35 / 100, WIDTH * 65 / 100);
        let (y0, y1) = (TITLE_HEIGHT + 100, TITLE_HEIGHT + 160);
        (y0..y1)
            .flat_map(|y| (x0..x1).map(move |x| (x, y)))
            .filter(|&(x, y)| img.get_pixel(x, y).0.iter().all(|&c| c < 80))
            .count()
    }

    #[test]
    fn a_chart_without_finite_data_says_so() {
        let xs: Vec<f64> = (0..50).map(f64::from).collect();
        for ys in [
            vec![f64::NAN; 50],
            vec![f64::INFINITY; 50],
            (0..50)
                .map(|i| {
                    if i % 2 == 0 {
                        f64::NAN
                    } else {
                        f64::NEG_INFINITY
                    }
                })
                .collect(),
        ] {
            let img = render(
                &chart(vec![panel(vec![Series::line("s", xs.clone(), ys)])]),
                1,
            );
            assert!(dark_pixels_mid_panel(&img) > 50, "no note drawn");
        }
        // Empty series, no series, no panels at all.
        let empty = Series::line("empty", vec![], vec![]);
        for c in [
            chart(vec![panel(vec![empty])]),
            chart(vec![panel(vec![])]),
            chart(vec![]),
        ] {
            let img = render(&c, 1);
            assert!(dark_pixels_mid_panel(&img) > 50, "no note drawn");
        }
        // Finite ordinates at non-finite abscissae are not drawable either.
        let img = render(
            &chart(vec![panel(vec![Series::line(
                "s",
                vec![f64::NAN, f64::INFINITY],
                vec![1.0, 2.0],
            )])]),
            1,
        );
        assert!(dark_pixels_mid_panel(&img) > 50);
    }

    #[test]
    fn a_zigzag_stays_inside_its_panel() {
        // Held noise: a sharp angle at every point. A thick polyline's
        // mitres, uncapped on the inner side of such angles, used to throw
        // spikes far outside the panel, up into the title band.
        let xs: Vec<f64> = (0..2000).map(f64::from).collect();
        let ys: Vec<f64> = (0..2000)
            .map(|i| if i % 2 == 0 { 1.0 } else { -1.0 } * (1.0 + (i % 7) as f64))
            .collect();
        let img = render(&chart(vec![panel(vec![Series::line("zigzag", xs, ys)])]), 1);
        let line = image::Rgb([31u8, 119, 180]);
        let stray = (0..TITLE_HEIGHT)
            .flat_map(|y| (0..WIDTH).map(move |x| (x, y)))
            .filter(|&(x, y)| *img.get_pixel(x, y) == line)
            .count();
        assert_eq!(stray, 0, "line pixels in the title band");
    }

    #[test]
    fn a_chart_with_data_has_no_note() {
        // The line runs along the bottom of the panel, away from the note.
        let xs = vec![0.0, 1.0, 2.0];
        let img = render(
            &chart(vec![panel(vec![Series::line(
                "s",
                xs,
                vec![0.0, 0.0, 1e-6],
            )])]),
            1,
        );
        assert_eq!(dark_pixels_mid_panel(&img), 0);
    }

    #[test]
    fn a_sweep_where_every_point_is_refused_renders() {
        // The chart of `sweep … --vary K3=2000:3000:500` with every point
        // refused: every value NaN, every point marked invalid.
        let b = board::load_board(&fig3_path()).unwrap();
        let p = compiler::compile(&b, &Settings::default()).unwrap();
        let xs = [2000.0, 2500.0, 3000.0];
        let evals: Vec<Evaluation> = xs
            .iter()
            .map(|&x| Evaluation {
                sets: vec![("K3".into(), x)],
                outcome: Outcome::refused("pot past 1.0000".into()),
                mean_squares: vec![],
                machine: vec![],
                criteria: vec![],
                measured: None,
            })
            .collect();
        let c = plots::sweep_chart(&p, "K3", "1", &[("K3".into(), &xs, &evals)], "s".into());
        let img = render(&c, c.panels.len());
        assert!(dark_pixels_mid_panel(&img) > 50);
    }

    #[test]
    fn a_run_that_recorded_nothing_renders() {
        // `run fig3_etkin.ron --step 1000`: the run diverges in its first
        // step and the trace has channels but no samples.
        let b = board::load_board(&fig3_path()).unwrap();
        let p = compiler::compile(&b, &Settings::default()).unwrap();
        let trace = Trace {
            channels: p.recorder.clone(),
            times: vec![],
            values: vec![vec![]; p.recorder.len()],
            extremes: vec![vec![]; p.recorder.len()],
        };
        let c = render::trace_chart(&p, &trace, "step 1000".into());
        render(&c, p.recorder.len());
    }

    #[test]
    fn absurd_ranges_render() {
        let xs = vec![0.0, 1.0, 2.0, 3.0];
        let cases: Vec<(Vec<f64>, Vec<f64>)> = vec![
            (xs.clone(), vec![1.0, f64::INFINITY, -f64::INFINITY, 2.0]),
            (xs.clone(), vec![-1e308, 1e308, f64::MAX, f64::MIN]),
            (xs.clone(), vec![1e300, 1e300, 1e300, 1e300]),
            (xs.clone(), vec![0.0, 1e-300, 0.0, 1e-300]),
            (xs.clone(), vec![1.0, 1.0 + 1e-300, 1.0, 1.0]),
            (xs.clone(), vec![1e-320, 2e-320, 5e-324, 0.0]),
            (xs.clone(), vec![1e10, 1e10 + 1e-5, 1e10, 1e10]),
            (
                vec![0.0, f64::INFINITY, 1e308, -1e308],
                vec![1.0, 2.0, 3.0, 4.0],
            ),
            (vec![5.0; 4], vec![1.0, 2.0, 3.0, 4.0]),
            (
                vec![1e-300, 2e-300, 3e-300, 4e-300],
                vec![1.0, 2.0, 3.0, 4.0],
            ),
        ];
        for (xs, ys) in cases {
            let invalid = Series {
                label: "invalid".into(),
                xs: xs.clone(),
                ys: vec![0.0; xs.len()],
                style: Style::Flagged(render::Marker::Cross, None),
            };
            let dots = Series {
                style: Style::LineDots,
                ..Series::line("dots", xs.clone(), ys.clone())
            };
            render(
                &chart(vec![panel(vec![Series::line("s", xs, ys), dots, invalid])]),
                1,
            );
        }
    }

    #[test]
    fn strings_are_cut_to_the_limit() {
        assert_eq!(MAX_TEXT_CHARS, 200);
        let short = "µ".repeat(MAX_TEXT_CHARS);
        assert_eq!(render::clip(&short), short);
        let long = "µ".repeat(300_000);
        let cut = render::clip(&long);
        assert_eq!(cut.chars().count(), MAX_TEXT_CHARS);
        assert_eq!(cut, format!("{}…", "µ".repeat(MAX_TEXT_CHARS - 1)));
        assert_eq!(render::clip(""), "");
    }

    #[test]
    fn a_chart_of_huge_strings_renders() {
        let unit = "m".repeat(300_000);
        let c = Chart {
            title: unit.clone(),
            subtitle: unit.clone(),
            x_label: unit.clone(),
            banner: Some((unit.clone(), render::Severity::Failure)),
            log_x: false,
            panels: vec![Panel {
                y_label: unit.clone(),
                series: vec![Series::line(unit, vec![0.0, 1.0], vec![0.0, 1.0])],
                limits: vec![1e300],
                ..Panel::default()
            }],
        };
        render(&c, 1);
    }

    #[test]
    fn at_most_max_panels_are_drawn() {
        let panels = (0..MAX_PANELS + 5)
            .map(|_| panel(vec![Series::line("s", vec![0.0, 1.0], vec![0.0, 1.0])]))
            .collect();
        render(&chart(panels), MAX_PANELS);
    }
}

mod outputs {
    //! Output names and directories, checked before any work; stale
    //! temporary files of killed writes.

    use anacomp::output::{self, MAX_NAME_BYTES};

    #[test]
    fn an_output_name_is_a_plain_file_name() {
        for good in [
            "fig3",
            "sweep_K3",
            "a.b",
            "K3=2000",
            "ünïcode µ",
            &"n".repeat(MAX_NAME_BYTES),
        ] {
            output::check_name(good).unwrap_or_else(|e| panic!("{good:?}: {e}"));
        }
        let long = "n".repeat(MAX_NAME_BYTES + 1);
        for (bad, reason) in [
            ("", "it is empty"),
            ("../x", "it contains a path separator"),
            ("/abs", "it contains a path separator"),
            ("a/b", "it contains a path separator"),
            ("a\\b", "it contains a path separator"),
            (".", "it starts with `.`"),
            ("..", "it starts with `.`"),
            (".hidden", "it starts with `.`"),
            ("a\0b", "it contains a control character"),
            ("a\nb", "it contains a control character"),
            ("a\u{7f}", "it contains a control character"),
            (long.as_str(), "it is longer than 200 bytes"),
        ] {
            let e = output::check_name(bad).expect_err(bad).to_string();
            let shown: String = bad.chars().take(60).collect();
            assert!(
                e.starts_with(&format!(
                    "--name {shown:?} is not a plain file name: {reason}"
                )),
                "{bad:?}: {e}"
            );
            assert!(e.contains("hint: give a short name such as `sweep_K3`, without a directory (choose the directory with --out)"), "{e}");
        }
    }

    #[test]
    fn an_out_directory_is_created_and_probed() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("a/b/out");
        output::check_out_dir(&out).unwrap_or_else(|e| panic!("{e}"));
        assert!(out.is_dir());
        // The probe is gone: the directory is as empty as it was made.
        assert_eq!(std::fs::read_dir(&out).unwrap().count(), 0);
        // An existing directory is fine too.
        output::check_out_dir(&out).unwrap_or_else(|e| panic!("{e}"));
    }

    #[test]
    fn a_file_given_as_out_directory_is_refused_naming_it() {
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("report.md");
        std::fs::write(&file, "keep me").unwrap();
        let e = output::check_out_dir(&file).unwrap_err().to_string();
        assert!(
            e.starts_with(&format!(
                "cannot write {}: it exists and is not a directory",
                file.display()
            )),
            "{e}"
        );
        assert!(
            e.contains("hint: check that the directory exists and is writable"),
            "{e}"
        );
        assert_eq!(std::fs::read_to_string(&file).unwrap(), "keep me");
        // Nor can a directory be made under a file.
        let under = file.join("sub");
        let e = output::check_out_dir(&under).unwrap_err().to_string();
        assert!(
            e.starts_with(&format!("cannot write {}: ", under.display())),
            "{e}"
        );
    }

    #[cfg(unix)]
    #[test]
    fn a_read_only_out_directory_is_refused() {
        use std::os::unix::fs::PermissionsExt;
        let dir = tempfile::tempdir().unwrap();
        let ro = dir.path().join("ro");
        std::fs::create_dir(&ro).unwrap();
        std::fs::set_permissions(&ro, std::fs::Permissions::from_mode(0o555)).unwrap();
        // A superuser writes anyway: then there is nothing to refuse.
        let writable = std::fs::write(ro.join("x"), "").is_ok();
        let result = output::check_out_dir(&ro);
        std::fs::set_permissions(&ro, std::fs::Permissions::from_mode(0o755)).unwrap();
        if writable {
            result.unwrap_or_else(|e| panic!("{e}"));
        } else {
            let e = result.unwrap_err().to_string();
            assert!(
                e.starts_with(&format!("cannot write {}: Permission denied", ro.display())),
                "{e}"
            );
        }
    }

    #[cfg(target_os = "linux")]
    #[test]
    fn a_write_removes_the_temporaries_of_killed_writes() {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path();
        // No process has id u32::MAX (Linux ids stop at 2^22); process 1
        // always runs.
        let dead = format!(".chart.png.tmp-{}", u32::MAX);
        // A dead writer's temporary of the current naming (`-PID-N`).
        let dead_numbered = format!(".chart.png.tmp-{}-17", u32::MAX);
        let planted = [
            dead.as_str(),
            ".chart.png.tmp-1",
            dead_numbered.as_str(),
            ".other.png.tmp-4294967295",
            ".chart.png.tmp-12ab",
            ".chart.png.tmp-",
        ];
        for name in planted {
            std::fs::write(d.join(name), "partial").unwrap();
        }
        output::write_atomic(&d.join("chart.png"), b"complete").unwrap();
        assert_eq!(std::fs::read(d.join("chart.png")).unwrap(), b"complete");
        let mut left: Vec<String> = std::fs::read_dir(d)
            .unwrap()
            .map(|e| e.unwrap().file_name().into_string().unwrap())
            .collect();
        left.sort();
        // Gone: the dead writers', and ours (renamed into place). Kept: a
        // running writer's, another target's, and names not of our making.
        assert_eq!(
            left,
            [
                ".chart.png.tmp-",
                ".chart.png.tmp-1",
                ".chart.png.tmp-12ab",
                ".other.png.tmp-4294967295",
                "chart.png",
            ]
        );
    }
}

mod fuzzing {
    //! A seeded slice of the fuzz driver: no panic, and every stage reached.

    use crate::fuzz_driver::{self as fuzz, Fuzzer, Outcome, Summary};
    use anacomp::machine::board;

    use crate::helpers::{fig3_path, root};

    /// The slice: seed and number of cases.
    const SEED: u64 = 8;
    const CASES: u64 = 4000;

    #[test]
    fn a_seeded_slice_of_fuzz_cases_does_not_panic() {
        let fuzzer = Fuzzer::new(&root().join("patchboards")).expect("shipped patchboards");
        let mut summary = Summary::default();
        for index in 0..CASES {
            let case = fuzzer.case(SEED, index);
            let verdict = fuzzer.check(&case);
            summary.add(&case, &verdict);
        }
        let report = summary.report();
        assert_eq!(summary.cases, CASES);
        assert_eq!(summary.count(Outcome::Panic), 0, "{report}");
        // The slice reaches every stage: the parser, the compiler's
        // refusals, and runs that settle, diverge and overload.
        for o in [
            Outcome::ParseError,
            Outcome::CompileErrorLocated,
            Outcome::Settled,
            Outcome::Diverged,
            Outcome::Overloaded,
        ] {
            assert!(summary.count(o) > 0, "no case was {}:\n{report}", o.label());
        }
    }

    /// The findings that must never occur: panics, hangs, deaths by a
    /// signal, non-finite numbers.
    fn fatal(summary: &Summary) -> Vec<&String> {
        summary
            .findings
            .keys()
            .filter(|c| {
                ["panic", "hang", "killed", "non-finite"]
                    .iter()
                    .any(|k| c.starts_with(k))
            })
            .collect()
    }

    #[test]
    fn a_seeded_slice_of_every_kind_includes_and_command_lines_finds_nothing() {
        let binary = assert_cmd::cargo::cargo_bin("anacomp");
        let boards = root().join("patchboards");
        let mut summary = Summary::default();
        // Random boards of every component kind, whole or split into a
        // part they include, in process.
        let fuzzer = Fuzzer::new(&boards).unwrap().only(&["random", "include"]);
        for index in 0..300 {
            let case = fuzzer.case(SEED, index);
            summary.add(&case, &fuzzer.check(&case));
        }
        // Random command lines through the binary.
        let fuzzer = Fuzzer::new(&boards)
            .unwrap()
            .with_binary(&binary, 1.0)
            .only(&["cli"]);
        for index in 0..40 {
            let case = fuzzer.case(SEED, index);
            summary.add(&case, &fuzzer.check(&case));
        }
        let report = summary.report();
        assert_eq!(fatal(&summary), Vec::<&String>::new(), "{report}");
        for o in [
            Outcome::CompileErrorLocated,
            Outcome::Settled,
            Outcome::CliRan,
            Outcome::CliRefused,
        ] {
            assert!(summary.count(o) > 0, "no case was {}:\n{report}", o.label());
        }
        for kind in ["random", "include", "cli"] {
            assert!(
                summary.by_kind.keys().any(|(k, _)| *k == kind),
                "no {kind} case:\n{report}"
            );
        }
    }

    #[test]
    fn cases_are_a_function_of_seed_and_index() {
        let fuzzer = Fuzzer::new(&root().join("patchboards")).expect("shipped patchboards");
        let (a, b) = (fuzzer.case(3, 17), fuzzer.case(3, 17));
        assert_eq!(a.to_string(), b.to_string());
        assert_ne!(a.to_string(), fuzzer.case(3, 18).to_string());
    }

    #[test]
    fn boards_that_once_hung_the_compiler_are_refused() {
        // Issue 8: a meter's chain through a pot that feeds itself.
        let text = r#"Board(
            title: "self-fed pot",
            components: [Pot(name: "P"), Integrator(name: "M", inputs: [1])],
            wires: [("P", "P.in"), ("P", "M.in1")],
            pots: {"P": 0.5},
            meters: [(name: "m", integrator: "M")],
        )"#;
        let b = board::parse_board(text, std::path::Path::new("hang.ron")).unwrap();
        let e = anacomp::machine::compiler::compile(&b, &Default::default()).unwrap_err();
        assert!(e.to_string().contains("runs in a loop: P ← P"), "{e}");
        // The same past the squarer: two inverters feeding each other.
        let text = r#"Board(
            title: "inverter ring before the squarer",
            components: [Inverter(name: "A"), Inverter(name: "B"), Squarer(name: "Q"),
                         Integrator(name: "M", inputs: [1])],
            wires: [("B", "A.in"), ("A", "B.in"), ("A", "Q.in"), ("Q", "M.in1")],
            meters: [(name: "m", integrator: "M")],
        )"#;
        let b = board::parse_board(text, std::path::Path::new("hang.ron")).unwrap();
        assert!(anacomp::machine::compiler::compile(&b, &Default::default()).is_err());
    }

    #[test]
    fn the_budget_caps_steps_and_samples() {
        let b = board::load_board(&fig3_path()).unwrap();
        let p = anacomp::machine::compiler::compile(&b, &Default::default()).unwrap();
        let mut request = fuzz::budget(&p);
        assert_eq!(request.options.max_steps, fuzz::BUDGET_STEPS);
        request.options.max_steps = 1_000;
        request.options.settle_window = 1e9;
        request.options.record_interval = request.options.step;
        let run = anacomp::machine::engine::run_with(&p, &request);
        assert_eq!(run.stats.steps, 1_000, "the cap stops the run");
        assert!(run.trace.times.len() <= fuzz::BUDGET_SAMPLES);
    }
}
