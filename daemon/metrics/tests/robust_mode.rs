//! The robust mode on the failure cases it exists for: a stray marker above the rim, duplicate
//! chains, a mocap frame that is not BILBO's axis swap, and jittery, flickering frames.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use bilbo_metrics::{
    AggregationConfig, BAG_C, MetricsConfig, MetricsMode, PushOutcome, RigidTransform,
    RobustParams, StatusFlags, TemporalAggregator, compute_metrics,
};

/// A 10 cm round rim (24 markers), 12 inside-rim markers 1.5 cm lower, 8 bottom markers 25 cm
/// lower; OptiTrack coordinates around (0.1, 0.9, 0.6).
fn clean_bag() -> Vec<[f64; 3]> {
    let mut pts = Vec::new();
    for i in 0..24 {
        let t = i as f64 * std::f64::consts::TAU / 24.0 + 0.01 * (i % 3) as f64;
        pts.push([
            0.1 + 0.1 * t.sin(),
            0.9 + 0.001 * (i % 2) as f64,
            0.6 + 0.1 * t.cos(),
        ]);
    }
    for i in 0..12 {
        let t = i as f64 * std::f64::consts::TAU / 12.0 + 0.13;
        pts.push([0.1 + 0.092 * t.sin(), 0.885, 0.6 + 0.092 * t.cos()]);
    }
    for i in 0..8 {
        let t = i as f64 * std::f64::consts::TAU / 8.0;
        pts.push([0.1 + 0.04 * t.sin(), 0.65, 0.6 + 0.04 * t.cos()]);
    }
    pts
}

