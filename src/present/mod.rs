//! Numbers as the user reads them: a fixed count of significant digits, in
//! exponent form when very large or small, never `-0`, and never a NaN or an
//! infinity. A value that cannot be computed is `None` upstream and prints as
//! "no reading" (with its reason where one is known); a non-finite value that
//! reaches [`sig`] is a bug there, stopped by a debug assertion in tests.
//! Units combined from others (a mean square's, a scale factor's, an axis's)
//! are composed by [`unit`] alone.

pub mod check;
pub mod gusts;
pub mod json;
pub mod optimize;
pub mod outcome;
pub mod plots;
pub mod readout;
pub mod record;
pub mod render;
pub mod sheet;
pub mod table;
pub mod turbulence;

/// What is printed where a value cannot be computed.
pub const NO_READING: &str = "no reading";

/// Significant digits of a printed result (meter volts, integral squares,
/// criteria): more than the settle rule or a 1960 voltmeter resolves.
pub const READING_DIGITS: usize = 10;

/// Decimal exponents printed in fixed notation: `1e-4 ≤ |v| < 1e7`;
/// outside, exponent notation (`1.235e-7`, `1.000e300`).
const FIXED_EXPONENTS: std::ops::Range<i32> = -4..7;

/// `v` to `digits` significant digits (at least one), e.g. `sig(0.25, 4)` =
/// `0.2500`, `sig(479.35103, 6)` = `479.351`, `sig(1e300, 4)` = `1.000e300`.
/// Between 1e-4 and 1e7 in fixed notation (an integer part longer than
/// `digits` is printed whole, not cut); outside in exponent notation. Zero,
/// and negative zero, print `0`. `v` must be finite (debug-asserted); a
/// release build prints [`NO_READING`] for a non-finite `v`.
pub fn sig(v: f64, digits: usize) -> String {
    debug_assert!(v.is_finite(), "non-finite value {v} reached formatting");
    if !v.is_finite() {
        return NO_READING.into();
    }
    if v == 0.0 {
        return "0".into();
    }
    let digits = digits.max(1);
    // The exponent after rounding to `digits` (9.9996 → 1.000e1).
    let exponential = format!("{:.*e}", digits - 1, v);
    let exponent: i32 = exponential
        .rsplit('e')
        .next()
        .and_then(|e| e.parse().ok())
        .unwrap_or(0);
    if FIXED_EXPONENTS.contains(&exponent) {
        let decimals = (digits as i32 - 1 - exponent).max(0) as usize;
        format!("{v:.decimals$}")
    } else {
        exponential
    }
}

/// A result to [`READING_DIGITS`] digits, or [`NO_READING`] for `None`.
pub fn reading(v: Option<f64>) -> String {
    v.map_or_else(|| NO_READING.into(), |v| sig(v, READING_DIGITS))
}

/// Like [`reading`], with the reason after "no reading" for `None`:
/// `no reading (a pot in its chain is at 0)`.
pub fn reading_because(v: Option<f64>, why: &str) -> String {
    v.map_or_else(
        || format!("{NO_READING} ({why})"),
        |v| sig(v, READING_DIGITS),
    )
}

/// `Some(v)` if `v` is finite: a computed value that can be shown.
pub fn finite(v: f64) -> Option<f64> {
    v.is_finite().then_some(v)
}

/// `v` exactly, in the shortest text that reads back as the same number
/// (for values the user gave, and CSV): `250`, `-0.2`, `0.0001`, but
/// `1e300` and `1e-9` in exponent form outside 1e-4…1e7. Zero prints `0`.
/// `v` must be finite (debug-asserted), as for [`sig`].
pub fn exact(v: f64) -> String {
    debug_assert!(v.is_finite(), "non-finite value {v} reached formatting");
    if !v.is_finite() {
        return NO_READING.into();
    }
    if v == 0.0 {
        return "0".into();
    }
    let exponent = v.abs().log10().floor() as i32;
    if FIXED_EXPONENTS.contains(&exponent) {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}

// --- Units ----------------------------------------------------------------
//
// Units are composed in one place, [`unit`] (in `machine::units`, since a
// meter reading's unit is part of the reading).

pub use crate::machine::units::{unit, volts_per};

/// `text (unit)`, as an axis or a column is labelled; `text` alone for a
/// pure number (unit `1` or none), and `text in (rad/s)²` where the unit
/// opens with a parenthesis (no doubled parentheses).
pub fn labelled(text: &str, unit: &str) -> String {
    if unit.is_empty() || unit == "1" {
        text.to_string()
    } else if unit.starts_with('(') {
        format!("{text} in {unit}")
    } else {
        format!("{text} ({unit})")
    }
}
