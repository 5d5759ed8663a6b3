//! Argument groups and value parsers shared by several commands: the
//! setting (`--pots`, `--set`), the panel (`--pot`, `--machine`, `--seed`
//! on top of the setting), the strip chart's `--time-axis`, and the
//! parsers that check every number where it enters (finite, positive
//! macsecs, tolerances, runs, threads, `NAME=VALUE`).

use std::path::PathBuf;

use anyhow::Result;
use clap::Args;

use anacomp::machine::profile::Profile;
use anacomp::present::render;

use super::common::UsageError;

/// `reproduce --threads` accepts up to this many worker threads, or the
/// number of cores if there are more.
pub const MAX_THREADS: usize = 64;

/// The pot sheet and the parameter values: what every command that
/// evaluates settings takes.
#[derive(Args, Debug, Clone)]
pub struct SettingArgs {
    /// Pot sheet file with the dial settings (overrides the board's own).
    #[arg(long, value_name = "SHEET")]
    pub pots: Option<PathBuf>,
    /// Set a physical parameter, e.g. --set K3=250 (repeatable); its pots
    /// follow through the scale factors.
    #[arg(long = "set", value_name = "NAME=VALUE", value_parser = parse_assignment)]
    pub set: Vec<(String, f64)>,
}

/// The settings and single pots: what the commands that patch one setting
/// (`run`, `show`, `check`) take.
#[derive(Args, Debug, Clone)]
pub struct PanelArgs {
    #[command(flatten)]
    pub setting: SettingArgs,
    /// Set one pot, e.g. --pot P1=0.1250 (repeatable; applied last).
    #[arg(long = "pot", value_name = "NAME=VALUE", value_parser = parse_assignment)]
    pub pot: Vec<(String, f64)>,
    /// The machine's imperfections: `ideal`, or `1960` for the typical
    /// 1960 machine (replaces the board's and the sheet's profile).
    #[arg(long, value_enum, value_name = "PROFILE")]
    pub machine: Option<MachineArg>,
    /// Reseed every noise generator (generator j of the board gets
    /// SEED + j·2³²) and, with `--machine 1960`, the drawn amplifier
    /// offsets and integrator drifts (default: the board's seeds, 0).
    #[arg(long, value_name = "SEED")]
    pub seed: Option<u64>,
}

/// What the panel's `--machine` and `--seed` ask of the compiler.
#[derive(Debug, Clone, Default)]
pub struct MachineSetting {
    /// The imperfections (`None`: the sheet's or board's).
    pub profile: Option<Profile>,
    /// The noise generators' seed (`None`: the board's).
    pub seed: Option<u64>,
}

/// A machine profile named on the command line.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum MachineArg {
    /// Every element ideal.
    Ideal,
    /// The typical 1960 machine (`src/machine/profile.rs`).
    #[value(name = "1960")]
    M1960,
}

impl PanelArgs {
    /// The profile and seed `--machine` and `--seed` ask for.
    pub fn machine(&self) -> MachineSetting {
        MachineSetting {
            profile: self.machine.map(|m| match m {
                MachineArg::Ideal => Profile::default(),
                MachineArg::M1960 => Profile::machine_1960(self.seed.unwrap_or(0)),
            }),
            seed: self.seed,
        }
    }
}

/// The strip chart's time axis (`run`, `transient`).
#[derive(Args, Debug, Clone)]
pub struct TimeAxisArg {
    /// The chart's x axis: machine time in macsecs, the board's problem
    /// time (its problem_unit, e.g. airsecs) or real seconds (refused if
    /// the board declares no time scale).
    #[arg(long = "time-axis", value_name = "TIME", default_value = "machine",
          value_parser = clap::builder::TypedValueParser::map(
              clap::builder::PossibleValuesParser::new(render::TimeAxis::NAMES),
              |s: String| render::TimeAxis::from_name(&s).unwrap_or_default()))]
    pub time_axis: render::TimeAxis,
}

impl TimeAxisArg {
    /// The axis for a board of time scale `time`; a refused one is a
    /// command-line error.
    pub fn scale(&self, time: &anacomp::machine::program::TimeScale) -> Result<render::AxisScale> {
        Ok(self
            .time_axis
            .scale(time)
            .map_err(|e| UsageError(e.to_string()))?)
    }
}

/// A finite number (`-0` is read as `0`).
pub fn parse_finite(s: &str) -> Result<f64, String> {
    match s.trim().parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v + 0.0),
        Ok(v) => Err(format!("{v} is not a finite number")),
        Err(_) => Err(format!("`{s}` is not a number")),
    }
}

/// A length of machine time: positive and finite (whether it is usable
/// with the board's step is checked with the board).
pub fn parse_macsecs(s: &str) -> Result<f64, String> {
    let v = parse_finite(s)?;
    if v > 0.0 {
        Ok(v)
    } else {
        Err(format!(
            "{v} macsecs: a length of machine time must be positive"
        ))
    }
}

/// A tolerance: finite and not negative.
pub fn parse_tolerance(s: &str) -> Result<f64, String> {
    let v = parse_finite(s)?;
    if v >= 0.0 {
        Ok(v)
    } else {
        Err(format!(
            "{}: a tolerance cannot be negative",
            anacomp::machine::number::number(v)
        ))
    }
}

/// The most worker threads `reproduce` takes here.
fn max_threads() -> usize {
    std::thread::available_parallelism()
        .map_or(1, |n| n.get())
        .max(MAX_THREADS)
}

/// A number of runs: 1 to 10 000.
pub fn parse_runs(s: &str) -> Result<usize, String> {
    match s.trim().parse::<usize>() {
        Ok(n) if (1..=10_000).contains(&n) => Ok(n),
        _ => Err(format!("`{s}` is not a number of runs from 1 to 10000")),
    }
}

/// A number of worker threads: 1 up to [`max_threads`].
pub fn parse_threads(s: &str) -> Result<usize, String> {
    let n: usize = s
        .trim()
        .parse()
        .map_err(|_| format!("`{s}` is not a whole number of threads"))?;
    let max = max_threads();
    if n == 0 {
        Err("at least one worker thread is needed".into())
    } else if n > max {
        Err(format!(
            "{n} threads is more than the {max} allowed ({MAX_THREADS}, or the number of cores if more)"
        ))
    } else {
        Ok(n)
    }
}

/// `NAME=VALUE` with a finite value.
pub fn parse_assignment(s: &str) -> Result<(String, f64), String> {
    let (name, value) = s
        .split_once('=')
        .ok_or_else(|| format!("`{s}` is not NAME=VALUE (e.g. P1=0.25)"))?;
    let v = parse_finite(value).map_err(|why| format!("`{s}`: {why}"))?;
    Ok((name.trim().to_string(), v))
}
