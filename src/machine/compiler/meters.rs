//! Scale factors, recorder channels and meters: each meter's chain traced
//! from its integrator back through pots and inverters to a squarer, and
//! from the squarer back to a declared variable, with a cycle check on the
//! way (a pot that feeds itself is named, never followed forever).

use super::Compiler;
use super::places::{SCALE_RANGE, usable_scale};
use super::settings::resolve_name;
use crate::machine::components::integrator::IcSpec;
use crate::machine::diagnostics::{Problem, locate_in, number};
use crate::machine::program::{Component, Link, Meter, Variable};

impl<'a> Compiler<'a> {
    /// Each variable's scale factor in force (the sheet's, else the
    /// board's) is usable, with a problem where it is given if not.
    pub(super) fn check_scales(&mut self) {
        let (sheet, file) = (self.sheet, self.file);
        for v in &file.variables {
            let volts_per_unit = sheet
                .and_then(|s| s.sheet.scales.get(&v.name).copied())
                .unwrap_or(v.volts_per_unit);
            if usable_scale(volts_per_unit) {
                continue;
            }
            let (lo, hi) = SCALE_RANGE;
            let msg = format!(
                "scale factor {} {} of `{}` is not usable",
                number(volts_per_unit),
                crate::machine::units::volts_per(&v.unit),
                v.name
            );
            let hint = format!("give volts per unit, of magnitude {lo:e} to {hi:e}");
            match sheet.filter(|s| s.sheet.scales.contains_key(&v.name)) {
                Some(s) => {
                    let (src, (l, c)) = locate_in(&[&s.source], "scales", &v.name, 0);
                    self.problems.push(
                        Problem::new(msg)
                            .at(src, l, c)
                            .component(&v.name)
                            .with_hint(hint),
                    );
                }
                None => {
                    let pos = self.locate("variables", &v.at, 0);
                    self.problem_at(pos, &v.name, msg, &hint);
                }
            }
        }
    }

    /// The declared variables with the sheet's scale factors in force.
    pub(super) fn variables(&mut self) -> Vec<Variable> {
        let mut out = Vec::new();
        if let Some(sheet) = self.sheet {
            for name in sheet.sheet.scales.keys() {
                if !self.file.variables.iter().any(|v| &v.name == name) {
                    let (src, (l, c)) = locate_in(&[&sheet.source], "scales", name, 0);
                    self.problems.push(
                        Problem::new(format!(
                            "scale factor for `{name}`, which the board does not declare"
                        ))
                        .at(src, l, c)
                        .component(name)
                        .with_hint(
                            "the sheet's `scales` name variables of the board's `variables`",
                        ),
                    );
                }
            }
        }
        let sheet = self.sheet;
        let scale_of = move |name: &str, board: f64| -> f64 {
            sheet
                .and_then(|s| s.sheet.scales.get(name).copied())
                .unwrap_or(board)
        };
        for (k, v) in self.file.variables.iter().enumerate() {
            let pos = self.locate("variables", &v.at, 0);
            match self.index.get(v.at.as_str()) {
                None => self.problem_at(
                    pos,
                    &v.name,
                    format!(
                        "variable `{}` is declared at unknown component `{}`",
                        v.name, v.at
                    ),
                    "name the amplifier whose output carries it",
                ),
                Some(&at) => {
                    // Its scale factor is checked with the board's other
                    // numbers (`check_scales`).
                    let volts_per_unit = scale_of(&v.name, v.volts_per_unit);
                    if self.file.variables[..k].iter().any(|w| w.name == v.name) {
                        self.problem_at(
                            pos,
                            &v.name,
                            format!("variable `{}` is declared twice", v.name),
                            "give each variable one scale factor",
                        );
                    }
                    out.push(Variable {
                        name: v.name.clone(),
                        unit: v.unit.clone(),
                        at,
                        volts_per_unit,
                    });
                }
            }
        }
        out
    }

    /// The recorder channels as component indices.
    pub(super) fn recorder(&mut self) -> Vec<usize> {
        let mut out = Vec::new();
        for name in &self.file.recorder {
            match self.index.get(name.as_str()) {
                Some(&i) => out.push(i),
                None => {
                    let pos = self.locate("recorder", name, 0);
                    self.problem_at(
                        pos,
                        name,
                        format!("recorder channel `{name}` is not a component"),
                        "list amplifier names to trace",
                    );
                }
            }
        }
        out
    }

