//! Operator rescaling (`anacomp scale`): what a 1960 operator did after an
//! overload. New amplitude scale factors, pot settings and meter pots, so
//! that every amplifier peaks inside ±reference with useful resolution,
//! the physical results unchanged.
//!
//! **Model.** Every component output gets an amplitude factor `s` (its volts
//! become `s ×` its old volts). Each kind says how its output scales
//! ([`Scaling`], from [`crate::machine::components::Kind::scaling`]): a fixed-gain
//! element (summer, inverter, integrator and its IC jack, a switch's
//! signal jacks) carries its inputs' factor, so whatever is wired to it
//! without a pot is tied into one *group* with it (union-find); a pot's
//! setting absorbs the ratio `s_out / s_in`, so a coefficient from group
//! `k` into group `j` changes by `s_j / s_k`; a squarer's output scales as
//! `s²` and a multiplier's as `s₁s₂`; what the board sets in volts (the
//! reference, limiter bounds, function tables, ramps, noise, an IC in
//! volts) holds its group at 1. A parameter's pot (`K1`…, `T`) changes
//! through the parameter's `pot_per_unit`, never its value; a variable's
//! `volts_per_unit` by its amplifier's factor; a criterion's machine weight
//! by `1/s²` of its meter's variable, because the machine reading is
//! `∫ e² dτ` of that variable ([`crate::machine::bookkeeping::machine_readings`]),
//! whatever the meter pot — so the criterion keeps its value.
//!
//! **Choice.** Each group's peak comes from a run recorded on every step at
//! the setting. A group peaking within 30–90 % of the reference (30–90 V)
//! is left alone; any other is given the round factor (1, 2 or 5 × 10ᵏ)
//! that brings its peak closest below 90 %. Then every pot that would pass
//! 1 lowers the factor of the group it feeds (gains are patched on the
//! board: only lowering the far side helps), to the next round factor — or
//! exactly to the pot at 1.0000 for a group that carries no declared
//! variable, such as a meter integrator, whose factor need not be round.
//! Lowering a squarer's output lowers its input. Factors only fall, so this
//! ends; a group the board holds at 1 that would have to fall is an error
//! naming the pot or amplifier and what to repatch.
//!
//! Rescaling is exact on the ideal machine (and the tests check it against
//! the original sheet and the exact Lyapunov values); a machine profile's
//! imperfections (pot digits, offsets, squarer segments) do not scale, and
//! move the results as they always do.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

use crate::machine::board::{self, LoadedBoard, LoadedSheet, ParameterSetting};
use crate::machine::compiler::{self, Settings};
use crate::machine::engine::{self, Run, RunRequest, Stop};
use crate::machine::number::{Quantity, exact, show, tag};
use crate::machine::program::{Program, Scaling};
use crate::machine::setup::Compiled;
use crate::machine::setup::{Origin, ParamValue};
use crate::study::outcome::Outcome;

/// A group peaking at or above this fraction of the reference is in range
/// (30 V on a 100 V machine) …
pub const LOW: f64 = 0.3;
/// … and at or below this one (90 V); a rescaled group peaks as close
/// below it as a round factor allows.
pub const HIGH: f64 = 0.9;
/// A group whose peak is below this fraction of the reference carries
/// nothing at this setting (an autopilot loop at K = 0) and is left alone.
const NOTHING: f64 = 1e-6;
/// Samples kept per channel by the peak run before the recorder halves
/// its rate (the airplane settles within 72 000 steps).
const PEAK_SAMPLES: usize = 1 << 17;
/// Passes over the constraints before giving up (each pass lowers some
/// factor; a board needs a handful).
const MAX_PASSES: usize = 10_000;

/// What one amplifier peaked at, before and after rescaling.
#[derive(Debug, Clone, PartialEq)]
pub struct Peak {
    /// The amplifier.
    pub component: String,
    /// Largest |output| at the original sheet, volts.
    pub before: f64,
    /// Largest |output| at the rescaled sheet, volts.
    pub after: f64,
}

/// A set of outputs that share one amplitude factor, and why it is what
/// it is.
#[derive(Debug, Clone, PartialEq)]
pub struct Group {
    /// Its amplifiers (or, with none, its other outputs), in board order.
    pub members: Vec<String>,
    /// Largest |output| of its amplifiers before, volts.
    pub peak: f64,
    /// The amplifier that peaked there.
    pub peak_at: Option<String>,
    /// The factor: new volts = factor × old volts.
    pub factor: f64,
    /// Why, in one line (`S_Z peaked at 204.4 V: divided by 5`).
    pub why: String,
}

