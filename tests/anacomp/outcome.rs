//! One run outcome: the run text, the chart's banner and legend, the
//! readings CSV and the sweep words say the same thing about a run, as a
//! user meets them (the contradictions of issue 15, item 2). The expected
//! verdicts come from the plan the run was asked for and from what the
//! engine reports (settled, time limit, diverged), not from the views.

use std::path::Path;

use anacomp::machine::board::{self, LoadedBoard};
use anacomp::machine::bookkeeping;
use anacomp::machine::compiler::{self, Settings};
use anacomp::machine::engine::{self, RunPlan, RunRequest, Stop};
use anacomp::machine::profile::Profile;
use anacomp::machine::setup::Compiled;
use anacomp::present::outcome::{self, phrase};
use anacomp::present::plots;
use anacomp::present::readout;
use anacomp::present::record::Record;
use anacomp::present::render::{Chart, Severity};
use anacomp::study::{self, Outcome, Status};
use assert_cmd::Command;

use crate::helpers::{load, root};

/// A board's program with the cruise sheet (if `sheet`), parameters `sets`
/// and a machine profile.
fn program(
    b: &LoadedBoard,
    sheet: bool,
    sets: &[(&str, f64)],
    profile: Option<Profile>,
) -> Compiled {
    let s = sheet.then(|| board::load_sheet(&root().join("patchboards/cruise.ron")).unwrap());
    let settings = Settings {
        sheet: s.as_ref(),
        overrides: Vec::new(),
        sets: sets.iter().map(|(k, v)| (k.to_string(), *v)).collect(),
        profile,
        seed: None,
    };
    compiler::compile(b, &settings).unwrap_or_else(|e| panic!("{e}"))
}

/// What `anacomp run` shows of one run, built as it builds it: the run
/// text and the strip chart, from one outcome. `shorten`: run at most this
/// long (macsecs), to keep a long board quick.
fn views(
    b: &LoadedBoard,
    sheet: bool,
    sets: &[(&str, f64)],
    profile: Option<Profile>,
    shorten: Option<f64>,
) -> (Outcome, String, Chart) {
    let p = program(b, sheet, sets, profile);
    let mut request = RunRequest::new(&p);
    if let Some(t) = shorten {
        request.options.max_time = t;
    }
    request.plan = study::plan(&p, request.options.step, || {
        Ok::<_, ()>(program(b, sheet, sets, None))
    })
    .unwrap();
    for m in &p.meters {
        request.channels.push(m.component);
    }
    let run = engine::run_with(&p, &request);
    let o = Outcome::of(&p, &run);
    let readings = bookkeeping::readings(&p, &run.meters);
    let text = readout::run_text(
        &p,
        &request.options,
        Path::new("board.ron"),
        (&run, &o),
        &readings,
        false,
    );
    let chart = plots::run_chart(&p, (&run, &o), &readings, "t".into(), "s".into());
    (o, text, chart)
}

/// The `run` line of a run text.
fn run_line(text: &str) -> &str {
    text.lines()
        .find(|l| l.starts_with("run "))
        .expect("a run line")
}

/// Every legend of a chart.
fn legends(chart: &Chart) -> Vec<&str> {
    chart
        .panels
        .iter()
        .flat_map(|p| p.series.iter().map(|s| s.label.as_str()))
        .collect()
}

#[test]
fn a_drifting_1960_machine_read_as_planned_is_not_called_unsettled_on_its_chart() {
    let b = load(&root().join("patchboards/airplane.ron"));
    let (o, text, chart) = views(
        &b,
        true,
        &[("K3", 250.0)],
        Some(Profile::machine_1960(0)),
        None,
    );
    // The ideal machine settles; the drifting one is read when it does.
    let ideal = program(&b, true, &[("K3", 250.0)], None);
    let Stop::Settled { at } = engine::run(&ideal).stop else {
        panic!("the ideal machine settles");
    };
    assert_eq!(o.status, Status::ReadAsPlanned);
    assert_eq!(o.at, at);
    let (banner, severity) = chart.banner.clone().expect("a banner");
    assert_eq!(severity, Severity::Ok, "{banner}");
    assert_eq!(banner, phrase(&o));
    assert!(run_line(&text).contains(&banner), "{text}\n{banner}");
    assert!(!banner.contains("NOT SETTLED") && !banner.contains("provisional"));
    // Its physical values are shown, in the text and on the chart alike.
    assert!(!text.contains("invalid"), "{text}");
    assert!(
        legends(&chart).iter().any(|l| l.contains("(∫n² dt = ")),
        "{:?}",
        legends(&chart)
    );
}

