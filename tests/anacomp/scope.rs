//! The live scope (`anacomp scope`), driven headless by scripts and read
//! off the text screen: n² on the cruise sheet at K3 = 250 against the
//! exact (Lyapunov) value at the screen's precision; a pot turned with the
//! keys moving Fig. 3's reading as the equations say; a gain past a pot's
//! limit refused with the console's message; the pot sheet saved only
//! with confirmation; overload lamps lit at the step a ramp passes the
//! reference; the knobs the session offers both front ends; stdout
//! that is not a terminal refused; and the real binary in tmux, leaving
//! the terminal as it found it on `q` and on Ctrl-C.

use std::path::{Path, PathBuf};
use std::process::Command as Process;

use assert_cmd::Command;

use anacomp::analysis::linear::{LinearModel, exact_physical};
use anacomp::console::session::Session;

use crate::helpers::{airplane, root};

fn anacomp() -> Command {
    Command::cargo_bin("anacomp").unwrap()
}

/// The screen after `script` on `board` (with `sheet`), at 100×30.
fn screen(board: &str, sheet: Option<&str>, script: &str, out: &Path) -> String {
    let file = out.join("script.txt");
    std::fs::write(&file, script).unwrap();
    let mut cmd = anacomp();
    cmd.arg("scope").arg(root().join(board));
    if let Some(s) = sheet {
        cmd.arg("--pots").arg(root().join(s));
    }
    let output = cmd
        .args(["--headless", "100x30", "--script"])
        .arg(&file)
        .arg("--out")
        .arg(out)
        .current_dir(out)
        .output()
        .unwrap();
    let text = String::from_utf8(output.stdout).unwrap();
    assert!(
        output.status.success(),
        "{text}\n{}",
        String::from_utf8_lossy(&output.stderr)
    );
    text
}

/// The cells of the meters row of `name`: reading and value.
fn meter(screen: &str, name: &str) -> (String, String) {
    let row = screen
        .lines()
        .find(|l| l.trim_start_matches('│').split_whitespace().next() == Some(name))
        .unwrap_or_else(|| panic!("no meter row {name} in\n{screen}"));
    let cells: Vec<&str> = row.trim_matches('│').split_whitespace().collect();
    (cells[1].to_string(), cells[2].to_string())
}

/// Asserts that `shown` is `exact` to the digits shown: within half a unit
/// of its last significant digit.
fn equal_as_shown(shown: &str, exact: f64, what: &str) {
    equal_within(shown, exact, 0.0, what);
}

/// Half a unit of the last significant digit of `shown`.
fn half_unit(shown: &str) -> f64 {
    let v: f64 = shown.parse().unwrap();
    let mantissa = shown.split(['e', 'E']).next().unwrap();
    let digits = mantissa
        .trim_start_matches('-')
        .replace('.', "")
        .trim_start_matches('0')
        .len() as i32;
    0.5 * 10f64.powi(v.abs().log10().floor() as i32 - (digits - 1))
}

/// Like [`equal_as_shown`], for an `expected` value that is itself off by
/// up to `carried` (a value read off the screen, and so rounded).
fn equal_within(shown: &str, expected: f64, carried: f64, what: &str) {
    let v: f64 = shown.parse().unwrap();
    let tolerance = half_unit(shown) * (1.0 + 1e-9) + carried;
    assert!(
        (v - expected).abs() <= tolerance,
        "{what}: the screen shows {shown}, expected {expected:e} (± {tolerance:e})"
    );
}

#[test]
fn a_scripted_cruise_session_shows_the_exact_n2_at_k3_250() {
    let dir = tempfile::tempdir().unwrap();
    let text = screen(
        "patchboards/airplane.ron",
        Some("patchboards/cruise.ron"),
        ":set K3 250\nwait 3\nq\n",
        dir.path(),
    );
    assert!(text.contains("K3 = 250"), "{text}");
    assert!(text.contains("run 4"), "one first run and three: {text}");
    let p = airplane("cruise", [0.0, 0.0, 250.0, 0.0]);
    let lin = LinearModel::extract(&p).unwrap();
    let exact = exact_physical(&p, &lin).unwrap();
    let n2 = p.meters.iter().position(|m| m.name == "n2").unwrap();
    let (_, value) = meter(&text, "n2");
    equal_as_shown(&value, exact[n2], "∫n² dt at K3 = 250");
    // And the change from the unalleviated board is a real one.
    let k0 = airplane("cruise", [0.0; 4]);
    let at_k0 = exact_physical(&k0, &LinearModel::extract(&k0).unwrap()).unwrap()[n2];
    assert!((exact[n2] - at_k0).abs() > 1e-3 * at_k0);
}