/// What on the sheet changed.
#[derive(Debug, Clone, PartialEq)]
pub enum Item {
    /// A pot set on the sheet; `meter` when it is in a meter's chain.
    Pot {
        /// The pot.
        name: String,
        /// Whether it is a meter pot.
        meter: bool,
    },
    /// A parameter's pot setting per unit.
    PotPerUnit {
        /// The parameter.
        parameter: String,
    },
    /// A parameter's value, written into the sheet from `--set`.
    Value {
        /// The parameter.
        parameter: String,
    },
    /// A variable's scale factor, volts per unit.
    Scale {
        /// The variable.
        variable: String,
    },
    /// A criterion's weight on one meter's machine reading.
    MachineWeight {
        /// The criterion.
        criterion: String,
        /// The meter.
        meter: String,
    },
}

/// One change to the sheet.
#[derive(Debug, Clone, PartialEq)]
pub struct Change {
    /// What changed.
    pub item: Item,
    /// Its old value.
    pub from: f64,
    /// Its new value.
    pub to: f64,
    /// Why, in one line.
    pub why: String,
}

impl Change {
    /// `pot P_QE 0.3789 → 0.9474: …` on one line.
    pub fn line(&self) -> String {
        let what = match &self.item {
            Item::Pot { name, meter: true } => format!("meter pot {name}"),
            Item::Pot { name, meter: false } => format!("pot {name}"),
            Item::PotPerUnit { parameter } => format!("{parameter} pot_per_unit"),
            Item::Value { parameter } => format!("{parameter} value"),
            Item::Scale { variable } => format!("scale {variable}"),
            Item::MachineWeight { criterion, meter } => {
                format!("{criterion} machine weight of {meter}")
            }
        };
        format!(
            "{what} {} → {}: {}",
            show(self.from, Quantity::Factor),
            show(self.to, Quantity::Factor),
            self.why
        )
    }
}

/// A rescaled sheet with what was measured and changed.
#[derive(Debug, Clone)]
pub struct Rescaled {
    /// The new sheet: its text is the RON to write, with a header saying
    /// where it came from; it carries the setting's parameter values. Its
    /// path is [`default_path`]. Compile it with the same `sets`, or none.
    pub sheet: LoadedSheet,
    /// Every amplifier's peak before and after, in board order.
    pub peaks: Vec<Peak>,
    /// Every group of outputs sharing a factor, in board order of their
    /// first member.
    pub groups: Vec<Group>,
    /// The changes to the sheet.
    pub changes: Vec<Change>,
    /// How the run at the original sheet ended.
    pub before: Outcome,
    /// How the run at the rescaled sheet ended (valid: it ended as its
    /// board means to, nothing overloaded).
    pub after: Outcome,
}

/// Why a sheet cannot be rescaled.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ScaleError {
    /// The board and sheet refuse the setting (the compiler's problems).
    #[error("{0}")]
    Setting(String),
    /// The run at the setting diverges: there is nothing to scale.
    #[error(
        "the run at this setting diverges (at τ = {} macsecs, {component} reached {} V): no scaling keeps a diverging machine inside ±{} V",
        show(*at, Quantity::Time),
        show(*value, Quantity::Volts),
        exact(*reference)
    )]
    Diverged {
        /// When, macsecs.
        at: f64,
        /// The amplifier that diverged.
        component: String,
        /// Its value then, volts (the divergence limit it passed).
        value: f64,
        /// The machine's reference, volts.
        reference: f64,
    },
    /// No rescaling fits the board as patched: what to repatch.
    #[error("cannot rescale: {0}")]
    Board(String),
}

/// Rescales `sheet` for `board` at the parameter values `sets` (on top of
/// the sheet's): runs the setting recording every output, chooses every
/// group's factor, writes the new sheet, and runs it to confirm that no
/// amplifier overloads. An error says what cannot be done: a setting the
/// board refuses, a run that diverges, or a group that would have to be
/// rescaled against the board (the amplifier or pot, and what to repatch).
pub fn rescale(
    board: &LoadedBoard,
    sheet: &LoadedSheet,
    sets: &[(String, f64)],
) -> Result<Rescaled, ScaleError> {
    let compile = |s: &LoadedSheet| {
        let settings = Settings {
            sheet: Some(s),
            sets: sets.to_vec(),
            ..Settings::default()
        };
        compiler::compile(board, &settings)
    };
    let p = compile(sheet).map_err(|e| ScaleError::Setting(e.to_string()))?;
    let (run, before) = peak_run(&p)?;
    let mut model = Model::new(&p, &before);
    model.choose()?;
    let setting = setting_text(&p);
    let (new, changes) = model.sheet(board, sheet, &setting);
    let header = model.header(board, sheet, &setting);
    // What is written must read back and compile: the sheet's values are
    // checked as any sheet's are.
    let path = default_path(&sheet.source.path, &setting_tags(&p));
    let loaded = board::sheet_text(&new, &header)
        .map_err(|e| e.to_string())
        .and_then(|text| board::parse_sheet(&text, &path).map_err(|e| e.to_string()))
        .map_err(ScaleError::Board)?;
    let q = compile(&loaded)
        .map_err(|e| ScaleError::Board(format!("the rescaled sheet is refused: {e}")))?;
    let (after_run, after) = peak_run(&q)?;
    if let Some(o) = after_run.overloads.first() {
        return Err(ScaleError::Board(format!(
            "after rescaling, {} still overloads ({} V)",
            q.components[o.component].name,
            show(o.peak, Quantity::Volts)
        )));
    }
    let peaks = p
        .components
        .iter()
        .enumerate()
        .filter(|(_, c)| c.amplifier)
        .map(|(i, c)| Peak {
            component: c.name.clone(),
            before: before[i],
            after: after[i],
        })
        .collect();
    Ok(Rescaled {
        sheet: loaded,
        peaks,
        groups: model.groups(),
        changes,
        before: Outcome::of(&p, &run),
        after: Outcome::of(&q, &after_run),
    })
}

