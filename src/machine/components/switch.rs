//! The comparator and its switch: output `e₁` while the control voltage
//! `c ≥ 0`, else `e₂`. On the 1960 machines a comparator amplifier sensed
//! the sign of `c` (its input summed with a bias) and drove either an
//! electronic (diode) switch or a relay whose changeover contact passed one
//! of two voltages on. Both realise the same ideal law here; `realisation`
//! records which one the operator patched, for the setting sheet. The
//! relay's few milliseconds of operate time and any comparator hysteresis
//! are not modelled: the switch changes over exactly when `c` crosses 0.
//!
//! A switch passes a voltage on (it is not an amplifier and cannot
//! overload) and follows its inputs at once (it is algebraic, so a loop
//! from its output back to any of its jacks needs an integrator in it).
//!
//! **The switching instant inside an RK4 step.** The output jumps when `c`
//! changes sign, so the derivatives it feeds do too, and an RK4 step across
//! the jump would lose its order (its stages would mix both positions).
//! The op is piecewise ([`Op::piece`]: which input it passes), and the
//! stage-wise stepper ([`crate::machine::engine::stage_wise`]) holds every switch in
//! its position at the step start for all four stages, checks the control's
//! sign at the step end, and if it has changed, bisects the step for the
//! crossing (to 2⁻⁴⁰ of the step), ends the step's first piece there,
//! changes over, and integrates the rest of the step in the new position.
//! Each piece is smooth, so RK4 keeps its fourth order across switchings; a
//! board such as `x'' = −A·sign(x)`, whose pieces are parabolas, is
//! integrated exactly to rounding. A control that crosses 0 and back
//! within one step is not seen. When both positions drive the control back
//! to 0 (a relay holding its own loop at the switching point), the ideal
//! relay would chatter infinitely fast: the stepper then slides along
//! `ctl = 0`, averaging the two positions by the time fractions that keep
//! the control there (Filippov's rule), rather than chattering by a step.
//! A switch in the dynamics also keeps the board off the folded fast path
//! and out of the linear analysis.

use std::sync::Arc;

use serde::Deserialize;

use super::{Behaviour, Kind, Machine, SheetContext, SheetLine};
use crate::machine::program::{Clock, Op, Scaling};

/// The doc line of the kind.
pub const DOC: &str = "comparator and switch (electronic or relay): e₁ if ctl ≥ 0, else e₂; jacks in1, in2, ctl";

/// `Switch(name: "SW", realisation: Relay)`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Switch {
    /// Panel name.
    pub name: String,
    /// How the unit is built (default: electronic switch).
    #[serde(default)]
    pub realisation: Realisation,
}

/// How a comparator's switch is built.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
pub enum Realisation {
    /// A diode switch driven by the comparator amplifier.
    #[default]
    Electronic,
    /// A relay with a changeover contact, driven by the comparator.
    Relay,
}

/// Jack index of the control input.
const CONTROL: usize = 2;

/// `e₁` if `c ≥ 0`, else `e₂`.
#[derive(Debug, Clone, Copy)]
struct Select;

impl Op for Select {
    fn name(&self) -> &'static str {
        "switch"
    }

    #[inline]
    fn eval(&self, inputs: &[f64], _clock: Clock) -> f64 {
        if inputs[CONTROL] >= 0.0 {
            inputs[0]
        } else {
            inputs[1]
        }
    }

    fn slopes(&self, inputs: &[f64], slopes: &mut [f64]) {
        let upper = inputs[CONTROL] >= 0.0;
        slopes[0] = if upper { 1.0 } else { 0.0 };
        slopes[1] = if upper { 0.0 } else { 1.0 };
        slopes[CONTROL] = 0.0;
    }

    fn piecewise(&self) -> bool {
        true
    }

    /// 0 (passing `e₁`) while `c ≥ 0`, else 1 (passing `e₂`).
    fn piece(&self, inputs: &[f64], _was: u32) -> u32 {
        if inputs[CONTROL] >= 0.0 { 0 } else { 1 }
    }

    #[inline]
    fn eval_on(&self, inputs: &[f64], piece: u32, _clock: Clock) -> f64 {
        if piece == 0 { inputs[0] } else { inputs[1] }
    }

    fn switches_on(&self) -> Option<usize> {
        Some(CONTROL)
    }
}

impl Kind for Switch {
    fn name(&self) -> &str {
        &self.name
    }

    fn label(&self) -> &'static str {
        "switch"
    }

    fn jacks(&self) -> Vec<String> {
        vec!["in1".into(), "in2".into(), "ctl".into()]
    }

    fn is_algebraic(&self) -> bool {
        true
    }

    fn is_amplifier(&self) -> bool {
        false
    }

    fn compile(&self, _machine: &Machine) -> Behaviour {
        Behaviour::Nonlinear {
            op: Arc::new(Select),
            inputs: vec![vec![(0, 1.0)], vec![(1, 1.0)], vec![(CONTROL, 1.0)]],
        }
    }

    fn scaling(&self) -> Scaling {
        // The output is one of the signal inputs; the control counts only
        // by its sign.
        Scaling::Shared(vec![0, 1])
    }

    fn sheet_line(&self, sheet: &SheetContext) -> SheetLine {
        let built = match self.realisation {
            Realisation::Electronic => "electronic switch",
            Realisation::Relay => "relay",
        };
        let jack = |j: &str| (sheet.source)(&format!("{}.{j}", self.name));
        SheetLine::Amplifier(format!(
            "  {:<8} switch      {:<17} in1 ← {}; in2 ← {}; ctl ← {}  (out = in1 if ctl ≥ 0, else in2; {built})",
            self.name,
            "",
            jack("in1"),
            jack("in2"),
            jack("ctl"),
        ))
    }
}
