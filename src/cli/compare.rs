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
use anacomp::present::provenance::{Mismatch, VERSION};
use anacomp::present::record::{self, Kind, Record, differences_text};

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

/// The comparison printed after the run block. Runs of other boards are
/// compared with a warning; criteria that the two runs' sheets weigh
/// differently are left out (their numbers are not one quantity), with a
/// warning naming them; a file without provenance is said to be one.
pub fn text(this: &Record, other: &Record, path: &Path) -> String {
    let mut warnings = Vec::new();
    let mut left_out = Vec::new();
    match (&this.provenance, &other.provenance) {
        (Some(mine), Some(theirs)) => {
            for m in mine.mismatches(theirs) {
                if let Mismatch::Weights { criteria } = &m {
                    left_out.clone_from(criteria);
                }
                warnings.push(format!("warning   {m}\n"));
            }
        }
        (Some(_), None) => warnings.push(format!(
            "warning   {} does not say which board, sheet and setting it was run with (written before anacomp {VERSION}): check they match this run's\n",
            record::readings_path(path).display()
        )),
        _ => {}
    }
    let keep = |r: &Record| {
        let mut r = r.clone();
        r.quantities.retain(|q| {
            !matches!(q.kind, Kind::Criterion | Kind::CriterionPhysical)
                || !left_out.contains(&q.name)
        });
        r
    };
    format!(
        "compared  with {} ({}, stopped at τ = {} macsecs)\n{}{}",
        path.display(),
        anacomp::present::outcome::word(&other.outcome),
        anacomp::present::show(other.outcome.at, anacomp::present::Quantity::Time),
        warnings.concat(),
        differences_text(&keep(this), &keep(other))
    )
}
