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
    // MAX_COMPONENTS − 1 = 19 999 inverters after the reference: the last
    // is (−1)^19999 · 100 V.
    // (Solved block by block; the dense solve took seconds.)
    let n = anacomp::machine::limits::MAX_COMPONENTS - 1;
    let text = chain(n, "Summer", "S");
    let b = anacomp::machine::board::parse_board(&text, std::path::Path::new("chain.ron")).unwrap();
    let p = compile_with(&b, &[]).unwrap();
    let out = p.outputs_at(&p.ic);
    assert_eq!(out[p.find(&format!("S{}", n - 1)).unwrap()], -100.0);
    assert_eq!(out[p.find(&format!("S{}", n - 2)).unwrap()], 100.0);
}

/// One component of a generated board and what the test expects of it.
enum Unit {
    Integrator(f64),
    Pot(usize, f64),
    Summer(Vec<(usize, f64)>),
    Squarer(usize),
    Multiplier(usize, usize),
}

/// A board of `n` components: 250 integrators with ICs, then pots,
/// summers (1 to 4 inputs of gain 1 or 10), squarers and multipliers, each
/// reading components before it; with the units, in file order.
fn random_network(n: usize, seed: u64) -> (String, Vec<(String, Unit)>) {
    let mut state = seed;
    let mut next = move |m: usize| {
        state = state
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        ((state >> 33) as usize) % m
    };
    // A source: mostly a recent component, now and then an integrator.
    let from = |next: &mut dyn FnMut(usize) -> usize, len: usize| match next(4) {
        0 => next(250),
        _ => len - 1 - next(len.min(300)),
    };
    let mut units: Vec<(String, Unit)> = (0..250)
        .map(|i| (format!("I{i}"), Unit::Integrator(next(181) as f64 - 90.0)))
        .collect();
    while units.len() < n {
        let k = units.len();
        let unit = match next(10) {
            0..=3 => Unit::Pot(from(&mut next, k), (1 + next(49)) as f64 / 200.0),
            4..=6 => Unit::Summer(
                (0..1 + next(4))
                    .map(|_| (from(&mut next, k), [1.0, 1.0, 1.0, 10.0][next(4)]))
                    .collect(),
            ),
            7 | 8 => Unit::Squarer(from(&mut next, k)),
            _ => Unit::Multiplier(from(&mut next, k), from(&mut next, k)),
        };
        units.push((format!("C{k}"), unit));
    }
    let (mut comps, mut wires, mut pots) = (Vec::new(), Vec::new(), Vec::new());
    for (name, unit) in &units {
        let src = |j: &usize| units[*j].0.as_str();
        match unit {
            Unit::Integrator(ic) => {
                comps.push(format!(
                    r#"Integrator(name: "{name}", inputs: [1], ic: Volts({ic}))"#
                ));
                wires.push(format!(r#"("REF+", "{name}.in1")"#));
            }
            Unit::Pot(j, k) => {
                comps.push(format!(r#"Pot(name: "{name}")"#));
                wires.push(format!(r#"("{}", "{name}.in")"#, src(j)));
                pots.push(format!(r#""{name}": {k}"#));
            }
            Unit::Summer(ins) => {
                let gains: Vec<String> = ins.iter().map(|(_, g)| g.to_string()).collect();
                comps.push(format!(
                    r#"Summer(name: "{name}", inputs: [{}])"#,
                    gains.join(", ")
                ));
                for (m, (j, _)) in ins.iter().enumerate() {
                    wires.push(format!(r#"("{}", "{name}.in{}")"#, src(j), m + 1));
                }
            }
            Unit::Squarer(j) => {
                comps.push(format!(r#"Squarer(name: "{name}")"#));
                wires.push(format!(r#"("{}", "{name}.in")"#, src(j)));
            }
            Unit::Multiplier(a, b) => {
                comps.push(format!(r#"Multiplier(name: "{name}")"#));
                wires.push(format!(r#"("{}", "{name}.in1")"#, src(a)));
                wires.push(format!(r#"("{}", "{name}.in2")"#, src(b)));
            }
        }
    }
    let text = format!(
        r#"Board(
    title: "random network",
    machine: (reference: 100.0, step: 0.01, max_time: 1.0),
    components: [Reference(name: "REF+", polarity: Plus), {}],
    wires: [{}],
    pots: {{{}}},
)"#,
        comps.join(",\n"),
        wires.join(",\n"),
        pots.join(", ")
    );
    (text, units)
}

#[test]
fn a_board_of_ten_thousand_components_compiles_to_the_outputs_its_wiring_gives() {
    // 10 000 components, 250 of them integrators and about 3000 nonlinear
    // units. The expected outputs at the ICs are worked out here, unit by
    // unit in file order, from the machine's laws: a pot k·e, a summer
    // −Σ g·e, a squarer e²/100, a multiplier e₁e₂/100 (reference 100 V).
    let (text, units) = random_network(10_000, 18);
    let b = board::parse_board(&text, Path::new("network.ron")).unwrap();
    let p = compile_with(&b, &[]).unwrap();
    let mut want: Vec<f64> = Vec::with_capacity(units.len());
    for (_, unit) in &units {
        let v = match unit {
            Unit::Integrator(ic) => *ic,
            Unit::Pot(j, k) => k * want[*j],
            Unit::Summer(ins) => -ins.iter().map(|(j, g)| g * want[*j]).sum::<f64>(),
            Unit::Squarer(j) => want[*j] * want[*j] / 100.0,
            Unit::Multiplier(a, b) => want[*a] * want[*b] / 100.0,
        };
        want.push(v);
    }
    let out = p.outputs_at(&p.ic);
    let mut checked = 0;
    for ((name, _), w) in units.iter().zip(&want) {
        // Only values below 1e12 V: products of products grow past any
        // range (to inf and NaN, which the machine would stop on).
        if !w.is_finite() || w.abs() > 1e12 {
            continue;
        }
        let got = out[p.find(name).unwrap()];
        assert!(
            (got - w).abs() <= 1e-9 * (1.0 + w.abs()),
            "{name}: {got} against {w}"
        );
        checked += 1;
    }
    // (For this seed 8105 of the 10 000 stay within 1e12 V.)
    assert!(checked > 8000, "only {checked} in range");
}

#[test]
fn a_loop_past_its_limit_and_a_program_past_its_terms_are_refused_where_they_pass() {
    use anacomp::machine::limits::{MAX_LOOP_ELEMENTS, MAX_PROGRAM_TERMS};
    // A ring of m summers and m pots, S_k = −(½ S_{k−1} + 100 V): one
    // algebraic loop of 2m elements.
    let ring = |m: usize| {
        generated_board(
            m,
            |i| {
                (
                    format!(r#"Summer(name: "S{i}", inputs: [1, 1]), Pot(name: "P{i}")"#),
                    format!(
                        r#"("S{}", "P{i}.in"), ("P{i}", "S{i}.in1"), ("REF+", "S{i}.in2")"#,
                        (i + m - 1) % m
                    ),
                )
            },
            &format!(
                "\n    pots: {{{}}},",
                (0..m)
                    .map(|i| format!(r#""P{i}": 0.5"#))
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        )
    };
    let m = MAX_LOOP_ELEMENTS / 2 + 1;
    let e = refusal(&ring(m), Path::new("ring.ron"));
    assert!(
        e.contains(&format!(
            "an algebraic loop through {} summers and pots, more than the {MAX_LOOP_ELEMENTS}",
            2 * m
        )),
        "{e}"
    );
    assert!(e.contains("ring.ron:") && e.contains("`S0`"), "{e}");
    // At the limit it is solved: S = −(S/2 + 100), so S = −200/3 V.
    let b = board::parse_board(&ring(m - 1), Path::new("ring.ron")).unwrap();
    let p = compile_with(&b, &[]).unwrap();
    let out = p.outputs_at(&p.ic);
    for k in [0, m / 2, m - 2] {
        let got = out[p.find(&format!("S{k}")).unwrap()];
        assert!((got + 200.0 / 3.0).abs() < 1e-9, "S{k} = {got}");
    }
    // A chain of summers each reading a squarer of the one before: summer
    // k's row holds every squarer before it, k²/2 terms in all.
    let chain = generated_board(
        3000,
        |i| {
            let prev = if i == 0 {
                "REF+".to_string()
            } else {
                format!("S{}", i - 1)
            };
            (
                format!(r#"Squarer(name: "Q{i}"), Summer(name: "S{i}", inputs: [1, 1])"#),
                format!(r#"("{prev}", "Q{i}.in"), ("{prev}", "S{i}.in1"), ("Q{i}", "S{i}.in2")"#),
            )
        },
        "",
    );
    let e = refusal(&chain, Path::new("chain.ron"));
    assert!(
        e.contains(&format!(
            "the board compiles to more than {MAX_PROGRAM_TERMS} terms"
        )),
        "{e}"
    );
    // Placed at the summer where the count passes it: the summers' rows
    // alone hold k²/2 terms by summer k, 10⁶ at k = √(2·10⁶) ≈ 1414.
    let at: usize = e
        .split("`S")
        .nth(1)
        .and_then(|t| t.split('`').next())
        .and_then(|k| k.parse().ok())
        .expect("placed at a summer");
    assert!((1400..1420).contains(&at), "{e}");
    assert!(e.contains("chain.ron:"), "{e}");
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

/// The binary, run from `dir`.
fn anacomp_in(dir: &Path) -> std::process::Command {
    let mut c = std::process::Command::new(assert_cmd::cargo::cargo_bin("anacomp"));
    c.current_dir(dir);
    c
}

#[test]
fn a_diagram_past_its_limit_is_refused_by_its_count_and_writes_nothing() {
    use anacomp::machine::limits::MAX_DIAGRAM_COMPONENTS;
    let dir = tempfile::tempdir().unwrap();
    for (n, refused) in [
        (MAX_DIAGRAM_COMPONENTS - 1, false),
        (MAX_DIAGRAM_COMPONENTS, true),
    ] {
        // n inverters after the reference: n + 1 components.
        std::fs::write(dir.path().join("big.ron"), chain(n, "Summer", "S")).unwrap();
        let out = anacomp_in(dir.path())
            .args(["diagram", "big.ron", "--out", "drawn", "--force"])
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        let svg = dir.path().join("drawn/big.diagram.svg");
        if refused {
            assert_eq!(out.status.code(), Some(1), "{err}");
            assert!(
                err.contains(&format!(
                    "big.ron: the board has {} components, more than the {MAX_DIAGRAM_COMPONENTS} one diagram draws",
                    n + 1
                )),
                "{err}"
            );
            assert!(!svg.exists());
        } else {
            assert!(out.status.success(), "{err}");
            assert!(svg.exists());
            std::fs::remove_dir_all(dir.path().join("drawn")).unwrap();
        }
    }
}

#[test]
fn show_refuses_every_number_run_refuses_with_the_same_words() {
    let examples = root().join("patchboards/examples");
    let limiter = std::fs::read_to_string(examples.join("limiter.ron")).unwrap();
    let ramp = std::fs::read_to_string(examples.join("ramp_gust.ron")).unwrap();
    let table = std::fs::read_to_string(examples.join("function_generator.ron")).unwrap();
    // A careless edit of each number a file holds that no run can use.
    let cases = [
        (
            "reference_inf",
            limiter.replace("reference: 100.0", "reference: inf"),
        ),
        (
            "reference_minus_inf",
            limiter.replace("reference: 100.0", "reference: -inf"),
        ),
        ("ic_inf", limiter.replace("Volts(90.0)", "Volts(inf)")),
        (
            "pot_nan",
            limiter.replace("\"P_DAMP\": 0.2000", "\"P_DAMP\": NaN"),
        ),
        ("limiter_inf", limiter.replace("upper: 30.0", "upper: inf")),
        ("ramp_inf", ramp.replace("rate: 2.0", "rate: inf")),
        (
            "breakpoint_nan",
            table.replace("(60.0, 42.0)", "(NaN, 42.0)"),
        ),
    ];
    let dir = tempfile::tempdir().unwrap();
    for (name, text) in cases {
        let file = format!("{name}.ron");
        std::fs::write(dir.path().join(&file), &text).unwrap();
        let show = anacomp_in(dir.path())
            .args(["show", &file])
            .output()
            .unwrap();
        let run = anacomp_in(dir.path())
            .args(["run", &file, "--no-plot"])
            .output()
            .unwrap();
        let (said, ran) = (
            String::from_utf8_lossy(&show.stderr),
            String::from_utf8_lossy(&run.stderr),
        );
        assert_eq!(show.status.code(), Some(1), "{name}: show: {said}");
        assert_eq!(run.status.code(), Some(1), "{name}: run: {ran}");
        assert!(
            said.starts_with(&format!("error: {file}:")),
            "{name}: {said}"
        );
        assert_eq!(said, ran, "{name}: one check, the same words");
        assert!(show.stdout.is_empty(), "{name}: no sheet of inf or NaN");
    }
}

/// The fig3 turbulence board with its meter pot at `pot`.
fn turbulence_with_meter_pot(pot: f64) -> anacomp::machine::board::LoadedBoard {
    let text = std::fs::read_to_string(root().join("patchboards/fig3_turbulence.ron")).unwrap();
    let text = text.replace("\"P_METER\": 0.0025", &format!("\"P_METER\": {pot:e}"));
    board::parse_board(&text, &root().join("patchboards/t.ron")).unwrap()
}

#[test]
fn a_turbulence_duration_cannot_bypass_max_steps() {
    use anacomp::study::turbulence::{self, Request, TurbulenceError};
    // A meter pot of 1e-15 keeps the meter within the reference for ever,
    // so only max_steps stands between --duration 1e12 and 1e14 steps.
    let b = turbulence_with_meter_pot(1e-15);
    let e = turbulence::run(&b, &Default::default(), &Request::new(1e12, 2, 1)).unwrap_err();
    assert!(matches!(e, TurbulenceError::Options(_)), "{e}");
    let e = e.to_string();
    assert!(
        e.contains("takes 1e14 steps, more than max_steps = 10000000"),
        "{e}"
    );
}

#[test]
fn a_turbulence_study_past_its_work_limit_is_refused_with_an_estimate() {
    use anacomp::study::turbulence::{self, Request, TurbulenceError};
    let b = turbulence_with_meter_pot(1e-15);
    // 10 000 runs of 28 000 macsecs in steps of 0.01: 2.8e10 steps.
    let e = turbulence::run(&b, &Default::default(), &Request::new(28000.0, 10000, 1)).unwrap_err();
    let TurbulenceError::Work(work) = &e else {
        panic!("{e}")
    };
    assert_eq!((work.runs, work.steps_per_run), (10000, 2_800_000));
    assert_eq!(work.total, 28_000_000_000);
    assert!(work.rate > 0.0 && work.seconds().is_finite());
    let shown = e.to_string();
    assert!(
        shown.starts_with("10000 runs × 2800000 steps = 2.8e10 steps, more than the 1e10"),
        "{shown}"
    );
    assert!(shown.contains("--max-work 2.8e10"), "{shown}");
    // The limit is the request's: a short study one step past it is
    // refused, at it runs.
    let mut small = Request::new(200.0, 2, 1);
    small.max_work = 1;
    let Err(TurbulenceError::Work(w)) = turbulence::run(&b, &Default::default(), &small) else {
        panic!("refused")
    };
    assert_eq!(w.total, 2 * w.steps_per_run);
    small.max_work = w.total - 1;
    assert!(matches!(
        turbulence::run(&b, &Default::default(), &small),
        Err(TurbulenceError::Work(_))
    ));
    small.max_work = w.total;
    assert!(turbulence::run(&b, &Default::default(), &small).is_ok());
    // On the command line: refused before any run (exit 2, nothing written).
    let dir = tempfile::tempdir().unwrap();
    let out = anacomp_in(dir.path())
        .arg("turbulence")
        .arg(root().join("patchboards/fig3_turbulence.ron"))
        .args(["--runs", "10000", "--duration", "28000", "--out", "o"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("about"), "{err}");
    assert_eq!(std::fs::read_dir(dir.path().join("o")).unwrap().count(), 0);
}

/// The peak resident memory of process `pid` so far, kB: `VmHWM` of its
/// own address space (wait4's `ru_maxrss` would count the test process's
/// memory too, which a spawned child shares until its exec).
fn peak_kb(pid: u32) -> u64 {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).unwrap();
    let line = status.lines().find(|l| l.starts_with("VmHWM:")).unwrap();
    line.split_whitespace().nth(1).unwrap().parse().unwrap()
}

#[test]
fn a_console_line_of_200_mb_is_skipped_unread_and_the_script_goes_on() {
    use std::io::Write;
    let dir = tempfile::tempdir().unwrap();
    let mut child = anacomp_in(dir.path())
        .arg("console")
        .arg(root().join("patchboards/examples/limiter.ron"))
        .args(["--out", "o"])
        .stdin(std::process::Stdio::piped())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let mut stdin = child.stdin.take().unwrap();
    let writer = std::thread::spawn(move || {
        let block = vec![b'x'; 1 << 20];
        for _ in 0..200 {
            stdin.write_all(&block).unwrap();
        }
        stdin
            .write_all(b"\npot P_DAMP 0.3\n\xff\xfeoops\nshow\n")
            .unwrap();
        stdin
    });
    let (stdout, stderr) = (child.stdout.take().unwrap(), child.stderr.take().unwrap());
    let read = |mut r: Box<dyn std::io::Read + Send>| {
        std::thread::spawn(move || {
            let mut s = String::new();
            r.read_to_string(&mut s).unwrap();
            s
        })
    };
    let (out, err) = (read(Box::new(stdout)), read(Box::new(stderr)));
    // Every byte of the 200 MB line has gone through the pipe (at most a
    // pipe's buffer is left); the console is still open, waiting for more.
    let stdin = writer.join().unwrap();
    let peak = peak_kb(child.id());
    drop(stdin);
    let status = child.wait().unwrap();
    let (out, err) = (out.join().unwrap(), err.join().unwrap());
    assert!(
        err.contains("error: line 1: the line is longer than 64 KiB"),
        "{err}"
    );
    assert!(
        err.contains("error: line 3: the line is not UTF-8 text (column 1 is not)"),
        "{err}"
    );
    // The lines after each bad one ran.
    assert!(out.contains("> pot P_DAMP 0.3"), "{out}");
    assert!(out.contains("> show"), "{out}");
    assert!(out.contains("P_DAMP 0.2 → 0.3"), "{out}");
    // A refused line exits 1 at the end.
    assert_eq!(status.code(), Some(1));
    // The 200 MB line was never held: the peak is far below it.
    assert!(peak < 100_000, "peak {peak} kB");
}

#[test]
fn bounded_lines_number_every_line_past_a_bad_one() {
    use anacomp::machine::input::{BadLine, BoundedLines};
    let text: &[u8] = b"\xef\xbb\xbfone\r\ntwo too long\n\xc3(\nlast";
    let lines: Vec<_> = BoundedLines::new(text, 8).collect();
    assert_eq!(
        lines,
        vec![
            (1, Ok("one".to_string())),
            (2, Err(BadLine::TooLong(8))),
            (3, Err(BadLine::NotUtf8(1))),
            (4, Ok("last".to_string())),
        ]
    );
}

/// The entries of `dir` whose names start with `.` (temporaries).
fn hidden(dir: &Path) -> Vec<String> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with('.'))
        .collect()
}

/// An old set of `reproduce`'s, put in place as `reproduce` does.
fn old_set(dir: &Path) {
    let mut set = output::Staged::new(dir, "report").unwrap();
    set.write("fig3.png", b"old chart").unwrap();
    set.write("report.md", b"old report ![](fig3.png)").unwrap();
    set.commit().unwrap();
}

#[cfg(unix)]
#[test]
fn a_reproduction_killed_mid_run_leaves_the_old_set_and_no_temporaries() {
    for (signal, code) in [(libc::SIGINT, 130), (libc::SIGTERM, 143)] {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("out");
        std::fs::create_dir(&out).unwrap();
        old_set(&out);
        let mut child = anacomp_in(dir.path())
            .arg("reproduce")
            .arg("--boards")
            .arg(root().join("patchboards"))
            .args(["--out", "out", "--threads", "1"])
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        // Mid-run: once its staging directory is there.
        while hidden(&out).is_empty() {
            assert!(child.try_wait().unwrap().is_none(), "ended before staging");
            std::thread::sleep(std::time::Duration::from_millis(20));
        }
        unsafe { libc::kill(child.id() as libc::pid_t, signal) };
        let status = child.wait().unwrap();
        let mut err = String::new();
        std::io::Read::read_to_string(&mut child.stderr.take().unwrap(), &mut err).unwrap();
        assert_eq!(status.code(), Some(code), "{err}");
        assert!(err.contains("the previous set"), "{err}");
        assert_eq!(hidden(&out), Vec::<String>::new(), "no temporaries");
        let files = output::verify_set(&out, "report").expect("the old set, whole");
        assert_eq!(files.len(), 2);
        assert_eq!(std::fs::read(out.join("fig3.png")).unwrap(), b"old chart");
    }
}

#[test]
fn a_set_whose_manifest_is_missing_or_wrong_is_refused_and_stale_staging_removed() {
    use output::SetError;
    let dir = tempfile::tempdir().unwrap();
    old_set(dir.path());
    assert!(output::verify_set(dir.path(), "report").is_ok());
    // A commit cut short (kill -9): new chart, old report, no manifest.
    std::fs::write(dir.path().join("fig3.png"), b"new chart").unwrap();
    assert!(matches!(
        output::verify_set(dir.path(), "report"),
        Err(SetError::Mismatch(_))
    ));
    std::fs::remove_file(dir.path().join("report.manifest")).unwrap();
    assert!(matches!(
        output::verify_set(dir.path(), "report"),
        Err(SetError::NoManifest(_))
    ));
    // A staging directory of a process that is gone is removed by the
    // next set; a live one's (ours) is not touched.
    let stale = dir.path().join(".report.tmp-4294967294-0");
    std::fs::create_dir(&stale).unwrap();
    std::fs::write(stale.join("x.png"), b"half").unwrap();
    let set = output::Staged::new(dir.path(), "report").unwrap();
    assert!(!stale.exists());
    let staging = set.staging().to_path_buf();
    assert!(staging.is_dir());
    drop(set);
    assert!(!staging.exists(), "an uncommitted set leaves nothing");
}

/// The longest run of digits in `text`.
fn longest_digits(text: &str) -> usize {
    text.split(|c: char| !c.is_ascii_digit())
        .map(str::len)
        .max()
        .unwrap_or(0)
}

#[test]
fn huge_and_tiny_numbers_are_echoed_to_significant_digits() {
    let dir = tempfile::tempdir().unwrap();
    let boards = root().join("patchboards");
    let airplane = boards.join("airplane.ron");
    let cruise = boards.join("cruise.ron");
    let limiter = std::fs::read_to_string(boards.join("examples/limiter.ron")).unwrap();
    std::fs::write(
        dir.path().join("wide.ron"),
        limiter
            .replace("lower: -30.0", "lower: 1e300")
            .replace("upper: 30.0", "upper: 1e-300")
            .replace("Volts(90.0)", "Volts(1e308)"),
    )
    .unwrap();
    let a = airplane.to_str().unwrap();
    let c = cruise.to_str().unwrap();
    let t = boards.join("fig3_turbulence.ron");
    let t = t.to_str().unwrap();
    for args in [
        vec!["run", a, "--pots", c, "--set", "K3=1e308", "--no-plot"],
        vec!["run", a, "--pots", c, "--set", "K3=-1e-300", "--no-plot"],
        vec!["show", a, "--pots", c, "--set", "K3=1e308"],
        vec!["run", a, "--pots", c, "--max-time", "1e-300", "--no-plot"],
        vec!["turbulence", t, "--duration", "1e-300", "--out", "o"],
        vec!["turbulence", t, "--duration", "1e300", "--out", "o"],
        vec!["check", a, "--pots", c, "--tolerance", "-1e-300"],
        vec!["run", "wide.ron", "--no-plot"],
        vec!["show", "wide.ron"],
    ] {
        let out = anacomp_in(dir.path()).args(&args).output().unwrap();
        let all = format!(
            "{}{}",
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        );
        assert!(longest_digits(&all) <= 17, "{args:?}: {all}");
    }
}

#[test]
fn check_refusals_carry_the_file_line_column_and_component() {
    let dir = tempfile::tempdir().unwrap();
    let limiter = root().join("patchboards/examples/limiter.ron");
    let text = std::fs::read_to_string(&limiter).unwrap();
    std::fs::write(dir.path().join("limiter.ron"), &text).unwrap();
    let out = anacomp_in(dir.path())
        .args(["check", "limiter.ron", "--no-plot"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    // The limiter is declared on its own line, its name in quotes.
    let src = anacomp::machine::diagnostics::SourceText::new("limiter.ron".into(), text.clone());
    let (l, c) = src.locate("components", "L", 0);
    assert!(
        err.starts_with(&format!("error: limiter.ron:{l}:{c}: `L`: ")),
        "{err}"
    );
    assert!(err.contains("not linear"), "{err}");
    // A board without meters: placed at its components, the board named.
    let metered = text.replace("    meters: [(name: \"x2\", integrator: \"M\")],\n", "");
    assert_ne!(metered, text);
    std::fs::write(dir.path().join("bare.ron"), &metered).unwrap();
    let out = anacomp_in(dir.path())
        .args(["check", "bare.ron", "--no-plot"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    let src = anacomp::machine::diagnostics::SourceText::new("bare.ron".into(), metered.clone());
    let (l, c) = src.position(metered.find("components:").unwrap());
    assert!(
        err.starts_with(&format!(
            "error: bare.ron:{l}:{c}: `board`: the board has no meters"
        )),
        "{err}"
    );
}

#[test]
fn a_control_character_name_is_placed_at_the_name_itself() {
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
    // The file holds the escape: the name's literal, not the section.
    let at = text.find(r#""S\nX""#).unwrap();
    let src = anacomp::machine::diagnostics::SourceText::new("n.ron".into(), text.clone());
    let (l, c) = src.position(at);
    assert!(e.contains(&format!("n.ron:{l}:{c}: `S\\nX`:")), "{e}");
    assert!(c > text.lines().nth(l - 1).unwrap().find("components").unwrap() + 1);
}
