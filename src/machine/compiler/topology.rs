//! Topology: which output feeds each input jack, each component's
//! behaviour, loops with no integrator in them, and the order in which the
//! nonlinear terms can be evaluated.

use std::collections::{BTreeMap, HashMap};

use super::Compiler;
use super::places::Place;
use crate::machine::components::{Behaviour, ComponentSpec, Machine};

/// Where each component's input jacks are fed from.
pub(super) type Feeds = Vec<Vec<Option<usize>>>;

impl<'a> Compiler<'a> {
    /// Follows the wires: the source of every jack, with a problem for each
    /// unknown name, unknown jack, doubly fed jack and open jack.
    pub(super) fn wire(&mut self) -> Feeds {
        let comps = &self.file.components;
        let jacks: Vec<Vec<String>> = comps.iter().map(|c| c.kind().jacks()).collect();
        let mut feeds: Feeds = jacks.iter().map(|j| vec![None; j.len()]).collect();
        let mut seen_to: HashMap<&str, usize> = HashMap::new();
        for (from, to) in &self.file.wires {
            let nth = seen_to.entry(to.as_str()).or_insert(0);
            let pos = self.locate("wires", to, *nth);
            *nth += 1;
            let src_idx = self.index.get(from.as_str()).copied();
            if src_idx.is_none() {
                let pos_from = self.locate("wires", from, 0);
                self.problem_at(
                    pos_from,
                    from,
                    format!("wire from unknown component `{from}`"),
                    "wires run from a component's name to a jack `NAME.inK`",
                );
            }
            let Some((ci, ji)) = self.jack(to, pos.clone(), &jacks) else {
                continue;
            };
            if let Some(s) = src_idx {
                if let Some(prev) = feeds[ci][ji] {
                    let prev_name = comps[prev].name();
                    self.problem_at(
                        pos,
                        to,
                        format!("two outputs drive one input: `{prev_name}` and `{from}` both wired to `{to}`"),
                        "an input takes one patch cord; to add signals use another summer input",
                    );
                } else {
                    feeds[ci][ji] = Some(s);
                }
            }
        }
        self.report_open_jacks(&jacks, &feeds);
        feeds
    }

    /// The `(component, jack)` a wire's `to` names, or `None` with a
    /// problem at `pos` if it names no jack of a component on the board.
    fn jack(&mut self, to: &str, pos: Place, jacks: &[Vec<String>]) -> Option<(usize, usize)> {
        let Some((comp, jack)) = to.split_once('.') else {
            self.problem_at(
                pos,
                to,
                format!("`{to}` is not an input jack"),
                "name jacks as `NAME.in1`, `NAME.in` or `NAME.ic`",
            );
            return None;
        };
        let Some(&ci) = self.index.get(comp) else {
            self.problem_at(
                pos,
                to,
                format!("wire to unknown component `{comp}`"),
                "check the spelling against the components list",
            );
            return None;
        };
        let Some(ji) = jacks[ci].iter().position(|j| j == jack) else {
            let list = if jacks[ci].is_empty() {
                "none".to_string()
            } else {
                jacks[ci].join(", ")
            };
            let label = self.file.components[ci].label();
            self.problem_at(
                pos,
                to,
                format!("{label} `{comp}` has no jack `{jack}`"),
                &format!("its jacks are: {list}"),
            );
            return None;
        };
        Some((ci, ji))
    }

    /// A problem for every jack no wire feeds (unless one was already
    /// reported for it).
    fn report_open_jacks(&mut self, jacks: &[Vec<String>], feeds: &Feeds) {
        for (ci, c) in self.file.components.iter().enumerate() {
            for (ji, jack) in jacks[ci].iter().enumerate() {
                if feeds[ci][ji].is_none() && !self.jack_already_reported(c.name(), jack) {
                    let pos = self.at_component(c.name(), 0);
                    let name = c.name();
                    self.problem_at(
                        pos,
                        name,
                        format!("input `{name}.{jack}` is wired to nothing"),
                        "patch a cord to it, or remove the unused input from the list",
                    );
                    self.missing(super::parts::Missing::Input);
                }
            }
        }
    }

