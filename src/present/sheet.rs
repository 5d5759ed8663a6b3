//! The operator's setting sheet: a board printed as amplifiers, pots with
//! settings, wiring, scale factors, meters and open jacks.
//!
//! Works from the board as written (not the compiled program), so a partial
//! board such as one figure of the airplane shows with its open jacks listed
//! and the boards that include it.

use std::collections::BTreeMap;
use std::fmt::Write;

use crate::machine::board::{BoardFile, LoadedBoard, TimeSpec};
use crate::machine::components::{SheetContext, SheetLine};
use crate::machine::profile::Profile;
use crate::machine::setup::{Law, ParamValue};

/// Renders the setting sheet of a board with the given pot settings (name →
/// (setting, origin)), parameter values, and a pot sheet's scale factors
/// and time scale (replacing the board's).
pub fn setting_sheet(
    board: &LoadedBoard,
    pots: &BTreeMap<String, (f64, String)>,
    params: &[ParamValue],
    scales: &BTreeMap<String, f64>,
    time: Option<&TimeSpec>,
    seed: Option<u64>,
) -> String {
    let f = &board.file;
    let mut s = String::new();
    write_heading(&mut s, board, time);
    let lines = component_lines(f, pots);
    let _ = writeln!(s, "\nAMPLIFIERS (summers and integrators invert)");
    for l in &lines.amplifiers {
        let _ = writeln!(s, "{l}");
    }
    let _ = writeln!(s, "\nPOTS");
    for l in &lines.pots {
        let _ = writeln!(s, "{l}");
    }
    if !lines.sources.is_empty() {
        let _ = writeln!(s, "\nSOURCES        {}", lines.sources.join("; "));
        if let Some(seed) = seed.filter(|_| f.components.iter().any(|c| c.is_noise())) {
            let _ = writeln!(
                s,
                "               noise reseeded by --seed {seed}: generator j (in file order) gets {seed} + j·2³²"
            );
        }
    }
    write_parameters(&mut s, params);
    let _ = writeln!(s, "\nSCALE FACTORS");
    for v in &f.variables {
        let unit = crate::present::volts_per(&v.unit);
        let (vpu, origin) = match scales.get(&v.name) {
            Some(x) => (*x, "  (sheet)"),
            None => (v.volts_per_unit, ""),
        };
        let _ = writeln!(s, "  {:<10} on {:<8} {vpu} {unit}{origin}", v.name, v.at);
    }
    if !f.meters.is_empty() {
        let _ = writeln!(s, "\nMETERS (integral square)");
        for mt in &f.meters {
            let _ = writeln!(s, "  {:<10} read on {}", mt.name, mt.integrator);
        }
    }
    if !f.recorder.is_empty() {
        let _ = writeln!(s, "\nRECORDER       {}", f.recorder.join(", "));
    }
    write_open_jacks(&mut s, board, &lines.open);
    s
}

/// Writes the sheet's head: title, board file, notes, machine and time
/// scale (`time` replacing the board's own).
fn write_heading(s: &mut String, board: &LoadedBoard, time: Option<&TimeSpec>) {
    let f = &board.file;
    let m = &f.machine;
    let t = &time.or(f.time.as_ref()).cloned().unwrap_or_default();
    let _ = writeln!(s, "SETTING SHEET  {}", f.title);
    let _ = writeln!(s, "board file     {}", board.source.path.display());
    if !f.notes.is_empty() {
        for line in f.notes.lines() {
            let _ = writeln!(s, "  | {line}");
        }
    }
    let _ = writeln!(
        s,
        "machine        reference ±{} V; RK4 step {} macsec; longest run {} macsecs; settle: Δ/m ≤ {:e} over {} macsecs",
        m.reference, m.step, m.max_time, m.settle_tolerance, m.settle_window
    );
    let _ = writeln!(
        s,
        "time scale     1 macsec = {} {} of problem time = {} s real time",
        t.problem_per_macsec,
        t.problem_unit,
        crate::present::show(t.real_seconds_per_macsec, crate::present::Quantity::Time)
    );
}

/// The components' sheet lines by section, and the jacks wired to nothing.
struct ComponentLines {
    amplifiers: Vec<String>,
    pots: Vec<String>,
    sources: Vec<String>,
    open: Vec<String>,
}

