//! The compiler: a patchboard plus pot settings → a flat
//! [`Program`](crate::machine::program::Program) and, beside it, its
//! [`Setup`](crate::machine::setup::Setup) (titles, pots, parameters,
//! criteria), the two together a [`Compiled`].
//!
//! Every component output becomes a sparse row over the basis
//! `[states…, 1, nonlinear terms…]`. The linear algebraic network (summers,
//! inverters, pots, with loops: the airplane's K2 loop) is solved once,
//! block by block (`blocks`); nonlinear elements (squarers, multipliers, limiters, …) become
//! basis terms in dependency order, and a loop through one with no
//! integrator in it has no such order and is rejected.
//!
//! The compiler reports every problem of a board at once, each with its
//! file, line:column and component. Its parts, by concept:
//! [`settings`] (pot table and parameters), `places` (validation and source
//! positions), `topology` (jacks, wires, loops, order), `network` (solving
//! the algebraic network into rows and terms), `meters` (scale factors,
//! recorder, meter chains).

mod blocks;
mod meters;
mod network;
mod open;
mod parts;
mod places;
pub mod settings;
mod topology;

use std::collections::HashMap;

pub use settings::{Settings, parameter_table, pot_table};

use crate::machine::board::{BoardFile, LoadedBoard, LoadedSheet};
use crate::machine::diagnostics::{Problems, SourceText};
use crate::machine::profile::Profile;
use crate::machine::setup::Compiled;

/// Each pot's load under the profile in force: its resistance over that of
/// the inputs it feeds ([`Profile::load_of`]; 0 without pot loading), for
/// the operator's "pot setting under load" ([`Profile::dial_for`]). Works
/// on a partial board too (open jacks load nothing); the board's problems
/// are the compiler's to report.
pub fn pot_loads<'a>(
    board: &'a LoadedBoard,
    settings: &Settings<'a>,
) -> (Profile, Vec<(String, f64)>) {
    let mut c = Compiler::new(board, settings);
    c.check_names();
    let pots = c.pot_settings(settings);
    let feeds = c.wire();
    let loads = (0..board.file.components.len())
        .filter(|&i| board.file.components[i].as_pot().is_some())
        .map(|i| {
            let name = board.file.components[i].name().to_string();
            (name, c.machine(i, &pots, &feeds).load)
        })
        .collect();
    (c.profile.clone(), loads)
}

/// Compiles a board with its pot settings: its equations and its set-up.
pub fn compile<'a>(board: &'a LoadedBoard, settings: &Settings<'a>) -> Result<Compiled, Problems> {
    Compiler::new(board, settings).run(settings)
}

/// The numbers of a board and its settings as [`compile`] checks them
/// first, by the same code: its size, the machine section and profile,
/// each component's own numbers (gains, ICs, bounds, tables, rates), the
/// pots and parameters in force, the time scale and scale factors. The
/// problems that a part file has only because it is alone (a sheet made
/// for the whole board) are left out, as `show` displays such a part.
pub fn check_values<'a>(board: &'a LoadedBoard, settings: &Settings<'a>) -> Result<(), Problems> {
    let mut c = Compiler::new(board, settings);
    let _ = c.values(settings);
    let explained: Vec<usize> = c.incomplete.iter().map(|&(i, _)| i).collect();
    let problems: Vec<_> = (c.problems.0.into_iter().enumerate())
        .filter(|(i, _)| !explained.contains(i))
        .map(|(_, p)| p)
        .collect();
    if problems.is_empty() {
        Ok(())
    } else {
        Err(Problems(problems))
    }
}

/// One compilation: the board, its texts (for positions) and the problems
/// found so far.
struct Compiler<'a> {
    file: &'a BoardFile,
    sheet: Option<&'a LoadedSheet>,
    srcs: Vec<&'a SourceText>,
    problems: Problems,
    /// Component index by name (first of each name).
    index: HashMap<&'a str, usize>,
    /// The imperfections in force: `--machine`, else the sheet's, else the
    /// board's, else the ideal machine.
    profile: Profile,
    /// `--seed`: the noise generators' new first seed, if given.
    seed: Option<u64>,
    /// The problems (by index) that a part file has when run alone, and why.
    incomplete: Vec<(usize, parts::Missing)>,
}

impl<'a> Compiler<'a> {
    fn new(board: &'a LoadedBoard, settings: &Settings<'a>) -> Self {
        Self {
            file: &board.file,
            sheet: settings.sheet,
            srcs: board.sources(),
            problems: Problems::default(),
            index: HashMap::new(),
            incomplete: Vec::new(),
            seed: settings.seed,
            profile: settings
                .profile
                .clone()
                .or_else(|| settings.sheet.and_then(|s| s.sheet.machine_profile.clone()))
                .or_else(|| board.file.machine_profile.clone())
                .unwrap_or_default(),
        }
    }

    fn run(mut self, settings: &Settings<'a>) -> Result<Compiled, Problems> {
        if let Some(q) = self.foreign_sheet(settings) {
            // One problem, not one per pot, for a sheet made for another board.
            self.problems.push(q);
            self.missing(parts::Missing::Sheet);
            return Err(self.failed(settings));
        }
        let Some(pot_settings) = self.values(settings) else {
            return Err(self.failed(settings));
        };
        let feeds = self.wire();
        if !self.problems.0.is_empty() {
            return Err(self.failed(settings));
        }
        let behaviours = self.behaviours(&pot_settings, &feeds);
        self.check_algebraic_loops(&feeds, &behaviours);
        if !self.problems.0.is_empty() {
            return Err(self.failed(settings));
        }
        let params = parameter_table(self.file, settings);
        match self.build(&feeds, &behaviours, pot_settings, params) {
            Some(p) if self.problems.0.is_empty() => Ok(p),
            _ => Err(self.failed(settings)),
        }
    }
}
