//! Two-gain maps (`sweep` with two `--vary` ranges): on the bowl of
//! `optimize.rs` (a parabola in each gain) the map's least agrees with
//! `optimize` over the same gains to the map's resolution and every point
//! reads the closed form; on the airplane each point's status sits at its
//! own setting (the unstable ones by an independent eigenvalue test).

use assert_cmd::Command;

use anacomp::analysis::linear::LinearModel;
use anacomp::machine::board;
use anacomp::present::table;
use anacomp::study::map::{Axis, Knob};
use anacomp::study::{Ranges, Status, Study};

use crate::helpers::{airplane, root};
use crate::optimize::{DECAY, P, W_A, W_B, bowl_board, bowl_r, bowl_sheet};

#[test]
fn a_two_gain_map_finds_the_optimum_of_optimize_to_its_resolution() {
    let dir = tempfile::tempdir().unwrap();
    let (board_path, sheet_path) = (dir.path().join("bowl.ron"), dir.path().join("sheet.ron"));
    std::fs::write(&board_path, bowl_board(P)).unwrap();
    std::fs::write(&sheet_path, bowl_sheet([(0.0, 1.0); 4], "R")).unwrap();
    let b = board::load_board(&board_path).unwrap();
    let s = board::load_sheet(&sheet_path).unwrap();
    let st = Study::new(&b, Some(&s), None).unwrap();
    let best = st
        .optimize(&Ranges::from_sheet(Some(&s)).unwrap())
        .nelder_mead
        .unwrap()
        .optimum;
    // K1 × K3 in steps of 0.07, K2 and K4 where optimize put them.
    let h = 0.07;
    let out = Command::cargo_bin("anacomp")
        .unwrap()
        .arg("sweep")
        .arg(&board_path)
        .arg("--pots")
        .arg(&sheet_path)
        .args(["--vary", "K1=0:0.98:0.07", "--vary", "K3=0:0.98:0.07"])
        .args([
            "--set",
            &format!("K2={}", best.k[1]),
            "--set",
            &format!("K4={}", best.k[3]),
        ])
        .args(["--out", dir.path().to_str().unwrap(), "--name", "m"])
        .assert()
        .success();
    let text = String::from_utf8(out.get_output().stdout.clone()).unwrap();
    assert!(text.contains("15 × 15 points, 225 valid"), "{text}");
    let png = std::fs::read(dir.path().join("m.png")).unwrap();
    assert_eq!(&png[1..4], b"PNG");
    let csv = std::fs::read_to_string(dir.path().join("m.csv")).unwrap();
    let rows: Vec<(f64, f64, f64)> = table::read(&csv)
        .into_iter()
        .skip(1)
        .map(|(_, r)| {
            assert_eq!(r[2], "settled", "{r:?}");
            (
                r[0].parse().unwrap(),
                r[1].parse().unwrap(),
                r[3].parse().unwrap(),
            )
        })
        .collect();
    assert_eq!(rows.len(), 225);
    for &(k1, k3, r) in &rows {
        let want = bowl_r(P, [k1, best.k[1], k3, best.k[3]]);
        assert!(
            (r - want).abs() <= 1e-8 * want,
            "R({k1}, {k3}) = {r} vs {want}"
        );
    }
    let (k1, k3, least) = rows
        .iter()
        .copied()
        .min_by(|a, b| a.2.total_cmp(&b.2))
        .unwrap();
    // The least grid point is within half a step of the optimum in each gain,
    // and above it by at most the bowl's rise over half a step in each.
    assert!(
        (k1 - best.k[0]).abs() <= h / 2.0 + 1e-9,
        "K1 {k1} vs {}",
        best.k[0]
    );
    assert!(
        (k3 - best.k[2]).abs() <= h / 2.0 + 1e-9,
        "K3 {k3} vs {}",
        best.k[2]
    );
    let curvature = 1e4 * (W_A + W_B) / (2.0 * DECAY);
    let rise = curvature * 2.0 * (h / 2.0) * (h / 2.0);
    assert!(
        least >= best.value * (1.0 - 1e-8),
        "{least} below {}",
        best.value
    );
    assert!(
        least - best.value <= rise,
        "{least} vs {} + {rise}",
        best.value
    );
    assert!(text.contains(&format!("at K1 = {k1}, K3 = {k3}")), "{text}");
}

