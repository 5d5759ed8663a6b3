//! Solving the algebraic network: every component output as a row over the
//! basis `[states…, 1, nonlinear terms…]`. The linear elements, loops
//! included, are solved at once, `(I − M) Y = N`, with nalgebra; each
//! nonlinear term reads rows over the entries before it.

use std::collections::BTreeMap;

use nalgebra::DMatrix;

use super::Compiler;
use super::places::{SCALE_RANGE, run_options, usable_scale};
use super::topology::{Feeds, nonlinear_order};
use crate::machine::components::{Behaviour, InitialCondition};
use crate::machine::diagnostics::{Problem, number};
use crate::machine::program::{Component, Program, Row, Term, TimeScale};
use crate::machine::setup::{Compiled, Criterion, ParamValue, Setup};

impl<'a> Compiler<'a> {
    /// Builds the program and its set-up, or `None` if the linear network has no unique
    /// solution.
    pub(super) fn build(
        &mut self,
        feeds: &Feeds,
        behaviours: &[Behaviour],
        pots: BTreeMap<String, (f64, String)>,
        parameters: Vec<ParamValue>,
    ) -> Option<Compiled> {
        let comps = &self.file.components;
        let reference = self.file.machine.reference;
        // Numbering: states, the constant, nonlinear terms in dependency order.
        let mut state_owner = Vec::new();
        let mut state_of = vec![usize::MAX; comps.len()];
        for (i, b) in behaviours.iter().enumerate() {
            if matches!(b, Behaviour::Integrator { .. }) {
                state_of[i] = state_owner.len();
                state_owner.push(i);
            }
        }
        let n = state_owner.len();
        let order = nonlinear_order(comps, feeds, behaviours);
        let mut term_of = vec![usize::MAX; comps.len()];
        for (k, &q) in order.iter().enumerate() {
            term_of[q] = n + 1 + k;
        }
        let nb = n + 1 + order.len();
        // The linear algebraic unknowns.
        let linear: Vec<usize> = (0..comps.len())
            .filter(|&i| matches!(behaviours[i], Behaviour::Linear { .. }))
            .collect();
        let mut lin_of = vec![usize::MAX; comps.len()];
        for (k, &i) in linear.iter().enumerate() {
            lin_of[i] = k;
        }
        let nl = linear.len();
        let src = |i: usize, j: usize| feeds[i][j].expect("every jack is wired");
        // Direct (unsolved) contribution of a source's output to a row.
        let direct =
            |s: usize, scale: f64, m_row: &mut [f64], n_row: &mut [f64]| match &behaviours[s] {
                Behaviour::Integrator { .. } => n_row[state_of[s]] += scale,
                Behaviour::Constant(v) => n_row[n] += scale * v,
                Behaviour::Nonlinear { .. } => n_row[term_of[s]] += scale,
                Behaviour::Linear { .. } => m_row[lin_of[s]] += scale,
            };
        // (I − M) Y = N
        let mut mm = DMatrix::<f64>::identity(nl, nl);
        let mut nn = DMatrix::<f64>::zeros(nl, nb);
        for (k, &i) in linear.iter().enumerate() {
            let Behaviour::Linear { coefs, offset } = &behaviours[i] else {
                unreachable!("only linear elements are unknowns")
            };
            let mut m_row = vec![0.0; nl];
            let mut n_row = vec![0.0; nb];
            for (j, c) in coefs.iter().enumerate() {
                direct(src(i, j), *c, &mut m_row, &mut n_row);
            }
            if *offset != 0.0 {
                n_row[n] += offset;
            }
            for (j, v) in m_row.iter().enumerate() {
                mm[(k, j)] -= v;
            }
            for (j, v) in n_row.iter().enumerate() {
                nn[(k, j)] = *v;
            }
        }
        let lu = mm.clone().lu();
        let network_determinant = if nl == 0 { 1.0 } else { lu.determinant() };
        let solved = if nl == 0 {
            DMatrix::zeros(0, nb)
        } else {
            match lu.solve(&nn) {
                Some(y) if y.iter().all(|v| v.is_finite()) => y,
                _ => {
                    let names: Vec<&str> = linear.iter().map(|&i| comps[i].name()).collect();
                    let first = names.first().copied().unwrap_or("board");
                    let pos = self.at_component(first, 0);
                    self.problem_at(pos, first, "the algebraic loop through summers and pots has no unique solution (loop gain exactly 1)".into(), "change a pot in the loop or break it with an integrator");
                    return None;
                }
            }
        };
        let outputs: Vec<Row> = (0..comps.len())
            .map(|i| match &behaviours[i] {
                Behaviour::Integrator { .. } => Row(vec![(state_of[i], 1.0)]),
                Behaviour::Constant(v) => Row(vec![(n, *v)]),
                Behaviour::Nonlinear { .. } => Row(vec![(term_of[i], 1.0)]),
                Behaviour::Linear { .. } => {
                    let r: Vec<f64> = solved.row(lin_of[i]).iter().copied().collect();
                    Row::from_dense(&r)
                }
            })
            .collect();
        // Σ g · output(source) over the given jacks of component `i`.
        let combine = |i: usize, terms: &[(usize, f64)]| -> Row {
            let mut dense = vec![0.0; nb];
            for &(j, g) in terms {
                for &(b, c) in &outputs[src(i, j)].0 {
                    dense[b] += g * c;
                }
            }
            Row::from_dense(&dense)
        };
        let mut basis: Vec<Term> = (0..n).map(Term::State).collect();
        basis.push(Term::Const);
        for &q in &order {
            let Behaviour::Nonlinear { op, inputs } = &behaviours[q] else {
                unreachable!("the order holds nonlinear elements only")
            };
            basis.push(Term::Nonlinear {
                op: op.clone(),
                inputs: inputs.iter().map(|terms| combine(q, terms)).collect(),
                component: q,
            });
        }
        let mut components = Vec::with_capacity(comps.len());
        let mut derivatives = vec![Row::default(); n];
        let mut ic = vec![0.0; n];
        for (i, c) in comps.iter().enumerate() {
            let kind = c.kind();
            let link = kind.link(&self.machine(i, &pots, feeds));
            let inputs: Vec<(usize, f64)> = match &behaviours[i] {
                Behaviour::Integrator { gains, .. } => gains
                    .iter()
                    .enumerate()
                    .map(|(j, g)| (src(i, j), *g))
                    .collect(),
                Behaviour::Linear { coefs, .. } => coefs
                    .iter()
                    .enumerate()
                    .map(|(j, k)| (src(i, j), k.abs()))
                    .collect(),
                _ => (0..feeds[i].len()).map(|j| (src(i, j), 1.0)).collect(),
            };
            if let Behaviour::Integrator {
                rates,
                ic: ic_spec,
                leak,
                drift,
                ..
            } = &behaviours[i]
            {
                let s = state_of[i];
                let terms: Vec<(usize, f64)> = rates.iter().copied().enumerate().collect();
                derivatives[s] = combine(i, &terms);
                if *leak != 0.0 || *drift != 0.0 {
                    let mut dense = vec![0.0; nb];
                    for &(b, c) in &derivatives[s].0 {
                        dense[b] = c;
                    }
                    dense[s] -= leak;
                    dense[n] += drift;
                    derivatives[s] = Row::from_dense(&dense);
                }
                ic[s] = match *ic_spec {
                    InitialCondition::Volts(v) => v,
                    InitialCondition::Jack(j) => {
                        let row = &outputs[src(i, j)];
                        if row.0.iter().any(|&(b, _)| b != n) {
                            let pos = self.at_component(c.name(), 0);
                            self.problem_at(
                                pos,
                                c.name(),
                                "the IC jack must be fed from the reference through pots".into(),
                                "patch the IC from a reference supply via a pot",
                            );
                        }
                        -row.coef(n)
                    }
                };
                if !ic[s].is_finite() || ic[s].abs() > reference {
                    let pos = self.at_component(c.name(), 0);
                    self.problem_at(
                        pos,
                        c.name(),
                        format!(
                            "initial condition {} V is beyond the ±{reference} V reference",
                            ic[s]
                        ),
                        "rescale the variable so its IC fits the machine",
                    );
                }
            }
            components.push(Component {
                name: c.name().to_string(),
                kind: kind.label(),
                state: (state_of[i] != usize::MAX).then_some(state_of[i]),
                term: (term_of[i] != usize::MAX).then_some(term_of[i]),
                amplifier: kind.is_amplifier(),
                output: outputs[i].clone(),
                inputs,
                feeds: (0..feeds[i].len()).map(|j| src(i, j)).collect(),
                scaling: kind.scaling(),
                link,
            });
        }
        let variables = self.variables();
        let meters = self.meters(&components, &variables);
        let recorder = self.recorder();
        let m = &self.file.machine;
        let declared = self
            .sheet
            .and_then(|s| s.sheet.time.as_ref())
            .or(self.file.time.as_ref());
        let t = &declared.cloned().unwrap_or_default();
        if !(t.problem_per_macsec > 0.0
            && t.real_seconds_per_macsec > 0.0
            && usable_scale(t.problem_per_macsec)
            && usable_scale(t.real_seconds_per_macsec))
        {
            let (lo, hi) = SCALE_RANGE;
            let msg = format!(
                "time scale {} {} and {} s per macsec is not usable: each must be positive, {lo:e} to {hi:e}",
                number(t.problem_per_macsec),
                t.problem_unit,
                number(t.real_seconds_per_macsec)
            );
            let hint = "e.g. problem_per_macsec: 1.0, real_seconds_per_macsec: 1.0";
            match self.sheet.filter(|s| s.sheet.time.is_some()) {
                Some(s) => {
                    let main = &s.source;
                    let (l, c) = main.position(main.text.find("time").unwrap_or(0));
                    self.problems.push(
                        Problem::new(msg)
                            .at(main, l, c)
                            .component("time")
                            .with_hint(hint),
                    );
                }
                None => {
                    let pos = self.at_key("time");
                    self.problem_at(pos, "time", msg, hint);
                }
            }
        }
        self.check_criteria(&meters);
        let objective = self.check_objective(&meters);
        let program = Program {
            reference,
            defaults: run_options(m),
            time: TimeScale {
                problem_per_macsec: t.problem_per_macsec,
                problem_unit: t.problem_unit.clone(),
                real_seconds_per_macsec: t.real_seconds_per_macsec,
                declared: declared.is_some(),
            },
            components,
            state_owner,
            ic,
            derivatives,
            basis,
            variables,
            meters,
            recorder,
            profile: self.profile.clone(),
            network_determinant,
        };
        let setup = self.setup(pots, parameters, objective);
        Some(Compiled { program, setup })
    }

    /// The set-up beside the program: titles, the pots and parameters in
    /// force, the sheet's criteria and its checked objective.
    fn setup(
        &self,
        pots: BTreeMap<String, (f64, String)>,
        parameters: Vec<ParamValue>,
        objective: Option<String>,
    ) -> Setup {
        let criteria = self.sheet.map_or_else(Vec::new, |s| {
            s.sheet
                .criteria
                .iter()
                .map(|c| Criterion {
                    name: c.name.clone(),
                    source: c.source.clone(),
                    machine_weights: c.machine_weights.clone(),
                    physical_weights: c.physical_weights.clone(),
                })
                .collect()
        });
        Setup {
            title: self.file.title.clone(),
            sheet: self.sheet.map(|s| s.sheet.title.clone()),
            pots: pots.into_iter().map(|(k, (v, o))| (k, v, o)).collect(),
            parameters,
            criteria,
            objective,
        }
    }
}