    /// Every meter with its traced chain.
    pub(super) fn meters(&mut self, comps: &[Component], vars: &[Variable]) -> Vec<Meter> {
        let mut out = Vec::new();
        for (k, m) in self.file.meters.iter().enumerate() {
            let pos = self.locate("meters", &m.integrator, 0);
            if self.file.meters[..k].iter().any(|o| o.name == m.name) {
                let at = self.locate("meters", &m.name, 1);
                self.problem_at(
                    at,
                    &m.name,
                    format!("two meters are named `{}`", m.name),
                    "give each meter its own name: criteria and readings name them",
                );
            }
            let Some(&i) = self.index.get(m.integrator.as_str()) else {
                self.problem_at(
                    pos,
                    &m.name,
                    format!(
                        "meter `{}` reads unknown component `{}`",
                        m.name, m.integrator
                    ),
                    "name the integrator that integrates the squarer",
                );
                continue;
            };
            match trace_meter(comps, vars, i, m.variable.as_deref()) {
                Ok(chain) => {
                    if let Some(integrator) = self.file.components[i].as_integrator()
                        && integrator.ic != IcSpec::Zero
                    {
                        self.problem_at(
                            pos,
                            &m.name,
                            "a meter integrator must start from 0 V".into(),
                            "remove its initial condition",
                        );
                    }
                    out.push(Meter {
                        name: m.name.clone(),
                        component: i,
                        state: comps[i].state.expect("traced meters are integrators"),
                        variable: chain.variable,
                        after_squarer: chain.after,
                        squarer: chain.squarer,
                        squarer_component: chain.squarer_component,
                        before_squarer: chain.before,
                    });
                }
                Err(why) => self.problem_at(
                    pos,
                    &m.name,
                    why.to_string(),
                    "a meter is: variable → (pots) → squarer → (pots) → integrator with one input",
                ),
            }
        }
        out
    }
}

