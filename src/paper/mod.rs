//! Every number McClean (1960) reports (Secs. 2.3, 3.3, 4.2, 5), as data:
//! what it is, the paper's value, and a typed [`Query`] that computes the
//! emulator's counterpart through an [`Evaluator`] (machine runs, or the
//! exact linear analysis). The report's comparison table and the forensic
//! search ([`crate::paper::forensics`]) are both generated from [`NUMBERS`].

pub mod forensics;
pub mod report;
pub mod table;

use crate::analysis::minimize;
use crate::present::{Quantity, show};

/// Which study a number belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Condition {
    /// Sec. 2.3, Fig. 3: the check of Etkin's theorem.
    Fig3,
    /// Sec. 3.3: cruise, 30 000 ft, 500 mph.
    Cruise,
    /// Sec. 4.2: landing approach.
    Landing,
}

impl Condition {
    /// The two flight conditions.
    pub const FLIGHT: [Condition; 2] = [Condition::Cruise, Condition::Landing];

    /// Short name (`cruise`), also the stem of its pot sheet.
    pub fn key(self) -> &'static str {
        match self {
            Condition::Fig3 => "fig3",
            Condition::Cruise => "cruise",
            Condition::Landing => "landing",
        }
    }

    /// The quantity the paper minimises and reduces there: a meter's name
    /// (its machine reading) or a criterion's name.
    pub fn quantity(self) -> &'static str {
        match self {
            Condition::Fig3 => "x2",
            Condition::Cruise => "n2",
            Condition::Landing => "R'",
        }
    }
}

/// How the emulator's counterpart of a number is computed. Gains are
/// `[K1, K2, K3, K4]` in the board's units; "the quantity" is the
/// condition's [`Condition::quantity`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Query {
    /// Where the quantity is least as gain `gain` (0 = K1) varies over
    /// `range`, the other gains as in `fixed`.
    Optimum {
        /// The gain varied (index into K1–K4).
        gain: usize,
        /// The other gains.
        fixed: [f64; 4],
        /// The range searched (the paper's figure's).
        range: (f64, f64),
    },
    /// The reduction of the quantity at the optimum of `gain` (as
    /// [`Query::Optimum`]) from that gain at 0, in per cent.
    OptimumReduction {
        /// The gain varied.
        gain: usize,
        /// The other gains.
        fixed: [f64; 4],
        /// The range searched.
        range: (f64, f64),
    },
    /// The reduction of a quantity at `at` from its value at `from`, per
    /// cent: `100 (1 − Q(at)/Q(from))`. `of` names the quantity when it is
    /// not the condition's (a criterion or meter name).
    Reduction {
        /// Gains where the reduction is read.
        at: [f64; 4],
        /// Gains it is measured from.
        from: [f64; 4],
        /// Another quantity than the condition's, if any.
        of: Option<&'static str>,
    },
    /// A meter's physical mean square at `at` over its value at K = 0;
    /// as a reduction `100 (1 − ratio)` if `as_reduction`.
    Ratio {
        /// The meter.
        meter: &'static str,
        /// Gains.
        at: [f64; 4],
        /// Report `100 (1 − ratio)` instead of the ratio.
        as_reduction: bool,
    },
    /// The value of `gain` where the dynamics first become unstable going
    /// from `stable` toward `toward` (the eigenvalue boundary), the others
    /// as in `fixed`.
    Limit {
        /// The gain varied.
        gain: usize,
        /// The other gains.
        fixed: [f64; 4],
        /// A stable value to start from.
        stable: f64,
        /// How far to look.
        toward: f64,
    },
    /// A variable's value at τ = 0+, the initial response to the gust step.
    Initial {
        /// The variable (`n`).
        variable: &'static str,
    },
    /// A meter's reading at `at`: the machine reading `∫e² dτ` (V²·macsec),
    /// or with `physical` the physical `∫y² dt`; times `times` (the half
    /// area under a two-sided spectrum is half the integral square).
    Reading {
        /// The meter.
        meter: &'static str,
        /// Gains.
        at: [f64; 4],
        /// Physical units instead of machine volts.
        physical: bool,
        /// A factor applied to the reading.
        times: f64,
    },
}

