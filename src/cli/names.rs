//! Default output names: every command's file stem starts with the board's
//! and the sheet's file stems, then the command's word (none for `run`),
//! then the setting as `NAME=VALUE` tags (each parameter and pot once,
//! under the name the board spells, with its last value), so runs of other
//! boards, sheets, commands or settings never overwrite each other
//! (`airplane-cruise-K3=250`, `fig3_etkin-sweep-K1=0..1..0.05`,
//! `fig3_etkin-check-P_DAMP=0.2`).

use std::path::Path;

use anacomp::machine::compiler::settings::resolve_name;
use anacomp::machine::setup::Compiled;
use anacomp::present::record;
use anacomp::present::render::TimeAxis;

use super::args::{MachineArg, PanelArgs};

/// The parameter or pot `given` names on `p`, spelled as the board spells
/// it (parameters first, names matched regardless of case, as the compiler
/// matches them); `given` itself if it names neither.
pub fn canonical(p: &Compiled, given: &str) -> String {
    let parameters: Vec<&str> = p.setup.parameters.iter().map(|q| q.name.as_str()).collect();
    let pots: Vec<&str> = p.setup.pots.iter().map(|(n, _, _)| n.as_str()).collect();
    resolve_name(given, &parameters)
        .or_else(|_| resolve_name(given, &pots))
        .map_or_else(|_| given.to_string(), str::to_string)
}

/// `NAME=VALUE` tags of `settings` in the order first given, each name
/// once (resolved with [`canonical`]) with its last value.
pub fn tags(p: &Compiled, settings: &[(String, f64)]) -> Vec<String> {
    let mut last: Vec<(String, f64)> = Vec::new();
    for (n, v) in settings {
        let n = canonical(p, n);
        match last.iter_mut().find(|(m, _)| *m == n) {
            Some(entry) => entry.1 = *v,
            None => last.push((n, *v)),
        }
    }
    last.iter().map(|(n, v)| record::tag(n, *v)).collect()
}

/// The tags of a panel: its `--set` values, then its `--pot` values, then
/// `machine=…` and `seed=…` if given.
pub fn panel_tags(p: &Compiled, panel: &PanelArgs) -> Vec<String> {
    let mut tags = tags(p, &panel.setting.set);
    tags.extend(self::tags(p, &panel.pot));
    if let Some(m) = panel.machine {
        tags.push(format!(
            "machine={}",
            match m {
                MachineArg::Ideal => "ideal",
                MachineArg::M1960 => "1960",
            }
        ));
    }
    if let Some(seed) = panel.seed {
        tags.push(format!("seed={seed}"));
    }
    tags
}

/// `BOARD[-SHEET][-COMMAND][-TAGS…]`.
pub fn stem(board: &Path, sheet: Option<&Path>, command: Option<&str>, tags: &[String]) -> String {
    let mut parts: Vec<String> = command.map(str::to_string).into_iter().collect();
    parts.extend(tags.iter().cloned());
    record::stem(board, sheet, &parts)
}

/// The tag of a chart's time axis other than the default machine time
/// (`time_axis=real`), so a chart in other units does not replace it.
pub fn axis_tag(axis: TimeAxis) -> Option<String> {
    let name = match axis {
        TimeAxis::Machine => return None,
        TimeAxis::Problem => "problem",
        TimeAxis::Real => "real",
    };
    Some(format!("time_axis={name}"))
}
