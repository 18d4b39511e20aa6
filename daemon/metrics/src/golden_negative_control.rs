//! Golden negative control (in-crate, because it needs the pipeline's intermediate results): the
//! accepted-triangles-only area must match Python's sum of alphashape's kept triangles, and
//! differ from the hole-filled area where the golden data says a hole exists. This shows the
//! golden suite can tell the right semantics from the naive one.

use std::path::Path;

use serde_json::Value;

use crate::metrics::run;
use crate::{BagProfile, MetricsConfig};

fn read_cloud(path: &Path) -> Vec<[f64; 3]> {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .skip(1)
        .filter(|l| !l.trim().is_empty())
        .map(|l| {
            let v: Vec<f64> = l.split(',').map(|s| s.trim().parse().unwrap()).collect();
            [v[0], v[1], v[2]]
        })
        .collect()
}

#[test]
fn triangles_only_area_matches_python_and_differs_where_holes_are_filled() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures");
    let golden: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("golden.json")).unwrap()).unwrap();
    let (mut checked, mut holes, mut worst) = (0, 0, 0.0f64);
    for case in golden["cases"].as_array().unwrap() {
        let e = &case["expected"];
        let Some(want) = e.get("area_triangles_only_cm2").and_then(Value::as_f64) else {
            continue;
        };
        let bag = BagProfile::builtin(case["bag"].as_str().unwrap()).unwrap();
        let cloud = read_cloud(&dir.join(case["cloud"].as_str().unwrap()));
        let (m, diag) = run(&cloud, bag, &MetricsConfig::default()).unwrap();
        let a = diag.alpha_area.expect("Delaunay path ran");
        let got = a.accepted_m2 / 0.0001;
        let rel = if got == want {
            0.0
        } else {
            (got - want).abs() / want.abs()
        };
        worst = worst.max(rel);
        assert!(
            rel <= 1e-9,
            "{}: triangles-only {got} vs {want}",
            case["name"]
        );
        let filled = m.area_alpha_cm2.unwrap();
        if filled > want * (1.0 + 1e-6) {
            holes += 1;
        }
        checked += 1;
    }
    println!(
        "triangles-only control: {checked} cases, {holes} with a filled hole, max rel {worst:.2e}"
    );
    assert!(checked >= 70 && holes >= 3);
}
