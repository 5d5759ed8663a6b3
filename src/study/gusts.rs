//! Discrete ramp gusts: the RAE paper's "response to discrete gusts" (its
//! Fig. 8) on McClean's airplane. The gust rises linearly over a ramp
//! length and then holds (`patchboards/airplane_ramp.ron`, the gust patched
//! from a time base and a limiter); for ramp lengths of 0–300 ft the study
//! takes the peak |n|, |q| and |η| per unit gust velocity, for the
//! unalleviated airplane (K = 0) and the paper's best gains, at cruise and
//! on the approach.
//!
//! **Ramp lengths.** A length in feet is flown in `length / V` seconds, so
//! it is `length / (V · s)` problem-time units (airsecs), with `s` the real
//! seconds per problem unit of the sheet's time scale: the sheet matters,
//! cruise and landing differ. The board's ramp-length parameter [`LENGTH`]
//! has a reciprocal law (its pot is `pot_per_unit / L`), so the shortest
//! ramp the patch makes is `L = pot_per_unit`, the pot at 1.0000; a shorter
//! length, a zero-length ramp (the sharp-edged step gust) included, is made
//! as that shortest ramp, and the point says so ([`GustPoint::ramp`]).
//!
//! **Peaks.** [`peaks`] runs the board with the recorder on the variables
//! asked for at *every* RK4 step, the step shortened (from the board's) so
//! that the ramp's end, where the limiter's corner puts a kink in the
//! responses, falls on a step boundary; no sample is dropped (the recorder's
//! capacity is set above the step count). The largest |sample| is the peak
//! where it lies on the ramp's end (a kink) or at an end of the run;
//! elsewhere the maximum is smooth and the peak is the vertex of the
//! parabola through it and its two neighbours, whose error is of third
//! order in the step where a bare sample can miss by `y'' h²/8` (on the
//! airplane, 1e-7 of the peak against 1e-5: `tests/anacomp/gusts.rs`).
//! The run lasts the board's `max_time` and never stops to settle; a peak
//! in the run's last half is refused as one the run may have been too
//! short for.
//!
//! Per unit gust velocity: each peak over `V · α_g`, with `α_g` the held
//! gust angle as the board's recorder saw it.

use std::path::Path;

use rayon::prelude::*;

use crate::machine::board::{self, LoadedBoard, LoadedSheet};
use crate::machine::compiler::{self, Settings};
use crate::machine::diagnostics::{Problem, Problems};
use crate::machine::engine::{self, RunRequest, Stop};
use crate::machine::program::OptionsError;
use crate::machine::setup::{Compiled, Law};
use crate::study::sets_of;

/// Feet per second in one mile per hour.
pub const MPH: f64 = 5280.0 / 3600.0;
/// Cruise flight speed (McClean Eq. 3.1: 30,000 ft, 500 mph), ft/s.
pub const CRUISE_SPEED: f64 = 500.0 * MPH;
/// Landing-approach flight speed (Eq. 4.1: sea level, 200 mph), ft/s.
pub const LANDING_SPEED: f64 = 200.0 * MPH;
/// The paper's best cruise gains K1–K4 (Sec. 3.3).
pub const CRUISE_BEST: [f64; 4] = [0.44, 0.40, 250.0, 0.0];
/// The paper's best landing-approach gains K1–K4 (Sec. 4.2).
pub const LANDING_BEST: [f64; 4] = [0.30, 0.25, 170.0, 0.0];

/// The board variables whose peaks are taken, in the order of
/// [`GustPoint::peaks`].
pub const QUANTITIES: [&str; 3] = ["n", "q", "eta"];
/// The board variable carrying the gust angle of attack (rad).
pub const GUST: &str = "alpha_g";
/// The board parameter setting the ramp length, in problem time, with a
/// reciprocal law.
pub const LENGTH: &str = "L";

/// The RAE paper's ramp lengths: 0 to 300 ft, every 10 ft.
pub fn rae_lengths() -> Vec<f64> {
    (0..=30).map(|i| 10.0 * i as f64).collect()
}

/// The peak of one variable in one run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Peak {
    /// Largest |value|, in the variable's unit.
    pub value: f64,
    /// When, in problem time from the start of the gust (airsecs).
    pub at: f64,
}

