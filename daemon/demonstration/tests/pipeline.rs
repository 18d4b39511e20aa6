//! The whole pipeline on the real demonstration and on the synthetic fling, its configuration,
//! and its errors.
#![allow(clippy::unwrap_used)]

use bilbo_demonstration::{
    BimanualHandPath, DemonstrationError, Pipeline, PipelineConfig, Placement, SyntheticFling,
    synthetic_fling,
};
use bilbo_mocap::{RigidBodyOptions, RigidBodyRecording, read_motive_csv};
use nalgebra::{UnitQuaternion, Vector3};

const DEMO: &str = "bilbo-demo/10l_bag_flip.csv";

fn real(test: &str) -> Option<RigidBodyRecording> {
    let path = bilbo_testdata::data_file(test, DEMO)?;
    Some(read_motive_csv(path, &RigidBodyOptions::two_hands()).unwrap())
}

fn run(recording: &RigidBodyRecording) -> BimanualHandPath {
    Pipeline::new(PipelineConfig::default())
        .unwrap()
        .run(recording)
        .unwrap()
}

/// Every rotation since the first sample is about `axis` (base frame).
fn rotations_are_about(poses: &[nalgebra::Isometry3<f64>], axis: &Vector3<f64>) {
    let start_inv = poses[0].rotation.inverse();
    for (k, p) in poses.iter().enumerate() {
        let delta: UnitQuaternion<f64> = p.rotation * start_inv;
        if let Some(a) = delta.axis()
            && delta.angle() > 1e-6
        {
            assert!(
                a.dot(axis).abs() > 1.0 - 1e-9,
                "sample {k}: axis {a:?} vs {axis:?}"
            );
        }
    }
}

fn angle_to_world_x(axis: &Vector3<f64>) -> f64 {
    axis.dot(&Vector3::x()).abs().min(1.0).acos().to_degrees()
}

#[test]
fn the_real_demonstration_becomes_a_clean_1_khz_bimanual_path() {
    let Some(recording) = real("real_pipeline") else {
        return;
    };
    let path = run(&recording);
    assert_eq!(path.rate_hz, 1000.0);
    assert_eq!(path.left.len(), 5001);
    assert_eq!(path.right.len(), 5001);
    assert_eq!(path.hand_distance_fraction.len(), 5001);
    let r = &path.report;
    // The wrist flick is about the lateral axis (Motive x = world x), as the authors assumed.
    let (la, ra) = (r.left_axis.unwrap(), r.right_axis.unwrap());
    assert!(angle_to_world_x(&la.axis) < 15.0, "{la:?}");
    assert!(angle_to_world_x(&ra.axis) < 15.0, "{ra:?}");
    assert!(la.explained > 0.8 && ra.explained > 0.8);
    // The filter removed real off-axis rotation.
    assert!(r.removed_rotation_peak_rad.iter().all(|&x| x > 0.1));
    // The motion is within reach at the default placement, so no scaling.
    assert_eq!(r.reach_scale_factor, 1.0);
    assert!(r.max_shoulder_distance_m.iter().all(|&d| d <= 0.855));
    // The hands start 0.38 m apart (bag A width) at the placement.
    assert!(
        (r.max_hand_distance_m - 0.388).abs() < 0.01,
        "{}",
        r.max_hand_distance_m
    );
    let f = &path.hand_distance_fraction;
    assert!(f.iter().all(|&x| (0.0..=1.0 + 1e-12).contains(&x)));
    assert!(f.contains(&1.0));
    assert!(f[0] > 0.95 && f.iter().copied().fold(1.0, f64::min) < 0.75);
    // Base frames: the left base is the world moved by -0.75 m in x, the right one turned 180°.
    let l0 = path.left[0].translation.vector;
    let r0 = path.right[0].translation.vector;
    assert!(
        (l0.x - r0.x).abs() < 0.01 && l0.x > 0.5 && l0.x < 0.6,
        "{l0:?} {r0:?}"
    );
    // Only the rotation about the main axis is left (left base = world rotation; right base
    // turned 180° about z, so the world axis is mirrored in x and y).
    rotations_are_about(&path.left, &la.axis);
    let ra_base = Vector3::new(-ra.axis.x, -ra.axis.y, ra.axis.z);
    rotations_are_about(&path.right, &ra_base);
    // The lift: about 0.75 m in the base frame's z.
    let lift = path
        .left
        .iter()
        .map(|p| p.translation.z)
        .fold(f64::MIN, f64::max)
        - path.left[0].translation.z;
    assert!((lift - 0.73).abs() < 0.05, "{lift}");
    // Smoothing leaves no 120 Hz steps: the 1 kHz acceleration is bounded.
    let acc = path
        .left
        .windows(3)
        .map(|w| {
            (w[2].translation.vector - 2.0 * w[1].translation.vector + w[0].translation.vector)
                .norm()
                * 1e6
        })
        .fold(0.0, f64::max);
    assert!(acc < 60.0, "peak acceleration {acc} m/s²");
}