impl Query {
    /// The kind of query, for tables.
    pub fn kind(&self) -> &'static str {
        match self {
            Query::Optimum { .. } => "optimum location",
            Query::OptimumReduction { .. } => "reduction at an optimum",
            Query::Reduction { .. } => "reduction",
            Query::Ratio { .. } => "ratio to K = 0",
            Query::Limit { .. } => "stability limit",
            Query::Initial { .. } => "initial value",
            Query::Reading { .. } => "meter reading",
        }
    }

    /// How a difference from the paper is measured for this kind: points
    /// for reductions, otherwise relative to the paper's value (at least
    /// `floor`, so a paper value of 0 can be compared).
    pub fn misfit(&self) -> Misfit {
        match *self {
            Query::Reduction { .. }
            | Query::OptimumReduction { .. }
            | Query::Ratio {
                as_reduction: true, ..
            } => Misfit::Points,
            Query::Optimum { range, .. } => Misfit::Relative {
                floor: OPTIMUM_FLOOR * (range.1 - range.0),
            },
            _ => Misfit::Relative { floor: 0.0 },
        }
    }
}

/// The least magnitude an optimum's misfit is relative to, as a fraction of
/// the range searched (so an optimum of 0 can be compared).
pub const OPTIMUM_FLOOR: f64 = 0.05;

/// How far an emulator value is from the paper's.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Misfit {
    /// Percentage points (reductions).
    Points,
    /// Per cent of the paper's value, or of `floor` if that is larger.
    Relative {
        /// The least magnitude divided by.
        floor: f64,
    },
}

/// The largest misfit one number contributes, and what a number with no
/// counterpart (unstable, refused) contributes: 100 % or 100 points.
pub const MISFIT_CAP: f64 = 100.0;

impl Misfit {
    /// The misfit of `value` against the paper's `paper`, capped at
    /// ±[`MISFIT_CAP`]; a missing value counts as the cap.
    pub fn of(self, value: Option<f64>, paper: f64) -> f64 {
        let Some(v) = value.filter(|v| v.is_finite()) else {
            return MISFIT_CAP;
        };
        let d = match self {
            Misfit::Points => v - paper,
            Misfit::Relative { floor } => 100.0 * (v - paper) / paper.abs().max(floor),
        };
        d.clamp(-MISFIT_CAP, MISFIT_CAP)
    }

    /// The unit of a misfit, for tables.
    pub fn unit(self) -> &'static str {
        match self {
            Misfit::Points => "pp",
            Misfit::Relative { .. } => "%",
        }
    }
}

/// One number the paper reports.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PaperNumber {
    /// Where it belongs.
    pub condition: Condition,
    /// Where the paper says it.
    pub section: &'static str,
    /// What it is.
    pub what: &'static str,
    /// The paper's words for the value (`≈ −0.07`, `120–220`).
    pub paper: &'static str,
    /// The value compared, or `None` where the paper gives no number to
    /// compare with (a range without a setting, "no appreciable gain").
    pub value: Option<f64>,
    /// How the emulator's counterpart is computed.
    pub query: Query,
}

impl PaperNumber {
    /// Whether the number counts in a misfit: it has a value and belongs to
    /// a flight condition.
    pub fn scored(&self) -> bool {
        self.value.is_some() && self.condition != Condition::Fig3
    }

    /// The unit of the emulator's value, for tables.
    pub fn unit(&self) -> &'static str {
        match self.query.misfit() {
            Misfit::Points => "%",
            Misfit::Relative { .. } => "",
        }
    }
}

const Z: [f64; 4] = [0.0; 4];

/// The cruise optimum of K4 = 630 deg/(rad/s²) in the board's rad/(rad/airsec²):
/// 630/57.3 × 95.3² (95.3 airsecs per second).
pub const CRUISE_K4_630: f64 = 630.0 / 57.3 * 95.3 * 95.3;

/// The paper's best cruise gains (Sec. 3.3).
pub const CRUISE_BEST: [f64; 4] = [0.44, 0.40, 250.0, 0.0];

/// The paper's best landing gains (Sec. 4.2).
pub const LANDING_BEST: [f64; 4] = [0.30, 0.25, 170.0, 0.0];

/// Shorthands for the table below.
const fn optimum(gain: usize, fixed: [f64; 4], range: (f64, f64)) -> Query {
    Query::Optimum { gain, fixed, range }
}

const fn ratio(meter: &'static str, at: [f64; 4], as_reduction: bool) -> Query {
    Query::Ratio {
        meter,
        at,
        as_reduction,
    }
}

const fn reduction(at: [f64; 4]) -> Query {
    Query::Reduction {
        at,
        from: Z,
        of: None,
    }
}

