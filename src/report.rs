//! `anacomp reproduce`: McClean (1960) re-run on the emulated machine. The
//! Fig. 3 check, every sweep of Secs. 3.3 and 4.2, the transients, both
//! optimisations, the linear cross-checks, the spectra beyond the paper, a
//! table of every number the paper reports beside the emulator's, and a
//! search for the single machine setting that best explains the paper's
//! numbers. Produces Markdown and charts; the CLI writes them.

use std::fmt::Write;
use std::path::Path;

use rayon::prelude::*;

use crate::board::{self, LoadedSheet};
use crate::bookkeeping;
use crate::check::{self, CheckResult};
use crate::compiler::{Settings, compile};
use crate::engine;
use crate::imperfections;
use crate::linear::Stability;
use crate::optimize;
use crate::plots;
use crate::present;
use crate::render::Chart;
use crate::study::{Evaluation, GAINS, Objective, Ranges, Status, Study, sets_of, sig};
use crate::turbulence;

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
    /// Degrees of elevator per unit of K3 in rad/(rad/s): 57.3 / (airsecs per s).
    airsec_per_s: f64,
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

/// Why an optimum may sit far from the paper's: how flat the curve is there,
/// or that it is still falling at the end of the range.
fn optimum_note(r: Option<&SweepResult>) -> String {
    let Some(r) = r else { return String::new() };
    let Some((x, _)) = r.optimum else {
        return "no valid point in the sweep".into();
    };
    let (lo, hi) = (r.values[0], *r.values.last().expect("values"));
    let objective = &r.objective;
    let mut note = String::new();
    if let Some((a, b)) = r.flat(objective) {
        note = format!(
            "objective within 1 % of its minimum for {} = {}…{}",
            r.spec.gain,
            sig(a),
            sig(b)
        );
    }
    if (x - lo).abs() < 1e-9 * (hi - lo) || (x - hi).abs() < 1e-6 * (hi - lo).max(1.0) {
        note += "; still falling at the end of the sweep's range";
    }
    note
}

/// One row of the comparison table.
struct Row {
    what: String,
    paper: String,
    paper_value: Option<f64>,
    emulator: Option<f64>,
    note: String,
}

impl Row {
    fn new(
        what: impl Into<String>,
        paper: &str,
        paper_value: Option<f64>,
        emulator: Option<f64>,
        note: String,
    ) -> Self {
        Row {
            what: what.into(),
            paper: paper.to_string(),
            paper_value,
            emulator,
            note,
        }
    }
}

fn pct(a: Option<f64>, b: Option<f64>) -> Option<f64> {
    Some(100.0 * (1.0 - a? / b?))
}

/// Text for a Markdown table cell: `|` escaped, so it does not end the cell.
fn cell(text: &str) -> String {
    text.replace('|', "\\|")
}

fn fmt_opt(v: Option<f64>) -> String {
    v.map_or("—".into(), sig)
}