/// Why a ramp-gust run or study has no peaks: the input at fault and, for a
/// run, the time and values.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GustError {
    /// A board or sheet file cannot be read or parsed.
    #[error(transparent)]
    Load(#[from] Problem),
    /// The board does not compile with the sheet and the gains.
    #[error(transparent)]
    Compile(#[from] Problems),
    /// A variable index past the board's variables.
    #[error("variable {index} asked for; {board} declares {declared}")]
    NoSuchVariable {
        /// The index asked for.
        index: usize,
        /// The board's title.
        board: String,
        /// How many variables it declares.
        declared: usize,
    },
    /// The ramp does not end in the first half of the run.
    #[error(
        "a ramp ending at τ = {ramp_end} macsecs does not fit in the first half of the board's {max_time}-macsec run"
    )]
    RampEnd {
        /// The ramp's end, macsecs.
        ramp_end: f64,
        /// The board's run length, macsecs.
        max_time: f64,
    },
    /// The run's options cannot be run.
    #[error(transparent)]
    Options(#[from] OptionsError),
    /// The run diverged.
    #[error("the run diverged at τ = {at} macsecs ({component})")]
    Diverged {
        /// When, macsecs.
        at: f64,
        /// The amplifier that went beyond the divergence limit.
        component: String,
    },
    /// A variable peaks too late for its peak to be trusted.
    #[error(
        "{variable} peaks at τ = {} macsecs, in the last half of the {max_time}-macsec run: lengthen the board's max_time",
        crate::machine::number::show(*at, crate::machine::number::Quantity::Time)
    )]
    LatePeak {
        /// The variable.
        variable: String,
        /// When it peaks, macsecs.
        at: f64,
        /// The board's run length, macsecs.
        max_time: f64,
    },
    /// The board has no ramp-length parameter with a reciprocal law (its
    /// title).
    #[error("{0} has no ramp-length parameter `{LENGTH}` with a reciprocal law")]
    NoLength(String),
    /// The board does not declare a variable the study reads.
    #[error("{board} declares no variable `{name}`")]
    MissingVariable {
        /// The board's title.
        board: String,
        /// The variable.
        name: String,
    },
    /// A ramp length that is negative or not finite, ft.
    #[error("a ramp length of {0} ft is not usable")]
    Length(f64),
    /// The gust pot gives no gust.
    #[error(
        "{condition}: the gust velocity is {gust_velocity} ft/s (α_g = {alpha_g} rad at {speed} ft/s); set the peak gust pot"
    )]
    NoGust {
        /// The flight condition.
        condition: String,
        /// The gust velocity, ft/s.
        gust_velocity: f64,
        /// The gust's peak angle, rad.
        alpha_g: f64,
        /// The flight speed, ft/s.
        speed: f64,
    },
}

/// One run of a ramp-gust board: the peaks of the variables asked for.
#[derive(Debug, Clone, PartialEq)]
pub struct RampRun {
    /// The peaks, in the order the variables were asked for.
    pub peaks: Vec<Peak>,
    /// Names of the amplifiers that overloaded (empty on a good run).
    pub overloads: Vec<String>,
    /// The RK4 step used, macsecs (the ramp's end falls on a step boundary).
    pub step: f64,
}

/// Runs `program` (a ramp-gust board, its ramp ending at `ramp_end`
/// macsecs) for its `max_time` with the recorder on `variables` (indices
/// into [`Program::variables`]) at every step, and returns their peaks
/// (see the module's doc for how).
pub fn peaks(program: &Compiled, ramp_end: f64, variables: &[usize]) -> Result<RampRun, GustError> {
    let request = ramp_request(program, ramp_end, variables)?;
    let run = engine::run_with(program, &request);
    ramp_run(program, ramp_end, variables, &request, &run)
}

/// The request of [`peaks`]' run: the whole `max_time` in steps that put
/// the ramp's end on a step boundary, recording `variables` at every step.
fn ramp_request(
    program: &Compiled,
    ramp_end: f64,
    variables: &[usize],
) -> Result<RunRequest, GustError> {
    if let Some(&v) = variables.iter().find(|&&v| v >= program.variables.len()) {
        return Err(GustError::NoSuchVariable {
            index: v,
            board: program.setup.title.clone(),
            declared: program.variables.len(),
        });
    }
    let base = program.defaults.step;
    let max_time = program.defaults.max_time;
    if !(ramp_end.is_finite() && ramp_end > 0.0 && ramp_end < 0.5 * max_time) {
        return Err(GustError::RampEnd { ramp_end, max_time });
    }
    let pieces = (ramp_end / base - 1e-9).ceil().max(1.0);
    let step = ramp_end / pieces;
    let mut request = RunRequest::new(program);
    request.options.step = step;
    request.options.record_interval = step;
    request.plan = engine::RunPlan::FullLength;
    let steps = request.options.check()?;
    request.max_samples = steps as usize + 2;
    request.channels = variables.iter().map(|&v| program.variables[v].at).collect();
    Ok(request)
}

