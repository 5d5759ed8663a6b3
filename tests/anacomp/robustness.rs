//! Hostile inputs: maps with a key given twice, files too large or not
//! files at all, charts with nothing finite to draw or absurd text, output
//! names and directories, stale temporary files, and a seeded slice of the
//! fuzz driver. Every test checks the message the user would read.

use std::path::{Path, PathBuf};

use anacomp::board::{self, MAX_FILE_BYTES};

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
fn an_endless_include_is_refused_at_the_size_limit() {
    assert_eq!(MAX_FILE_BYTES, 4 << 20);
    let (_dir, path, _) = including("/dev/zero");
    let e = board::load_board(&path).expect_err("/dev/zero").to_string();
    assert!(
        e.starts_with(&format!(
            "{}:3:15: /dev/zero is larger than 4 MiB: not a patchboard part",
            path.display()
        )),
        "{e}"
    );
}

#[test]
fn an_endless_board_or_sheet_is_refused_at_the_size_limit() {
    let e = board::load_board(Path::new("/dev/zero"))
        .unwrap_err()
        .to_string();
    assert!(
        e.starts_with("/dev/zero is larger than 4 MiB: not a patchboard"),
        "{e}"
    );
    let e = board::load_sheet(Path::new("/dev/zero"))
        .unwrap_err()
        .to_string();
    assert!(
        e.starts_with("/dev/zero is larger than 4 MiB: not a pot sheet"),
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
            "cannot read {}: it is a pipe or socket, not a pot sheet file",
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
        e.contains("binary.ron: it is not UTF-8 text (byte 14 is not), so not a patchboard part"),
        "{e}"
    );
}
