//! `--json` of `sweep`, `optimize` and `check`, parsed and checked against
//! values computed another way: a sweep point's mean squares against the
//! exact Lyapunov values, check's three methods against each other and
//! the closed form, optimize's optimum against a separate evaluation.

use anacomp::analysis::linear::{LinearModel, exact_physical};
use anacomp::machine::board;
use anacomp::study::{Study, sets_of};

use crate::helpers::root;
use crate::optimize::{anacomp, rel};

#[test]
fn optimize_json_names_its_objective_and_its_optimum_is_an_evaluation() {
    let out = anacomp(&[
        "optimize",
        "patchboards/airplane.ron",
        "--pots",
        "patchboards/cruise.ron",
        "--json",
    ]);
    assert_eq!(out.status.code(), Some(0));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("one JSON object");
    assert_eq!(v["schema"], "anacomp-optimize-1");
    assert_eq!(v["objective"]["name"], "n2");
    assert_eq!(v["objective"]["kind"], "meter");
    assert_eq!(v["objective"]["from"], "the sheet's `objective`");
    assert_eq!(v["search"].as_array().unwrap().len(), 4);
    let procedures = v["procedures"].as_array().unwrap();
    assert_eq!(procedures.len(), 4);
    for p in procedures {
        assert_eq!(p["steps"].as_array().unwrap().len(), 7, "{p}");
        assert_eq!(p["steps"][0]["kind"], "alone");
        assert_eq!(p["steps"][6]["kind"], "readjust");
    }
    let b = crate::helpers::load(&root().join("patchboards/airplane.ron"));
    let s = board::load_sheet(&root().join("patchboards/cruise.ron")).unwrap();
    let st = Study::new(&b, Some(&s), None).unwrap();
    assert_eq!(v["sheet"], s.sheet.title.as_str());
    assert_eq!(v["sheet_file"], "patchboards/cruise.ron");
    // (serde_json reads a float to within a unit in the last place.)
    let at_zero = v["at_zero"].as_f64().unwrap();
    assert!(rel(at_zero, st.objective(&[0.0; 4]).unwrap()) < 1e-14);
    for optimum in [&v["procedure_best"], &v["nelder_mead"]["optimum"]] {
        let gains = optimum["gains"].as_array().unwrap();
        let k: [f64; 4] = std::array::from_fn(|g| gains[g]["value"].as_f64().unwrap());
        for (g, gain) in gains.iter().enumerate() {
            assert_eq!(gain["name"], format!("K{}", g + 1));
            let (lo, hi) = s.sheet.search[&format!("K{}", g + 1)];
            let expect = if (k[g] - lo).abs() <= 1e-4 * (hi - lo) {
                serde_json::json!("lower")
            } else if (hi - k[g]).abs() <= 1e-4 * (hi - lo) {
                serde_json::json!("upper")
            } else {
                serde_json::Value::Null
            };
            assert_eq!(gain["at_bound"], expect, "{gain}");
        }
        let f = optimum["objective"].as_f64().unwrap();
        let again = st.evaluate(&sets_of(&k)).value(&st.objective).unwrap();
        assert!(rel(f, again) < 1e-14, "{f} vs {again}");
        let reduction = optimum["reduction_percent"].as_f64().unwrap();
        assert!((reduction - 100.0 * (1.0 - f / at_zero)).abs() < 1e-9);
    }
    // Cruise presses K2 against the top of its range (the paper's Sec. 3.3
    // notes the gains it would take).
    assert_eq!(v["nelder_mead"]["optimum"]["gains"][1]["at_bound"], "upper");
    assert_eq!(v["nelder_mead"]["optimum"]["on_a_bound"], true);
}

