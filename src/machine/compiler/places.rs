//! Validation and source positions: names, the machine section, each
//! component's own checks, and where in the board's files a problem stands.
//! Positions are looked up only when a problem is reported, so compiling a
//! good board searches no text.

use std::collections::HashMap;

use super::Compiler;
use crate::machine::board::MachineSpec;
use crate::machine::diagnostics::{Problem, SourceText, locate_in, number};
use crate::machine::limits::{MAX_COMPONENTS, MAX_INTEGRATORS, MAX_PROBLEMS_LISTED};
use crate::machine::program::RunOptions;

/// A place in one of the board's files.
pub(super) type Loc<'a> = (&'a SourceText, (usize, usize));

/// A place to look up in the board's text, only if there is a problem there.
#[derive(Clone)]
pub(super) enum Place {
    /// The `nth` occurrence of `"word"` after `section`.
    Word {
        section: &'static str,
        word: String,
        nth: usize,
    },
    /// The first occurrence of a key in the main file.
    Key(&'static str),
}

/// The lowest reference voltage a board may declare, volts.
pub const MIN_REFERENCE: f64 = 1.0;

/// The highest reference voltage a board may declare, volts.
pub const MAX_REFERENCE: f64 = 1000.0;

/// The range of a usable scale factor's magnitude, volts per unit, and of a
/// time scale, units per macsec: beyond it the bookkeeping's factors leave
/// the range where every reading stays a finite number.
pub const SCALE_RANGE: (f64, f64) = (1e-12, 1e12);

/// Whether `v`'s magnitude is within [`SCALE_RANGE`] (false for NaN).
pub(super) fn usable_scale(v: f64) -> bool {
    (SCALE_RANGE.0..=SCALE_RANGE.1).contains(&v.abs())
}

/// The run options a board's machine section declares.
pub(super) fn run_options(m: &MachineSpec) -> RunOptions {
    RunOptions {
        step: m.step,
        max_time: m.max_time,
        settle_tolerance: m.settle_tolerance,
        settle_window: m.settle_window,
        record_interval: m.record_interval,
        divergence_limit: 1e4 * m.reference,
        max_steps: m.max_steps,
    }
}

impl<'a> Compiler<'a> {
    /// Where component `name` is declared (its `nth` declaration).
    pub(super) fn at_component(&self, name: &str, nth: usize) -> Place {
        self.locate("components", name, nth)
    }

    /// Where `"word"` stands (the `nth` time) after `section`.
    pub(super) fn locate(&self, section: &'static str, word: &str, nth: usize) -> Place {
        Place::Word {
            section,
            word: word.to_string(),
            nth,
        }
    }

    /// The start of a key in the main file.
    pub(super) fn at_key(&self, key: &'static str) -> Place {
        Place::Key(key)
    }

    /// Finds a place in the board's files.
    pub(super) fn resolve(&self, place: &Place) -> Loc<'a> {
        match place {
            Place::Word { section, word, nth } => locate_in(&self.srcs, section, word, *nth),
            Place::Key(key) => {
                let main = self.srcs[0];
                (main, main.position(main.text.find(key).unwrap_or(0)))
            }
        }
    }

    /// Records a problem at a place. Past the first
    /// [`MAX_PROBLEMS_LISTED`] the place is not looked up (each look-up
    /// reads the file): those problems are only counted when shown.
    pub(super) fn problem_at(
        &mut self,
        place: Place,
        component: &str,
        message: String,
        hint: &str,
    ) {
        let mut p = Problem::new(message).component(component).with_hint(hint);
        if self.problems.0.len() < MAX_PROBLEMS_LISTED {
            let (src, (l, c)) = self.resolve(&place);
            p = p.at(src, l, c);
        }
        self.problems.push(p);
    }

    /// The numbers as written, checked before anything is wired (the one
    /// check of them, for `compile` and [`super::check_values`] alike):
    /// the size limits first, then the names (control characters, `.`,
    /// duplicates), the profile, each component's own checks, the pots and
    /// parameters in force, the machine section, the time scale and the
    /// scale factors. The pot table, or `None` if the board is past a size
    /// limit (nothing else is looked at then).
    pub(super) fn values(
        &mut self,
        settings: &super::Settings<'a>,
    ) -> Option<std::collections::BTreeMap<String, (f64, String)>> {
        if !self.check_size() {
            return None;
        }
        self.check_names();
        self.check_profile(settings);
        self.check_components();
        let pots = self.pot_settings(settings);
        self.check_machine();
        self.check_time_scale();
        self.check_scales();
        Some(pots)
    }