#[test]
fn the_synthetic_fling_goes_through_the_same_pipeline_and_looks_like_the_real_one() {
    let synthetic = synthetic_fling(&SyntheticFling::default()).unwrap();
    let s = run(&synthetic);
    assert_eq!(s.left.len(), 5001);
    let sa = s.report.left_axis.unwrap();
    assert!(angle_to_world_x(&sa.axis) < 6.0, "{sa:?}");
    // The 6° wobble about the vertical is what the filter removes.
    let removed = s.report.removed_rotation_peak_rad[0];
    assert!((removed - 6f64.to_radians()).abs() < 0.03, "{removed}");
    // Hands gather to ~66 % of their rest distance (as in the real take); the maximum is the
    // rest distance, bag A's gripper distance.
    assert!((s.report.max_hand_distance_m - 0.36).abs() < 1e-6);
    let min_fraction = s.hand_distance_fraction.iter().copied().fold(1.0, f64::min);
    assert!((min_fraction - 0.66).abs() < 0.02, "{min_fraction}");

    let Some(recording) = real("synthetic_vs_real") else {
        return;
    };
    let r = run(&recording);
    let stats = |p: &BimanualHandPath| {
        let lift = p
            .left
            .iter()
            .map(|q| q.translation.z)
            .fold(f64::MIN, f64::max)
            - p.left[0].translation.z;
        let speed = p
            .left
            .windows(2)
            .map(|w| (w[1].translation.vector - w[0].translation.vector).norm() * p.rate_hz)
            .fold(0.0, f64::max);
        let turn = p
            .left
            .iter()
            .map(|q| q.rotation.angle_to(&p.left[0].rotation))
            .fold(0.0, f64::max);
        (lift, speed, turn)
    };
    let (rl, rv, rt) = stats(&r);
    let (sl, sv, st) = stats(&s);
    assert!((sl - rl).abs() < 0.1 * rl, "lift {sl} vs {rl}");
    assert!(sv > 0.6 * rv && sv < 1.4 * rv, "peak speed {sv} vs {rv}");
    assert!(st > 0.7 * rt && st < 1.3 * rt, "wrist turn {st} vs {rt}");
    assert_eq!(r.left.len(), s.left.len());
}

#[test]
fn a_motion_beyond_reach_is_scaled_into_it() {
    let tall = synthetic_fling(&SyntheticFling {
        lift_height_m: 1.4,
        ..SyntheticFling::default()
    })
    .unwrap();
    let path = run(&tall);
    let r = &path.report;
    assert!(r.reach_scale_factor < 0.9, "{}", r.reach_scale_factor);
    assert!(r.max_shoulder_distance_m.iter().all(|&d| d <= 0.855 + 1e-9));
    assert!(r.max_shoulder_distance_m.iter().any(|&d| d > 0.855 - 1e-6));
    // The gripper distance fraction is the human's, unaffected by the scaling.
    let unscaled = Pipeline::new(PipelineConfig {
        reach: bilbo_demonstration::ReachConfig {
            enabled: false,
            ..Default::default()
        },
        ..PipelineConfig::default()
    })
    .unwrap()
    .run(&tall)
    .unwrap();
    assert_eq!(unscaled.report.reach_scale_factor, 1.0);
    assert_eq!(unscaled.hand_distance_fraction, path.hand_distance_fraction);
}