/// [`peaks`]' result from its run.
fn ramp_run(
    program: &Compiled,
    ramp_end: f64,
    variables: &[usize],
    request: &RunRequest,
    run: &engine::Run,
) -> Result<RampRun, GustError> {
    let step = request.options.step;
    let max_time = program.defaults.max_time;
    if let Stop::Diverged { at, component, .. } = run.stop {
        return Err(GustError::Diverged {
            at,
            component: program.components[component].name.clone(),
        });
    }
    let corner = ramp_end / step;
    let per_macsec = program.time.problem_per_macsec;
    let mut found = Vec::with_capacity(variables.len());
    for (&v, samples) in variables.iter().zip(&run.trace.values) {
        let var = &program.variables[v];
        let (k, t) = peak_sample(samples, step, corner);
        if t > 0.5 * max_time {
            return Err(GustError::LatePeak {
                variable: var.name.clone(),
                at: t,
                max_time,
            });
        }
        found.push(Peak {
            value: k / var.volts_per_unit.abs(),
            at: t * per_macsec,
        });
    }
    Ok(RampRun {
        peaks: found,
        overloads: run
            .overloads
            .iter()
            .map(|o| program.components[o.component].name.clone())
            .collect(),
        step,
    })
}

/// The peak `(|value|, time)` of samples taken every `step` from τ = 0:
/// the largest |sample|, refined to the vertex of the parabola through it
/// and its neighbours unless it lies at an end or on the kink at sample
/// `corner`.
fn peak_sample(samples: &[f64], step: f64, corner: f64) -> (f64, f64) {
    let (j, top) = samples
        .iter()
        .enumerate()
        .fold((0, 0.0_f64), |(j, top), (k, v)| {
            if v.abs() > top {
                (k, v.abs())
            } else {
                (j, top)
            }
        });
    let at = j as f64 * step;
    if j == 0 || j + 1 >= samples.len() || (j as f64 - corner).abs() < 0.5 {
        return (top, at);
    }
    let (a, c) = (samples[j - 1].abs(), samples[j + 1].abs());
    // 2·top − a − c ≥ 0 at a maximum; the vertex lies within one step.
    let curvature = 2.0 * top - a - c;
    if curvature <= 0.0 {
        return (top, at);
    }
    let shift = 0.5 * (c - a) / curvature;
    (
        top + 0.125 * (c - a) * (c - a) / curvature,
        at + shift * step,
    )
}

/// A flight condition: the ramp-gust board with its pot sheet, and the
/// flight speed that turns feet into problem time.
#[derive(Debug, Clone, Copy)]
pub struct Condition<'a> {
    /// Short name ("cruise").
    pub name: &'a str,
    /// The ramp-gust board (`airplane_ramp.ron`).
    pub board: &'a LoadedBoard,
    /// Its pot sheet (`cruise.ron`, `landing.ron`).
    pub sheet: Option<&'a LoadedSheet>,
    /// Flight speed, ft/s.
    pub speed: f64,
}

/// The peaks for one ramp length.
#[derive(Debug, Clone, PartialEq)]
pub struct GustPoint {
    /// Ramp length asked for, ft.
    pub length_ft: f64,
    /// Ramp length made, problem time (airsecs): the one asked for, or the
    /// shortest ramp the patch makes if that is longer.
    pub ramp: f64,
    /// The ramp length made, ft.
    pub ramp_ft: f64,
    /// The held gust angle of attack, rad (as recorded).
    pub alpha_g: f64,
    /// The held gust velocity `V · α_g`, ft/s.
    pub gust_velocity: f64,
    /// Peaks of [`QUANTITIES`], in their units.
    pub peaks: [Peak; 3],
    /// The same per unit gust velocity: unit per ft/s.
    pub per_gust: [f64; 3],
    /// Amplifiers that overloaded (empty on a good run).
    pub overloads: Vec<String>,
}

