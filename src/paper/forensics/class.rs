//! The kinds of change a hypothesis makes to the 1960 machine, each a
//! hypothesis class with its own parameter count: a factor on one element,
//! one absolute setting shared by both conditions, a setting past a pot's
//! limit reached by a repatch into a gain-10 input, and a discrete slip (a
//! decimal point, a gain-1/gain-10 input swapped, two digits swapped,
//! another pot's setting), and the 1960 machine's imperfections (pot
//! loading, squarers of diode segments, the summers' finite gain) at their
//! typical size or a size fitted among the typical range's.

use std::collections::BTreeMap;

use crate::machine::board::{LoadedBoard, LoadedSheet};
use crate::machine::profile::Profile;
use crate::paper::Condition;
use crate::present::{Quantity, show};
use crate::study::imperfections;

use super::hypothesis::{Candidate, Element};
use super::{Case, FACTOR_RANGE};

/// A kind of change: a hypothesis class.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Class {
    /// One element times a fitted factor (shared by the conditions).
    Factor,
    /// One element given one fitted absolute setting in both conditions (a
    /// pot's dial, a gain's pot per unit, a parameter's value in the
    /// board's unit).
    Absolute,
    /// A pot past its limit of 1, reached by patching it into a gain-10
    /// input at a tenth of the setting; the setting fitted.
    Repatch,
    /// A discrete operator's slip: nothing fitted, one chosen among many.
    Slip,
    /// One of the 1960 machine's imperfections on the whole board, at its
    /// typical size (nothing fitted) or at a size fitted among the sizes of
    /// its typical range (one parameter).
    Imperfection,
}

impl Class {
    /// Every class, in the order the report lists them.
    pub const ALL: [Class; 5] = [
        Class::Factor,
        Class::Absolute,
        Class::Repatch,
        Class::Slip,
        Class::Imperfection,
    ];

    /// What the class is, for tables.
    pub fn name(self) -> &'static str {
        match self {
            Class::Factor => "a factor on one element",
            Class::Absolute => "one absolute setting shared by both conditions",
            Class::Repatch => "a pot past its limit, repatched into a gain-10 input",
            Class::Slip => "a discrete slip",
            Class::Imperfection => "an imperfection of the 1960 machine",
        }
    }
}

/// How a change's parameter becomes the factor on its element in one
/// condition.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Map {
    /// The parameter is the factor.
    Factor,
    /// The parameter is an absolute setting: the factor is it over the
    /// condition's nominal value.
    Absolute,
    /// A fixed factor (a slip).
    Fixed(f64),
}

/// An input of an amplifier repatched to another gain.
#[derive(Debug, Clone, PartialEq)]
pub struct Rewire {
    /// The amplifier.
    pub component: String,
    /// Its input, from 0.
    pub input: usize,
    /// The gain patched instead.
    pub gain: u32,
}

impl Rewire {
    /// `S_A.in2`.
    pub fn jack(&self) -> String {
        format!("{}.in{}", self.component, self.input + 1)
    }
}

/// One change to the machine.
#[derive(Debug, Clone, PartialEq)]
pub struct Change {
    /// Its class.
    pub class: Class,
    /// The element it changes.
    pub element: Element,
    /// The conditions it applies to, each with how the parameter maps and
    /// the element's nominal value there.
    pub per_condition: Vec<(Condition, Map, f64)>,
    /// The range of its parameter (a factor, or an absolute setting).
    pub range: (f64, f64),
    /// An input repatched to another gain (a repatch, a gain slip).
    pub rewire: Option<Rewire>,
    /// For a repatch: the pot is set to a tenth on the sheet.
    pub tenth: bool,
    /// For a slip: what it is; for an imperfection, its size in words.
    pub what: Option<String>,
    /// For an imperfection: the machine profile it puts on the sheets.
    pub profile: Option<Profile>,
}

impl Change {
    /// How many parameters it fits: one for a factor, an absolute
    /// setting, a repatch and an imperfection whose size is fitted (its
    /// range holds more than one size); none for a slip or an imperfection
    /// at its typical size.
    pub fn parameters(&self) -> usize {
        match self.class {
            Class::Factor | Class::Absolute | Class::Repatch => 1,
            Class::Slip => 0,
            Class::Imperfection => usize::from(self.range.0 < self.range.1),
        }
    }

