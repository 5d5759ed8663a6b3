//! Section 9 of the report: Etkin's theorem on the machine, the noise
//! boards' mean squares in random turbulence beside the exponential gust's
//! integral squares.

use std::fmt::Write;
use std::path::Path;

use crate::machine::board;
use crate::machine::compiler::Settings;
use crate::paper::table::{NONE, Table, or_none};
use crate::present::{Quantity, exact, show};
use crate::study::turbulence::{self, MeterResult, Request, Turbulence};

use super::{ReportError, Section};

/// A noise board, its sheet, the exponential-gust board and sheet it
/// stands for, and how many runs of how many macsecs.
struct Case {
    board: &'static str,
    sheet: Option<&'static str>,
    gust_board: &'static str,
    gust_sheet: Option<&'static str>,
    runs: usize,
    duration: f64,
}

const CASES: [Case; 2] = [
    Case {
        board: "fig3_turbulence.ron",
        sheet: None,
        gust_board: "fig3_etkin.ron",
        gust_sheet: None,
        runs: 8,
        duration: 4000.0,
    },
    Case {
        board: "airplane_turbulence.ron",
        sheet: Some("cruise_turbulence.ron"),
        gust_board: "airplane.ron",
        gust_sheet: Some("cruise.ron"),
        runs: 4,
        duration: 4000.0,
    },
];

/// Whether the 95 % interval `ci` holds the exponential gust's value
/// `exact`: `yes`, `no`, or [`NONE`] where either is missing or the
/// interval has no width (every run gave the same value, so nothing was
/// tested).
pub fn inside(ci: Option<(f64, f64)>, exact: Option<f64>) -> &'static str {
    match (ci, exact) {
        (Some((lo, hi)), Some(_)) if lo == hi => NONE,
        (Some((lo, hi)), Some(x)) if (lo..=hi).contains(&x) => "yes",
        (Some(_), Some(_)) => "no",
        _ => NONE,
    }
}

/// One table row for meter `i` of the runs `t` of `case`.
fn row(
    case: &Case,
    t: &Turbulence,
    i: usize,
    m: &MeterResult,
    exact_value: Option<f64>,
) -> Vec<String> {
    let held = t.exact.as_ref().ok().map(|e| e.held[i]);
    vec![
        format!("`{}`", case.board),
        format!("{} ({})", m.name, m.variable),
        format!("{} × {}", case.runs, exact(case.duration)),
        show(m.mean, Quantity::Figure),
        m.ci95.map_or(NONE.into(), |(lo, hi)| {
            format!(
                "{} … {}",
                show(lo, Quantity::Figure),
                show(hi, Quantity::Figure)
            )
        }),
        or_none(held, Quantity::Figure),
        or_none(exact_value, Quantity::Figure),
        inside(m.ci95, exact_value).into(),
    ]
}

/// The section `number`, from the boards in `patchboards`.
pub(super) fn section(number: usize, patchboards: &Path) -> Result<Section, ReportError> {
    let load_b = |n: &str| board::load_board(&patchboards.join(n));
    let load_s = |n: &str| board::load_sheet(&patchboards.join(n));
    let mut md = String::new();
    let _ = writeln!(md, "## {number}. Etkin's theorem on the machine\n");
    let _ = writeln!(
        md,
        "The boards `fig3_turbulence.ron` and `airplane_turbulence.ron` drive the same systems from a noise generator through the first-order filter whose output has the exponential spectrum that Etkin's theorem pairs with the gust. By the theorem, each mean square in that random turbulence equals the exponential gust's integral square. The runs below are short, to keep the reproduction quick (`anacomp turbulence` runs as many and as long as asked); the interval is Student's t at 95 %; \"held exact\" is the stationary mean square of the machine's held noise (discrete Lyapunov equation).\n"
    );
    let mut table = Table::new([
        "board",
        "meter",
        "runs × macsecs",
        "mean square",
        "95 % interval",
        "held exact",
        "exponential gust (Lyapunov)",
        "inside",
    ]);
    let mut charts = Vec::new();
    for case in &CASES {
        let b = load_b(case.board)?;
        let s = case.sheet.map(load_s).transpose()?;
        let settings = Settings {
            sheet: s.as_ref(),
            ..Settings::default()
        };
        let request = Request::new(case.duration, case.runs, 1);
        let t = turbulence::run(&b, &settings, &request)?;
        let gb = load_b(case.gust_board)?;
        let gs = case.gust_sheet.map(load_s).transpose()?;
        let gust_settings = Settings {
            sheet: gs.as_ref(),
            ..Settings::default()
        };
        let g = turbulence::gust_reference(&gb, &gust_settings)?;
        for (i, m) in t.meters.iter().enumerate() {
            let x = g
                .meters
                .iter()
                .find(|x| x.name == m.name)
                .map(|x| x.lyapunov);
            table.row(row(case, &t, i, m, x));
        }
        if case.board == "fig3_turbulence.ron" {
            charts.push((
                "turbulence_fig3_convergence".into(),
                crate::present::turbulence::convergence_chart(&t),
            ));
        }
    }
    md += &table.markdown();
    let _ = writeln!(
        md,
        "\n![Fig. 3 in random turbulence: the running mean square converging](turbulence_fig3_convergence.png)\n"
    );
    Ok(Section {
        markdown: md,
        charts,
    })
}