const fn number(
    condition: Condition,
    section: &'static str,
    what: &'static str,
    paper: &'static str,
    value: Option<f64>,
    query: Query,
) -> PaperNumber {
    PaperNumber {
        condition,
        section,
        what,
        paper,
        value,
        query,
    }
}

use Condition::{Cruise, Fig3, Landing};

/// Every number the paper reports (problem sheet §4, re-derived where the
/// scan is garbled), in the paper's order.
pub const NUMBERS: &[PaperNumber] = &[
    number(
        Fig3,
        "Sec. 2.3",
        "Fig. 3: ∫x² dt",
        "470",
        Some(470.0),
        Query::Reading {
            meter: "x2",
            at: Z,
            physical: true,
            times: 1.0,
        },
    ),
    number(
        Fig3,
        "Sec. 2.3",
        "Fig. 3: area under |G|²Φ (two-sided Φ), 0…∞, half ∫x² dt",
        "235",
        Some(235.0),
        Query::Reading {
            meter: "x2",
            at: Z,
            physical: true,
            times: 0.5,
        },
    ),
    number(
        Cruise,
        "Sec. 3.3, Eq. 3.13",
        "n(0+), g",
        "0.039",
        Some(0.039),
        Query::Initial { variable: "n" },
    ),
    number(
        Cruise,
        "Sec. 3.3, Eq. 3.14",
        "q̂(0+), rad/airsec",
        "2.02e-5",
        Some(2.02e-5),
        Query::Initial { variable: "q_hat" },
    ),
    number(
        Cruise,
        "Sec. 3.3",
        "useful range of e_n² (K = 0 at its top), V²·macsec",
        "120–220",
        Some(220.0),
        Query::Reading {
            meter: "n2",
            at: Z,
            physical: false,
            times: 1.0,
        },
    ),
    number(
        Cruise,
        "Sec. 3.3",
        "useful range of e_q² (not tied to a setting; K = 0 shown), V²·macsec",
        "0–8000",
        None,
        Query::Reading {
            meter: "q2",
            at: Z,
            physical: false,
            times: 1.0,
        },
    ),
    number(
        Cruise,
        "Sec. 3.3",
        "useful range of e_η² (not tied to a setting; best gains shown), V²·macsec",
        "0–25",
        None,
        Query::Reading {
            meter: "eta2",
            at: CRUISE_BEST,
            physical: false,
            times: 1.0,
        },
    ),
    number(
        Cruise,
        "Sec. 3.3, Fig. 11",
        "K1 alone: optimum",
        "0.04",
        Some(0.04),
        optimum(0, Z, (-0.1, 0.3)),
    ),
    number(
        Cruise,
        "Sec. 3.3, Fig. 11",
        "K1 = 0.04 alone: reduction, %",
        "≈2",
        Some(2.0),
        reduction([0.04, 0.0, 0.0, 0.0]),
    ),
    number(
        Cruise,
        "Sec. 3.3",
        "K1 = 0.04 alone: q̄² ratio to K = 0",
        "2.6",
        Some(2.6),
        ratio("q2", [0.04, 0.0, 0.0, 0.0], false),
    ),
    number(
        Cruise,
        "Sec. 3.3",
        "K1 alone: divergent below",
        "≈ −0.07",
        Some(-0.07),
        Query::Limit {
            gain: 0,
            fixed: Z,
            stable: 0.0,
            toward: -0.5,
        },
    ),
    number(
        Cruise,
        "Sec. 3.3, Fig. 11",
        "K1 with K2 = 0.40, K3 = 250: optimum",
        "0.44",
        Some(0.44),
        optimum(0, [0.0, 0.40, 250.0, 0.0], (0.0, 1.0)),
    ),
    number(
        Cruise,
        "Sec. 3.3, Fig. 13",
        "K2 alone: optimum",
        "0.68",
        Some(0.68),
        optimum(1, Z, (-0.5, 1.5)),
    ),
    number(
        Cruise,
        "Sec. 3.3, Fig. 13",
        "K2 = 0.68 alone: reduction, %",
        "20",
        Some(20.0),
        reduction([0.0, 0.68, 0.0, 0.0]),
    ),
    number(
        Cruise,
        "Sec. 3.3",
        "K2 = 0.68 alone: q̄² reduction, %",
        "58",
        Some(58.0),
        ratio("q2", [0.0, 0.68, 0.0, 0.0], true),
    ),
    number(
        Cruise,
        "Sec. 3.3, Fig. 13",
        "K2 with K1 = 0.44, K3 = 250: optimum",
        "0.40",
        Some(0.40),
        optimum(1, [0.44, 0.0, 250.0, 0.0], (-0.2, 1.2)),
    ),
    number(
        Cruise,
        "Sec. 3.3, Fig. 13",
        "K2 = 0.40 with K1 = 0.44, K3 = 250: reduction from K2 = 0, %",
        "5.5",
        Some(5.5),
        Query::Reduction {
            at: CRUISE_BEST,
            from: [0.44, 0.0, 250.0, 0.0],
            of: None,
        },
    ),
    number(
        Cruise,
        "Sec. 3.3",
        "K2 with K1 = 0.44, K3 = 250: unstable at",
        "1.0",
        Some(1.0),
        Query::Limit {
            gain: 1,
            fixed: [0.44, 0.0, 250.0, 0.0],
            stable: 0.4,
            toward: 5.0,
        },
    ),
    number(
        Cruise,
        "Sec. 3.3, Fig. 15",
        "K3 = 3700 alone: reduction, %",
        "28",
        Some(28.0),
        reduction([0.0, 0.0, 3700.0, 0.0]),
    ),
    number(
        Cruise,
        "Sec. 3.3, Fig. 15; Sec. 5 (300 deg/(rad/s))",
        "K3 = 500 alone: reduction, %",
        "22",
        Some(22.0),
        reduction([0.0, 0.0, 500.0, 0.0]),
    ),
    number(
        Cruise,
        "Sec. 3.3, Fig. 15",
        "K3 with K1 = 0.44, K2 = 0.40: optimum",
        "250",
        Some(250.0),
        optimum(2, [0.44, 0.40, 0.0, 0.0], (0.0, 1000.0)),
    ),
    number(
        Cruise,
        "Sec. 3.3, Fig. 15",
        "K3 = 250 with K1 = 0.44, K2 = 0.40: reduction from K3 = 0, %",
        "14.6",
        Some(14.6),
        Query::Reduction {
            at: CRUISE_BEST,
            from: [0.44, 0.40, 0.0, 0.0],
            of: None,
        },
    ),
    number(
        Cruise,
        "Sec. 3.3, Fig. 17",
        "K4 = 630 deg/(rad/s²) = 99 855 rad/(rad/airsec²) alone: reduction, %",
        "25",
        Some(25.0),
        reduction([0.0, 0.0, 0.0, CRUISE_K4_630]),
    ),
    number(
        Cruise,
        "Sec. 3.3, Fig. 17",
        "K4 with K1 = 0.44, K2 = 0.40, K3 = 250: optimum",
        "0",
        Some(0.0),
        optimum(3, CRUISE_BEST, (0.0, 20000.0)),
    ),
    number(
        Cruise,
        "Sec. 3.3",
        "best (0.44, 0.40, 250, 0): reduction, %",
        "36",
        Some(36.0),
        reduction(CRUISE_BEST),
    ),
    number(
        Cruise,
        "Sec. 5",
        "best cruise gains: reduction of the weighted mean square R (Eq. 3.9), %",
        "about 40",
        Some(40.0),
        Query::Reduction {
            at: CRUISE_BEST,
            from: Z,
            of: Some("R"),
        },
    ),
    number(
        Landing,
        "Sec. 4.2, Fig. 19",
        "K1 = 0.25 alone: reduction, %",
        "16",
        Some(16.0),
        reduction([0.25, 0.0, 0.0, 0.0]),
    ),
    number(
        Landing,
        "Sec. 4.2, Fig. 19",
        "K1 alone: optimum",
        "0.25",
        Some(0.25),
        optimum(0, Z, (-0.1, 1.0)),
    ),
    number(
        Landing,
        "Sec. 4.2",
        "K1 = 0.25 alone: q̄² ratio to K = 0",
        "2.5",
        Some(2.5),
        ratio("q2", [0.25, 0.0, 0.0, 0.0], false),
    ),
    number(
        Landing,
        "Sec. 4.2, Fig. 19",
        "K1 with K3 = 170: optimum",
        "0.43",
        Some(0.43),
        optimum(0, [0.0, 0.0, 170.0, 0.0], (0.0, 1.0)),
    ),
    number(
        Landing,
        "Sec. 4.2",
        "K1 = 0.43, K3 = 170: total reduction, %",
        "30",
        Some(30.0),
        reduction([0.43, 0.0, 170.0, 0.0]),
    ),
    number(
        Landing,
        "Sec. 4.2, Fig. 19",
        "K1 with K2 = 0.25, K3 = 170: optimum",
        "0.30",
        Some(0.30),
        optimum(0, [0.0, 0.25, 170.0, 0.0], (0.0, 1.0)),
    ),
    number(
        Landing,
        "Sec. 4.2, Fig. 20",
        "K2 = 0.11 alone: reduction, %",
        "13",
        Some(13.0),
        reduction([0.0, 0.11, 0.0, 0.0]),
    ),
    number(
        Landing,
        "Sec. 4.2, Fig. 20",
        "K2 alone: optimum",
        "0.11",
        Some(0.11),
        optimum(1, Z, (-0.2, 2.6)),
    ),
    number(
        Landing,
        "Sec. 4.2",
        "K1 = 0.3, K2 = 0.11: reduction, %",
        "27",
        Some(27.0),
        reduction([0.3, 0.11, 0.0, 0.0]),
    ),
    number(
        Landing,
        "Sec. 4.2, Fig. 20",
        "K2 with K1 = 0.3, K3 = 180: optimum",
        "0.25",
        Some(0.25),
        optimum(1, [0.3, 0.0, 180.0, 0.0], (-0.2, 2.6)),
    ),
    number(
        Landing,
        "Sec. 4.2",
        "K1 = 0.3, K2 = 0.25, K3 = 180: reduction, %",
        "30",
        Some(30.0),
        reduction([0.3, 0.25, 180.0, 0.0]),
    ),
    number(
        Landing,
        "Sec. 4.2",
        "K2 with K1 = 0.3, K3 = 180: divergent at",
        "2.4",
        Some(2.4),
        Query::Limit {
            gain: 1,
            fixed: [0.3, 0.0, 180.0, 0.0],
            stable: 0.25,
            toward: 20.0,
        },
    ),
    number(
        Landing,
        "Sec. 4.2, Fig. 21; Sec. 5 (375 deg/(rad/s))",
        "K3 = 250 alone: reduction, %",
        "20",
        Some(20.0),
        reduction([0.0, 0.0, 250.0, 0.0]),
    ),
    number(
        Landing,
        "Sec. 4.2, Fig. 21",
        "K3 alone: optimum",
        "250",
        Some(250.0),
        optimum(2, Z, (0.0, 600.0)),
    ),
    number(
        Landing,
        "Sec. 4.2, Fig. 21",
        "K3 with K2 = 0.25: optimum",
        "175",
        Some(175.0),
        optimum(2, [0.0, 0.25, 0.0, 0.0], (0.0, 600.0)),
    ),
    number(
        Landing,
        "Sec. 4.2",
        "K2 = 0.25, K3 = 175: reduction, %",
        "24",
        Some(24.0),
        reduction([0.0, 0.25, 175.0, 0.0]),
    ),
    number(
        Landing,
        "Sec. 4.2",
        "K1 = 0.3, K2 = 0.25, K3 = 175: reduction, %",
        "30",
        Some(30.0),
        reduction([0.3, 0.25, 175.0, 0.0]),
    ),
    number(
        Landing,
        "Sec. 4.2, Fig. 22",
        "K4 alone: reduction at its optimum, %",
        "no appreciable",
        None,
        Query::OptimumReduction {
            gain: 3,
            fixed: Z,
            range: (0.0, 5000.0),
        },
    ),
    number(
        Landing,
        "Sec. 4.2",
        "best (0.30, 0.25, 170, 0): reduction, %",
        "30",
        Some(30.0),
        reduction(LANDING_BEST),
    ),
];

