//! Units composed as the user reads them, in one place, so a run, a
//! sweep, the CSV files and the report spell a combined unit alike: a
//! product joined by `·`, powers as superscripts (`rad²·airsec`), a
//! quotient in a product or under a power in parentheses (`(rad/s)²`), a
//! compound divisor in parentheses (`V/(rad/s)`, `rad/(g/airsec)`), `1/s`
//! for a bare reciprocal. A meter reading's unit is part of the reading
//! ([`crate::machine::bookkeeping`]), so the composer lives with the
//! machine; the views re-export it.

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