    fn jack_already_reported(&self, comp: &str, jack: &str) -> bool {
        let full = format!("{comp}.{jack}");
        self.problems
            .0
            .iter()
            .any(|p| p.component.as_deref() == Some(full.as_str()))
    }

    /// Each component's behaviour with its pot setting and the machine
    /// profile in force.
    pub(super) fn behaviours(
        &self,
        pots: &BTreeMap<String, (f64, String)>,
        feeds: &Feeds,
    ) -> Vec<Behaviour> {
        let comps = &self.file.components;
        (0..comps.len())
            .map(|i| comps[i].kind().compile(&self.machine(i, pots, feeds)))
            .collect()
    }

    /// What component `i` knows of the machine when it compiles.
    pub(super) fn machine(
        &self,
        i: usize,
        pots: &BTreeMap<String, (f64, String)>,
        feeds: &Feeds,
    ) -> Machine<'_> {
        let comps = &self.file.components;
        let setting = pots.get(comps[i].name()).map(|p| p.0);
        let is_pot = comps[i].as_pot().is_some();
        let load = if is_pot && self.profile.pot_loading.is_some() {
            // The gains of every jack this pot feeds (1 for jacks without one).
            let gains: Vec<f64> = feeds
                .iter()
                .enumerate()
                .flat_map(|(c, jacks)| {
                    jacks
                        .iter()
                        .enumerate()
                        .filter(move |(_, src)| **src == Some(i))
                        .map(move |(j, _)| {
                            comps[c]
                                .kind()
                                .gains()
                                .get(j)
                                .map_or(1.0, |&g| f64::from(g))
                        })
                })
                .collect();
            self.profile.load_of(&gains)
        } else {
            0.0
        };
        // Generator j (in file order) reseeded with seed + j·2³².
        let seed = self.seed.filter(|_| comps[i].is_noise()).map(|s| {
            let j = comps[..i].iter().filter(|c| c.is_noise()).count() as u64;
            s.wrapping_add(j << 32)
        });
        Machine {
            reference: self.file.machine.reference,
            setting,
            profile: &self.profile,
            index: i,
            load,
            seed,
        }
    }

    /// Rejects any loop of algebraic elements through a nonlinear one: it
    /// has no evaluation order (linear loops are solved exactly instead).
    pub(super) fn check_algebraic_loops(&mut self, feeds: &Feeds, behaviours: &[Behaviour]) {
        let comps = &self.file.components;
        let looped = on_algebraic_cycles(comps, feeds, behaviours);
        for (q, c) in comps.iter().enumerate() {
            if !matches!(behaviours[q], Behaviour::Nonlinear { .. }) || !looped[q] {
                continue;
            }
            if let Some(cycle) = algebraic_cycle(comps, feeds, q) {
                let names: Vec<&str> = cycle.iter().map(|&i| comps[i].name()).collect();
                let pos = self.at_component(c.name(), 0);
                self.problem_at(
                    pos,
                    c.name(),
                    format!(
                        "loop through {} with no integrator in it: {}",
                        c.label(),
                        names.join(" → ")
                    ),
                    &format!(
                        "a {}'s output may reach its own input only through an integrator",
                        c.label()
                    ),
                );
            }
        }
    }
}