    /// The change evaluated once, with nothing to fit at this point: a slip,
    /// or an imperfection at one size.
    pub fn fixed(&self) -> bool {
        matches!(self.class, Class::Slip | Class::Imperfection)
    }

    /// The factor on its element in `condition` at parameter `x`, or
    /// `None` if it does not apply there.
    pub fn factor(&self, condition: Condition, x: f64) -> Option<f64> {
        let (_, map, nominal) = self.per_condition.iter().find(|c| c.0 == condition)?;
        Some(match map {
            Map::Factor => x,
            Map::Absolute => x / nominal,
            Map::Fixed(f) => *f,
        })
    }

    /// The change at parameter `x`, as the report names it.
    pub fn label(&self, x: f64) -> String {
        let e = self.element.label();
        let fig = |v: f64| show(v, Quantity::Figure);
        let conds = || {
            self.per_condition
                .iter()
                .map(|c| c.0.key())
                .collect::<Vec<_>>()
                .join(" and ")
        };
        match self.class {
            Class::Factor => format!("{e} × {}", fig(x)),
            Class::Absolute => format!("{e} at {} in {}", fig(x), conds()),
            Class::Repatch => {
                let set: Vec<String> = self.per_condition.iter().map(|c| fig(c.2 * x)).collect();
                let tenth: Vec<String> = self
                    .per_condition
                    .iter()
                    .map(|c| fig(c.2 * x / 10.0))
                    .collect();
                format!(
                    "{e} at {} ({}), patched as {} into a gain-10 input{}",
                    set.join(" and "),
                    conds(),
                    tenth.join(" and "),
                    self.rewire
                        .as_ref()
                        .map_or(String::new(), |r| format!(" ({})", r.jack()))
                )
            }
            Class::Slip => format!(
                "{e}: {} ({})",
                self.what.as_deref().unwrap_or("a slip"),
                conds()
            ),
            Class::Imperfection => format!(
                "{e}: {} ({})",
                self.what.as_deref().unwrap_or("its typical size"),
                if self.parameters() == 0 {
                    "its typical size".to_string()
                } else {
                    format!(
                        "fitted between {} and {}",
                        fig(self.range.0),
                        fig(self.range.1)
                    )
                }
            ),
        }
    }

    /// The same effect as `o` (for merging slips that coincide).
    fn same_effect(&self, o: &Change) -> bool {
        self.element == o.element
            && self.per_condition.len() == o.per_condition.len()
            && self
                .per_condition
                .iter()
                .zip(&o.per_condition)
                .all(|(a, b)| a.0 == b.0 && (self.effective(a) / o.effective(b) - 1.0).abs() < 1e-9)
    }

    /// A slip's coefficient ratio in one condition (a rewire's gain ratio
    /// times the factor).
    fn effective(&self, c: &(Condition, Map, f64)) -> f64 {
        let f = match c.1 {
            Map::Fixed(f) => f,
            _ => 1.0,
        };
        f * self
            .rewire
            .as_ref()
            .map_or(1.0, |r| if r.gain == 10 { 10.0 } else { 0.1 })
    }
}

/// The board with the rewires of `changes` patched.
pub fn rewired(board: &LoadedBoard, changes: &[&Change]) -> LoadedBoard {
    let mut b = board.clone();
    for r in changes.iter().filter_map(|c| c.rewire.as_ref()) {
        for comp in &mut b.file.components {
            if comp.name() == r.component {
                comp.set_input_gain(r.input, r.gain);
            }
        }
    }
    b
}

/// The sheet with the machine profiles of `changes` put on it (their
/// knobs together).
pub fn profiled(sheet: &LoadedSheet, changes: &[&Change]) -> LoadedSheet {
    let mut s = sheet.clone();
    for p in changes.iter().filter_map(|c| c.profile.as_ref()) {
        let q = s.sheet.machine_profile.take().unwrap_or_default();
        s.sheet.machine_profile = Some(Profile {
            pot_loading: p.pot_loading.or(q.pot_loading),
            squarer_segments: p.squarer_segments.or(q.squarer_segments),
            amplifier_gain: p.amplifier_gain.or(q.amplifier_gain),
            ..q
        });
    }
    s
}

