//! Section 1 of the report: the Fig. 3 check of Etkin's theorem (Sec. 2.3),
//! the board run, the Lyapunov equation and the frequency domain beside
//! the paper's graphical integration.

use std::fmt::Write;

use crate::analysis::check::{self, CheckResult};
use crate::machine::board::LoadedBoard;
use crate::machine::bookkeeping::{self, Reading};
use crate::machine::compiler::{Settings, compile};
use crate::machine::engine::{self, Run};
use crate::machine::setup::Compiled;
use crate::paper;
use crate::paper::table::{NONE, Table, or_none};
use crate::present::check as check_view;
use crate::present::{Quantity, plots, show};

use super::{ReportError, Section, linear};

/// The Fig. 3 board run and checked as shipped.
pub struct Fig3 {
    /// The compiled board.
    pub program: Compiled,
    /// Its run.
    pub run: Run,
    /// The run's readings.
    pub readings: Vec<Reading>,
    /// The three methods side by side.
    pub check: CheckResult,
}

impl Fig3 {
    /// Compiles, runs and checks `board` with its pots as shipped.
    pub fn run(board: &LoadedBoard) -> Result<Self, ReportError> {
        let program = compile(board, &Settings::default())?;
        let run = engine::run(&program);
        let readings = bookkeeping::readings(&program, &run.meters);
        let check = check::check(&program)?;
        Ok(Self {
            program,
            run,
            readings,
            check,
        })
    }
}

/// The section: the table of the three methods and the paper, the
/// differences, the trace and the spectra.
pub fn section(f: &Fig3) -> Section {
    let mut md = String::new();
    let m = &f.check.meters[0];
    let _ = writeln!(
        md,
        "## 1. Fig. 3: the check of Etkin's theorem (Sec. 2.3)\n"
    );
    let _ = writeln!(
        md,
        "`x'' + 1.2x' + x = 10 e^(−0.1t)`, `∫x² dt`, board `fig3_etkin.ron`.\n"
    );
    let paper: Vec<&paper::PaperNumber> = paper::of(paper::Condition::Fig3).collect();
    let mut table = Table::new([
        "method",
        "`∫x² dt`",
        "area under `\\|G\\|²Φ` (two-sided Φ), 0…∞",
    ]);
    table.row([
        format!(
            "RK4 run (meter {} V)",
            show(f.run.meters[0], Quantity::Reading)
        ),
        or_none(f.readings[0].integral_square, Quantity::Reading),
        String::new(),
    ]);
    table.row([
        "Lyapunov equation".into(),
        show(m.lyapunov, Quantity::Reading),
        String::new(),
    ]);
    table.row([
        "frequency domain `∫\\|G\\|²Φ dω`".into(),
        or_none(m.frequency, Quantity::Reading),
        or_none(m.frequency.map(|v| v / 2.0), Quantity::Reading),
    ]);
    table.row([
        "paper (graphical integration, Figs. 4–5)",
        paper.first().map_or(NONE, |n| n.paper),
        paper.get(1).map_or(NONE, |n| n.paper),
    ]);
    let _ = writeln!(md, "{}", table.markdown());
    let _ = writeln!(
        md,
        "RK4 − Lyapunov: {} relative; frequency domain − Lyapunov: {}.{}\n",
        linear::relative(m, Some(m.rk4)),
        linear::relative(m, m.frequency),
        paper
            .first()
            .and_then(|n| n.value)
            .map_or(String::new(), |v| format!(
                " The paper's graphical value {} is {} % below the exact value.",
                show(v, Quantity::Figure),
                show(100.0 * (1.0 - v / m.lyapunov), Quantity::Coarse)
            ))
    );
    let mut charts = vec![(
        "fig3_trace".to_string(),
        plots::run_chart(
            &f.program,
            (&f.run, &crate::study::Outcome::of(&f.program, &f.run)),
            &f.readings,
            format!("{} (fig3_etkin.ron)", f.program.setup.title),
            "pots as shipped".into(),
        ),
    )];
    for (suffix, chart) in check_view::charts(&f.program, &f.check) {
        charts.push((format!("fig3_{suffix}"), chart));
    }
    let _ = writeln!(
        md,
        "![Fig. 3 traces](fig3_trace.png)\n\n![Fig. 3 spectra: the counterparts of Figs. 4 and 5](fig3_spectrum.png)\n"
    );
    Section {
        markdown: md,
        charts,
    }
}
