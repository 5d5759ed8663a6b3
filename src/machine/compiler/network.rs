//! Solving the algebraic network: every component output as a row over the
//! basis `[states…, 1, nonlinear terms…]`. The linear elements, loops
//! included, are solved as `(I − M) Y = N` block by block
//! ([`super::blocks`]); each nonlinear term reads rows over the entries
//! before it.

use std::cell::Cell;
use std::collections::BTreeMap;

use super::Compiler;
use super::blocks::{self, BlockError, Equation};
use super::places::{SCALE_RANGE, run_options, usable_scale};
use super::topology::{Feeds, nonlinear_order};
use crate::machine::components::{Behaviour, ComponentSpec, InitialCondition};
use crate::machine::diagnostics::{Problem, number};
use crate::machine::limits::{MAX_LOOP_ELEMENTS, MAX_PROGRAM_TERMS};
use crate::machine::program::{Component, Program, Row, Term, TimeScale};
use crate::machine::setup::{Compiled, Criterion, ParamValue, Setup};

/// Where each component's output sits: among the states, the nonlinear
/// terms, or the linear unknowns of the algebraic network.
struct Numbering {
    /// The component that owns each state.
    state_owner: Vec<usize>,
    /// The state of each component (`usize::MAX`: none).
    state_of: Vec<usize>,
    /// The basis index of each nonlinear component's term (`usize::MAX`: none).
    term_of: Vec<usize>,
    /// The nonlinear components in evaluation order.
    order: Vec<usize>,
    /// The linear elements: the network's unknowns.
    linear: Vec<usize>,
    /// Each component's index among `linear` (`usize::MAX`: none).
    lin_of: Vec<usize>,
    /// The number of states, which is the constant's basis index.
    n: usize,
    /// The basis length: states, the constant, the nonlinear terms.
    nb: usize,
}

impl Numbering {
    /// States, the constant, nonlinear terms in dependency order; then the
    /// linear unknowns.
    fn new(comps: &[ComponentSpec], feeds: &Feeds, behaviours: &[Behaviour]) -> Self {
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
        let linear: Vec<usize> = (0..comps.len())
            .filter(|&i| matches!(behaviours[i], Behaviour::Linear { .. }))
            .collect();
        let mut lin_of = vec![usize::MAX; comps.len()];
        for (k, &i) in linear.iter().enumerate() {
            lin_of[i] = k;
        }
        Numbering {
            nb: n + 1 + order.len(),
            state_owner,
            state_of,
            term_of,
            order,
            linear,
            lin_of,
            n,
        }
    }
}

/// The network being solved: the wiring, each component's behaviour and
/// the numbering.
struct Network<'b> {
    feeds: &'b Feeds,
    behaviours: &'b [Behaviour],
    num: Numbering,
    /// The program's terms so far, against [`MAX_PROGRAM_TERMS`].
    terms: Cell<usize>,
}

/// The component at which the program passed [`MAX_PROGRAM_TERMS`].
struct TooManyTerms(usize);

