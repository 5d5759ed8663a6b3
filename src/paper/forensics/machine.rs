//! Machine runs as an [`Evaluator`]: each setting compiled and run to
//! settling on the emulated machine, as the paper's operator did. The
//! report's tables come from here; the search uses [`super::exact`].

use std::collections::HashMap;
use std::sync::Mutex;

use crate::analysis::linear::Stability;
use crate::machine::board::{LoadedBoard, LoadedSheet};
use crate::machine::bookkeeping;
use crate::machine::compiler::{Settings, compile};
use crate::machine::diagnostics::Problems;
use crate::machine::setup::Compiled;
use crate::paper::{Evaluator, Point};
use crate::present::outcome::word;
use crate::study::scale;
use crate::study::{Evaluation, GAINS, Objective, Status, Study, sets_of};

use super::ForensicsError;
use super::hypothesis::{self, Changes};

/// A board on a sheet (with a hypothesis' changes, if any), evaluated by
/// machine runs; points are cached by their gains.
pub struct Machine<'a> {
    board: &'a LoadedBoard,
    sheet: LoadedSheet,
    /// Meter readings multiplied by a hypothesis, by meter name.
    meter_factors: Vec<(String, f64)>,
    /// The nominal program at K = 0: the operator's bookkeeping.
    base: Compiled,
    /// Which of K1–K4 the board has (a board without one runs with it at 0).
    gains: [bool; 4],
    /// The sheet's objective (studies need one; the queries name theirs).
    objective: Objective,
    cache: Mutex<HashMap<[u64; 4], Point>>,
}

impl<'a> Machine<'a> {
    /// `board` on `sheet` with `changes` applied.
    pub fn new(
        board: &'a LoadedBoard,
        sheet: &LoadedSheet,
        changes: &Changes,
    ) -> Result<Self, ForensicsError> {
        let base = compile(
            board,
            &Settings {
                sheet: Some(sheet),
                ..Settings::default()
            },
        )?;
        let gains = GAINS.map(|g| base.setup.parameters.iter().any(|p| p.name == g));
        let objective = Objective::default_for(&base)?;
        let (sheet, meter_factors) = hypothesis::apply(board, sheet, changes);
        Ok(Machine {
            board,
            sheet,
            meter_factors,
            base,
            gains,
            objective,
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

    /// The board with its step cut by a power of 2 until the fastest mode
    /// has `h·|λ| ≤ 1`, well inside RK4's stability region, and what was
    /// done; `None` if the dynamics at `sets` are unstable or the step
    /// would not change.
    fn finer(&self, sets: &[(String, f64)]) -> Option<(LoadedBoard, String)> {
        let p = compile_sets(self.board, &self.sheet, sets.to_vec()).ok()?;
        let st = Stability::of(&p);
        if st.linearised || st.unstable_mode().is_some() {
            return None;
        }
        let fastest = st
            .model
            .eigenvalues()
            .iter()
            .map(|l| l.norm())
            .fold(0.0, f64::max);
        let h = self.board.file.machine.step;
        let mut cut = 1u32;
        while h / f64::from(cut) * fastest > 1.0 && cut < 1024 {
            cut *= 2;
        }
        if cut == 1 {
            return None;
        }
        let mut board = self.board.clone();
        board.file.machine.step = h / f64::from(cut);
        board.file.machine.max_steps = board.file.machine.max_steps.saturating_mul(u64::from(cut));
        Some((
            board,
            format!(
                "at 1/{cut} of the board's step (its fastest mode, |λ| = {} per macsec, is beyond RK4 at the board's step)",
                crate::present::show(fastest, crate::present::Quantity::Mode)
            ),
        ))
    }

    /// Evaluates `sets` on `board`, rescaling the sheet where an amplifier
    /// overloads, as an operator would have: the evaluation and the notes.
    fn evaluate_on(
        &self,
        board: &LoadedBoard,
        sets: &[(String, f64)],
    ) -> (Evaluation, Vec<String>) {
        let study = Study {
            board,
            sheet: Some(&self.sheet),
            objective: self.objective.clone(),
            seed: None,
        };
        let ev = study.evaluate(sets);
        let Some(c) = ev.outcome.overloaded().map(str::to_string) else {
            return (ev, Vec::new());
        };
        match scale::rescale(board, &self.sheet, sets) {
            Ok(r) => {
                let study = Study {
                    sheet: Some(&r.sheet),
                    ..study
                };
                (
                    study.evaluate(sets),
                    vec![format!(
                        "on a sheet rescaled by `anacomp scale` (`{c}` overloads on the sheet as given)"
                    )],
                )
            }
            Err(e) => {
                let why = format!("`{c}` overloads, and the sheet cannot be rescaled: {e}");
                (ev, vec![why])
            }
        }
    }
}

fn compile_sets(
    board: &LoadedBoard,
    sheet: &LoadedSheet,
    sets: Vec<(String, f64)>,
) -> Result<Compiled, Problems> {
    let settings = Settings {
        sheet: Some(sheet),
        overrides: Vec::new(),
        sets,
        profile: None,
        seed: None,
    };
    compile(board, &settings)
}

impl Evaluator for Machine<'_> {
    fn point(&self, k: &[f64; 4]) -> Point {
        let key = k.map(f64::to_bits);
        if let Some(p) = self.cache.lock().expect("cache").get(&key) {
            return p.clone();
        }
        let sets = self.sets(k);
        let (mut ev, mut notes) = self.evaluate_on(self.board, &sets);
        // The emulator's RK4 diverges where a mode is too fast for the
        // board's step although the equations are stable (the 1960
        // machine, being continuous, had no step): run again finer.
        if ev.outcome.status == Status::Diverged
            && let Some((board, why)) = self.finer(&sets)
        {
            (ev, notes) = self.evaluate_on(&board, &sets);
            notes.insert(0, why);
        }
        if !ev.outcome.valid() && notes.is_empty() {
            notes.push(match ev.outcome.overloaded() {
                Some(c) => format!("`{c}` overloads"),
                None => word(&ev.outcome),
            });
        }
        let note = (!notes.is_empty()).then(|| notes.join("; "));
        let point = if ev.outcome.valid() {
            // Readings in the volts of the sheet as given, whatever sheet ran.
            let mut machine = bookkeeping::machine_readings(&self.base, &ev.mean_squares);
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
