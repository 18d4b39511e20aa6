//! Joint moves: between random configurations of every robot model pair, and the errors for
//! what cannot be done; the move settings.
#![allow(clippy::unwrap_used)]

mod common;

use bilbo_config::{JOINTS, JointLimits, RobotModel, scaled};
use bilbo_motion_planning::moves::ARMS;
use bilbo_motion_planning::{MoveError, MoveSettings, plan_joint_move};
use bilbo_trajectory::{Joints, RestTolerance, verify};
use common::moves::{check_pair, config};
use proptest::prelude::*;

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
#[test]
fn move_settings_read_from_toml_and_reject_unknown_keys() {
    let s: MoveSettings = toml::from_str("refinement_speed_m_s = 0.01\n").unwrap();
    assert_eq!(s.refinement_speed_m_s, 0.01);
    assert_eq!(s.joint_velocity_fraction, 0.3);
    assert!(toml::from_str::<MoveSettings>("speed = 1\n").is_err());
    MoveSettings::default().validate().unwrap();
}
