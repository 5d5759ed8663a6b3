//! Two-gain maps: the objective over a grid of two parameters or pots,
//! every point a board run (the 1-D sweep of [`Study::sweep`] in two
//! dimensions), in parallel with rayon; the least valid point and whether
//! it lies on the grid's edge.

use crate::study::{Evaluation, Objective, Setting, Study};

/// What an axis of a map varies.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Knob {
    /// A parameter of the board (its pots follow through the scale factors).
    Parameter,
    /// A pot, set as `--pot` sets it (applied last).
    Pot,
}

/// One axis of a map: what it varies and the values, in increasing order.
#[derive(Debug, Clone, PartialEq)]
pub struct Axis {
    /// The parameter's or pot's name, as the board spells it.
    pub name: String,
    /// Parameter or pot.
    pub knob: Knob,
    /// The values, increasing.
    pub values: Vec<f64>,
}

/// A map: the evaluation at every point of the grid `x × y`.
#[derive(Debug, Clone)]
pub struct Map {
    /// The first axis (across).
    pub x: Axis,
    /// The second axis (up).
    pub y: Axis,
    /// The evaluations, row by row: `evals[j * x.values.len() + i]` is at
    /// `(x.values[i], y.values[j])`.
    pub evals: Vec<Evaluation>,
}

/// The least valid point of a map.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MapLeast {
    /// Its index along x.
    pub i: usize,
    /// Its index along y.
    pub j: usize,
    /// The x value there.
    pub x: f64,
    /// The y value there.
    pub y: f64,
    /// The objective there.
    pub objective: f64,
    /// Whether it lies on the grid's edge: then it is only the least of
    /// the grid, and the minimum may lie outside.
    pub on_edge: bool,
}

impl Map {
    /// The evaluation at `(x.values[i], y.values[j])`.
    pub fn at(&self, i: usize, j: usize) -> &Evaluation {
        &self.evals[j * self.x.values.len() + i]
    }

    /// The objective at every point, row by row (`None` where the point is
    /// not valid).
    pub fn objectives(&self, objective: &Objective) -> Vec<Option<f64>> {
        self.evals.iter().map(|e| e.value(objective)).collect()
    }

    /// The least valid value of the objective and where it lies; `None` if
    /// no point is valid.
    pub fn least(&self, objective: &Objective) -> Option<MapLeast> {
        let nx = self.x.values.len();
        let ny = self.y.values.len();
        let (k, objective) = self
            .objectives(objective)
            .into_iter()
            .enumerate()
            .filter_map(|(k, v)| Some((k, v?)))
            .min_by(|a, b| a.1.total_cmp(&b.1))?;
        let (i, j) = (k % nx, k / nx);
        let edge = |i: usize, n: usize| n > 1 && (i == 0 || i + 1 == n);
        Some(MapLeast {
            i,
            j,
            x: self.x.values[i],
            y: self.y.values[j],
            objective,
            on_edge: edge(i, nx) || edge(j, ny),
        })
    }
}

impl Study<'_> {
    /// Evaluates every point of the grid `x × y` (with the parameter values
    /// `fixed` set too, the axes' own names left out of them), in batches
    /// of runs stepped together, the batches in parallel
    /// ([`Study::evaluate_batches`]); `tick` is called once per point done.
    pub fn map(
        &self,
        x: &Axis,
        y: &Axis,
        fixed: &[(String, f64)],
        tick: &(dyn Fn() + Sync),
    ) -> Map {
        let nx = x.values.len();
        let points: Vec<Setting> = (0..nx * y.values.len())
            .map(|k| {
                let (vx, vy) = (x.values[k % nx], y.values[k / nx]);
                let mut sets: Vec<(String, f64)> = fixed
                    .iter()
                    .filter(|(n, _)| *n != x.name && *n != y.name)
                    .cloned()
                    .collect();
                let mut pots = Vec::new();
                for (axis, v) in [(x, vx), (y, vy)] {
                    match axis.knob {
                        Knob::Parameter => sets.push((axis.name.clone(), v)),
                        Knob::Pot => pots.push((axis.name.clone(), v)),
                    }
                }
                (sets, pots)
            })
            .collect();
        let evals = self.evaluate_batches(&points, tick);
        Map {
            x: x.clone(),
            y: y.clone(),
            evals,
        }
    }
}