/// Runs the whole reproduction from the boards in `patchboards`.
pub fn reproduce(patchboards: &Path) -> Result<Reproduction, String> {
    let load_b = |n: &str| board::load_board(&patchboards.join(n)).map_err(|e| e.to_string());
    let load_s = |n: &str| board::load_sheet(&patchboards.join(n)).map_err(|e| e.to_string());
    let fig3 = load_b("fig3_etkin.ron")?;
    let airplane = load_b("airplane.ron")?;
    let cruise_sheet = load_s("cruise.ron")?;
    let landing_sheet = load_s("landing.ron")?;
    let mut md = String::new();
    let mut charts: Vec<(String, Chart)> = Vec::new();
    let mut rows: Vec<Row> = Vec::new();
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
    let p3 = compile(&fig3, &Settings::default()).map_err(|e| e.to_string())?;
    let run3 = engine::run(&p3);
    let r3 = bookkeeping::readings(&p3, &run3.meters);
    let c3 = check::check(&p3).map_err(|e| e.to_string())?;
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
    let _ = writeln!(md, "| paper (graphical, Figs. 4–5) | 470 | 235 |\n");
    let _ = writeln!(
        md,
        "RK4 − Lyapunov: {:.1e} relative; frequency domain − Lyapunov: {:.1e}. The paper's 470 is {:.1} % below the exact value: \
         it is twice an area measured by hand under a plotted curve whose tall, narrow peak at ω → 0 and long ω⁻⁶ tail a graph resolves poorly.\n",
        m3.relative(m3.rk4, m3.lyapunov),
        m3.relative(fd3, m3.lyapunov),
        100.0 * (1.0 - 470.0 / m3.lyapunov)
    );
    rows.push(Row::new(
        "Fig. 3: ∫x² dt",
        "470",
        Some(470.0),
        Some(m3.lyapunov),
        "graphical integration in the paper".to_string(),
    ));
    rows.push(Row::new(
        "Fig. 3: area under |G|²Φ, 0…∞",
        "235",
        Some(235.0),
        Some(fd3 / 2.0),
        "as above".to_string(),
    ));
    charts.push((
        "fig3_trace".into(),
        plots::run_chart(
            &p3,
            &run3,
            &r3,
            format!("{} (fig3_etkin.ron)", p3.title),
            "pots as shipped".into(),
        ),
    ));
    for (suffix, chart) in check::charts(&p3, &c3) {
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
        airsec_per_s: 95.3,
    };
    let landing = Condition {
        key: "landing",
        title: "Landing approach (Sec. 4.2)",
        study: Study::new(&airplane, Some(&landing_sheet), None)?,
        airsec_per_s: 38.2,
    };
    let mut best_gains: Vec<(&str, [f64; 4])> = Vec::new();
    let mut sec = 2;
    for (cond, sweeps) in [(&cruise, CRUISE_SWEEPS), (&landing, LANDING_SWEEPS)] {
        let st = &cond.study;
        let p0 = st.program(&[]).map_err(|e| e.to_string())?;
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
        if cond.key == "cruise" {
            rows.push(Row::new(
                "cruise: n(0+), g",
                "0.039",
                Some(0.039),
                value("n"),
                "Eq. 3.13 approximates".to_string(),
            ));
            rows.push(Row::new(
                "cruise: q̂(0+), rad/airsec",
                "2.02e-5",
                Some(2.02e-5),
                value("q_hat"),
                "18.7 α_g(0)/1900 = 2.047e-5 exactly".to_string(),
            ));
            rows.push(Row::new(
                "cruise: useful range of e_n² (K = 0 at the top)",
                "120–220",
                Some(220.0),
                Some(base.machine[0]),
                "machine reading at K = 0".to_string(),
            ));
        }
        // Sweeps.
        let results: Vec<SweepResult> =
            sweeps.par_iter().map(|s| SweepResult::run(st, s)).collect();
        clock.lap(&format!("{}: sweeps and their optima", cond.key));
        let _ = writeln!(
            md,
            "### Sweeps\n\n| figure | sweep | optimum | objective there | reduction from the gain at 0 | first invalid points |\n|---|---|---|---|---|---|"
        );
        for r in &results {
            let invalid: Vec<String> = r
                .values
                .iter()
                .zip(&r.evals)
                .filter(|(_, e)| e.status != Status::Valid)
                .take(3)
                .map(|(v, e)| format!("{} ({})", sig(*v), e.status.word()))
                .collect();
            let _ = writeln!(
                md,
                "| {} | {} | {} = {} | {} | {} | {} |",
                r.spec.fig,
                spec_label(r.spec),
                r.spec.gain,
                fmt_opt(r.optimum.map(|o| o.0)),
                fmt_opt(r.optimum.map(|o| o.1)),
                r.reduction().map_or("—".into(), |v| format!("{v:.1} %")),
                if invalid.is_empty() {
                    "none".into()
                } else {
                    invalid.join(", ")
                }
            );
        }
        // Where the paper's gain ranges overload this scaling.
        let overloads: Vec<String> = results
            .iter()
            .filter_map(|r| {
                r.values
                    .iter()
                    .zip(&r.evals)
                    .find_map(|(v, e)| match &e.status {
                        Status::Overloaded(c) => Some(format!(
                            "{} from {} = {} (`{c}`)",
                            spec_label(r.spec),
                            r.spec.gain,
                            sig(*v)
                        )),
                        _ => None,
                    })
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
                "\nWith these scale factors (the paper's for the variables, the sheet's for the meters) the machine overloads (readings invalid, marked ×) in: {}. A real operator would have rescaled there.\n",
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
        // Paper rows from the sweeps.
        let find = |fig: &str, fixed_len: usize| {
            results
                .iter()
                .find(|r| r.spec.fig == fig && r.spec.fixed.len() == fixed_len)
        };
        let q_ratio = |k: [f64; 4]| -> Option<f64> {
            let e = st.evaluate(&sets_of(&k));
            (e.status == Status::Valid && base.status == Status::Valid)
                .then(|| e.mean_squares[1] / base.mean_squares[1])
        };
        let red_at = |k: [f64; 4]| pct(st.objective(&k), st.objective(&[0.0; 4]));
        let boundary = |k: [f64; 4], g: usize, stable: f64, unstable: f64| {
            stability_boundary(st, k, g, stable, unstable)
        };
        if cond.key == "cruise" {
            let k1 = find("11", 0);
            rows.push(Row::new(
                "cruise K1 alone: optimum",
                "0.04",
                Some(0.04),
                k1.and_then(|r| r.optimum.map(|o| o.0)),
                optimum_note(k1),
            ));
            rows.push(Row::new(
                "cruise K1 alone: reduction at the optimum, %",
                "≈2",
                Some(2.0),
                k1.and_then(SweepResult::reduction),
                String::new(),
            ));
            rows.push(Row::new(
                "cruise K1 = 0.04 alone: reduction, %",
                "≈2",
                Some(2.0),
                red_at([0.04, 0.0, 0.0, 0.0]),
                "at the paper's optimum".to_string(),
            ));
            rows.push(Row::new(
                "cruise K1 = 0.04 alone: q̄² ratio to K = 0",
                "2.6",
                Some(2.6),
                q_ratio([0.04, 0.0, 0.0, 0.0]),
                String::new(),
            ));
            rows.push(Row::new(
                "cruise K1 alone: divergence limit",
                "≈ −0.07",
                Some(-0.07),
                boundary([0.0; 4], 0, 0.0, -0.5),
                "eigenvalue boundary".to_string(),
            ));
            let k1b = find("11", 2);
            rows.push(Row::new(
                "cruise K1 with K2 = 0.40, K3 = 250: optimum",
                "0.44",
                Some(0.44),
                k1b.and_then(|r| r.optimum.map(|o| o.0)),
                optimum_note(k1b),
            ));
            let k2 = find("13", 0);
            rows.push(Row::new(
                "cruise K2 alone: optimum",
                "0.68",
                Some(0.68),
                k2.and_then(|r| r.optimum.map(|o| o.0)),
                optimum_note(k2),
            ));
            rows.push(Row::new(
                "cruise K2 = 0.68 alone: reduction, %",
                "20",
                Some(20.0),
                red_at([0.0, 0.68, 0.0, 0.0]),
                String::new(),
            ));
            rows.push(Row::new(
                "cruise K2 = 0.68 alone: q̄² reduction, %",
                "58",
                Some(58.0),
                q_ratio([0.0, 0.68, 0.0, 0.0]).map(|r| 100.0 * (1.0 - r)),
                String::new(),
            ));
            let k2b = find("13", 2);
            rows.push(Row::new(
                "cruise K2 with K1 = 0.44, K3 = 250: optimum",
                "0.40",
                Some(0.40),
                k2b.and_then(|r| r.optimum.map(|o| o.0)),
                optimum_note(k2b),
            ));
            rows.push(Row::new(
                "cruise K2 with K1 = 0.44, K3 = 250: reduction due to K2, %",
                "5.5",
                Some(5.5),
                k2b.and_then(SweepResult::reduction),
                String::new(),
            ));
            rows.push(Row::new(
                "cruise K2 with K1 = 0.44, K3 = 250: instability at",
                "1.0",
                Some(1.0),
                boundary([0.44, 0.4, 250.0, 0.0], 1, 0.4, 5.0),
                "eigenvalue boundary above 0.4".to_string(),
            ));
            rows.push(Row::new(
                "cruise K3 = 3700 alone: reduction, %",
                "28",
                Some(28.0),
                red_at([0.0, 0.0, 3700.0, 0.0]),
                String::new(),
            ));
            rows.push(Row::new(
                "cruise K3 = 500 alone: reduction, %",
                "22",
                Some(22.0),
                red_at([0.0, 0.0, 500.0, 0.0]),
                "also Sec. 5: 300 deg/(rad/s)".to_string(),
            ));
            let k3b = find("15", 2);
            rows.push(Row::new(
                "cruise K3 with K1 = 0.44, K2 = 0.40: optimum",
                "250",
                Some(250.0),
                k3b.and_then(|r| r.optimum.map(|o| o.0)),
                optimum_note(k3b),
            ));
            rows.push(Row::new(
                "cruise K3 with K1 = 0.44, K2 = 0.40: reduction due to K3, %",
                "14.6",
                Some(14.6),
                k3b.and_then(SweepResult::reduction),
                String::new(),
            ));
            let k4_630 = 630.0 / 57.3 * cond.airsec_per_s * cond.airsec_per_s;
            rows.push(Row::new(
                format!(
                    "cruise K4 = 630 deg/(rad/s²) = {} alone: reduction, %",
                    sig(k4_630)
                ),
                "25",
                Some(25.0),
                red_at([0.0, 0.0, 0.0, k4_630]),
                String::new(),
            ));
            let k4b = find("17", 3);
            rows.push(Row::new(
                "cruise K4 with the others set: optimum",
                "0",
                None,
                k4b.and_then(|r| r.optimum.map(|o| o.0)),
                optimum_note(k4b),
            ));
            rows.push(Row::new(
                "cruise best (0.44, 0.40, 250, 0): reduction, %",
                "36",
                Some(36.0),
                red_at([0.44, 0.40, 250.0, 0.0]),
                String::new(),
            ));
            best_gains.push(("cruise", [0.44, 0.40, 250.0, 0.0]));
        } else {
            rows.push(Row::new(
                "landing K1 = 0.25 alone: reduction, %",
                "16",
                Some(16.0),
                red_at([0.25, 0.0, 0.0, 0.0]),
                String::new(),
            ));
            rows.push(Row::new(
                "landing K1 alone: optimum",
                "0.25",
                Some(0.25),
                find("19", 0).and_then(|r| r.optimum.map(|o| o.0)),
                optimum_note(find("19", 0)),
            ));
            rows.push(Row::new(
                "landing K1 = 0.25 alone: q̄² ratio to K = 0",
                "2.5",
                Some(2.5),
                q_ratio([0.25, 0.0, 0.0, 0.0]),
                String::new(),
            ));
            rows.push(Row::new(
                "landing K1 with K3 = 170: optimum",
                "0.43",
                Some(0.43),
                find("19", 1).and_then(|r| r.optimum.map(|o| o.0)),
                optimum_note(find("19", 1)),
            ));
            rows.push(Row::new(
                "landing K1 = 0.43, K3 = 170: total reduction, %",
                "30",
                Some(30.0),
                red_at([0.43, 0.0, 170.0, 0.0]),
                String::new(),
            ));
            rows.push(Row::new(
                "landing K1 with K2 = 0.25, K3 = 170: optimum",
                "0.30",
                Some(0.30),
                find("19", 2).and_then(|r| r.optimum.map(|o| o.0)),
                optimum_note(find("19", 2)),
            ));
            rows.push(Row::new(
                "landing K2 = 0.11 alone: reduction, %",
                "13",
                Some(13.0),
                red_at([0.0, 0.11, 0.0, 0.0]),
                String::new(),
            ));
            rows.push(Row::new(
                "landing K2 alone: optimum",
                "0.11",
                Some(0.11),
                find("20", 0).and_then(|r| r.optimum.map(|o| o.0)),
                optimum_note(find("20", 0)),
            ));
            rows.push(Row::new(
                "landing K1 = 0.3, K2 = 0.11: reduction, %",
                "27",
                Some(27.0),
                red_at([0.3, 0.11, 0.0, 0.0]),
                String::new(),
            ));
            rows.push(Row::new(
                "landing K2 with K1 = 0.3, K3 = 180: optimum",
                "0.25",
                Some(0.25),
                find("20", 2).and_then(|r| r.optimum.map(|o| o.0)),
                optimum_note(find("20", 2)),
            ));
            rows.push(Row::new(
                "landing K1 = 0.3, K2 = 0.25, K3 = 180: reduction, %",
                "30",
                Some(30.0),
                red_at([0.3, 0.25, 180.0, 0.0]),
                String::new(),
            ));
            rows.push(Row::new(
                "landing K2 (K1 = 0.3, K3 = 180): divergence at",
                "2.4",
                Some(2.4),
                boundary([0.3, 0.25, 180.0, 0.0], 1, 0.25, 20.0),
                "eigenvalue boundary above 0.25".to_string(),
            ));
            rows.push(Row::new(
                "landing K3 = 250 alone: reduction, %",
                "20",
                Some(20.0),
                red_at([0.0, 0.0, 250.0, 0.0]),
                "also Sec. 5: 375 deg/(rad/s)".to_string(),
            ));
            rows.push(Row::new(
                "landing K3 alone: optimum",
                "250",
                Some(250.0),
                find("21", 0).and_then(|r| r.optimum.map(|o| o.0)),
                optimum_note(find("21", 0)),
            ));
            rows.push(Row::new(
                "landing K3 with K2 = 0.25: optimum",
                "175",
                Some(175.0),
                find("21", 1).and_then(|r| r.optimum.map(|o| o.0)),
                optimum_note(find("21", 1)),
            ));
            rows.push(Row::new(
                "landing K2 = 0.25, K3 = 175: reduction, %",
                "24",
                Some(24.0),
                red_at([0.0, 0.25, 175.0, 0.0]),
                String::new(),
            ));
            rows.push(Row::new(
                "landing K4 alone: best reduction, %",
                "no appreciable",
                None,
                find("22", 0).and_then(SweepResult::reduction),
                String::new(),
            ));
            rows.push(Row::new(
                "landing best (0.30, 0.25, 170, 0): reduction, %",
                "30",
                Some(30.0),
                red_at([0.30, 0.25, 170.0, 0.0]),
                String::new(),
            ));
            best_gains.push(("landing", [0.30, 0.25, 170.0, 0.0]));
        }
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
        md += &optimize::report_section(
            &opt,
            &[("paper's best gains", paper_best, st.objective(&paper_best))],
        );
        clock.lap(&format!("{}: optimisation", cond.key));
    }

    // --- The comparison table ----------------------------------------------
    let _ = writeln!(
        md,
        "## {sec}. Every number the paper reports, beside the emulator's\n"
    );
    sec += 1;
    let _ = writeln!(
        md,
        "Reductions are of the quantity minimised (cruise: `∫e_n² dτ`; landing: R'), from K = 0 unless the row says otherwise.\n"
    );
    let _ = writeln!(
        md,
        "| quantity | paper | emulator | deviation | note |\n|---|---|---|---|---|"
    );
    for r in rows.iter_mut() {
        let opposite = matches!((r.paper_value, r.emulator), (Some(p), Some(e)) if r.what.ends_with('%') && p > 0.0 && e < 0.0);
        if opposite {
            r.note = format!(
                "{}{}the emulator finds an increase here, not a reduction",
                r.note,
                if r.note.is_empty() { "" } else { "; " }
            );
        }
        if r.emulator.is_none() && r.note.is_empty() {
            r.note = "no valid reading there (unstable, overloaded or outside the patch)".into();
        }
    }
    let mut big = Vec::new();
    for r in &rows {
        let dev = match (r.paper_value, r.emulator) {
            (Some(p), Some(e)) if p != 0.0 => Some(100.0 * (e - p) / p.abs()),
            _ => None,
        };
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} | {} |",
            cell(&r.what),
            cell(&r.paper),
            fmt_opt(r.emulator),
            dev.map_or("—".into(), |d| format!("{d:+.0} %")),
            cell(&r.note)
        );
        if dev.is_none_or(|d| d.abs() > 10.0) {
            big.push(r);
        }
    }
    let _ = writeln!(
        md,
        "\n{} of {} numbers differ by more than 10 % (or cannot be compared).\n",
        big.len(),
        rows.len()
    );

    // --- Explaining the deviations -----------------------------------------
    let _ = writeln!(
        md,
        "## {sec}. Why they differ, and the one setting that best explains the paper\n"
    );
    sec += 1;
    let _ = writeln!(md, "{}", explanation());
    for cond in [&cruise, &landing] {
        let _ = writeln!(md, "{}", hypothesis_search(cond)?);
    }
    clock.lap("single-setting search");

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
    let mut checks: Vec<(String, CheckResult)> = vec![("Fig. 3".into(), c3.clone())];
    for (key, k) in [
        ("cruise", [0.0; 4]),
        ("cruise", best_gains[0].1),
        ("landing", [0.0; 4]),
        ("landing", best_gains[1].1),
    ] {
        let cond = if key == "cruise" { &cruise } else { &landing };
        let p = cond
            .study
            .program(&sets_of(&k))
            .map_err(|e| e.to_string())?;
        checks.push((
            format!("{key} K = ({}, {}, {}, {})", k[0], k[1], k[2], k[3]),
            check::check(&p).map_err(|e| e.to_string())?,
        ));
    }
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
        .map(|(label, c)| c.worst_difference().map_err(|e| format!("{label}: {e}")))
        .collect::<Result<Vec<f64>, String>>()?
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
        let p = cruise.study.program(&[]).map_err(|e| e.to_string())?;
        for (suffix, chart) in check::charts(&p, c) {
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
    let _ = writeln!(
        md,
        "The Dryden spectrum itself gives mean squares {d0:+.1} % to {d1:+.1} % different from the exponential approximation that stands for it (the exponential spectrum has 4/3 of the Dryden density at ω = 0 and less at the frequencies the airplane responds to). The von Kármán spectrum of the same σ and L, which falls as ω^(−5/3) instead of ω⁻² and so puts more power near the short-period frequency, changes them by {v0:+.1} % to {v1:+.1} %. {}\n",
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
            .ok_or_else(|| format!("{}: no sheet", cond.title))?;
        studies.push(imperfections::study(cond.study.board, sheet, best, 1)?);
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
        let t = turbulence::run(&b, &settings, &turbulence::Request::new(duration, runs, 1))
            .map_err(|e| e.to_string())?;
        let gb = load_b(gust_board)?;
        let gs = gust_sheet.map(load_s).transpose()?;
        let g = turbulence::gust_reference(
            &gb,
            &Settings {
                sheet: gs.as_ref(),
                ..Settings::default()
            },
        )
        .map_err(|e| e.to_string())?;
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
                turbulence::plots::convergence_chart(&t),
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
    let gusts = crate::gusts::study(patchboards, &crate::gusts::rae_lengths())?;
    let _ = writeln!(md, "{}", crate::gusts::table(&gusts));
    charts.push(("gusts".into(), crate::gusts::chart(&gusts)));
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

/// The gain `g` (others as `k`) where the eigenvalues first cross into
/// instability between `stable` and `unstable`, by bisection.
fn stability_boundary(
    st: &Study,
    k: [f64; 4],
    g: usize,
    stable: f64,
    unstable: f64,
) -> Option<f64> {
    let is_unstable = |x: f64| -> Option<bool> {
        let mut kk = k;
        kk[g] = x;
        let p = st.program(&sets_of(&kk)).ok()?;
        Some(Stability::of(&p).unstable_mode().is_some())
    };
    // Scan for the first unstable point, then bisect.
    let n = 200;
    let mut prev = stable;
    if is_unstable(stable)? {
        return None;
    }
    for i in 1..=n {
        let x = stable + (unstable - stable) * i as f64 / n as f64;
        if is_unstable(x)? {
            let (mut a, mut b) = (prev, x);
            for _ in 0..40 {
                let m = 0.5 * (a + b);
                if is_unstable(m)? { b = m } else { a = m }
            }
            return Some(0.5 * (a + b));
        }
        prev = x;
    }
    None
}

fn explanation() -> &'static str {
    "The emulated boards are checked against an exact solution of the paper's physical equations (Eqs. 3.1, 4.1) to 1e-6, \
so where a number above differs from the paper, it is the paper's machine or its reading of it that differs from those equations, \
not the emulator. Likely causes, in the paper's own account: the equations were set up with hand-derived scale factors on a \
machine whose pots were set to four digits and read by eye from a voltmeter; the optima were read off curves drawn through a \
few points each; and the scan is garbled exactly in the machine equations (Eq. 3.6). The low values of `e_η²` the paper quotes \
(0–25) against the emulator's hundreds at the paper's best cruise gains, and the small effect of K1 at cruise, suggest that \
the elevator loop on the 1960 machine had a different gain from the one the equations give. The search below tests that idea \
one setting at a time.\n"
}

/// Tries each single machine setting (a pot, a parameter's pot per unit, the
/// elevator lag) scaled by factors 0.1…10, scores how well the paper's
/// fixed-gain reductions are then reproduced, and reports the best.
fn hypothesis_search(cond: &Condition) -> Result<String, String> {
    let sheet = cond.study.sheet.ok_or("no sheet")?;
    let targets: Vec<([f64; 4], f64)> = if cond.key == "cruise" {
        vec![
            ([0.04, 0.0, 0.0, 0.0], 2.0),
            ([0.0, 0.68, 0.0, 0.0], 20.0),
            ([0.0, 0.0, 3700.0, 0.0], 28.0),
            ([0.0, 0.0, 500.0, 0.0], 22.0),
            ([0.0, 0.0, 0.0, 99856.0], 25.0),
            ([0.44, 0.40, 250.0, 0.0], 36.0),
        ]
    } else {
        vec![
            ([0.25, 0.0, 0.0, 0.0], 16.0),
            ([0.0, 0.11, 0.0, 0.0], 13.0),
            ([0.3, 0.11, 0.0, 0.0], 27.0),
            ([0.0, 0.0, 250.0, 0.0], 20.0),
            ([0.0, 0.25, 175.0, 0.0], 24.0),
            ([0.30, 0.25, 170.0, 0.0], 30.0),
        ]
    };
    let score = |s: &LoadedSheet| -> Option<(f64, Vec<f64>)> {
        let st = Study {
            sheet: Some(s),
            ..cond.study.clone()
        };
        let b0 = st.objective(&[0.0; 4])?;
        let reds: Vec<f64> = targets
            .iter()
            .map(|(k, _)| st.objective(k).map_or(f64::NAN, |f| 100.0 * (1.0 - f / b0)))
            .collect();
        // A target with no reading (unstable or overloaded there) counts as
        // missing the paper by its whole value.
        let miss: Vec<f64> = targets
            .iter()
            .zip(&reds)
            .map(|((_, t), r)| if r.is_finite() { t - r } else { *t })
            .collect();
        let rms = (miss.iter().map(|d| d * d).sum::<f64>() / targets.len() as f64).sqrt();
        Some((rms, reds))
    };
    let mut knobs: Vec<(String, LoadedSheet)> = Vec::new();
    let factors = [0.1, 0.2, 0.5, 0.8, 1.25, 2.0, 5.0, 10.0];
    for (pot, v) in &sheet.sheet.pots {
        if pot.starts_with("PM_") || pot == "P_GIC" {
            continue; // meter scaling and gust size cancel out of every reduction
        }
        for f in factors {
            if v * f <= 1.0 {
                let mut s = sheet.clone();
                s.sheet.pots.insert(pot.clone(), v * f);
                knobs.push((format!("pot {pot} × {f}"), s));
            }
        }
    }
    for (name, ps) in &sheet.sheet.parameters {
        for f in factors {
            let mut s = sheet.clone();
            let e = s.sheet.parameters.get_mut(name).expect("present");
            if name == "T" {
                e.value = ps.value * f;
                knobs.push((format!("elevator lag T × {f}"), s));
            } else {
                e.pot_per_unit = ps.pot_per_unit * f;
                knobs.push((format!("{name} scaling (pot per unit) × {f}"), s));
            }
        }
    }
    let nominal = score(sheet);
    let mut scored: Vec<(String, f64, Vec<f64>)> = knobs
        .par_iter()
        .filter_map(|(n, s)| score(s).map(|(r, v)| (n.clone(), r, v)))
        .collect();
    scored.sort_by(|a, b| a.1.total_cmp(&b.1));
    let mut md = String::new();
    let _ = writeln!(
        md,
        "### {}: which single setting explains the paper's reductions?\n",
        cond.title
    );
    let _ = writeln!(
        md,
        "Targets (paper's reductions at fixed gains, %): {}. Score: RMS difference in percentage points over the {} targets (a target with no reading, shown as NaN, counts as its whole value). {} candidate settings tried ({} pots and parameters × factors 0.1…10).\n",
        targets
            .iter()
            .map(|(k, t)| format!(
                "{t} at ({}, {}, {}, {})",
                sig(k[0]),
                sig(k[1]),
                sig(k[2]),
                sig(k[3])
            ))
            .collect::<Vec<_>>()
            .join("; "),
        targets.len(),
        knobs.len(),
        knobs.len() / factors.len()
    );
    let _ = writeln!(md, "| setting | RMS (pp) | reductions (%) |\n|---|---|---|");
    if let Some((r, v)) = &nominal {
        let _ = writeln!(
            md,
            "| as the equations say | {r:.1} | {} |",
            v.iter()
                .map(|x| format!("{x:.1}"))
                .collect::<Vec<_>>()
                .join(", ")
        );
    }
    for (n, r, v) in scored.iter().take(5) {
        let _ = writeln!(
            md,
            "| {n} | {r:.1} | {} |",
            v.iter()
                .map(|x| format!("{x:.1}"))
                .collect::<Vec<_>>()
                .join(", ")
        );
    }
    let _ = writeln!(
        md,
        "| paper | 0 | {} |\n",
        targets
            .iter()
            .map(|(_, t)| format!("{t:.1}"))
            .collect::<Vec<_>>()
            .join(", ")
    );
    if let (Some((r0, _)), Some((n, r1, _))) = (&nominal, scored.first()) {
        let second = scored
            .iter()
            .find(|(m, _, _)| m.split(" ×").next() != n.split(" ×").next())
            .map_or(f64::NAN, |x| x.1);
        let verdict = if *r1 < 0.5 * r0 && *r1 < 0.8 * second {
            "a clear best: it more than halves the misfit and no other setting comes close"
        } else if *r1 < 0.7 * r0 {
            "a plausible explanation, but other settings do nearly as well; weak evidence"
        } else {
            "no single setting explains the paper much better than the equations as stated; the differences are more likely reading and plotting errors spread over many numbers"
        };
        let _ = writeln!(
            md,
            "Best: **{n}**, misfit {r1:.1} pp against {r0:.1} pp as stated (next different setting: {second:.1} pp): {verdict}.\n"
        );
    }
    Ok(md)
}

/// Tallies what a reproduction cost: runs made and threads used.
pub fn summary(runs: u64, seconds: f64, threads: usize) -> String {
    format!("{runs} board runs in {seconds:.2} s wall on {threads} thread(s)")
}
