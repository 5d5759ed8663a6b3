//! How a run ended, once: the [`Outcome`] of a run (or of a setting that
//! was never run), built from the program and the run (which keeps the
//! [`RunPlan`] it was run to), and the [`Status`] that says whether its
//! readings mean something. Every view (run text, chart banner and legend, readings CSV,
//! JSON, console, sweep marks, report rows) reads it; its words and its
//! severity are in [`crate::present::outcome`].
//!
//! The rule is the engine's ([`Run::is_valid`]): a run is valid when it
//! ended as its plan means (settled under [`RunPlan::Settle`], reached the
//! end under [`RunPlan::FullLength`] or [`RunPlan::ReadAt`]) with no
//! amplifier overloaded. Divergence beats an overload, an overload beats
//! how the run ended.

use crate::analysis::linear::ModeInfo;
use crate::machine::engine::{Run, RunPlan, Stop};
use crate::machine::program::{OpenSaturation, Program};

/// What kind of ending a run had: the verdict, with no details.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Status {
    /// Every meter settled, nothing overloaded.
    Settled,
    /// Ran the full length its plan asks for, nothing overloaded.
    FullLength,
    /// Read at the planned time (when the ideal machine settles), nothing
    /// overloaded.
    ReadAsPlanned,
    /// The meters did not settle within the longest run.
    NotSettled,
    /// The run diverged.
    Diverged,
    /// An amplifier overloaded.
    Overloaded,
    /// The eigenvalues say it cannot settle (checked before running).
    Unstable,
    /// The settings cannot be patched.
    Refused,
}

impl Status {
    /// Every status, for parsing.
    pub const ALL: [Status; 8] = [
        Status::Settled,
        Status::FullLength,
        Status::ReadAsPlanned,
        Status::NotSettled,
        Status::Diverged,
        Status::Overloaded,
        Status::Unstable,
        Status::Refused,
    ];

    /// Whether the physical values of such a run mean something.
    pub fn valid(self) -> bool {
        matches!(
            self,
            Status::Settled | Status::FullLength | Status::ReadAsPlanned
        )
    }
}

/// The first amplifier that overloaded, and how many others did.
#[derive(Debug, Clone, PartialEq)]
pub struct FirstOverload {
    /// Its name.
    pub component: String,
    /// Machine time of its first overload, macsecs.
    pub first_at: f64,
    /// Its largest |output|, volts (signed value at the peak).
    pub peak: f64,
    /// Machine time of the peak, macsecs.
    pub peak_at: f64,
    /// The reference it passed, volts.
    pub reference: f64,
    /// How many other amplifiers overloaded.
    pub others: usize,
}

/// What an outcome's status concerns.
#[derive(Debug, Clone, PartialEq)]
pub enum Detail {
    /// Nothing more (a valid or unsettled run, or one read back from a
    /// readings CSV, which keeps the status only).
    None,
    /// The amplifier that diverged and its value, volts (± the divergence
    /// limit if it overflowed within a step, 0 V if it became NaN).
    Diverged {
        /// Its name.
        component: String,
        /// Its value, volts.
        value: f64,
        /// If it is an open amplifier, its loop held at that value: the
        /// residual sum of its inputs and the loop's slope.
        open: Option<OpenSaturation>,
    },
    /// The first overload.
    Overloaded(FirstOverload),
    /// The mode that grows.
    Unstable(ModeInfo),
    /// The compiler's refusal.
    Refused(String),
}

/// How one run, or one setting, ended.
#[derive(Debug, Clone, PartialEq)]
pub struct Outcome {
    /// The verdict.
    pub status: Status,
    /// Machine time the run stopped at, macsecs (0 for a setting that was
    /// never run).
    pub at: f64,
    /// What the verdict concerns.
    pub detail: Detail,
}

impl Outcome {
    /// The outcome of `run` of `p` (run to its plan, [`Run::plan`]).
    pub fn of(p: &Program, run: &Run) -> Self {
        let name = |c: usize| {
            p.components
                .get(c)
                .map_or_else(|| format!("#{c}"), |x| x.name.clone())
        };
        let (status, detail) = match run.stop {
            Stop::Diverged {
                component, value, ..
            } => (
                Status::Diverged,
                Detail::Diverged {
                    component: name(component),
                    value,
                    open: p.open_saturation(component, &run.states, run.time, value),
                },
            ),
            _ if !run.overloads.is_empty() => {
                let o = &run.overloads[0];
                (
                    Status::Overloaded,
                    Detail::Overloaded(FirstOverload {
                        component: name(o.component),
                        first_at: o.first_at,
                        peak: o.peak,
                        peak_at: o.peak_at,
                        reference: p.reference,
                        others: run.overloads.len() - 1,
                    }),
                )
            }
            Stop::Settled { .. } => (Status::Settled, Detail::None),
            Stop::TimeLimit { .. } => (
                match run.plan {
                    RunPlan::Settle => Status::NotSettled,
                    RunPlan::FullLength => Status::FullLength,
                    RunPlan::ReadAt(_) => Status::ReadAsPlanned,
                },
                Detail::None,
            ),
        };
        let at = match run.stop {
            Stop::Settled { at } | Stop::TimeLimit { at } | Stop::Diverged { at, .. } => at,
        };
        debug_assert_eq!(status.valid(), run.is_valid());
        Outcome { status, at, detail }
    }

    /// A setting refused before running because its mode `mode` grows.
    pub fn unstable(mode: ModeInfo) -> Self {
        Outcome {
            status: Status::Unstable,
            at: 0.0,
            detail: Detail::Unstable(mode),
        }
    }

    /// A setting the board refuses (the compiler's message).
    pub fn refused(why: String) -> Self {
        Outcome {
            status: Status::Refused,
            at: 0.0,
            detail: Detail::Refused(why),
        }
    }

    /// Whether the physical values mean something.
    pub fn valid(&self) -> bool {
        self.status.valid()
    }

    /// The amplifier that overloaded first, if one did.
    pub fn overloaded(&self) -> Option<&str> {
        match &self.detail {
            Detail::Overloaded(o) => Some(&o.component),
            _ => None,
        }
    }

    /// The growing mode of an unstable setting.
    pub fn unstable_mode(&self) -> Option<&ModeInfo> {
        match &self.detail {
            Detail::Unstable(m) => Some(m),
            _ => None,
        }
    }
}
