//! Refinement moves: from random bag-holding poses, a step and its reversal, and the errors for
//! what cannot be done.
#![allow(clippy::unwrap_used)]

mod common;

use bilbo_config::BilboConfig;
use bilbo_kinematics::JointLimits as IkLimits;
use bilbo_kinematics::path_ik::{PathIkConfig, best_solution};
use bilbo_motion_planning::moves::ARMS;
use bilbo_motion_planning::{
    GripperFrames, MoveError, MoveSettings, gripper_distance_m, plan_refinement_move,
    rest_tolerance,
};
use bilbo_trajectory::{JointTrajectory, Joints};
use common::moves::{check_pair, config};
use nalgebra::{Isometry3, Translation3, Vector3};
use proptest::prelude::*;

fn holding(config: &BilboConfig, half_width: f64, y: f64, z: f64) -> [Joints; 2] {
    let frames = config.demonstration.frames.resolve().unwrap();
    let gf = GripperFrames::from_config(config).unwrap();
    let (le, re) = config.planner_envelopes();
    let seeds = [config.ik.seed_left, config.ik.seed_right];
    let orientations = [frames.left_gripper_start, frames.right_gripper_start];
    std::array::from_fn(|arm| {
        let world = Vector3::new(if arm == 0 { -half_width } else { half_width }, y, z);
        let base = gf.world_from_base[arm].inverse() * nalgebra::Point3::from(world);
        let pose = Isometry3::from_parts(Translation3::from(base.coords), orientations[arm]);
        let env = if arm == 0 { &le } else { &re };
        let limits = IkLimits::new(env.q_min, env.q_max).unwrap();
        let ik = PathIkConfig::new(0.01, seeds[arm]);
        best_solution(&pose, &seeds[arm], &gf.tool, &limits, &ik, 256).unwrap()
    })
}

#[test]
fn gripper_distance_is_along_world_x_between_the_tcps() {
    let c = config();
    let q = holding(&c, 0.19, 0.05, 0.0);
    let d = gripper_distance_m(&q[0], &q[1], &c).unwrap();
    assert!((d - 0.38).abs() < 1e-9, "{d}");
    let mut nan = q[1];
    nan[2] = f64::NAN;
    let e = gripper_distance_m(&q[0], &nan, &c).unwrap_err();
    assert!(
        e.to_string().contains("right arm configuration: joint 3"),
        "{e}"
    );
}

fn check_refinement(
    c: &BilboConfig,
    start: [Joints; 2],
    delta: f64,
) -> Result<[JointTrajectory; 2], TestCaseError> {
    let out = plan_refinement_move(start, delta, &MoveSettings::default(), c)
        .map_err(|e| TestCaseError::fail(e.to_string()))?;
    let (l, r) = c.arm_limits();
    check_pair(&out, &start, [&l, &r], rest_tolerance(c))?;
    let gf = GripperFrames::from_config(c).unwrap();
    let n = out[0].len();
    for arm in 0..2 {
        let sign = if arm == 0 { -1.0 } else { 1.0 };
        let p0 = gf.tcp_in_world(arm, &start[arm]);
        let expected = Vector3::x() * (sign * 0.5 * delta);
        for (k, q) in out[arm].positions.iter().enumerate() {
            let p = gf.tcp_in_world(arm, q);
            let moved = p.translation.vector - p0.translation.vector;
            // On the straight line along world x, orientation kept, at every sample.
            prop_assert!(
                moved.y.abs() < 1e-6 && moved.z.abs() < 1e-6,
                "{} sample {k}: off the line by {moved}",
                ARMS[arm]
            );
            let progress = moved.x / expected.x;
            prop_assert!(
                (-1e-6..=1.0 + 1e-6).contains(&progress),
                "{} sample {k}: {} m along x of {}",
                ARMS[arm],
                moved.x,
                expected.x
            );
            prop_assert!(p.rotation.angle_to(&p0.rotation) < 1e-6);
        }
        let end = gf.tcp_in_world(arm, &out[arm].positions[n - 1]);
        let moved = end.translation.vector - p0.translation.vector;
        prop_assert!(
            (moved - expected).norm() < 1e-4,
            "{} moved {moved}",
            ARMS[arm]
        );
    }
    let d0 = gf.distance_m(&start[0], &start[1]);
    let d1 = gf.distance_m(&out[0].positions[n - 1], &out[1].positions[n - 1]);
    prop_assert!(
        (d1 - d0 - delta).abs() < 2e-4,
        "distance {d0} -> {d1}, delta {delta}"
    );
    Ok(out)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]

    /// From bag-holding poses across the working box, refinement steps of up to ±3 cm are
    /// planned, verified on both arms, move each TCP by delta/2 along world x on a straight
    /// line with the orientation kept, and change the gripper distance by delta.
    #[test]
    fn refinement_moves_from_holding_poses(
        half_width in 0.15f64..0.27,
        y in -0.1f64..0.15,
        z in -0.05f64..0.25,
        delta in prop_oneof![-0.03f64..-0.002, 0.002f64..0.03],
    ) {
        let c = config();
        let start = holding(&c, half_width, y, z);
        check_refinement(&c, start, delta)?;
    }
}

