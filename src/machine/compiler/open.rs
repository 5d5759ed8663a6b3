//! Open amplifiers' loops: where each lies in the basis, and the loops the
//! machine cannot solve, refused at compile time — an amplifier whose sum
//! does not depend on its own output (no feedback, or feedback of gain
//! exactly 0), two loops that overlap, and a loop with no solution or a
//! slope of 0 at the initial conditions.

use super::Compiler;
use crate::machine::program::{Clock, OpenLoop, Program, Term};

impl Compiler<'_> {
    /// The open amplifiers' loops in basis order, with a problem for each
    /// amplifier with no feedback and each pair of loops that overlap.
    pub(super) fn open_loops(&mut self, basis: &[Term]) -> Vec<OpenLoop> {
        let mut loops: Vec<(OpenLoop, usize)> = Vec::new();
        for (b, term) in basis.iter().enumerate() {
            let Term::Nonlinear {
                op,
                inputs,
                component,
            } = term
            else {
                continue;
            };
            let Some(start) = op.open_start() else {
                continue;
            };
            // Entries that follow from the output: the output itself and
            // every later term reading one of them.
            let mut follows = vec![false; basis.len()];
            follows[b] = true;
            for (e, later) in basis.iter().enumerate().skip(b + 1) {
                if let Term::Nonlinear { inputs, .. } = later {
                    follows[e] = inputs.iter().flat_map(|r| &r.0).any(|&(i, _)| follows[i]);
                }
            }
            let sum = &inputs[0];
            let end = sum.0.iter().map(|&(i, _)| i).max().unwrap_or(b).max(b);
            if !sum.0.iter().any(|&(i, _)| follows[i]) {
                self.no_feedback(*component);
            }
            loops.push((
                OpenLoop {
                    term: b,
                    end,
                    start,
                },
                *component,
            ));
        }
        for pair in loops.windows(2) {
            if pair[1].0.term <= pair[0].0.end {
                self.overlapping(pair[0].1, pair[1].1);
            }
        }
        loops.into_iter().map(|(l, _)| l).collect()
    }

    fn no_feedback(&mut self, component: usize) {
        let name = self.file.components[component].name();
        let pos = self.at_component(name, 0);
        self.problem_at(
            pos,
            name,
            format!(
                "open amplifier `{name}` has no feedback: the sum of its inputs does not depend on its own output, so no output makes it zero"
            ),
            "wire its output back to one of its inputs through a multiplier, squarer, function generator, or a pot that is not 0",
        );
    }

    fn overlapping(&mut self, first: usize, second: usize) {
        let (a, b) = (
            self.file.components[first].name(),
            self.file.components[second].name(),
        );
        let pos = self.at_component(b, 0);
        self.problem_at(
            pos,
            b,
            format!("the loops of open amplifiers `{a}` and `{b}` overlap: the machine solves one open amplifier's loop at a time"),
            "let one open amplifier's output reach the other's loop only through an integrator",
        );
    }

    /// A problem for each open amplifier whose loop has no solution, or a
    /// slope of 0 there, at the initial conditions.
    /// (Not checked on a board with other problems: its loops may not be
    /// the ones meant.)
    pub(super) fn check_open_at_ic(&mut self, program: &Program) {
        if program.open_loops.is_empty() || !self.problems.0.is_empty() {
            return;
        }
        let mut basis = vec![0.0; program.basis_len()];
        let mut scratch = vec![0.0; program.scratch_len()];
        program.fill_basis(&program.ic, Clock::default(), &mut basis, &mut scratch, &[]);
        for open in &program.open_loops {
            if basis[open.term].is_finite() {
                continue;
            }
            let Some(c) = program.owner_of(open.term) else {
                continue;
            };
            let name = self.file.components[c].name();
            let pos = self.at_component(name, 0);
            self.problem_at(
                pos,
                name,
                format!("the loop of open amplifier `{name}` has no unique solution at the initial conditions (its slope there is 0, or no output makes its sum zero)"),
                "change the inputs' initial values or the amplifier's start, or the loop's gains",
            );
        }
    }
}