/// The index of knob `name` in the knobs panel of `screen`.
fn knob_index(screen: &str, name: &str) -> usize {
    let panel: Vec<&str> = screen
        .lines()
        .filter_map(|l| l.rsplit('│').nth(1))
        .map(|cell| cell.trim_start_matches('▶').trim())
        .filter(|cell| cell.starts_with("P_") || cell.starts_with('K'))
        .collect();
    panel
        .iter()
        .position(|c| c.split_whitespace().next() == Some(name))
        .unwrap_or_else(|| panic!("no knob {name} in {panel:?}\n{screen}"))
}

#[test]
fn turning_the_input_pot_with_keys_moves_the_reading_as_its_square() {
    // Fig. 3 is linear with the input's IC from P_IC (e_F(0) = 100 P_IC
    // volts) and every other state starting at 0, so x is proportional to
    // P_IC and the meter reading, ∫x² dt, to P_IC²; the settle rule is a
    // relative one, so the run ends at the same τ. Two coarse steps (0.01
    // each) and three fine ones (0.001) take P_IC from 0.5 to 0.523.
    let dir = tempfile::tempdir().unwrap();
    let board = "patchboards/fig3_etkin.ron";
    let before = screen(board, None, "wait 1\n", dir.path());
    let (r0, _) = meter(&before, "x2");
    let i = knob_index(&before, "P_IC");
    let script = format!(
        "{}+\nPageUp\nRight\nRight\nRight\nwait 2\n",
        "Down\n".repeat(i)
    );
    let after = screen(board, None, &script, dir.path());
    assert!(after.contains("0.5230"), "the dial reads 0.5230:\n{after}");
    let (r1, _) = meter(&after, "x2");
    let ratio = (0.523f64 / 0.5).powi(2);
    let carried = |shown: &str| ratio * half_unit(shown);
    let expected = r0.parse::<f64>().unwrap() * ratio;
    equal_within(&r1, expected, carried(&r0), "the reading at P_IC = 0.523");
    // The physical value is that of the system driven by 10·exp(−0.1t)
    // scaled by the IC: ∫x² dt grows by the same ratio.
    let (_, v0) = meter(&before, "x2");
    let (_, v1) = meter(&after, "x2");
    let expected = v0.parse::<f64>().unwrap() * ratio;
    equal_within(&v1, expected, carried(&v0), "∫x² dt at P_IC = 0.523");
}

#[test]
fn a_gain_past_its_pot_is_refused_with_the_consoles_message() {
    let dir = tempfile::tempdir().unwrap();
    let (board, sheet) = (
        root().join("patchboards/airplane.ron"),
        root().join("patchboards/cruise.ron"),
    );
    let mut session = Session::open(&board, Some(&sheet), dir.path()).unwrap();
    let message = session.execute("set K3 20000").unwrap_err().to_string();
    let first = message.lines().next().unwrap().to_string();
    // K3 is the third knob: Down twice, then type its value.
    let text = screen(
        "patchboards/airplane.ron",
        Some("patchboards/cruise.ron"),
        "Down\nDown\n=\ntype 20000\nEnter\nwait 1\n",
        dir.path(),
    );
    // The bottom line shows its start, and the overlay all of it.
    let shown: String = first.chars().take(60).collect();
    assert!(text.contains(&shown), "`{shown}` not on\n{text}");
    assert!(text.contains("hint"), "the repatch hint is shown:\n{text}");
    // The setting in force is the sheet's, unchanged.
    let title = text.lines().next().unwrap();
    assert!(title.contains("as on the sheet"), "{text}");
}

#[test]
fn the_session_offers_the_same_knobs_and_turns_them_as_set_and_pot_do() {
    let dir = tempfile::tempdir().unwrap();
    let (board, sheet) = (
        root().join("patchboards/airplane.ron"),
        root().join("patchboards/cruise.ron"),
    );
    let mut s = Session::open(&board, Some(&sheet), dir.path()).unwrap();
    let knobs = s.knobs();
    let names: Vec<&str> = knobs.iter().map(|k| k.name.as_str()).collect();
    assert_eq!(&names[..5], ["K1", "K2", "K3", "K4", "T"]);
    // A pot a parameter sets is not a knob of its own.
    assert!(!names.contains(&"P_K3"), "{names:?}");
    let k3 = &knobs[2];
    // K3's pot per unit is 1e-4: the fine step is a thousandth of the pot.
    assert_eq!(k3.fine, 10.0);
    assert_eq!(k3.stepped(25.0), 250.0);
    assert_eq!(s.turn(k3, 250.0).unwrap(), "K3 0 → 250\n");
    assert_eq!(s.knobs()[2].value, 250.0);
    assert_eq!(
        s.execute("undo").unwrap(),
        anacomp::console::session::Reply::Text("undone: K3 250 → 0\n".into())
    );
    let qq = knobs.iter().find(|k| k.name == "P_QQ").unwrap();
    assert_eq!(qq.stepped(-10.0), 0.1105263158);
    // --set and --pot start the session, and undo does not take them back.
    let mut t = Session::open(&board, Some(&sheet), dir.path())
        .unwrap()
        .with_setting(&[("K3".into(), 250.0)], &[])
        .unwrap();
    assert_eq!(t.knobs()[2].value, 250.0);
    assert!(t.execute("undo").is_err());
}