fn robust() -> MetricsConfig {
    MetricsConfig {
        mode: MetricsMode::Robust,
        ..MetricsConfig::default()
    }
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

#[test]
fn clean_bag_gives_the_same_metrics_in_both_modes() {
    let cloud = clean_bag();
    let bilbo = compute_metrics(&cloud, &BAG_C, &MetricsConfig::default()).unwrap();
    let rob = compute_metrics(&cloud, &BAG_C, &robust()).unwrap();
    assert!(
        bilbo.status.is_empty() && rob.status.is_empty(),
        "{} / {}",
        bilbo.status,
        rob.status
    );
    assert_eq!(bilbo.n_rim, 36);
    assert_eq!(rob.n_rim, 36);
    assert!(rel(rob.area_alpha_cm2.unwrap(), bilbo.area_alpha_cm2.unwrap()) < 1e-12);
    assert!(rel(rob.volume_l.unwrap(), bilbo.volume_l.unwrap()) < 1e-12);
}

#[test]
fn a_stray_marker_above_the_rim_breaks_bilbo_but_not_the_robust_mode() {
    let clean = compute_metrics(&clean_bag(), &BAG_C, &MetricsConfig::default()).unwrap();
    let mut cloud = clean_bag();
    // A gripper marker 30 cm above the rim, inside the box filter: mid-height moves above the rim.
    cloud.push([0.12, 1.2, 0.62]);
    let bilbo = compute_metrics(&cloud, &BAG_C, &MetricsConfig::default()).unwrap();
    assert!(
        bilbo.n_rim < 5,
        "BILBO rim collapses to the stray marker: {}",
        bilbo.n_rim
    );
    let rob = compute_metrics(&cloud, &BAG_C, &robust()).unwrap();
    assert!(rob.status.contains(StatusFlags::OUTLIERS_REMOVED));
    assert_eq!(rob.n_outliers, 1);
    assert_eq!(rob.n_rim, 36);
    assert!(rel(rob.area_alpha_cm2.unwrap(), clean.area_alpha_cm2.unwrap()) < 1e-12);
}

#[test]
fn duplicate_chains_merge_to_centroids() {
    let mut cloud = clean_bag();
    let p = cloud[3];
    cloud.push([p[0] + 0.0007, p[1], p[2]]);
    cloud.push([p[0] + 0.0014, p[1], p[2]]);
    let bilbo = compute_metrics(&cloud, &BAG_C, &MetricsConfig::default()).unwrap();
    assert_eq!(bilbo.n_duplicates, 2);
    let rob = compute_metrics(&cloud, &BAG_C, &robust()).unwrap();
    assert_eq!(rob.n_duplicates, 2);
    assert!(rob.status.contains(StatusFlags::DUPLICATES_MERGED));
    assert_eq!(rob.n_filtered, clean_bag().len());
}

#[test]
fn calibrated_transform_undoes_a_rotated_mocap_frame() {
    // A mocap frame rotated 20° about the vertical and 5° about a horizontal axis, and shifted:
    // with BILBO's fixed axis swap the "top-down" projection is tilted; with the calibrated
    // transform the robust mode recovers the metrics of the aligned cloud.
    let (a, b) = (20f64.to_radians(), 5f64.to_radians());
    let ry = [
        [a.cos(), 0.0, a.sin()],
        [0.0, 1.0, 0.0],
        [-a.sin(), 0.0, a.cos()],
    ];
    let rx = [
        [1.0, 0.0, 0.0],
        [0.0, b.cos(), -b.sin()],
        [0.0, b.sin(), b.cos()],
    ];
    let mul = |m: &[[f64; 3]; 3], n: &[[f64; 3]; 3]| {
        let mut r = [[0.0; 3]; 3];
        for i in 0..3 {
            for j in 0..3 {
                r[i][j] = (0..3).map(|k| m[i][k] * n[k][j]).sum();
            }
        }
        r
    };
    let world_to_mocap = mul(&rx, &ry);
    let shift = [0.3, -0.1, 0.2];
    let aligned = clean_bag();
    let seen: Vec<[f64; 3]> = aligned
        .iter()
        .map(|p| {
            let r = &world_to_mocap;
            [
                r[0][0] * p[0] + r[0][1] * p[1] + r[0][2] * p[2] + shift[0],
                r[1][0] * p[0] + r[1][1] * p[1] + r[1][2] * p[2] + shift[1],
                r[2][0] * p[0] + r[2][1] * p[1] + r[2][2] * p[2] + shift[2],
            ]
        })
        .collect();
    // mocap -> robot = axis swap ∘ (world_to_mocap)⁻¹, translation accordingly.
    let inv = {
        let r = &world_to_mocap;
        [
            [r[0][0], r[1][0], r[2][0]],
            [r[0][1], r[1][1], r[2][1]],
            [r[0][2], r[1][2], r[2][2]],
        ]
    };
    let rot = mul(&RigidTransform::BILBO_AXIS_SWAP.rotation, &inv);
    let t: Vec<f64> = (0..3)
        .map(|i| -(0..3).map(|k| rot[i][k] * shift[k]).sum::<f64>())
        .collect();
    let cfg = MetricsConfig {
        mode: MetricsMode::Robust,
        robust: RobustParams {
            mocap_to_robot: RigidTransform {
                rotation: rot,
                translation: [t[0], t[1], t[2]],
            },
            ..RobustParams::default()
        },
        ..MetricsConfig::default()
    };
    let reference = compute_metrics(&aligned, &BAG_C, &MetricsConfig::default()).unwrap();
    let rob = compute_metrics(&seen, &BAG_C, &cfg).unwrap();
    assert!(
        rel(
            rob.area_alpha_cm2.unwrap(),
            reference.area_alpha_cm2.unwrap()
        ) < 1e-9
    );
    assert!(rel(rob.volume_l.unwrap(), reference.volume_l.unwrap()) < 1e-9);
    assert!(rel(rob.elongation.unwrap(), reference.elongation.unwrap()) < 1e-9);
    let naive = compute_metrics(&seen, &BAG_C, &MetricsConfig::default()).unwrap();
    assert!(rel(naive.area_ch_cm2.unwrap(), reference.area_ch_cm2.unwrap()) > 1e-4);
}

#[test]
fn aggregated_frames_beat_a_single_jittery_frame() {
    let truth = compute_metrics(&clean_bag(), &BAG_C, &robust()).unwrap();
    let mut agg = TemporalAggregator::new(AggregationConfig {
        frames: 15,
        ..AggregationConfig::default()
    })
    .unwrap();
    // Deterministic pseudo-random jitter of ±1.5 mm per coordinate; marker 5 flickers.
    let mut state = 12345u64;
    let mut noise = move || {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((state >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 0.003
    };
    let mut singles = Vec::new();
    let mut outcome = PushOutcome::Accumulating { frames: 0 };
    for k in 0..15 {
        let frame: Vec<[f64; 3]> = clean_bag()
            .iter()
            .enumerate()
            .filter(|(i, _)| !(*i == 5 && k % 3 == 0))
            .map(|(_, p)| [p[0] + noise(), p[1] + noise(), p[2] + noise()])
            .collect();
        outcome = agg.push(k as f64 / 120.0, &frame).unwrap();
        singles.push(compute_metrics(&frame, &BAG_C, &robust()).unwrap());
    }
    assert_eq!(outcome, PushOutcome::Ready);
    let cloud = agg.aggregate().unwrap();
    assert_eq!(cloud.points.len(), clean_bag().len());
    let aggregated = compute_metrics(&cloud.points, &BAG_C, &robust()).unwrap();
    // Compare with the median error of the single frames (one frame can be lucky).
    let median_single = |f: &dyn Fn(&bilbo_metrics::BagMetrics) -> f64| {
        let mut e: Vec<f64> = singles.iter().map(f).collect();
        e.sort_by(f64::total_cmp);
        e[e.len() / 2]
    };
    let area_err =
        |m: &bilbo_metrics::BagMetrics| rel(m.area_ch_cm2.unwrap(), truth.area_ch_cm2.unwrap());
    let vol_err = |m: &bilbo_metrics::BagMetrics| rel(m.volume_l.unwrap(), truth.volume_l.unwrap());
    let (a_agg, a_single) = (area_err(&aggregated), median_single(&area_err));
    let (v_agg, v_single) = (vol_err(&aggregated), median_single(&vol_err));
    println!("A_CH rel error: aggregated {a_agg:.2e}, single frames (median) {a_single:.2e}");
    println!("V rel error:    aggregated {v_agg:.2e}, single frames (median) {v_single:.2e}");
    assert!(a_agg < a_single && v_agg < v_single);
}
