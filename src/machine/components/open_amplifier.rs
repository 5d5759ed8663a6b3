//! The high-gain (open) amplifier: an amplifier patched with no feedback
//! element of its own, whose output is whatever makes the weighted sum of
//! its inputs zero. On the 1960 machine it is a summing amplifier with its
//! feedback resistor removed: its output is `−A·Σ gᵢeᵢ` with a gain `A` of
//! 10⁴–10⁸, so while it is not saturated the sum is held at (nearly) 0.
//! With a multiplier, a squarer or a function generator of its own output
//! wired back to one of its inputs it divides, takes a square root or
//! inverts the function. The emulator takes `A → ∞`: it solves the loop
//! `Σ gᵢeᵢ(y) = 0` for the output `y` by Newton's method at every filling
//! of the basis ([`crate::machine::program::OpenLoop`]).

use std::sync::Arc;

use serde::Deserialize;

use super::{Behaviour, Complaint, Kind, Machine, SheetContext, SheetLine, Shape, Symbol, SymbolContext};
use crate::machine::program::{Clock, Op, Scaling};

/// The doc line of the kind.
pub const DOC: &str = "open (high-gain) amplifier: output y making g₁e₁ + g₂e₂ + … = 0; jacks in1…";

/// `OpenAmplifier(name: "DIV", inputs: [1, 1], start: 10.0)`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OpenAmplifier {
    /// Panel name.
    pub name: String,
    /// Gain of each input jack, 1 or 10.
    pub inputs: Vec<u32>,
    /// The output, volts, that the solution starts from where the machine
    /// has no earlier value of it (default 0): it chooses the root of a loop
    /// with several (a square-rooter's sign), as the stable one does on a
    /// real machine.
    #[serde(default)]
    pub start: f64,
}

/// The output of an open amplifier: not a function of its input but the
/// value that makes it (the sum `Σ gᵢeᵢ`) zero, found by the program's
/// Newton iteration; `eval` is never asked for it.
#[derive(Debug, Clone, Copy)]
struct OpenSum {
    start: f64,
}

impl Op for OpenSum {
    fn name(&self) -> &'static str {
        "open amplifier"
    }

    fn eval(&self, _inputs: &[f64], _clock: Clock) -> f64 {
        // The program solves the loop instead (Program::fill_basis).
        f64::NAN
    }

    fn slopes(&self, _inputs: &[f64], slopes: &mut [f64]) {
        // Linearised by the implicit function theorem in
        // Program::basis_jacobian, not through this input.
        slopes.iter_mut().for_each(|s| *s = 0.0);
    }

    fn open_start(&self) -> Option<f64> {
        Some(self.start)
    }
}

impl Kind for OpenAmplifier {
    fn name(&self) -> &str {
        &self.name
    }

    fn label(&self) -> &'static str {
        "open amplifier"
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

    fn is_open(&self) -> bool {
        true
    }

    fn gains(&self) -> &[u32] {
        &self.inputs
    }

    fn check(&self, reference: f64) -> Vec<Complaint> {
        let mut out = super::check_gains(self.label(), &self.name, &self.inputs);
        if !(self.start.is_finite() && self.start.abs() <= reference) {
            out.push(Complaint::new(
                format!(
                    "start {} V is not a voltage within the ±{} V reference",
                    crate::machine::diagnostics::number(self.start),
                    crate::machine::diagnostics::number(reference)
                ),
                "give the output the loop should start from, e.g. start: 10.0",
            ));
        }
        out
    }

    fn compile(&self, _machine: &Machine) -> Behaviour {
        Behaviour::Nonlinear {
            op: Arc::new(OpenSum { start: self.start }),
            // One input: the sum Σ gᵢ·eᵢ that the output holds at 0.
            inputs: vec![
                self.inputs
                    .iter()
                    .enumerate()
                    .map(|(j, &g)| (j, f64::from(g)))
                    .collect(),
            ],
        }
    }

    fn scaling(&self) -> Scaling {
        // Its output is set by its loop, not by a gain: held at factor 1.
        Scaling::Fixed
    }

    fn sheet_line(&self, sheet: &SheetContext) -> SheetLine {
        SheetLine::Amplifier(format!(
            "  {:<8} open amp    {:<17} {}  (out makes Σ gᵢeᵢ = 0)",
            self.name,
            "",
            super::gain_list(&self.name, &self.inputs, sheet)
        ))
    }

    fn symbol(&self, _context: &SymbolContext) -> Symbol {
        Symbol::new(Shape::OpenAmplifier, super::symbol::gain_marks(&self.inputs), "")
    }
}
