//! The time base: a ramp `rate · max(0, τ − start)` volts, machine time `τ`
//! in macsecs. On the 1960 machine this is an integrator fed from the
//! reference through a pot, its input switched in at `start`; so, like that
//! integrator, it **overloads** once the ramp passes `±reference` (at
//! `τ = start + reference / |rate|`), and a run that uses it must end, or
//! the ramp be bound by a limiter downstream, before its readings matter
//! past that point. A limiter after it gives a ramp to a held maximum (a
//! ramp gust); two time bases with opposite rates, one started later, give
//! a ramp that stops.
//!
//! It is evaluated at each RK4 stage's own time (`Clock::time`), so the
//! steps see the true ramp, not a staircase: integrating it alone is exact
//! (on a function of time alone RK4 is Simpson's rule), and a system it
//! drives carries only RK4's usual error, except in the step that contains
//! `start`, where the ramp has its corner.

use std::sync::Arc;

use serde::Deserialize;

use super::{Behaviour, Complaint, Kind, Machine, SheetContext, SheetLine, Shape, Symbol, SymbolContext};
use crate::machine::program::{Clock, Instruction, Op, Scaling};

/// The doc line of the kind.
pub const DOC: &str = "time base: ramp rate·max(0, τ − start) volts, rate in V per macsec, start in macsecs; overloads past ±reference; no jacks";

/// `TimeBase(name: "T", rate: 1.0, start: 0.0)`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TimeBase {
    /// Panel name.
    pub name: String,
    /// Slope of the ramp, volts per macsec (negative for a falling ramp).
    pub rate: f64,
    /// Machine time at which the ramp leaves 0 V, macsecs (default 0).
    #[serde(default)]
    pub start: f64,
}

/// `rate · max(0, τ − start)`.
#[derive(Debug, Clone, Copy)]
struct Ramp {
    rate: f64,
    start: f64,
}

impl Op for Ramp {
    fn name(&self) -> &'static str {
        "ramp"
    }

    #[inline]
    fn eval(&self, _inputs: &[f64], clock: Clock) -> f64 {
        self.rate * (clock.time - self.start).max(0.0)
    }

    /// No inputs, so no slopes.
    fn slopes(&self, _inputs: &[f64], _slopes: &mut [f64]) {}

    fn depends_on_time(&self) -> bool {
        true
    }

    fn instruction(&self) -> Option<Instruction> {
        Some(Instruction::Ramp {
            rate: self.rate,
            start: self.start,
        })
    }
}

impl Kind for TimeBase {
    fn name(&self) -> &str {
        &self.name
    }

    fn label(&self) -> &'static str {
        "time base"
    }

    fn jacks(&self) -> Vec<String> {
        Vec::new()
    }

    /// True: its output is a term of the basis that the elements it feeds
    /// read at once, so the compiler must order it before them (with no
    /// inputs it can be in no loop).
    fn is_algebraic(&self) -> bool {
        true
    }

    fn is_amplifier(&self) -> bool {
        true
    }

    fn check(&self, _reference: f64) -> Vec<Complaint> {
        let mut out = Vec::new();
        if !self.rate.is_finite() {
            out.push(Complaint::new(
                format!(
                    "ramp rate {} V per macsec is not finite",
                    crate::machine::number::number(self.rate)
                ),
                "give the slope in volts per macsec, e.g. rate: 1.0",
            ));
        }
        if !self.start.is_finite() {
            out.push(Complaint::new(
                format!(
                    "ramp start {} macsecs is not finite",
                    crate::machine::number::number(self.start)
                ),
                "give the machine time at which the ramp starts, e.g. start: 0.0",
            ));
        }
        out
    }

    fn compile(&self, _machine: &Machine) -> Behaviour {
        Behaviour::Nonlinear {
            op: Arc::new(Ramp {
                rate: self.rate,
                start: self.start,
            }),
            inputs: Vec::new(),
        }
    }

    fn scaling(&self) -> Scaling {
        // The rate is volts per macsec on the board.
        Scaling::Fixed
    }

    fn sheet_line(&self, sheet: &SheetContext) -> SheetLine {
        let number = crate::machine::number::number;
        let from = format!("from τ = {}", number(self.start));
        SheetLine::Amplifier(format!(
            "  {:<8} time base   {from:<17} no inputs  (out = {} V/macsec · max(0, τ − {}); overloads at ±{} V)",
            self.name,
            number(self.rate),
            number(self.start),
            number(sheet.reference)
        ))
    }

    fn symbol(&self, _context: &SymbolContext) -> Symbol {
        Symbol::new(
            Shape::TimeBase,
            Vec::new(),
            format!("{} V/macsec from τ = {}", self.rate, self.start),
        )
    }
}
