//! A hypothesis about the 1960 machine: machine elements, each multiplied
//! by a factor, applied to a pot sheet; and what a fitted factor would mean
//! as an operator's slip.

use crate::machine::board::Law;
use crate::machine::board::{LoadedBoard, LoadedSheet, ParameterSetting};
use crate::present::{Quantity, show};

/// One machine element a hypothesis multiplies by a factor.
#[derive(Debug, Clone, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Element {
    /// A pot's setting (one coefficient of the machine equations).
    Pot(String),
    /// A gain's scaling: the parameter's pot setting per unit, so the
    /// machine's gain is the factor times the nominal one.
    Gain(String),
    /// A parameter's value, such as a time constant.
    Parameter(String),
    /// A meter's reading: what the operator read, times the factor (a slip
    /// in the meter's pot, or in the metered variable's scale factor by the
    /// factor's square root).
    Meter(String),
    /// One of the 1960 machine's imperfections (a knob of
    /// [`crate::study::imperfections::FITTED`]), on the whole board: what a
    /// change sets is its size, not a factor.
    Imperfection(String),
}

impl Element {
    /// How the element is named in tables.
    pub fn label(&self) -> String {
        match self {
            Element::Pot(p) => format!("pot {p}"),
            Element::Gain(g) => format!("{g} scaling"),
            Element::Parameter(p) => format!("parameter {p}"),
            Element::Meter(m) => format!("meter {m} reading"),
            Element::Imperfection(k) => format!("the machine's {k}"),
        }
    }
}

/// An element with the range of factors it admits.
pub type Candidate = (Element, (f64, f64));

/// Elements with their factors.
pub type Changes = [(Element, f64)];

/// The elements of `board` on `sheet` that a hypothesis may change, with
/// the factors each admits (a pot cannot be set above 1): every pot not set
/// by a parameter or in a meter chain, each gain in `gains` (scaled; its
/// settings are checked where it is set), every other parameter (its
/// value), and every meter.
pub fn elements(
    board: &LoadedBoard,
    sheet: &LoadedSheet,
    gains: &[&str],
    meter_pots: &[String],
    meters: &[String],
) -> Vec<Candidate> {
    let any = (0.0, f64::INFINITY);
    let parameter_pots: Vec<&str> =
        board
            .file
            .parameters
            .iter()
            .flat_map(|p| {
                std::iter::once(p.pot.as_str())
                    .chain(p.negative_pot.as_deref())
                    .chain(p.also.iter().flat_map(|d| {
                        std::iter::once(d.pot.as_str()).chain(d.negative_pot.as_deref())
                    }))
            })
            .collect();
    let mut out = Vec::new();
    for (pot, &v) in &sheet.sheet.pots {
        if parameter_pots.contains(&pot.as_str()) || meter_pots.contains(pot) || v <= 0.0 {
            continue;
        }
        out.push((Element::Pot(pot.clone()), (0.0, 1.0 / v)));
    }
    for p in &board.file.parameters {
        if gains.contains(&p.name.as_str()) {
            out.push((Element::Gain(p.name.clone()), any));
            continue;
        }
        let (value, per_unit) = sheet
            .sheet
            .parameters
            .get(&p.name)
            .map_or((p.value, p.pot_per_unit), |s| (s.value, s.pot_per_unit));
        // The pot the value sets now; a factor must keep it at or below 1.
        let range = match p.law {
            Law::Reciprocal if value > 0.0 => (per_unit / value, f64::INFINITY),
            Law::Proportional if value != 0.0 => (0.0, 1.0 / (per_unit * value.abs())),
            _ => any,
        };
        out.push((Element::Parameter(p.name.clone()), range));
    }
    for m in meters {
        out.push((Element::Meter(m.clone()), any));
    }
    out
}

/// `sheet` with each element multiplied by its factor (meters are not on the
/// sheet: their factors are returned, by meter name, for the bookkeeping).
pub fn apply(
    board: &LoadedBoard,
    sheet: &LoadedSheet,
    changes: &Changes,
) -> (LoadedSheet, Vec<(String, f64)>) {
    let mut s = sheet.clone();
    let mut meters = Vec::new();
    for (e, f) in changes {
        match e {
            Element::Pot(p) => {
                if let Some(v) = s.sheet.pots.get_mut(p) {
                    *v *= f;
                }
            }
            Element::Gain(name) | Element::Parameter(name) => {
                let Some(spec) = board.file.parameters.iter().find(|p| &p.name == name) else {
                    continue;
                };
                let entry = s
                    .sheet
                    .parameters
                    .entry(name.clone())
                    .or_insert(ParameterSetting {
                        value: spec.value,
                        pot_per_unit: spec.pot_per_unit,
                    });
                if matches!(e, Element::Gain(_)) {
                    entry.pot_per_unit *= f;
                } else {
                    entry.value *= f;
                }
            }
            Element::Meter(m) => meters.push((m.clone(), *f)),
            Element::Imperfection(_) => {}
        }
    }
    (s, meters)
}

