//! Property tests: any input gives defined metrics (no panic, no NaN), the fields agree with the
//! status flags, and the geometry behaves as geometry (invariances under horizontal motion and a
//! quarter turn). Both modes.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use bilbo_metrics::{
    BagMetrics, BagProfile, MetricsConfig, MetricsMode, StatusFlags, compute_metrics,
};
use proptest::prelude::*;

fn configs() -> [MetricsConfig; 2] {
    [
        MetricsConfig::default(),
        MetricsConfig {
            mode: MetricsMode::Robust,
            ..MetricsConfig::default()
        },
    ]
}

/// A synthetic bag in OptiTrack coordinates: rim ring (radii rx, ry), inside-rim markers, bottom.
fn bag_cloud(rx: f64, ry: f64, n_rim: usize, depth: f64, noise: &[f64]) -> Vec<[f64; 3]> {
    let mut pts = Vec::new();
    let mut k = 0;
    let mut jitter = || {
        k += 1;
        noise[k % noise.len()]
    };
    for i in 0..n_rim {
        let t = i as f64 * std::f64::consts::TAU / n_rim as f64;
        pts.push([
            0.1 + ry * t.sin() + jitter(),
            0.9 + jitter(),
            0.6 + rx * t.cos() + jitter(),
        ]);
        let s = 0.9;
        let t2 = t + 0.1;
        pts.push([
            0.1 + s * ry * t2.sin() + jitter(),
            0.88 + jitter(),
            0.6 + s * rx * t2.cos() + jitter(),
        ]);
    }
    for i in 0..8 {
        let t = i as f64 * std::f64::consts::TAU / 8.0;
        pts.push([
            0.1 + 0.3 * ry * t.sin(),
            0.9 - depth + jitter(),
            0.6 + 0.3 * rx * t.cos(),
        ]);
    }
    pts
}

fn check_consistency(m: &BagMetrics) {
    let finite = |v: Option<f64>| v.is_none_or(f64::is_finite);
    for v in [
        m.volume_l,
        m.area_ch_cm2,
        m.alpha,
        m.area_alpha_cm2,
        m.elongation,
        m.delta_elongation,
        m.area_ratio,
        m.volume_ratio,
        m.autobag_area_cm2,
        m.autobag_elongation,
    ] {
        assert!(finite(v), "{m:?}");
    }
    assert!(
        m.n_valid <= m.n_in && m.n_filtered <= m.n_valid && m.n_rim <= m.n_filtered,
        "{m:?}"
    );
    if m.status.contains(StatusFlags::TOO_FEW_POINTS) {
        assert!(m.n_valid < 4 && m.volume_l.is_none() && m.area_ch_cm2.is_none());
        return;
    }
    assert!(m.volume_l.unwrap() >= 0.0);
    assert_eq!(
        m.volume_l == Some(0.0),
        m.status.contains(StatusFlags::DEGENERATE_VOLUME)
    );
    let a_ch = m.area_ch_cm2.unwrap();
    assert!(a_ch >= 0.0);
    if m.status.contains(StatusFlags::DEGENERATE_RIM) {
        assert_eq!(a_ch, 0.0);
        assert!(m.area_alpha_cm2.is_none() && m.elongation.is_none() && m.open.is_none());
        assert_eq!(m.hull2d_nverts, 0);
    } else {
        assert!(m.hull2d_nverts >= 3 && a_ch > 0.0, "{m:?}");
    }
    if let Some(a) = m.area_alpha_cm2 {
        // The alpha shape is a union of Delaunay triangles plus holes: never more than the hull.
        assert!(a >= 0.0 && a <= a_ch * (1.0 + 1e-12), "{m:?}");
        assert_eq!(
            a == 0.0,
            m.status.contains(StatusFlags::EMPTY_ALPHA_SHAPE) || a_ch == 0.0
        );
    }
    if let Some(e) = m.elongation {
        assert!(e > 0.0);
        assert_eq!(m.delta_elongation, Some((1.0 - e).abs()));
        let u = m.autobag_elongation.unwrap();
        assert!(u >= 1.0 && ((u - e.max(1.0 / e)) / u).abs() < 1e-12);
    }
    assert_eq!(
        m.elongation.is_none(),
        m.status.contains(StatusFlags::ELONGATION_UNDEFINED)
    );
    assert_eq!(m.open.is_some(), m.area_ratio.is_some());
}

