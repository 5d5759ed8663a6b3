//! How a kind is drawn on a patch diagram (`anacomp diagram`), in the
//! notation of the analogue-computing texts and of McClean's Figs. 6–9:
//! the shape of its symbol, the mark written at each input jack (the
//! patched gain, 1 or 10, of an amplifier's input; `ic`; `ctl`) and the
//! setting written beside it (a pot's dial, an integrator's IC, a
//! limiter's bounds). Each kind gives its own in its file
//! ([`super::Kind::symbol`]); drawing the shapes and laying the board out
//! is `present::diagram`'s, which never asks which kind a component is.

use crate::machine::number::{Quantity, show};

/// The symbol a component is drawn as. Every symbol has its inputs on its
/// left and its one output on its right (sources have no inputs).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Shape {
    /// An inverting summer: a triangle pointing the way the signal goes.
    Summer,
    /// A sign changer: a small triangle with one gain-1 input.
    Inverter,
    /// An inverting integrator: a triangle behind a block, its feedback
    /// capacitor drawn over it.
    Integrator,
    /// A high-gain amplifier whose feedback is patched outside it: a
    /// triangle marked ∞.
    OpenAmplifier,
    /// A coefficient potentiometer: a circle with its wiper.
    Pot,
    /// A squarer: a box marked x².
    Squarer,
    /// A multiplier: a box marked ×.
    Multiplier,
    /// A diode-bound summer: a triangle with the bound characteristic.
    Limiter,
    /// A diode function generator: a box with a broken line, f(x).
    FunctionGenerator,
    /// A comparator and its switch: a box with a changeover contact
    /// (`relay`: a relay's coil drawn too).
    Switch {
        /// Whether the contact is a relay's.
        relay: bool,
    },
    /// A reference supply: a terminal marked with its polarity.
    Reference {
        /// Whether it is the positive supply.
        positive: bool,
    },
    /// The panel's 0 V jack: the ground sign.
    Ground,
    /// A ramp source: a box with a ramp.
    TimeBase,
    /// A noise generator: a box with a random wave.
    Noise,
}

/// What the drawing needs of one component: its shape, a mark per input
/// jack (in the order of [`super::Kind::jacks`]) and its setting.
#[derive(Debug, Clone, PartialEq)]
pub struct Symbol {
    /// The shape.
    pub shape: Shape,
    /// The text at each input jack: an amplifier input's gain (`1`, `10`),
    /// `ic`, `ctl`, or empty where the jack needs none.
    pub marks: Vec<String>,
    /// The setting written beside the symbol, empty if it has none.
    pub setting: String,
}

impl Symbol {
    /// A symbol with its marks and setting.
    pub fn new(shape: Shape, marks: Vec<String>, setting: impl Into<String>) -> Self {
        Self {
            shape,
            marks,
            setting: setting.into(),
        }
    }
}

/// What a kind knows when it is drawn.
#[derive(Debug, Clone, Copy)]
pub struct SymbolContext {
    /// Reference voltage.
    pub reference: f64,
    /// This component's pot setting in force (board, sheet, parameters,
    /// `--pot`), if it is a pot and has one.
    pub setting: Option<f64>,
}

/// The marks of amplifier inputs with these gains.
pub fn gain_marks(gains: &[u32]) -> Vec<String> {
    gains.iter().map(u32::to_string).collect()
}

/// A pot's dial setting as the sheet prints it (`0.0901`), or `NOT SET`.
pub fn dial(setting: Option<f64>) -> String {
    setting.map_or("NOT SET".to_string(), |v| show(v, Quantity::Pot))
}