/// Each component's sheet line (what feeds its inputs, its setting), and
/// the open jacks, in board order.
fn component_lines(f: &BoardFile, pots: &BTreeMap<String, (f64, String)>) -> ComponentLines {
    let mut feeds: BTreeMap<&str, Vec<&str>> = BTreeMap::new();
    for (from, to) in &f.wires {
        feeds.entry(to.as_str()).or_default().push(from.as_str());
    }
    let source = |jack: String| -> String {
        match feeds.get(jack.as_str()) {
            Some(v) => v.join(" + "),
            None => "OPEN".into(),
        }
    };
    let mut lines = ComponentLines {
        amplifiers: Vec::new(),
        pots: Vec::new(),
        sources: Vec::new(),
        open: Vec::new(),
    };
    for c in &f.components {
        let kind = c.kind();
        let line = kind.sheet_line(&SheetContext {
            source: &|jack: &str| source(jack.to_string()),
            setting: pots.get(c.name()),
            reference: f.machine.reference,
        });
        match line {
            SheetLine::Amplifier(l) => lines.amplifiers.push(l),
            SheetLine::Pot(l) => lines.pots.push(l),
            SheetLine::Source(l) => lines.sources.push(l),
        }
        for jack in kind.jacks() {
            let full = format!("{}.{jack}", c.name());
            if !feeds.contains_key(full.as_str()) {
                lines.open.push(full);
            }
        }
    }
    lines
}

/// Writes the PARAMETERS section (nothing if there are none): each value
/// and the pot settings it makes through its law.
fn write_parameters(s: &mut String, params: &[ParamValue]) {
    if params.is_empty() {
        return;
    }
    let _ = writeln!(s, "\nPARAMETERS (set pots through the scale factors)");
    for p in params {
        let law = match p.law {
            Law::Proportional => format!("{} per {}", p.pot_per_unit, p.unit),
            Law::Reciprocal => format!("{} / value", p.pot_per_unit),
        };
        let pots: Vec<String> = p
            .pot_settings()
            .iter()
            .map(|(n, v)| {
                format!(
                    "{n} = {}",
                    crate::present::show(*v, crate::present::Quantity::Pot)
                )
            })
            .collect();
        let _ = writeln!(
            s,
            "  {:<4} = {:<10} {:<18} sets {}  (pot {law}){}",
            p.name,
            p.value,
            p.unit,
            pots.join(", "),
            if p.doc.is_empty() {
                String::new()
            } else {
                format!("  — {}", p.doc)
            }
        );
    }
}

/// Writes the open jacks and, for a figure shown alone, the boards that
/// patch it in.
fn write_open_jacks(s: &mut String, board: &LoadedBoard, open: &[String]) {
    let _ = writeln!(s);
    if open.is_empty() {
        let _ = writeln!(s, "OPEN JACKS     none");
    } else {
        let _ = writeln!(
            s,
            "OPEN JACKS     {} (wired to nothing on this board)",
            open.join(", ")
        );
    }
    // A figure shown alone: say which boards patch it in (read only here).
    let whole = crate::machine::board::including_boards(&board.source.path);
    if !whole.is_empty() {
        let names: Vec<String> = whole.iter().map(|b| b.display().to_string()).collect();
        let _ = writeln!(
            s,
            "PART OF        {} (run one of those; this part alone is not a whole board)",
            names.join(", ")
        );
    }
}

/// The MACHINE PROFILE section: which imperfections are on.
pub fn profile_section(profile: &Profile) -> String {
    let lines = profile.describe();
    if lines.is_empty() {
        "MACHINE PROFILE ideal (no imperfections)\n".to_string()
    } else {
        let mut s = String::from("MACHINE PROFILE\n");
        for l in lines {
            let _ = writeln!(s, "  {l}");
        }
        s
    }
}

/// The operator's "pot setting under load": for each pot, the ratio it
/// should deliver, the ratio it delivers if set to that value under load,
/// and the dial setting that delivers the intended ratio.
pub fn loaded_dials(
    profile: &Profile,
    loads: &[(String, f64)],
    pots: &BTreeMap<String, (f64, String)>,
) -> String {
    let mut s = String::new();
    match profile.pot_loading {
        Some(l) => {
            let _ = writeln!(
                s,
                "POT SETTINGS UNDER LOAD  (pots of {} Ω; inputs of {} Ω / gain)",
                l.pot_ohms, l.feedback_ohms
            );
        }
        None => {
            let _ = writeln!(
                s,
                "POT SETTINGS UNDER LOAD  (no pot loading in this machine profile: every dial reads its ratio)"
            );
        }
    }
    let _ = writeln!(
        s,
        "  {:<8} {:>10} {:>10} {:>14} {:>10}",
        "pot", "ratio", "load R/RL", "if set so", "set dial"
    );
    for (name, load) in loads {
        let Some((intended, _)) = pots.get(name) else {
            let _ = writeln!(s, "  {name:<8} {:>10}", "NOT SET");
            continue;
        };
        let unloaded = Profile {
            pot_digits: None,
            ..profile.clone()
        };
        let delivered = unloaded.delivered(*intended, *load);
        let dial = Profile::dial_for(*intended, *load);
        let _ = writeln!(
            s,
            "  {name:<8} {intended:>10.4} {load:>10.4} {delivered:>14.6} {dial:>10.4}"
        );
    }
    s
}
