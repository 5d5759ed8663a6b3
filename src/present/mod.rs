//! Numbers as the user reads them: a fixed count of significant digits, in
//! exponent form when very large or small, never `-0`, and never a NaN or an
//! infinity. A value that cannot be computed is `None` upstream and prints as
//! "no reading" (with its reason where one is known); a non-finite value that
//! reaches [`sig`] is a bug there, stopped by a debug assertion in tests.
//! Units combined from others (a mean square's, a scale factor's, an axis's)
//! are composed by [`unit`] alone.

pub mod outcome;
pub mod plots;
pub mod readout;
pub mod record;
pub mod render;
pub mod sheet;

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
// Units are composed in one place, [`unit`], so a run, a sweep, the CSV
// files and the report spell a combined unit alike: a product joined by
// `·`, powers as superscripts (`rad²·airsec`), a quotient in a product or
// under a power in parentheses (`(rad/s)²`), a compound divisor in
// parentheses (`V/(rad/s)`, `rad/(g/airsec)`), `1/s` for a bare reciprocal.
// Prose after a number says "per" (`λ = −0.0115 per airsec`).

/// Superscript digits 0–9.
const SUPERSCRIPTS: [char; 10] = ['⁰', '¹', '²', '³', '⁴', '⁵', '⁶', '⁷', '⁸', '⁹'];

/// `n` (≥ 0) in superscript digits.
fn superscript(n: u32) -> String {
    n.to_string()
        .chars()
        .map(|d| SUPERSCRIPTS[d.to_digit(10).unwrap_or(0) as usize])
        .collect()
}

/// A unit that is one symbol with at most an exponent (`s`, `rad`, `s²`,
/// `s^2`), split into the symbol and the exponent; `None` for a compound
/// unit (a quotient, a product, anything parenthesised).
fn atom(u: &str) -> Option<(&str, u32)> {
    if u.contains(['/', '·', '*', ' ', '(', ')']) {
        return None;
    }
    if let Some((base, e)) = u.split_once('^') {
        return e
            .parse()
            .ok()
            .filter(|_| !base.is_empty())
            .map(|e| (base, e));
    }
    let base = u.trim_end_matches(|c| SUPERSCRIPTS.contains(&c));
    let e = u[base.len()..].chars().fold(0u32, |e, c| {
        10 * e + SUPERSCRIPTS.iter().position(|&s| s == c).unwrap_or(0) as u32
    });
    if base.len() == u.len() {
        return Some((u, 1));
    }
    (!base.is_empty()).then_some((base, e))
}

/// `u` to the power `p` (≥ 1), parenthesised where it is compound and
/// `alone` is false or `p` is not 1.
fn power(u: &str, p: u32, alone: bool) -> String {
    match atom(u) {
        Some((base, e)) => match e.saturating_mul(p) {
            1 => base.to_string(),
            n => format!("{base}{}", superscript(n)),
        },
        None if p == 1 && alone => u.to_string(),
        None if p == 1 => format!("({u})"),
        None => format!("({u}){}", superscript(p)),
    }
}

/// A product of units to integer powers, as the user reads it: `[("rad",
/// 2), ("airsec", 1)]` is `rad²·airsec`, `[("V", 1), ("rad/s", -1)]` is
/// `V/(rad/s)`, `[("rad/s", 2)]` is `(rad/s)²`, `[("s", -1)]` is `1/s`.
/// An empty unit (a pure number) and a power 0 contribute nothing; the
/// empty product, the unit of a pure number, is `1`. Units are not
/// simplified: each is kept as written (`rad/(rad/airsec)` stays so).
pub fn unit(factors: &[(&str, i32)]) -> String {
    let used: Vec<(&str, i32)> = factors
        .iter()
        .copied()
        .filter(|&(u, p)| !u.trim().is_empty() && p != 0)
        .map(|(u, p)| (u.trim(), p))
        .collect();
    let side = |positive: bool| -> Vec<(&str, u32)> {
        used.iter()
            .filter(|&&(_, p)| (p > 0) == positive)
            .map(|&(u, p)| (u, p.unsigned_abs()))
            .collect()
    };
    let (up, down) = (side(true), side(false));
    // Each term of a product; a compound term stands bare only alone.
    let terms = |terms: &[(&str, u32)], alone: bool| -> String {
        terms
            .iter()
            .map(|&(u, p)| power(u, p, alone))
            .collect::<Vec<_>>()
            .join("·")
    };
    let numerator = match (up.as_slice(), down.is_empty()) {
        ([], _) => "1".to_string(),
        (_, true) => terms(&up, up.len() == 1),
        // Over a divisor only a single symbol stands bare: (rad/s)/airsec.
        ([(u, _)], false) => terms(&up, atom(u).is_some()),
        (_, false) => terms(&up, false),
    };
    match down.as_slice() {
        [] if up.is_empty() => "1".to_string(),
        [] => numerator,
        [(u, p)] => format!("{numerator}/{}", power(u, *p, atom(u).is_some())),
        _ => format!("{numerator}/({})", terms(&down, false)),
    }
}

/// A scale factor's unit, volts per the variable's unit: `V/g`,
/// `V/(rad/s)`, and `V/unit` for a pure number (volts per unit of it).
pub fn volts_per(variable_unit: &str) -> String {
    let per = if variable_unit.trim().is_empty() {
        "unit"
    } else {
        variable_unit
    };
    unit(&[("V", 1), (per, -1)])
}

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