/// The numbers of one condition.
pub fn of(condition: Condition) -> impl Iterator<Item = &'static PaperNumber> {
    NUMBERS.iter().filter(move |n| n.condition == condition)
}

/// What an evaluator says about one setting of the gains.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Point {
    /// Whether the values mean anything (settled, stable, patchable).
    pub valid: bool,
    /// Each meter's name, machine reading `∫e² dτ` and physical `∫y² dt`.
    pub meters: Vec<(String, f64, f64)>,
    /// Each criterion's name and value from the machine readings.
    pub criteria: Vec<(String, f64)>,
    /// Why it is not valid, or how it was computed ("on a rescaled
    /// sheet"), if worth saying.
    pub note: Option<String>,
}

impl Point {
    /// A quantity by name: a criterion's value or a meter's machine reading.
    pub fn quantity(&self, name: &str) -> Option<f64> {
        if !self.valid {
            return None;
        }
        self.criteria
            .iter()
            .find(|(n, _)| n == name)
            .map(|c| c.1)
            .or_else(|| self.meters.iter().find(|m| m.0 == name).map(|m| m.1))
            .filter(|v| v.is_finite())
    }

    /// A meter's reading by name, machine or physical.
    pub fn meter(&self, name: &str, physical: bool) -> Option<f64> {
        if !self.valid {
            return None;
        }
        self.meters
            .iter()
            .find(|m| m.0 == name)
            .map(|m| if physical { m.2 } else { m.1 })
            .filter(|v| v.is_finite())
    }
}

