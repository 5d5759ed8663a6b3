//! The imperfection study: how much each of the 1960 machine's
//! imperfections ([`crate::machine::profile`]), switched on alone at its typical
//! size, moves the paper's headline numbers — the mean square of the load
//! factor and the criterion at K = 0, and the criterion and its reduction
//! at the paper's best gains.
//!
//! Every reading is taken when the ideal machine's meters settle (the
//! operator reads the meters then; a drifting machine never settles by the
//! settle rule). The report's section on it is built in
//! paper/report/imperfections.rs.

use crate::machine::board::{LoadedBoard, LoadedSheet};
use crate::machine::bookkeeping;
use crate::machine::compiler::{self, Settings};
use crate::machine::diagnostics::Problems;
use crate::machine::engine::{self, RunRequest, Stop};
use crate::machine::profile::Profile;
use crate::machine::setup::Compiled;
use crate::study::GAINS;

/// The numbers the study follows, in order.
pub const QUANTITIES: [&str; 4] = [
    "∫n² dt at K = 0",
    "R at K = 0",
    "R at the best gains",
    "reduction at the best gains, %",
];

/// One row: a knob alone, and the four quantities it gives.
#[derive(Debug, Clone, PartialEq)]
pub struct KnobRow {
    /// The knob's name.
    pub knob: &'static str,
    /// Its setting, as the sheet shows it.
    pub setting: String,
    /// The quantities of [`QUANTITIES`] (`None`: no reading).
    pub values: [Option<f64>; 4],
}

/// The study for one flight condition.
#[derive(Debug, Clone, PartialEq)]
pub struct Study {
    /// The flight condition (the sheet's title).
    pub condition: String,
    /// The best gains K1–K4 it is evaluated at.
    pub best: [f64; 4],
    /// The ideal machine's quantities.
    pub ideal: [Option<f64>; 4],
    /// One row per knob.
    pub rows: Vec<KnobRow>,
}

/// Each knob of [`Profile::machine_1960`] alone, with its name.
pub fn knobs(seed: u64) -> Vec<(&'static str, Profile)> {
    let f = Profile::machine_1960(seed);
    let alone = |p: Profile| Profile { seed, ..p };
    vec![
        (
            "pot digits",
            alone(Profile {
                pot_digits: f.pot_digits,
                ..Profile::default()
            }),
        ),
        (
            "pot loading",
            alone(Profile {
                pot_loading: f.pot_loading,
                ..Profile::default()
            }),
        ),
        (
            "squarer segments",
            alone(Profile {
                squarer_segments: f.squarer_segments,
                ..Profile::default()
            }),
        ),
        (
            "amplifier gain",
            alone(Profile {
                amplifier_gain: f.amplifier_gain,
                ..Profile::default()
            }),
        ),
        (
            "amplifier offset",
            alone(Profile {
                amplifier_offset: f.amplifier_offset,
                ..Profile::default()
            }),
        ),
        (
            "integrator drift",
            alone(Profile {
                integrator_drift: f.integrator_drift,
                ..Profile::default()
            }),
        ),
        (
            "integrator leak",
            alone(Profile {
                integrator_leak: f.integrator_leak,
                ..Profile::default()
            }),
        ),
        (
            "meter resolution",
            alone(Profile {
                meter_resolution: f.meter_resolution,
                ..Profile::default()
            }),
        ),
        ("all of them", f),
    ]
}

/// The imperfections the forensic search fits as a hypothesis class, each
/// by the name [`knobs`] gives it and the sizes tried (its typical size
/// among them): pot loading by the pots' ohms (into 1 MΩ feedback),
/// squarers by their count of diode segments, the summers' DC gain. The
/// ranges are the module table's typical 1960 ranges of
/// [`crate::machine::profile`].
pub const FITTED: [(&str, &[f64]); 3] = [
    ("pot loading", &[10e3, 20e3, 30e3, 50e3, 100e3]),
    ("squarer segments", &[8.0, 10.0, 14.0, 20.0]),
    ("amplifier gain", &[1e4, 3e4, 1e5, 1e6]),
];

/// The knob `name` of [`knobs`] alone at size `x` (a fitted knob of
/// [`FITTED`]), or `None` for another knob.
pub fn sized(name: &str, x: f64, seed: u64) -> Option<Profile> {
    let (_, p) = knobs(seed).into_iter().find(|k| k.0 == name)?;
    match name {
        "pot loading" => Some(Profile {
            pot_loading: p
                .pot_loading
                .map(|l| crate::machine::profile::PotLoading { pot_ohms: x, ..l }),
            ..p
        }),
        "squarer segments" => Some(Profile {
            squarer_segments: Some(x.round() as u32),
            ..p
        }),
        "amplifier gain" => Some(Profile {
            amplifier_gain: Some(x),
            ..p
        }),
        _ => None,
    }
}

