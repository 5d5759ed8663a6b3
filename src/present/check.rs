//! The check's views ([`crate::analysis::check`]): the text `anacomp check`
//! prints (modes, the three methods per meter, the spectra beyond the
//! paper, Duhamel against RK4) and its charts (spectra, responses). A
//! meter whose variable is identically 0 on the board gets no numbers and
//! no verdict, only "not tested" and why: comparing zeros tests nothing.

use std::fmt::Write;

use crate::analysis::check::{CheckResult, MeterCheck};
use crate::analysis::linear::{FrequencyModel, ModeInfo};
use crate::analysis::spectrum::Spectrum;
use crate::machine::setup::Compiled;
use crate::present::plots::curves;
use crate::present::render::Chart;
use crate::present::{self, NO_READING, Quantity, finite, labelled, percent, show, signed};

/// What a meter whose variable is identically 0 shows instead of its
/// numbers.
fn not_tested(m: &MeterCheck) -> String {
    format!("not tested: {} is identically 0 on this board", m.variable)
}

/// The relative difference of two methods, or "—" where one is missing.
fn rel(m: &MeterCheck, a: f64, b: f64) -> String {
    match finite(m.relative(a, b)) {
        Some(d) if a.is_finite() && b.is_finite() => show(d, Quantity::Coarse),
        _ => "—".into(),
    }
}

/// A result of the check (an integral or mean square), or "no reading" if
/// it is not finite.
fn value(v: f64) -> String {
    finite(v).map_or(NO_READING.into(), |v| show(v, Quantity::Reading))
}

/// A result that may be missing: "—" where the method does not apply.
fn optional(v: Option<f64>) -> String {
    v.map_or("—".into(), value)
}

/// The check as text for the terminal.
pub fn text(p: &Compiled, r: &CheckResult, tolerance: f64) -> String {
    let mut s = format!("board     {}\n", p.setup.title);
    s += &modes_text(&p.time.problem_unit, &r.modes);
    if !r.run_valid {
        s += "RK4 run   not valid (unstable, diverged, overloaded or not settled)\n";
    }
    s += &methods_text(r);
    s += &match r.worst_difference() {
        Ok(worst) => format!(
            "agreement {} (worst {}, tolerance {})\n",
            if worst <= tolerance { "OK" } else { "FAILED" },
            show(worst, Quantity::Coarse),
            present::exact(tolerance)
        ),
        Err(why) => format!("agreement not judged: {why}\n"),
    };
    s += &match &r.frequency_note {
        Some(note) => format!("frequency domain: {note}\n"),
        None => beyond_the_paper(&p.time.problem_unit, r),
    };
    s
}

/// The modes, one a line: eigenvalue (a real one without an imaginary
/// part), natural frequency, damping ratio, and whether it decays.
fn modes_text(unit: &str, modes: &[ModeInfo]) -> String {
    let mut s = format!("modes     (per {unit}; least stable first)\n");
    for m in modes {
        let imaginary = if m.lambda.im == 0.0 {
            String::new()
        } else {
            format!("{}i", signed(m.lambda.im, Quantity::Mode))
        };
        let _ = writeln!(
            s,
            "          λ = {:>11} {:>13}   ω = {} {}   ζ = {:>7}   {}",
            show(m.lambda.re, Quantity::Mode),
            imaginary,
            show(m.omega, Quantity::Mode),
            present::unit(&[("rad", 1), (unit, -1)]),
            show(m.zeta, Quantity::Figure),
            if m.is_stable() { "stable" } else { "UNSTABLE" }
        );
    }
    s
}

/// The table of the three methods per meter and their differences.
fn methods_text(r: &CheckResult) -> String {
    let mut s = format!(
        "\n{:<8} {:<8} {:>15} {:>15} {:>15} {:>9} {:>9}\n",
        "meter", "variable", "RK4 ∫y²dt", "Lyapunov", "∫|G|²Φ (exp)", "RK4−Lyap", "FD−Lyap"
    );
    for m in &r.meters {
        if m.identically_zero {
            let _ = writeln!(s, "{:<8} {:<8} {}", m.name, m.variable, not_tested(m));
            continue;
        }
        let _ = writeln!(
            s,
            "{:<8} {:<8} {:>15} {:>15} {:>15} {:>9} {:>9}",
            m.name,
            m.variable,
            value(m.rk4),
            value(m.lyapunov),
            optional(m.frequency),
            rel(m, m.rk4, m.lyapunov),
            m.frequency.map_or("—".into(), |f| rel(m, f, m.lyapunov))
        );
    }
    s
}