/// Something that can compute what a query needs: the meters at a setting
/// of the gains, whether a setting is stable, and the initial values.
pub trait Evaluator: Sync {
    /// The meters and criteria at gains `k`.
    fn point(&self, k: &[f64; 4]) -> Point;
    /// Whether the dynamics at `k` are unstable (`None`: cannot be patched).
    fn unstable(&self, k: &[f64; 4]) -> Option<bool>;
    /// A variable's value at τ = 0+ in its physical unit.
    fn initial(&self, variable: &str) -> Option<f64>;
}

/// The emulator's counterpart of one number, with what is worth saying
/// about how it was found.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Answer {
    /// The value, or `None` where there is none (unstable, refused…).
    pub value: Option<f64>,
    /// Notes: an optimum on a bound, a rescaled sheet, why there is none.
    pub notes: Vec<String>,
}

/// The tolerance of an optimum's location: this fraction of the range.
const OPTIMUM_TOLERANCE: f64 = 1e-4;

/// Points scanned before refining an optimum.
const OPTIMUM_SCAN: usize = 9;

/// Points scanned for the first unstable setting of a stability limit.
const LIMIT_SCAN: usize = 20;

/// Bisection steps of a stability limit after the scan (2⁻³⁰ of a step).
const LIMIT_BISECTIONS: usize = 30;

