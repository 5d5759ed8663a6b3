//! Hostile files and filesystems, each test written as the attack or the
//! mistake it guards against: charts that cannot panic, writes that never
//! follow a planted name or clobber what is not theirs, inputs that never
//! block, names from a board that stay one path component.

use std::path::Path;

use proptest::prelude::*;

use anacomp::machine::board;
use anacomp::machine::input::{self, Unreadable};
use anacomp::output::{self, Replace};
use anacomp::present::record;
use anacomp::present::render::{self, Chart, Panel, Series, Style};

use crate::helpers::{compile_with, load, root, run_text};

/// A summer held at −110 V: the whole trace lies past the reference.
const HELD_PAST: &str = r#"Board(
    title: "held past the reference",
    machine: (step: 0.01, max_time: 2.0, record_interval: 0.01),
    components: [
        Reference(name: "REF+", polarity: Plus),
        Pot(name: "P_A"), Pot(name: "P_B"),
        Summer(name: "S", inputs: [1, 1]),
    ],
    wires: [("REF+", "P_A.in"), ("REF+", "P_B.in"), ("P_A", "S.in1"), ("P_B", "S.in2")],
    pots: { "P_A": 0.55, "P_B": 0.55 },
    recorder: ["S"],
)"#;

#[test]
fn a_trace_held_past_the_reference_is_drawn_with_the_overload_line() {
    let (p, run) = run_text(HELD_PAST);
    let outcome = anacomp::study::Outcome::of(&p, &run);
    let readings = anacomp::machine::bookkeeping::readings(&p, &run.meters);
    let chart =
        anacomp::present::plots::run_chart(&p, (&run, &outcome), &readings, "t".into(), "s".into());
    let (lo, hi) = render::y_axis(&chart.panels[0]).expect("a range");
    assert!(lo < hi, "({lo}, {hi})");
    assert!(
        lo <= -110.0 && hi >= -100.0,
        "trace and line in view: ({lo}, {hi})"
    );
    render::render_png(&chart).expect("renders");
}

fn value() -> impl Strategy<Value = f64> {
    prop_oneof![
        4 => -300.0..300.0f64,
        1 => Just(f64::NAN),
        1 => Just(f64::INFINITY),
        1 => Just(f64::NEG_INFINITY),
        1 => -1e300..1e300f64,
        1 => Just(0.0),
        1 => -1e-300..1e-300f64,
    ]
}

fn panel() -> impl Strategy<Value = Panel> {
    (
        prop::collection::vec((value(), value()), 0..40),
        prop::option::of((value(), value())),
        prop::collection::vec(value(), 0..3),
        any::<bool>(),
        0..3usize,
    )
        .prop_map(|(points, y_range, limits, log_y, style)| {
            let (xs, ys): (Vec<f64>, Vec<f64>) = points.into_iter().unzip();
            let style = match style {
                0 => Style::Line,
                1 => Style::Points(render::Marker::Circle, Some(1)),
                _ => Style::Level(None),
            };
            Panel {
                y_label: "y".into(),
                series: vec![Series {
                    label: "s".into(),
                    xs,
                    ys,
                    style,
                }],
                limits,
                log_y,
                y_range,
            }
        })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, ..ProptestConfig::default() })]

    /// Any data, any fixed range (inverted, infinite, NaN), any reference
    /// levels, either axis logarithmic: a chart renders or says why; it
    /// never panics, and an axis it draws runs from low to high.
    #[test]
    fn a_chart_of_anything_renders_without_panicking(
        panels in prop::collection::vec(panel(), 1..3),
        log_x in any::<bool>(),
    ) {
        for p in &panels {
            if let Some((lo, hi)) = render::y_axis(p) {
                prop_assert!(lo < hi && lo.is_finite() && hi.is_finite(), "({}, {})", lo, hi);
            }
        }
        let chart = Chart { title: "t".into(), panels, log_x, ..Chart::default() };
        let _ = render::render_png(&chart);
    }
}

#[cfg(unix)]
#[test]
fn a_symlink_planted_at_the_output_name_is_not_followed() {
    let dir = tempfile::tempdir().unwrap();
    let victim = dir.path().join("victim.txt");
    std::fs::write(&victim, "precious").unwrap();
    let target = dir.path().join("chart.png");
    std::os::unix::fs::symlink(&victim, &target).unwrap();
    let e = output::write_atomic(&target, b"PNG")
        .unwrap_err()
        .to_string();
    assert!(e.contains("not a regular file (a symbolic link)"), "{e}");
    assert_eq!(std::fs::read_to_string(&victim).unwrap(), "precious");
    // No temporary is left behind.
    let left: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(left.len(), 2, "{left:?}");
}

