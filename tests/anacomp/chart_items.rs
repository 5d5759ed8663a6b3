//! Charts say what they show (issue 15, item 8), tried as a user meets
//! them: a run's subtitle gives the parameters in force, a transient chart
//! carries a status banner and marks the runs that failed, a sweep chart
//! keeps the K = 0 baseline in view, and a sweep's least on the end of its
//! range is flagged in the text, the chart and the JSON alike.

use anacomp::machine::engine::{self, RunRequest};
use anacomp::present::render::{Severity, Style};
use anacomp::present::{plots, readout};
use anacomp::study::outcome::Outcome;
use anacomp::study::{self, End};
use assert_cmd::Command;

use crate::helpers::airplane;

#[test]
fn a_run_charts_subtitle_gives_the_parameters_in_force() {
    let p = airplane("cruise", [0.0, 0.0, 250.0, 0.0]);
    let line = readout::chart_settings_line(&p, &RunRequest::new(&p).options);
    assert!(
        line.starts_with("parameters: K1=0 K2=0 K3=250 K4=0 T=10"),
        "{line}"
    );
    assert!(!line.contains("pots as set"), "{line}");
}

#[test]
fn a_transient_chart_has_a_banner_and_names_the_runs_that_failed() {
    let runs: Vec<plots::TransientRun> = [0.0, 0.5]
        .iter()
        .map(|&k1| {
            let p = airplane("cruise", [k1, 0.0, 0.0, 0.0]);
            let request = study::transient_request(&p, 30.0).unwrap();
            let run = engine::run_with(&p, &request);
            let outcome = Outcome::of(&p, &run);
            (format!("K1 = {k1}"), run.trace, outcome)
        })
        .collect();
    // K1 = 0.5 overloads (the closed loop is unstable at that gain).
    assert!(runs[0].2.valid() && !runs[1].2.valid());
    let p = airplane("cruise", [0.0; 4]);
    let chart = plots::transient_chart(&p, &runs, String::new());
    let (text, severity) = chart.banner.expect("a banner");
    assert_eq!(severity, Severity::Failure);
    assert!(
        text.starts_with("1 of 2 runs failed; K1 = 0.5: OVERLOAD"),
        "{text}"
    );
    let labels: Vec<&str> = chart.panels[0]
        .series
        .iter()
        .map(|s| s.label.as_str())
        .collect();
    assert!(labels.contains(&"K1 = 0"), "{labels:?}");
    assert!(
        labels.iter().any(|l| l.starts_with("K1 = 0.5: OVERLOAD")),
        "{labels:?}"
    );
    // All valid: a green banner that says how they ended.
    let chart = plots::transient_chart(&p, &runs[..1], String::new());
    let (text, severity) = chart.banner.unwrap();
    assert_eq!(severity, Severity::Ok);
    assert_eq!(
        text,
        "every run ran to τ = 30 macsecs, every amplifier inside ±100 V"
    );
}

#[test]
fn a_sweep_chart_keeps_the_uncontrolled_baseline_in_view() {
    let b = crate::helpers::load(&crate::helpers::root().join("patchboards/airplane.ron"));
    let sheet =
        anacomp::machine::board::load_sheet(&crate::helpers::root().join("patchboards/cruise.ron"))
            .unwrap();
    let p = airplane("cruise", [0.0; 4]);
    let st = study::Study {
        board: &b,
        sheet: Some(&sheet),
        objective: study::Objective::default_for(&p).unwrap(),
        seed: None,
    };
    let values = [0.0, 0.05, 0.1, 0.15, 0.2];
    let evals = st.sweep("K1", &values, &[], &|| {});
    let chart = plots::sweep_chart(
        &p,
        "K1",
        "rad/g",
        &[("K1".into(), &values, &evals)],
        String::new(),
    );
    // The uncontrolled airplane's mean square of n, from a run of its own.
    let alone = st.evaluate(&[("K1".into(), 0.0)]);
    let n0 = alone.mean_squares[0];
    let panel = &chart.panels[0];
    let level = panel
        .series
        .iter()
        .find(|s| matches!(s.style, Style::Level(_)))
        .expect("a baseline");
    assert_eq!(level.ys, vec![n0]);
    assert!(level.label.contains("at K1 = 0"), "{}", level.label);
    if let Some((lo, hi)) = panel.y_range {
        assert!(lo < n0 && n0 < hi, "{lo}…{hi} against {n0}");
    }
}

#[test]
fn a_least_on_the_end_of_the_range_is_flagged_wherever_it_is_shown() {
    // Closed cases first: the least's place is the smallest value's.
    let values = [0.0, 1.0, 2.0];
    let at = |o: [f64; 3]| study::least(&values, &o.map(Some)).unwrap();
    assert_eq!(at([3.0, 2.0, 1.0]).end, Some(End::High));
    assert_eq!(at([1.0, 2.0, 3.0]).end, Some(End::Low));
    assert_eq!(at([2.0, 1.0, 3.0]).end, None);
    assert!(study::least(&values, &[None, None, None]).is_none());
    // In cruise n² falls as K1 goes negative from 0 to its least near
    // −0.012: a sweep over 0…0.1 finds its least at the lower end.
    let dir = tempfile::tempdir().unwrap();
    let run = |json: bool| {
        let mut c = Command::cargo_bin("anacomp").unwrap();
        c.current_dir(env!("CARGO_MANIFEST_DIR")).args([
            "sweep",
            "patchboards/airplane.ron",
            "--pots",
            "patchboards/cruise.ron",
            "--vary",
            "K1=0:0.1:0.05",
            "--out",
            dir.path().to_str().unwrap(),
        ]);
        if json {
            c.arg("--json");
        }
        String::from_utf8(c.output().unwrap().stdout).unwrap()
    };
    let text = run(false);
    assert!(
        text.contains("at K1 = 0, at the range's lower end: the least may lie below it"),
        "{text}"
    );
    let v: serde_json::Value = serde_json::from_str(run(true).trim()).unwrap();
    assert_eq!(v["least"]["at_end"], "lower", "{}", v["least"]);
    assert_eq!(v["least"]["value"], 0.0);
}