/// Computes `query` with `ev`; `quantity` is the condition's quantity.
pub fn answer(query: &Query, ev: &dyn Evaluator, quantity: &str) -> Answer {
    answer_near(query, ev, quantity, None)
}

/// The width of the window around a hint that an optimum is first sought
/// in, as a fraction of the range.
const HINT_WINDOW: f64 = 0.02;

/// [`answer`], with the location `near` that another evaluator found for an
/// optimum: it is sought first within ±2 % of the range around it, and over
/// the whole range only if it lies on that window's edge inside the range.
/// A hint only saves evaluations; the value is this evaluator's.
pub fn answer_near(query: &Query, ev: &dyn Evaluator, quantity: &str, near: Option<f64>) -> Answer {
    let mut notes = Vec::new();
    let value = match *query {
        Query::Optimum { gain, fixed, range } | Query::OptimumReduction { gain, fixed, range } => {
            let reduction = matches!(query, Query::OptimumReduction { .. });
            let search = OptimumSearch {
                gain,
                fixed,
                range,
                quantity,
            };
            search.answer(ev, near, reduction, &mut notes)
        }
        Query::Reduction { at, from, of } => {
            let name = of.unwrap_or(quantity);
            let a = value_at(ev, &at, name, &mut notes);
            let b = value_at(ev, &from, name, &mut notes);
            a.zip(b).map(|(a, b)| 100.0 * (1.0 - a / b))
        }
        Query::Ratio {
            meter,
            at,
            as_reduction,
        } => {
            let a = ev.point(&at).meter(meter, true);
            let b = ev.point(&Z).meter(meter, true);
            a.zip(b)
                .map(|(a, b)| a / b)
                .map(|r| if as_reduction { 100.0 * (1.0 - r) } else { r })
        }
        Query::Limit {
            gain,
            fixed,
            stable,
            toward,
        } => {
            let v = limit(ev, gain, fixed, stable, toward);
            if v.is_none() {
                notes.push(format!(
                    "no instability found from {} to {}",
                    show(stable, Quantity::Figure),
                    show(toward, Quantity::Figure)
                ));
            }
            v
        }
        Query::Initial { variable } => ev.initial(variable),
        Query::Reading {
            meter,
            at,
            physical,
            times,
        } => {
            let p = ev.point(&at);
            if let Some(n) = &p.note {
                notes.push(n.clone());
            }
            p.meter(meter, physical).map(|v| v * times)
        }
    };
    if value.is_none() && notes.is_empty() {
        notes.push("no valid reading there (unstable or not patchable)".into());
    }
    Answer { value, notes }
}

