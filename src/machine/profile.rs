//! The machine profile: the real 1960 machine's imperfections, each with
//! its own knob, all off by default (the ideal machine).
//!
//! A profile comes from a board's or a sheet's `machine_profile` section or
//! from the command line (`--machine 1960`, `--seed N`); the compiler hands
//! it to every component kind, which applies the knobs that concern it, and
//! the bookkeeping applies the meter's. Knobs, with the range typical of
//! 1960 machines (PACE 231R, EAI, Solartron class) and where the figure
//! comes from:
//!
//! | knob | meaning | `--machine 1960` | typical 1960 range |
//! |---|---|---|---|
//! | `pot_digits` | a pot is set to this many decimals | 4 | 3–4 (10-turn dial read to 1 in 1000, interpolated to 1 in 10 000; assumed) |
//! | `pot_loading` | a pot of `pot_ohms` loaded by the amplifier input it feeds (`feedback_ohms / gain`) | 30 kΩ, 1 MΩ | 10–100 kΩ pots, 1 MΩ feedback (assumed, from the usual 1 MΩ / 100 kΩ input networks) |
//! | `squarer_segments` | the quarter-square law built of this many diode segments over 0…reference | 10 | 8–20 (assumed) |
//! | `amplifier_gain` | open-loop DC gain of every summer | 1e5 | 1e4–1e8 (chopper-stabilised amplifiers reached 1e8; assumed) |
//! | `amplifier_offset` | each summer's output offset, volts, drawn in ±this | 0.01 | 0.001–0.1 V (assumed) |
//! | `integrator_drift` | each integrator's drift, V per macsec, drawn in ±this | 0.001 | 1e-4–1e-2 V/s (assumed) |
//! | `integrator_leak` | each integrator loses this fraction of its output per macsec | 1e-5 | 1e-6–1e-4 per s (capacitor leakage; assumed) |
//! | `meter_resolution` | the voltmeter is read to this many volts | 0.01 | 0.01–0.1 V on a 100 V scale (read by eye; assumed) |
//!
//! Offsets and drifts are drawn per component from `seed` (a pure function
//! of the seed and the component's place on the panel), so a run is
//! reproducible.

use serde::{Deserialize, Serialize};

/// A knob of the machine profile set outside the range the machine can
/// have: the compiler places it where the profile was given.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error(
    "machine_profile {knob} = {} is outside {} … {}",
    crate::machine::number::number(*value),
    crate::machine::number::number(range.0),
    crate::machine::number::number(range.1)
)]
pub struct ProfileError {
    /// The knob, as the profile spells it (`pot_digits`, `pot_ohms`, …).
    pub knob: &'static str,
    /// The value given.
    pub value: f64,
    /// The least and greatest values accepted.
    pub range: (f64, f64),
}

/// The imperfections in force; `Profile::default()` is the ideal machine.
#[derive(Debug, Clone, PartialEq, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct Profile {
    /// Decimals a pot is set to (`None`: exact).
    pub pot_digits: Option<u32>,
    /// Pot loading by the inputs it feeds (`None`: no loading).
    pub pot_loading: Option<PotLoading>,
    /// Diode segments of each squarer over 0…reference (`None`: exact law).
    pub squarer_segments: Option<u32>,
    /// Open-loop DC gain of each summer (`None`: infinite).
    pub amplifier_gain: Option<f64>,
    /// Spread of each summer's output offset, volts (`None`: none).
    pub amplifier_offset: Option<f64>,
    /// Spread of each integrator's drift, V per macsec (`None`: none).
    pub integrator_drift: Option<f64>,
    /// Leak rate of each integrator, per macsec (`None`: none).
    pub integrator_leak: Option<f64>,
    /// Voltmeter reading resolution, volts (`None`: exact).
    pub meter_resolution: Option<f64>,
    /// Seed of the drawn offsets and drifts (default 0).
    pub seed: u64,
}

/// A pot's resistance and the feedback resistance of the amplifiers it
/// feeds (an input of gain `g` is `feedback_ohms / g`).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct PotLoading {
    /// End-to-end resistance of every pot, ohms.
    pub pot_ohms: f64,
    /// Feedback resistor of the amplifiers, ohms.
    pub feedback_ohms: f64,
}

impl Profile {
    /// Whether the profile keeps the meters from settling by the settle
    /// rule: it has offsets, drifts or leaks.
    pub fn drifts(&self) -> bool {
        self.amplifier_offset.is_some()
            || self.integrator_drift.is_some()
            || self.integrator_leak.is_some()
    }

    /// The typical 1960 machine of the table in the module doc.
    pub fn machine_1960(seed: u64) -> Self {
        Self {
            pot_digits: Some(4),
            pot_loading: Some(PotLoading {
                pot_ohms: 30e3,
                feedback_ohms: 1e6,
            }),
            squarer_segments: Some(10),
            amplifier_gain: Some(1e5),
            amplifier_offset: Some(0.01),
            integrator_drift: Some(1e-3),
            integrator_leak: Some(1e-5),
            meter_resolution: Some(0.01),
            seed,
        }
    }

    /// Whether every knob is off.
    pub fn is_ideal(&self) -> bool {
        *self
            == Self {
                seed: self.seed,
                ..Self::default()
            }
    }