/// The typical size of a fitted knob: its size in
/// [`Profile::machine_1960`].
pub fn typical(name: &str) -> Option<f64> {
    let f = Profile::machine_1960(0);
    match name {
        "pot loading" => f.pot_loading.map(|l| l.pot_ohms),
        "squarer segments" => f.squarer_segments.map(f64::from),
        "amplifier gain" => f.amplifier_gain,
        _ => None,
    }
}

/// One reading asked for: the imperfections, the gains K1–K4, and the
/// time to read at (when the run settles if `None`).
type Reading<'a> = (&'a Profile, [f64; 4], Option<f64>);

/// What [`read`] gives of one reading: the first meter's physical mean
/// square and the first criterion (`None`: no reading), and the time the
/// run settled or ended.
type Read = (Option<f64>, Option<f64>, f64);

/// The first meter's physical mean square and the first criterion (machine
/// readings) of each reading asked for, and the time it settled; the runs
/// stepped together in lanes ([`engine::run_lanes`], each bit for bit its
/// run alone).
fn read(
    board: &LoadedBoard,
    sheet: &LoadedSheet,
    asked: &[Reading],
) -> Result<Vec<Read>, Problems> {
    let mut programs = Vec::new();
    let mut requests = Vec::new();
    for &(profile, gains, read_at) in asked {
        let settings = Settings {
            sheet: Some(sheet),
            sets: GAINS
                .iter()
                .zip(gains)
                .map(|(n, v)| (n.to_string(), v))
                .collect(),
            profile: Some(profile.clone()),
            ..Settings::default()
        };
        let p = compiler::compile(board, &settings)?;
        let mut request = RunRequest::unrecorded(&p);
        if let Some(t) = read_at {
            request.plan = engine::RunPlan::ReadAt(t);
        }
        programs.push(p);
        requests.push(request);
    }
    let lanes: Vec<_> = programs.iter().map(|p| &p.program).zip(&requests).collect();
    let runs = engine::run_lanes(&lanes);
    Ok(programs
        .iter()
        .zip(&runs)
        .map(|(p, run)| reading(p, run))
        .collect())
}

/// [`read`]'s numbers from one run of `p`.
fn reading(p: &Compiled, run: &engine::Run) -> Read {
    let end = match run.stop {
        Stop::Settled { at } | Stop::TimeLimit { at } => at,
        Stop::Diverged { .. } => return (None, None, run.time),
    };
    let readings = bookkeeping::readings(p, &run.meters);
    let squares: Vec<f64> = readings
        .iter()
        .map(|r| r.integral_square.unwrap_or(f64::NAN))
        .collect();
    let machine = bookkeeping::machine_readings(p, &squares);
    let criteria = bookkeeping::criteria(p, &machine, &squares);
    let finite = |v: f64| v.is_finite().then_some(v);
    (
        squares.first().copied().and_then(finite),
        criteria.first().map(|c| c.machine).and_then(finite),
        end,
    )
}

/// The values of [`QUANTITIES`] (`None`: no reading).
type Quantities = [Option<f64>; 4];

/// The four quantities from the readings at K = 0 and at the best gains,
/// and their times.
fn quantities((n0, r0, t0): Read, (_, rb, tb): Read) -> (Quantities, (f64, f64)) {
    let reduction = match (r0, rb) {
        (Some(a), Some(b)) if a > 0.0 => Some(100.0 * (1.0 - b / a)),
        _ => None,
    };
    ([n0, r0, rb, reduction], (t0, tb))
}

/// The study of one flight condition at its best gains; `Err` (the
/// compiler's problems) if the board does not compile with a profile.
/// The knobs' runs are stepped together.
pub fn study(
    board: &LoadedBoard,
    sheet: &LoadedSheet,
    best: [f64; 4],
    seed: u64,
) -> Result<Study, Problems> {
    let plain = Profile::default();
    let both = read(
        board,
        sheet,
        &[(&plain, [0.0; 4], None), (&plain, best, None)],
    )?;
    let (ideal, times) = quantities(both[0], both[1]);
    let knobs = knobs(seed);
    let asked: Vec<Reading> = knobs
        .iter()
        .flat_map(|(_, profile)| {
            [
                (profile, [0.0; 4], Some(times.0)),
                (profile, best, Some(times.1)),
            ]
        })
        .collect();
    let read = read(board, sheet, &asked)?;
    let rows = knobs
        .iter()
        .zip(read.chunks_exact(2))
        .map(|((knob, profile), pair)| KnobRow {
            knob,
            setting: profile.describe().join("; "),
            values: quantities(pair[0], pair[1]).0,
        })
        .collect();
    Ok(Study {
        condition: sheet.sheet.title.clone(),
        best,
        ideal,
        rows,
    })
}

impl Study {
    /// The single knob (not "all of them") that moves the reduction most,
    /// with the move in percentage points.
    pub fn largest_on_reduction(&self) -> Option<(&'static str, f64)> {
        let ideal = self.ideal[3]?;
        self.rows
            .iter()
            .filter(|r| r.knob != "all of them")
            .filter_map(|r| Some((r.knob, r.values[3]? - ideal)))
            .max_by(|a, b| a.1.abs().total_cmp(&b.1.abs()))
    }
}