/// Whether each component may lie on a cycle that [`algebraic_cycle`]
/// follows (through algebraic components back to a nonlinear one): found
/// from the strongly connected blocks of the whole graph at once, so the
/// check costs the wires, not the wires times the nonlinear units. A
/// superset: each one marked is confirmed by [`algebraic_cycle`].
fn on_algebraic_cycles(
    comps: &[ComponentSpec],
    feeds: &Feeds,
    behaviours: &[Behaviour],
) -> Vec<bool> {
    let reads: Vec<Vec<usize>> = comps
        .iter()
        .zip(feeds)
        .map(|(c, srcs)| {
            if c.kind().is_open() {
                return Vec::new();
            }
            let latched = c.kind().latched_jacks();
            srcs.iter()
                .enumerate()
                .filter(|(jack, _)| !latched.contains(jack))
                .filter_map(|(_, s)| *s)
                .filter(|&s| {
                    comps[s].kind().is_algebraic()
                        || matches!(behaviours[s], Behaviour::Nonlinear { .. })
                })
                .collect()
        })
        .collect();
    let mut looped = vec![false; comps.len()];
    for block in super::blocks::blocks(&reads) {
        if block.len() > 1 || reads[block[0]].contains(&block[0]) {
            for k in block {
                looped[k] = true;
            }
        }
    }
    looped
}

/// A cycle of algebraic components from `start` back to itself, if any (a
/// latched jack, [`crate::machine::components::Kind::latched_jacks`], breaks
/// a cycle, and so does an open amplifier, whose loop is solved for).
fn algebraic_cycle(comps: &[ComponentSpec], feeds: &Feeds, start: usize) -> Option<Vec<usize>> {
    // Depth-first search upstream through algebraic components.
    let mut stack = vec![(start, 0usize)];
    let mut on_path = vec![false; comps.len()];
    let mut done = vec![false; comps.len()];
    on_path[start] = true;
    while let Some(&mut (node, ref mut next)) = stack.last_mut() {
        let srcs = &feeds[node];
        if *next < srcs.len() {
            let (jack, s) = (*next, srcs[*next]);
            *next += 1;
            let Some(s) = s else { continue };
            if comps[node].kind().is_open() || comps[node].kind().latched_jacks().contains(&jack) {
                continue;
            }
            if s == start {
                // The stack runs upstream; signals flow the other way.
                let mut cycle = vec![start];
                cycle.extend(stack.iter().skip(1).rev().map(|&(n, _)| n));
                cycle.push(start);
                return Some(cycle);
            }
            if comps[s].kind().is_algebraic() && !on_path[s] && !done[s] {
                on_path[s] = true;
                stack.push((s, 0));
            }
        } else {
            on_path[node] = false;
            done[node] = true;
            stack.pop();
        }
    }
    None
}

/// The nonlinear components ordered so each comes after every nonlinear
/// component that feeds it through algebraic components (there is no loop
/// through one: [`Compiler::check_algebraic_loops`]).
pub(super) fn nonlinear_order(
    comps: &[ComponentSpec],
    feeds: &Feeds,
    behaviours: &[Behaviour],
) -> Vec<usize> {
    let is_nonlinear = |i: usize| matches!(behaviours[i], Behaviour::Nonlinear { .. });
    let mut order = Vec::new();
    let mut seen = vec![false; comps.len()];
    // Iterative post-order walk upstream through algebraic components.
    for root in (0..comps.len()).filter(|&i| is_nonlinear(i)) {
        if seen[root] {
            continue;
        }
        seen[root] = true;
        let mut stack = vec![(root, 0usize)];
        while let Some(&mut (node, ref mut next)) = stack.last_mut() {
            if let Some(&s) = feeds[node].get(*next) {
                let jack = *next;
                *next += 1;
                if comps[node].kind().is_open()
                    || comps[node].kind().latched_jacks().contains(&jack)
                {
                    // Read only once the basis is filled (a latch), or
                    // solved for (an open amplifier's inputs).
                    continue;
                }
                // Walk through every element evaluated with the basis:
                // algebraic ones, and sources whose outputs are terms.
                if let Some(s) = s
                    && !seen[s]
                    && (comps[s].kind().is_algebraic() || is_nonlinear(s))
                {
                    seen[s] = true;
                    stack.push((s, 0));
                }
            } else {
                if is_nonlinear(node) {
                    order.push(node);
                }
                stack.pop();
            }
        }
    }
    order
}