/// The file a rescaled sheet is written to by default: beside `sheet`,
/// named after it with the setting's tags and `-scaled`:
/// `cruise-scaled.ron`, `cruise-K4=99855-scaled.ron`.
pub fn default_path(sheet: &Path, tags: &[String]) -> PathBuf {
    let stem = sheet
        .file_stem()
        .map_or("sheet".into(), |s| s.to_string_lossy().into_owned());
    let mut parts = vec![stem];
    parts.extend(tags.iter().cloned());
    parts.push("scaled".into());
    sheet.with_file_name(format!("{}.ron", parts.join("-")))
}

/// The tags of the parameters set on top of the sheet (`K4=99855`), in
/// the board's order.
pub fn setting_tags(p: &Compiled) -> Vec<String> {
    set_parameters(p).map(|q| tag(&q.name, q.value)).collect()
}

/// The parameters set on top of the sheet.
fn set_parameters(p: &Compiled) -> impl Iterator<Item = &ParamValue> {
    p.setup
        .parameters
        .iter()
        .filter(|q| q.origin == Origin::Set)
}

/// `K4 = 99855`, or the sheet's own setting.
fn setting_text(p: &Compiled) -> String {
    let sets: Vec<String> = set_parameters(p)
        .map(|q| format!("{} = {}", q.name, exact(q.value)))
        .collect();
    if sets.is_empty() {
        "the sheet's own setting".into()
    } else {
        sets.join(", ")
    }
}

/// Runs `p` recording every output on every step, and gives each
/// component's largest |output| (the overload watch's exact peaks
/// included); refuses a run that diverges.
fn peak_run(p: &Program) -> Result<(Run, Vec<f64>), ScaleError> {
    let mut request = RunRequest::new(p);
    request.channels = (0..p.components.len()).collect();
    request.options.record_interval = request.options.step;
    request.max_samples = PEAK_SAMPLES;
    let run = engine::run_with(p, &request);
    if let Stop::Diverged {
        at,
        component,
        value,
    } = run.stop
    {
        return Err(ScaleError::Diverged {
            at,
            component: p.components[component].name.clone(),
            value,
            reference: p.reference,
        });
    }
    let mut peak = vec![0.0f64; p.components.len()];
    for (&c, values) in run.trace.channels.iter().zip(&run.trace.values) {
        peak[c] = values.iter().fold(0.0, |m, v| m.max(v.abs()));
    }
    for o in &run.overloads {
        peak[o.component] = peak[o.component].max(o.peak.abs());
    }
    Ok((run, peak))
}

/// The groups of components that share one scale factor (joined by a
/// shared scaling, or by a parameter's two pots): each component's group,
/// and each group's members, numbered in board order.
fn groups(p: &Compiled) -> (Vec<usize>, Vec<Vec<usize>>) {
    let n = p.components.len();
    let mut uf = UnionFind((0..n).collect());
    for (i, c) in p.components.iter().enumerate() {
        if let Scaling::Shared(jacks) = &c.scaling {
            for &j in jacks {
                uf.union(i, c.feeds[j]);
            }
        }
    }
    // A parameter's two pots share one pot_per_unit, so one ratio.
    for q in &p.setup.parameters {
        let pots: Vec<usize> = std::iter::once(&q.pot)
            .chain(&q.negative_pot)
            .filter_map(|name| p.find(name))
            .collect();
        if let [a, b] = pots[..] {
            uf.union(a, b);
            uf.union(p.components[a].feeds[0], p.components[b].feeds[0]);
        }
    }
    let mut dense: BTreeMap<usize, usize> = BTreeMap::new();
    let mut members: Vec<Vec<usize>> = Vec::new();
    let mut group_of = vec![0; n];
    for (i, g) in group_of.iter_mut().enumerate() {
        let root = uf.find(i);
        let next = dense.len();
        *g = *dense.entry(root).or_insert(next);
        if *g == members.len() {
            members.push(Vec::new());
        }
        members[*g].push(i);
    }
    (group_of, members)
}

