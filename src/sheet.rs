//! The operator's setting sheet: a board printed as amplifiers, pots with
//! settings, wiring, scale factors, meters and open jacks.
//!
//! Works from the board as written (not the compiled program), so a partial
//! board such as one figure of the airplane shows with its open jacks listed.

use std::collections::BTreeMap;
use std::fmt::Write;

use crate::board::{ComponentSpec, IcSpec, Law, LoadedBoard, Polarity, TimeSpec};
use crate::compiler::ParamValue;

/// Renders the setting sheet of a board with the given pot settings (name →
/// (setting, origin)), parameter values, and a pot sheet's scale factors
/// and time scale (replacing the board's).
pub fn setting_sheet(
    board: &LoadedBoard,
    pots: &BTreeMap<String, (f64, String)>,
    params: &[ParamValue],
    scales: &BTreeMap<String, f64>,
    time: Option<&TimeSpec>,
) -> String {
    let f = &board.file;
    let mut s = String::new();
    let m = &f.machine;
    let t = time.unwrap_or(&f.time);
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
        "time scale     1 macsec = {} {} of problem time = {:.6} s real time",
        t.problem_per_macsec, t.problem_unit, t.real_seconds_per_macsec
    );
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
    let mut open = Vec::new();
    let mut note_open = |jack: String| {
        if !feeds.contains_key(jack.as_str()) {
            open.push(jack);
        }
    };
    let _ = writeln!(s, "\nAMPLIFIERS (all invert)");
    for c in &f.components {
        match c {
            ComponentSpec::Integrator { name, inputs, ic } => {
                let ins: Vec<String> = inputs
                    .iter()
                    .enumerate()
                    .map(|(j, g)| {
                        format!(
                            "in{} ×{g} ← {}",
                            j + 1,
                            source(format!("{name}.in{}", j + 1))
                        )
                    })
                    .collect();
                let ic_text = match ic {
                    IcSpec::Zero => "0 V".to_string(),
                    IcSpec::Volts(v) => format!("{v} V"),
                    IcSpec::Wired => format!("−(ic ← {})", source(format!("{name}.ic"))),
                };
                let _ = writeln!(
                    s,
                    "  {name:<8} integrator  IC {ic_text:<14} {}",
                    ins.join("; ")
                );
                for j in 1..=inputs.len() {
                    note_open(format!("{name}.in{j}"));
                }
                if *ic == IcSpec::Wired {
                    note_open(format!("{name}.ic"));
                }
            }
            ComponentSpec::Summer { name, inputs } => {
                let ins: Vec<String> = inputs
                    .iter()
                    .enumerate()
                    .map(|(j, g)| {
                        format!(
                            "in{} ×{g} ← {}",
                            j + 1,
                            source(format!("{name}.in{}", j + 1))
                        )
                    })
                    .collect();
                let _ = writeln!(s, "  {name:<8} summer      {:<17} {}", "", ins.join("; "));
                for j in 1..=inputs.len() {
                    note_open(format!("{name}.in{j}"));
                }
            }
            ComponentSpec::Inverter { name } => {
                let _ = writeln!(
                    s,
                    "  {name:<8} inverter    {:<17} in ×1 ← {}",
                    "",
                    source(format!("{name}.in"))
                );
                note_open(format!("{name}.in"));
            }
            ComponentSpec::Squarer { name } => {
                let _ = writeln!(
                    s,
                    "  {name:<8} squarer     {:<17} in ← {}  (out = e²/{})",
                    "",
                    source(format!("{name}.in")),
                    m.reference
                );
                note_open(format!("{name}.in"));
            }
            _ => {}
        }
    }
    let _ = writeln!(s, "\nPOTS");
    for c in &f.components {
        if let ComponentSpec::Pot { name } = c {
            let setting = pots
                .get(name)
                .map_or("  NOT SET".to_string(), |(v, o)| format!("{v:.4}  ({o})"));
            let _ = writeln!(
                s,
                "  {name:<8} {setting:<28} in ← {}",
                source(format!("{name}.in"))
            );
            note_open(format!("{name}.in"));
        }
    }
    let refs: Vec<String> = f
        .components
        .iter()
        .filter_map(|c| match c {
            ComponentSpec::Reference { name, polarity } => {
                let sign = if *polarity == Polarity::Plus {
                    "+"
                } else {
                    "−"
                };
                Some(format!("{name} = {sign}{} V", m.reference))
            }
            _ => None,
        })
        .collect();
    if !refs.is_empty() {
        let _ = writeln!(s, "\nREFERENCE     {}", refs.join("; "));
    }
    if !params.is_empty() {
        let _ = writeln!(s, "\nPARAMETERS (set pots through the scale factors)");
        for p in params {
            let law = match p.law {
                Law::Proportional => format!("{} per {}", p.pot_per_unit, p.unit),
                Law::Reciprocal => format!("{} / value", p.pot_per_unit),
            };
            let pots: Vec<String> = p
                .pot_settings()
                .iter()
                .map(|(n, v)| format!("{n} = {v:.4}"))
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
    let _ = writeln!(s, "\nSCALE FACTORS");
    for v in &f.variables {
        let unit = if v.unit.is_empty() {
            "unit"
        } else {
            v.unit.as_str()
        };
        let (vpu, origin) = match scales.get(&v.name) {
            Some(x) => (*x, "  (sheet)"),
            None => (v.volts_per_unit, ""),
        };
        let _ = writeln!(s, "  {:<10} on {:<8} {vpu} V/{unit}{origin}", v.name, v.at);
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
    s
}
