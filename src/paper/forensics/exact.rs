//! The exact linear analysis as a fast [`Evaluator`] of hypotheses.
//!
//! By Cramer's rule every entry of the dynamics `A`, the initial state `z0`
//! and each meter's weights and rows, times the determinant of the board's
//! algebraic network ([`Program::network_determinant`]), is of degree at
//! most one in each pot's setting; each gain sets one pot in proportion,
//! and a reciprocal parameter (`1/T`) one pot in proportion to its inverse.
//! So a [`Model`] compiles the board once at each corner of the box of the
//! gains K1–K4 and the hypothesis' pots, checks the interpolation against a
//! direct compilation at an off-corner point, and then evaluates any gains
//! and factors by multilinear interpolation and one Lyapunov solve, with no
//! compilation. Where the check fails it compiles every setting instead
//! ([`Model::interpolated`] says which).
//!
//! A sheet may carry a machine profile ([`crate::machine::profile`]): the
//! imperfections that keep the equations linear (pot loading, a summer's
//! finite gain, a leak) are in the compiled coefficients; squarers of
//! diode segments, which feed only the meters, are followed along the
//! free motion itself ([`Segments`]), since no Gramian gives the integral
//! of a segmented square.

use nalgebra::{DMatrix, DVector};

use crate::analysis::linear::{LinearModel, Lyapunov, MeterTerm};
use crate::machine::board::{LoadedBoard, LoadedSheet};
use crate::machine::bookkeeping;
use crate::machine::compiler::{Settings, compile};
use crate::machine::program::Program;
use crate::machine::setup::Compiled;
use crate::machine::setup::Law;
use crate::paper::{Evaluator, Point};
use crate::study::{GAINS, sets_of};

use super::ForensicsError;
use super::hypothesis::{self, Element};

/// The parts of a linear model, each times the network determinant `det`:
/// `A`, `z0`, and per meter the `(w, l_a, l_b)` of the products it
/// integrates.
#[derive(Debug, Clone)]
struct Parts {
    det: f64,
    a: DMatrix<f64>,
    z0: DVector<f64>,
    meters: Vec<Vec<MeterTerm>>,
}

impl Parts {
    fn of(p: &Program, lin: &LinearModel) -> Self {
        let d = p.network_determinant;
        Parts {
            det: d,
            a: &lin.a * d,
            z0: &lin.z0 * d,
            meters: lin
                .meters
                .iter()
                .map(|terms| {
                    terms
                        .iter()
                        .map(|(w, la, lb)| (w * d, la * d, lb * d))
                        .collect()
                })
                .collect(),
        }
    }

    /// The parts themselves: each divided by the determinant.
    fn normalised(mut self) -> Self {
        let s = 1.0 / self.det;
        self.a *= s;
        self.z0 *= s;
        for terms in &mut self.meters {
            for (w, la, lb) in terms {
                *w *= s;
                *la *= s;
                *lb *= s;
            }
        }
        self.det = 1.0;
        self
    }

    fn zero_like(&self) -> Self {
        Parts {
            det: 0.0,
            a: self.a.map(|_| 0.0),
            z0: self.z0.map(|_| 0.0),
            meters: self
                .meters
                .iter()
                .map(|t| {
                    t.iter()
                        .map(|(_, a, b)| (0.0, a.map(|_| 0.0), b.map(|_| 0.0)))
                        .collect()
                })
                .collect(),
        }
    }

    fn same_shape(&self, o: &Parts) -> bool {
        self.a.shape() == o.a.shape()
            && self.meters.len() == o.meters.len()
            && self
                .meters
                .iter()
                .zip(&o.meters)
                .all(|(a, b)| a.len() == b.len())
    }

    /// `self += s · o`.
    fn add(&mut self, s: f64, o: &Parts) {
        self.det += o.det * s;
        self.a.zip_apply(&o.a, |x, y| *x += s * y);
        self.z0.axpy(s, &o.z0, 1.0);
        for (m, n) in self.meters.iter_mut().zip(&o.meters) {
            for ((w, a, b), (v, c, d)) in m.iter_mut().zip(n) {
                *w += v * s;
                a.axpy(s, c, 1.0);
                b.axpy(s, d, 1.0);
            }
        }
    }

