//! The limiter: an inverting summer `−(g₁e₁ + g₂e₂ + …)` whose output is
//! bound by diodes at set voltages, as the 1960 machines did it (two biased
//! diodes in the amplifier's feedback path, the bias voltages taken from the
//! reference through pots). Between the bounds it is an ordinary summer; at
//! a bound a diode conducts and the output stays there however far the
//! inputs go. The bounds are ideal: sharp corners, no diode drop, no
//! rounding. The corners are located inside an RK4 step: the op is
//! piecewise ([`Op::piece`]: below, between, above), so the stage-wise
//! stepper ([`crate::machine::engine::stage_wise`]) holds it on one piece
//! for a step and bisects for the instant its input reaches a bound, and a
//! board through a limiter keeps RK4's fourth order.
//!
//! Being bound inside `±reference`, a limiter's output cannot overload; its
//! inputs can (they are other amplifiers, watched as usual).

use std::sync::Arc;

use serde::Deserialize;

use crate::machine::number::number;
use super::{Behaviour, Complaint, Kind, Machine, SheetContext, SheetLine, Shape, Symbol, SymbolContext};
use crate::machine::program::{Clock, Instruction, Op, Scaling};

/// The doc line of the kind.
pub const DOC: &str =
    "limiter: inverting summer −(g₁e₁ + g₂e₂ + …) clamped to [lower, upper] volts; jacks in1…";

/// `Limiter(name: "L", inputs: [1], lower: -50.0, upper: 50.0)`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Limiter {
    /// Panel name.
    pub name: String,
    /// Gain of each input jack, 1 or 10.
    pub inputs: Vec<u32>,
    /// Lower bound of the output, volts (below `upper`, within ±reference).
    pub lower: f64,
    /// Upper bound of the output, volts (above `lower`, within ±reference).
    pub upper: f64,
}

/// `u` clamped to `[lower, upper]`.
#[derive(Debug, Clone, Copy)]
struct Clamp {
    lower: f64,
    upper: f64,
}

impl Op for Clamp {
    fn name(&self) -> &'static str {
        "limit"
    }

    #[inline]
    fn eval(&self, inputs: &[f64], _clock: Clock) -> f64 {
        // `clamp` passes a NaN on (the divergence watch must see it); the
        // checks guarantee lower < upper, both finite.
        inputs[0].clamp(self.lower, self.upper)
    }

    fn piecewise(&self) -> bool {
        true
    }

    /// 0 below the lower bound, 1 between the bounds (included), 2 above
    /// the upper bound: the corners are located inside a step.
    fn piece(&self, inputs: &[f64], _was: u32) -> u32 {
        let u = inputs[0];
        if u < self.lower {
            0
        } else if u > self.upper {
            2
        } else {
            1
        }
    }

    #[inline]
    fn eval_on(&self, inputs: &[f64], piece: u32, _clock: Clock) -> f64 {
        match piece {
            0 => self.lower,
            1 => inputs[0],
            _ => self.upper,
        }
    }

    fn instruction(&self) -> Option<Instruction> {
        Some(Instruction::Clamp {
            lower: self.lower,
            upper: self.upper,
        })
    }

    /// 1 between the bounds (the bounds included: a diode conducts only
    /// past them), 0 beyond.
    fn slopes(&self, inputs: &[f64], slopes: &mut [f64]) {
        let u = inputs[0];
        slopes[0] = if (self.lower..=self.upper).contains(&u) {
            1.0
        } else {
            0.0
        };
    }
}

impl Kind for Limiter {
    fn name(&self) -> &str {
        &self.name
    }

    fn label(&self) -> &'static str {
        "limiter"
    }

    fn jacks(&self) -> Vec<String> {
        super::numbered_jacks(self.inputs.len())
    }

    fn is_algebraic(&self) -> bool {
        true
    }

    fn is_amplifier(&self) -> bool {
        true
    }

    fn gains(&self) -> &[u32] {
        &self.inputs
    }

    fn check(&self, reference: f64) -> Vec<Complaint> {
        let mut out = super::check_gains(self.label(), &self.name, &self.inputs);
        let (lower, upper) = (self.lower, self.upper);
        let (lo, hi, r) = (number(lower), number(upper), number(reference));
        if !(lower.is_finite() && upper.is_finite()) {
            out.push(Complaint::new(
                format!("limits {lo} V and {hi} V must be finite numbers of volts"),
                "give both bounds in volts, e.g. lower: -50.0, upper: 50.0",
            ));
            return out;
        }
        if lower >= upper {
            out.push(Complaint::new(
                format!("lower limit {lo} V is not below upper limit {hi} V"),
                "set lower < upper, e.g. lower: -50.0, upper: 50.0",
            ));
        }
        for (which, v) in [("lower", lower), ("upper", upper)] {
            if v.abs() > reference {
                out.push(Complaint::new(
                    format!(
                        "{which} limit {} V is beyond the ±{r} V reference",
                        number(v)
                    ),
                    "a diode bound is set from the reference through a pot: keep it within ±reference",
                ));
            }
        }
        out
    }

    fn compile(&self, machine: &Machine) -> Behaviour {
        let gains: Vec<f64> = self.inputs.iter().map(|&g| f64::from(g)).collect();
        let factor = machine.profile.summer_factor(&gains);
        Behaviour::Nonlinear {
            op: Arc::new(Clamp {
                lower: self.lower,
                upper: self.upper,
            }),
            inputs: vec![
                gains
                    .iter()
                    .enumerate()
                    .map(|(j, g)| (j, -g * factor))
                    .collect(),
            ],
        }
    }

    fn scaling(&self) -> Scaling {
        // The bounds are volts on the board, out of a sheet's reach.
        Scaling::Fixed
    }

    fn sheet_line(&self, sheet: &SheetContext) -> SheetLine {
        let bounds = format!("bound {}…{} V", number(self.lower), number(self.upper));
        SheetLine::Amplifier(format!(
            "  {:<8} limiter     {bounds:<17} {}",
            self.name,
            super::gain_list(&self.name, &self.inputs, sheet)
        ))
    }

    fn symbol(&self, _context: &SymbolContext) -> Symbol {
        Symbol::new(
            Shape::Limiter,
            super::symbol::gain_marks(&self.inputs),
            format!("{}…{} V", self.lower, self.upper),
        )
    }
}