    /// The board is within [`MAX_COMPONENTS`] and [`MAX_INTEGRATORS`];
    /// false (with the problem) if not, before any other work.
    pub(super) fn check_size(&mut self) -> bool {
        let components = &self.file.components;
        let integrators = components.iter().filter(|c| c.is_integrator()).count();
        for (count, limit, what) in [
            (components.len(), MAX_COMPONENTS, "components"),
            (integrators, MAX_INTEGRATORS, "integrators"),
        ] {
            if count > limit {
                let pos = self.at_key("components");
                self.problem_at(
                    pos,
                    "board",
                    format!("the board has {count} {what}, more than the {limit} one board may have"),
                    "split the problem over several boards, or simplify it; the limits are in docs/patchboard.md",
                );
                return false;
            }
        }
        true
    }

    /// Every name is usable and unique; fills the name index.
    pub(super) fn check_names(&mut self) {
        let mut seen: HashMap<&str, usize> = HashMap::new();
        for (i, c) in self.file.components.iter().enumerate() {
            let name = c.name();
            if name.is_empty()
                || name.contains('.')
                || name.contains('=')
                || name.chars().any(char::is_control)
            {
                let pos = self.at_component(name, 0);
                let shown = name.escape_debug();
                self.problem_at(
                    pos,
                    &shown.to_string(),
                    format!("`{shown}` is not a usable panel name"),
                    "use letters, digits and _ (no `.`, `=` or control characters such as a newline)",
                );
            }
            let count = seen.entry(name).or_insert(0);
            *count += 1;
            if *count > 1 {
                let pos = self.at_component(name, *count - 1);
                self.problem_at(
                    pos,
                    name,
                    format!("duplicate component name `{name}`"),
                    "every amplifier, pot and squarer needs its own name",
                );
            } else {
                self.index.insert(name, i);
            }
        }
    }

    /// The machine profile's numbers, placed where the profile was given.
    pub(super) fn check_profile(&mut self, settings: &super::Settings) {
        let Err(why) = self.profile.check() else {
            return;
        };
        let why = why.to_string();
        let hint = "see the machine profile in docs/patchboard.md";
        if settings.profile.is_some() {
            self.problems.push(
                Problem::new(why)
                    .component("machine_profile")
                    .with_hint(hint),
            );
        } else if let Some(s) = settings.sheet.filter(|s| s.sheet.machine_profile.is_some()) {
            let src = &s.source;
            let (l, c) = src.position(src.text.find("machine_profile").unwrap_or(0));
            self.problems.push(
                Problem::new(why)
                    .at(src, l, c)
                    .component("machine_profile")
                    .with_hint(hint),
            );
        } else {
            let pos = self.at_key("machine_profile");
            self.problem_at(pos, "machine_profile", why, hint);
        }
    }

    /// Each component's own checks (gains, tables, ranges).
    pub(super) fn check_components(&mut self) {
        let reference = self.file.machine.reference;
        for (i, c) in self.file.components.iter().enumerate() {
            let complaints = c.kind().check(reference);
            if complaints.is_empty() {
                continue;
            }
            let nth = self.file.components[..i]
                .iter()
                .filter(|d| d.name() == c.name())
                .count();
            for complaint in complaints {
                let pos = self.at_component(c.name(), nth);
                self.problem_at(pos, c.name(), complaint.message, &complaint.hint);
            }
        }
    }

    /// The machine section: reference, step, run length, settle rule.
    pub(super) fn check_machine(&mut self) {
        let m = &self.file.machine;
        if !(MIN_REFERENCE..=MAX_REFERENCE).contains(&m.reference) {
            let pos = self.at_key("reference");
            self.problem_at(
                pos,
                "machine",
                format!(
                    "reference {} V is not a machine's: it must be between {MIN_REFERENCE} and {MAX_REFERENCE} V",
                    number(m.reference)
                ),
                "1960 machines ran at ±10, ±50 or ±100 V: use 100.0",
            );
        }
        for (key, v) in [
            ("step", m.step),
            ("max_time", m.max_time),
            ("settle_window", m.settle_window),
            ("record_interval", m.record_interval),
            ("settle_tolerance", m.settle_tolerance),
        ] {
            if !(v > 0.0 && v.is_finite()) {
                let pos = self.at_key(key);
                self.problem_at(
                    pos,
                    "machine",
                    format!("{key} = {} must be a positive number", number(v)),
                    "see the defaults in docs/patchboard.md",
                );
            }
        }
        if m.step > 0.0 && m.max_time > 0.0 && m.step > m.max_time {
            let pos = self.at_key("machine");
            self.problem_at(
                pos,
                "machine",
                format!(
                    "step {} exceeds max_time {}",
                    number(m.step),
                    number(m.max_time)
                ),
                "make the step smaller than the run",
            );
        } else if self.problems.0.is_empty()
            && let Err(why) = run_options(m).check()
        {
            let pos = self.at_key("step");
            self.problem_at(
                pos,
                "machine",
                why.to_string(),
                "see the machine section in docs/patchboard.md",
            );
        }
    }
}
