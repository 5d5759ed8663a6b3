//! The sign changer: a summer with one gain-1 jack, output `−e`.

use serde::Deserialize;

use super::{Behaviour, Kind, Machine, SheetContext, SheetLine, Shape, Symbol, SymbolContext};
use crate::machine::program::{Link, Scaling};

/// The doc line of the kind.
pub const DOC: &str = "sign changer −e; jack in";

/// `Inverter(name: "N1")`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Inverter {
    /// Panel name.
    pub name: String,
}

impl Kind for Inverter {
    fn name(&self) -> &str {
        &self.name
    }

    fn label(&self) -> &'static str {
        "inverter"
    }

    fn jacks(&self) -> Vec<String> {
        vec!["in".into()]
    }

    fn is_algebraic(&self) -> bool {
        true
    }

    fn is_amplifier(&self) -> bool {
        true
    }

    fn compile(&self, machine: &Machine) -> Behaviour {
        Behaviour::Linear {
            coefs: vec![-machine.profile.summer_factor(&[1.0])],
            offset: super::drawn_offset(machine),
        }
    }

    fn link(&self, _machine: &Machine) -> Option<Link> {
        Some(Link::Inverter(self.name.clone()))
    }

    fn scaling(&self) -> Scaling {
        Scaling::Shared(vec![0])
    }

    fn sheet_line(&self, sheet: &SheetContext) -> SheetLine {
        SheetLine::Amplifier(format!(
            "  {:<8} inverter    {:<17} in ×1 ← {}",
            self.name,
            "",
            (sheet.source)(&format!("{}.in", self.name))
        ))
    }

    fn symbol(&self, _context: &SymbolContext) -> Symbol {
        Symbol::new(Shape::Inverter, vec!["1".into()], "")
    }
}
