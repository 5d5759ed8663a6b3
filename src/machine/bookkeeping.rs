//! Scale-factor bookkeeping: a meter's voltmeter reading back to the
//! integral of the physical variable's square over problem time, which by
//! Etkin's theorem is the variable's mean square in random turbulence
//! (McClean 1960, Sec. 2.3).
//!
//! For a meter chain `y —(scale s)→ [pots p₁…] → squarer → [pots k₁…] →
//! integrator (gain g)`, the meter voltage obeys
//! `dV/dτ = −g · Πk · (Πp · s · y)² / E_ref`, so
//! `∫ y² dt = V · (−1/g) · (1/Πk) · E_ref · (1/Πp²) · (1/s²) · (dt/dτ)`.
//! [`Reading::factors`] lists each factor so a user can check it by hand.

use crate::machine::number::{Quantity, show};
use crate::machine::program::{Link, Meter, Program};
use crate::machine::setup::Compiled;
use crate::machine::units;

/// One factor of the chain from volts to physical units.
#[derive(Debug, Clone, PartialEq)]
pub struct Factor {
    /// What the factor undoes, in an operator's words.
    pub what: String,
    /// The multiplier.
    pub value: f64,
}

/// A meter reading and its physical meaning.
#[derive(Debug, Clone, PartialEq)]
pub struct Reading {
    /// Meter label.
    pub meter: String,
    /// Voltmeter reading, volts.
    pub volts: f64,
    /// Metered variable.
    pub variable: String,
    /// Its unit.
    pub unit: String,
    /// `∫ y² dt` over problem time (the mean square, by Etkin's theorem);
    /// `None` if a pot in the chain is at 0 so the reading carries nothing.
    pub integral_square: Option<f64>,
    /// Unit of `integral_square`, e.g. `rad²·airsec`.
    pub result_unit: String,
    /// The chain of factors; their product times `volts` is the result.
    pub factors: Vec<Factor>,
}

/// Converts every meter of a run into physical integral squares.
pub fn readings(program: &Program, meter_volts: &[f64]) -> Vec<Reading> {
    program
        .meters
        .iter()
        .zip(meter_volts)
        .map(|(m, &v)| reading(program, m, v))
        .collect()
}

/// The chain of factors of one meter.
pub fn factors(program: &Program, meter: &Meter) -> Vec<Factor> {
    let mut out = Vec::new();
    for link in &meter.after_squarer {
        match link {
            Link::IntegratorGain(g) => out.push(Factor {
                what: format!("meter integrator inverts, input gain {g}"),
                value: -1.0 / g,
            }),
            Link::Pot { name, setting } => out.push(Factor {
                what: format!(
                    "pot {name} at {} between squarer and meter",
                    show(*setting, Quantity::Pot)
                ),
                value: 1.0 / setting,
            }),
            Link::Inverter(name) => out.push(Factor {
                what: format!("inverter {name} between squarer and meter"),
                value: -1.0,
            }),
            Link::Squarer { .. } => {}
        }
    }
    if let Link::Squarer { name, reference } = &meter.squarer {
        out.push(Factor {
            what: format!("squarer {name} gives e²/{reference}"),
            value: *reference,
        });
    }
    for link in &meter.before_squarer {
        if let Link::Pot { name, setting } = link {
            out.push(Factor {
                what: format!(
                    "pot {name} at {} before the squarer (squared)",
                    show(*setting, Quantity::Pot)
                ),
                value: 1.0 / (setting * setting),
            });
        }
    }
    let var = &program.variables[meter.variable];
    out.push(Factor {
        what: format!(
            "scale factor {} {} on {} (squared)",
            var.volts_per_unit,
            units::volts_per(&var.unit),
            var.name
        ),
        value: 1.0 / (var.volts_per_unit * var.volts_per_unit),
    });
    let t = &program.time;
    out.push(Factor {
        what: format!(
            "time scale: 1 macsec = {} {}",
            t.problem_per_macsec, t.problem_unit
        ),
        value: t.problem_per_macsec,
    });
    out
}

/// The unit of a meter's `∫ y² dt`: the variable's unit squared times
/// the problem-time unit (`g²·airsec`, `(rad/s)²·s`).
pub fn result_unit(program: &Program, meter: &Meter) -> String {
    let unit = &program.variables[meter.variable].unit;
    units::unit(&[(unit, 2), (&program.time.problem_unit, 1)])
}

fn reading(program: &Program, meter: &Meter, volts: f64) -> Reading {
    let factors = factors(program, meter);
    let var = &program.variables[meter.variable];
    let product: f64 = factors.iter().map(|f| f.value).product();
    let unit = &var.unit;
    let result_unit = result_unit(program, meter);
    // The operator reads the voltmeter to its resolution.
    let volts = program.profile.read_meter(volts);
    Reading {
        meter: meter.name.clone(),
        volts,
        variable: var.name.clone(),
        unit: unit.clone(),
        integral_square: product.is_finite().then_some(volts * product),
        result_unit,
        factors,
    }
}

/// The paper's machine reading of each meter, `∫ e² dτ` in V²·macsec, from
/// the physical integral squares: `e = s·y` and `dt = (dt/dτ) dτ`.
pub fn machine_readings(program: &Program, integral_squares: &[f64]) -> Vec<f64> {
    program
        .meters
        .iter()
        .zip(integral_squares)
        .map(|(m, y2)| {
            let s = program.variables[m.variable].volts_per_unit;
            y2 * s * s / program.time.problem_per_macsec
        })
        .collect()
}

/// A criterion's value: weighted sum of the meters.
#[derive(Debug, Clone, PartialEq)]
pub struct CriterionValue {
    /// Name (`R`).
    pub name: String,
    /// From the machine readings `∫ e² dτ` (the paper's R); NaN when a
    /// weighted meter has no reading.
    pub machine: f64,
    /// From the physical mean squares (`r`, time scale kept); NaN when a
    /// weighted meter has no reading.
    pub physical: f64,
}

/// The sheet's criteria (McClean Eqs. 3.9, 4.6) from the machine readings
/// and the physical integral squares of the meters.
pub fn criteria(
    program: &Compiled,
    machine: &[f64],
    integral_squares: &[f64],
) -> Vec<CriterionValue> {
    let pick = |weights: &std::collections::BTreeMap<String, f64>, values: &[f64]| -> f64 {
        weights
            .iter()
            .map(|(meter, w)| {
                program
                    .meters
                    .iter()
                    .position(|m| &m.name == meter)
                    .map_or(f64::NAN, |i| w * values[i])
            })
            .sum::<f64>()
    };
    // NaN, never ±inf, stands for "no reading" (a weighted meter without one).
    let no_inf = |v: f64| if v.is_finite() { v } else { f64::NAN };
    program
        .setup
        .criteria
        .iter()
        .map(|c| CriterionValue {
            name: c.name.clone(),
            machine: no_inf(pick(&c.machine_weights, machine)),
            physical: no_inf(pick(&c.physical_weights, integral_squares)),
        })
        .collect()
}

/// Each declared variable's value at τ = 0+ (the initial response to a
/// gust step, McClean Eqs. 3.13–3.14): `(name, unit, value)`.
pub fn initial_values(program: &Program) -> Vec<(String, String, f64)> {
    let volts = program.outputs_at(&program.ic);
    program
        .variables
        .iter()
        .map(|v| {
            (
                v.name.clone(),
                v.unit.clone(),
                volts[v.at] / v.volts_per_unit,
            )
        })
        .collect()
}