impl Network<'_> {
    /// The source of jack `j` of component `i`.
    fn src(&self, i: usize, j: usize) -> usize {
        self.feeds[i][j].expect("every jack is wired")
    }

    /// The direct (unsolved) contribution of source `s`'s output, times
    /// `scale`, to an equation of the network.
    fn direct(&self, s: usize, scale: f64, equation: &mut Equation) {
        let num = &self.num;
        match &self.behaviours[s] {
            Behaviour::Integrator { .. } => equation.n.push((num.state_of[s], scale)),
            Behaviour::Constant(v) => equation.n.push((num.n, scale * v)),
            Behaviour::Nonlinear { .. } => equation.n.push((num.term_of[s], scale)),
            Behaviour::Linear { .. } => equation.m.push((num.lin_of[s], scale)),
        }
    }

    /// The equations `Y = M Y + N` of the linear elements, one per unknown.
    fn system(&self) -> Vec<Equation> {
        self.num
            .linear
            .iter()
            .map(|&i| {
                let Behaviour::Linear { coefs, offset } = &self.behaviours[i] else {
                    unreachable!("only linear elements are unknowns")
                };
                let mut equation = Equation::default();
                for (j, c) in coefs.iter().enumerate() {
                    self.direct(self.src(i, j), *c, &mut equation);
                }
                if *offset != 0.0 {
                    equation.n.push((self.num.n, *offset));
                }
                equation
            })
            .collect()
    }

    /// Every component's output as a row over the basis, the linear
    /// elements' from the solved network `solved`.
    fn outputs(&self, solved: &[Row]) -> Vec<Row> {
        let num = &self.num;
        (0..self.behaviours.len())
            .map(|i| match &self.behaviours[i] {
                Behaviour::Integrator { .. } => Row(vec![(num.state_of[i], 1.0)]),
                Behaviour::Constant(v) => Row(vec![(num.n, *v)]),
                Behaviour::Nonlinear { .. } => Row(vec![(num.term_of[i], 1.0)]),
                Behaviour::Linear { .. } => solved[num.lin_of[i]].clone(),
            })
            .collect()
    }

    /// `Σ g · output(source)` over the given jacks of component `i`,
    /// charged to the program's terms.
    fn combine(
        &self,
        outputs: &[Row],
        i: usize,
        terms: &[(usize, f64)],
    ) -> Result<Row, TooManyTerms> {
        let mut dense = vec![0.0; self.num.nb];
        for &(j, g) in terms {
            for &(b, c) in &outputs[self.src(i, j)].0 {
                dense[b] += g * c;
            }
        }
        let row = Row::from_dense(&dense);
        self.terms.set(self.terms.get() + row.0.len());
        if self.terms.get() > MAX_PROGRAM_TERMS {
            return Err(TooManyTerms(i));
        }
        Ok(row)
    }

    /// The basis: the states, the constant, then each nonlinear term over
    /// the entries before it.
    fn basis(&self, outputs: &[Row]) -> Result<Vec<Term>, TooManyTerms> {
        let mut basis: Vec<Term> = (0..self.num.n).map(Term::State).collect();
        basis.push(Term::Const);
        for &q in &self.num.order {
            let Behaviour::Nonlinear { op, inputs } = &self.behaviours[q] else {
                unreachable!("the order holds nonlinear elements only")
            };
            basis.push(Term::Nonlinear {
                op: op.clone(),
                inputs: inputs
                    .iter()
                    .map(|terms| self.combine(outputs, q, terms))
                    .collect::<Result<_, _>>()?,
                component: q,
            });
        }
        Ok(basis)
    }

    /// Component `i`'s inputs: `(source, gain)` per jack (a linear
    /// element's gains as magnitudes).
    fn inputs(&self, i: usize) -> Vec<(usize, f64)> {
        match &self.behaviours[i] {
            Behaviour::Integrator { gains, .. } => gains
                .iter()
                .enumerate()
                .map(|(j, g)| (self.src(i, j), *g))
                .collect(),
            Behaviour::Linear { coefs, .. } => coefs
                .iter()
                .enumerate()
                .map(|(j, k)| (self.src(i, j), k.abs()))
                .collect(),
            _ => (0..self.feeds[i].len())
                .map(|j| (self.src(i, j), 1.0))
                .collect(),
        }
    }

    /// Integrator `i`'s derivative: its rates times its inputs' outputs,
    /// less its leak, plus its drift.
    fn derivative(
        &self,
        outputs: &[Row],
        i: usize,
        rates: &[f64],
        leak: f64,
        drift: f64,
    ) -> Result<Row, TooManyTerms> {
        let terms: Vec<(usize, f64)> = rates.iter().copied().enumerate().collect();
        let row = self.combine(outputs, i, &terms)?;
        if leak == 0.0 && drift == 0.0 {
            return Ok(row);
        }
        let mut dense = vec![0.0; self.num.nb];
        for &(b, c) in &row.0 {
            dense[b] = c;
        }
        dense[self.num.state_of[i]] -= leak;
        dense[self.num.n] += drift;
        Ok(Row::from_dense(&dense))
    }
}