    /// One line per imperfection switched on, for the setting sheet.
    pub fn describe(&self) -> Vec<String> {
        let mut out = Vec::new();
        if let Some(d) = self.pot_digits {
            out.push(format!("pots set to {d} decimals"));
        }
        if let Some(l) = self.pot_loading {
            out.push(format!(
                "pots of {} Ω loaded by inputs of {} Ω / gain",
                l.pot_ohms, l.feedback_ohms
            ));
        }
        if let Some(n) = self.squarer_segments {
            out.push(format!("squarers of {n} diode segments"));
        }
        if let Some(a) = self.amplifier_gain {
            out.push(format!("summers of DC gain {a:e}"));
        }
        if let Some(o) = self.amplifier_offset {
            out.push(format!("summer offsets within ±{o} V (seed {})", self.seed));
        }
        if let Some(d) = self.integrator_drift {
            out.push(format!(
                "integrator drift within ±{d} V per macsec (seed {})",
                self.seed
            ));
        }
        if let Some(l) = self.integrator_leak {
            out.push(format!("integrators leak {l:e} per macsec"));
        }
        if let Some(r) = self.meter_resolution {
            out.push(format!("meters read to {r} V"));
        }
        out
    }

    /// What is wrong with the profile's numbers, if anything: the first
    /// knob outside its range.
    pub fn check(&self) -> Result<(), ProfileError> {
        let bad = |knob: &'static str, value: f64, range: (f64, f64)| {
            if (range.0..=range.1).contains(&value) {
                Ok(())
            } else {
                Err(ProfileError { knob, value, range })
            }
        };
        if let Some(d) = self.pot_digits {
            bad("pot_digits", f64::from(d), (1.0, 10.0))?;
        }
        if let Some(l) = self.pot_loading {
            bad("pot_ohms", l.pot_ohms, (1.0, 1e8))?;
            bad("feedback_ohms", l.feedback_ohms, (1.0, 1e9))?;
        }
        if let Some(n) = self.squarer_segments {
            bad("squarer_segments", f64::from(n), (1.0, 10_000.0))?;
        }
        if let Some(a) = self.amplifier_gain {
            bad("amplifier_gain", a, (10.0, 1e12))?;
        }
        if let Some(o) = self.amplifier_offset {
            bad("amplifier_offset", o, (0.0, 10.0))?;
        }
        if let Some(d) = self.integrator_drift {
            bad("integrator_drift", d, (0.0, 10.0))?;
        }
        if let Some(l) = self.integrator_leak {
            bad("integrator_leak", l, (0.0, 1.0))?;
        }
        if let Some(r) = self.meter_resolution {
            bad("meter_resolution", r, (1e-9, 10.0))?;
        }
        Ok(())
    }

    /// The ratio a pot set to `k` delivers, dial rounding and loading
    /// applied; `load` is `pot_ohms / R_load` for this pot (0 unloaded).
    pub fn delivered(&self, k: f64, load: f64) -> f64 {
        let k = match self.pot_digits {
            Some(d) => {
                let scale = 10f64.powi(d as i32);
                (k * scale).round() / scale
            }
            None => k,
        };
        k / (1.0 + load * k * (1.0 - k))
    }

    /// The dial setting that delivers ratio `target` under `load` (the
    /// operator's "pot setting under load"), before dial rounding.
    pub fn dial_for(target: f64, load: f64) -> f64 {
        if load == 0.0 || target == 0.0 {
            return target;
        }
        // d(k) = k / (1 + r k (1 − k)) = t  ⇔  r t k² + (1 − r t) k − t = 0.
        let (r, t) = (load, target);
        let b = 1.0 - r * t;
        (-b + (b * b + 4.0 * r * t * t).sqrt()) / (2.0 * r * t)
    }

    /// `pot_ohms` over the load of a pot feeding inputs of these gains
    /// (`feedback_ohms / g` each, in parallel; other inputs count as gain
    /// 1); 0 without loading.
    pub fn load_of(&self, gains: &[f64]) -> f64 {
        match self.pot_loading {
            Some(l) => l.pot_ohms * gains.iter().sum::<f64>() / l.feedback_ohms,
            None => 0.0,
        }
    }

    /// The closed-loop factor of a summer of input gains `gains` with the
    /// finite DC gain: `1 / (1 + (1 + Σg)/A)` (1 when ideal).
    pub fn summer_factor(&self, gains: &[f64]) -> f64 {
        match self.amplifier_gain {
            Some(a) => 1.0 / (1.0 + (1.0 + gains.iter().sum::<f64>()) / a),
            None => 1.0,
        }
    }

    /// A number in −1…1 drawn for component `index` and purpose `salt`.
    pub fn draw(&self, index: usize, salt: u64) -> f64 {
        let mut z = self
            .seed
            .wrapping_mul(0x9E37_79B9_7F4A_7C15)
            .wrapping_add((index as u64) << 8 | salt);
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    }

    /// A meter reading as the operator reads it.
    pub fn read_meter(&self, volts: f64) -> f64 {
        match self.meter_resolution {
            Some(r) => (volts / r).round() * r,
            None => volts,
        }
    }
}