/// The sheet with the repatched pots of `changes` at a tenth.
pub fn tenths(sheet: &LoadedSheet, changes: &[&Change]) -> LoadedSheet {
    let mut s = sheet.clone();
    for c in changes.iter().filter(|c| c.tenth) {
        if let Element::Pot(p) = &c.element
            && let Some(v) = s.sheet.pots.get_mut(p)
        {
            *v /= 10.0;
        }
    }
    s
}

/// The amplifier input a pot's output is patched into, and its gain.
pub fn input_of(board: &LoadedBoard, pot: &str) -> Option<(String, usize, u32)> {
    let jack = board.file.wires.iter().find(|w| w.0 == pot)?.1.clone();
    let (component, input) = jack.split_once(".in")?;
    let input: usize = input.parse::<usize>().ok()?.checked_sub(1)?;
    let c = board
        .file
        .components
        .iter()
        .find(|c| c.name() == component)?;
    let gain = *c.kind().gains().get(input)?;
    Some((component.to_string(), input, gain))
}

/// An element's nominal value on a sheet: a pot's setting, a gain's pot
/// per unit, a parameter's value (1 for a meter's reading).
pub fn nominal(board: &LoadedBoard, sheet: &LoadedSheet, e: &Element) -> f64 {
    let param = |name: &str| {
        let spec = board.file.parameters.iter().find(|p| p.name == name);
        let set = sheet.sheet.parameters.get(name);
        (
            set.map_or(spec.map_or(1.0, |p| p.value), |s| s.value),
            set.map_or(spec.map_or(1.0, |p| p.pot_per_unit), |s| s.pot_per_unit),
        )
    };
    match e {
        Element::Pot(p) => sheet.sheet.pots.get(p).copied().unwrap_or(1.0),
        Element::Gain(g) => param(g).1,
        Element::Parameter(p) => param(p).0,
        Element::Meter(_) | Element::Imperfection(_) => 1.0,
    }
}

/// Every change of every class for `cases` (one condition, or both), from
/// the elements each case admits with their factor ranges (`per_case`, in
/// the order of `cases`).
pub fn changes(cases: &[Case], per_case: &[Vec<Candidate>]) -> Vec<Change> {
    let shared: Vec<&Element> = per_case
        .first()
        .map(|c| c.iter().map(|x| &x.0).collect())
        .unwrap_or_default();
    let shared: Vec<&Element> = shared
        .into_iter()
        .filter(|e| per_case.iter().all(|c| c.iter().any(|x| &x.0 == *e)))
        .collect();
    let mut out = Vec::new();
    for e in shared {
        let ranges: Vec<(f64, f64)> = per_case
            .iter()
            .map(|c| c.iter().find(|x| &x.0 == e).map_or(FACTOR_RANGE, |x| x.1))
            .collect();
        out.extend(factor(cases, e, &ranges));
        out.extend(absolute(cases, e, &ranges));
        out.extend(repatch(cases, e));
        out.extend(slips(cases, e, &ranges));
    }
    out.extend(imperfection_changes(cases));
    merge(out)
}

/// Each fitted imperfection at each of its sizes, on the board in every
/// case; the range is the sizes' (the size fitted among them).
pub fn imperfection_changes(cases: &[Case]) -> Vec<Change> {
    let mut out = Vec::new();
    for (knob, sizes) in imperfections::FITTED {
        let lo = sizes.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = sizes.iter().copied().fold(0.0, f64::max);
        for &x in sizes {
            let Some(profile) = imperfections::sized(knob, x, 1) else {
                continue;
            };
            out.push(Change {
                class: Class::Imperfection,
                element: Element::Imperfection(knob.to_string()),
                per_condition: cases
                    .iter()
                    .map(|c| (c.condition, Map::Fixed(1.0), x))
                    .collect(),
                range: (lo, hi),
                rewire: None,
                tenth: false,
                what: Some(profile.describe().join("; ")),
                profile: Some(profile),
            });
        }
    }
    out
}

