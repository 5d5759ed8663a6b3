//! Gust spectra, one-sided (they integrate to the variance over 0…∞), in
//! problem time: rad per unit problem time (per airsec for the airplane,
//! where the turbulence scale is `λ = 2L/c` airsecs).

use std::f64::consts::PI;

/// A one-sided power spectral density `Φ(ω)` of the input variable.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Spectrum {
    /// The spectrum whose `|F(ω)|² = 2πΦ` for the transient `A e^(−bt)`
    /// (Etkin's theorem): `Φ = A² / (π (b² + ω²))`.
    Exponential {
        /// `A`.
        amplitude: f64,
        /// `b`, per unit problem time.
        rate: f64,
    },
    /// Dryden (first source Eq. 2.15): `σ² (λ/π) (1 + 3λ²ω²) / (1 + λ²ω²)²`.
    Dryden {
        /// Variance `σ²`.
        variance: f64,
        /// Scale `λ` in problem time (`L/V`).
        scale: f64,
    },
    /// von Kármán (second source Eq. 11):
    /// `σ² (λ/π) (1 + (8/3)(1.339λω)²) / (1 + (1.339λω)²)^(11/6)`.
    VonKarman {
        /// Variance `σ²`.
        variance: f64,
        /// Scale `λ` in problem time (`L/V`).
        scale: f64,
    },
}

impl Spectrum {
    /// `Φ(ω)`.
    pub fn density(&self, w: f64) -> f64 {
        match *self {
            Spectrum::Exponential { amplitude, rate } => {
                amplitude * amplitude / (PI * (rate * rate + w * w))
            }
            Spectrum::Dryden { variance, scale } => {
                let x = scale * w;
                variance * scale / PI * (1.0 + 3.0 * x * x) / (1.0 + x * x).powi(2)
            }
            Spectrum::VonKarman { variance, scale } => {
                let x = 1.339 * scale * w;
                variance * scale / PI * (1.0 + 8.0 / 3.0 * x * x) / (1.0 + x * x).powf(11.0 / 6.0)
            }
        }
    }

    /// `∫₀^∞ Φ dω` in closed form.
    pub fn variance(&self) -> f64 {
        match *self {
            Spectrum::Exponential { amplitude, rate } => amplitude * amplitude / (2.0 * rate),
            Spectrum::Dryden { variance, .. } | Spectrum::VonKarman { variance, .. } => variance,
        }
    }

    /// The Dryden spectrum an exponential transient stands for (McClean
    /// Eq. 2.18: `A = σ √(3/λ)`, `b = 3/(2λ)`, so `λ = 3/(2b)`, `σ² = A²λ/3`):
    /// same variance, same high-frequency asymptote.
    pub fn dryden_of(exponential: &Spectrum) -> Option<Spectrum> {
        match *exponential {
            Spectrum::Exponential { amplitude, rate } => {
                let scale = 1.5 / rate;
                Some(Spectrum::Dryden {
                    variance: amplitude * amplitude * scale / 3.0,
                    scale,
                })
            }
            _ => None,
        }
    }

    /// The von Kármán spectrum with the same variance and scale as a Dryden one.
    pub fn von_karman_of(dryden: &Spectrum) -> Option<Spectrum> {
        match *dryden {
            Spectrum::Dryden { variance, scale } => Some(Spectrum::VonKarman { variance, scale }),
            _ => None,
        }
    }

    /// Short name for tables and legends.
    pub fn label(&self) -> &'static str {
        match self {
            Spectrum::Exponential { .. } => "exponential (Etkin)",
            Spectrum::Dryden { .. } => "Dryden",
            Spectrum::VonKarman { .. } => "von Kármán",
        }
    }
}