    /// The largest entry difference from `o`, relative to the largest entry.
    fn distance(&self, o: &Parts) -> f64 {
        let mut diff: f64 = (&self.a - &o.a).amax().max((&self.z0 - &o.z0).amax());
        let mut size: f64 = self.a.amax().max(self.z0.amax());
        for (m, n) in self.meters.iter().zip(&o.meters) {
            for ((w, a, b), (v, c, d)) in m.iter().zip(n) {
                diff = diff
                    .max((w - v).abs())
                    .max((a - c).amax())
                    .max((b - d).amax());
                size = size.max(w.abs()).max(a.amax()).max(b.amax());
            }
        }
        diff / size.max(f64::MIN_POSITIVE)
    }

    /// The Gramian `X_z` solving `A X + X Aᵀ + z0 z0ᵀ = 0`
    /// ([`Lyapunov`], Bartels–Stewart on the real Schur form); `None` if `A`
    /// is not stable (an eigenvalue of the Schur form with a real part not
    /// negative).
    fn gramian(&self) -> Option<DMatrix<f64>> {
        let lyap = Lyapunov::new(&self.a)?;
        if !lyap.stable() {
            return None;
        }
        let x = lyap.solve(&(&self.z0 * self.z0.transpose()));
        x.iter().all(|v| v.is_finite()).then_some(x)
    }

    /// The meters' volts through squarers of diode segments: the free
    /// motion `z(τ) = e^{Aτ} z0` sampled every [`SAMPLE_STEPS`] board steps, each
    /// squarer's input taken through the segmented law, integrated by
    /// Simpson's rule over pairs of steps until every meter changes by at
    /// most the settle tolerance over a settle window (the machine's settle
    /// rule) or the board's longest run ends. A product that is not a
    /// square (`l_a ≠ l_b`) keeps its Gramian value from `x`.
    fn segmented_volts(&self, x: &DMatrix<f64>, seg: &Segments) -> Vec<f64> {
        let h = seg.step;
        let phi = (&self.a * h).exp();
        let squares: Vec<Vec<(f64, &DVector<f64>)>> = self
            .meters
            .iter()
            .map(|t| {
                t.iter()
                    .filter(|(_, a, b)| a == b)
                    .map(|(w, a, _)| (*w, a))
                    .collect()
            })
            .collect();
        let rate = |z: &DVector<f64>, into: &mut [f64]| {
            for (r, t) in into.iter_mut().zip(&squares) {
                *r = t.iter().map(|(w, l)| w * seg.law(l.dot(z))).sum();
            }
        };
        let mut out: Vec<f64> = self
            .meters
            .iter()
            .map(|t| {
                t.iter()
                    .filter(|(_, a, b)| a != b)
                    .map(|(w, a, b)| w * (a.transpose() * x * b)[(0, 0)])
                    .sum()
            })
            .collect();
        let k = out.len();
        let (mut f0, mut f1, mut f2) = (vec![0.0; k], vec![0.0; k], vec![0.0; k]);
        let mut z = self.z0.clone();
        let mut mid = z.clone();
        rate(&z, &mut f0);
        let mut last = out.clone();
        let window = (seg.window / (2.0 * h)).round().max(1.0) as usize;
        let pairs = (seg.max_time / (2.0 * h)).ceil() as usize;
        for pair in 1..=pairs {
            mid.gemv(1.0, &phi, &z, 0.0);
            z.gemv(1.0, &phi, &mid, 0.0);
            rate(&mid, &mut f1);
            rate(&z, &mut f2);
            for (m, ((a, b), c)) in out.iter_mut().zip(f0.iter().zip(&f1).zip(&f2)) {
                *m += h / 3.0 * (a + 4.0 * b + c);
            }
            std::mem::swap(&mut f0, &mut f2);
            if pair % window == 0 {
                let settled = out
                    .iter()
                    .zip(&last)
                    .all(|(m, l)| (m - l).abs() <= seg.tolerance * m.abs());
                if settled {
                    break;
                }
                last.clone_from(&out);
            }
        }
        out
    }

    /// Exact meter volts from the Gramian `X_z`: `Σ w l_aᵀ X l_b`.
    fn meter_volts(&self, x: &DMatrix<f64>) -> Vec<f64> {
        self.meters
            .iter()
            .map(|terms| {
                terms
                    .iter()
                    .map(|(w, a, b)| w * (a.transpose() * x * b)[(0, 0)])
                    .sum()
            })
            .collect()
    }
}

/// Board steps between the samples of the free motion through segmented
/// squarers: the motion is exact at every sample, and Simpson's rule over
/// the segmented square of it stays within 1e-4 of machine runs (tested;
/// 1e-6 on the slow load factor, 1e-5 on the fast pitch rate).
const SAMPLE_STEPS: f64 = 2.0;