/// How the value a pot or parameter takes varies with the factor, so that
/// the machine equations are linear in it: the factor itself, or its
/// reciprocal for a parameter set through a reciprocal law (`1/T`).
pub fn coordinate(board: &LoadedBoard, e: &Element, f: f64) -> f64 {
    match e {
        Element::Parameter(name)
            if board
                .file
                .parameters
                .iter()
                .any(|p| &p.name == name && p.law == Law::Reciprocal) =>
        {
            1.0 / f
        }
        _ => f,
    }
}

/// What a fitted factor would be as a recognisable operator's slip, if it
/// is within `tolerance` (relative) of one: for a pot set to `nominal`, a
/// decimal point or a gain-10 input mistaken, two digits of the four-digit
/// setting swapped, one digit off by one, or another pot's setting
/// (`others`); for a gain, a unit slip. `None` if nothing recognisable is
/// that close.
pub fn slip(
    e: &Element,
    nominal: f64,
    factor: f64,
    others: &[(String, f64)],
    tolerance: f64,
) -> Option<String> {
    let value = nominal * factor;
    let close = |c: f64| c > 0.0 && (c / value - 1.0).abs() <= tolerance;
    let mut candidates: Vec<(f64, String)> = vec![
        (
            10.0,
            "a factor of 10 (a gain-10 input patched for gain 1, or a decimal point)".into(),
        ),
        (
            0.1,
            "a factor of 1/10 (a gain-1 input patched for gain 10, or a decimal point)".into(),
        ),
        (2.0, "a factor of 2".into()),
        (0.5, "a factor of 1/2".into()),
    ];
    match e {
        Element::Pot(_) => candidates.extend(pot_slips(nominal, others)),
        Element::Gain(_) => candidates.extend(GAIN_SLIPS.iter().map(|(k, w)| (*k, w.to_string()))),
        Element::Parameter(_) | Element::Meter(_) | Element::Imperfection(_) => {}
    }
    candidates
        .into_iter()
        .filter(|(c, _)| close(c * nominal))
        .min_by(|a, b| {
            (a.0 / factor - 1.0)
                .abs()
                .total_cmp(&(b.0 / factor - 1.0).abs())
        })
        .map(|(c, what)| {
            format!(
                "{what} (factor {}, {} % from the fit)",
                show(c, Quantity::Figure),
                show(100.0 * (c / factor - 1.0).abs(), Quantity::Coarse)
            )
        })
}

/// The unit slips of a gain: a factor and what it would be.
pub(super) const GAIN_SLIPS: [(f64, &str); 6] = [
    (57.3, "degrees taken for radians"),
    (1.0 / 57.3, "radians taken for degrees"),
    (
        95.3,
        "seconds taken for cruise airsecs (95.3 airsecs per second)",
    ),
    (1.0 / 95.3, "cruise airsecs taken for seconds"),
    (
        38.2,
        "seconds taken for landing airsecs (38.2 airsecs per second)",
    ),
    (1.0 / 38.2, "landing airsecs taken for seconds"),
];

/// A pot setting to its four digits, as the dial reads it.
fn setting_text(v: f64) -> String {
    show(v, Quantity::Dial { resolution: 1e-4 })
}

/// The slips of a pot set to `nominal`, as factors on it: two digits of
/// its four-digit setting swapped, one digit off by one, or another pot's
/// setting (`others`).
fn pot_slips(nominal: f64, others: &[(String, f64)]) -> Vec<(f64, String)> {
    let mut out = Vec::new();
    let digits = (nominal * 1e4).round() as i64;
    if (1..10_000).contains(&digits) {
        let d: Vec<i64> = (0..4).rev().map(|i| digits / 10_i64.pow(i) % 10).collect();
        let setting = |d: &[i64]| d.iter().fold(0, |a, x| 10 * a + x) as f64 / 1e4;
        let from = setting_text(setting(&d));
        for i in 0..3 {
            let mut s = d.clone();
            s.swap(i, i + 1);
            if s != d {
                let what = format!(
                    "digits swapped: {from} set as {}",
                    setting_text(setting(&s))
                );
                out.push((setting(&s) / nominal, what));
            }
        }
        for i in 0..4 {
            for delta in [-1, 1] {
                let mut s = d.clone();
                s[i] += delta;
                if (0..10).contains(&s[i]) {
                    let what =
                        format!("one digit off: {from} set as {}", setting_text(setting(&s)));
                    out.push((setting(&s) / nominal, what));
                }
            }
        }
    }
    for (name, v) in others {
        out.push((
            v / nominal,
            format!("set to {name}'s setting {}", show(*v, Quantity::Figure)),
        ));
    }
    out
}
