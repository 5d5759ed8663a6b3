//! `anacomp sweep --json` with two `--vary` (schema `anacomp-map-1`): the
//! map's axes, every point's result as a sweep's point gives it, and the
//! least valid point, from the same [`Map`] the text, CSV and contour chart
//! are made of.

use std::path::Path;

use serde::Serialize;

use super::{
    CriterionSpec, MeterSpec, Named, ObjectiveView, PointResult, criterion_specs, meter_specs,
    path, point_result,
};
use crate::machine::setup::Compiled;
use crate::present::provenance::Provenance;
use crate::study::Objective;
use crate::study::map::{Axis, Knob, Map};

/// `anacomp sweep --json` with two `--vary` (schema `anacomp-map-1`).
#[derive(Debug, Serialize)]
pub struct MapView {
    /// The board file.
    pub board: String,
    /// The sheet's criteria.
    pub criteria: Vec<CriterionSpec>,
    /// The other parameters set on the command line.
    pub fixed: Vec<Named>,
    /// The least valid point, if any point is valid.
    pub least: Option<MapLeastView>,
    /// The board's meters.
    pub meters: Vec<MeterSpec>,
    /// The objective mapped.
    pub objective: ObjectiveView,
    /// Every point, row by row (x fastest).
    pub points: Vec<MapPoint>,
    /// Where the map came from: files, settings, profile, seed, version.
    pub provenance: Provenance,
    /// Always `anacomp-map-1`.
    pub schema: &'static str,
    /// The sheet's title.
    pub sheet: Option<String>,
    /// The sheet file.
    pub sheet_file: Option<String>,
    /// The board's title.
    pub title: String,
    /// The first axis (across).
    pub x: AxisView,
    /// The second axis (up).
    pub y: AxisView,
}

/// One axis of a map.
#[derive(Debug, Serialize)]
pub struct AxisView {
    /// `parameter` or `pot`.
    pub knob: &'static str,
    /// The parameter's or pot's name.
    pub name: String,
    /// Its unit (empty for a pot).
    pub unit: String,
    /// The values, increasing.
    pub values: Vec<f64>,
}

/// One point of a map.
#[derive(Debug, Serialize)]
pub struct MapPoint {
    /// What the run there gave.
    #[serde(flatten)]
    pub result: PointResult,
    /// The x value.
    pub x: f64,
    /// The y value.
    pub y: f64,
}

/// The least valid point of a map.
#[derive(Debug, Serialize)]
pub struct MapLeastView {
    /// The objective there.
    pub objective: f64,
    /// Whether it lies on the grid's edge (then the minimum may lie
    /// outside it).
    pub on_edge: bool,
    /// The x value there.
    pub x: f64,
    /// The y value there.
    pub y: f64,
}

/// Where a map's view comes from: the files, the program, the axes' units
/// and the parameters held fixed.
pub struct MapSource<'a> {
    /// The board file.
    pub board: &'a Path,
    /// The sheet file, if any.
    pub sheet: Option<&'a Path>,
    /// The compiled board.
    pub program: &'a Compiled,
    /// The units of the x and y axes.
    pub units: [&'a str; 2],
    /// The parameters set on the command line (the axes' names left out).
    pub fixed: &'a [(String, f64)],
}

/// The view of `map` and its least value of `goal` (chosen as `from` says).
pub fn map(source: &MapSource, map: &Map, goal: &Objective, from: &str) -> MapView {
    let p = source.program;
    let nx = map.x.values.len();
    let points = map
        .evals
        .iter()
        .enumerate()
        .map(|(k, e)| MapPoint {
            result: point_result(p, e, goal),
            x: map.x.values[k % nx],
            y: map.y.values[k / nx],
        })
        .collect();
    let least = map.least(goal).map(|l| MapLeastView {
        objective: l.objective,
        on_edge: l.on_edge,
        x: l.x,
        y: l.y,
    });
    MapView {
        board: path(source.board),
        criteria: criterion_specs(p),
        fixed: (source.fixed.iter())
            .map(|(n, v)| Named {
                name: n.clone(),
                value: Some(*v),
            })
            .collect(),
        least,
        meters: meter_specs(p),
        objective: ObjectiveView::new(goal, from),
        points,
        provenance: Provenance::of(p, source.board, source.sheet),
        schema: "anacomp-map-1",
        sheet: p.setup.sheet.clone(),
        sheet_file: source.sheet.map(path),
        title: p.setup.title.clone(),
        x: axis(&map.x, source.units[0]),
        y: axis(&map.y, source.units[1]),
    }
}

/// The view of one axis, with its `unit`.
fn axis(a: &Axis, unit: &str) -> AxisView {
    AxisView {
        knob: match a.knob {
            Knob::Parameter => "parameter",
            Knob::Pot => "pot",
        },
        name: a.name.clone(),
        unit: unit.to_string(),
        values: a.values.clone(),
    }
}
