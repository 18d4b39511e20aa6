//! Golden tests: the BILBO-compatible mode against the authors' Python pipeline.
//!
//! `fixtures/generate.py` builds the clouds (round, elongated, bent, folded and two-lobed rims,
//! outliers, near-duplicate chains, flat and coplanar bags, alpha ≤ 0, empty alpha shapes, 3, 2
//! and collinear rim points, too few and non-finite points, inside-rim markers, 60 random bags)
//! and computes their values with scipy, alphashape 1.3.1, shapely, numpy and scikit-learn as
//! `ROS_BagMetrics.py` does (`fixtures/bilbo_reference.py`). This test asserts every metric to a
//! relative error ≤ 1e-9, every count and flag exactly, and prints the worst error per metric
//! (`cargo test -p bilbo-metrics --test golden -- --nocapture`).

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

use bilbo_metrics::{BagProfile, MetricsConfig, compute_metrics};
use serde_json::Value;

const REL_TOL: f64 = 1e-9;

fn fixtures() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures")
}

/// Reads a `x,y,z` CSV (Python `repr` floats, `nan`/`inf` allowed) exactly as written.
fn read_cloud(path: &Path) -> Vec<[f64; 3]> {
    let text = std::fs::read_to_string(path).expect("cloud csv");
    text.lines()
        .skip(1)
        .filter(|l| !l.trim().is_empty())
        .map(|l| {
            let v: Vec<f64> = l
                .split(',')
                .map(|s| s.trim().parse().expect("float"))
                .collect();
            assert_eq!(v.len(), 3, "{l}");
            [v[0], v[1], v[2]]
        })
        .collect()
}

fn rel_err(got: f64, want: f64) -> f64 {
    if got == want {
        return 0.0;
    }
    (got - want).abs() / got.abs().max(want.abs())
}

#[test]
fn bilbo_mode_matches_the_python_reference() {
    let golden: Value =
        serde_json::from_str(&std::fs::read_to_string(fixtures().join("golden.json")).unwrap())
            .unwrap();
    let cases = golden["cases"].as_array().unwrap();
    assert!(cases.len() >= 80, "only {} cases", cases.len());
    let cfg = MetricsConfig::default();

    let mut worst: BTreeMap<&str, (f64, String)> = BTreeMap::new();
    let mut compared: BTreeMap<&str, usize> = BTreeMap::new();
    let mut failures = Vec::new();

    for case in cases {
        let name = case["name"].as_str().unwrap();
        let bag = BagProfile::builtin(case["bag"].as_str().unwrap()).unwrap();
        let cloud = read_cloud(&fixtures().join(case["cloud"].as_str().unwrap()));
        let want = &case["expected"];
        let m = compute_metrics(&cloud, bag, &cfg).unwrap();

        let counts: [(&str, Option<usize>); 8] = [
            ("n_in", Some(m.n_in)),
            ("n_valid", Some(m.n_valid)),
            ("n_box_outliers", Some(m.n_box_outliers)),
            ("n_duplicates", Some(m.n_duplicates)),
            ("n_filtered", Some(m.n_filtered)),
            ("n_rim", Some(m.n_rim)),
            ("hull2d_nverts", Some(m.hull2d_nverts)),
            ("n_outliers", Some(m.n_outliers)),
        ];
        for (key, got) in counts {
            let expected = match want.get(key) {
                Some(v) => v.as_u64().map(|v| v as usize),
                // Python stops before these when there are too few points; Rust leaves 0.
                None if key == "n_outliers" || m.n_valid < 4 => Some(0),
                None => None,
            };
            if expected != got {
                failures.push(format!("{name}: {key} = {got:?}, want {expected:?}"));
            }
        }

        let floats: [(&str, &str, Option<f64>); 9] = [
            ("volume_l", "volume_l", m.volume_l),
            ("area_ch_cm2", "area_ch_cm2", m.area_ch_cm2),
            ("alpha", "alpha", m.alpha),
            ("area_alpha_cm2", "area_alpha_cm2", m.area_alpha_cm2),
            ("elongation", "elongation", m.elongation),
            ("delta_elongation", "delta_elongation", m.delta_elongation),
            ("area_ratio", "area_ratio", m.area_ratio),
            ("volume_ratio", "volume_ratio", m.volume_ratio),
            (
                "autobag_elongation",
                "elongation_undirected",
                m.autobag_elongation,
            ),
        ];
        for (metric, key, got) in floats {
            let expected = want.get(key).and_then(Value::as_f64);
            match (got, expected) {
                (Some(g), Some(w)) => {
                    let e = rel_err(g, w);
                    *compared.entry(metric).or_default() += 1;
                    let slot = worst.entry(metric).or_insert((0.0, String::new()));
                    if e > slot.0 {
                        *slot = (e, name.to_string());
                    }
                    if e > REL_TOL {
                        failures.push(format!("{name}: {metric} = {g}, want {w} (rel {e:.2e})"));
                    }
                }
                (None, None) => {}
                (g, w) => failures.push(format!("{name}: {metric} = {g:?}, want {w:?}")),
            }
        }
        assert_eq!(m.autobag_area_cm2, m.area_ch_cm2, "{name}");

        for (key, got) in [("open", m.open), ("refine", m.refine)] {
            let expected = want.get(key).and_then(Value::as_bool);
            if got != expected {
                failures.push(format!("{name}: {key} = {got:?}, want {expected:?}"));
            }
        }

        let want_flags: BTreeSet<&str> = want["flags"]
            .as_array()
            .unwrap()
            .iter()
            .map(|f| f.as_str().unwrap())
            .collect();
        let got_flags: BTreeSet<&str> = m.status.names().into_iter().collect();
        if got_flags != want_flags {
            failures.push(format!("{name}: flags {got_flags:?}, want {want_flags:?}"));
        }
    }

    println!(
        "golden: {} cases; max relative error per metric (cases compared):",
        cases.len()
    );
    for (metric, (e, case)) in &worst {
        println!(
            "  {metric:<20} {e:.3e}  ({} cases, worst: {case})",
            compared[metric]
        );
    }
    assert!(
        failures.is_empty(),
        "{} mismatches:\n{}",
        failures.len(),
        failures.join("\n")
    );
}

#[test]
fn fixture_suite_covers_every_degenerate_case_of_section_8() {
    let golden: Value =
        serde_json::from_str(&std::fs::read_to_string(fixtures().join("golden.json")).unwrap())
            .unwrap();
    let mut seen = BTreeSet::new();
    let mut holes = 0;
    for case in golden["cases"].as_array().unwrap() {
        let e = &case["expected"];
        for f in e["flags"].as_array().unwrap() {
            seen.insert(f.as_str().unwrap().to_string());
        }
        if let (Some(a), Some(t)) = (
            e.get("area_alpha_cm2").and_then(Value::as_f64),
            e.get("area_triangles_only_cm2").and_then(Value::as_f64),
        ) && a > 1.5 * t
        {
            holes += 1;
        }
    }
    for needed in [
        "non_finite_dropped",
        "too_few_points",
        "box_outliers_dropped",
        "duplicates_dropped",
        "flat_all_rim",
        "degenerate_volume",
        "degenerate_rim",
        "few_rim_points_convex_fallback",
        "alpha_non_positive_convex_fallback",
        "empty_alpha_shape",
        "elongation_undefined",
    ] {
        assert!(seen.contains(needed), "no golden case sets {needed}");
    }
    assert!(holes >= 3, "only {holes} cases where hole filling matters");
}