#[test]
fn each_point_of_an_airplane_map_has_the_status_of_its_own_setting() {
    let b = board::load_board(&root().join("patchboards/airplane.ron")).unwrap();
    let s = board::load_sheet(&root().join("patchboards/cruise.ron")).unwrap();
    let st = Study::new(&b, Some(&s), None).unwrap();
    let axis = |name: &str, values: Vec<f64>| Axis {
        name: name.into(),
        knob: Knob::Parameter,
        values,
    };
    let (x, y) = (
        axis("K1", vec![0.0, 0.5, 1.0]),
        axis("K3", vec![0.0, 1000.0, 6000.0]),
    );
    let map = st.map(&x, &y, &[], &|| {});
    let mut seen = Vec::new();
    for (j, &k3) in y.values.iter().enumerate() {
        for (i, &k1) in x.values.iter().enumerate() {
            let status = map.at(i, j).outcome.status;
            let p = airplane("cruise", [k1, 0.0, k3, 0.0]);
            let unstable = LinearModel::extract(&p).unwrap().unstable_mode().is_some();
            assert_eq!(
                status == Status::Unstable,
                unstable,
                "K1 = {k1}, K3 = {k3}: {status:?}"
            );
            seen.push(status);
        }
    }
    // The grid has both kinds of invalid point, told apart.
    assert!(
        seen.contains(&Status::Unstable) && seen.contains(&Status::Overloaded),
        "{seen:?}"
    );
    let text = anacomp::present::map::text(&map, &st.objective);
    assert!(
        text.contains("unstable") && text.contains("overloaded"),
        "{text}"
    );
}

#[test]
fn a_map_in_json_reads_the_closed_form_at_every_point() {
    // The bowl over K1 × K3 (K2 = K4 = 0.3), 4 × 3 points: each point's
    // objective is the closed form R, the least is the least of them, and
    // the axes are the ranges given.
    let dir = tempfile::tempdir().unwrap();
    let (board_path, sheet_path) = (dir.path().join("bowl.ron"), dir.path().join("sheet.ron"));
    std::fs::write(&board_path, bowl_board(P)).unwrap();
    std::fs::write(&sheet_path, bowl_sheet([(0.0, 1.0); 4], "R")).unwrap();
    let out = Command::cargo_bin("anacomp")
        .unwrap()
        .arg("sweep")
        .arg(&board_path)
        .arg("--pots")
        .arg(&sheet_path)
        .args(["--vary", "K1=0.1:0.4:0.1", "--vary", "K3=0.2:0.6:0.2"])
        .args(["--set", "K2=0.3", "--set", "K4=0.3", "--json"])
        .args(["--out", dir.path().to_str().unwrap(), "--name", "m"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["schema"], "anacomp-map-1");
    let values = |axis: &str| -> Vec<f64> {
        let a = v[axis]["values"].as_array().unwrap();
        a.iter().map(|x| x.as_f64().unwrap()).collect()
    };
    let (xs, ys) = (values("x"), values("y"));
    assert_eq!((xs.len(), ys.len()), (4, 3), "{xs:?} {ys:?}");
    assert_eq!(
        (v["x"]["name"].as_str(), v["y"]["knob"].as_str()),
        (Some("K1"), Some("parameter"))
    );
    let points = v["points"].as_array().unwrap();
    assert_eq!(points.len(), 12);
    let mut least = f64::INFINITY;
    for (k, q) in points.iter().enumerate() {
        let (k1, k3) = (q["x"].as_f64().unwrap(), q["y"].as_f64().unwrap());
        assert_eq!((k1, k3), (xs[k % 4], ys[k / 4]), "point {k}");
        assert_eq!(q["status"], "settled", "{q}");
        let r = q["objective"].as_f64().unwrap();
        let want = bowl_r(P, [k1, 0.3, k3, 0.3]);
        assert!(
            (r - want).abs() <= 1e-8 * want,
            "R({k1}, {k3}) = {r} vs {want}"
        );
        least = least.min(r);
    }
    assert_eq!(v["least"]["objective"].as_f64(), Some(least));
    // --json prints nothing else on stdout, and the files are still written.
    assert!(dir.path().join("m.csv").exists() && dir.path().join("m.png").exists());
}