/// Squarers of diode segments (a machine profile's `squarer_segments`),
/// with the board's step, settle rule and longest run to follow the free
/// motion by.
#[derive(Debug, Clone, Copy)]
struct Segments {
    /// Breakpoint spacing, volts.
    width: f64,
    /// Last segment's index.
    last: f64,
    /// The spacing of the samples, macsecs.
    step: f64,
    window: f64,
    tolerance: f64,
    max_time: f64,
}

impl Segments {
    /// The squarers' segments on `sheet` (or the board), and the sheet
    /// with them taken out of its profile (the rest compiles linear).
    fn of(board: &LoadedBoard, sheet: &LoadedSheet) -> (Option<Segments>, LoadedSheet) {
        let mut s = sheet.clone();
        let n = s
            .sheet
            .machine_profile
            .as_ref()
            .or(board.file.machine_profile.as_ref())
            .and_then(|p| p.squarer_segments);
        let Some(n) = n else { return (None, s) };
        let profile = s
            .sheet
            .machine_profile
            .clone()
            .or_else(|| board.file.machine_profile.clone());
        s.sheet.machine_profile = profile.map(|p| crate::machine::profile::Profile {
            squarer_segments: None,
            ..p
        });
        let m = &board.file.machine;
        let seg = Segments {
            width: m.reference / f64::from(n),
            last: f64::from(n) - 1.0,
            step: m.step * SAMPLE_STEPS,
            window: m.settle_window,
            tolerance: m.settle_tolerance,
            max_time: m.max_time,
        };
        (Some(seg), s)
    }

    /// What the segmented squarer makes of `e²`: the chord of `|e|²`
    /// between the breakpoints around `|e|` (the last extended), as the
    /// squarer component builds it (times the reference it divides by).
    fn law(&self, e: f64) -> f64 {
        let a = e.abs();
        let i = (a / self.width).floor().clamp(0.0, self.last);
        let x0 = i * self.width;
        x0 * x0 + (2.0 * i + 1.0) * self.width * (a - x0)
    }
}

/// A gain's patch: how a value becomes a pot setting, to refuse what the
/// machine cannot set.
#[derive(Debug, Clone)]
struct GainPatch {
    pot_per_unit: f64,
    law: Law,
    negative: bool,
}

impl GainPatch {
    fn settable(&self, v: f64, scale: f64) -> bool {
        let setting = match self.law {
            Law::Proportional => v.abs() * self.pot_per_unit * scale,
            Law::Reciprocal => self.pot_per_unit * scale / v,
        };
        setting.is_finite() && setting <= 1.0 && (v >= 0.0 || self.negative)
    }
}

/// A board on a sheet with the elements a hypothesis changes, ready to
/// evaluate at any factors and gains.
pub struct Model<'a> {
    board: &'a LoadedBoard,
    /// The sheet, its squarer segments (if any) taken out into `segments`.
    sheet: LoadedSheet,
    /// Squarers of diode segments on the sheet, followed along the motion.
    segments: Option<Segments>,
    elements: Vec<Element>,
    /// Elements that need corners (pots and parameter values), by index.
    cornered: Vec<usize>,
    /// The nominal program at K = 0: the operator's bookkeeping.
    base: Compiled,
    gains: [GainPatch; 4],
    /// The parts at each corner of the box (bit `i` < 4: gain `i` at
    /// [`Model::unit`], bit 4 + j: cornered element `j` at [`CORNER`]),
    /// or `None` to compile every setting.
    corners: Option<Vec<Parts>>,
    /// The value of each gain at its corner (its pot at half travel).
    unit: [f64; 4],
    /// Each meter's `∫ y² dt` per volt, where the bookkeeping is linear in
    /// the volts (no reading resolution).
    meter_scale: Option<Vec<f64>>,
}

/// The factor of the second corner of each cornered element.
const CORNER: f64 = 0.5;

/// How closely interpolation must reproduce a direct compilation.
const CHECK: f64 = 1e-9;

fn compile_linear(
    board: &LoadedBoard,
    sheet: &LoadedSheet,
    k: &[f64; 4],
) -> Result<(Compiled, LinearModel), ForensicsError> {
    let settings = Settings {
        sheet: Some(sheet),
        overrides: Vec::new(),
        sets: sets_of(k),
        profile: None,
        seed: None,
    };
    let p = compile(board, &settings)?;
    let lin = LinearModel::extract(&p)?;
    Ok((p, lin))
}