fn coordinate() -> impl Strategy<Value = f64> {
    prop_oneof![
        8 => -0.5f64..0.5,
        1 => Just(0.0),
        1 => Just(f64::NAN),
        1 => Just(f64::INFINITY),
        1 => prop::num::f64::ANY,
        1 => Just(1e-300),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    /// Arbitrary garbage: never a panic, always consistent.
    #[test]
    fn arbitrary_points_never_panic(points in prop::collection::vec([coordinate(), coordinate(), coordinate()], 0..60)) {
        for cfg in configs() {
            for bag in bilbo_metrics::BUILTIN_BAGS.iter() {
                let m = compute_metrics(&points, bag, &cfg).unwrap();
                check_consistency(&m);
            }
        }
    }

    /// Degenerate structure: repeated points, lines, planes, with sub-micrometre noise.
    #[test]
    fn near_degenerate_clouds_never_panic(
        base in prop::collection::vec([-0.3f64..0.3, -0.3f64..0.3, -0.3f64..0.3], 1..5),
        n in 4usize..80,
        scale in prop::sample::select(vec![0.0, 1e-15, 1e-12, 1e-9, 1e-6, 1e-3]),
        noise in prop::collection::vec(-1.0f64..1.0, 16),
    ) {
        // Points on the affine hull of the 1-4 base points (a point, line, plane or volume), plus
        // noise of the given scale.
        let pts: Vec<[f64; 3]> = (0..n).map(|i| {
            let w: Vec<f64> = (0..base.len()).map(|j| ((i * 7 + j * 3) % 5) as f64 - 2.0).collect();
            let mut p = [0.0; 3];
            for (b, wj) in base.iter().zip(&w) {
                for k in 0..3 { p[k] += b[k] * wj / base.len() as f64; }
            }
            for k in 0..3 { p[k] += scale * noise[(i + k) % noise.len()]; }
            p
        }).collect();
        for cfg in configs() {
            let m = compute_metrics(&pts, bilbo_metrics::BagProfile::builtin("C").unwrap(), &cfg).unwrap();
            check_consistency(&m);
        }
    }

    /// Moving the bag horizontally changes no metric; a quarter turn about the vertical swaps the
    /// robot axes, so the directed elongation inverts and the areas stay.
    #[test]
    fn horizontal_motion_and_quarter_turn(
        rx in 0.05f64..0.15, ry in 0.05f64..0.15, n_rim in 8usize..30, depth in 0.12f64..0.35,
        dx in -0.5f64..0.5, dz in -0.5f64..0.5,
        noise in prop::collection::vec(-0.002f64..0.002, 7..13),
    ) {
        let bag = BagProfile::builtin("D").unwrap();
        let cloud = bag_cloud(rx, ry, n_rim, depth, &noise);
        for cfg in configs() {
            let m = compute_metrics(&cloud, bag, &cfg).unwrap();
            check_consistency(&m);
            let moved: Vec<[f64; 3]> = cloud.iter().map(|p| [p[0] + dx, p[1], p[2] + dz]).collect();
            let mm = compute_metrics(&moved, bag, &cfg).unwrap();
            let close = |a: Option<f64>, b: Option<f64>| match (a, b) {
                (Some(a), Some(b)) => (a - b).abs() <= 1e-9 * a.abs().max(b.abs()).max(1e-6),
                (None, None) => true,
                _ => false,
            };
            prop_assert_eq!(m.status, mm.status);
            prop_assert!(close(m.volume_l, mm.volume_l));
            prop_assert!(close(m.area_alpha_cm2, mm.area_alpha_cm2), "{:?} {:?}", m.area_alpha_cm2, mm.area_alpha_cm2);
            prop_assert!(close(m.elongation, mm.elongation));

            // Quarter turn: OptiTrack (x, z) -> (z, -x), so robot (x, y) -> (-y, x): the major
            // axis moves from robot x to robot y and the directed elongation inverts.
            let turned: Vec<[f64; 3]> = cloud.iter().map(|p| [p[2], p[1], -p[0]]).collect();
            let mt = compute_metrics(&turned, bag, &cfg).unwrap();
            prop_assert!(close(m.area_ch_cm2, mt.area_ch_cm2));
            prop_assert!(close(m.volume_l, mt.volume_l));
            if let (Some(e), Some(et)) = (m.elongation, mt.elongation)
                && m.autobag_elongation.unwrap() - 1.0 > 1e-3
            {
                prop_assert!((e * et - 1.0).abs() < 1e-9, "E {} turned {}", e, et);
            }
        }
    }
}

#[test]
fn undefined_fields_serialise_as_null() {
    let m = compute_metrics(
        &[[0.0; 3]; 2],
        &bilbo_metrics::BAG_A,
        &MetricsConfig::default(),
    )
    .unwrap();
    let json = serde_json::to_value(&m).unwrap();
    assert_eq!(json["volume_l"], serde_json::Value::Null);
    assert_eq!(json["status"], serde_json::json!(["too_few_points"]));
    assert_eq!(json["mode"], "bilbo_compatible");
    let back: BagMetrics = serde_json::from_value(json).unwrap();
    assert_eq!(back, m);
}

#[test]
fn invalid_bag_or_config_is_an_error_not_metrics() {
    let mut bag = bilbo_metrics::BAG_B.clone();
    bag.volume_max_l = 0.0;
    let cloud = bag_cloud(0.1, 0.1, 12, 0.25, &[0.0]);
    let err = compute_metrics(&cloud, &bag, &MetricsConfig::default()).unwrap_err();
    assert!(err.to_string().contains("volume_max_l"), "{err}");
    let cfg = MetricsConfig {
        open_area_ratio: -1.0,
        ..MetricsConfig::default()
    };
    assert!(compute_metrics(&cloud, &bilbo_metrics::BAG_B, &cfg).is_err());
}
