//! `anacomp reproduce`: McClean (1960) re-run on the emulated machine. The
//! Fig. 3 check, every sweep of Secs. 3.3 and 4.2, the transients, both
//! optimisations, the linear cross-checks, the spectra beyond the paper, a
//! table of every number the paper reports beside the emulator's, and a
//! search for the single machine setting that best explains the paper's
//! numbers. Produces Markdown and charts; the CLI writes them.

pub mod imperfections;
pub mod optimisation;

use std::fmt::Write;
use std::path::Path;

use rayon::prelude::*;

use crate::analysis::check::{self, CheckResult, NotJudged};
use crate::analysis::linear::{FrequencyModel, LinearError, LinearModel};
use crate::analysis::spectrum::Spectrum;
use crate::machine::board;
use crate::machine::bookkeeping;
use crate::machine::compiler::{Settings, compile};
use crate::machine::diagnostics::{Problem, Problems};
use crate::machine::engine;
use crate::paper;
use crate::paper::forensics::{ForensicsError, section};
use crate::present;
use crate::present::check as check_view;
use crate::present::outcome::word;
use crate::present::plots;
use crate::present::render::Chart;
use crate::study::gusts::GustError;
use crate::study::turbulence::{self, TurbulenceError};
use crate::study::{
    Evaluation, GAINS, Objective, Ranges, SearchError, Study, StudyError, sets_of, sig,
};

/// The report and its charts.
pub struct Reproduction {
    /// `report.md`.
    pub markdown: String,
    /// Where the time went: `(part, seconds, board runs)`.
    pub timing: Vec<(String, f64, u64)>,
    /// `(file stem, chart)` of every figure the report links.
    pub charts: Vec<(String, Chart)>,
}

/// A flight condition: its sheet and what the paper minimises there.
struct Condition<'a> {
    key: &'static str,
    title: &'static str,
    study: Study<'a>,
}

/// One sweep of the paper: the figure, the gain varied, its range, the gains held.
struct SweepSpec {
    fig: &'static str,
    gain: &'static str,
    range: &'static str,
    fixed: &'static [(&'static str, f64)],
    /// The paper's optimum of the varied gain, where it gives one.
    paper_optimum: Option<f64>,
}

/// A finished sweep with its optimum.
struct SweepResult {
    spec: &'static SweepSpec,
    values: Vec<f64>,
    evals: Vec<Evaluation>,
    /// Refined optimum `(gain, objective)`.
    optimum: Option<(f64, f64)>,
    /// Objective with the varied gain at 0 (others held).
    at_zero: Option<f64>,
    /// What was minimised.
    objective: Objective,
}

const CRUISE_SWEEPS: &[SweepSpec] = &[
    SweepSpec {
        fig: "11",
        gain: "K1",
        range: "-0.1:0.3:0.01",
        fixed: &[],
        paper_optimum: Some(0.04),
    },
    SweepSpec {
        fig: "11",
        gain: "K1",
        range: "0:1:0.025",
        fixed: &[("K2", 0.40), ("K3", 250.0)],
        paper_optimum: Some(0.44),
    },
    SweepSpec {
        fig: "13",
        gain: "K2",
        range: "-0.5:1.5:0.05",
        fixed: &[],
        paper_optimum: Some(0.68),
    },
    SweepSpec {
        fig: "13",
        gain: "K2",
        range: "-0.2:1.2:0.05",
        fixed: &[("K1", 0.44), ("K3", 250.0)],
        paper_optimum: Some(0.40),
    },
    SweepSpec {
        fig: "15",
        gain: "K3",
        range: "0:6000:200",
        fixed: &[],
        paper_optimum: None,
    },
    SweepSpec {
        fig: "15",
        gain: "K3",
        range: "0:1000:25",
        fixed: &[("K1", 0.44), ("K2", 0.40)],
        paper_optimum: Some(250.0),
    },
    SweepSpec {
        fig: "17",
        gain: "K4",
        range: "0:100000:5000",
        fixed: &[],
        paper_optimum: None,
    },
    SweepSpec {
        fig: "17",
        gain: "K4",
        range: "0:20000:1000",
        fixed: &[("K1", 0.44), ("K2", 0.40), ("K3", 250.0)],
        paper_optimum: Some(0.0),
    },
];