/// Why a meter's chain cannot be traced: the component where the trace
/// stopped.
#[derive(Debug, thiserror::Error)]
enum ChainError {
    /// The meter reads a component that does not integrate.
    #[error("`{name}` is a {kind}, not an integrator")]
    NotIntegrator { name: String, kind: &'static str },
    /// The meter integrator has other than one input.
    #[error("meter integrator `{name}` has {inputs} inputs; it needs exactly one")]
    Inputs { name: String, inputs: usize },
    /// The chain comes back to a component already on it (the names, last
    /// first).
    #[error("the meter's chain runs in a loop: {0}")]
    Loop(String),
    /// The meter's input reaches another kind before a squarer.
    #[error("meter input reaches {kind} `{name}` before any squarer")]
    NoSquarer { name: String, kind: &'static str },
    /// The squarer's input reaches a component that is no declared variable.
    #[error("the squarer's input `{0}` carries no declared variable")]
    NoVariable(String),
}

/// A meter's traced chain.
struct Chain {
    after: Vec<Link>,
    squarer: Link,
    squarer_component: usize,
    before: Vec<Link>,
    variable: usize,
}

/// Follows a meter integrator's input back through pots and inverters to a
/// squarer, and the squarer's input back to a declared variable.
fn trace_meter(
    comps: &[Component],
    vars: &[Variable],
    meter: usize,
    wanted: Option<&str>,
) -> Result<Chain, ChainError> {
    let c = &comps[meter];
    if c.state.is_none() {
        return Err(ChainError::NotIntegrator {
            name: c.name.clone(),
            kind: c.kind,
        });
    }
    if c.inputs.len() != 1 {
        return Err(ChainError::Inputs {
            name: c.name.clone(),
            inputs: c.inputs.len(),
        });
    }
    let mut visited = vec![false; comps.len()];
    let mut path: Vec<usize> = Vec::new();
    let mut step = |cur: usize, path: &mut Vec<usize>| {
        path.push(cur);
        if std::mem::replace(&mut visited[cur], true) {
            let names: Vec<&str> = path.iter().map(|&i| comps[i].name.as_str()).collect();
            return Err(ChainError::Loop(names.join(" ← ")));
        }
        Ok(())
    };
    let mut after = vec![Link::IntegratorGain(c.inputs[0].1)];
    let mut cur = c.inputs[0].0;
    let (squarer, squarer_component) = loop {
        step(cur, &mut path)?;
        let k = &comps[cur];
        match &k.link {
            Some(l @ Link::Squarer { .. }) => break (l.clone(), cur),
            Some(l @ (Link::Pot { .. } | Link::Inverter(_))) => after.push(l.clone()),
            _ => {
                return Err(ChainError::NoSquarer {
                    name: k.name.clone(),
                    kind: k.kind,
                });
            }
        }
        cur = k.inputs[0].0;
    };
    let mut before = Vec::new();
    cur = comps[cur].inputs[0].0;
    loop {
        if let Some(v) = vars
            .iter()
            .position(|v| v.at == cur && wanted.is_none_or(|w| v.name == w))
        {
            return Ok(Chain {
                after,
                squarer,
                squarer_component,
                before,
                variable: v,
            });
        }
        step(cur, &mut path)?;
        let k = &comps[cur];
        match &k.link {
            Some(l @ (Link::Pot { .. } | Link::Inverter(_))) => before.push(l.clone()),
            _ => return Err(ChainError::NoVariable(k.name.clone())),
        }
        cur = k.inputs[0].0;
    }
}

/// The largest criterion weight accepted: with scale factors in range it
/// keeps every weighted sum finite.
pub const MAX_WEIGHT: f64 = 1e12;

impl Compiler<'_> {
    /// Every criterion weight names a meter of this board and is a finite,
    /// non-negative number up to [`MAX_WEIGHT`].
    pub(super) fn check_criteria(&mut self, meters: &[Meter]) {
        let Some(sheet) = self.sheet else { return };
        let names: Vec<&str> = meters.iter().map(|m| m.name.as_str()).collect();
        for c in &sheet.sheet.criteria {
            for (section, weights) in [
                ("machine_weights", &c.machine_weights),
                ("physical_weights", &c.physical_weights),
            ] {
                for (meter, w) in weights {
                    let problem = if !names.contains(&meter.as_str()) {
                        Problem::new(format!(
                            "criterion {} weighs `{meter}`, which is not a meter of this board",
                            c.name
                        ))
                        .with_hint(format!("the meters are: {}", names.join(", ")))
                    } else if !(0.0..=MAX_WEIGHT).contains(w) {
                        Problem::new(format!(
                            "criterion {} gives `{meter}` the weight {}",
                            c.name,
                            number(*w)
                        ))
                        .with_hint(format!(
                            "weights are non-negative numbers up to {MAX_WEIGHT:e}"
                        ))
                    } else {
                        continue;
                    };
                    let (src, (l, col)) = locate_in(&[&sheet.source], section, meter, 0);
                    self.problems
                        .push(problem.at(src, l, col).component(&c.name));
                }
            }
        }
    }

    /// The sheet's `objective`, if it gives one, names a criterion of the
    /// sheet or a meter of this board (regardless of case); returns the
    /// name as the sheet or board spells it, or records the problem at its
    /// place in the sheet with the name it most likely means.
    pub(super) fn check_objective(&mut self, meters: &[Meter]) -> Option<String> {
        let sheet = self.sheet?;
        let given = sheet.sheet.objective.as_deref()?;
        let names: Vec<&str> = (sheet.sheet.criteria.iter().map(|c| c.name.as_str()))
            .chain(meters.iter().map(|m| m.name.as_str()))
            .chain(sheet.sheet.measures.keys().map(String::as_str))
            .chain(self.file.measures.keys().map(String::as_str))
            .collect();
        match resolve_name(given, &names) {
            Ok(name) => Some(name.to_string()),
            Err(guess) => {
                let list = if names.is_empty() {
                    "none: the sheet has no criteria and the board no meters or measures"
                        .to_string()
                } else {
                    names.join(", ")
                };
                let hint = match guess {
                    Some(m) => format!("did you mean {m}? The objectives are: {list}"),
                    None => format!(
                        "the objectives are the sheet's criteria, the board's meters and the declared measures: {list}"
                    ),
                };
                let (src, (l, c)) = locate_in(&[&sheet.source], "objective:", given, 0);
                self.problems.push(
                    Problem::new(format!(
                        "objective `{given}` is neither a criterion of this sheet nor a meter or declared measure of this board"
                    ))
                    .at(src, l, c)
                    .component(given)
                    .with_hint(hint),
                );
                None
            }
        }
    }
}
