//! The quarter-square squarer: output `e² / reference` (never negative);
//! with the machine profile's `squarer_segments`, the diode-segment
//! approximation of that law.
//! A meter is a squarer feeding an integrator; the bookkeeping undoes the
//! `1/reference`.

use std::sync::Arc;

use serde::Deserialize;

use super::{Behaviour, Kind, Machine, SheetContext, SheetLine, Shape, Symbol, SymbolContext};
use crate::machine::program::{Clock, Instruction, Link, Op, Product, Scaling};

/// The doc line of the kind.
pub const DOC: &str = "quarter-square squarer e²/reference; jack in";

/// `Squarer(name: "SQ")`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Squarer {
    /// Panel name.
    pub name: String,
}

/// `e² / reference`.
#[derive(Debug, Clone, Copy)]
struct Square {
    reference: f64,
}

impl Op for Square {
    fn name(&self) -> &'static str {
        "square"
    }

    #[inline]
    fn eval(&self, inputs: &[f64], _clock: Clock) -> f64 {
        inputs[0] * inputs[0] / self.reference
    }

    fn slopes(&self, inputs: &[f64], slopes: &mut [f64]) {
        slopes[0] = 2.0 * inputs[0] / self.reference;
    }

    fn product(&self) -> Option<Product> {
        Some(Product {
            a: 0,
            b: 0,
            scale: 1.0 / self.reference,
        })
    }

    fn instruction(&self) -> Option<Instruction> {
        Some(Instruction::Product {
            a: 0,
            b: 0,
            divisor: self.reference,
        })
    }
}

/// The quarter-square law as the diodes build it: `|e|²/reference` by
/// chords between `segments + 1` breakpoints evenly spaced over
/// 0…reference (the last chord extended beyond), so the error is at most
/// `(reference/segments)²/(4·reference)` volts, at the chords' midpoints.
#[derive(Debug, Clone, Copy)]
struct SegmentedSquare {
    reference: f64,
    /// Breakpoint spacing, volts.
    width: f64,
    /// Last segment's index.
    last: f64,
}

impl SegmentedSquare {
    /// The chord's segment index and slope at `|e|`.
    #[inline]
    fn segment(&self, a: f64) -> (f64, f64) {
        let i = (a / self.width).floor().clamp(0.0, self.last);
        // Chord from (iw)² to ((i+1)w)², over the reference.
        (i, (2.0 * i + 1.0) * self.width / self.reference)
    }
}

impl Op for SegmentedSquare {
    fn name(&self) -> &'static str {
        "square (diode segments)"
    }

    #[inline]
    fn eval(&self, inputs: &[f64], _clock: Clock) -> f64 {
        let a = inputs[0].abs();
        let (i, slope) = self.segment(a);
        let x0 = i * self.width;
        x0 * x0 / self.reference + slope * (a - x0)
    }

    fn slopes(&self, inputs: &[f64], slopes: &mut [f64]) {
        let (_, slope) = self.segment(inputs[0].abs());
        slopes[0] = slope * inputs[0].signum();
    }
}

impl Kind for Squarer {
    fn name(&self) -> &str {
        &self.name
    }

    fn label(&self) -> &'static str {
        "squarer"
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
        let reference = machine.reference;
        let op: Arc<dyn Op> = match machine.profile.squarer_segments {
            None => Arc::new(Square { reference }),
            Some(n) => Arc::new(SegmentedSquare {
                reference,
                width: reference / f64::from(n),
                last: f64::from(n) - 1.0,
            }),
        };
        Behaviour::Nonlinear {
            op,
            inputs: vec![vec![(0, 1.0)]],
        }
    }

    fn link(&self, machine: &Machine) -> Option<Link> {
        Some(Link::Squarer {
            name: self.name.clone(),
            reference: machine.reference,
        })
    }

    fn scaling(&self) -> Scaling {
        // e²/reference: the input's factor squared.
        Scaling::Product(vec![0, 0])
    }

    fn sheet_line(&self, sheet: &SheetContext) -> SheetLine {
        SheetLine::Amplifier(format!(
            "  {:<8} squarer     {:<17} in ← {}  (out = e²/{})",
            self.name,
            "",
            (sheet.source)(&format!("{}.in", self.name)),
            sheet.reference
        ))
    }

    fn symbol(&self, _context: &SymbolContext) -> Symbol {
        Symbol::new(Shape::Squarer, vec![String::new()], "")
    }
}