/// What a condition's board and sheet say about its ramps.
struct Ramps {
    /// Feet per problem-time unit.
    ft_per_unit: f64,
    /// The shortest ramp, problem time.
    shortest: f64,
    /// Problem-time units per macsec.
    per_macsec: f64,
    /// Variable indices: the gust, then [`QUANTITIES`].
    variables: Vec<usize>,
    /// Units of [`QUANTITIES`].
    units: [String; 3],
}

impl Condition<'_> {
    /// Compiles the board with gains `k` and ramp length `length`
    /// (problem time; `None`: the board's or sheet's).
    fn program(&self, k: [f64; 4], length: Option<f64>) -> Result<Compiled, GustError> {
        let mut sets = sets_of(&k);
        sets.extend(length.map(|l| (LENGTH.to_string(), l)));
        let settings = Settings {
            sheet: self.sheet,
            overrides: Vec::new(),
            sets,
            profile: None,
            seed: None,
        };
        Ok(compiler::compile(self.board, &settings)?)
    }

    /// The ramp scaling and variables of the board on this sheet.
    fn ramps(&self) -> Result<Ramps, GustError> {
        let p = self.program([0.0; 4], None)?;
        let shortest = match p.setup.parameters.iter().find(|q| q.name == LENGTH) {
            Some(q) if q.law == Law::Reciprocal => q.pot_per_unit,
            _ => {
                return Err(GustError::NoLength(p.setup.title.clone()));
            }
        };
        let find = |name: &str| {
            p.variables
                .iter()
                .position(|v| v.name == name)
                .ok_or_else(|| GustError::MissingVariable {
                    board: p.setup.title.clone(),
                    name: name.to_string(),
                })
        };
        let mut variables = vec![find(GUST)?];
        for q in QUANTITIES {
            variables.push(find(q)?);
        }
        let units = [1, 2, 3].map(|i| p.variables[variables[i]].unit.clone());
        let per_macsec = p.time.problem_per_macsec;
        Ok(Ramps {
            ft_per_unit: self.speed * p.time.real_seconds_per_macsec / per_macsec,
            shortest,
            per_macsec,
            variables,
            units,
        })
    }

    /// The peaks for each ramp length (ft) with gains K1–K4 `k`: the
    /// lengths compiled in parallel, their runs stepped together in lanes
    /// ([`engine::run_lanes`], each bit for bit its run alone).
    pub fn ramp_peaks(&self, k: [f64; 4], lengths_ft: &[f64]) -> Result<Vec<GustPoint>, GustError> {
        let r = self.ramps()?;
        let prepared = lengths_ft
            .par_iter()
            .map(|&length_ft| self.prepare(&r, k, length_ft))
            .collect::<Result<Vec<_>, _>>()?;
        let lanes: Vec<_> = prepared
            .iter()
            .map(|(_, p, _, request)| (&p.program, request))
            .collect();
        let runs = engine::run_lanes(&lanes);
        prepared
            .iter()
            .zip(&runs)
            .map(|((length_ft, p, ramp, request), run)| {
                let ramp_run = ramp_run(p, ramp / r.per_macsec, &r.variables, request, run)?;
                self.point(*length_ft, *ramp, &r, ramp_run)
            })
            .collect()
    }

    /// One ramp length's program and request: `(length (ft), program,
    /// ramp (problem time), request)`.
    fn prepare(
        &self,
        r: &Ramps,
        k: [f64; 4],
        length_ft: f64,
    ) -> Result<(f64, Compiled, f64, RunRequest), GustError> {
        if !(length_ft.is_finite() && length_ft >= 0.0) {
            return Err(GustError::Length(length_ft));
        }
        let ramp = (length_ft / r.ft_per_unit).max(r.shortest);
        let p = self.program(k, Some(ramp))?;
        let request = ramp_request(&p, ramp / r.per_macsec, &r.variables)?;
        Ok((length_ft, p, ramp, request))
    }

    /// One ramp length's point from its run.
    fn point(
        &self,
        length_ft: f64,
        ramp: f64,
        r: &Ramps,
        run: RampRun,
    ) -> Result<GustPoint, GustError> {
        let alpha_g = run.peaks[0].value;
        let gust_velocity = self.speed * alpha_g;
        if !(gust_velocity > 0.0 && gust_velocity.is_finite()) {
            return Err(GustError::NoGust {
                condition: self.name.to_string(),
                gust_velocity,
                alpha_g,
                speed: self.speed,
            });
        }
        let peaks = [run.peaks[1], run.peaks[2], run.peaks[3]];
        Ok(GustPoint {
            length_ft,
            ramp,
            ramp_ft: ramp * r.ft_per_unit,
            alpha_g,
            gust_velocity,
            peaks,
            per_gust: peaks.map(|q| q.value / gust_velocity),
            overloads: run.overloads,
        })
    }
}

