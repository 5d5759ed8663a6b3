//! Numbers as the user reads them: a fixed count of significant digits, in
//! exponent form when very large or small, never `-0`, and never a NaN or an
//! infinity. A value that cannot be computed is `None` upstream and prints as
//! "no reading" (with its reason where one is known); a non-finite value that
//! reaches [`sig`] is a bug there, stopped by a debug assertion in tests.
//! Units combined from others (a mean square's, a scale factor's, an axis's)
//! are composed by [`unit`] alone.

pub mod bode;
pub mod check;
pub mod contour;
pub mod diagram;
pub mod gusts;
pub mod json;
pub mod map;
pub mod optimize;
pub mod outcome;
pub mod plots;
pub mod provenance;
pub mod readout;
pub mod record;
pub mod render;
pub mod sheet;
pub mod table;
pub mod turbulence;

pub use crate::machine::number::{
    NO_READING, Quantity, READING_DIGITS, exact, figure, finite, percent, reading, reading_because,
    show, sig, signed,
};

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
