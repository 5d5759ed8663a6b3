//! `anacomp run`'s output names and `--compare`: the default stem carries
//! the setting (board and sheet stems, then every `--set`, `--pot`,
//! `--machine`, `--seed`, `--step`, `--max-time` and `--time-axis` given,
//! see [`super::names`]), so reruns with other settings do not overwrite
//! each other; `--compare OTHER.csv` reads
//! a run written with `--csv` (its trace and `OTHER.readings.csv`, the
//! format in [`anacomp::present::record`]).

use std::path::Path;

use anyhow::Result;

use anacomp::output;
use anacomp::present::record::{self, Record, differences_text};

use anacomp::machine::setup::Compiled;

use super::names;
use super::run::RunArgs;

/// The output stem of a run of `p`: `--name`, or one built from the
/// setting; checked before any work (a [`super::common::UsageError`] if it
/// cannot be used).
pub fn stem(args: &RunArgs, p: &Compiled) -> Result<String> {
    let Some(given) = &args.name else {
        let stem = default_stem(args, p);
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

/// `BOARD[-SHEET][-K3=250…]` ([`super::names`]), then `--step`,
/// `--max-time` and a `--time-axis` other than machine time.
fn default_stem(args: &RunArgs, p: &Compiled) -> String {
    let mut tags = names::panel_tags(p, &args.panel);
    if let Some(h) = args.step {
        tags.push(record::tag("step", h));
    }
    if let Some(t) = args.max_time {
        tags.push(record::tag("max_time", t));
    }
    tags.extend(names::axis_tag(args.time_axis.time_axis));
    names::stem(&args.board, args.panel.setting.pots.as_deref(), None, &tags)
}

/// The run `--compare` names, read before any work.
pub fn other(args: &RunArgs) -> Result<Option<Record>> {
    args.compare
        .as_deref()
        .map(|p| Record::load(p).map_err(anyhow::Error::new))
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
