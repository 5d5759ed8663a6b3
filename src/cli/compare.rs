//! `anacomp run`'s output names and `--compare`: the default stem carries
//! the setting (board and sheet stems, then every `--set`, `--pot`,
//! `--machine`, `--seed`, `--step` and `--max-time` given), so reruns with
//! other settings do not overwrite each other; `--compare OTHER.csv` reads
//! a run written with `--csv` (its trace and `OTHER.readings.csv`, the
//! format in [`anacomp::present::record`]).

use std::path::Path;

use anyhow::Result;

use anacomp::output;
use anacomp::present::record::{self, Record, differences_text};

use super::args::MachineArg;
use super::run::RunArgs;

/// The output stem of a run: `--name`, or one built from the setting;
/// checked before any work (a [`super::common::UsageError`] if it cannot
/// be used).
pub fn stem(args: &RunArgs) -> Result<String> {
    let Some(given) = &args.name else {
        let stem = default_stem(args);
        return output::check_name(&stem).map(|()| stem).map_err(|e| {
            super::common::UsageError(format!(
                "the output name built from the settings cannot be used: {}\n    hint: give one with --name",
                e.reason
            ))
            .into()
        });
    };
    super::common::check_stem(given)?;
    Ok(given.clone())
}

/// `BOARD[-SHEET][-K3=250…]`: each parameter once, with its last value.
fn default_stem(args: &RunArgs) -> String {
    let panel = &args.panel;
    let mut sets: Vec<(String, f64)> = Vec::new();
    for (n, v) in &panel.setting.set {
        match sets.iter_mut().find(|(m, _)| m == n) {
            Some(entry) => entry.1 = *v,
            None => sets.push((n.clone(), *v)),
        }
    }
    let mut tags: Vec<String> = sets
        .iter()
        .chain(&panel.pot)
        .map(|(n, v)| record::tag(n, *v))
        .collect();
    if let Some(m) = panel.machine {
        tags.push(format!(
            "machine={}",
            match m {
                MachineArg::Ideal => "ideal",
                MachineArg::M1960 => "1960",
            }
        ));
        if panel.seed != 0 {
            tags.push(format!("seed={}", panel.seed));
        }
    }
    if let Some(h) = args.step {
        tags.push(record::tag("step", h));
    }
    if let Some(t) = args.max_time {
        tags.push(record::tag("max_time", t));
    }
    record::stem(&args.board, panel.setting.pots.as_deref(), &tags)
}

/// The run `--compare` names, read before any work.
pub fn other(args: &RunArgs) -> Result<Option<Record>> {
    args.compare
        .as_deref()
        .map(|p| Record::load(p).map_err(anyhow::Error::msg))
        .transpose()
}

/// The comparison printed after the run block.
pub fn text(this: &Record, other: &Record, path: &Path) -> String {
    format!(
        "compared  with {} ({}, stopped at τ = {} macsecs)\n{}",
        path.display(),
        anacomp::present::outcome::word(&other.outcome),
        anacomp::present::exact(other.outcome.at),
        differences_text(this, other)
    )
}
