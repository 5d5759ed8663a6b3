//! The machine's component kinds: one file per kind, each holding the
//! kind's whole behaviour — its patchboard syntax (the serde struct), its
//! jacks, its own checks, how it compiles into rows and terms, how its
//! nonlinear operation (if any) is evaluated, how it shows on the setting
//! sheet, and its doc line.
//!
//! **Adding a kind** is one new file here that defines a struct
//! implementing [`Kind`], plus one line in the `registry!` list below; see
//! ARCHITECTURE.md, "Adding a component".

use std::sync::Arc;

use serde::Deserialize;

use crate::machine::profile::Profile;
use crate::machine::program::{Link, Op, Scaling};

/// What the compiler asks of every component kind.
pub trait Kind {
    /// The component's panel name.
    fn name(&self) -> &str;
    /// What an operator calls this kind ("integrator").
    fn label(&self) -> &'static str;
    /// Its input jacks, in order (`in1`, `in2`, `ic`, …).
    fn jacks(&self) -> Vec<String>;
    /// Whether its output follows its inputs at once (summers, pots,
    /// squarers…), so a loop through it with no integrator is algebraic.
    fn is_algebraic(&self) -> bool;
    /// Whether its output is an amplifier that can overload.
    fn is_amplifier(&self) -> bool;
    /// The jacks its output follows only through memory (a comparator
    /// with hysteresis: its control moves a latched position), so a loop
    /// through them is no algebraic loop; empty for most kinds.
    fn latched_jacks(&self) -> Vec<usize> {
        Vec::new()
    }
    /// Whether it is an open (high-gain) amplifier: its output is solved
    /// for, so a loop back into its jacks is its feedback, not an algebraic
    /// loop to refuse; false for most kinds.
    fn is_open(&self) -> bool {
        false
    }
    /// The patched gain of each numbered input jack (`in1`, `in2`, …), for
    /// amplifiers whose inputs have gains 1 or 10; empty otherwise.
    fn gains(&self) -> &[u32] {
        &[]
    }
    /// What is wrong with the component as written, if anything.
    fn check(&self, reference: f64) -> Vec<Complaint> {
        let _ = reference;
        Vec::new()
    }
    /// How it computes, given the machine it is patched on.
    fn compile(&self, machine: &Machine) -> Behaviour;
    /// What a meter chain through it contributes (pots, inverters, the
    /// squarer); `None` ends the chain.
    fn link(&self, machine: &Machine) -> Option<Link> {
        let _ = machine;
        None
    }
    /// Its line on the operator's setting sheet.
    fn sheet_line(&self, sheet: &SheetContext) -> SheetLine;
    /// How its output scales when the operator rescales amplitudes (the
    /// rescaling study): which jacks share its factor, whether a setting
    /// takes up the ratio, or whether the board fixes it.
    fn scaling(&self) -> Scaling;

    // --- The patch diagram (`anacomp diagram`) ---
    /// How it is drawn on a patch diagram: shape, input marks, setting.
    fn symbol(&self, context: &SymbolContext) -> Symbol;
}

pub mod symbol;
pub use symbol::{Shape, Symbol, SymbolContext};

/// A problem with one component as written.
#[derive(Debug, Clone, PartialEq)]
pub struct Complaint {
    /// What is wrong.
    pub message: String,
    /// What to do.
    pub hint: String,
}

impl Complaint {
    /// A complaint with its hint.
    pub fn new(message: impl Into<String>, hint: impl Into<String>) -> Self {
        Self {
            message: message.into(),
            hint: hint.into(),
        }
    }
}

/// What a component knows of the machine when it compiles.
#[derive(Debug, Clone, Copy)]
pub struct Machine<'a> {
    /// Reference voltage.
    pub reference: f64,
    /// This component's pot setting, if it is a pot and has one.
    pub setting: Option<f64>,
    /// The imperfections in force (ideal by default).
    pub profile: &'a Profile,
    /// The component's place on the panel (for drawn offsets and drifts).
    pub index: usize,
    /// For a pot: its resistance over that of the inputs it feeds
    /// ([`Profile::load_of`]); 0 unloaded.
    pub load: f64,
    /// For a noise generator reseeded by `--seed`: its new seed.
    pub seed: Option<u64>,
}

/// How a component computes, in terms of its jacks (by index).
#[derive(Debug, Clone)]
pub enum Behaviour {
    /// An integrator: `d out / dτ = Σ rate_j · in_j`, from an initial
    /// condition.
    Integrator {
        /// Coefficient of each input jack (the inversion included).
        rates: Vec<f64>,
        /// Its initial condition.
        ic: InitialCondition,
        /// Gain of each input jack as patched (for meter chains).
        gains: Vec<f64>,
        /// Leak: `− leak · out` joins the rate (0 ideal).
        leak: f64,
        /// Drift: a constant rate, volts per macsec (0 ideal).
        drift: f64,
    },
    /// A linear algebraic element: `out = Σ coef_j · in_j + offset`,
    /// solved with the rest of the network (loops included).
    Linear {
        /// Coefficient of each input jack.
        coefs: Vec<f64>,
        /// Output offset, volts (0 ideal).
        offset: f64,
    },
    /// A constant voltage.
    Constant(f64),
    /// A new basis term: `out = op(u₁, u₂, …)` with each `u_k = Σ c · in_j`.
    Nonlinear {
        /// The operation.
        op: Arc<dyn Op>,
        /// For each op input: `(jack, coefficient)` pairs.
        inputs: Vec<Vec<(usize, f64)>>,
    },
}

/// An integrator's initial condition.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum InitialCondition {
    /// This many volts.
    Volts(f64),
    /// Minus the (constant) voltage on this jack.
    Jack(usize),
}

