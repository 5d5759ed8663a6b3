//! The inverting summer: output `−(g₁e₁ + g₂e₂ + …)`, solved with the rest
//! of the linear network at compile time.

use serde::Deserialize;

use super::{Behaviour, Complaint, Kind, Machine, SheetContext, SheetLine, Shape, Symbol, SymbolContext};
use crate::machine::program::Scaling;

/// The doc line of the kind.
pub const DOC: &str = "inverting summer −(g₁e₁ + g₂e₂ + …); jacks in1…";

/// `Summer(name: "S1", inputs: [1, 1, 10])`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Summer {
    /// Panel name.
    pub name: String,
    /// Gain of each input jack, 1 or 10.
    pub inputs: Vec<u32>,
}

impl Kind for Summer {
    fn name(&self) -> &str {
        &self.name
    }

    fn label(&self) -> &'static str {
        "summer"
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

    fn check(&self, _reference: f64) -> Vec<Complaint> {
        super::check_gains(self.label(), &self.name, &self.inputs)
    }

    fn compile(&self, machine: &Machine) -> Behaviour {
        let gains: Vec<f64> = self.inputs.iter().map(|&g| f64::from(g)).collect();
        let factor = machine.profile.summer_factor(&gains);
        Behaviour::Linear {
            coefs: gains.iter().map(|g| -g * factor).collect(),
            offset: super::drawn_offset(machine),
        }
    }

    fn scaling(&self) -> Scaling {
        // The gains are patched: every input carries the output's factor.
        Scaling::Shared((0..self.inputs.len()).collect())
    }

    fn sheet_line(&self, sheet: &SheetContext) -> SheetLine {
        SheetLine::Amplifier(format!(
            "  {:<8} summer      {:<17} {}",
            self.name,
            "",
            super::gain_list(&self.name, &self.inputs, sheet)
        ))
    }

    fn symbol(&self, _context: &SymbolContext) -> Symbol {
        Symbol::new(Shape::Summer, super::symbol::gain_marks(&self.inputs), "")
    }
}
