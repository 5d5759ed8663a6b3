//! The noise generator: a band-limited random voltage of given rms, as the
//! 1960 machines' noise sources fed random-turbulence studies — here made
//! reproducible: seeded, and the same bit for bit on every run.
//!
//! **The signal.** Every `interval` macsecs (Δ) a new Gaussian sample of
//! standard deviation `rms` (σ) is drawn and held until the next one (a
//! zero-order hold): sample `k` is in force for `kΔ ≤ τ < (k+1)Δ`. Averaged
//! over the phase of the sampling grid, its autocorrelation is the triangle
//! `σ² (1 − |τ|/Δ)` for `|τ| < Δ`, and its spectrum is `σ²Δ sinc²`,
//! band-limited to about `1/(2Δ)` cycles per macsec. One-sided, in rad per
//! macsec (integrating to σ² over `0 … ∞`, the convention of the
//! analysis layer's spectra):
//!
//! `Φ(ω) = (σ²Δ/π) · (sin(ωΔ/2) / (ωΔ/2))²`, so `Φ(0) = σ²Δ/π`,
//!
//! flat within 1 dB up to `ω ≈ 1.64/Δ`, half power at `ω ≈ 2.78/Δ`, first
//! null at `ω = 2π/Δ`. To stand for white noise of one-sided density `N₀`
//! (per rad per macsec) at the input of a shaping filter, set
//! `σ² = π N₀ / Δ` with Δ well below the filter's shortest time constant;
//! to match a turbulence spectrum `Φ_g(0)` at low frequency
//! (Dryden: `σ_g² λ/π`), make `σ²Δ/π` times the filter's `|G(0)|²` equal it.
//! In problem time the same formulas hold with Δ in problem-time units.
//!
//! **Held within a step.** The sample in force during an RK4 step is the
//! one at the step's start (`k = ⌊step_start/Δ + 10⁻⁹⌋`, the tiny epsilon
//! against rounding of the step count times the step), not at the stage
//! time, so all four stages see one constant input and each step stays a
//! smooth RK4 step. `interval` should therefore be a whole number of steps:
//! otherwise a sample changes at the first step start at or after its time,
//! and the held lengths jitter by a step; an interval shorter than the step
//! skips samples, and the signal is then held for a step (its `Φ(0)` is
//! `σ²h/π`, not `σ²Δ/π`).
//!
//! **Reproducible.** Sample `k` is a pure function of `(seed, k)`: outputs
//! `2k` and `2k+1` of the SplitMix64 generator seeded with `seed`, turned
//! into one standard normal by Box–Muller (`√(−2 ln u₁) cos 2πu₂`). There is
//! no generator state to advance, so a run is the same bit for bit however
//! often the op is evaluated, on any step that divides the interval, and
//! from any thread (the logarithm and cosine come from the platform's maths
//! library, so another platform may differ in the last bit).
//!
//! **Output stage.** The generator's output amplifier limits at
//! ±reference: a sample beyond it is clipped. The check demands
//! `rms ≤ reference/4`, so a sample clips with probability at most
//! 6.3·10⁻⁵ (beyond 4σ) and the variance lost to clipping is below
//! 1.2·10⁻⁴ of σ². Its output cannot exceed the reference, so it is not
//! watched or reported as an amplifier that overloads. It depends on the
//! machine time, so the linear analysis refuses a board whose dynamics it
//! drives; but it is held over each step ([`Op::held_over_step`]), so a
//! linear board it drives still takes the folded fast path, with the
//! sample of each step as an input column of the folded step.

use std::f64::consts::TAU;
use std::sync::Arc;

use serde::Deserialize;

use crate::machine::number::number;
use super::{Behaviour, Complaint, Kind, Machine, SheetContext, SheetLine, Shape, Symbol, SymbolContext};
use crate::machine::program::{Clock, HeldNoise, Op, Scaling};

/// The doc line of the kind.
pub const DOC: &str =
    "noise generator: Gaussian samples of given rms, held for `interval` macsecs, seeded; no jacks";

/// `Noise(name: "N", rms: 20.0, interval: 0.05, seed: 1)`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Noise {
    /// Panel name.
    pub name: String,
    /// Standard deviation of each sample, volts (at most a quarter of the
    /// reference).
    pub rms: f64,
    /// Time each sample is held, macsecs (a whole number of steps).
    pub interval: f64,
    /// Seed of the sample sequence: the same seed gives the same run.
    pub seed: u64,
}

/// Largest rms, as a fraction of the reference (clipping beyond 4σ).
const MAX_RMS_PER_REFERENCE: f64 = 0.25;

/// Guard against the rounding of `step count × step` just below a sample
/// time, in samples.
const EPSILON: f64 = 1e-9;

/// The held Gaussian sequence, clipped at ±reference.
#[derive(Debug, Clone, Copy)]
struct HeldGaussian {
    rms: f64,
    interval: f64,
    per_interval: f64,
    seed: u64,
    reference: f64,
}

