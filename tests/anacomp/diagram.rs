//! `anacomp diagram`: on Figs. 6–9 (each a part, with the cruise and the
//! landing sheet) and on every board in `patchboards/` and its examples,
//! the SVG is parsed and checked against the board file read by the
//! library's loader: every component drawn once, with its name, its
//! setting (a pot's from the sheet, the board or the parameter that
//! drives it, worked out here from the files; an integrator's IC) and the
//! gain at each input; every wire a path from the source's output jack to
//! the reader's input jack, orthogonal; and the refusals `run` makes.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use assert_cmd::Command;

use anacomp::machine::board::{self, BoardFile, IcSpec, Law, LoadedSheet};

use super::helpers::root;

fn anacomp() -> Command {
    Command::cargo_bin("anacomp").unwrap()
}

/// Runs `diagram` and returns the SVG text (and checks the PNG is one).
fn draw(board: &Path, sheet: Option<&Path>) -> String {
    let dir = tempfile::tempdir().unwrap();
    let mut cmd = anacomp();
    cmd.arg("diagram").arg(board).arg("--out").arg(dir.path());
    if let Some(s) = sheet {
        cmd.arg("--pots").arg(s);
    }
    let out = cmd.output().unwrap();
    assert!(
        out.status.success(),
        "diagram {}: {}",
        board.display(),
        String::from_utf8_lossy(&out.stderr)
    );
    let stem = anacomp::present::record::stem(board, sheet, &[]);
    let png = std::fs::read(dir.path().join(format!("{stem}.diagram.png"))).unwrap();
    assert_eq!(&png[1..4], b"PNG");
    std::fs::read_to_string(dir.path().join(format!("{stem}.diagram.svg"))).unwrap()
}

/// The pot settings the files ask for, worked out here: the board's, the
/// sheet's over them, then each parameter's drives (the sheet's value and
/// scaling over the board's), as docs/patchboard.md states the law.
fn expected_pots(whole: &BoardFile, sheet: Option<&LoadedSheet>) -> BTreeMap<String, f64> {
    let mut pots = whole.pots.clone();
    if let Some(s) = sheet {
        pots.extend(s.sheet.pots.clone());
    }
    for p in &whole.parameters {
        let given = sheet.and_then(|s| s.sheet.parameters.get(&p.name));
        let value = given.map_or(p.value, |g| g.value);
        let mut drives = vec![(
            p.pot.clone(),
            p.negative_pot.clone(),
            p.law,
            given.map_or(p.pot_per_unit, |g| g.pot_per_unit),
        )];
        drives.extend(
            p.also
                .iter()
                .map(|d| (d.pot.clone(), d.negative_pot.clone(), d.law, d.pot_per_unit)),
        );
        for (pot, negative, law, per) in drives {
            match (law, negative) {
                (Law::Reciprocal, _) => {
                    pots.insert(pot, per / value);
                }
                (Law::Proportional, Some(neg)) => {
                    let (on, off) = if value < 0.0 { (neg, pot) } else { (pot, neg) };
                    pots.insert(on, per * value.abs());
                    pots.insert(off, 0.0);
                }
                (Law::Proportional, None) => {
                    pots.insert(pot, per * value);
                }
            }
        }
    }
    pots
}

/// A point of a path's `d` (`M x y L x y …`).
fn path_points(d: &str) -> Vec<(f64, f64)> {
    let nums: Vec<f64> = d
        .split(|c: char| c == 'M' || c == 'L' || c.is_whitespace())
        .filter(|s| !s.is_empty())
        .map(|s| s.parse().unwrap())
        .collect();
    nums.chunks(2).map(|c| (c[0], c[1])).collect()
}

fn near(a: (f64, f64), b: (f64, f64)) -> bool {
    (a.0 - b.0).abs() < 0.02 && (a.1 - b.1).abs() < 0.02
}

/// The texts of a class inside a group.
fn texts<'a>(g: roxmltree::Node<'a, 'a>, class: &str) -> Vec<String> {
    g.descendants()
        .filter(|n| n.has_tag_name("text") && n.attribute("class") == Some(class))
        .map(|n| n.text().unwrap_or_default().to_string())
        .collect()
}