impl<'a> Model<'a> {
    /// Prepares `elements` of `board` on `sheet` (the gains are the
    /// parameters K1–K4). Fails if the nominal board cannot be analysed.
    pub fn new(
        board: &'a LoadedBoard,
        sheet: &'a LoadedSheet,
        elements: Vec<Element>,
    ) -> Result<Self, ForensicsError> {
        let (segments, sheet) = Segments::of(board, sheet);
        let (base, _) = compile_linear(board, &sheet, &[0.0; 4])?;
        let patch = |name: &'static str| -> Result<GainPatch, ForensicsError> {
            let p = base
                .setup
                .parameters
                .iter()
                .find(|p| p.name == name)
                .ok_or(ForensicsError::NoParameter(name))?;
            Ok(GainPatch {
                pot_per_unit: p.pot_per_unit,
                law: p.law,
                negative: p.negative_pot.is_some(),
            })
        };
        let gains = [
            patch(GAINS[0])?,
            patch(GAINS[1])?,
            patch(GAINS[2])?,
            patch(GAINS[3])?,
        ];
        let cornered: Vec<usize> = elements
            .iter()
            .enumerate()
            .filter(|(_, e)| matches!(e, Element::Pot(_) | Element::Parameter(_)))
            .map(|(i, _)| i)
            .collect();
        let unit = std::array::from_fn(|i| 0.5 / gains[i].pot_per_unit);
        let per_volt = |v: f64| -> Vec<f64> {
            let volts = vec![v; base.meters.len()];
            bookkeeping::readings(&base, &volts)
                .iter()
                .map(|r| r.integral_square.unwrap_or(f64::NAN) / v)
                .collect()
        };
        let (one, other) = (per_volt(1.0), per_volt(-37.0));
        let linear = one
            .iter()
            .zip(&other)
            .all(|(a, b)| (a - b).abs() <= 1e-12 * a.abs());
        let meter_scale = linear.then_some(one);
        let mut model = Model {
            board,
            sheet,
            segments,
            elements,
            cornered,
            base,
            gains,
            corners: None,
            unit,
            meter_scale,
        };
        model.corners = model.build_corners();
        if model.corners.is_some() && !model.interpolation_holds() {
            model.corners = None;
        }
        Ok(model)
    }

    /// Whether settings are evaluated by interpolation (else each is compiled).
    pub fn interpolated(&self) -> bool {
        self.corners.is_some()
    }

    /// The changes at `factors` (one per element) that go on the sheet.
    fn changes(&self, factors: &[f64]) -> Vec<(Element, f64)> {
        self.elements
            .iter()
            .cloned()
            .zip(factors.iter().copied())
            .collect()
    }

    /// The sheet with the cornered elements at the given factors, the
    /// others nominal.
    fn corner_sheet(&self, corner_factors: &[f64]) -> LoadedSheet {
        let changes: Vec<(Element, f64)> = self
            .cornered
            .iter()
            .zip(corner_factors)
            .map(|(&i, &f)| (self.elements[i].clone(), f))
            .collect();
        hypothesis::apply(self.board, &self.sheet, &changes).0
    }

    fn build_corners(&self) -> Option<Vec<Parts>> {
        if self.gains.iter().any(|g| g.law != Law::Proportional) {
            return None;
        }
        let d = self.cornered.len();
        let mut corners = Vec::with_capacity(1 << (4 + d));
        for bits in 0..(1usize << (4 + d)) {
            let k: [f64; 4] = std::array::from_fn(|i| {
                if bits >> i & 1 == 1 {
                    self.unit[i]
                } else {
                    0.0
                }
            });
            let f: Vec<f64> = (0..d)
                .map(|j| {
                    if bits >> (4 + j) & 1 == 1 {
                        CORNER
                    } else {
                        1.0
                    }
                })
                .collect();
            let (p, lin) = compile_linear(self.board, &self.corner_sheet(&f), &k).ok()?;
            let parts = Parts::of(&p, &lin);
            if corners
                .first()
                .is_some_and(|c: &Parts| !c.same_shape(&parts))
            {
                return None;
            }
            corners.push(parts);
        }
        Some(corners)
    }

    /// Whether interpolation reproduces a direct compilation at an
    /// off-corner point (factors 0.7, a negative K1 where the patch has an
    /// inverted feed).
    fn interpolation_holds(&self) -> bool {
        let f: Vec<f64> = vec![0.7; self.elements.len()];
        let k: [f64; 4] = std::array::from_fn(|i| {
            let v = 0.3 / self.gains[i].pot_per_unit;
            if i == 0 && self.gains[i].negative {
                -0.2 * v
            } else {
                v
            }
        });
        let sheet = hypothesis::apply(self.board, &self.sheet, &self.changes(&f)).0;
        let (Ok((p, direct)), Some(interpolated)) = (
            compile_linear(self.board, &sheet, &k),
            self.parts(&k, &self.resolve(&f)),
        ) else {
            return false;
        };
        let direct = Parts::of(&p, &direct).normalised();
        interpolated.same_shape(&direct) && interpolated.distance(&direct) <= CHECK
    }

    /// What `factors` (one per element) mean for the interpolation, worked
    /// out once rather than at every setting: the scale of each gain, the
    /// coordinate of each cornered element in its box, and the factor of
    /// each meter's reading.
    fn resolve(&self, factors: &[f64]) -> Resolved {
        let mut gain_scale = [1.0; 4];
        let mut meter_factor = vec![1.0; self.base.meters.len()];
        for (e, &f) in self.elements.iter().zip(factors) {
            match e {
                Element::Gain(g) => {
                    if let Some(j) = GAINS.iter().position(|n| n == g) {
                        gain_scale[j] *= f;
                    }
                }
                Element::Meter(name) => {
                    if let Some(i) = self.base.meters.iter().position(|m| &m.name == name) {
                        meter_factor[i] *= f;
                    }
                }
                Element::Pot(_) | Element::Parameter(_) | Element::Imperfection(_) => {}
            }
        }
        let coordinates = self
            .cornered
            .iter()
            .map(|&i| {
                let u = |f: f64| hypothesis::coordinate(self.board, &self.elements[i], f);
                (u(factors[i]) - u(1.0)) / (u(CORNER) - u(1.0))
            })
            .collect();
        Resolved {
            factors: factors.to_vec(),
            gain_scale,
            coordinates,
            meter_factor,
        }
    }

    /// The interpolated parts at gains `k` with the factors `r`.
    fn parts(&self, k: &[f64; 4], r: &Resolved) -> Option<Parts> {
        let corners = self.corners.as_ref()?;
        let t: Vec<f64> = (0..4)
            .map(|i| k[i] * r.gain_scale[i] / self.unit[i])
            .chain(r.coordinates.iter().copied())
            .collect();
        let mut out = corners[0].zero_like();
        for (bits, corner) in corners.iter().enumerate() {
            let w: f64 = t
                .iter()
                .enumerate()
                .map(|(j, tj)| if bits >> j & 1 == 1 { *tj } else { 1.0 - tj })
                .product();
            if w != 0.0 {
                out.add(w, corner);
            }
        }
        (out.det != 0.0).then(|| out.normalised())
    }

    /// The evaluator of this model at `factors` (one per element).
    pub fn at(&'a self, factors: &[f64]) -> Exact<'a> {
        let resolved = self.resolve(factors);
        Exact {
            model: self,
            gain_corners: self.gain_corners(&resolved),
            resolved,
            initial: std::sync::OnceLock::new(),
        }
    }

    /// The corners of the gains' box alone, with the cornered elements
    /// interpolated at `r` once (the interpolation is separable), so that
    /// each setting of the gains sums 16 corners, not `2^(4 + d)`.
    fn gain_corners(&self, r: &Resolved) -> Option<Vec<Parts>> {
        let corners = self.corners.as_ref()?;
        let mut out: Vec<Parts> = (0..16).map(|_| corners[0].zero_like()).collect();
        for (bits, corner) in corners.iter().enumerate() {
            let w: f64 = r
                .coordinates
                .iter()
                .enumerate()
                .map(|(j, tj)| {
                    if bits >> (4 + j) & 1 == 1 {
                        *tj
                    } else {
                        1.0 - tj
                    }
                })
                .product();
            if w != 0.0 {
                out[bits & 15].add(w, corner);
            }
        }
        Some(out)
    }
}