impl HeldGaussian {
    /// The sample in force for the step starting at `step_start`.
    #[inline]
    fn index(&self, step_start: f64) -> u64 {
        // The float-to-integer cast saturates (a negative time gives 0).
        (step_start * self.per_interval + EPSILON).floor() as u64
    }
}

impl Op for HeldGaussian {
    fn name(&self) -> &'static str {
        "noise"
    }

    #[inline]
    fn eval(&self, _inputs: &[f64], clock: Clock) -> f64 {
        self.held_value(self.index(clock.step_start))
    }

    fn slopes(&self, _inputs: &[f64], _slopes: &mut [f64]) {}

    fn depends_on_time(&self) -> bool {
        true
    }

    fn is_random(&self) -> bool {
        true
    }

    fn held_over_step(&self) -> bool {
        true
    }

    fn held_index(&self, step_start: f64) -> Option<u64> {
        Some(self.index(step_start))
    }

    #[inline]
    fn held_value(&self, k: u64) -> f64 {
        (self.rms * standard_normal(self.seed, k)).clamp(-self.reference, self.reference)
    }

    fn held_noise(&self) -> Option<HeldNoise> {
        Some(HeldNoise {
            rms: self.rms,
            interval: self.interval,
        })
    }
}

/// Output `n` of the SplitMix64 generator seeded with `seed`.
fn splitmix64(seed: u64, n: u64) -> u64 {
    const GAMMA: u64 = 0x9E37_79B9_7F4A_7C15;
    let mut z = seed.wrapping_add(n.wrapping_add(1).wrapping_mul(GAMMA));
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Standard normal sample `k` of the sequence `seed` (Box–Muller).
fn standard_normal(seed: u64, k: u64) -> f64 {
    const UNIT: f64 = 1.0 / (1u64 << 53) as f64;
    let a = splitmix64(seed, k.wrapping_mul(2));
    let b = splitmix64(seed, k.wrapping_mul(2).wrapping_add(1));
    // u₁ in (0, 1], so the logarithm is finite; u₂ in [0, 1).
    let u1 = ((a >> 11) as f64 + 1.0) * UNIT;
    let u2 = (b >> 11) as f64 * UNIT;
    (-2.0 * u1.ln()).sqrt() * (TAU * u2).cos()
}

impl Kind for Noise {
    fn name(&self) -> &str {
        &self.name
    }

    fn label(&self) -> &'static str {
        "noise generator"
    }

    fn jacks(&self) -> Vec<String> {
        Vec::new()
    }

    fn is_algebraic(&self) -> bool {
        false
    }

    fn is_amplifier(&self) -> bool {
        false
    }

    fn check(&self, reference: f64) -> Vec<Complaint> {
        let mut out = Vec::new();
        let largest = MAX_RMS_PER_REFERENCE * reference;
        if !(self.rms.is_finite() && self.rms > 0.0) {
            out.push(Complaint::new(
                format!(
                    "noise generator `{}` has rms {} V; it must be a positive number of volts",
                    self.name,
                    number(self.rms)
                ),
                format!("e.g. rms: {}", number(largest / 5.0)),
            ));
        } else if self.rms > largest {
            out.push(Complaint::new(
                format!(
                    "noise generator `{}` has rms {} V, more than a quarter of the ±{} V reference: its output stage would clip the samples beyond {}σ",
                    self.name,
                    number(self.rms),
                    number(reference),
                    crate::machine::number::show(reference / self.rms, crate::machine::number::Quantity::Coarse)
                ),
                format!(
                    "set rms at most {} V and raise the level after it (a gain-10 input, or the variable's scale factor)",
                    number(largest)
                ),
            ));
        }
        if !(self.interval.is_finite() && self.interval > 0.0) {
            out.push(Complaint::new(
                format!(
                    "noise generator `{}` has interval {} macsecs; it must be a positive time",
                    self.name,
                    number(self.interval)
                ),
                "hold each sample for a whole number of steps, e.g. interval: 0.05 with step: 0.01",
            ));
        }
        out
    }

    fn compile(&self, machine: &Machine) -> Behaviour {
        Behaviour::Nonlinear {
            op: Arc::new(HeldGaussian {
                rms: self.rms,
                interval: self.interval,
                per_interval: 1.0 / self.interval,
                seed: machine.seed.unwrap_or(self.seed),
                reference: machine.reference,
            }),
            inputs: Vec::new(),
        }
    }

    fn scaling(&self) -> Scaling {
        // The rms is volts on the board.
        Scaling::Fixed
    }

    fn sheet_line(&self, _sheet: &SheetContext) -> SheetLine {
        SheetLine::Source(format!(
            "{} = noise {} V rms, new sample every {} macsecs, seed {}",
            self.name,
            number(self.rms),
            number(self.interval),
            self.seed
        ))
    }

    fn symbol(&self, _context: &SymbolContext) -> Symbol {
        Symbol::new(Shape::Noise, Vec::new(), format!("{} V rms", self.rms))
    }
}