#[test]
fn a_one_centimetre_step_and_its_reversal() {
    let c = config();
    let start = holding(&c, 0.19, 0.05, 0.0);
    let out = check_refinement(&c, start, -0.01).unwrap();
    // Quasi-static: about half a second for 5 mm per gripper at the default limits.
    let duration = out[0].duration();
    assert!(duration > 0.2 && duration < 1.5, "{duration} s");
    let n = out[0].len();
    let after = [out[0].positions[n - 1], out[1].positions[n - 1]];
    let back = check_refinement(&c, after, 0.01).unwrap();
    let gf = GripperFrames::from_config(&c).unwrap();
    for arm in 0..2 {
        let p0 = gf.tcp_in_world(arm, &start[arm]).translation.vector;
        let p2 = gf
            .tcp_in_world(arm, &back[arm].positions[back[arm].len() - 1])
            .translation
            .vector;
        assert!(
            (p2 - p0).norm() < 1e-6,
            "{} arm: {}",
            ARMS[arm],
            (p2 - p0).norm()
        );
    }
}

#[test]
fn a_refinement_out_of_reach_is_a_clear_error() {
    let c = config();
    let start = holding(&c, 0.15, 0.05, 0.0);
    let settings = MoveSettings {
        max_refinement_delta_m: 0.5,
        ..MoveSettings::default()
    };
    // Each gripper 25 cm toward the other robot: 85 cm in front of its own base.
    let e = plan_refinement_move(start, -0.5, &settings, &c).unwrap_err();
    let MoveError::Kinematics { arm, source } = &e else {
        panic!("{e}");
    };
    assert_eq!(*arm, "left");
    let text = e.to_string();
    assert!(text.starts_with("left arm refinement path: "), "{text}");
    assert!(
        matches!(
            source,
            bilbo_kinematics::KinematicsError::Unreachable { .. }
                | bilbo_kinematics::KinematicsError::BranchJump { .. }
        ),
        "{source:?}"
    );
}

#[test]
fn bad_refinement_requests_are_refused() {
    let c = config();
    let start = holding(&c, 0.19, 0.05, 0.0);
    let s = MoveSettings::default();
    for delta in [f64::NAN, 0.2, -0.11] {
        let e = plan_refinement_move(start, delta, &s, &c).unwrap_err();
        assert!(matches!(e, MoveError::InvalidDelta { .. }), "{delta}: {e}");
    }
    let mut outside = start;
    outside[0][3] = 0.5;
    let e = plan_refinement_move(outside, 0.01, &s, &c).unwrap_err();
    assert!(
        matches!(
            e,
            MoveError::InvalidConfiguration {
                arm: "left",
                joint: 4,
                ..
            }
        ),
        "{e}"
    );
    let out = plan_refinement_move(start, 0.0, &s, &c).unwrap();
    assert_eq!(out[0].positions, vec![start[0]]);
    assert_eq!(out[1].positions, vec![start[1]]);
}
