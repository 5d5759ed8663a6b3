//! Ground: the patch panel's 0 V jack, for an input that must be wired but
//! should carry nothing (a switch position that passes 0 V, an unused
//! summer input, the IC jack of an integrator that starts at 0). On the
//! 1960 panel it is the computing ground bus; patching an input to it is
//! the same as leaving a pot at 0, without the pot. Not an amplifier.

use serde::Deserialize;

use super::{Behaviour, Kind, Machine, SheetContext, SheetLine, Shape, Symbol, SymbolContext};
use crate::machine::program::Scaling;

/// The doc line of the kind.
pub const DOC: &str = "ground: 0 V; no jacks";

/// `Ground(name: "GND")`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Ground {
    /// Panel name.
    pub name: String,
}

impl Kind for Ground {
    fn name(&self) -> &str {
        &self.name
    }

    fn label(&self) -> &'static str {
        "ground"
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

    fn compile(&self, _machine: &Machine) -> Behaviour {
        Behaviour::Constant(0.0)
    }

    fn scaling(&self) -> Scaling {
        // 0 V is 0 V at any scale: the output ties nothing.
        Scaling::Shared(Vec::new())
    }

    fn sheet_line(&self, _sheet: &SheetContext) -> SheetLine {
        SheetLine::Source(format!("{} = 0 V (ground)", self.name))
    }

    fn symbol(&self, _context: &SymbolContext) -> Symbol {
        Symbol::new(Shape::Ground, Vec::new(), "0 V")
    }
}