/// Which component holds each group's factor at 1 (if any), the product
/// relations between groups, and the pots between them.
fn links(
    p: &Compiled,
    group_of: &[usize],
    ng: usize,
) -> (Vec<Option<usize>>, Vec<Relation>, Vec<PotLink>) {
    let mut fixed: Vec<Option<usize>> = vec![None; ng];
    let mut relations = Vec::new();
    let mut pots = Vec::new();
    // A sheet gives only a parameter's first pot its pot_per_unit, so the
    // further pots it drives (`also`) keep the board's scale at both ends.
    let also: Vec<&str> = p
        .setup
        .parameters
        .iter()
        .flat_map(|q| q.also.iter().flat_map(|d| d.pots()))
        .collect();
    for (i, c) in p.components.iter().enumerate() {
        match &c.scaling {
            Scaling::Adjustable if also.contains(&c.name.as_str()) => {
                for g in [group_of[i], group_of[c.feeds[0]]] {
                    fixed[g].get_or_insert(i);
                }
            }
            Scaling::Fixed => {
                for g in std::iter::once(i)
                    .chain(c.feeds.iter().copied())
                    .map(|k| group_of[k])
                {
                    fixed[g].get_or_insert(i);
                }
            }
            Scaling::Product(jacks) => relations.push(Relation {
                out: group_of[i],
                inputs: jacks.iter().map(|&j| group_of[c.feeds[j]]).collect(),
                component: i,
            }),
            Scaling::Adjustable => pots.push(PotLink {
                component: i,
                from: group_of[c.feeds[0]],
                into: group_of[i],
                setting: p
                    .setup
                    .pots
                    .iter()
                    .find(|(name, _, _)| *name == c.name)
                    .map_or(c.inputs[0].1, |(_, v, _)| *v),
            }),
            Scaling::Shared(_) => {}
        }
    }
    (fixed, relations, pots)
}

/// Each group's peak amplifier output, and the amplifier it is on.
fn group_peaks(
    p: &Compiled,
    group_of: &[usize],
    peaks: &[f64],
    ng: usize,
) -> (Vec<f64>, Vec<Option<usize>>) {
    let mut peak = vec![0.0f64; ng];
    let mut peak_at = vec![None; ng];
    for (i, c) in p.components.iter().enumerate() {
        let g = group_of[i];
        if c.amplifier && (peak_at[g].is_none() || peaks[i] > peak[g]) {
            peak[g] = peaks[i];
            peak_at[g] = Some(i);
        }
    }
    (peak, peak_at)
}

/// Union-find over component indices.
struct UnionFind(Vec<usize>);

impl UnionFind {
    fn find(&mut self, i: usize) -> usize {
        let mut r = i;
        while self.0[r] != r {
            r = self.0[r];
        }
        let mut j = i;
        while self.0[j] != r {
            j = std::mem::replace(&mut self.0[j], r);
        }
        r
    }

    fn union(&mut self, a: usize, b: usize) {
        let (a, b) = (self.find(a), self.find(b));
        // The lower index stays the root: groups keep board order.
        if a != b {
            self.0[a.max(b)] = a.min(b);
        }
    }
}

/// What sets a group's factor.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Role {
    /// Chosen here.
    Free,
    /// Held at 1 by this component.
    Fixed(usize),
    /// The product of a relation's inputs' factors.
    Derived(usize),
}

/// `factor(out) = Π factor(inputs)`: a squarer or multiplier.
struct Relation {
    out: usize,
    inputs: Vec<usize>,
    component: usize,
}

/// A pot between two groups.
struct PotLink {
    component: usize,
    from: usize,
    into: usize,
    setting: f64,
}

/// A lowering the board does not allow: this group is held by this
/// component.
struct Blocked {
    group: usize,
    by: usize,
}

/// The groups, their relations and pots, and the factors being chosen.
struct Model<'p> {
    p: &'p Compiled,
    group_of: Vec<usize>,
    members: Vec<Vec<usize>>,
    role: Vec<Role>,
    relations: Vec<Relation>,
    /// Relations in an order where each comes after those it reads.
    order: Vec<usize>,
    pots: Vec<PotLink>,
    peak: Vec<f64>,
    peak_at: Vec<Option<usize>>,
    carries_variable: Vec<bool>,
    factor: Vec<f64>,
    /// Why the factor was first chosen.
    desire: Vec<String>,
    /// What lowered it since, if anything.
    limit: Vec<Option<String>>,
}

impl<'p> Model<'p> {
    fn new(p: &'p Compiled, peaks: &[f64]) -> Self {
        let (group_of, members) = groups(p);
        let ng = members.len();
        let (mut fixed, relations, pots) = links(p, &group_of, ng);
        hold_conflicts(&relations, &mut fixed);
        let mut role: Vec<Role> = fixed
            .iter()
            .map(|f| f.map_or(Role::Free, Role::Fixed))
            .collect();
        for (r, rel) in relations.iter().enumerate() {
            if role[rel.out] == Role::Free {
                role[rel.out] = Role::Derived(r);
            }
        }
        let order = relation_order(&relations, &role);
        let (peak, peak_at) = group_peaks(p, &group_of, peaks, ng);
        let mut carries_variable = vec![false; ng];
        for v in &p.variables {
            carries_variable[group_of[v.at]] = true;
        }
        Model {
            p,
            group_of,
            members,
            role,
            relations,
            order,
            pots,
            peak,
            peak_at,
            carries_variable,
            factor: vec![1.0; ng],
            desire: vec![String::new(); ng],
            limit: vec![None; ng],
        }
    }

