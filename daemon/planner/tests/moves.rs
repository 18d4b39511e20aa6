//! The small moves: joint moves between random configurations, refinement moves from random
//! bag-holding poses, and the errors for what cannot be done.
#![allow(clippy::unwrap_used)]

use bilbo_config::{BilboConfig, JOINTS, JointLimits, RobotModel, scaled};
use bilbo_kinematics::JointLimits as IkLimits;
use bilbo_kinematics::path_ik::{PathIkConfig, best_solution};
use bilbo_planner::moves::ARMS;
use bilbo_planner::{
    GripperFrames, MoveError, MoveSettings, gripper_distance_m, plan_joint_move,
    plan_refinement_move, rest_tolerance,
};
use bilbo_trajectory::{JointTrajectory, Joints, RestTolerance, verify};
use nalgebra::{Isometry3, Translation3, Vector3};
use proptest::prelude::*;

fn config() -> BilboConfig {
    bilbo_config::defaults().unwrap()
}

fn models() -> impl Strategy<Value = RobotModel> {
    prop_oneof![
        Just(RobotModel::Fer),
        Just(RobotModel::Fr3),
        Just(RobotModel::Fr3_2025)
    ]
}

/// A configuration at `fractions` (0..1 per joint) of the 98 % box of `limits`.
fn inside(limits: &JointLimits, fractions: &[f64]) -> Joints {
    let env = scaled(limits, 0.98);
    std::array::from_fn(|j| env.q_min[j] + fractions[j] * (env.q_max[j] - env.q_min[j]))
}

