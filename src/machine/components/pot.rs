//! The coefficient potentiometer: output `k · e` with `0 ≤ k ≤ 1` from the
//! pot sheet. Not an amplifier; the compiler resolves its setting from the
//! board, the sheet, the parameters and `--pot` (`compiler::settings`).

use crate::machine::number::{Quantity, show};
use serde::Deserialize;

use super::{Behaviour, Kind, Machine, SheetContext, SheetLine, Shape, Symbol, SymbolContext};
use crate::machine::program::{Link, Scaling};

/// The doc line of the kind.
pub const DOC: &str = "coefficient potentiometer k·e, 0 ≤ k ≤ 1 from the pot sheet; jack in";

/// `Pot(name: "P1")`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Pot {
    /// Panel name.
    pub name: String,
}

impl Kind for Pot {
    fn name(&self) -> &str {
        &self.name
    }

    fn label(&self) -> &'static str {
        "pot"
    }

    fn jacks(&self) -> Vec<String> {
        vec!["in".into()]
    }

    fn is_algebraic(&self) -> bool {
        true
    }

    fn is_amplifier(&self) -> bool {
        false
    }

    fn compile(&self, machine: &Machine) -> Behaviour {
        let setting = machine.setting.unwrap_or(0.0);
        Behaviour::Linear {
            coefs: vec![machine.profile.delivered(setting, machine.load)],
            offset: 0.0,
        }
    }

    fn link(&self, machine: &Machine) -> Option<Link> {
        Some(Link::Pot {
            name: self.name.clone(),
            setting: machine.setting.unwrap_or(0.0),
        })
    }

    fn scaling(&self) -> Scaling {
        Scaling::Adjustable
    }

    fn sheet_line(&self, sheet: &SheetContext) -> SheetLine {
        let setting = sheet
            .setting
            .map_or("  NOT SET".to_string(), |(v, o)| format!("{}  ({o})", show(*v, Quantity::Pot)));
        SheetLine::Pot(format!(
            "  {:<8} {setting:<28} in ← {}",
            self.name,
            (sheet.source)(&format!("{}.in", self.name))
        ))
    }

    fn symbol(&self, context: &SymbolContext) -> Symbol {
        Symbol::new(Shape::Pot, vec![String::new()], super::symbol::dial(context.setting))
    }
}