/// A model's element factors, resolved for evaluation ([`Model::resolve`]).
#[derive(Debug, Clone)]
struct Resolved {
    /// One per element.
    factors: Vec<f64>,
    /// Each gain's scale (a gain element's factor, else 1).
    gain_scale: [f64; 4],
    /// Each cornered element's coordinate in its box (0 nominal, 1 at the
    /// second corner).
    coordinates: Vec<f64>,
    /// Each meter's reading factor (a meter element's factor, else 1).
    meter_factor: Vec<f64>,
}

/// A [`Model`] at given factors: an [`Evaluator`] by exact analysis.
pub struct Exact<'a> {
    model: &'a Model<'a>,
    resolved: Resolved,
    /// The gains' corners at these factors ([`Model::gain_corners`]).
    gain_corners: Option<Vec<Parts>>,
    initial: std::sync::OnceLock<Option<Vec<(String, String, f64)>>>,
}

impl Exact<'_> {
    fn settable(&self, k: &[f64; 4]) -> bool {
        (0..4)
            .all(|i| k[i] == 0.0 || self.model.gains[i].settable(k[i], self.resolved.gain_scale[i]))
    }

    /// The parts at `k`: interpolated, or compiled where the model cannot
    /// interpolate.
    fn parts(&self, k: &[f64; 4]) -> Option<Parts> {
        if let Some(corners) = &self.gain_corners {
            let m = self.model;
            let t: [f64; 4] =
                std::array::from_fn(|i| k[i] * self.resolved.gain_scale[i] / m.unit[i]);
            let mut out = corners[0].zero_like();
            for (bits, corner) in corners.iter().enumerate() {
                let w: f64 = (0..4)
                    .map(|j| if bits >> j & 1 == 1 { t[j] } else { 1.0 - t[j] })
                    .product();
                if w != 0.0 {
                    out.add(w, corner);
                }
            }
            return (out.det != 0.0).then(|| out.normalised());
        }
        let m = self.model;
        let sheet = hypothesis::apply(m.board, &m.sheet, &m.changes(&self.resolved.factors)).0;
        compile_linear(m.board, &sheet, k)
            .ok()
            .map(|(p, l)| Parts::of(&p, &l).normalised())
    }
}