/// The problem of a program past [`MAX_PROGRAM_TERMS`], at the component
/// where it passed.
fn too_many_terms() -> String {
    format!(
        "the board compiles to more than {MAX_PROGRAM_TERMS} terms (each summer's output, each nonlinear unit's inputs and each integrator's derivative, as sums over the states and the nonlinear units' outputs); the limit is passed here"
    )
}

/// What to do about [`too_many_terms`].
const TOO_MANY_TERMS_HINT: &str = "a long chain of summers that each read a squarer, multiplier or other nonlinear unit grows as its square: split it over several boards, or feed the chain through integrators; the limits are in docs/patchboard.md";

/// The program's components with the integrators' derivatives and ICs.
struct Parts {
    components: Vec<Component>,
    derivatives: Vec<Row>,
    ic: Vec<f64>,
}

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
        let net = Network {
            feeds,
            behaviours,
            num: Numbering::new(&self.file.components, feeds, behaviours),
            terms: Cell::new(0),
        };
        let (solved, network_determinant) = self.solve(&net)?;
        let outputs = net.outputs(&solved);
        let basis = net.basis(&outputs);
        let basis = self.within_terms(basis)?;
        let open_loops = self.open_loops(&basis);
        let parts = self.parts(&net, &outputs, &pots);
        let parts = self.within_terms(parts)?;
        let variables = self.variables();
        let meters = self.meters(&parts.components, &variables);
        let recorder = self.recorder();
        let time = self.time_scale();
        self.check_criteria(&meters);
        let objective = self.check_objective(&meters);
        let program = Program {
            reference: self.file.machine.reference,
            defaults: run_options(&self.file.machine),
            time,
            components: parts.components,
            state_owner: net.num.state_owner,
            ic: parts.ic,
            derivatives: parts.derivatives,
            basis,
            open_loops,
            variables,
            meters,
            recorder,
            profile: self.profile.clone(),
            network_determinant,
        };
        self.check_open_at_ic(&program);
        let setup = self.setup(pots, parameters, objective);
        Some(Compiled { program, setup })
    }

    /// Solves the linear network ([`blocks::solve`]): a row over the basis
    /// per unknown, and the determinant, or `None` with a problem (at the
    /// first element of the loop at fault) if it has no unique solution.
    fn solve(&mut self, net: &Network) -> Option<(Vec<Row>, f64)> {
        let (k, message, hint) = match blocks::solve(&net.system()) {
            Ok(solution) => {
                net.terms.set(solution.terms);
                return Some((solution.rows, solution.determinant));
            }
            Err(BlockError::TooManyTerms(k)) => (
                k,
                too_many_terms(),
                TOO_MANY_TERMS_HINT,
            ),
            Err(BlockError::Singular(k)) => (
                k,
                "the algebraic loop through summers and pots has no unique solution (loop gain exactly 1)".to_string(),
                "change a pot in the loop or break it with an integrator",
            ),
            Err(BlockError::TooLarge { first, size }) => (
                first,
                format!("an algebraic loop through {size} summers and pots, more than the {MAX_LOOP_ELEMENTS} one loop may have"),
                "break the loop with integrators or simplify it; the limits are in docs/patchboard.md",
            ),
        };
        let first = self.file.components[net.num.linear[k]].name();
        let pos = self.at_component(first, 0);
        self.problem_at(pos, first, message, hint);
        None
    }

    /// `built`, or `None` with the problem at the component where the
    /// program passed [`MAX_PROGRAM_TERMS`].
    fn within_terms<T>(&mut self, built: Result<T, TooManyTerms>) -> Option<T> {
        let TooManyTerms(i) = match built {
            Ok(t) => return Some(t),
            Err(e) => e,
        };
        let name = self.file.components[i].name();
        let pos = self.at_component(name, 0);
        self.problem_at(pos, name, too_many_terms(), TOO_MANY_TERMS_HINT);
        None
    }

    /// Every component of the program, and each integrator's derivative
    /// and initial condition (with a problem for an IC the machine cannot
    /// set).
    fn parts(
        &mut self,
        net: &Network,
        outputs: &[Row],
        pots: &BTreeMap<String, (f64, String)>,
    ) -> Result<Parts, TooManyTerms> {
        let num = &net.num;
        let mut parts = Parts {
            components: Vec::with_capacity(self.file.components.len()),
            derivatives: vec![Row::default(); num.n],
            ic: vec![0.0; num.n],
        };
        for i in 0..self.file.components.len() {
            if let Behaviour::Integrator {
                rates,
                ic,
                leak,
                drift,
                ..
            } = &net.behaviours[i]
            {
                let s = num.state_of[i];
                parts.derivatives[s] = net.derivative(outputs, i, rates, *leak, *drift)?;
                parts.ic[s] = self.initial_condition(net, outputs, i, ic);
            }
            let c = &self.file.components[i];
            let kind = c.kind();
            parts.components.push(Component {
                name: c.name().to_string(),
                kind: kind.label(),
                state: (num.state_of[i] != usize::MAX).then_some(num.state_of[i]),
                term: (num.term_of[i] != usize::MAX).then_some(num.term_of[i]),
                amplifier: kind.is_amplifier(),
                output: outputs[i].clone(),
                inputs: net.inputs(i),
                feeds: (0..net.feeds[i].len()).map(|j| net.src(i, j)).collect(),
                scaling: kind.scaling(),
                link: kind.link(&self.machine(i, pots, net.feeds)),
            });
        }
        Ok(parts)
    }

    /// Integrator `i`'s initial condition, volts: as set, or from its IC
    /// jack (which must be fed from the reference through pots); a problem
    /// if it is beyond the reference.
    fn initial_condition(
        &mut self,
        net: &Network,
        outputs: &[Row],
        i: usize,
        spec: &InitialCondition,
    ) -> f64 {
        let name = self.file.components[i].name();
        let reference = self.file.machine.reference;
        let n = net.num.n;
        // An IC set in volts is checked with the board's other numbers
        // (the integrator's own check); a wired one is known only here.
        let ic = match *spec {
            InitialCondition::Volts(v) => return v,
            InitialCondition::Jack(j) => {
                let row = &outputs[net.src(i, j)];
                if row.0.iter().any(|&(b, _)| b != n) {
                    let pos = self.at_component(name, 0);
                    self.problem_at(
                        pos,
                        name,
                        "the IC jack must be fed from the reference through pots".into(),
                        "patch the IC from a reference supply via a pot",
                    );
                }
                -row.coef(n)
            }
        };
        if !ic.is_finite() || ic.abs() > reference {
            let pos = self.at_component(name, 0);
            self.problem_at(
                pos,
                name,
                format!(
                    "initial condition {} V is beyond the ±{} V reference",
                    number(ic),
                    number(reference)
                ),
                "rescale the variable so its IC fits the machine",
            );
        }
        ic
    }

    /// The time scale declared (the sheet's, else the board's), if any.
    fn declared_time(&self) -> Option<&'a crate::machine::board::TimeSpec> {
        self.sheet
            .and_then(|s| s.sheet.time.as_ref())
            .or(self.file.time.as_ref())
    }

    /// The time scale in force (the sheet's, else the board's, else the
    /// default); [`Compiler::check_time_scale`] has checked it.
    fn time_scale(&self) -> TimeScale {
        let declared = self.declared_time();
        let t = declared.cloned().unwrap_or_default();
        TimeScale {
            problem_per_macsec: t.problem_per_macsec,
            problem_unit: t.problem_unit.clone(),
            real_seconds_per_macsec: t.real_seconds_per_macsec,
            declared: declared.is_some(),
        }
    }

    /// A problem where the time scale is declared if it is not usable.
    pub(super) fn check_time_scale(&mut self) {
        let t = self.declared_time().cloned().unwrap_or_default();
        if t.problem_per_macsec > 0.0
            && t.real_seconds_per_macsec > 0.0
            && usable_scale(t.problem_per_macsec)
            && usable_scale(t.real_seconds_per_macsec)
        {
            return;
        }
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
            seed: self.seed,
        }
    }
}