    /// The name a group goes by: its peaking amplifier, or its first
    /// output.
    fn name(&self, g: usize) -> &str {
        let c = self.peak_at[g].unwrap_or(self.members[g][0]);
        &self.p.components[c].name
    }

    /// Chooses every factor, or says why the board does not allow it.
    fn choose(&mut self) -> Result<(), ScaleError> {
        let reference = self.p.reference;
        for g in 0..self.members.len() {
            let (peak, name) = (self.peak[g], self.name(g).to_string());
            self.desire[g] = match self.role[g] {
                Role::Fixed(by) => {
                    if peak > reference {
                        return Err(ScaleError::Board(self.held_overload(g, by)));
                    }
                    format!("held at its scale by {}", self.holder(by))
                }
                Role::Derived(r) => {
                    let c = &self.p.components[self.relations[r].component];
                    format!("follows its inputs through {} {}", c.kind, c.name)
                }
                Role::Free if self.peak_at[g].is_none() => "no amplifier: left alone".into(),
                Role::Free if peak < NOTHING * reference => {
                    "carries nothing at this setting: left alone".into()
                }
                Role::Free if (LOW * reference..=HIGH * reference).contains(&peak) => format!(
                    "{name} peaked at {} V, inside {}–{} V: left alone",
                    show(peak, Quantity::Volts),
                    show(LOW * reference, Quantity::Factor),
                    show(HIGH * reference, Quantity::Factor)
                ),
                Role::Free => {
                    let f = round_at_most(HIGH * reference / peak);
                    self.factor[g] = f;
                    format!(
                        "{name} peaked at {} V: {}",
                        show(peak, Quantity::Volts),
                        verb(f)
                    )
                }
            };
        }
        self.derive();
        for _ in 0..MAX_PASSES {
            if !self.pass()? {
                return Ok(());
            }
        }
        Err(ScaleError::Board(format!(
            "the scale factors did not settle in {MAX_PASSES} passes over the pots"
        )))
    }

    /// One pass over the constraints; whether it lowered anything.
    fn pass(&mut self) -> Result<bool, ScaleError> {
        let mut lowered = false;
        for k in 0..self.pots.len() {
            let PotLink {
                component,
                from,
                into,
                setting,
            } = self.pots[k];
            let need = setting * (self.factor[into] / self.factor[from]);
            if need <= 1.0 {
                continue;
            }
            let pot = &self.p.components[component];
            let source = &self.p.components[pot.feeds[0]].name;
            let reason = format!(
                "pot {} from {source} ({}) would need {} at {}",
                pot.name,
                factor_text(self.factor[from]),
                show(need, Quantity::Pot),
                factor_text(self.factor[into])
            );
            self.lower(into, self.factor[from] / setting, &reason)
                .map_err(|b| ScaleError::Board(self.blocked_pot(b, component, need)))?;
            lowered = true;
        }
        let reference = self.p.reference;
        for g in 0..self.members.len() {
            let predicted = self.peak[g] * self.factor[g];
            if !matches!(self.role[g], Role::Derived(_)) || predicted <= HIGH * reference {
                continue;
            }
            let reason = format!(
                "{} would peak at {} V",
                self.name(g),
                show(predicted, Quantity::Volts)
            );
            // A failed lowering changes nothing; within the reference it
            // may stay where it is.
            match self.lower(g, HIGH * reference / self.peak[g], &reason) {
                Ok(()) => lowered = true,
                Err(b) if predicted > reference => {
                    return Err(ScaleError::Board(format!(
                        "{reason}, beyond ±{} V, and its input {} cannot be scaled down: {} holds it at the board's scale; repatch: lower the gain or the board's own setting ahead of {}",
                        exact(reference),
                        self.name(b.group),
                        self.holder(b.by),
                        self.name(g)
                    )));
                }
                Err(_) => {}
            }
        }
        Ok(lowered)
    }

