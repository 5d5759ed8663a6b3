//! The ± reference supply: a constant `±reference` volts, for initial
//! conditions and constant inputs. Not an amplifier.

use serde::Deserialize;

use super::{Behaviour, Kind, Machine, SheetContext, SheetLine, Shape, Symbol, SymbolContext};
use crate::machine::program::Scaling;

/// The doc line of the kind.
pub const DOC: &str = "reference supply ±reference volts; no jacks";

/// `Reference(name: "REF+", polarity: Plus)`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Reference {
    /// Panel name.
    pub name: String,
    /// Which rail.
    pub polarity: Polarity,
}

/// Rail of a reference supply.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
pub enum Polarity {
    /// `+reference` volts.
    Plus,
    /// `-reference` volts.
    Minus,
}

impl Kind for Reference {
    fn name(&self) -> &str {
        &self.name
    }

    fn label(&self) -> &'static str {
        "reference"
    }

    fn jacks(&self) -> Vec<String> {
        Vec::new()
    }

    fn is_algebraic(&self) -> bool {
        false
    }

    fn is_amplifier(&self) -> bool {
        false
    }

    fn compile(&self, machine: &Machine) -> Behaviour {
        Behaviour::Constant(match self.polarity {
            Polarity::Plus => machine.reference,
            Polarity::Minus => -machine.reference,
        })
    }

    fn scaling(&self) -> Scaling {
        Scaling::Fixed
    }

    fn sheet_line(&self, sheet: &SheetContext) -> SheetLine {
        let sign = match self.polarity {
            Polarity::Plus => "+",
            Polarity::Minus => "−",
        };
        SheetLine::Source(format!("{} = {sign}{} V", self.name, sheet.reference))
    }

    fn symbol(&self, context: &SymbolContext) -> Symbol {
        let positive = self.polarity == Polarity::Plus;
        let sign = if positive { "+" } else { "−" };
        let setting = format!("{sign}{} V", context.reference);
        Symbol::new(Shape::Reference { positive }, Vec::new(), setting)
    }
}
