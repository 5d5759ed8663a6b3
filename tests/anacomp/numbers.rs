//! The one number formatter: each kind of quantity to its named digits,
//! checked digit by digit, and as a user meets it on the command line.

use anacomp::present::{Quantity, percent, show, signed};
use assert_cmd::Command;

#[test]
fn each_kind_of_quantity_prints_to_its_own_digits() {
    assert_eq!(show(479.351_032_457, Quantity::Reading), "479.3510325");
    assert_eq!(show(0.123_456_789, Quantity::Change), "0.123457");
    assert_eq!(show(-1.234_567_8, Quantity::Mode), "-1.23457");
    assert_eq!(show(104.345, Quantity::Volts), "104.3");
    assert_eq!(show(0.617_283_9, Quantity::Figure), "0.6173");
    assert_eq!(show(0.031_42, Quantity::Coarse), "0.0314");
    assert_eq!(show(0.05, Quantity::Tolerance), "0.050");
    assert_eq!(show(-0.0, Quantity::Figure), "0");
}

#[test]
fn a_dial_shows_the_resolution_it_is_read_to_and_no_more() {
    let meter = Quantity::meter(Some(0.01));
    assert_eq!(show(-62.85, meter), "-62.85");
    assert_eq!(show(1234.5, meter), "1234.50");
    // A value that rounds to nothing on the dial is 0, not -0.00.
    assert_eq!(show(-0.001, meter), "0");
    assert_eq!(show(0.2, Quantity::meter(Some(0.1))), "0.2");
    // The ideal machine's meter is a reading to 10 digits.
    assert_eq!(show(2.0, Quantity::meter(None)), "2.000000000");
    // Pots are read to 4 decimals, as a ten-turn dial is; -0 reads 0.0000.
    assert_eq!(show(0.25, Quantity::Pot), "0.2500");
    assert_eq!(show(-0.0, Quantity::Pot), "0.0000");
    assert_eq!(show(1.0, Quantity::Pot), "1.0000");
}

#[test]
fn times_and_factors_drop_the_zeros_a_fixed_step_clock_does_not_carry() {
    assert_eq!(show(140.0, Quantity::Time), "140");
    assert_eq!(show(3.21, Quantity::Time), "3.21");
    assert_eq!(show(0.001_234_567, Quantity::Time), "0.00123457");
    assert_eq!(show(20.0, Quantity::Factor), "20");
    assert_eq!(show(1.0 / 0.527_777_8, Quantity::Factor), "1.89474");
    assert_eq!(show(4e-6, Quantity::Factor), "4e-6");
    assert_eq!(show(1e300, Quantity::Factor), "1e300");
}

#[test]
fn signs_and_percentages_are_shown_once_and_the_same_way() {
    assert_eq!(signed(0.669_876_54, Quantity::Change), "+0.669877");
    assert_eq!(signed(-12.5, Quantity::Change), "-12.5000");
    assert_eq!(signed(0.0, Quantity::Change), "0");
    assert_eq!(percent(0.124), "+12.40 %");
    assert_eq!(percent(-0.03), "-3.000 %");
}

/// The 1960 machine's voltmeter is read to 0.01 V: its meter lines show
/// two decimals (`-62.85`), never ten digits of a value nobody could read.
#[test]
fn a_1960_meter_reading_prints_to_the_voltmeters_resolution() {
    let out = Command::cargo_bin("anacomp")
        .unwrap()
        .args([
            "run",
            "patchboards/airplane.ron",
            "--machine",
            "1960",
            "--no-plot",
        ])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{stdout}");
    let meters: Vec<&str> = stdout
        .lines()
        .filter(|l| ["n2 ", "q2 ", "eta2 "].iter().any(|m| l.starts_with(m)))
        .collect();
    assert!(!meters.is_empty(), "{stdout}");
    for line in meters {
        let volts = line
            .split_whitespace()
            .find(|w| w.parse::<f64>().is_ok())
            .unwrap_or_else(|| panic!("no number in {line}"));
        let decimals = volts.split_once('.').map_or(0, |(_, d)| d.len());
        assert_eq!(decimals, 2, "{line}");
    }
}

/// A real mode has no imaginary part to print: `λ = -2 per airsec`, not
/// `λ = -2 ± 0i per airsec`.
#[test]
fn a_real_mode_prints_without_a_zero_imaginary_part() {
    let out = Command::cargo_bin("anacomp")
        .unwrap()
        .args(["run", "patchboards/fig3_etkin.ron", "--no-plot"])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{stdout}");
    assert!(!stdout.contains("± 0i"), "{stdout}");
}