/// Checks what every planned pair of trajectories must satisfy: equal lengths, the exact start,
/// and each arm passing the verifier against its own limits from that start.
fn check_pair(
    out: &[JointTrajectory; 2],
    start: &[Joints; 2],
    limits: [&JointLimits; 2],
    rest: RestTolerance,
) -> Result<(), TestCaseError> {
    prop_assert_eq!(out[0].len(), out[1].len(), "durations differ");
    prop_assert!(!out[0].is_empty());
    for arm in 0..2 {
        prop_assert_eq!(out[arm].positions[0], start[arm]);
        let v = verify(&out[arm].positions, limits[arm], rest, Some(&start[arm]));
        prop_assert!(
            v.passed(),
            "{} arm ({}): {}",
            ARMS[arm],
            limits[arm].name,
            v.first_violation.unwrap()
        );
        // At rest at the end: the last two samples agree to the rest band.
        let n = out[arm].len();
        if n > 1 {
            for j in 0..JOINTS {
                let v_end = (out[arm].positions[n - 1][j] - out[arm].positions[n - 2][j]) / 1e-3;
                prop_assert!(
                    v_end.abs() <= rest.velocity,
                    "joint {} ends at {v_end} rad/s",
                    j + 1
                );
            }
        }
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    /// Random start and goal inside each arm's 98 % box, any pair of robot profiles: the move
    /// passes the verifier on both arms, both arms take the same time, it ends exactly at the
    /// goal, stays within the configured fractions, and is phase-synchronised (every moving
    /// joint of both arms has covered the same fraction of its way at every sample).
    #[test]
    fn joint_moves_between_random_configurations(
        left_model in models(),
        right_model in models(),
        fractions in proptest::collection::vec(0.0f64..=1.0, 4 * JOINTS),
    ) {
        let limits = [left_model.limits(), right_model.limits()];
        let start = [inside(&limits[0], &fractions[0..7]), inside(&limits[1], &fractions[7..14])];
        let goal = [inside(&limits[0], &fractions[14..21]), inside(&limits[1], &fractions[21..28])];
        let settings = MoveSettings::default();
        let rest = RestTolerance::default();
        let out = plan_joint_move(start, goal, [&limits[0], &limits[1]], &settings, rest)
            .map_err(|e| TestCaseError::fail(e.to_string()))?;
        check_pair(&out, &start, [&limits[0], &limits[1]], rest)?;
        for arm in 0..2 {
            let n = out[arm].len();
            prop_assert_eq!(out[arm].positions[n - 1], goal[arm]);
            let v = verify(&out[arm].positions, &limits[arm], rest, None);
            let eps = 1e-6;
            for j in 0..JOINTS {
                prop_assert!(v.peaks.velocity[j] <= settings.joint_velocity_fraction + eps,
                    "{} joint {} velocity ratio {}", ARMS[arm], j + 1, v.peaks.velocity[j]);
                prop_assert!(v.peaks.acceleration[j] <= settings.joint_acceleration_fraction + eps,
                    "{} joint {} acceleration ratio {}", ARMS[arm], j + 1, v.peaks.acceleration[j]);
                prop_assert!(v.peaks.jerk[j] <= settings.joint_jerk_fraction + eps,
                    "{} joint {} jerk ratio {}", ARMS[arm], j + 1, v.peaks.jerk[j]);
            }
        }
        // Phase synchronisation: progress (q - start) / (goal - start) is one curve for all.
        let moving: Vec<(usize, usize)> = (0..2)
            .flat_map(|arm| (0..JOINTS).map(move |j| (arm, j)))
            .filter(|&(arm, j)| (goal[arm][j] - start[arm][j]).abs() > 1e-3)
            .collect();
        if let Some(&(a0, j0)) = moving.first() {
            for k in 0..out[0].len() {
                let progress = |arm: usize, j: usize| {
                    (out[arm].positions[k][j] - start[arm][j]) / (goal[arm][j] - start[arm][j])
                };
                let reference = progress(a0, j0);
                for &(arm, j) in &moving {
                    prop_assert!((progress(arm, j) - reference).abs() < 1e-6,
                        "sample {k}: {} joint {} at {} vs {}", ARMS[arm], j + 1,
                        progress(arm, j), reference);
                }
            }
        }
    }
}

#[test]
fn a_move_of_zero_length_is_one_sample() {
    let limits = config().arm_limits();
    let q = inside(&limits.0, &[0.5; 7]);
    let r = inside(&limits.1, &[0.4; 7]);
    let out = plan_joint_move(
        [q, r],
        [q, r],
        [&limits.0, &limits.1],
        &MoveSettings::default(),
        RestTolerance::default(),
    )
    .unwrap();
    assert_eq!(out[0].positions, vec![q]);
    assert_eq!(out[1].positions, vec![r]);
}

#[test]
fn a_longer_move_takes_longer_and_one_arm_waits_for_the_other() {
    let limits = config().arm_limits();
    let q = inside(&limits.0, &[0.5; 7]);
    let r = inside(&limits.1, &[0.5; 7]);
    let mut far = r;
    far[0] += 1.0;
    let mut near = r;
    near[0] += 0.1;
    let plan = |goal_right: Joints| {
        plan_joint_move(
            [q, r],
            [q, goal_right],
            [&limits.0, &limits.1],
            &MoveSettings::default(),
            RestTolerance::default(),
        )
        .unwrap()
    };
    let (a, b) = (plan(near), plan(far));
    assert!(b[0].len() > a[0].len());
    // The left arm does not move but gets a trajectory of the same length (it holds).
    assert_eq!(b[0].len(), b[1].len());
    assert!(b[0].positions.iter().all(|p| *p == q));
}

#[test]
fn bad_joint_moves_are_refused_with_the_arm_and_joint() {
    let limits = config().arm_limits();
    let l = [&limits.0, &limits.1];
    let q = inside(&limits.0, &[0.5; 7]);
    let r = inside(&limits.1, &[0.5; 7]);
    let s = MoveSettings::default();
    let rest = RestTolerance::default();

    let mut outside = r;
    outside[3] = 0.0; // FR3 joint 4 must stay below -0.1518
    let e = plan_joint_move([q, r], [q, outside], l, &s, rest).unwrap_err();
    assert!(
        matches!(
            e,
            MoveError::InvalidConfiguration {
                arm: "right",
                what: "goal",
                joint: 4,
                ..
            }
        ),
        "{e}"
    );

    let mut nan = q;
    nan[6] = f64::NAN;
    let e = plan_joint_move([nan, r], [q, r], l, &s, rest).unwrap_err();
    assert!(e.to_string().contains("left arm start: joint 7"), "{e}");

    let bad = MoveSettings {
        joint_jerk_fraction: 1.0,
        ..MoveSettings::default()
    };
    let e = plan_joint_move([q, r], [q, r], l, &bad, rest).unwrap_err();
    assert!(
        e.to_string().starts_with("moves.joint_jerk_fraction = 1"),
        "{e}"
    );
}

#[test]
fn the_fr3_velocity_curve_blocks_a_goal_at_the_limit() {
    // FR3 joint 1: the curve reaches zero 7.5 mm before its own q_max (2.7501 - 0.3²/12), inside
    // the position limit 2.7437: a goal there is a position the joint may hold but not reach.
    let limits = config().arm_limits();
    let q = inside(&limits.0, &[0.5; 7]);
    let r = inside(&limits.1, &[0.5; 7]);
    let mut goal = r;
    goal[0] = 2.743;
    let e = plan_joint_move(
        [q, r],
        [q, goal],
        [&limits.0, &limits.1],
        &MoveSettings::default(),
        RestTolerance::default(),
    )
    .unwrap_err();
    assert!(
        matches!(
            e,
            MoveError::VelocityCurveBlocks {
                arm: "right",
                joint: 1,
                ..
            }
        ),
        "{e}"
    );
}

#[test]
fn a_goal_near_an_fr3_limit_is_approached_along_the_curve() {
    // Joint 4 of the FR3 ends 0.02 rad inside its upper limit, where the curve allows
    // ~0.16 rad/s: the move slows down for it and passes the verifier.
    let limits = config().arm_limits();
    let q = inside(&limits.0, &[0.5; 7]);
    let r = inside(&limits.1, &[0.5; 7]);
    let mut goal = r;
    goal[3] = limits.1.q_max[3] - 0.02;
    let out = plan_joint_move(
        [q, r],
        [q, goal],
        [&limits.0, &limits.1],
        &MoveSettings::default(),
        RestTolerance::default(),
    )
    .unwrap();
    let v = verify(
        &out[1].positions,
        &limits.1,
        RestTolerance::default(),
        Some(&r),
    );
    assert!(v.passed());
    assert!(v.peaks.velocity[3] <= MoveSettings::default().joint_velocity_fraction + 1e-6);
}

// ------------------------------------------------------------------ refinement

/// Both arms holding a bag: TCPs at world (∓half_width, y, z) with the configured gripper
/// orientations, solved by IK near the configured seeds.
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

#[test]
fn move_settings_read_from_toml_and_reject_unknown_keys() {
    let s: MoveSettings = toml::from_str("refinement_speed_m_s = 0.01\n").unwrap();
    assert_eq!(s.refinement_speed_m_s, 0.01);
    assert_eq!(s.joint_velocity_fraction, 0.3);
    assert!(toml::from_str::<MoveSettings>("speed = 1\n").is_err());
    MoveSettings::default().validate().unwrap();
}