    /// Lowers group `g`'s factor to at most `limit` (strictly below what
    /// it was), giving `reason`; a derived group lowers an input.
    fn lower(&mut self, g: usize, limit: f64, reason: &str) -> Result<(), Blocked> {
        match self.role[g] {
            Role::Fixed(by) => Err(Blocked { group: g, by }),
            Role::Free => {
                let now = self.factor[g];
                // Round factors for declared variables; a group with none
                // (a meter integrator) takes its pot to exactly 1.
                let round = self.carries_variable[g];
                let mut f = if round { round_at_most(limit) } else { limit };
                if f >= now {
                    f = if round {
                        round_at_most(now.next_down())
                    } else {
                        now.next_down()
                    };
                }
                self.factor[g] = f;
                self.limit[g] = Some(format!("{reason}: {}", verb(f)));
                self.derive();
                Ok(())
            }
            Role::Derived(r) => {
                let shrink = limit / self.factor[g];
                let inputs = self.relations[r].inputs.clone();
                let mut blocked = None;
                for &i in &inputs {
                    let times = inputs.iter().filter(|&&k| k == i).count() as f64;
                    let why = format!("{reason}, so its input {}", self.name(i));
                    match self.lower(i, self.factor[i] * shrink.powf(1.0 / times), &why) {
                        Ok(()) => return Ok(()),
                        Err(b) => blocked = Some(b),
                    }
                }
                Err(blocked.unwrap_or(Blocked {
                    group: g,
                    by: self.relations[r].component,
                }))
            }
        }
    }

    /// Every derived factor from its relation's inputs.
    fn derive(&mut self) {
        for &r in &self.order {
            let rel = &self.relations[r];
            self.factor[rel.out] = rel.inputs.iter().map(|&i| self.factor[i]).product();
        }
    }

    /// `limiter L, whose volts the board sets`.
    fn holder(&self, by: usize) -> String {
        let c = &self.p.components[by];
        format!("{} {}, whose volts the board sets", c.kind, c.name)
    }

    fn held_overload(&self, g: usize, by: usize) -> String {
        format!(
            "{} peaks at {} V, beyond ±{} V, and cannot be rescaled: {} holds its group at the board's scale; repatch: lower the gain or the board's own setting ahead of {}",
            self.name(g),
            show(self.peak[g], Quantity::Volts),
            exact(self.p.reference),
            self.holder(by),
            self.name(g)
        )
    }

    fn blocked_pot(&self, b: Blocked, pot: usize, need: f64) -> String {
        let c = &self.p.components[pot];
        format!(
            "pot {} would have to be set to {}, above 1.0000, and {} cannot be scaled down: {} holds it at the board's scale; repatch: give {} gain 10 after it (move its cord to a gain-10 input, where it would read {}, or put a gain-10 summer after it)",
            c.name,
            show(need, Quantity::Pot),
            self.name(b.group),
            self.holder(b.by),
            c.name,
            show(need / 10.0, Quantity::Pot)
        )
    }

    /// The groups as reported.
    fn groups(&self) -> Vec<Group> {
        (0..self.members.len())
            .map(|g| {
                let amps: Vec<String> = self.members[g]
                    .iter()
                    .filter(|&&i| self.p.components[i].amplifier)
                    .map(|&i| self.p.components[i].name.clone())
                    .collect();
                let members = if amps.is_empty() {
                    self.members[g]
                        .iter()
                        .map(|&i| self.p.components[i].name.clone())
                        .collect()
                } else {
                    amps
                };
                let why = self.group_why(g);
                Group {
                    members,
                    peak: self.peak[g],
                    peak_at: self.peak_at[g].map(|i| self.p.components[i].name.clone()),
                    factor: self.factor[g],
                    why,
                }
            })
            .collect()
    }

    /// The ratio a pot's setting changes by.
    fn ratio(&self, pot: &PotLink) -> f64 {
        self.factor[pot.into] / self.factor[pot.from]
    }

    /// A pot's one-line reason: the groups on either side.
    fn pot_why(&self, pot: &PotLink) -> String {
        let c = &self.p.components[pot.component];
        let source = &self.p.components[c.feeds[0]].name;
        let fed = self
            .p
            .components
            .iter()
            .find(|d| d.feeds.contains(&pot.component))
            .map_or(c.name.as_str(), |d| d.name.as_str());
        format!(
            "{} for {fed} ({}) fed from {source} ({})",
            factor_text(self.ratio(pot)),
            factor_text(self.factor[pot.into]),
            factor_text(self.factor[pot.from])
        )
    }

    /// A group's factor and why, in one line.
    fn group_why(&self, g: usize) -> String {
        match &self.limit[g] {
            Some(l) => format!("{}; {l}", self.desire[g]),
            None => self.desire[g].clone(),
        }
    }

    /// The new sheet and its changes.
    fn sheet(
        &self,
        board: &LoadedBoard,
        old: &LoadedSheet,
        setting: &str,
    ) -> (board::PotSheet, Vec<Change>) {
        let mut sheet = old.sheet.clone();
        sheet.title = format!("{}, rescaled at {setting}", old.sheet.title);
        let mut changes = Vec::new();
        self.pot_changes(&mut sheet, &mut changes);
        self.parameter_changes(board, old, &mut sheet, &mut changes);
        self.scale_changes(&mut sheet, &mut changes);
        self.weight_changes(&mut sheet, &mut changes);
        (sheet, changes)
    }