#[cfg(unix)]
#[test]
fn symlinks_planted_at_the_temporary_and_probe_names_are_never_opened() {
    let dir = tempfile::tempdir().unwrap();
    let victim = dir.path().join("victim.txt");
    std::fs::write(&victim, "precious").unwrap();
    let pid = std::process::id();
    // Every name of the old scheme, and the new scheme's first candidates
    // this second: none is opened (the temporaries are created exclusively).
    for name in [
        format!(".chart.png.tmp-{pid}"),
        format!(".anacomp-probe-{pid}"),
    ] {
        std::os::unix::fs::symlink(&victim, dir.path().join(name)).unwrap();
    }
    output::check_out_dir(dir.path()).unwrap();
    output::write_atomic(&dir.path().join("chart.png"), b"PNG").unwrap();
    assert_eq!(std::fs::read_to_string(&victim).unwrap(), "precious");
    assert_eq!(std::fs::read(dir.path().join("chart.png")).unwrap(), b"PNG");
}

#[cfg(unix)]
#[test]
fn force_never_replaces_a_fifo_or_a_directory() {
    let dir = tempfile::tempdir().unwrap();
    let fifo = dir.path().join("sheet.ron");
    assert!(
        std::process::Command::new("mkfifo")
            .arg(&fifo)
            .status()
            .unwrap()
            .success()
    );
    let e = output::write(&fifo, b"x", Replace::RegularFile)
        .unwrap_err()
        .to_string();
    assert!(e.contains("(a FIFO)"), "{e}");
    let sub = dir.path().join("sub.ron");
    std::fs::create_dir(&sub).unwrap();
    let e = output::write(&sub, b"x", Replace::RegularFile)
        .unwrap_err()
        .to_string();
    assert!(e.contains("(a directory)"), "{e}");
    assert!(sub.is_dir());
}

#[test]
fn a_file_that_appears_before_a_new_write_lands_is_kept() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("scaled.ron");
    // Someone else's file, created after any check a caller made.
    std::fs::write(&path, "theirs").unwrap();
    let e = output::write(&path, b"ours", Replace::Nothing).unwrap_err();
    assert!(e.target_exists(), "{e}");
    assert_eq!(std::fs::read_to_string(&path).unwrap(), "theirs");
    output::write(&path, b"ours", Replace::RegularFile).unwrap();
    assert_eq!(std::fs::read_to_string(&path).unwrap(), "ours");
}

#[test]
fn a_name_from_the_board_stays_one_path_component() {
    let stem = record::stem(
        Path::new("b.ron"),
        None,
        &["D/../../escaped=1".to_string(), "new\nline".to_string()],
    );
    assert_eq!(stem, "b-D_.._.._escaped=1-new_line");
    output::check_name(&stem).unwrap();
    assert_eq!(record::stem(Path::new(".hidden.ron"), None, &[]), "_hidden");
}

#[cfg(unix)]
#[test]
fn a_terminal_device_or_a_fifo_is_refused_before_reading() {
    // /dev/ptmx would block a read forever; /dev/zero never ends.
    for dev in ["/dev/ptmx", "/dev/zero", "/dev/null"] {
        if Path::new(dev).exists() {
            let e = board::load_board(Path::new(dev)).unwrap_err().to_string();
            assert!(e.contains("it is a device, not a patchboard"), "{dev}: {e}");
            assert_eq!(
                input::read_text(Path::new(dev), 100),
                Err(Unreadable::NotRegular("device"))
            );
        }
    }
    let dir = tempfile::tempdir().unwrap();
    let fifo = dir.path().join("other.csv");
    assert!(
        std::process::Command::new("mkfifo")
            .arg(&fifo)
            .status()
            .unwrap()
            .success()
    );
    // The --compare and console `diff` reader.
    let e = record::Record::load(&fifo).unwrap_err().to_string();
    assert!(e.contains("it is a pipe (FIFO), not a regular file"), "{e}");
}

