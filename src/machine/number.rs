//! How numbers are printed, in one place for every layer: [`show`] with the
//! digits of each kind of quantity named in [`Quantity`] (for results and
//! views), [`exact`] for values the user gave, and [`number`] for a value
//! quoted in a message (which may be the infinity or NaN being refused).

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

/// The kinds of quantity the program prints, each with its number of
/// significant digits: one place decides how precisely each is shown.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Quantity {
    /// A result of the ideal machine (meter volts, integral squares,
    /// criteria, objectives): [`READING_DIGITS`] digits.
    Reading,
    /// A voltmeter read to `resolution` volts (a 1960 machine's meter): as
    /// many decimals as the resolution has (`-62.85` at 0.01 V), no more.
    Dial {
        /// The smallest step the meter is read to, volts.
        resolution: f64,
    },
    /// The change of a result between two runs: 6 digits.
    Change,
    /// A mode's decay rate, frequency or eigenvalue part: 6 digits.
    Mode,
    /// An instant or a duration on the machine or problem clock: 6 digits,
    /// trailing zeros dropped (a fixed-step clock's times are exact
    /// multiples of the step: `τ = 140`, `τ = 3.21`).
    Time,
    /// A scale factor or repatch ratio as an operator says it: 6 digits,
    /// trailing zeros dropped (`20`, `1.89474`, `4e-6`).
    Factor,
    /// A pot's dial, read to 4 decimals as a ten-turn pot is (`0.2500`,
    /// `1.0000`).
    Pot,
    /// A voltage seen on a trace (a peak, an overload, a sample): 4 digits.
    Volts,
    /// A summary figure (a gain found, a factor, a ratio, a damping ratio,
    /// a percentage): 4 digits.
    Figure,
    /// A misfit or a timing, read at a glance: 3 digits.
    Coarse,
    /// A tolerance or threshold quoted in prose: 2 digits.
    Tolerance,
}

impl Quantity {
    /// A meter reading as the machine's voltmeter gives it: to its
    /// `resolution` (a 1960 profile's), or as a [`Quantity::Reading`] of
    /// the ideal machine (`None`).
    pub fn meter(resolution: Option<f64>) -> Self {
        resolution.map_or(Quantity::Reading, |resolution| Quantity::Dial {
            resolution,
        })
    }

    /// The significant digits this kind is shown to (a [`Quantity::Dial`]
    /// is shown to its resolution instead).
    const fn digits(self) -> usize {
        match self {
            Quantity::Reading | Quantity::Dial { .. } | Quantity::Pot => READING_DIGITS,
            Quantity::Change | Quantity::Mode | Quantity::Time | Quantity::Factor => 6,
            Quantity::Volts | Quantity::Figure => 4,
            Quantity::Coarse => 3,
            Quantity::Tolerance => 2,
        }
    }
}

/// `v` shown as its kind of quantity is (see [`Quantity`]); zero and `-0`
/// print `0`. `v` must be finite (debug-asserted), as for [`sig`].
pub fn show(v: f64, kind: Quantity) -> String {
    match kind {
        // A dial's decimals for a dial's values; a value far past any dial
        // (a pot asked to be 1e308) in exponent form, not 300 digits.
        Quantity::Dial { .. } | Quantity::Pot if v.is_finite() && v.abs() >= 1e7 => sig(v, 5),
        Quantity::Dial { resolution } if v.is_finite() && resolution > 0.0 => {
            dial(v, resolution, false)
        }
        Quantity::Pot => dial(v, 1e-4, true),
        Quantity::Time | Quantity::Factor => trimmed(sig(v, kind.digits())),
        kind => sig(v, kind.digits()),
    }
}

/// `v` to the decimals of `resolution` (`-62.85` at 0.01 V); a value that
/// rounds to zero prints `0` (or, with `keep_zero_decimals`, `0.0000`),
/// never `-0.00`.
fn dial(v: f64, resolution: f64, keep_zero_decimals: bool) -> String {
    let decimals = (-resolution.log10()).ceil().max(0.0) as usize;
    let text = format!("{v:.decimals$}");
    let digits = text.trim_start_matches('-');
    if digits.chars().all(|c| c == '0' || c == '.') {
        if keep_zero_decimals {
            digits.to_string()
        } else {
            "0".into()
        }
    } else {
        text
    }
}

/// `text` without trailing zeros after its decimal point, in fixed or
/// exponent form (`140.000` → `140`, `3.2100` → `3.21`, `4.00000e-6` →
/// `4e-6`).
fn trimmed(text: String) -> String {
    let (mantissa, exponent) = match text.split_once('e') {
        Some((m, e)) => (m, Some(e)),
        None => (text.as_str(), None),
    };
    if !mantissa.contains('.') {
        return text;
    }
    let mantissa = mantissa.trim_end_matches('0').trim_end_matches('.');
    match exponent {
        Some(e) => format!("{mantissa}e{e}"),
        None => mantissa.to_string(),
    }
}

/// A summary figure ([`Quantity::Figure`], 4 digits): a gain found, a
/// factor, a ratio.
pub fn figure(v: f64) -> String {
    show(v, Quantity::Figure)
}

/// A change with its sign, as `kind` shows it: `+0.669877`, `-12.5`, `0`.
pub fn signed(change: f64, kind: Quantity) -> String {
    let sign = if change > 0.0 { "+" } else { "" };
    format!("{sign}{}", show(change, kind))
}

/// A relative change as a signed percentage: `+12.40 %`, `-3.000 %`.
pub fn percent(relative: f64) -> String {
    format!("{} %", signed(100.0 * relative, Quantity::Figure))
}

/// A number as a message shows it: plain where that is short
/// (`0.25`, `100`), in exponent form where it would run to many digits
/// (`1e308`, `5e-324`).
pub fn number(v: f64) -> String {
    let a = v.abs();
    if v == 0.0 || (1e-4..1e7).contains(&a) || !v.is_finite() {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}

/// A length of time in words to two digits, in the largest unit that
/// gives at least 1: `40 s`, `3.5 minutes`, `1.5 hours`, `12 days`.
pub fn duration(seconds: f64) -> String {
    if !seconds.is_finite() {
        return "an unknown time".into();
    }
    let (value, unit) = match seconds {
        s if s < 60.0 => (s, "s"),
        s if s < 3600.0 => (s / 60.0, "minutes"),
        s if s < 86400.0 => (s / 3600.0, "hours"),
        s => (s / 86400.0, "days"),
    };
    format!("{} {unit}", about(value))
}

/// A rough amount to two significant digits, without empty trailing
/// zeros: `2.8e11`, `40`, `1.5` (an estimate's steps, rate or time).
pub fn about(v: f64) -> String {
    trimmed(sig(v, 2))
}

/// `NAME=VALUE` with the value exactly, for an output name: `K3=250`.
pub fn tag(name: &str, value: f64) -> String {
    format!("{name}={}", exact(value))
}
