//! The diode function generator (DFG): a piecewise-linear `y = f(x)` from a
//! table of breakpoints, as the 1960 machines set it up. Each breakpoint
//! was a biased diode (its bias pot set the x at which it starts to
//! conduct) and each segment's slope a pot in that diode's path; the unit's
//! output amplifier summed the segments. The table in the board is what the
//! operator set, volts in and volts out, the output amplifier's sign
//! included.
//!
//! **Between breakpoints** the output is the chord, and **at a breakpoint**
//! it is the table's `y` exactly. **Beyond the end breakpoints** the end
//! segments continue with their slopes (linear extrapolation): on the real
//! unit the last diode on each side stays conducting, so nothing holds the
//! output. Its output amplifier overloads past `±reference` like any other.
//!
//! **Breakpoints inside an RK4 step.** The op is piecewise ([`Op::piece`]:
//! the segment), so the stage-wise stepper
//! ([`crate::machine::engine::stage_wise`]) holds each segment's line for a
//! whole step and bisects for the instant the input reaches a breakpoint:
//! a board with a function generator in its dynamics keeps RK4's fourth
//! order.

use std::sync::Arc;

use serde::Deserialize;

use crate::machine::number::number;

use crate::machine::limits::{MAX_BREAKPOINTS, MAX_PROBLEMS_LISTED};

use super::{Behaviour, Complaint, Kind, Machine, SheetContext, SheetLine, Shape, Symbol, SymbolContext};
use crate::machine::program::{Clock, Instruction, Op, Scaling};

/// The doc line of the kind.
pub const DOC: &str = "diode function generator: piecewise-linear y = f(x) through (x, y) breakpoints in volts, end segments extrapolated; jack in";

/// `FunctionGenerator(name: "DFG", breakpoints: [(-100.0, 100.0), (0.0, 0.0), (100.0, 100.0)])`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FunctionGenerator {
    /// Panel name.
    pub name: String,
    /// The `(x, y)` breakpoints in volts: at least two, `x` strictly
    /// increasing, every value finite and within ±reference.
    pub breakpoints: Vec<(f64, f64)>,
}

/// The piecewise-linear table, with each segment's slope worked out once
/// (the inner loop does no division): the function generator's whole law,
/// which the stage-wise tape evaluates too ([`Instruction::Table`]).
#[derive(Debug, Clone, PartialEq)]
pub struct Table {
    /// Breakpoint inputs, strictly increasing.
    xs: Vec<f64>,
    /// Breakpoint outputs.
    ys: Vec<f64>,
    /// Slope of segment `k`, between breakpoints `k` and `k + 1`.
    slopes: Vec<f64>,
}

impl Table {
    /// The breakpoint the value at `x` is measured from, and the segment
    /// whose slope applies: the segment starting at the last breakpoint at
    /// or below `x`; at or beyond the last breakpoint, the last segment
    /// measured from that breakpoint. So the output at every breakpoint is
    /// its `y` exactly.
    #[inline]
    fn segment(&self, x: f64) -> (usize, usize) {
        let last = self.xs.len() - 1;
        let k = self.xs[1..].partition_point(|&b| b <= x);
        if k == last { (last, last - 1) } else { (k, k) }
    }

    /// The output at `x`: on piece `piece` (the line from that breakpoint,
    /// continued past its neighbours) if held, else on the segment `x`
    /// lies in. Held on the piece `x` lies in, the two are bit for bit one.
    #[inline]
    pub fn value(&self, x: f64, piece: Option<u32>) -> f64 {
        let (at, seg) = match piece {
            Some(p) => (p as usize, (p as usize).min(self.slopes.len() - 1)),
            None => self.segment(x),
        };
        self.ys[at] + (x - self.xs[at]) * self.slopes[seg]
    }
}

impl Op for Table {
    fn name(&self) -> &'static str {
        "function"
    }

    #[inline]
    fn eval(&self, inputs: &[f64], _clock: Clock) -> f64 {
        self.value(inputs[0], None)
    }

    fn piecewise(&self) -> bool {
        true
    }

    /// The breakpoint the output is measured from ([`Table::segment`]), so
    /// `eval_on` of this piece is `eval` bit for bit.
    fn piece(&self, inputs: &[f64], _was: u32) -> u32 {
        self.segment(inputs[0]).0 as u32
    }

    /// The line from breakpoint `piece` (that segment's; from the last
    /// breakpoint, the last segment's), continued past its breakpoints.
    #[inline]
    fn eval_on(&self, inputs: &[f64], piece: u32, _clock: Clock) -> f64 {
        self.value(inputs[0], Some(piece))
    }

    /// The local segment's slope; at a breakpoint, the segment to its right
    /// (at or beyond the last breakpoint, the last segment's).
    fn slopes(&self, inputs: &[f64], slopes: &mut [f64]) {
        slopes[0] = self.slopes[self.segment(inputs[0]).1];
    }

    fn instruction(&self) -> Option<Instruction> {
        Some(Instruction::Table(Arc::new(self.clone())))
    }
}