#[test]
fn a_byte_order_mark_is_accepted_and_a_bad_byte_is_placed() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bom.ron");
    std::fs::write(
        &path,
        format!(
            "\u{feff}{}",
            crate::helpers::small_board("", "", "", "", 1.0)
        ),
    )
    .unwrap();
    board::load_board(&path).unwrap();
    std::fs::write(&path, b"Board(\n  title: \"caf\xe9\",\n)").unwrap();
    let e = board::load_board(&path).unwrap_err().to_string();
    assert!(
        e.contains("it is not UTF-8 text (line 2, column 14 is not)"),
        "{e}"
    );
}

/// A board of `n` components of the kind `component(i)` (each fed from the
/// reference or the one before), with `extra` fields after the title.
fn generated_board(n: usize, component: impl Fn(usize) -> (String, String), extra: &str) -> String {
    let (comps, wires): (Vec<String>, Vec<String>) = (0..n).map(component).unzip();
    format!(
        r#"Board(
    title: "generated",{extra}
    machine: (reference: 100.0, step: 0.01, max_time: 1.0),
    components: [Reference(name: "REF+", polarity: Plus), {}],
    wires: [{}],
)"#,
        comps.join(", "),
        wires.join(", ")
    )
}

/// A board of `n` components `KIND(name: "Pk", inputs: [1])` in a chain,
/// the first fed from the reference, each of the others from the one before.
fn chain(n: usize, kind: &str, prefix: &str) -> String {
    generated_board(
        n,
        |i| {
            let from = match i {
                0 => "REF+".to_string(),
                _ => format!("{prefix}{}", i - 1),
            };
            (
                format!(r#"{kind}(name: "{prefix}{i}", inputs: [1])"#),
                format!(r#"("{from}", "{prefix}{i}.in1")"#),
            )
        },
        "",
    )
}

/// The error text of compiling `text` as a board at `path`.
fn refusal(text: &str, path: &std::path::Path) -> String {
    match anacomp::machine::board::parse_board(text, path) {
        Err(e) => e.to_string(),
        Ok(b) => compile_with(&b, &[]).expect_err("refused").to_string(),
    }
}

#[test]
fn a_board_past_the_component_or_integrator_limit_is_refused_by_its_count() {
    use anacomp::machine::limits::{MAX_COMPONENTS, MAX_INTEGRATORS};
    let inverters = chain(MAX_COMPONENTS, "Summer", "S");
    let e = refusal(&inverters, std::path::Path::new("big.ron"));
    assert!(
        e.contains(&format!(
            "{} components, more than the {MAX_COMPONENTS}",
            MAX_COMPONENTS + 1
        )),
        "{e}"
    );
    let integrators = chain(MAX_INTEGRATORS + 1, "Integrator", "I");
    let e = refusal(&integrators, std::path::Path::new("big.ron"));
    assert!(
        e.contains(&format!(
            "{} integrators, more than the {MAX_INTEGRATORS}",
            MAX_INTEGRATORS + 1
        )),
        "{e}"
    );
}

#[test]
fn a_long_chain_of_inverters_within_the_limit_compiles_to_the_sign_it_should() {
    // 1999 inverters after the reference: the last is (−1)^1999 · 100 V.
    // (Solved block by block; the dense solve took seconds.)
    let n = anacomp::machine::limits::MAX_COMPONENTS - 1;
    let text = chain(n, "Summer", "S");
    let b = anacomp::machine::board::parse_board(&text, std::path::Path::new("chain.ron")).unwrap();
    let p = compile_with(&b, &[]).unwrap();
    let out = p.outputs_at(&p.ic);
    assert_eq!(out[p.find(&format!("S{}", n - 1)).unwrap()], -100.0);
    assert_eq!(out[p.find(&format!("S{}", n - 2)).unwrap()], 100.0);
}

#[test]
fn a_chain_of_integrators_is_analysed_without_hanging() {
    // A nilpotent Jordan block, on which an unbounded Schur iteration never
    // ends: 40 integrators in a chain.
    let text = chain(40, "Integrator", "I");
    let b = anacomp::machine::board::parse_board(&text, std::path::Path::new("chain.ron")).unwrap();
    let p = compile_with(&b, &[]).unwrap();
    let eigenvalues = anacomp::analysis::linear::Stability::of(&p)
        .model
        .eigenvalues();
    // Every eigenvalue is 0, known in floating point to ε^(1/40) ≈ 0.4.
    assert!(
        (39..=40).contains(&eigenvalues.len()),
        "{}",
        eigenvalues.len()
    );
    assert!(
        eigenvalues.iter().all(|l| l.norm() < 1.0),
        "{eigenvalues:?}"
    );
}

#[test]
fn a_table_past_the_breakpoint_limit_is_one_problem_and_floods_are_counted() {
    use anacomp::machine::limits::{MAX_BREAKPOINTS, MAX_PROBLEMS_LISTED};
    let big: Vec<String> = (0..=MAX_BREAKPOINTS)
        .map(|k| format!("({k}.0, 0.0)"))
        .collect();
    let text = generated_board(
        1,
        |_| {
            (
                format!(
                    r#"FunctionGenerator(name: "F", breakpoints: [{}])"#,
                    big.join(", ")
                ),
                r#"("REF+", "F.in")"#.to_string(),
            )
        },
        "",
    );
    let e = refusal(&text, std::path::Path::new("fg.ron"));
    assert!(
        e.contains(&format!(
            "{} breakpoints, more than the {MAX_BREAKPOINTS}",
            MAX_BREAKPOINTS + 1
        )),
        "{e}"
    );
    assert_eq!(e.matches("hint:").count(), 1, "{e}");
    // 300 NaN breakpoints in three tables: 100 listed, 200 counted.
    let nan: Vec<&str> = vec!["(NaN, 0.0)"; 100];
    let text = generated_board(
        3,
        |i| {
            (
                format!(
                    r#"FunctionGenerator(name: "F{i}", breakpoints: [{}])"#,
                    nan.join(", ")
                ),
                format!(r#"("REF+", "F{i}.in")"#),
            )
        },
        "",
    );
    let e = refusal(&text, std::path::Path::new("fg.ron"));
    assert_eq!(
        e.matches("is not finite").count(),
        MAX_PROBLEMS_LISTED,
        "listed"
    );
    assert!(
        e.contains("… and 200 more problems, not listed: 100 at `F1`, 100 at `F2`"),
        "{e}"
    );
}

#[test]
fn includes_past_their_count_or_bytes_are_refused_before_reading_the_rest() {
    use anacomp::machine::limits::{MAX_INCLUDED_BYTES, MAX_INCLUDES};
    let dir = tempfile::tempdir().unwrap();
    let many: Vec<String> = (0..=MAX_INCLUDES)
        .map(|k| format!("\"p{k}.ron\""))
        .collect();
    let text = generated_board(
        0,
        |_| unreachable!(),
        &format!("\n    include: [{}],", many.join(", ")),
    )
    .replace("Plus), ]", "Plus)]");
    let e = refusal(&text, &dir.path().join("b.ron"));
    assert!(
        e.contains(&format!(
            "includes {} parts, more than the {MAX_INCLUDES}",
            MAX_INCLUDES + 1
        )),
        "{e}"
    );
    // One part of 3 MiB included six times passes 16 MiB at the sixth.
    let part = format!(
        "Board(title: \"part\", notes: \"{}\", components: [], wires: [])",
        "x".repeat(3 << 20)
    );
    std::fs::write(dir.path().join("part.ron"), part).unwrap();
    let six = ["\"part.ron\""; 6].join(", ");
    let text = generated_board(0, |_| unreachable!(), &format!("\n    include: [{six}],"))
        .replace("Plus), ]", "Plus)]");
    let e = refusal(&text, &dir.path().join("b.ron"));
    assert!(
        e.contains(&format!("more than the {} MiB", MAX_INCLUDED_BYTES >> 20)),
        "{e}"
    );
}

#[test]
fn a_name_with_a_control_character_is_refused_shown_escaped() {
    let text = generated_board(
        1,
        |_| {
            (
                r#"Summer(name: "S\nX", inputs: [1])"#.into(),
                r#"("REF+", "S\nX.in1")"#.into(),
            )
        },
        "",
    );
    let e = refusal(&text, std::path::Path::new("n.ron"));
    assert!(e.contains(r"`S\nX` is not a usable panel name"), "{e}");
}

#[test]
fn max_steps_above_its_ceiling_is_refused() {
    use anacomp::machine::limits::MAX_STEPS_CEILING;
    let mut o = compile_with(&load(&root().join("patchboards/examples/limiter.ron")), &[])
        .unwrap()
        .program
        .defaults;
    o.max_steps = MAX_STEPS_CEILING + 1;
    let e = o.check().unwrap_err().to_string();
    assert!(e.contains("above the ceiling"), "{e}");
}
