//! The inverting integrator: output `−∫(g₁e₁ + g₂e₂ + …) dτ + IC`, the
//! machine's only element with a state. Modes IC/OP/HOLD act on it.

use serde::Deserialize;

use super::{Behaviour, Complaint, InitialCondition, Kind, Machine, SheetContext, SheetLine, Shape, Symbol, SymbolContext};
use crate::machine::number::number;
use crate::machine::program::Scaling;

/// The doc line of the kind.
pub const DOC: &str =
    "inverting integrator −∫(g₁e₁ + g₂e₂ + …) dτ; jacks in1…, and ic when the IC is wired";

/// `Integrator(name: "I1", inputs: [1, 10], ic: Volts(5.0))`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Integrator {
    /// Panel name.
    pub name: String,
    /// Gain of each input jack, 1 or 10.
    pub inputs: Vec<u32>,
    /// Initial condition (default: 0 V).
    #[serde(default)]
    pub ic: IcSpec,
}

/// An integrator's initial condition.
#[derive(Debug, Clone, Copy, PartialEq, Default, Deserialize)]
pub enum IcSpec {
    /// Output held at 0 V in IC mode.
    #[default]
    Zero,
    /// Output held at this many volts in IC mode.
    Volts(f64),
    /// Output held at minus the voltage patched into jack `NAME.ic` (as on
    /// the real machine's IC network, which inverts). The jack must be fed
    /// from the reference through pots.
    Wired,
}

impl Kind for Integrator {
    fn name(&self) -> &str {
        &self.name
    }

    fn label(&self) -> &'static str {
        "integrator"
    }

    fn jacks(&self) -> Vec<String> {
        let mut j = super::numbered_jacks(self.inputs.len());
        if self.ic == IcSpec::Wired {
            j.push("ic".into());
        }
        j
    }

    fn is_algebraic(&self) -> bool {
        false
    }

    fn is_amplifier(&self) -> bool {
        true
    }

    fn gains(&self) -> &[u32] {
        &self.inputs
    }

    fn check(&self, reference: f64) -> Vec<Complaint> {
        // An IC in volts is checked here; a wired IC is known only once
        // compiled, and checked then.
        let mut complaints = super::check_gains(self.label(), &self.name, &self.inputs);
        // (A reference that is not a number is the machine section's problem.)
        if let IcSpec::Volts(v) = self.ic
            && !(v.is_finite() && (v.abs() <= reference || !reference.is_finite()))
        {
            complaints.push(Complaint::new(
                format!(
                    "initial condition {} V is beyond the ±{} V reference",
                    number(v),
                    number(reference)
                ),
                "rescale the variable so its IC fits the machine",
            ));
        }
        complaints
    }

    fn compile(&self, machine: &Machine) -> Behaviour {
        let gains: Vec<f64> = self.inputs.iter().map(|&g| f64::from(g)).collect();
        let profile = machine.profile;
        Behaviour::Integrator {
            leak: profile.integrator_leak.unwrap_or(0.0),
            drift: profile
                .integrator_drift
                .map_or(0.0, |d| d * profile.draw(machine.index, 1)),
            rates: gains.iter().map(|g| -g).collect(),
            ic: match self.ic {
                IcSpec::Zero => InitialCondition::Volts(0.0),
                IcSpec::Volts(v) => InitialCondition::Volts(v),
                IcSpec::Wired => InitialCondition::Jack(self.inputs.len()),
            },
            gains,
        }
    }

    fn scaling(&self) -> Scaling {
        // An IC in volts is written on the board, out of a sheet's reach;
        // a wired IC comes through a pot, which scales.
        match self.ic {
            IcSpec::Volts(v) if v != 0.0 => Scaling::Fixed,
            _ => Scaling::Shared((0..self.jacks().len()).collect()),
        }
    }

    fn sheet_line(&self, sheet: &SheetContext) -> SheetLine {
        let name = &self.name;
        let ic_text = match self.ic {
            IcSpec::Zero => "0 V".to_string(),
            IcSpec::Volts(v) => format!("{} V", number(v)),
            IcSpec::Wired => format!("−(ic ← {})", (sheet.source)(&format!("{name}.ic"))),
        };
        SheetLine::Amplifier(format!(
            "  {name:<8} integrator  IC {ic_text:<14} {}",
            super::gain_list(name, &self.inputs, sheet)
        ))
    }

    fn symbol(&self, _context: &SymbolContext) -> Symbol {
        let mut marks = super::symbol::gain_marks(&self.inputs);
        let ic = match self.ic {
            IcSpec::Zero => "IC 0 V".to_string(),
            IcSpec::Volts(v) => format!("IC {} V", crate::machine::number::exact(v)),
            IcSpec::Wired => {
                marks.push("ic".into());
                "IC −(ic)".to_string()
            }
        };
        Symbol::new(Shape::Integrator, marks, ic)
    }
}
