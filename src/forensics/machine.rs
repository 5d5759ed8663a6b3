//! Machine runs as an [`Evaluator`]: each setting compiled and run to
//! settling on the emulated machine, as the paper's operator did. The
//! report's tables come from here; the search uses [`super::exact`].

use std::collections::HashMap;
use std::sync::Mutex;

use crate::board::{LoadedBoard, LoadedSheet};
use crate::bookkeeping;
use crate::compiler::{Settings, compile};
use crate::linear::Stability;
use crate::paper::{Evaluator, Point};
use crate::program::Program;
use crate::study::{GAINS, Status, Study, sets_of};

use super::hypothesis::{self, Changes};

/// A board on a sheet (with a hypothesis' changes, if any), evaluated by
/// machine runs; points are cached by their gains.
pub struct Machine<'a> {
    board: &'a LoadedBoard,
    sheet: LoadedSheet,
    /// Meter readings multiplied by a hypothesis, by meter name.
    meter_factors: Vec<(String, f64)>,
    /// The nominal program at K = 0: the operator's bookkeeping.
    base: Program,
    /// Which of K1–K4 the board has (a board without one runs with it at 0).
    gains: [bool; 4],
    cache: Mutex<HashMap<[u64; 4], Point>>,
}

impl<'a> Machine<'a> {
    /// `board` on `sheet` with `changes` applied.
    pub fn new(
        board: &'a LoadedBoard,
        sheet: &LoadedSheet,
        changes: &Changes,
    ) -> Result<Self, String> {
        let base = compile(
            board,
            &Settings {
                sheet: Some(sheet),
                ..Settings::default()
            },
        )
        .map_err(|e| e.to_string())?;
        let gains = GAINS.map(|g| base.parameters.iter().any(|p| p.name == g));
        let (sheet, meter_factors) = hypothesis::apply(board, sheet, changes);
        Ok(Machine {
            board,
            sheet,
            meter_factors,
            base,
            gains,
            cache: Mutex::new(HashMap::new()),
        })
    }

    /// The settings of gains `k`: those the board has, and any other that
    /// is not 0 (which the compiler then refuses by name).
    fn sets(&self, k: &[f64; 4]) -> Vec<(String, f64)> {
        sets_of(k)
            .into_iter()
            .zip(self.gains)
            .filter(|((_, v), has)| *has || *v != 0.0)
            .map(|(s, _)| s)
            .collect()
    }

    fn study(&self) -> Study<'_> {
        Study {
            board: self.board,
            sheet: Some(&self.sheet),
            objective: Default::default(),
        }
    }
}

fn compile_sets(
    board: &LoadedBoard,
    sheet: &LoadedSheet,
    sets: Vec<(String, f64)>,
) -> Result<Program, String> {
    let settings = Settings {
        sheet: Some(sheet),
        overrides: Vec::new(),
        sets,
        profile: None,
    };
    compile(board, &settings).map_err(|e| e.to_string())
}

impl Evaluator for Machine<'_> {
    fn point(&self, k: &[f64; 4]) -> Point {
        let key = k.map(f64::to_bits);
        if let Some(p) = self.cache.lock().expect("cache").get(&key) {
            return p.clone();
        }
        let ev = self.study().evaluate(&self.sets(k));
        let note = match &ev.status {
            Status::Valid => None,
            Status::Overloaded(c) => Some(format!("`{c}` overloads")),
            s => Some(s.word()),
        };
        let point = if ev.status == Status::Valid {
            let mut machine = ev.machine.clone();
            for (name, f) in &self.meter_factors {
                if let Some(i) = self.base.meters.iter().position(|m| &m.name == name) {
                    machine[i] *= f;
                }
            }
            let criteria = bookkeeping::criteria(&self.base, &machine, &ev.mean_squares);
            Point {
                valid: true,
                meters: self
                    .base
                    .meters
                    .iter()
                    .zip(machine.iter().zip(&ev.mean_squares))
                    .map(|(m, (a, b))| (m.name.clone(), *a, *b))
                    .collect(),
                criteria: criteria.into_iter().map(|c| (c.name, c.machine)).collect(),
                note,
            }
        } else {
            Point {
                note,
                ..Point::default()
            }
        };
        self.cache.lock().expect("cache").insert(key, point.clone());
        point
    }

    fn unstable(&self, k: &[f64; 4]) -> Option<bool> {
        let p = compile_sets(self.board, &self.sheet, self.sets(k)).ok()?;
        Some(Stability::of(&p).unstable_mode().is_some())
    }

    fn initial(&self, variable: &str) -> Option<f64> {
        let p = compile_sets(self.board, &self.sheet, Vec::new()).ok()?;
        bookkeeping::initial_values(&p)
            .into_iter()
            .find(|v| v.0 == variable)
            .map(|v| v.2)
    }
}