/// One gain setting's peaks against ramp length.
#[derive(Debug, Clone, PartialEq)]
pub struct GustCurve {
    /// K1–K4.
    pub gains: [f64; 4],
    /// One point per ramp length.
    pub points: Vec<GustPoint>,
}

/// A flight condition's ramp-gust peaks, unalleviated and with the best gains.
#[derive(Debug, Clone, PartialEq)]
pub struct ConditionGusts {
    /// The condition's name.
    pub name: String,
    /// Flight speed, ft/s.
    pub speed: f64,
    /// Feet of flight per airsec.
    pub ft_per_airsec: f64,
    /// The shortest ramp the patch makes (how a 0-ft ramp is made), ft.
    pub shortest_ft: f64,
    /// Units of [`QUANTITIES`].
    pub units: [String; 3],
    /// K = 0.
    pub unalleviated: GustCurve,
    /// The paper's best gains.
    pub best: GustCurve,
}

impl ConditionGusts {
    /// Runs a condition at K = 0 and at `best` for each ramp length (ft).
    pub fn run(c: &Condition, best: [f64; 4], lengths_ft: &[f64]) -> Result<Self, GustError> {
        let r = c.ramps()?;
        let (unalleviated, best_points) = rayon::join(
            || c.ramp_peaks([0.0; 4], lengths_ft),
            || c.ramp_peaks(best, lengths_ft),
        );
        Ok(ConditionGusts {
            name: c.name.to_string(),
            speed: c.speed,
            ft_per_airsec: r.ft_per_unit,
            shortest_ft: r.shortest * r.ft_per_unit,
            units: r.units,
            unalleviated: GustCurve {
                gains: [0.0; 4],
                points: unalleviated?,
            },
            best: GustCurve {
                gains: best,
                points: best_points?,
            },
        })
    }

    /// Reduction of each peak by the best gains, % of the K = 0 peak, per
    /// ramp length (`None` where the K = 0 peak is 0, as η's is).
    pub fn alleviation(&self) -> Vec<[Option<f64>; 3]> {
        self.unalleviated
            .points
            .iter()
            .zip(&self.best.points)
            .map(|(u, b)| {
                [0, 1, 2].map(|i| {
                    (u.per_gust[i] > 0.0).then(|| 100.0 * (1.0 - b.per_gust[i] / u.per_gust[i]))
                })
            })
            .collect()
    }
}

/// The whole study: both flight conditions.
#[derive(Debug, Clone, PartialEq)]
pub struct GustStudy {
    /// Cruise, then the landing approach.
    pub conditions: Vec<ConditionGusts>,
}

/// The study from the boards in `patchboards` (`airplane_ramp.ron` with
/// `cruise.ron` and `landing.ron`), at the ramp lengths (ft) given.
pub fn study(patchboards: &Path, lengths_ft: &[f64]) -> Result<GustStudy, GustError> {
    let board = board::load_board(&patchboards.join("airplane_ramp.ron"))?;
    let load = |n: &str| board::load_sheet(&patchboards.join(n));
    let (cruise, landing) = (load("cruise.ron")?, load("landing.ron")?);
    let condition = |name, sheet, speed| Condition {
        name,
        board: &board,
        sheet: Some(sheet),
        speed,
    };
    let (c, l) = rayon::join(
        || {
            ConditionGusts::run(
                &condition("cruise", &cruise, CRUISE_SPEED),
                CRUISE_BEST,
                lengths_ft,
            )
        },
        || {
            ConditionGusts::run(
                &condition("landing", &landing, LANDING_SPEED),
                LANDING_BEST,
                lengths_ft,
            )
        },
    );
    Ok(GustStudy {
        conditions: vec![c?, l?],
    })
}