/// The change at the typical size of its knob, nothing fitted, if `c` is
/// an imperfection at that size.
pub fn at_typical(c: &Change) -> Option<Change> {
    let Element::Imperfection(knob) = &c.element else {
        return None;
    };
    let x = c.per_condition.first()?.2;
    (imperfections::typical(knob)? == x).then(|| Change {
        range: (x, x),
        ..c.clone()
    })
}

fn nominals(cases: &[Case], e: &Element) -> Vec<f64> {
    cases.iter().map(|c| nominal(c.board, c.sheet, e)).collect()
}

/// A factor on `e` shared by the cases, within every case's range.
fn factor(cases: &[Case], e: &Element, ranges: &[(f64, f64)]) -> Option<Change> {
    let lo = ranges.iter().map(|r| r.0).fold(FACTOR_RANGE.0, f64::max);
    let hi = ranges.iter().map(|r| r.1).fold(FACTOR_RANGE.1, f64::min);
    (lo < hi).then(|| Change {
        class: Class::Factor,
        element: e.clone(),
        per_condition: cases
            .iter()
            .zip(nominals(cases, e))
            .map(|(c, n)| (c.condition, Map::Factor, n))
            .collect(),
        range: (lo, hi),
        rewire: None,
        tenth: false,
        what: None,
        profile: None,
    })
}

/// One absolute setting of `e` in every case (two or more, with different
/// nominal values), within every case's range of factors.
fn absolute(cases: &[Case], e: &Element, ranges: &[(f64, f64)]) -> Option<Change> {
    let n = nominals(cases, e);
    if cases.len() < 2
        || matches!(e, Element::Meter(_))
        || n.iter().all(|v| (v / n[0] - 1.0).abs() < 1e-9)
        || n.iter().any(|v| *v <= 0.0)
    {
        return None;
    }
    let lo = ranges
        .iter()
        .zip(&n)
        .map(|(r, v)| r.0.max(FACTOR_RANGE.0) * v)
        .fold(0.0, f64::max);
    let hi = ranges
        .iter()
        .zip(&n)
        .map(|(r, v)| r.1.min(FACTOR_RANGE.1) * v)
        .fold(f64::INFINITY, f64::min);
    (lo > 0.0 && lo < hi).then(|| Change {
        class: Class::Absolute,
        element: e.clone(),
        per_condition: cases
            .iter()
            .zip(n)
            .map(|(c, v)| (c.condition, Map::Absolute, v))
            .collect(),
        range: (lo, hi),
        rewire: None,
        tenth: false,
        what: None,
        profile: None,
    })
}

/// A pot past its limit in some case, patched at a tenth into its
/// amplifier's input turned to gain 10 (where that input has gain 1).
fn repatch(cases: &[Case], e: &Element) -> Option<Change> {
    let Element::Pot(p) = e else { return None };
    let (component, input, gain) = input_of(cases.first()?.board, p)?;
    let n = nominals(cases, e);
    if gain != 1 || n.iter().any(|v| *v <= 0.0) {
        return None;
    }
    let lo = n.iter().map(|v| 1.0 / v).fold(f64::INFINITY, f64::min);
    let hi = n.iter().map(|v| 10.0 / v).fold(FACTOR_RANGE.1, f64::min);
    (lo < hi).then(|| Change {
        class: Class::Repatch,
        element: e.clone(),
        per_condition: cases
            .iter()
            .zip(n)
            .map(|(c, v)| (c.condition, Map::Factor, v))
            .collect(),
        range: (lo, hi),
        rewire: Some(Rewire {
            component,
            input,
            gain: 10,
        }),
        tenth: true,
        what: None,
        profile: None,
    })
}

/// A slip with a fixed factor on `e` in `conds`.
fn slip(e: &Element, conds: &[(Condition, f64, f64)], what: String) -> Change {
    Change {
        class: Class::Slip,
        element: e.clone(),
        per_condition: conds
            .iter()
            .map(|(c, f, n)| (*c, Map::Fixed(*f), *n))
            .collect(),
        range: (1.0, 1.0),
        rewire: None,
        tenth: false,
        what: Some(what),
        profile: None,
    }
}

