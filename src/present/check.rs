//! The check's views ([`crate::analysis::check`]): the text `anacomp check`
//! prints (modes, the three methods per meter, the spectra beyond the
//! paper, Duhamel against RK4) and its charts (spectra, responses).

use std::fmt::Write;

use crate::analysis::check::{CheckResult, MeterCheck};
use crate::analysis::spectrum::Spectrum;
use crate::machine::setup::Compiled;
use crate::present::plots::curves;
use crate::present::render::Chart;
use crate::present::{self, NO_READING, finite, labelled, sig};

fn rel(m: &MeterCheck, a: f64, b: f64) -> String {
    match finite(m.relative(a, b)) {
        Some(d) if a.is_finite() && b.is_finite() => format!("{d:.1e}"),
        _ => "—".into(),
    }
}

/// A value in exponent form to `decimals`, or "no reading" if it is not
/// finite (or missing).
fn e_form(v: Option<f64>, decimals: usize) -> String {
    v.and_then(finite)
        .map_or(NO_READING.into(), |v| format!("{v:.decimals$e}"))
}

/// An imaginary part with its sign, e.g. `+0.5`.
fn signed(v: f64) -> String {
    if v < 0.0 {
        sig(v, 6)
    } else {
        format!("+{}", sig(v, 6))
    }
}

/// The check as text for the terminal.
pub fn text(p: &Compiled, r: &CheckResult, tolerance: f64) -> String {
    let mut s = String::new();
    let time = p.time.problem_unit.as_str();
    let unit = &p.time.problem_unit;
    let _ = writeln!(s, "board     {}", p.setup.title);
    let _ = writeln!(s, "modes     (per {unit}; least stable first)");
    for m in &r.modes {
        let _ = writeln!(
            s,
            "          λ = {:>11} {:>12}i   ω = {} {}   ζ = {:>7}   {}",
            sig(m.lambda.re, 6),
            signed(m.lambda.im),
            sig(m.omega, 6),
            present::unit(&[("rad", 1), (time, -1)]),
            sig(m.zeta, 4),
            if m.is_stable() { "stable" } else { "UNSTABLE" }
        );
    }
    if !r.run_valid {
        let _ = writeln!(
            s,
            "RK4 run   not valid (unstable, diverged, overloaded or not settled)"
        );
    }
    let _ = writeln!(
        s,
        "\n{:<8} {:<8} {:>15} {:>15} {:>15} {:>9} {:>9}",
        "meter", "variable", "RK4 ∫y²dt", "Lyapunov", "∫|G|²Φ (exp)", "RK4−Lyap", "FD−Lyap"
    );
    for m in &r.meters {
        let _ = writeln!(
            s,
            "{:<8} {:<8} {:>15} {:>15} {:>15} {:>9} {:>9}",
            m.name,
            m.variable,
            e_form(Some(m.rk4), 9),
            e_form(Some(m.lyapunov), 9),
            m.frequency.map_or("—".into(), |f| e_form(Some(f), 9)),
            rel(m, m.rk4, m.lyapunov),
            m.frequency.map_or("—".into(), |f| rel(m, f, m.lyapunov))
        );
    }
    let _ = match r.worst_difference() {
        Ok(worst) => writeln!(
            s,
            "agreement {} (worst {worst:.1e}, tolerance {tolerance:e})",
            if worst <= tolerance { "OK" } else { "FAILED" },
        ),
        Err(why) => writeln!(s, "agreement not judged: {why}"),
    };
    if let Some(note) = &r.frequency_note {
        let _ = writeln!(s, "frequency domain: {note}");
    } else {
        let _ = writeln!(
            s,
            "\nbeyond the paper: the same mean squares in other spectra of the same variance and scale"
        );
        if let [
            Spectrum::Exponential { amplitude, rate },
            Spectrum::Dryden { variance, scale },
            _,
        ] = r.spectra.as_slice()
        {
            let _ = writeln!(
                s,
                "  input {}: the board's A e^(−bt), A = {}, b = {} per {unit}, stands for σ² = {} with scale λ = {} {unit}",
                r.input,
                sig(*amplitude, 4),
                sig(*rate, 4),
                sig(*variance, 4),
                sig(*scale, 4)
            );
        }
        let _ = writeln!(
            s,
            "{:<8} {:>14} {:>14} {:>9} {:>14} {:>9} {:>12} {:>12}",
            "meter", "exponential", "Dryden", "Δ", "von Kármán", "Δ", "N0 exp", "N0 Dryden"
        );
        for m in &r.meters {
            let d = |v: Option<f64>| match (v, m.frequency) {
                (Some(a), Some(b)) if b != 0.0 && finite(a / b).is_some() => {
                    format!("{:+.1} %", 100.0 * (a / b - 1.0))
                }
                _ => "—".into(),
            };
            let n0 = |v: Option<f64>| v.map_or("∞".into(), |x| e_form(Some(x), 4));
            let _ = writeln!(
                s,
                "{:<8} {:>14} {:>14} {:>9} {:>14} {:>9} {:>12} {:>12}",
                m.name,
                m.frequency.map_or("—".into(), |v| e_form(Some(v), 6)),
                m.dryden.map_or("—".into(), |v| e_form(Some(v), 6)),
                d(m.dryden),
                m.von_karman.map_or("—".into(), |v| e_form(Some(v), 6)),
                d(m.von_karman),
                n0(m.n0_exponential),
                n0(m.n0_dryden)
            );
        }
        let _ = writeln!(
            s,
            "  (N0: zero crossings per {unit}, Eq. 9; ∞ where the response spectrum falls no faster than ω⁻³)"
        );
        for m in &r.meters {
            let _ = writeln!(
                s,
                "duhamel   {}: Eq. 10 over the Eq. A8 step response vs the RK4 trace: {} of peak",
                m.name,
                e_form(Some(m.duhamel_difference()), 1)
            );
        }
    }
    s
}

