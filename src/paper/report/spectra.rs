//! Section 7 of the report, beyond the paper: the flight conditions' mean
//! squares for the Dryden and von Kármán spectra beside the exponential
//! one that Etkin's theorem pairs with the board's gust.

use std::fmt::Write;

use crate::analysis::check::{CheckResult, MeterCheck};
use crate::analysis::linear::{FrequencyModel, LinearModel};
use crate::analysis::spectrum::Spectrum;
use crate::paper::table::{NONE, Table, or_none};
use crate::present::check as check_view;
use crate::present::{Quantity, percent, show};

use super::flight::Condition;
use super::{ReportError, Section};

/// `value`'s change from the exponential spectrum's mean square, as a
/// percentage; [`NONE`] where either is missing or the exponential one is
/// 0 (nothing is relative to 0).
fn change(m: &MeterCheck, value: Option<f64>) -> String {
    match (value, m.frequency) {
        (Some(a), Some(b)) if b != 0.0 => percent(a / b - 1.0),
        _ => NONE.into(),
    }
}

/// The smallest and largest change over the flight conditions' meters
/// whose exponential mean square is positive, `+0.5 % to +4.6 %`.
fn range_of(flight: &[(String, CheckResult)], f: &dyn Fn(&MeterCheck) -> Option<f64>) -> String {
    let changes: Vec<f64> = flight
        .iter()
        .flat_map(|(_, c)| c.meters.iter())
        .filter_map(|m| Some(f(m)? / m.frequency.filter(|v| *v > 0.0)? - 1.0))
        .collect();
    let lo = changes.iter().copied().reduce(f64::min);
    let hi = changes.iter().copied().reduce(f64::max);
    match lo.zip(hi) {
        Some((lo, hi)) => format!("{} to {}", percent(lo), percent(hi)),
        None => NONE.into(),
    }
}

/// The densities compared where they matter, at ω = 0 and at the cruise
/// short-period frequency (K = 0), as a sentence (empty where the board
/// has no such mode or spectra).
fn densities(cruise: &Condition) -> Result<String, ReportError> {
    let p = cruise.study.program(&[])?;
    let lin = LinearModel::extract(&p)?;
    let fm = FrequencyModel::new(&p, &lin)?;
    let exponential = fm.exponential_spectrum();
    let found = Spectrum::dryden_of(&exponential).and_then(|d| {
        let vk = Spectrum::von_karman_of(&d)?;
        let w = lin.modes().iter().find(|m| m.lambda.im > 0.0)?.omega;
        Some((
            exponential.density(0.0) / d.density(0.0),
            w,
            exponential.density(w) / d.density(w),
            vk.density(w) / d.density(w),
        ))
    });
    Ok(found.map_or(String::new(), |(r0, w, r1, r2)| format!(
        " Against the Dryden density, the exponential spectrum has {} times it at ω = 0 and {} times it at the cruise short-period frequency (ω = {} rad/airsec at K = 0), where the von Kármán spectrum has {} times it.",
        show(r0, Quantity::Figure),
        show(r1, Quantity::Figure),
        show(w, Quantity::Mode),
        show(r2, Quantity::Figure)
    )))
}

/// The section `number` from the flight conditions' checks (`flight`,
/// cruise K = 0 first), with the cruise charts.
pub(super) fn section(
    number: usize,
    flight: &[(String, CheckResult)],
    cruise: &Condition,
) -> Result<Section, ReportError> {
    let mut md = String::new();
    let _ = writeln!(
        md,
        "## {number}. Beyond the paper: Dryden and von Kármán turbulence\n"
    );
    let _ = writeln!(
        md,
        "The board's exponential gust stands, by Etkin's theorem, for the spectrum `Φ = A²/(π(b² + ω²))`; the paper chose `A` and `b` (Eq. 2.18) to match the Dryden spectrum (Eq. 2.15) in variance and at high frequency. Here are the mean squares for the Dryden spectrum itself and for the von Kármán spectrum (second source, Eq. 11) of the same σ and L (σ = 10 ft/s, L = 1000 ft, `λ = 2L/c` = 130 airsecs); one-sided spectra throughout.\n"
    );
    let mut table = Table::new([
        "condition",
        "variable",
        "exponential",
        "Dryden",
        "change",
        "von Kármán",
        "change",
    ]);
    for (label, c) in flight {
        for m in &c.meters {
            table.row([
                label.clone(),
                m.variable.clone(),
                or_none(m.frequency, Quantity::Figure),
                or_none(m.dryden, Quantity::Figure),
                change(m, m.dryden),
                or_none(m.von_karman, Quantity::Figure),
                change(m, m.von_karman),
            ]);
        }
    }
    md += &table.markdown();
    let mut charts = Vec::new();
    if let Some((_, c)) = flight.first() {
        let p = cruise.study.program(&[])?;
        for (suffix, chart) in check_view::charts(&p, c) {
            charts.push((format!("cruise_{suffix}"), chart));
        }
        let _ = writeln!(
            md,
            "\n![Spectra, cruise, K = 0: the three input spectra and the response spectra](cruise_spectrum.png)\n\n![Responses, cruise, K = 0: RK4 trace, Duhamel's integral over the Fourier step response](cruise_response.png)\n"
        );
    }
    let finite_n0 = flight
        .iter()
        .flat_map(|(_, c)| c.meters.iter())
        .any(|m| m.n0_dryden.is_some());
    let _ = writeln!(
        md,
        "The Dryden spectrum itself gives mean squares {} different from the exponential approximation that stands for it, and the von Kármán spectrum of the same σ and L changes them by {}.{} {}\n",
        range_of(flight, &|m| m.dryden),
        range_of(flight, &|m| m.von_karman),
        densities(cruise)?,
        if finite_n0 {
            "Zero-crossing counts (Eq. 9) are in the output of `anacomp check`."
        } else {
            "Zero-crossing counts (Eq. 9) are infinite for n, q and η in all three spectra: each responds to the gust through a direct term, so its response spectrum falls no faster than the input's and `∫ω²Φ dω` diverges (a measured N0 is always truncated, as the second source says)."
        }
    );
    Ok(Section {
        markdown: md,
        charts,
    })
}