/// The discrete slips of `e`: on one sheet (a decimal point, two digits
/// swapped, another pot's setting, a unit taken for another) and in the
/// shared patch (its input's gain swapped).
fn slips(cases: &[Case], e: &Element, ranges: &[(f64, f64)]) -> Vec<Change> {
    let mut out = Vec::new();
    for (case, range) in cases.iter().zip(ranges) {
        let v = nominal(case.board, case.sheet, e);
        if v <= 0.0 {
            continue;
        }
        let within = |f: f64| f >= range.0 && f <= range.1 && (f - 1.0).abs() > 1e-9;
        let mut options = vec![
            (
                10.0,
                format!("a decimal point, {} set as {}", dial(v), dial(10.0 * v)),
            ),
            (
                0.1,
                format!("a decimal point, {} set as {}", dial(v), dial(0.1 * v)),
            ),
        ];
        match e {
            Element::Pot(p) => options.extend(pot_slips(p, v, case.sheet)),
            Element::Gain(_) => options.extend(
                super::hypothesis::GAIN_SLIPS
                    .iter()
                    .map(|(k, w)| (*k, w.to_string())),
            ),
            _ => {}
        }
        for (f, what) in options.into_iter().filter(|o| within(o.0)) {
            out.push(slip(e, &[(case.condition, f, v)], what));
        }
    }
    if let Element::Pot(p) = e
        && let Some((component, input, gain)) = input_of(cases[0].board, p)
    {
        let other = if gain == 10 { 1 } else { 10 };
        let n = nominals(cases, e);
        let conds: Vec<(Condition, f64, f64)> = cases
            .iter()
            .zip(n)
            .map(|(c, v)| (c.condition, 1.0, v))
            .collect();
        let mut s = slip(
            e,
            &conds,
            format!("its gain-{gain} input patched as gain {other}"),
        );
        s.rewire = Some(Rewire {
            component,
            input,
            gain: other,
        });
        out.push(s);
    }
    out
}

/// A pot setting to its four digits, as the dial reads it.
fn dial(v: f64) -> String {
    show(v, Quantity::Dial { resolution: 1e-4 })
}

/// A pot's sheet slips as factors: two adjacent digits of its four-digit
/// setting swapped, or another pot's setting on the same sheet.
fn pot_slips(pot: &str, v: f64, sheet: &LoadedSheet) -> Vec<(f64, String)> {
    let mut out = Vec::new();
    let digits = (v * 1e4).round() as i64;
    if (1..10_000).contains(&digits) {
        let d: Vec<i64> = (0..4).rev().map(|i| digits / 10_i64.pow(i) % 10).collect();
        let setting = |d: &[i64]| d.iter().fold(0, |a, x| 10 * a + x) as f64 / 1e4;
        for i in 0..3 {
            let mut s = d.clone();
            s.swap(i, i + 1);
            if s != d {
                let what = format!(
                    "digits swapped, {} set as {}",
                    dial(setting(&d)),
                    dial(setting(&s))
                );
                out.push((setting(&s) / v, what));
            }
        }
    }
    let mut seen = BTreeMap::new();
    for (name, w) in &sheet.sheet.pots {
        if name != pot && *w > 0.0 && (w / v - 1.0).abs() > 1e-9 {
            seen.entry(dial(*w)).or_insert((name.clone(), *w));
        }
    }
    for (name, w) in seen.into_values() {
        out.push((w / v, format!("set to {name}'s setting {}", dial(w))));
    }
    out
}

/// Slips with the same effect merged into one, their descriptions joined.
fn merge(changes: Vec<Change>) -> Vec<Change> {
    let mut out: Vec<Change> = Vec::new();
    for c in changes {
        if c.class == Class::Slip
            && let Some(prev) = out
                .iter_mut()
                .find(|p| p.class == Class::Slip && p.same_effect(&c))
        {
            if let (Some(a), Some(b)) = (&mut prev.what, &c.what)
                && !a.contains(b.as_str())
            {
                *a = format!("{a}, or {b}");
            }
            continue;
        }
        out.push(c);
    }
    out
}