    /// Rescales the pots no parameter drives (and that are set and change).
    fn pot_changes(&self, sheet: &mut board::PotSheet, changes: &mut Vec<Change>) {
        let p = self.p;
        let meter_pots: BTreeSet<&str> = p
            .meters
            .iter()
            .flat_map(|m| m.before_squarer.iter().chain(&m.after_squarer))
            .filter_map(|l| match l {
                crate::machine::program::Link::Pot { name, .. } => Some(name.as_str()),
                _ => None,
            })
            .collect();
        let driven = |name: &str| {
            p.setup
                .parameters
                .iter()
                .position(|q| q.pots().iter().any(|pot| pot == name))
        };
        for pot in &self.pots {
            let name = &p.components[pot.component].name;
            let ratio = self.ratio(pot);
            if driven(name).is_some() || ratio == 1.0 || pot.setting == 0.0 {
                continue;
            }
            let to = tidy(pot.setting * ratio);
            sheet.pots.insert(name.clone(), to);
            changes.push(Change {
                item: Item::Pot {
                    name: name.clone(),
                    meter: meter_pots.contains(name.as_str()),
                },
                from: pot.setting,
                to,
                why: self.pot_why(pot),
            });
        }
    }

    /// Rescales each parameter's pot per unit, and writes into the sheet the
    /// value rescaled for where it differs from the old sheet's.
    fn parameter_changes(
        &self,
        board: &LoadedBoard,
        old: &LoadedSheet,
        sheet: &mut board::PotSheet,
        changes: &mut Vec<Change>,
    ) {
        let p = self.p;
        let unset = Settings {
            sheet: Some(old),
            ..Settings::default()
        };
        let sheet_values = compiler::parameter_table(&board.file, &unset);
        for q in &p.setup.parameters {
            let Some(pot) = self
                .pots
                .iter()
                .find(|k| p.components[k.component].name == q.pot)
            else {
                continue;
            };
            let ppu = fitting_pot_per_unit(q, tidy(q.pot_per_unit * self.ratio(pot)));
            let old_value = sheet_values
                .iter()
                .find(|b| b.name == q.name)
                .map_or(q.value, |b| b.value);
            if old_value != q.value {
                changes.push(Change {
                    item: Item::Value {
                        parameter: q.name.clone(),
                    },
                    from: old_value,
                    to: q.value,
                    why: "the setting rescaled for, written into the sheet".into(),
                });
            }
            if ppu != q.pot_per_unit {
                changes.push(Change {
                    item: Item::PotPerUnit {
                        parameter: q.name.clone(),
                    },
                    from: q.pot_per_unit,
                    to: ppu,
                    why: format!("its pot {}: {}", q.pot, self.pot_why(pot)),
                });
            }
            if ppu != q.pot_per_unit || old_value != q.value {
                sheet.parameters.insert(
                    q.name.clone(),
                    ParameterSetting {
                        value: q.value,
                        pot_per_unit: ppu,
                    },
                );
            }
        }
    }

    /// Rescales the variables' scale factors in groups whose factor changes.
    fn scale_changes(&self, sheet: &mut board::PotSheet, changes: &mut Vec<Change>) {
        let p = self.p;
        for v in &p.variables {
            let g = self.group_of[v.at];
            if self.factor[g] == 1.0 {
                continue;
            }
            let to = tidy(v.volts_per_unit * self.factor[g]);
            sheet.scales.insert(v.name.clone(), to);
            changes.push(Change {
                item: Item::Scale {
                    variable: v.name.clone(),
                },
                from: v.volts_per_unit,
                to,
                why: format!(
                    "{} on {}: {}",
                    crate::machine::units::volts_per(&v.unit),
                    p.components[v.at].name,
                    self.group_why(g)
                ),
            });
        }
    }

    /// Rescales the criteria's machine weights so each keeps its value as its
    /// meter's reading scales with the factor squared.
    fn weight_changes(&self, sheet: &mut board::PotSheet, changes: &mut Vec<Change>) {
        let p = self.p;
        for criterion in &mut sheet.criteria {
            for (meter, w) in criterion.machine_weights.iter_mut() {
                let Some(m) = p.meters.iter().find(|m| &m.name == meter) else {
                    continue;
                };
                let g = self.group_of[p.variables[m.variable].at];
                let f = self.factor[g];
                if f == 1.0 {
                    continue;
                }
                let to = tidy(*w / (f * f));
                changes.push(Change {
                    item: Item::MachineWeight {
                        criterion: criterion.name.clone(),
                        meter: meter.clone(),
                    },
                    from: *w,
                    to,
                    why: format!(
                        "the reading ∫e²dτ of {} scales by ({})², so {} keeps its value",
                        p.variables[m.variable].name,
                        factor_text(f),
                        criterion.name
                    ),
                });
                *w = to;
            }
        }
    }

    /// The new sheet's comment header.
    fn header(&self, board: &LoadedBoard, sheet: &LoadedSheet, setting: &str) -> Vec<String> {
        let mut lines = vec![
            format!(
                "Rescaled by anacomp (`anacomp scale`) from the pot sheet {} for {},",
                sheet.source.path.display(),
                board.source.path.display()
            ),
            format!("at {setting}, from the peaks of a run recorded on every step."),
            "Amplitude factors (new volts = factor × old volts):".into(),
        ];
        for g in self.groups().iter().filter(|g| g.factor != 1.0) {
            lines.push(format!(
                "  {} {}: {}",
                factor_text(g.factor),
                g.members.join(", "),
                g.why
            ));
        }
        lines
    }
}