const LANDING_SWEEPS: &[SweepSpec] = &[
    SweepSpec {
        fig: "19",
        gain: "K1",
        range: "-0.1:1:0.025",
        fixed: &[],
        paper_optimum: Some(0.25),
    },
    SweepSpec {
        fig: "19",
        gain: "K1",
        range: "0:1:0.025",
        fixed: &[("K3", 170.0)],
        paper_optimum: Some(0.43),
    },
    SweepSpec {
        fig: "19",
        gain: "K1",
        range: "0:1:0.025",
        fixed: &[("K2", 0.25), ("K3", 170.0)],
        paper_optimum: Some(0.30),
    },
    SweepSpec {
        fig: "20",
        gain: "K2",
        range: "-0.2:2.6:0.05",
        fixed: &[],
        paper_optimum: Some(0.11),
    },
    SweepSpec {
        fig: "20",
        gain: "K2",
        range: "-0.2:2.6:0.05",
        fixed: &[("K1", 0.3)],
        paper_optimum: None,
    },
    SweepSpec {
        fig: "20",
        gain: "K2",
        range: "-0.2:2.6:0.05",
        fixed: &[("K1", 0.3), ("K3", 180.0)],
        paper_optimum: Some(0.25),
    },
    SweepSpec {
        fig: "21",
        gain: "K3",
        range: "0:600:20",
        fixed: &[],
        paper_optimum: Some(250.0),
    },
    SweepSpec {
        fig: "21",
        gain: "K3",
        range: "0:600:20",
        fixed: &[("K2", 0.25)],
        paper_optimum: Some(175.0),
    },
    SweepSpec {
        fig: "21",
        gain: "K3",
        range: "0:600:20",
        fixed: &[("K1", 0.3), ("K2", 0.25)],
        paper_optimum: None,
    },
    SweepSpec {
        fig: "22",
        gain: "K4",
        range: "0:5000:250",
        fixed: &[],
        paper_optimum: None,
    },
];

fn spec_sets(spec: &SweepSpec) -> Vec<(String, f64)> {
    spec.fixed
        .iter()
        .map(|(n, v)| (n.to_string(), *v))
        .collect()
}

fn spec_label(spec: &SweepSpec) -> String {
    if spec.fixed.is_empty() {
        format!("{} alone", spec.gain)
    } else {
        let f: Vec<String> = spec
            .fixed
            .iter()
            .map(|(n, v)| format!("{n} = {v}"))
            .collect();
        format!("{} with {}", spec.gain, f.join(", "))
    }
}

fn gains_of(sets: &[(&str, f64)]) -> [f64; 4] {
    std::array::from_fn(|i| {
        sets.iter()
            .find(|(n, _)| *n == GAINS[i])
            .map_or(0.0, |(_, v)| *v)
    })
}

impl SweepResult {
    fn run(study: &Study, spec: &'static SweepSpec) -> Self {
        let values = crate::study::parse_range(spec.range).expect("built-in range");
        let evals = study.sweep(spec.gain, &values, &spec_sets(spec), &|| {});
        let g = GAINS.iter().position(|n| *n == spec.gain).expect("gain");
        let k = gains_of(spec.fixed);
        let range = (values[0], *values.last().expect("values"));
        let optimum = study.minimize_gain(&k, g, range);
        let mut k0 = k;
        k0[g] = 0.0;
        Self {
            spec,
            values,
            evals,
            optimum,
            at_zero: study.objective(&k0),
            objective: study.objective.clone(),
        }
    }

    /// Reduction at the optimum relative to the varied gain at zero, %.
    fn reduction(&self) -> Option<f64> {
        Some(100.0 * (1.0 - self.optimum?.1 / self.at_zero?))
    }

    /// The gains of the sweep whose objective is within 1 % of the optimum's.
    fn flat(&self, objective: &Objective) -> Option<(f64, f64)> {
        let best = self.optimum?.1;
        let near: Vec<f64> = self
            .values
            .iter()
            .zip(&self.evals)
            .filter(|(_, e)| e.value(objective).is_some_and(|v| v <= 1.01 * best))
            .map(|(x, _)| *x)
            .collect();
        Some((*near.first()?, *near.last()?))
    }
}

fn fmt_opt(v: Option<f64>) -> String {
    v.map_or("—".into(), sig)
}