/// What the setting sheet needs to print one component.
pub struct SheetContext<'a> {
    /// What feeds a jack of this component (`"X + Y"`, or `OPEN`).
    pub source: &'a dyn Fn(&str) -> String,
    /// The pot's setting and where it came from, if it is a pot and set.
    pub setting: Option<&'a (f64, String)>,
    /// Reference voltage.
    pub reference: f64,
}

/// One component's entry on the setting sheet.
#[derive(Debug, Clone, PartialEq)]
pub enum SheetLine {
    /// A line in the AMPLIFIERS section (amplifiers and computing units).
    Amplifier(String),
    /// A line in the POTS section.
    Pot(String),
    /// An entry of the SOURCES line.
    Source(String),
}

/// `in1 ×g ← source; …` for jacks `in1…` with gains.
pub(crate) fn gain_list(name: &str, gains: &[u32], sheet: &SheetContext) -> String {
    gains
        .iter()
        .enumerate()
        .map(|(j, g)| {
            format!(
                "in{} ×{g} ← {}",
                j + 1,
                (sheet.source)(&format!("{name}.in{}", j + 1))
            )
        })
        .collect::<Vec<_>>()
        .join("; ")
}

/// Gains an operator can patch on an amplifier input.
pub const ALLOWED_GAINS: [u32; 2] = [1, 10];

/// Complaints about an amplifier's list of input gains.
pub(crate) fn check_gains(label: &str, name: &str, gains: &[u32]) -> Vec<Complaint> {
    let mut out = Vec::new();
    if gains.is_empty() {
        out.push(Complaint::new(
            format!("{label} `{name}` has no inputs"),
            "list at least one input gain, e.g. inputs: [1]",
        ));
    }
    for (j, g) in gains.iter().enumerate() {
        if !ALLOWED_GAINS.contains(g) {
            out.push(Complaint::new(
                format!(
                    "input in{} has gain {g}; the machine's inputs have gain 1 or 10",
                    j + 1
                ),
                "realise other coefficients as a pot (0…1) feeding a gain-1 or gain-10 input",
            ));
        }
    }
    out
}

/// A summer's output offset drawn from the profile (0 V ideal).
pub(crate) fn drawn_offset(machine: &Machine) -> f64 {
    machine
        .profile
        .amplifier_offset
        .map_or(0.0, |o| o * machine.profile.draw(machine.index, 2))
}

/// `in1 … inN`.
pub(crate) fn numbered_jacks(n: usize) -> Vec<String> {
    (1..=n).map(|k| format!("in{k}")).collect()
}

macro_rules! registry {
    ($($(#[$doc:meta])* $variant:ident => $module:ident,)*) => {
        $(pub mod $module;)*

        /// One component on the patch panel, as written in the board file.
        #[derive(Debug, Clone, Deserialize)]
        #[serde(deny_unknown_fields)]
        pub enum ComponentSpec {
            $($(#[$doc])* $variant($module::$variant),)*
        }

        impl ComponentSpec {
            /// The component's kind descriptor.
            pub fn kind(&self) -> &dyn Kind {
                match self {
                    $(Self::$variant(c) => c,)*
                }
            }
        }

        /// Every kind: its name in the board file and its doc line.
        pub const KINDS: &[(&str, &str)] = &[$((stringify!($variant), $module::DOC),)*];
    };
}

registry! {
    /// Inverting integrator.
    Integrator => integrator,
    /// Inverting summer.
    Summer => summer,
    /// Sign changer.
    Inverter => inverter,
    /// Coefficient potentiometer.
    Pot => pot,
    /// Quarter-square squarer.
    Squarer => squarer,
    /// Reference supply.
    Reference => reference,
    /// Ground (0 V).
    Ground => ground,
    /// Multiplier.
    Multiplier => multiplier,
    /// Diode-bound summer.
    Limiter => limiter,
    /// Diode function generator.
    FunctionGenerator => function_generator,
    /// Time base (ramp source).
    TimeBase => time_base,
    /// Comparator and switch (electronic or relay).
    Switch => switch,
    /// Noise generator.
    Noise => noise,
    /// High-gain (open) amplifier.
    OpenAmplifier => open_amplifier,
}

impl ComponentSpec {
    /// The component's panel name.
    pub fn name(&self) -> &str {
        self.kind().name()
    }

    /// What an operator calls this kind of component.
    pub fn label(&self) -> &'static str {
        self.kind().label()
    }

    /// The component as a pot, if it is one.
    pub fn as_pot(&self) -> Option<&pot::Pot> {
        match self {
            Self::Pot(p) => Some(p),
            _ => None,
        }
    }

    /// The component as an integrator, if it is one.
    pub fn as_integrator(&self) -> Option<&integrator::Integrator> {
        match self {
            Self::Integrator(i) => Some(i),
            _ => None,
        }
    }

    /// Whether the component is a noise generator (reseeded by `--seed`).
    pub fn is_noise(&self) -> bool {
        matches!(self, Self::Noise(_))
    }

    /// Whether the component is an integrator (a state of the machine).
    pub fn is_integrator(&self) -> bool {
        matches!(self, Self::Integrator(_))
    }

    /// Repatches input `input` (0-based) of a kind with input gains
    /// ([`Kind::gains`]: a summer, an integrator, a limiter, an open
    /// amplifier) to the gain `gain`; false if it has no such input.
    pub fn set_input_gain(&mut self, input: usize, gain: u32) -> bool {
        let inputs = match self {
            Self::Summer(s) => &mut s.inputs,
            Self::Integrator(i) => &mut i.inputs,
            Self::Limiter(l) => &mut l.inputs,
            Self::OpenAmplifier(o) => &mut o.inputs,
            _ => return false,
        };
        inputs.get_mut(input).map(|g| *g = gain).is_some()
    }
}