/// The plots: input spectra and `|G|²Φ` (Figs. 4, 5), and the responses.
pub fn charts(p: &Compiled, r: &CheckResult) -> Vec<(String, Chart)> {
    let Some(f) = &r.frequency else { return vec![] };
    let unit = p.time.problem_unit.as_str();
    // Angular frequency in rad per problem-time unit; densities per it.
    let omega = present::unit(&[("rad", 1), (unit, -1)]);
    let density = |of: &str| present::unit(&[(of, 2), (&omega, -1)]);
    // Frequency range: up to where every response spectrum (exponential
    // input) has 98 % of its area, on a logarithmic grid.
    let b = f.rate / f.k;
    let grid: Vec<f64> = (0..=600)
        .map(|i| b * 1e-2 * 10f64.powf(i as f64 / 100.0))
        .collect();
    let w_max = (0..r.meters.len())
        .map(|i| {
            let v: Vec<f64> = grid
                .iter()
                .map(|&w| f.transfer(i, w).norm_sqr() * r.spectra[0].density(w))
                .collect();
            let mut cum = vec![0.0];
            for k in 1..grid.len() {
                cum.push(cum[k - 1] + 0.5 * (v[k] + v[k - 1]) * (grid[k] - grid[k - 1]));
            }
            let total = *cum.last().expect("grid");
            grid[cum
                .iter()
                .position(|&c| c >= 0.98 * total)
                .unwrap_or(grid.len() - 1)]
        })
        .fold(b, f64::max);
    // Log-log axes: from two decades below the input's corner to a decade
    // past where the responses have 98 % of their area.
    let ws: Vec<f64> = grid
        .iter()
        .copied()
        .filter(|&w| w <= 10.0 * w_max)
        .collect();
    let mut panels = vec![(
        labelled(&format!("Φ of {}", r.input), &density(&r.input_unit)),
        r.spectra
            .iter()
            .map(|s| {
                (
                    s.label().to_string(),
                    ws.clone(),
                    ws.iter().map(|&w| s.density(w)).collect(),
                )
            })
            .collect(),
    )];
    for (i, m) in r.meters.iter().enumerate() {
        panels.push((
            labelled(&format!("|G|²Φ of {}", m.variable), &density(&m.unit)),
            r.spectra
                .iter()
                .map(|s| {
                    (
                        s.label().to_string(),
                        ws.clone(),
                        ws.iter()
                            .map(|&w| f.transfer(i, w).norm_sqr() * s.density(w))
                            .collect(),
                    )
                })
                .collect(),
        ));
    }
    let mut spectrum = curves(
        format!("{}: spectra (one-sided)", p.setup.title),
        "input spectra and response spectra |G(iω)|²Φ(ω); area = mean square; log-log axes".into(),
        format!("{}, log scale", labelled("ω", &omega)),
        panels,
    );
    spectrum.log_x = true;
    for panel in &mut spectrum.panels {
        panel.log_y = true;
    }
    let mut resp = Vec::new();
    for m in &r.meters {
        resp.push((
            labelled(&m.variable, &m.unit),
            vec![
                ("RK4 trace".to_string(), m.times.clone(), m.trace.clone()),
                (
                    "Duhamel (Eq. 10) over the Fourier step response".to_string(),
                    m.times.clone(),
                    m.duhamel.clone(),
                ),
            ],
        ));
        resp.push((
            labelled(
                &format!("{} per unit step of {}", m.variable, r.input),
                &present::unit(&[(&m.unit, 1), (&r.input_unit, -1)]),
            ),
            vec![(
                "step response (Eq. A8)".to_string(),
                m.times.clone(),
                m.step.clone(),
            )],
        ));
    }
    let response = curves(
        format!("{}: response to the board's input", p.setup.title),
        "RK4 trace against Duhamel's integral; unit-step response from the transfer function"
            .into(),
        labelled("problem time", unit),
        resp,
    );
    vec![("spectrum".into(), spectrum), ("response".into(), response)]
}
