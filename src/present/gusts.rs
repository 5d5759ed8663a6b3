//! The ramp-gust study ([`crate::study::gusts`]) as the user reads it: the
//! chart of the RAE paper's Fig. 8 kind and the Markdown tables.

use std::fmt::Write;

use crate::present::figure;
use crate::present::render::{Chart, Panel, Series, Style};
use crate::study::gusts::GustStudy;

/// `unit per ft/s`.
fn per_gust_unit(unit: &str) -> String {
    format!("{unit} per ft/s")
}

/// `K = (k1, k2, k3, k4)` for a legend.
fn gains_label(k: &[f64; 4]) -> String {
    if k.iter().all(|&g| g == 0.0) {
        return "K = 0".into();
    }
    let parts: Vec<String> = k.iter().map(|g| format!("{g}")).collect();
    format!("K = ({})", parts.join(", "))
}

/// The chart of the RAE paper's Fig. 8 kind: peak |n|, |q|, |η| per unit
/// gust velocity against ramp length, one panel per quantity and flight
/// condition, the K = 0 and best-gain curves on each.
pub fn chart(s: &GustStudy) -> Chart {
    let names = ["|n|", "|q|", "|η|"];
    let mut panels = Vec::new();
    for (i, name) in names.iter().enumerate() {
        for c in &s.conditions {
            panels.push(Panel {
                y_label: format!("{}: peak {name} ({})", c.name, per_gust_unit(&c.units[i])),
                series: [("", &c.unalleviated), ("best, ", &c.best)]
                    .map(|(what, curve)| Series {
                        label: format!("{what}{}", gains_label(&curve.gains)),
                        xs: curve.points.iter().map(|p| p.length_ft).collect(),
                        ys: curve.points.iter().map(|p| p.per_gust[i]).collect(),
                        style: Style::LineDots,
                    })
                    .into(),
                limits: vec![],
                ..Panel::default()
            });
        }
    }
    let shortest: Vec<String> = s
        .conditions
        .iter()
        .map(|c| format!("{} {} ft", c.name, figure(c.shortest_ft)))
        .collect();
    Chart {
        title: "Response to discrete ramp gusts (cf. RAE Fig. 8): peak per unit gust velocity"
            .into(),
        subtitle: format!(
            "airplane_ramp.ron, cruise and landing sheets; the 0-ft ramp (a step) is made as the shortest ramp ({})",
            shortest.join(", ")
        ),
        x_label: "ramp length (ft)".into(),
        panels,
        ..Chart::default()
    }
}

/// The study as Markdown tables, one per condition: each ramp length's
/// peaks per unit gust velocity at K = 0 and the best gains, and the
/// reduction of the peak load factor by the best gains.
pub fn table(s: &GustStudy) -> String {
    let mut out = String::new();
    for c in &s.conditions {
        let u = &c.units;
        let _ = writeln!(
            out,
            "{}: {} ft/s, 1 airsec = {} ft; peaks per ft/s of gust velocity; best {}; the 0-ft ramp is made as {} ft; a negative reduction is a rise\n",
            c.name,
            figure(c.speed),
            figure(c.ft_per_airsec),
            gains_label(&c.best.gains),
            figure(c.shortest_ft)
        );
        let _ = writeln!(
            out,
            "| ramp (ft) | ramp (airsec) | n, K = 0 ({0}) | n, best ({0}) | n reduced by, % | q, K = 0 ({1}) | q, best ({1}) | η, K = 0 ({2}) | η, best ({2}) |",
            per_gust_unit(&u[0]),
            per_gust_unit(&u[1]),
            per_gust_unit(&u[2]),
        );
        let _ = writeln!(out, "|---|---|---|---|---|---|---|---|---|");
        for ((z, b), a) in c
            .unalleviated
            .points
            .iter()
            .zip(&c.best.points)
            .zip(c.alleviation())
        {
            let _ = writeln!(
                out,
                "| {} | {} | {} | {} | {} | {} | {} | {} | {} |",
                z.length_ft,
                figure(z.ramp),
                figure(z.per_gust[0]),
                figure(b.per_gust[0]),
                a[0].map_or("—".into(), figure),
                figure(z.per_gust[1]),
                figure(b.per_gust[1]),
                figure(z.per_gust[2]),
                figure(b.per_gust[2]),
            );
        }
        let overloads: Vec<&str> = [&c.unalleviated, &c.best]
            .iter()
            .flat_map(|curve| curve.points.iter())
            .flat_map(|p| p.overloads.iter().map(String::as_str))
            .collect();
        let _ = writeln!(
            out,
            "\n{}\n",
            if overloads.is_empty() {
                "Nothing overloaded.".to_string()
            } else {
                format!("Overloaded: {}.", overloads.join(", "))
            }
        );
    }
    out
}