/// The same mean squares in the Dryden and von Kármán spectra, the zero
/// crossings, and Duhamel's integral against the RK4 trace.
fn beyond_the_paper(unit: &str, r: &CheckResult) -> String {
    let mut s = "\nbeyond the paper: the same mean squares in other spectra of the same variance and scale\n".to_string();
    if let [
        Spectrum::Exponential { amplitude, rate },
        Spectrum::Dryden { variance, scale },
        _,
    ] = r.spectra.as_slice()
    {
        let figure = |v: f64| show(v, Quantity::Figure);
        let _ = writeln!(
            s,
            "  input {}: the board's A e^(−bt), A = {}, b = {} per {unit}, stands for σ² = {} with scale λ = {} {unit}",
            r.input,
            figure(*amplitude),
            figure(*rate),
            figure(*variance),
            figure(*scale)
        );
    }
    let _ = writeln!(
        s,
        "{:<8} {:>15} {:>15} {:>10} {:>15} {:>10} {:>12} {:>12}",
        "meter", "exponential", "Dryden", "Δ", "von Kármán", "Δ", "N0 exp", "N0 Dryden"
    );
    for m in &r.meters {
        s += &spectra_row(m);
    }
    let _ = writeln!(
        s,
        "  (N0: zero crossings per {unit}, Eq. 9; ∞ where the response spectrum falls no faster than ω⁻³)"
    );
    for m in &r.meters {
        let compared = if m.identically_zero {
            not_tested(m)
        } else {
            format!(
                "Eq. 10 over the Eq. A8 step response vs the RK4 trace: {} of peak",
                show(m.duhamel_difference(), Quantity::Coarse)
            )
        };
        let _ = writeln!(s, "duhamel   {}: {compared}", m.name);
    }
    s
}

/// One meter's row of the spectra table: each mean square, its change from
/// the exponential spectrum's, and the zero crossings.
fn spectra_row(m: &MeterCheck) -> String {
    if m.identically_zero {
        return format!("{:<8} {}\n", m.name, not_tested(m));
    }
    let change = |v: Option<f64>| match (v, m.frequency) {
        (Some(a), Some(b)) if b != 0.0 && finite(a / b).is_some() => percent(a / b - 1.0),
        _ => "—".into(),
    };
    let n0 = |v: Option<f64>| v.map_or("∞".into(), value_figure);
    format!(
        "{:<8} {:>15} {:>15} {:>10} {:>15} {:>10} {:>12} {:>12}\n",
        m.name,
        optional(m.frequency),
        optional(m.dryden),
        change(m.dryden),
        optional(m.von_karman),
        change(m.von_karman),
        n0(m.n0_exponential),
        n0(m.n0_dryden)
    )
}

/// A summary figure (a rate of zero crossings), or "no reading" if it is
/// not finite.
fn value_figure(v: f64) -> String {
    finite(v).map_or(NO_READING.into(), |v| show(v, Quantity::Figure))
}

/// The plots: input spectra and `|G|²Φ` (Figs. 4, 5), and the responses.
pub fn charts(p: &Compiled, r: &CheckResult) -> Vec<(String, Chart)> {
    let Some(f) = &r.frequency else { return vec![] };
    let ws = frequencies(f, r);
    vec![
        ("spectrum".into(), spectrum_chart(p, r, f, &ws)),
        ("response".into(), response_chart(p, r)),
    ]
}

/// The spectra's frequencies on a logarithmic grid, in rad per problem-time
/// unit: from two decades below the input's corner to a decade past where
/// every response spectrum (exponential input) has 98 % of its area.
fn frequencies(f: &FrequencyModel, r: &CheckResult) -> Vec<f64> {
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
    grid.into_iter().filter(|&w| w <= 10.0 * w_max).collect()
}

/// The input spectra and each meter's response spectra `|G|²Φ` at `ws`,
/// on log-log axes.
fn spectrum_chart(p: &Compiled, r: &CheckResult, f: &FrequencyModel, ws: &[f64]) -> Chart {
    let unit = p.time.problem_unit.as_str();
    // Angular frequency in rad per problem-time unit; densities per it.
    let omega = present::unit(&[("rad", 1), (unit, -1)]);
    let density = |of: &str| present::unit(&[(of, 2), (&omega, -1)]);
    let curve = |s: &Spectrum, gain: &dyn Fn(f64) -> f64| {
        (
            s.label().to_string(),
            ws.to_vec(),
            ws.iter().map(|&w| gain(w) * s.density(w)).collect(),
        )
    };
    let mut panels = vec![(
        labelled(&format!("Φ of {}", r.input), &density(&r.input_unit)),
        r.spectra.iter().map(|s| curve(s, &|_| 1.0)).collect(),
    )];
    for (i, m) in r.meters.iter().enumerate() {
        let gain = |w: f64| f.transfer(i, w).norm_sqr();
        panels.push((
            labelled(&format!("|G|²Φ of {}", m.variable), &density(&m.unit)),
            r.spectra.iter().map(|s| curve(s, &gain)).collect(),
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
    spectrum
}

/// Per meter, the RK4 trace against Duhamel's integral, and the unit-step
/// response.
fn response_chart(p: &Compiled, r: &CheckResult) -> Chart {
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
    curves(
        format!("{}: response to the board's input", p.setup.title),
        "RK4 trace against Duhamel's integral; unit-step response from the transfer function"
            .into(),
        labelled("problem time", &p.time.problem_unit),
        resp,
    )
}