impl FunctionGenerator {
    /// Each breakpoint that is not finite or lies beyond the reference;
    /// past the first [`MAX_PROBLEMS_LISTED`] of a table the rest are
    /// counted in one complaint (a table of 1000 NaNs is one mistake).
    fn point_complaints(&self, reference: f64, table_hint: &str) -> Vec<Complaint> {
        let points = &self.breakpoints;
        let mut out = Vec::new();
        let bad = |&(x, y): &(f64, f64)| {
            !(x.is_finite() && y.is_finite()) || x.abs() > reference || y.abs() > reference
        };
        let unlisted = points.iter().filter(|p| bad(p)).count().saturating_sub(MAX_PROBLEMS_LISTED);
        let listed = points
            .iter()
            .enumerate()
            .filter(|(_, p)| bad(p))
            .take(MAX_PROBLEMS_LISTED);
        for (k, &(x, y)) in listed {
            if !(x.is_finite() && y.is_finite()) {
                out.push(Complaint::new(
                    format!(
                        "breakpoint {} ({}, {}) is not finite",
                        k + 1,
                        number(x),
                        number(y)
                    ),
                    table_hint,
                ));
            } else if x.abs() > reference || y.abs() > reference {
                out.push(Complaint::new(
                    format!(
                        "breakpoint {} ({}, {}) is beyond the ±{} V reference",
                        k + 1,
                        number(x),
                        number(y),
                        number(reference)
                    ),
                    "rescale the table (or the variables) so every breakpoint fits the machine",
                ));
            }
        }
        if unlisted > 0 {
            out.push(Complaint::new(
                format!(
                    "{unlisted} more breakpoints of `{}` are not finite or beyond the reference",
                    self.name
                ),
                table_hint,
            ));
        }
        out
    }

    /// Each breakpoint whose x does not exceed the one before; past the
    /// first [`MAX_PROBLEMS_LISTED`] the rest counted in one complaint.
    fn order_complaints(&self) -> Vec<Complaint> {
        let points = &self.breakpoints;
        let mut out = Vec::new();
        let backwards = |(_, pair): &(usize, &[(f64, f64)])| {
            let (a, b) = (pair[0].0, pair[1].0);
            a.is_finite() && b.is_finite() && b <= a
        };
        let order_hint =
            "list the breakpoints from the most negative x to the most positive, each x once";
        let unordered = (points.windows(2).enumerate())
            .filter(backwards)
            .count()
            .saturating_sub(MAX_PROBLEMS_LISTED);
        for (k, pair) in (points.windows(2).enumerate())
            .filter(backwards)
            .take(MAX_PROBLEMS_LISTED)
        {
            let (a, b) = (pair[0].0, pair[1].0);
            out.push(Complaint::new(
                format!(
                    "breakpoints are not in increasing x: point {} (x = {}) does not exceed point {} (x = {})",
                    k + 2,
                    number(b),
                    k + 1,
                    number(a)
                ),
                order_hint,
            ));
        }
        if unordered > 0 {
            out.push(Complaint::new(
                format!("{unordered} more breakpoints of `{}` are out of order", self.name),
                order_hint,
            ));
        }
        out
    }
}

impl Kind for FunctionGenerator {
    fn name(&self) -> &str {
        &self.name
    }

    fn label(&self) -> &'static str {
        "function generator"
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

    fn check(&self, reference: f64) -> Vec<Complaint> {
        let points = &self.breakpoints;
        let table_hint = "list (x, y) breakpoints in volts, x increasing, e.g. breakpoints: [(-100.0, -50.0), (0.0, 0.0), (100.0, 50.0)]";
        let mut out = Vec::new();
        if points.len() > MAX_BREAKPOINTS {
            // Not checked point by point: the count is the problem.
            out.push(Complaint::new(
                format!(
                    "function generator `{}` has {} breakpoints, more than the {MAX_BREAKPOINTS} a table may have",
                    self.name,
                    points.len()
                ),
                "fit the function with fewer segments (the 1960 units had ten to twenty)",
            ));
            return out;
        }
        if points.len() < 2 {
            out.push(Complaint::new(
                format!(
                    "function generator `{}` has {} breakpoint{}; a table needs at least 2",
                    self.name,
                    points.len(),
                    if points.len() == 1 { "" } else { "s" }
                ),
                table_hint,
            ));
        }
        out.extend(self.point_complaints(reference, table_hint));
        out.extend(self.order_complaints());
        out
    }

    fn compile(&self, _machine: &Machine) -> Behaviour {
        let xs: Vec<f64> = self.breakpoints.iter().map(|p| p.0).collect();
        let ys: Vec<f64> = self.breakpoints.iter().map(|p| p.1).collect();
        let slopes = self
            .breakpoints
            .windows(2)
            .map(|w| (w[1].1 - w[0].1) / (w[1].0 - w[0].0))
            .collect();
        Behaviour::Nonlinear {
            op: Arc::new(Table { xs, ys, slopes }),
            inputs: vec![vec![(0, 1.0)]],
        }
    }

    fn scaling(&self) -> Scaling {
        // The breakpoints are volts on the board, out of a sheet's reach.
        Scaling::Fixed
    }

    fn sheet_line(&self, sheet: &SheetContext) -> SheetLine {
        let points = format!("{} breakpoints", self.breakpoints.len());
        let table: Vec<String> = self
            .breakpoints
            .iter()
            .map(|(x, y)| format!("({}, {})", number(*x), number(*y)))
            .collect();
        SheetLine::Amplifier(format!(
            "  {:<8} function    {points:<17} in ← {}  (y = f(x) through {})",
            self.name,
            (sheet.source)(&format!("{}.in", self.name)),
            table.join(" ")
        ))
    }

    fn symbol(&self, _context: &SymbolContext) -> Symbol {
        let n = self.breakpoints.len();
        Symbol::new(
            Shape::FunctionGenerator,
            vec![String::new()],
            format!("{n} breakpoint{}", if n == 1 { "" } else { "s" }),
        )
    }
}
