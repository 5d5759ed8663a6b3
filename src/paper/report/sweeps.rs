//! The sweeps of Secs. 3.3 and 4.2: each figure's gain, range and the
//! gains held, run on the board with the optimum refined, and what the
//! report says of each (its label, its reduction, its flat region).

use crate::present::exact;
use crate::study::{Evaluation, GAINS, Objective, Study};

/// One sweep of the paper: the figure, the gain varied, its range, the gains held.
pub(super) struct SweepSpec {
    /// The paper's figure.
    pub(super) fig: &'static str,
    /// The gain varied.
    pub(super) gain: &'static str,
    /// Its range, `from:to:step`.
    pub(super) range: &'static str,
    pub(super) fixed: &'static [(&'static str, f64)],
    /// The paper's optimum of the varied gain, where it gives one.
    pub(super) paper_optimum: Option<f64>,
}

/// A finished sweep with its optimum.
pub(super) struct SweepResult {
    /// The sweep run.
    pub(super) spec: &'static SweepSpec,
    /// The values of the varied gain.
    pub(super) values: Vec<f64>,
    /// The evaluation at each.
    pub(super) evals: Vec<Evaluation>,
    /// Refined optimum `(gain, objective)`.
    pub(super) optimum: Option<(f64, f64)>,
    /// Objective with the varied gain at 0 (others held).
    at_zero: Option<f64>,
    /// What was minimised.
    pub(super) objective: Objective,
}

/// The sweeps of cruise (Sec. 3.3, Figs. 11, 13, 15, 17).
pub(super) const CRUISE_SWEEPS: &[SweepSpec] = &[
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

/// The sweeps of the landing approach (Sec. 4.2, Figs. 19–22).
pub(super) const LANDING_SWEEPS: &[SweepSpec] = &[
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

/// The gains a sweep holds, as settings.
fn spec_sets(spec: &SweepSpec) -> Vec<(String, f64)> {
    spec.fixed
        .iter()
        .map(|(n, v)| (n.to_string(), *v))
        .collect()
}

/// `K1 alone`, `K1 with K2 = 0.4, K3 = 250`.
pub(super) fn spec_label(spec: &SweepSpec) -> String {
    if spec.fixed.is_empty() {
        format!("{} alone", spec.gain)
    } else {
        let f: Vec<String> = spec
            .fixed
            .iter()
            .map(|(n, v)| format!("{n} = {}", exact(*v)))
            .collect();
        format!("{} with {}", spec.gain, f.join(", "))
    }
}

/// The gains `[K1, K2, K3, K4]` of `sets`, 0 where not set.
fn gains_of(sets: &[(&str, f64)]) -> [f64; 4] {
    std::array::from_fn(|i| {
        sets.iter()
            .find(|(n, _)| *n == GAINS[i])
            .map_or(0.0, |(_, v)| *v)
    })
}

impl SweepResult {
    /// Sweeps `spec` on `study` and refines its optimum.
    pub(super) fn run(study: &Study, spec: &'static SweepSpec) -> Self {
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

    /// Reduction at the optimum relative to the varied gain at zero, %;
    /// none where the objective there is 0 (nothing is relative to 0).
    pub(super) fn reduction(&self) -> Option<f64> {
        let at_zero = self.at_zero.filter(|q| *q != 0.0)?;
        Some(100.0 * (1.0 - self.optimum?.1 / at_zero))
    }

    /// The gains of the sweep whose objective is within 1 % of the optimum's.
    pub(super) fn flat(&self, objective: &Objective) -> Option<(f64, f64)> {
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