#[test]
fn every_step_can_be_switched_off_from_the_config_file() {
    let toml_text = r#"
        left_body = "left_hand"
        right_body = "right_hand"
        hand_distance = { measure = "along_world_axis", axis = [1.0, 0.0, 0.0] }
        rotation_filter = { enabled = false }
        smoothing = { enabled = false, window_samples = 35, reference_rate_hz = 120.0 }
        resampling = { enabled = false, rate_hz = 1000.0 }
        reach = { enabled = false, shoulder_height_m = 0.333, max_reach_m = 0.855 }
        [frames]
        placement = { mode = "as_calibrated" }
        world_from_mocap = { translation_m = [0.0, 0.0, 0.0], rotation = { axis = [1.0, 0.0, 0.0], angle_deg = 90.0 } }
    "#;
    let config: PipelineConfig = toml::from_str(toml_text).unwrap();
    assert_eq!(config.frames.placement, Placement::AsCalibrated {});
    let fling = synthetic_fling(&SyntheticFling::default()).unwrap();
    let raw = Pipeline::new(config).unwrap().run(&fling).unwrap();
    assert_eq!(raw.rate_hz, 120.0);
    assert_eq!(raw.left.len(), 601);
    assert!(raw.report.left_axis.is_none());
    // Unsmoothed, unfiltered, as calibrated: the left hand's base-frame position is the mocap
    // position rotated to Z-up and moved by the left base offset.
    let p = fling.bodies[0].frames[300].unwrap().translation.vector;
    let want = Vector3::new(p.x + 0.75, -p.z, p.y);
    assert!((raw.left[300].translation.vector - want).norm() < 1e-12);

    // An empty file is the default configuration.
    assert_eq!(
        toml::from_str::<PipelineConfig>("").unwrap(),
        PipelineConfig::default()
    );
    // Unknown keys are errors, at every level.
    assert!(
        toml::from_str::<PipelineConfig>("smoothing = { enabled = true, windw = 35 }").is_err()
    );
    assert!(toml::from_str::<PipelineConfig>("typo = 1").is_err());
    assert!(
        toml::from_str::<PipelineConfig>(
            "hand_distance = { measure = \"euclidean\", axis = [1, 0, 0] }"
        )
        .is_err()
    );
    assert!(
        toml::from_str::<PipelineConfig>(
            "[frames]\nplacement = { mode = \"as_calibrated\", world_m = [0, 0, 0] }"
        )
        .is_err()
    );
}

#[test]
fn bad_configurations_and_recordings_are_clear_errors() {
    let even = PipelineConfig {
        smoothing: bilbo_demonstration::SmoothingConfig {
            enabled: true,
            window_samples: 34,
            reference_rate_hz: 120.0,
        },
        ..PipelineConfig::default()
    };
    assert!(matches!(
        Pipeline::new(even),
        Err(DemonstrationError::InvalidConfig {
            field: "smoothing.window_samples",
            ..
        })
    ));
    let pipeline = Pipeline::new(PipelineConfig::default()).unwrap();
    let mut fling = synthetic_fling(&SyntheticFling::default()).unwrap();
    fling.bodies[1].name = "right_glove".into();
    assert!(matches!(
        pipeline.run(&fling),
        Err(DemonstrationError::MissingBody { .. })
    ));
    fling.bodies[1].name = "right_hand".into();
    fling.bodies[1].frames[10] = None;
    assert_eq!(
        pipeline.run(&fling).unwrap_err(),
        DemonstrationError::IncompleteTrack {
            name: "right_hand".into(),
            index: 10
        }
    );
    // A start the arms cannot reach: no scaling can help.
    let far = PipelineConfig {
        frames: bilbo_demonstration::FrameConfig {
            placement: Placement::StartMidpointAt {
                world_m: [0.0, 2.0, 0.0],
            },
            ..Default::default()
        },
        ..PipelineConfig::default()
    };
    let fling = synthetic_fling(&SyntheticFling::default()).unwrap();
    assert!(matches!(
        Pipeline::new(far).unwrap().run(&fling),
        Err(DemonstrationError::CentreOutOfReach { .. })
    ));
    // A motion with no rotation has no main axis.
    let still = synthetic_fling(&SyntheticFling {
        wrist_rotation_deg: 0.0,
        off_axis_wobble_deg: 0.0,
        ..SyntheticFling::default()
    })
    .unwrap();
    assert!(matches!(
        pipeline.run(&still),
        Err(DemonstrationError::NoRotation { .. })
    ));
}

#[test]
fn bag_widths_set_the_gripper_distance() {
    let path = run(&synthetic_fling(&SyntheticFling::default()).unwrap());
    // Bag E (0.53 m wide, docs/metrics.md): 0.51 m at the widest, 66 % of it when the hands gather.
    let d = path.gripper_distance_for_bag(0.53, 0.02).unwrap();
    assert!((d.iter().copied().fold(0.0, f64::max) - 0.51).abs() < 1e-12);
    assert!((d.iter().copied().fold(1.0, f64::min) - 0.66 * 0.51).abs() < 0.02);
}

#[test]
fn the_smoothing_window_keeps_its_duration_at_other_rates() {
    let s = bilbo_demonstration::SmoothingConfig::default();
    assert_eq!(s.window_at(120.0), 35);
    assert_eq!(s.window_at(240.0), 71);
    assert_eq!(s.window_at(100.0), 29);
    assert_eq!(s.window_at(360.0), 105);
    for rate in [60.0, 90.0, 100.0, 144.0, 250.0, 1000.0] {
        assert_eq!(s.window_at(rate) % 2, 1, "{rate}");
    }
}