/// Checks one diagram against its board (`whole`: the board that sets a
/// part's pots, or the board itself).
fn check(board_path: &Path, sheet_path: Option<&Path>, whole_path: &Path) {
    let b = board::load_board(board_path).unwrap();
    let whole = board::load_board(whole_path).unwrap();
    let sheet = sheet_path.map(|p| board::load_sheet(p).unwrap());
    let pots = expected_pots(&whole.file, sheet.as_ref());
    let svg = draw(board_path, sheet_path);
    let doc = roxmltree::Document::parse(&svg).unwrap();
    let groups: Vec<roxmltree::Node> = doc.descendants().filter(|n| n.has_tag_name("g")).collect();
    let of_class = |class: &'static str| {
        groups
            .iter()
            .copied()
            .filter(move |g| g.attribute("class") == Some(class))
    };
    let what = board_path.display();
    let mut jacks: BTreeMap<String, (f64, f64)> = BTreeMap::new();
    for c in &b.file.components {
        let name = c.name();
        let drawn: Vec<_> = of_class("component")
            .filter(|g| g.attribute("data-name") == Some(name))
            .collect();
        assert_eq!(drawn.len(), 1, "{what}: {name} drawn {} times", drawn.len());
        let g = drawn[0];
        assert_eq!(
            texts(g, "name"),
            vec![name.to_string()],
            "{what}: {name}'s label"
        );
        let setting = texts(g, "setting");
        if c.as_pot().is_some() {
            let v = pots.get(name).copied();
            let want = v.map_or("NOT SET".to_string(), |v| format!("{v:.4}"));
            assert_eq!(setting, vec![want], "{what}: pot {name}'s setting");
        }
        if let Some(i) = c.as_integrator() {
            let want = match i.ic {
                IcSpec::Zero => "IC 0 V".to_string(),
                IcSpec::Volts(v) => format!("IC {v} V"),
                IcSpec::Wired => "IC −(ic)".to_string(),
            };
            assert_eq!(setting, vec![want], "{what}: integrator {name}'s IC");
        }
        let gains: Vec<String> = c.kind().gains().iter().map(u32::to_string).collect();
        let marks = texts(g, "mark");
        assert_eq!(
            &marks[..gains.len().min(marks.len())],
            &gains[..],
            "{what}: {name}'s input gains"
        );
        for j in g
            .descendants()
            .filter(|n| n.attribute("class") == Some("jack"))
        {
            let at = (
                j.attribute("cx").unwrap().parse().unwrap(),
                j.attribute("cy").unwrap().parse().unwrap(),
            );
            let jack = j.attribute("data-jack").unwrap();
            let key = if jack == "out" {
                name.to_string()
            } else {
                format!("{name}.{jack}")
            };
            jacks.insert(key, at);
        }
        for jack in c.kind().jacks() {
            assert!(
                jacks.contains_key(&format!("{name}.{jack}")),
                "{what}: no jack {name}.{jack}"
            );
        }
    }
    let drawn_components = of_class("component").count();
    assert_eq!(
        drawn_components,
        b.file.components.len(),
        "{what}: components drawn"
    );
    // Every wire of the file: a path from the source's output jack to the
    // reader's jack, and no other wire drawn.
    let paths: Vec<Vec<(f64, f64)>> = of_class("wire")
        .map(|g| {
            let p = g.descendants().find(|n| n.has_tag_name("path")).unwrap();
            path_points(p.attribute("d").unwrap())
        })
        .collect();
    assert_eq!(paths.len(), b.file.wires.len(), "{what}: one path per wire");
    let mut used = vec![false; paths.len()];
    for (from, to) in &b.file.wires {
        let (a, z) = (jacks[from.as_str()], jacks[to.as_str()]);
        let k = (0..paths.len())
            .find(|&k| !used[k] && near(paths[k][0], a) && near(*paths[k].last().unwrap(), z))
            .unwrap_or_else(|| panic!("{what}: no path from {from}'s output to {to}"));
        used[k] = true;
        for w in paths[k].windows(2) {
            assert!(
                (w[0].0 - w[1].0).abs() < 1e-6 || (w[0].1 - w[1].1).abs() < 1e-6,
                "{what}: the wire {from} → {to} is not drawn square: {:?}",
                paths[k]
            );
        }
    }
    // Meters: one voltmeter each, named.
    for m in &b.file.meters {
        assert_eq!(
            of_class("meter")
                .filter(|g| g.attribute("data-name") == Some(m.name.as_str()))
                .count(),
            1,
            "{what}: meter {}",
            m.name
        );
    }
}