#[test]
fn the_pot_sheet_is_saved_and_replaced_only_after_a_yes() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path();
    let script = ":set K3 250\nw\nEnter\nwait 1\n";
    let text = screen(
        "patchboards/airplane.ron",
        Some("patchboards/cruise.ron"),
        script,
        out,
    );
    let saved = out.join("airplane-cruise-scope.ron");
    assert!(text.contains("wrote"), "{text}");
    let sheet = anacomp::machine::board::load_sheet(&saved).unwrap();
    assert_eq!(sheet.sheet.parameters["K3"].value, 250.0);
    // Again: it exists, and `n` keeps it.
    std::fs::write(&saved, "kept").unwrap();
    let text = screen(
        "patchboards/airplane.ron",
        Some("patchboards/cruise.ron"),
        "w\nEnter\nn\n",
        out,
    );
    assert!(text.contains("kept"), "{text}");
    assert_eq!(std::fs::read_to_string(&saved).unwrap(), "kept");
    // And `y` replaces it.
    screen(
        "patchboards/airplane.ron",
        Some("patchboards/cruise.ron"),
        "w\nEnter\ny\n",
        out,
    );
    assert!(anacomp::machine::board::load_sheet(&saved).is_ok());
}

#[test]
fn the_scope_refuses_a_stdout_that_is_not_a_terminal() {
    let out = anacomp()
        .args(["scope"])
        .arg(root().join("patchboards/fig3_etkin.ron"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("not one") && err.contains("--headless"),
        "{err}"
    );
}

#[test]
fn the_screen_fits_80_by_24_and_the_help_and_xy_mode_draw() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("s.txt");
    std::fs::write(&file, "x\nwait 1\n").unwrap();
    let out = anacomp()
        .arg("scope")
        .arg(root().join("patchboards/examples/van_der_pol.ron"))
        .args(["--headless", "80x24", "--script"])
        .arg(&file)
        .arg("--out")
        .arg(dir.path())
        .output()
        .unwrap();
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(out.status.success());
    assert_eq!(text.lines().count(), 24);
    assert!(text.lines().all(|l| l.chars().count() <= 80));
    assert!(text.contains("X–Y:"), "{text}");
    std::fs::write(&file, "?\n").unwrap();
    let out = anacomp()
        .arg("scope")
        .arg(root().join("patchboards/examples/van_der_pol.ron"))
        .args(["--headless", "80x24", "--script"])
        .arg(&file)
        .arg("--out")
        .arg(dir.path())
        .output()
        .unwrap();
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(text.contains("turn it coarse"), "{text}");
}

/// tmux on a socket of its own, or `None` (with the reason printed) where
/// tmux is not installed.
fn tmux(socket: &str) -> Option<impl Fn(&[&str]) -> String> {
    if Process::new("tmux").arg("-V").output().is_err() {
        eprintln!("skipped: tmux is not installed (.ci/run installs it)");
        return None;
    }
    let socket = socket.to_string();
    Some(move |args: &[&str]| {
        let out = Process::new("tmux")
            .args(["-L", &socket, "-f", "/dev/null"])
            .args(args)
            .output()
            .unwrap();
        String::from_utf8_lossy(&out.stdout).into_owned()
    })
}

/// Captures the pane until it shows `what`, up to `tries` times a tenth
/// of a second apart (a bound on the attempts, not a timing check).
fn wait_for(t: &impl Fn(&[&str]) -> String, what: &str, tries: usize) -> String {
    let mut pane = String::new();
    for _ in 0..tries {
        pane = t(&["capture-pane", "-p", "-t", "scope"]);
        if pane.contains(what) {
            return pane;
        }
        std::thread::sleep(std::time::Duration::from_millis(100));
    }
    panic!("the pane never showed `{what}`:\n{pane}");
}

/// How a tmux test ends the scope.
enum Ending<'a> {
    /// These keys, then exit 0.
    Keys(&'a [&'a str]),
    /// This signal sent to the scope's process, then exit 128 + its number.
    Signal(libc::c_int),
}