impl Evaluator for Exact<'_> {
    fn point(&self, k: &[f64; 4]) -> Point {
        let invalid = |why: &str| Point {
            note: Some(why.into()),
            ..Point::default()
        };
        if !self.settable(k) {
            return invalid("a gain's pot would be set above 1");
        }
        let Some(parts) = self.parts(k) else {
            return invalid("cannot be patched");
        };
        let Some(x) = parts.gramian() else {
            return invalid("unstable");
        };
        let volts = match &self.model.segments {
            Some(seg) => parts.segmented_volts(&x, seg),
            None => parts.meter_volts(&x),
        };
        let base = &self.model.base;
        let physical: Vec<f64> = match &self.model.meter_scale {
            Some(scale) => volts.iter().zip(scale).map(|(v, s)| v * s).collect(),
            None => bookkeeping::readings(base, &volts)
                .iter()
                .map(|r| r.integral_square.unwrap_or(f64::NAN))
                .collect(),
        };
        let mut machine = bookkeeping::machine_readings(base, &physical);
        for (m, f) in machine.iter_mut().zip(&self.resolved.meter_factor) {
            *m *= f;
        }
        let criteria = bookkeeping::criteria(base, &machine, &physical);
        Point {
            valid: true,
            meters: base
                .meters
                .iter()
                .zip(machine.iter().zip(&physical))
                .map(|(m, (a, b))| (m.name.clone(), *a, *b))
                .collect(),
            criteria: criteria.into_iter().map(|c| (c.name, c.machine)).collect(),
            note: None,
        }
    }

    fn unstable(&self, k: &[f64; 4]) -> Option<bool> {
        if !self.settable(k) {
            return None;
        }
        let parts = self.parts(k)?;
        // Stable exactly when every eigenvalue of `A` has a negative real
        // part: the test `gramian` makes, at a fraction of its cost.
        Some(
            parts.a.nrows() > 0
                && parts
                    .a
                    .complex_eigenvalues()
                    .iter()
                    .any(|l| l.re >= 0.0 || !l.re.is_finite()),
        )
    }

    fn initial(&self, variable: &str) -> Option<f64> {
        let values = self.initial.get_or_init(|| {
            let m = self.model;
            let sheet = hypothesis::apply(m.board, &m.sheet, &m.changes(&self.resolved.factors)).0;
            compile_linear(m.board, &sheet, &[0.0; 4])
                .ok()
                .map(|(p, _)| bookkeeping::initial_values(&p))
        });
        values
            .as_ref()?
            .iter()
            .find(|v| v.0 == variable)
            .map(|v| v.2)
    }
}