#[test]
fn sweep_json_points_carry_the_exact_lyapunov_values() {
    let dir = tempfile::tempdir().unwrap();
    let out = anacomp(&[
        "sweep",
        "patchboards/airplane.ron",
        "--pots",
        "patchboards/cruise.ron",
        "--vary",
        "K3=0:600:300",
        "--set",
        "K1=0.2",
        "--json",
        "--out",
        dir.path().to_str().unwrap(),
    ]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("one JSON object");
    assert_eq!(v["schema"], "anacomp-sweep-1");
    // The files are still written, silently.
    let stem = "airplane-cruise-sweep-K3=0..600..300-K1=0.2";
    for ext in ["csv", "png"] {
        assert!(
            dir.path().join(format!("{stem}.{ext}")).exists(),
            "{stem}.{ext}"
        );
    }
    assert_eq!(v["parameter"]["name"], "K3");
    assert_eq!(v["objective"]["name"], "n2");
    assert_eq!(v["fixed"][0]["name"], "K1");
    let points = v["points"].as_array().unwrap();
    assert_eq!(points.len(), 3);
    let b = crate::helpers::load(&root().join("patchboards/airplane.ron"));
    let s = board::load_sheet(&root().join("patchboards/cruise.ron")).unwrap();
    let st = Study::new(&b, Some(&s), None).unwrap();
    let mut least = (f64::NAN, f64::INFINITY);
    for point in points {
        assert_eq!(point["status"], "settled");
        let k3 = point["value"].as_f64().unwrap();
        let p = st
            .program(&[("K1".into(), 0.2), ("K3".into(), k3)])
            .unwrap();
        let exact = exact_physical(&p, &LinearModel::extract(&p).unwrap()).unwrap();
        for (i, m) in point["meters"].as_array().unwrap().iter().enumerate() {
            let y2 = m["integral_square"].as_f64().unwrap();
            assert!(
                rel(y2, exact[i]) < 1e-6,
                "{}: {y2} vs {}",
                m["name"],
                exact[i]
            );
        }
        let n2 = point["objective"].as_f64().unwrap();
        assert_eq!(Some(n2), point["meters"][0]["machine"].as_f64());
        if n2 < least.1 {
            least = (k3, n2);
        }
    }
    assert_eq!(v["least"]["value"].as_f64(), Some(least.0));
    assert!(rel(v["least"]["objective"].as_f64().unwrap(), least.1) < 1e-14);
    // An unstable point: its status, and nulls for what it cannot give.
    let out = anacomp(&[
        "sweep",
        "patchboards/airplane.ron",
        "--pots",
        "patchboards/cruise.ron",
        "--vary",
        "K1=-0.2:0:0.2",
        "--json",
        "--out",
        dir.path().to_str().unwrap(),
    ]);
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("one JSON object");
    let bad = &v["points"][0];
    assert_eq!(bad["status"], "unstable");
    assert!(bad["detail"]["mode"]["re"].as_f64().unwrap() > 0.0, "{bad}");
    assert!(bad["objective"].is_null() && bad["meters"][0]["integral_square"].is_null());
    assert_eq!(v["points"][1]["status"], "settled");
}

#[test]
fn check_json_gives_three_methods_that_agree() {
    let out = anacomp(&["check", "patchboards/fig3_etkin.ron", "--no-plot", "--json"]);
    assert_eq!(out.status.code(), Some(0));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("one JSON object");
    assert_eq!(v["schema"], "anacomp-check-1");
    assert_eq!(v["agreement"], "ok");
    assert_eq!(v["run_valid"], true);
    let m = &v["meters"][0];
    let (rk4, lyapunov, frequency) = (
        m["rk4"].as_f64().unwrap(),
        m["lyapunov"].as_f64().unwrap(),
        m["frequency"].as_f64().unwrap(),
    );
    let exact = crate::exact::second_order_integral_square(1.2, 10.0, 0.1);
    for x in [rk4, lyapunov, frequency] {
        assert!(rel(x, exact) < 1e-6, "{x} vs {exact}");
    }
    assert!((m["rk4_vs_lyapunov"].as_f64().unwrap() - rel(rk4, lyapunov)).abs() < 1e-12);
    let worst = v["worst_difference"].as_f64().unwrap();
    assert!(worst <= 1e-6 && worst >= rel(rk4, lyapunov) * 0.999);
    assert!(!v["modes"].as_array().unwrap().is_empty());
    // A check that cannot judge says why, with nulls where values are missing.
    let out = anacomp(&[
        "check",
        "patchboards/fig3_etkin.ron",
        "--no-plot",
        "--json",
        "--pot",
        "P_DAMP=0",
    ]);
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("one JSON object");
    assert_eq!(v["agreement"], "not_judged", "{v}");
    assert!(v["why"].is_string());
    assert!(v["meters"][0]["rk4"].is_null(), "{v}");
}
