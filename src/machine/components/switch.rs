//! The comparator and its switch: output `e₁` while the control voltage
//! `c ≥ 0`, else `e₂`. On the 1960 machines a comparator amplifier sensed
//! the sign of `c` (its input summed with a bias) and drove either an
//! electronic (diode) switch or a relay whose changeover contact passed one
//! of two voltages on. Both realise the same ideal law here; `realisation`
//! records which one the operator patched, for the setting sheet. The
//! relay's few milliseconds of operate time are not modelled.
//!
//! **Hysteresis.** A comparator may have a dead band `d` volts wide
//! (`dead_band`, default 0): it changes over to `e₂` when `c` falls below
//! `−d/2` and back to `e₁` when `c` reaches `+d/2`, and between the
//! thresholds it stays where it is, so its position is memory (the op is
//! latched, [`Op::latched`]). Its output then depends on `c` only through
//! that memory, so the switch may drive its own control (a Schmitt
//! trigger, a relay oscillator fed back from its own contact): a loop
//! through `ctl` is no algebraic loop. At τ = 0 it rests at `e₁` and
//! changes over at once if `c` is below `−d/2` there.
//!
//! A switch passes a voltage on (it is not an amplifier and cannot
//! overload) and follows its inputs at once (it is algebraic, so a loop
//! from its output back to any of its jacks needs an integrator in it,
//! but for the control of a comparator with a dead band).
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

use super::{Behaviour, Complaint, Kind, Machine, SheetContext, SheetLine, Shape, Symbol, SymbolContext};
use crate::machine::program::{Clock, Instruction, Op, Scaling};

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
    /// The comparator's dead band, volts (default 0: no hysteresis). With
    /// a band `d` the switch changes over to `in2` when `ctl` falls below
    /// `−d/2`, and back to `in1` when `ctl` reaches `+d/2`; in between it
    /// stays where it is.
    #[serde(default)]
    pub dead_band: f64,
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

/// `e₁` if `c ≥ 0`, else `e₂`; with a dead band, `e₁` from when `c`
/// reaches `+band/2` until it falls below `−band/2`.
#[derive(Debug, Clone, Copy)]
struct Select {
    /// Half the dead band, volts (0: no hysteresis).
    half_band: f64,
}

impl Op for Select {
    fn name(&self) -> &'static str {
        "switch"
    }

    /// Without memory of its position: by the sign of `c`.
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

    /// 0 (passing `e₁`) or 1 (passing `e₂`): without a band 0 while
    /// `c ≥ 0`; with one, 0 is left when `c < −band/2` and 1 when
    /// `c ≥ +band/2`.
    fn piece(&self, inputs: &[f64], was: u32) -> u32 {
        let c = inputs[CONTROL];
        let threshold = if was == 0 {
            -self.half_band
        } else {
            self.half_band
        };
        if c >= threshold { 0 } else { 1 }
    }

    #[inline]
    fn eval_on(&self, inputs: &[f64], piece: u32, _clock: Clock) -> f64 {
        if piece == 0 { inputs[0] } else { inputs[1] }
    }

    fn latched(&self) -> bool {
        self.half_band > 0.0
    }

    fn switches_on(&self) -> Option<usize> {
        // With hysteresis it never chatters, so it never slides.
        (self.half_band == 0.0).then_some(CONTROL)
    }

    fn instruction(&self) -> Option<Instruction> {
        Some(Instruction::Select {
            half_band: self.half_band,
        })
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

    fn check(&self, reference: f64) -> Vec<Complaint> {
        let band = self.dead_band;
        if band.is_finite() && (0.0..=2.0 * reference).contains(&band) {
            return Vec::new();
        }
        vec![Complaint::new(
            format!(
                "dead band {} V must be a finite number of volts from 0 to 2 × reference ({} V)",
                crate::machine::number::number(band),
                crate::machine::number::number(2.0 * reference)
            ),
            "give the comparator's dead band in volts, e.g. dead_band: 10.0 (thresholds ±5 V), or leave it out for none",
        )]
    }

    fn latched_jacks(&self) -> Vec<usize> {
        // With hysteresis the control moves the position only past a
        // threshold, from where it is: a loop through it is no algebraic one.
        if self.dead_band > 0.0 {
            vec![CONTROL]
        } else {
            Vec::new()
        }
    }

    fn compile(&self, _machine: &Machine) -> Behaviour {
        Behaviour::Nonlinear {
            op: Arc::new(Select {
                half_band: 0.5 * self.dead_band,
            }),
            inputs: vec![vec![(0, 1.0)], vec![(1, 1.0)], vec![(CONTROL, 1.0)]],
        }
    }

    fn scaling(&self) -> Scaling {
        // The output is one of the signal inputs; the control counts only
        // by its sign.
        Scaling::Shared(vec![0, 1])
    }

    fn sheet_line(&self, sheet: &SheetContext) -> SheetLine {
        let mut built = match self.realisation {
            Realisation::Electronic => "electronic switch",
            Realisation::Relay => "relay",
        }
        .to_string();
        if self.dead_band > 0.0 {
            let half = 0.5 * self.dead_band;
            built.push_str(&format!(
                "; dead band {} V: to in2 below −{} V, to in1 at +{} V",
                crate::machine::number::number(self.dead_band),
                crate::machine::number::number(half),
                crate::machine::number::number(half)
            ));
        }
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

    fn symbol(&self, _context: &SymbolContext) -> Symbol {
        let relay = self.realisation == Realisation::Relay;
        let mut setting = if relay { "relay" } else { "electronic" }.to_string();
        if self.dead_band > 0.0 {
            setting.push_str(&format!(", band {} V", self.dead_band));
        }
        let marks = vec!["1".into(), "2".into(), "ctl".into()];
        Symbol::new(Shape::Switch { relay }, marks, setting)
    }
}