/// The quantity `name` at gains `k`, with the point's note added to
/// `notes` once.
fn value_at(ev: &dyn Evaluator, k: &[f64; 4], name: &str, notes: &mut Vec<String>) -> Option<f64> {
    let p = ev.point(k);
    if let Some(n) = &p.note
        && !notes.contains(n)
    {
        notes.push(n.clone());
    }
    p.quantity(name)
}

/// The search for an optimum of [`Query::Optimum`] and
/// [`Query::OptimumReduction`].
struct OptimumSearch<'a> {
    gain: usize,
    fixed: [f64; 4],
    range: (f64, f64),
    quantity: &'a str,
}

impl OptimumSearch<'_> {
    /// The optimum's location, or with `reduction` the reduction there from
    /// the gain at 0; a note where it is on a bound of the range.
    fn answer(
        &self,
        ev: &dyn Evaluator,
        near: Option<f64>,
        reduction: bool,
        notes: &mut Vec<String>,
    ) -> Option<f64> {
        let Some(m) = self.find(ev, near) else {
            notes.push("no valid setting in the range".into());
            return None;
        };
        if let Some(b) = m.at_bound {
            notes.push(format!(
                "on the {} bound of the range {}…{}",
                b.word(),
                show(self.range.0, Quantity::Figure),
                show(self.range.1, Quantity::Figure)
            ));
        }
        if !reduction {
            return Some(m.x);
        }
        let mut k0 = self.fixed;
        k0[self.gain] = 0.0;
        value_at(ev, &k0, self.quantity, notes).map(|q0| 100.0 * (1.0 - m.value / q0))
    }

    /// The minimum over the range, sought first within ±2 % of the range
    /// around `near` where it is given and inside the range.
    fn find(&self, ev: &dyn Evaluator, near: Option<f64>) -> Option<minimize::Minimum> {
        let range = self.range;
        let f = |x: f64| {
            let mut k = self.fixed;
            k[self.gain] = x;
            ev.point(&k).quantity(self.quantity)
        };
        let tol = OPTIMUM_TOLERANCE * (range.1 - range.0);
        let whole = || minimize::minimize(&f, range.0, range.1, OPTIMUM_SCAN, tol);
        let Some(x) = near.filter(|x| (range.0..=range.1).contains(x)) else {
            return whole();
        };
        let w = HINT_WINDOW * (range.1 - range.0);
        let (lo, hi) = ((x - w).max(range.0), (x + w).min(range.1));
        match minimize::minimize(&f, lo, hi, 5, tol) {
            // On the window's edge but not the range's: look again.
            Some(m) if (m.x - lo <= tol && lo > range.0) || (hi - m.x <= tol && hi < range.1) => {
                whole()
            }
            Some(m) => Some(minimize::Minimum {
                at_bound: if m.x - range.0 <= tol {
                    Some(minimize::Bound::Lower)
                } else if range.1 - m.x <= tol {
                    Some(minimize::Bound::Upper)
                } else {
                    None
                },
                ..m
            }),
            None => whole(),
        }
    }
}

/// The eigenvalue boundary of gain `gain` between `stable` and `toward`: a
/// scan for the first unstable point, then bisection.
fn limit(
    ev: &dyn Evaluator,
    gain: usize,
    fixed: [f64; 4],
    stable: f64,
    toward: f64,
) -> Option<f64> {
    let unstable = |x: f64| {
        let mut k = fixed;
        k[gain] = x;
        ev.unstable(&k)
    };
    if unstable(stable)? {
        return None;
    }
    let n = LIMIT_SCAN;
    let mut prev = stable;
    for i in 1..=n {
        let x = stable + (toward - stable) * i as f64 / n as f64;
        if unstable(x)? {
            let (mut a, mut b) = (prev, x);
            for _ in 0..LIMIT_BISECTIONS {
                let m = 0.5 * (a + b);
                if unstable(m)? {
                    b = m;
                } else {
                    a = m;
                }
            }
            return Some(0.5 * (a + b));
        }
        prev = x;
    }
    None
}