/// Why the reproduction stopped: the board, sheet, study or check that
/// failed, as that layer says it.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    /// A shipped board or sheet cannot be read or parsed.
    #[error(transparent)]
    Load(#[from] Problem),
    /// A board does not compile with its sheet and setting.
    #[error(transparent)]
    Compile(#[from] Problems),
    /// A study of a flight condition cannot be set up.
    #[error(transparent)]
    Study(#[from] StudyError),
    /// A sheet gives no search ranges.
    #[error(transparent)]
    Search(#[from] SearchError),
    /// The linear analysis refuses a board.
    #[error(transparent)]
    Linear(#[from] LinearError),
    /// The forensic search fails.
    #[error(transparent)]
    Forensics(#[from] ForensicsError),
    /// The turbulence runs fail.
    #[error(transparent)]
    Turbulence(#[from] TurbulenceError),
    /// The ramp-gust study fails.
    #[error(transparent)]
    Gusts(#[from] GustError),
    /// The three methods of a check cannot be compared (the setting's
    /// label).
    #[error("{label}: {error}")]
    NotJudged {
        /// The board and gains checked.
        label: String,
        /// Why not.
        error: NotJudged,
    },
    /// A flight condition without a sheet (its title).
    #[error("{0}: no sheet")]
    NoSheet(String),
}

/// Runs the whole reproduction from the boards in `patchboards`.
pub fn reproduce(patchboards: &Path) -> Result<Reproduction, ReportError> {
    let load_b = |n: &str| board::load_board(&patchboards.join(n));
    let load_s = |n: &str| board::load_sheet(&patchboards.join(n));
    let fig3 = load_b("fig3_etkin.ron")?;
    let airplane = load_b("airplane.ron")?;
    let cruise_sheet = load_s("cruise.ron")?;
    let landing_sheet = load_s("landing.ron")?;
    let mut md = String::new();
    let mut charts: Vec<(String, Chart)> = Vec::new();
    let mut clock = Clock::new();

    let _ = writeln!(
        md,
        "# McClean (1960) re-run on the emulated analogue computer\n"
    );
    let _ = writeln!(
        md,
        "Generated by `anacomp reproduce` (the default of `cargo run --release`) from `patchboards/`. \
         Every number below comes from a run of the patchboards on the emulated machine unless it says otherwise; \
         \"paper\" values are R. McClean, *The optimization of an autopilot for an airplane subjected to random \
         atmospheric turbulence*, UTIA 1960, as re-derived in the problem sheet.\n"
    );

    // --- Fig. 3 -----------------------------------------------------------
    let p3 = compile(&fig3, &Settings::default())?;
    let run3 = engine::run(&p3);
    let r3 = bookkeeping::readings(&p3, &run3.meters);
    let c3 = check::check(&p3)?;
    let m3 = &c3.meters[0];
    let _ = writeln!(
        md,
        "## 1. Fig. 3: the check of Etkin's theorem (Sec. 2.3)\n"
    );
    let _ = writeln!(
        md,
        "`x'' + 1.2x' + x = 10 e^(−0.1t)`, `∫x² dt`, board `fig3_etkin.ron`.\n"
    );
    let _ = writeln!(
        md,
        "| method | `∫x² dt` | area under `\\|G\\|²Φ` (two-sided Φ), 0…∞ |\n|---|---|---|"
    );
    let _ = writeln!(
        md,
        "| RK4 run (meter {:.6} V) | {:.9} | |",
        run3.meters[0],
        r3[0].integral_square.unwrap_or(f64::NAN)
    );
    let _ = writeln!(md, "| Lyapunov equation | {:.9} | |", m3.lyapunov);
    let fd3 = m3.frequency.unwrap_or(f64::NAN);
    let _ = writeln!(
        md,
        "| frequency domain `∫\\|G\\|²Φ dω` | {:.9} | {:.4} |",
        fd3,
        fd3 / 2.0
    );
    let fig3_paper: Vec<&paper::PaperNumber> = paper::of(paper::Condition::Fig3).collect();
    let _ = writeln!(
        md,
        "| paper (graphical integration, Figs. 4–5) | {} | {} |\n",
        fig3_paper.first().map_or("—", |n| n.paper),
        fig3_paper.get(1).map_or("—", |n| n.paper)
    );
    let _ = writeln!(
        md,
        "RK4 − Lyapunov: {:.1e} relative; frequency domain − Lyapunov: {:.1e}.{}\n",
        m3.relative(m3.rk4, m3.lyapunov),
        m3.relative(fd3, m3.lyapunov),
        fig3_paper
            .first()
            .and_then(|n| n.value)
            .map_or(String::new(), |v| format!(
                " The paper's graphical value {} is {:.1} % below the exact value.",
                sig(v),
                100.0 * (1.0 - v / m3.lyapunov)
            ))
    );
    charts.push((
        "fig3_trace".into(),
        plots::run_chart(
            &p3,
            (&run3, &crate::study::Outcome::of(&p3, &run3)),
            &r3,
            format!("{} (fig3_etkin.ron)", p3.setup.title),
            "pots as shipped".into(),
        ),
    ));
    for (suffix, chart) in check_view::charts(&p3, &c3) {
        charts.push((format!("fig3_{suffix}"), chart));
    }
    let _ = writeln!(
        md,
        "![Fig. 3 traces](fig3_trace.png)\n\n![Fig. 3 spectra: the counterparts of Figs. 4 and 5](fig3_spectrum.png)\n"
    );

    clock.lap("Fig. 3 run and check");
    // --- Flight conditions -------------------------------------------------
    let cruise = Condition {
        key: "cruise",
        title: "Cruise (Sec. 3.3)",
        study: Study::new(&airplane, Some(&cruise_sheet), None)?,
    };
    let landing = Condition {
        key: "landing",
        title: "Landing approach (Sec. 4.2)",
        study: Study::new(&airplane, Some(&landing_sheet), None)?,
    };
    let mut best_gains: Vec<(&str, [f64; 4])> = Vec::new();
    let mut sec = 2;
    for (cond, sweeps) in [(&cruise, CRUISE_SWEEPS), (&landing, LANDING_SWEEPS)] {
        let st = &cond.study;
        let p0 = st.program(&[])?;
        let base = st.evaluate(&sets_of(&[0.0; 4]));
        let quantity = st.objective.definition();
        let _ = writeln!(md, "## {sec}. {}\n", cond.title);
        sec += 1;
        let _ = writeln!(
            md,
            "Board `airplane.ron` (Figs. 6–9) with sheet `{}.ron`. The quantity minimised, as in the paper: {quantity}.\n",
            cond.key
        );
        // Baseline and initial responses.
        let init = bookkeeping::initial_values(&p0);
        let value = |v: &str| init.iter().find(|(n, _, _)| n == v).map(|x| x.2);
        let sign = if cond.key == "landing" { -1.0 } else { 1.0 };
        let _ = writeln!(md, "Unalleviated (K = 0):\n");
        let _ = writeln!(
            md,
            "| quantity | machine reading `∫e² dτ` (V²·macsec) | physical mean square |\n|---|---|---|"
        );
        for (i, m) in p0.meters.iter().enumerate() {
            let v = &p0.variables[m.variable];
            let _ = writeln!(
                md,
                "| {} | {} | {} {} |",
                v.name,
                sig(base.machine[i]),
                sig(base.mean_squares[i]),
                plots::squared(&v.unit)
            );
        }
        for c in &base.criteria {
            let _ = writeln!(
                md,
                "| {} | {} | r = {} (time scale kept; the paper's r is {} of it) |",
                c.name,
                sig(c.machine),
                sig(c.physical),
                1.0 / p0.time.problem_per_macsec
            );
        }
        let _ = writeln!(
            md,
            "\nInitial responses to the gust step: n(0+) = {} g, q̂(0+) = {} rad/airsec (with the paper's sign).\n",
            fmt_opt(value("n").map(|v| sign * v)),
            fmt_opt(value("q_hat").map(|v| sign * v))
        );
        // Sweeps.
        let results: Vec<SweepResult> =
            sweeps.par_iter().map(|s| SweepResult::run(st, s)).collect();
        clock.lap(&format!("{}: sweeps and their optima", cond.key));
        let _ = writeln!(
            md,
            "### Sweeps\n\n| figure | sweep | optimum | objective there | within 1 % of it for | reduction from the gain at 0 | first invalid points |\n|---|---|---|---|---|---|---|"
        );
        for r in &results {
            let invalid: Vec<String> = r
                .values
                .iter()
                .zip(&r.evals)
                .filter(|(_, e)| !e.outcome.valid())
                .take(3)
                .map(|(v, e)| format!("{} ({})", sig(*v), word(&e.outcome)))
                .collect();
            let _ = writeln!(
                md,
                "| {} | {} | {} = {} | {} | {} | {} | {} |",
                r.spec.fig,
                spec_label(r.spec),
                r.spec.gain,
                fmt_opt(r.optimum.map(|o| o.0)),
                fmt_opt(r.optimum.map(|o| o.1)),
                r.flat(&r.objective).map_or("—".into(), |(a, b)| format!(
                    "{} = {}…{}",
                    r.spec.gain,
                    sig(a),
                    sig(b)
                )),
                r.reduction().map_or("—".into(), |v| format!("{v:.1} %")),
                if invalid.is_empty() {
                    "none".into()
                } else {
                    invalid.join(", ")
                }
            );
        }
        // Where the paper's gain ranges overload this scaling: the range of
        // overloaded points of each sweep and the amplifiers.
        let overloads: Vec<String> = results
            .iter()
            .filter_map(|r| {
                let mut at: Vec<f64> = Vec::new();
                let mut who: Vec<String> = Vec::new();
                for (v, e) in r.values.iter().zip(&r.evals) {
                    if let Some(c) = e.outcome.overloaded() {
                        at.push(*v);
                        if !who.iter().any(|w| w == c) {
                            who.push(c.to_string());
                        }
                    }
                }
                let (first, last) = (at.first()?, at.last()?);
                Some(format!(
                    "{} for {} = {}…{} ({} of {} points; {})",
                    spec_label(r.spec),
                    r.spec.gain,
                    sig(*first),
                    sig(*last),
                    at.len(),
                    r.values.len(),
                    who.iter()
                        .map(|c| format!("`{c}`"))
                        .collect::<Vec<_>>()
                        .join(", ")
                ))
            })
            .collect();
        if overloads.is_empty() {
            let _ = writeln!(
                md,
                "\nNo amplifier overloads anywhere in these sweeps: the paper's scale factors keep the machine inside ±100 V over its gain ranges.\n"
            );
        } else {
            let _ = writeln!(
                md,
                "\nWith these scale factors (the paper's for the variables, the sheet's for the meters) the machine overloads (readings invalid, marked ×) in: {}. An operator would have rescaled there: `anacomp scale` writes such a sheet, and the table of the paper's numbers below uses one wherever a number's reading overloads.\n",
                overloads.join("; ")
            );
        }
        let mut figs: Vec<&str> = results.iter().map(|r| r.spec.fig).collect();
        figs.dedup();
        for fig in figs {
            let lines: Vec<plots::SweepLine> = results
                .iter()
                .filter(|r| r.spec.fig == fig)
                .map(|r| (spec_label(r.spec), r.values.as_slice(), r.evals.as_slice()))
                .collect();
            let gain = results
                .iter()
                .find(|r| r.spec.fig == fig)
                .map_or("K", |r| r.spec.gain);
            let unit = p0
                .setup
                .parameters
                .iter()
                .find(|q| q.name == gain)
                .map_or(String::new(), |q| q.unit.clone());
            let stem = format!("{}_fig{fig}", cond.key);
            let references: Vec<(usize, String, f64)> = results
                .iter()
                .filter(|r| r.spec.fig == fig)
                .enumerate()
                .filter_map(|(k, r)| {
                    r.spec
                        .paper_optimum
                        .map(|x| (k, format!("{}: paper's optimum", spec_label(r.spec)), x))
                })
                .collect();
            charts.push((
                stem.clone(),
                plots::sweep_chart_with(
                    &p0,
                    gain,
                    &unit,
                    &lines,
                    format!("{}: the counterpart of the paper's Fig. {fig}", cond.title),
                    plots::DEFAULT_Y_SCALE,
                    &references,
                ),
            ));
            let _ = writeln!(md, "\n![Fig. {fig} counterpart]({stem}.png)");
        }
        let _ = writeln!(md);
        best_gains.push((
            cond.key,
            if cond.key == "cruise" {
                paper::CRUISE_BEST
            } else {
                paper::LANDING_BEST
            },
        ));
        // Transients (cruise, Figs. 12, 14, 16).
        if cond.key == "cruise" {
            for (fig, gain, vals) in [
                ("12", "K1", [-0.05, 0.0, 0.1]),
                ("14", "K2", [-0.4, 0.0, 0.6]),
                ("16", "K3", [0.0, 1000.0, 3000.0]),
            ] {
                let mut runs = Vec::new();
                let mut last = None;
                for v in vals {
                    let (p, run) = st.transient(&[(gain.to_string(), v)], 30.0)?;
                    runs.push((format!("{gain} = {v}"), run.trace));
                    last = Some(p);
                }
                if let Some(p) = last {
                    let stem = format!("cruise_fig{fig}");
                    charts.push((stem.clone(), plots::transient_chart(&p, &runs, format!("the counterpart of the paper's Fig. {fig}: {gain} varied, machine volts"))));
                    let _ = writeln!(
                        md,
                        "![Fig. {fig} counterpart: transients for several {gain}]({stem}.png)\n"
                    );
                }
            }
        }
        clock.lap(&format!("{}: table rows and transients", cond.key));
        // Optimisation.
        let ranges = Ranges::from_sheet(cond.study.sheet)?;
        let opt = st.optimize(&ranges);
        let paper_best = *best_gains.last().map(|(_, k)| k).expect("pushed above");
        md += &optimisation::section(
            &opt,
            &[("paper's best gains", paper_best, st.objective(&paper_best))],
        );
        clock.lap(&format!("{}: optimisation", cond.key));
    }

    // --- The paper's numbers and the forensic search --------------------------
    let _ = writeln!(
        md,
        "## {sec}. Every number the paper reports, beside the emulator's\n"
    );
    sec += 1;
    let as_shipped = board::parse_sheet(
        "PotSheet(title: \"as shipped\")",
        &patchboards.join("fig3_etkin.ron"),
    )?;
    let numbers_of =
        |c: paper::Condition| -> Vec<paper::PaperNumber> { paper::of(c).copied().collect() };
    let mut stated =
        section::answer_all(&fig3, &as_shipped, &[], &numbers_of(paper::Condition::Fig3))?;
    for (c, sheet) in [
        (paper::Condition::Cruise, &cruise_sheet),
        (paper::Condition::Landing, &landing_sheet),
    ] {
        stated.extend(section::answer_all(&airplane, sheet, &[], &numbers_of(c))?);
    }
    let _ = writeln!(md, "{}", section::comparison(&stated));
    clock.lap("the paper's numbers (machine runs)");
    let _ = writeln!(md, "## {sec}. What the 1960 machine computed\n");
    sec += 1;
    let _ = writeln!(
        md,
        "{}",
        section::forensics(&airplane, &cruise_sheet, &landing_sheet, &stated)?
    );
    clock.lap("forensic search");

    // --- Linear cross-checks -------------------------------------------------
    let _ = writeln!(
        md,
        "## {sec}. Linear analysis: the same boards checked three ways\n"
    );
    sec += 1;
    let _ = writeln!(
        md,
        "| board | gains | meter | RK4 | Lyapunov | ∫\\|G\\|²Φ dω | RK4 − Lyapunov | FD − Lyapunov |\n|---|---|---|---|---|---|---|---|"
    );
    let settings = [
        ("cruise", [0.0; 4]),
        ("cruise", best_gains[0].1),
        ("landing", [0.0; 4]),
        ("landing", best_gains[1].1),
    ];
    let checked: Vec<(String, CheckResult)> = settings
        .par_iter()
        .map(|(key, k)| {
            let cond = if *key == "cruise" { &cruise } else { &landing };
            let p = cond.study.program(&sets_of(k))?;
            Ok((
                format!("{key} K = ({}, {}, {}, {})", k[0], k[1], k[2], k[3]),
                check::check(&p)?,
            ))
        })
        .collect::<Result<_, ReportError>>()?;
    let mut checks: Vec<(String, CheckResult)> = vec![("Fig. 3".into(), c3.clone())];
    checks.extend(checked);
    for (label, c) in &checks {
        for m in &c.meters {
            let _ = writeln!(
                md,
                "| {label} | | {} | {} | {} | {} | {:.1e} | {} |",
                m.variable,
                present::sig(m.rk4, 10),
                present::sig(m.lyapunov, 10),
                m.frequency.map_or("—".into(), |f| present::sig(f, 10)),
                m.relative(m.rk4, m.lyapunov),
                m.frequency.map_or("—".into(), |f| format!(
                    "{:.1e}",
                    m.relative(f, m.lyapunov)
                ))
            );
        }
    }
    let worst = checks
        .iter()
        .map(|(label, c)| {
            c.worst_difference()
                .map_err(|error| ReportError::NotJudged {
                    label: label.clone(),
                    error,
                })
        })
        .collect::<Result<Vec<f64>, _>>()?
        .into_iter()
        .fold(0.0, f64::max);
    let _ = writeln!(
        md,
        "\nWorst disagreement: {worst:.1e} (tolerance of `anacomp check`: 1e-6).\n"
    );

    // --- Beyond the paper ------------------------------------------------------
    let _ = writeln!(
        md,
        "## {sec}. Beyond the paper: Dryden and von Kármán turbulence\n"
    );
    let _ = writeln!(
        md,
        "The board's exponential gust stands, by Etkin's theorem, for the spectrum `Φ = A²/(π(b² + ω²))`; the paper chose `A` and `b` (Eq. 2.18) to match the Dryden spectrum (Eq. 2.15) in variance and at high frequency. Here are the mean squares for the Dryden spectrum itself and for the von Kármán spectrum (second source, Eq. 11) of the same σ and L (σ = 10 ft/s, L = 1000 ft, `λ = 2L/c` = 130 airsecs); one-sided spectra throughout.\n"
    );
    let _ = writeln!(
        md,
        "| condition | variable | exponential | Dryden | change | von Kármán | change |\n|---|---|---|---|---|---|---|"
    );
    for (label, c) in checks.iter().skip(1) {
        for m in &c.meters {
            let ch = |v: Option<f64>| match (v, m.frequency) {
                (Some(a), Some(b)) if b != 0.0 => format!("{:+.1} %", 100.0 * (a / b - 1.0)),
                _ => "—".into(),
            };
            let _ = writeln!(
                md,
                "| {label} | {} | {} | {} | {} | {} | {} |",
                m.variable,
                fmt_opt(m.frequency),
                fmt_opt(m.dryden),
                ch(m.dryden),
                fmt_opt(m.von_karman),
                ch(m.von_karman)
            );
        }
    }
    if let Some((_, c)) = checks.get(1) {
        let p = cruise.study.program(&[])?;
        for (suffix, chart) in check_view::charts(&p, c) {
            charts.push((format!("cruise_{suffix}"), chart));
        }
        let _ = writeln!(
            md,
            "\n![Spectra, cruise, K = 0: the three input spectra and the response spectra](cruise_spectrum.png)\n\n![Responses, cruise, K = 0: RK4 trace, Duhamel's integral over the Fourier step response](cruise_response.png)\n"
        );
    }
    let changes = |f: &dyn Fn(&check::MeterCheck) -> Option<f64>| -> (f64, f64) {
        checks
            .iter()
            .skip(1)
            .flat_map(|(_, c)| c.meters.iter())
            .filter_map(|m| Some(100.0 * (f(m)? / m.frequency.filter(|v| *v > 0.0)? - 1.0)))
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
                (a.min(v), b.max(v))
            })
    };
    let (d0, d1) = changes(&|m| m.dryden);
    let (v0, v1) = changes(&|m| m.von_karman);
    let finite_n0 = checks
        .iter()
        .skip(1)
        .flat_map(|(_, c)| c.meters.iter())
        .any(|m| m.n0_dryden.is_some());
    // The densities compared where they matter: at ω = 0 and at the cruise
    // short-period frequency (K = 0).
    let p = cruise.study.program(&[])?;
    let lin = LinearModel::extract(&p)?;
    let fm = FrequencyModel::new(&p, &lin)?;
    let exponential = fm.exponential_spectrum();
    let densities = Spectrum::dryden_of(&exponential).and_then(|d| {
        let vk = Spectrum::von_karman_of(&d)?;
        let w = lin.modes().iter().find(|m| m.lambda.im > 0.0)?.omega;
        Some((
            exponential.density(0.0) / d.density(0.0),
            w,
            exponential.density(w) / d.density(w),
            vk.density(w) / d.density(w),
        ))
    });
    let _ = writeln!(
        md,
        "The Dryden spectrum itself gives mean squares {d0:+.1} % to {d1:+.1} % different from the exponential approximation that stands for it, and the von Kármán spectrum of the same σ and L changes them by {v0:+.1} % to {v1:+.1} %.{} {}\n",
        densities.map_or(String::new(), |(r0, w, r1, r2)| format!(
            " Against the Dryden density, the exponential spectrum has {} times it at ω = 0 and {} times it at the cruise short-period frequency (ω = {} rad/airsec at K = 0), where the von Kármán spectrum has {} times it.",
            present::sig(r0, 3),
            present::sig(r1, 3),
            present::sig(w, 3),
            present::sig(r2, 3)
        )),
        if finite_n0 {
            "Zero-crossing counts (Eq. 9) are in the output of `anacomp check`."
        } else {
            "Zero-crossing counts (Eq. 9) are infinite for n, q and η in all three spectra: each responds to the gust through a direct term, so its response spectrum falls no faster than the input's and `∫ω²Φ dω` diverges (a measured N0 is always truncated, as the second source says)."
        }
    );
    clock.lap("linear checks and spectra");

    // --- The real machine ------------------------------------------------------
    sec += 1;
    let _ = writeln!(md, "## {sec}. The 1960 machine's imperfections\n");
    let mut studies = Vec::new();
    for (cond, best) in [
        (&cruise, [0.44, 0.40, 250.0, 0.0]),
        (&landing, [0.30, 0.25, 170.0, 0.0]),
    ] {
        let sheet = cond
            .study
            .sheet
            .ok_or_else(|| ReportError::NoSheet(cond.title.to_string()))?;
        studies.push(crate::study::imperfections::study(
            cond.study.board,
            sheet,
            best,
            1,
        )?);
    }
    let _ = writeln!(md, "{}", imperfections::section(&studies));
    clock.lap("imperfection study");

    // --- Etkin's theorem on the machine ------------------------------------
    sec += 1;
    let _ = writeln!(md, "## {sec}. Etkin's theorem on the machine\n");
    let _ = writeln!(
        md,
        "The boards `fig3_turbulence.ron` and `airplane_turbulence.ron` drive the same systems from a noise generator through the first-order filter whose output has the exponential spectrum that Etkin's theorem pairs with the gust. By the theorem, each mean square in that random turbulence equals the exponential gust's integral square. The runs below are short, to keep the reproduction quick (`anacomp turbulence` runs as many and as long as asked); the interval is Student's t at 95 %; \"held exact\" is the stationary mean square of the machine's held noise (discrete Lyapunov equation).\n"
    );
    let _ = writeln!(
        md,
        "| board | meter | runs × macsecs | mean square | 95 % interval | held exact | exponential gust (Lyapunov) | inside |\n|---|---|---|---|---|---|---|---|"
    );
    for (board_file, sheet_file, gust_board, gust_sheet, runs, duration) in [
        (
            "fig3_turbulence.ron",
            None,
            "fig3_etkin.ron",
            None,
            8,
            4000.0,
        ),
        (
            "airplane_turbulence.ron",
            Some("cruise_turbulence.ron"),
            "airplane.ron",
            Some("cruise.ron"),
            4,
            4000.0,
        ),
    ] {
        let b = load_b(board_file)?;
        let s = sheet_file.map(load_s).transpose()?;
        let settings = Settings {
            sheet: s.as_ref(),
            ..Settings::default()
        };
        let t = turbulence::run(&b, &settings, &turbulence::Request::new(duration, runs, 1))?;
        let gb = load_b(gust_board)?;
        let gs = gust_sheet.map(load_s).transpose()?;
        let g = turbulence::gust_reference(
            &gb,
            &Settings {
                sheet: gs.as_ref(),
                ..Settings::default()
            },
        )?;
        for (i, m) in t.meters.iter().enumerate() {
            let exact = g
                .meters
                .iter()
                .find(|x| x.name == m.name)
                .map(|x| x.lyapunov);
            let held = t.exact.as_ref().ok().map(|e| e.held[i]);
            let inside = match (m.ci95, exact) {
                (Some((lo, hi)), Some(x)) => {
                    if (lo..=hi).contains(&x) {
                        "yes"
                    } else {
                        "no"
                    }
                }
                _ => "—",
            };
            let _ = writeln!(
                md,
                "| `{board_file}` | {} ({}) | {runs} × {} | {} | {} | {} | {} | {inside} |",
                m.name,
                m.variable,
                sig(duration),
                sig(m.mean),
                m.ci95.map_or("—".into(), |(lo, hi)| format!(
                    "{} … {}",
                    sig(lo),
                    sig(hi)
                )),
                fmt_opt(held),
                fmt_opt(exact),
            );
        }
        if board_file == "fig3_turbulence.ron" {
            charts.push((
                "turbulence_fig3_convergence".into(),
                crate::present::turbulence::convergence_chart(&t),
            ));
        }
    }
    let _ = writeln!(
        md,
        "\n![Fig. 3 in random turbulence: the running mean square converging](turbulence_fig3_convergence.png)\n"
    );
    clock.lap("Etkin's theorem on the machine");

    // --- Discrete ramp gusts -------------------------------------------------
    sec += 1;
    let _ = writeln!(md, "## {sec}. Discrete ramp gusts (the RAE paper)\n");
    let _ = writeln!(
        md,
        "The RAE paper computes the peak responses to ramp gusts of 0–300 ft, the gust velocity rising linearly to a held maximum. `airplane_ramp.ron` patches that gust from a time base and a limiter in place of the exponential generator; each ramp length is one run, peaks per unit gust velocity.\n"
    );
    let gusts = crate::study::gusts::study(patchboards, &crate::study::gusts::rae_lengths())?;
    let _ = writeln!(md, "{}", crate::present::gusts::table(&gusts));
    charts.push(("gusts".into(), crate::present::gusts::chart(&gusts)));
    let _ = writeln!(
        md,
        "![Response to discrete ramp gusts: peak per unit gust velocity against ramp length](gusts.png)\n"
    );
    clock.lap("discrete ramp gusts");
    Ok(Reproduction {
        markdown: md,
        charts,
        timing: clock.laps,
    })
}

/// Wall time and board runs per part of the reproduction.
struct Clock {
    start: std::time::Instant,
    runs: u64,
    laps: Vec<(String, f64, u64)>,
}

impl Clock {
    fn new() -> Self {
        Self {
            start: std::time::Instant::now(),
            runs: engine::runs_so_far(),
            laps: Vec::new(),
        }
    }

    fn lap(&mut self, part: &str) {
        let now = engine::runs_so_far();
        self.laps.push((
            part.to_string(),
            self.start.elapsed().as_secs_f64(),
            now - self.runs,
        ));
        self.start = std::time::Instant::now();
        self.runs = now;
    }
}

/// The report with its footer: the computation's `summary` line and the
/// table of where the time went, each part's wall time to three
/// significant digits.
pub fn with_footer(repro: &Reproduction, summary: &str) -> String {
    let mut report = format!(
        "{}\n---\n\n*Computation: {summary} (PNG rendering not included).*\n\n| part | wall s | board runs |\n|---|---|---|\n",
        repro.markdown
    );
    for (part, secs, n) in &repro.timing {
        let _ = writeln!(report, "| {part} | {} | {n} |", present::sig(*secs, 3));
    }
    report
}

/// Tallies what a reproduction cost: runs made and threads used.
pub fn summary(runs: u64, seconds: f64, threads: usize) -> String {
    format!("{runs} board runs in {seconds:.2} s wall on {threads} thread(s)")
}