fn boards(dir: &Path) -> Vec<PathBuf> {
    let mut all: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "ron"))
        // Pot sheets live beside the boards.
        .filter(|p| board::load_board(p).is_ok())
        .collect();
    all.sort();
    all
}

#[test]
fn figs_6_to_9_on_both_sheets() {
    let dir = root().join("patchboards");
    for fig in [
        "fig6_gust",
        "fig6_z_force",
        "fig7_moment",
        "fig8_autopilot",
        "fig9_meters",
    ] {
        for sheet in ["cruise", "landing"] {
            check(
                &dir.join(format!("{fig}.ron")),
                Some(&dir.join(format!("{sheet}.ron"))),
                &dir.join("airplane.ron"),
            );
        }
    }
    for sheet in ["cruise", "landing"] {
        let whole = dir.join("airplane.ron");
        check(&whole, Some(&dir.join(format!("{sheet}.ron"))), &whole);
    }
}

#[test]
fn every_shipped_board() {
    let dir = root().join("patchboards");
    let mut all = boards(&dir);
    all.extend(boards(&dir.join("examples")));
    assert!(all.len() > 25, "{all:?}");
    for b in &all {
        // A part sets its pots as the board that includes it.
        let whole = board::including_boards(b)
            .into_iter()
            .next()
            .unwrap_or_else(|| b.clone());
        check(b, None, &whole);
    }
}

#[test]
fn a_part_names_its_trunk_lines_from_the_whole_board() {
    let dir = root().join("patchboards");
    let svg = draw(&dir.join("fig6_z_force.ron"), None);
    let doc = roxmltree::Document::parse(&svg).unwrap();
    let names: Vec<&str> = doc
        .descendants()
        .filter(|n| n.attribute("class") == Some("name"))
        .filter_map(|n| n.text())
        .collect();
    // airplane.ron: ("INV_Q", "P_AQ.in"), ("S_E", "P_AE.in"), ("INV_G", "P_AG.in"),
    // and ("INV_SA", "P_NA.in") out of the figure.
    for want in ["from INV_Q", "from S_E", "from INV_G", "to P_NA.in"] {
        assert!(names.contains(&want), "{want} missing from {names:?}");
    }
}

#[test]
fn refusals_are_runs() {
    let dir = root().join("patchboards");
    let out = tempfile::tempdir().unwrap();
    let run_err = |args: &[&str]| {
        let o = anacomp().args(args).output().unwrap();
        (
            o.status.code(),
            String::from_utf8_lossy(&o.stderr).into_owned(),
        )
    };
    let o = out.path().to_str().unwrap();
    // An unknown board, a sheet that is not there, a pot past its limit:
    // the same message and exit code as `run`.
    for extra in [
        vec!["nope.ron"],
        vec!["patchboards/airplane.ron", "--pots", "nope.ron"],
        vec!["patchboards/airplane.ron", "--pot", "P_AA=1.5"],
    ] {
        let mut d = vec!["diagram"];
        d.extend(&extra);
        d.extend(["--out", o]);
        let mut r = vec!["run"];
        r.extend(&extra);
        r.extend(["--no-plot", "--out", o]);
        let (dc, de) = run_err(&d);
        let (rc, re) = run_err(&r);
        assert_eq!(dc, rc, "{extra:?}: {de} / {re}");
        assert!(dc != Some(0), "{extra:?}");
        assert_eq!(de, re, "{extra:?}");
    }
    // An existing file is kept unless --force.
    let board = dir.join("examples/harmonic_oscillator.ron");
    let args = ["diagram", board.to_str().unwrap(), "--out", o];
    assert!(anacomp().args(args).output().unwrap().status.success());
    let again = anacomp().args(args).output().unwrap();
    assert_eq!(again.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&again.stderr).contains("exists: give --force"));
    let forced = anacomp().args(args).arg("--force").output().unwrap();
    assert!(forced.status.success());
}