/// Runs the scope in tmux, checks its screen, ends it and checks the
/// shell's terminal is back: the scope's exit code printed, the line
/// discipline in canonical mode with echo, the cursor shown and the
/// alternate screen left.
fn in_tmux(socket: &str, ending: Ending) {
    let Some(t) = tmux(socket) else { return };
    let bin = PathBuf::from(env!("CARGO_BIN_EXE_anacomp"));
    let dir = tempfile::tempdir().unwrap();
    let pid_file = dir.path().join("scope.pid");
    // `exec` keeps the scope in the pane's foreground under the pid the
    // inner shell wrote.
    let command = format!(
        "sh -c 'echo $$ > {}; exec {} scope {} --pots {} --out {}'; echo EXIT=$?; stty -a | tr ' ' '\\n' | grep -x -- '-\\?icanon\\|-\\?echo'; echo DONE; sleep 600",
        pid_file.display(),
        bin.display(),
        root().join("patchboards/airplane.ron").display(),
        root().join("patchboards/cruise.ron").display(),
        dir.path().display()
    );
    t(&[
        "new-session",
        "-d",
        "-s",
        "scope",
        "-x",
        "80",
        "-y",
        "24",
        &command,
    ]);
    let pane = wait_for(&t, "settled at", 600);
    assert!(pane.contains("overload"), "{pane}");
    // Resize, then turn K1 and see the setting change on the title line.
    t(&["resize-window", "-t", "scope", "-x", "100", "-y", "30"]);
    t(&["send-keys", "-t", "scope", "+"]);
    wait_for(&t, "K1 = 0.01", 600);
    let code = match ending {
        Ending::Keys(keys) => {
            for k in keys {
                t(&["send-keys", "-t", "scope", k]);
            }
            0
        }
        Ending::Signal(signal) => {
            let pid: libc::pid_t = std::fs::read_to_string(&pid_file)
                .unwrap()
                .trim()
                .parse()
                .unwrap();
            // SAFETY: kill(2) with a pid this test's pane started.
            assert_eq!(unsafe { libc::kill(pid, signal) }, 0);
            128 + signal
        }
    };
    let pane = wait_for(&t, "DONE", 600);
    let cursor = t(&["display-message", "-p", "-t", "scope", "#{cursor_flag}"]);
    t(&["kill-server"]);
    assert!(pane.contains(&format!("EXIT={code}")), "{pane}");
    assert_eq!(cursor.trim(), "1", "the cursor is shown again");
    let lines: Vec<&str> = pane.lines().map(str::trim).collect();
    assert!(
        lines.contains(&"icanon") && lines.contains(&"echo"),
        "{pane}"
    );
    assert!(
        !pane.contains("settled at"),
        "the alternate screen is left: {pane}"
    );
}

#[test]
fn in_tmux_q_quits_and_leaves_the_terminal_as_it_was() {
    in_tmux(
        &format!("anacomp-scope-q-{}", std::process::id()),
        Ending::Keys(&["q"]),
    );
}

#[test]
fn in_tmux_ctrl_c_quits_and_leaves_the_terminal_as_it_was() {
    in_tmux(
        &format!("anacomp-scope-c-{}", std::process::id()),
        Ending::Keys(&["C-c"]),
    );
}

#[test]
fn in_tmux_sigterm_restores_the_terminal() {
    in_tmux(
        &format!("anacomp-scope-term-{}", std::process::id()),
        Ending::Signal(libc::SIGTERM),
    );
}

#[test]
fn in_tmux_sighup_restores_the_terminal() {
    in_tmux(
        &format!("anacomp-scope-hup-{}", std::process::id()),
        Ending::Signal(libc::SIGHUP),
    );
}

#[test]
fn the_overload_lamps_light_at_the_first_step_past_the_reference() {
    // I integrates K·100 V: 100·K volts a macsec, past 100 V first at the
    // step after τ = 1/K (0.01 macsec steps): 3.34 for K = 0.3, 2.86 for
    // K = 0.35. J integrates 10 V a macsec and stays inside in 5 macsecs.
    let dir = tempfile::tempdir().unwrap();
    let board = crate::helpers::small_board(
        r#"Reference(name: "M100", polarity: Minus), Pot(name: "K"), Pot(name: "L"),
           Integrator(name: "I", inputs: [1]), Integrator(name: "J", inputs: [1])"#,
        r#"("M100", "K.in"), ("K", "I.in1"), ("M100", "L.in"), ("L", "J.in1")"#,
        r#""K": 0.3, "L": 0.1"#,
        r#""I", "J""#,
        5.0,
    );
    let path = dir.path().join("ramp.ron");
    std::fs::write(&path, board).unwrap();
    let path = path.to_str().unwrap();
    let text = screen(path, None, "wait 1\n", dir.path());
    assert!(text.contains("● I 3.34") && text.contains("○ J"), "{text}");
    let text = screen(path, None, ":pot K 0.35\nwait 1\n", dir.path());
    assert!(text.contains("● I 2.86") && text.contains("○ J"), "{text}");
}
