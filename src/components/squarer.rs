//! The quarter-square squarer: output `e² / reference` (never negative).
//! A meter is a squarer feeding an integrator; the bookkeeping undoes the
//! `1/reference`.

use std::sync::Arc;

use serde::Deserialize;

use super::{Behaviour, Kind, Machine, SheetContext, SheetLine};
use crate::program::{Clock, Link, Op, Product};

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
        Behaviour::Nonlinear {
            op: Arc::new(Square {
                reference: machine.reference,
            }),
            inputs: vec![vec![(0, 1.0)]],
        }
    }

    fn link(&self, machine: &Machine) -> Option<Link> {
        Some(Link::Squarer {
            name: self.name.clone(),
            reference: machine.reference,
        })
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
}