/// Holds at 1 what cannot be derived consistently: a relation's inputs when
/// its output is held, an output of two relations, and a relation whose
/// output feeds back into its own inputs through other relations.
fn hold_conflicts(relations: &[Relation], fixed: &mut [Option<usize>]) {
    loop {
        let mut changed = false;
        let mut hold = |g: usize, by: usize, fixed: &mut [Option<usize>]| {
            if fixed[g].is_none() {
                fixed[g] = Some(by);
                changed = true;
            }
        };
        for (r, rel) in relations.iter().enumerate() {
            if let Some(by) = fixed[rel.out] {
                for &i in &rel.inputs {
                    hold(i, by, fixed);
                }
            } else if relations[..r].iter().any(|o| o.out == rel.out)
                || feeds_back(relations, fixed, rel.out)
            {
                hold(rel.out, rel.component, fixed);
            }
        }
        if !changed {
            return;
        }
    }
}

/// Whether group `g` reaches itself through relations whose outputs are
/// not held.
fn feeds_back(relations: &[Relation], fixed: &[Option<usize>], g: usize) -> bool {
    let mut seen = BTreeSet::new();
    let mut stack = vec![g];
    while let Some(h) = stack.pop() {
        for rel in relations
            .iter()
            .filter(|r| fixed[r.out].is_none() && r.inputs.contains(&h))
        {
            if rel.out == g {
                return true;
            }
            if seen.insert(rel.out) {
                stack.push(rel.out);
            }
        }
    }
    false
}

/// The derived relations in an order where each comes after those whose
/// outputs it reads (there is no cycle among them: [`hold_conflicts`]).
fn relation_order(relations: &[Relation], role: &[Role]) -> Vec<usize> {
    let derived: Vec<usize> = (0..relations.len())
        .filter(|&r| role[relations[r].out] == Role::Derived(r))
        .collect();
    let mut order = Vec::new();
    let mut placed = vec![false; relations.len()];
    loop {
        let before = order.len();
        for &r in &derived {
            let ready = relations[r].inputs.iter().all(|&i| match role[i] {
                Role::Derived(k) => placed[k],
                _ => true,
            });
            if !placed[r] && ready {
                placed[r] = true;
                order.push(r);
            }
        }
        if order.len() == before {
            return order;
        }
    }
}

/// The largest round factor (1, 2 or 5 × 10ᵏ) at most `x` (positive).
fn round_at_most(x: f64) -> f64 {
    let e = x.log10().floor() as i32;
    (e - 1..=e + 1)
        .flat_map(|k| [1.0, 2.0, 5.0].map(|m| power_of_ten(m, k)))
        .filter(|&f| f <= x)
        .fold(f64::MIN_POSITIVE, f64::max)
}

/// `m × 10ᵏ`, exact for round factors (division by an exact power for
/// negative `k`).
fn power_of_ten(m: f64, k: i32) -> f64 {
    if k >= 0 {
        m * 10f64.powi(k)
    } else {
        m / 10f64.powi(-k)
    }
}

/// `v` to 12 significant digits: the products of the rescaling without
/// their last bits of rounding (`0.05 × 0.2` is written `0.01`), which
/// moves a result by less than 10⁻¹².
fn tidy(v: f64) -> f64 {
    format!("{v:.11e}").parse().unwrap_or(v)
}

/// A factor as an operator says it: `×20`, `÷5`, `×1`, `÷1.89474`.
pub fn factor_text(f: f64) -> String {
    if f >= 1.0 {
        format!("×{}", show(f, Quantity::Factor))
    } else {
        format!("÷{}", show(1.0 / f, Quantity::Factor))
    }
}

/// `multiplied by 20`, `divided by 5`, `left at ×1`.
fn verb(f: f64) -> String {
    if f == 1.0 {
        return "left at ×1".into();
    }
    let text = factor_text(f);
    match text.strip_prefix('×') {
        Some(m) => format!("multiplied by {m}"),
        None => format!("divided by {}", text.trim_start_matches('÷')),
    }
}

/// `ppu`, nudged down by rounding's last bit where the parameter's setting
/// would otherwise pass 1 (the pot's new setting, by the same ratio, is
/// at most 1).
fn fitting_pot_per_unit(q: &ParamValue, ppu: f64) -> f64 {
    let mut ppu = ppu;
    let over = |ppu: f64| {
        ParamValue {
            pot_per_unit: ppu,
            ..q.clone()
        }
        .pot_settings()
        .iter()
        .any(|(_, k)| *k > 1.0)
    };
    while over(ppu) {
        ppu = ppu.next_down();
    }
    ppu
}
