//! The multiplier: output `e₁·e₂ / reference`, as the 1960 machines built
//! it, either of quarter squares (`((e₁+e₂)² − (e₁−e₂)²) / 4·reference`,
//! two squarers and a summer) or as a servo multiplier (a servo sets the
//! wipers of ganged pots from `e₁`; each pot passes `e₁/reference` of its
//! input). Both realise the same ideal law here; `realisation` records
//! which one the operator patched, for the setting sheet.

use std::sync::Arc;

use serde::Deserialize;

use super::{Behaviour, Kind, Machine, SheetContext, SheetLine, Shape, Symbol, SymbolContext};
use crate::machine::program::{Clock, Instruction, Op, Product, Scaling};

/// The doc line of the kind.
pub const DOC: &str = "multiplier e₁·e₂/reference (quarter-square or servo); jacks in1, in2";

/// `Multiplier(name: "MUL", realisation: QuarterSquare)`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Multiplier {
    /// Panel name.
    pub name: String,
    /// How the unit is built (default: quarter-square).
    #[serde(default)]
    pub realisation: Realisation,
}

/// How a multiplier is built.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
pub enum Realisation {
    /// Two squarers on `e₁ ± e₂` and a summer.
    #[default]
    QuarterSquare,
    /// A servo driving ganged pots.
    Servo,
}

/// `e₁·e₂ / reference`.
#[derive(Debug, Clone, Copy)]
struct Multiply {
    reference: f64,
}

impl Op for Multiply {
    fn name(&self) -> &'static str {
        "multiply"
    }

    #[inline]
    fn eval(&self, inputs: &[f64], _clock: Clock) -> f64 {
        inputs[0] * inputs[1] / self.reference
    }

    fn slopes(&self, inputs: &[f64], slopes: &mut [f64]) {
        slopes[0] = inputs[1] / self.reference;
        slopes[1] = inputs[0] / self.reference;
    }

    fn product(&self) -> Option<Product> {
        Some(Product {
            a: 0,
            b: 1,
            scale: 1.0 / self.reference,
        })
    }

    fn instruction(&self) -> Option<Instruction> {
        Some(Instruction::Product {
            a: 0,
            b: 1,
            divisor: self.reference,
        })
    }
}

impl Kind for Multiplier {
    fn name(&self) -> &str {
        &self.name
    }

    fn label(&self) -> &'static str {
        "multiplier"
    }

    fn jacks(&self) -> Vec<String> {
        super::numbered_jacks(2)
    }

    fn is_algebraic(&self) -> bool {
        true
    }

    fn is_amplifier(&self) -> bool {
        true
    }

    fn compile(&self, machine: &Machine) -> Behaviour {
        Behaviour::Nonlinear {
            op: Arc::new(Multiply {
                reference: machine.reference,
            }),
            inputs: vec![vec![(0, 1.0)], vec![(1, 1.0)]],
        }
    }

    fn scaling(&self) -> Scaling {
        // e₁e₂/reference: the product of the inputs' factors.
        Scaling::Product(vec![0, 1])
    }

    fn sheet_line(&self, sheet: &SheetContext) -> SheetLine {
        let built = match self.realisation {
            Realisation::QuarterSquare => "quarter-square",
            Realisation::Servo => "servo",
        };
        SheetLine::Amplifier(format!(
            "  {:<8} multiplier  {:<17} in1 ← {}; in2 ← {}  (out = e₁·e₂/{}, {built})",
            self.name,
            "",
            (sheet.source)(&format!("{}.in1", self.name)),
            (sheet.source)(&format!("{}.in2", self.name)),
            sheet.reference
        ))
    }

    fn symbol(&self, _context: &SymbolContext) -> Symbol {
        let built = match self.realisation {
            Realisation::QuarterSquare => "quarter-square",
            Realisation::Servo => "servo",
        };
        Symbol::new(Shape::Multiplier, vec![String::new(), String::new()], built)
    }
}