#[test]
fn a_diverged_run_shows_no_physical_value_in_its_text_or_on_its_chart() {
    let b = load(&root().join("patchboards/airplane.ron"));
    let (o, text, chart) = views(&b, true, &[("K1", -0.5)], None, None);
    assert_eq!(o.status, Status::Diverged);
    let (banner, severity) = chart.banner.clone().expect("a banner");
    assert_eq!(severity, Severity::Failure);
    assert!(banner.starts_with(&phrase(&o)), "{banner}");
    assert!(run_line(&text).contains(&phrase(&o)), "{text}");
    let n2 = text.lines().find(|l| l.starts_with("n2 ")).unwrap();
    assert!(n2.contains("invalid"), "{n2}");
    // The legend of every meter channel: volts, and no ∫y² dt value.
    let metered: Vec<&str> = legends(&chart)
        .into_iter()
        .filter(|l| l.contains("∫"))
        .collect();
    assert_eq!(metered.len(), 3, "{metered:?}");
    for l in metered {
        assert!(l.ends_with("dt invalid)"), "{l}");
        assert!(!l.contains("g²") && !l.contains("airsec"), "{l}");
    }
    // The readings CSV keeps no physical value either.
    let p = program(&b, true, &[("K1", -0.5)], None);
    let csv = Record::of_run("r", &p, &engine::run(&p)).readings_csv();
    assert!(csv.contains("status,diverged,"), "{csv}");
    for row in csv.lines().filter(|r| r.starts_with("integral_square,")) {
        assert_eq!(row.split(',').nth(2), Some(""), "{row}");
    }
}

#[test]
fn a_board_without_meters_and_a_noise_board_run_their_full_length_on_their_charts() {
    for (file, shorten) in [
        ("patchboards/examples/relay_oscillator.ron", None),
        ("patchboards/fig3_turbulence.ron", Some(50.0)),
    ] {
        let b = load(&root().join(file));
        let (o, text, chart) = views(&b, false, &[], None, shorten);
        assert_eq!(o.status, Status::FullLength, "{file}");
        let (banner, severity) = chart.banner.clone().expect("a banner");
        assert_eq!(severity, Severity::Ok, "{file}: {banner}");
        assert!(!banner.contains("NOT SETTLED"), "{file}: {banner}");
        assert!(
            run_line(&text).contains(&banner),
            "{file}: {text}\n{banner}"
        );
    }
}

#[test]
fn the_run_command_and_its_readings_csv_agree_on_a_run_read_as_planned() {
    let out = root().join("target/test-outcome-1960");
    let _ = std::fs::remove_dir_all(&out);
    let result = Command::cargo_bin("anacomp")
        .unwrap()
        .current_dir(root())
        .args([
            "run",
            "patchboards/airplane.ron",
            "--pots",
            "patchboards/cruise.ron",
            "--machine",
            "1960",
            "--set",
            "K3=250",
            "--csv",
            "--name",
            "planned",
            "--out",
        ])
        .arg(&out)
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&result.stdout);
    assert_eq!(result.status.code(), Some(0), "{text}");
    assert!(text.contains(", as planned (HOLD)"), "{text}");
    let csv = std::fs::read_to_string(out.join("planned.readings.csv")).unwrap();
    assert!(csv.contains("status,read_as_planned,"), "{csv}");
    // Its physical values are kept, as the text prints them.
    let n2 = csv
        .lines()
        .find(|r| r.starts_with("integral_square,n2,"))
        .unwrap();
    assert_ne!(n2.split(',').nth(2), Some(""), "{n2}");
}

#[test]
fn every_status_has_one_key_that_reads_back_and_one_severity() {
    for s in Status::ALL {
        assert_eq!(outcome::parse_key(outcome::key(s)), Some(s));
        let expected = if s.valid() {
            Severity::Ok
        } else if s == Status::NotSettled {
            Severity::Warning
        } else {
            Severity::Failure
        };
        assert_eq!(outcome::severity(s), expected, "{s:?}");
    }
    // The plan of a board follows from its meters and sources alone.
    let relay = load(&root().join("patchboards/examples/relay_oscillator.ron"));
    assert_eq!(
        RunPlan::of(&program(&relay, false, &[], None)),
        RunPlan::FullLength
    );
    let airplane = load(&root().join("patchboards/airplane.ron"));
    assert_eq!(
        RunPlan::of(&program(&airplane, true, &[], None)),
        RunPlan::Settle
    );
}
