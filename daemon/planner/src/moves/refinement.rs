//! The paper's quasi-static refinement (§IV-C, §III-C): each gripper moves half the distance
//! change along the world x axis (the axis joining the two robot bases), in opposite
//! directions, orientation kept, on a straight Cartesian line.
//!
//! The path parameter gets the same kind of jerk-limited rest-to-rest time scaling as a joint
//! move, at Cartesian speed / acceleration / jerk limits over the line's length; the line is
//! sampled at 1 kHz and solved by path IK per arm, both arms on one timeline. Besides the
//! verifier, FK of the last sample must be the line's end with the start orientation.

use bilbo_config::{BilboConfig, JointLimits};
use bilbo_kinematics::path_ik::{PathIkConfig, solve_path};
use bilbo_kinematics::{JointLimits as IkLimits, forward};
use bilbo_trajectory::{DT, JointTrajectory, Joints};
use nalgebra::{Isometry3, Translation3, Vector3};

use super::checks::{check_inside, verify_arm};
use super::time_scaling::time_scaling;
use super::{ARMS, GripperFrames, MoveError, MoveSettings};
use crate::plan::rest_tolerance;

/// Largest accepted position error (m) of a refinement's last TCP position, per gripper.
pub const REFINEMENT_POSITION_TOLERANCE_M: f64 = 1e-4;

/// Largest accepted orientation change (rad) of a gripper over a refinement.
pub const REFINEMENT_ORIENTATION_TOLERANCE_RAD: f64 = 1e-4;

/// The path-IK settings for a quasi-static line: no limit or singularity avoidance (it would add
/// self-motion that a centimetre-scale move does not need and whose speed the step bound, not the
/// move, would set), a per-sample bound no larger than the arm's fastest joint allows, and the
/// start as the fallback's rest posture.
fn refinement_ik(limits: &JointLimits, start: &Joints) -> PathIkConfig {
    let max_step = limits.dq_max.iter().copied().fold(0.0, f64::max) * DT;
    let mut ik = PathIkConfig::new(max_step, *start);
    ik.limit_weight = 0.0;
    ik.singularity_weight = 0.0;
    ik
}

/// The paper's refinement: both grippers move along the world x axis, the left by `−delta/2`
/// and the right by `+delta/2` (so the gripper distance changes by `delta_distance_m`), each
/// keeping its orientation, from rest to rest on one timeline. The arms start at `start` (their
/// commanded configurations); `config` gives the frames, each arm's own limits (verification),
/// the planner envelopes (the IK's position box) and the rest band. A zero delta is one sample.
///
/// # Errors
/// [`MoveError::InvalidSetting`], [`MoveError::InvalidDelta`] (not finite or larger than
/// `max_refinement_delta_m`), [`MoveError::InvalidConfiguration`], [`MoveError::Frames`],
/// [`MoveError::Profile`], [`MoveError::TooSlow`], [`MoveError::Kinematics`] (a line out of reach,
/// or through a branch jump or a limit), [`MoveError::NotExecutable`],
/// [`MoveError::MissedTarget`].
pub fn plan_refinement_move(
    start: [Joints; 2],
    delta_distance_m: f64,
    settings: &MoveSettings,
    config: &BilboConfig,
) -> Result<[JointTrajectory; 2], MoveError> {
    settings.validate()?;
    let delta = delta_distance_m;
    if !delta.is_finite() {
        return Err(MoveError::InvalidDelta {
            delta_m: delta,
            reason: "is not a finite number".into(),
        });
    }
    if delta.abs() > settings.max_refinement_delta_m {
        return Err(MoveError::InvalidDelta {
            delta_m: delta,
            reason: format!(
                "is larger than max_refinement_delta_m = {} m",
                settings.max_refinement_delta_m
            ),
        });
    }
    let frames = GripperFrames::from_config(config)?;
    let (left, right) = config.arm_limits();
    let limits = [left, right];
    let (left_env, right_env) = config.planner_envelopes();
    let envelopes = [left_env, right_env];
    let rest = rest_tolerance(config);
    for arm in 0..2 {
        check_inside(ARMS[arm], "start", &start[arm], &limits[arm])?;
    }
    if delta == 0.0 {
        return Ok(start.map(|q| JointTrajectory::from_positions(vec![q])));
    }

    // Path parameter s ∈ [0, 1] over the line of length |delta| / 2, jerk-limited rest to rest.
    let length = 0.5 * delta.abs();
    let s: Vec<f64> = time_scaling(
        [
            settings.refinement_speed_m_s / length,
            settings.refinement_acceleration_m_s2 / length,
            settings.refinement_jerk_m_s3 / length,
        ],
        "refinement",
    )?
    .into_iter()
    .map(|(s, _, _)| s)
    .collect();

    let mut out: [JointTrajectory; 2] = Default::default();
    for arm in 0..2 {
        let name = ARMS[arm];
        let kin = |source| MoveError::Kinematics { arm: name, source };
        let world_from_base = frames.world_from_base[arm];
        // Left moves −x, right +x (world), by delta/2 each; expressed in the arm's base frame.
        let sign = if arm == 0 { -1.0 } else { 1.0 };
        let shift_world = Vector3::x() * (sign * 0.5 * delta);
        let shift_base = world_from_base.rotation.inverse() * shift_world;
        let start_pose = forward::tcp_pose(&start[arm], &frames.tool);
        let poses: Vec<Isometry3<f64>> = s[1..]
            .iter()
            .map(|&si| {
                Isometry3::from_parts(
                    Translation3::from(start_pose.translation.vector + shift_base * si),
                    start_pose.rotation,
                )
            })
            .collect();
        let env = &envelopes[arm];
        let ik_limits = IkLimits::new(env.q_min, env.q_max).map_err(kin)?;
        let solved = solve_path(
            &poses,
            &start[arm],
            &frames.tool,
            &ik_limits,
            &refinement_ik(&limits[arm], &start[arm]),
        )
        .map_err(kin)?;
        let mut positions = Vec::with_capacity(solved.joints.len() + 1);
        positions.push(start[arm]);
        positions.extend(solved.joints);
        let trajectory = JointTrajectory::from_positions(positions);
        verify_arm(
            "refinement",
            arm,
            &trajectory,
            &limits[arm],
            rest,
            &start[arm],
        )?;

        // FK of the last sample: the line's end, the start orientation.
        let end = forward::tcp_pose(&trajectory.positions[trajectory.len() - 1], &frames.tool);
        let target = start_pose.translation.vector + shift_base;
        let position_error_m = (end.translation.vector - target).norm();
        let orientation_error_rad = end.rotation.angle_to(&start_pose.rotation);
        if !(position_error_m <= REFINEMENT_POSITION_TOLERANCE_M
            && orientation_error_rad <= REFINEMENT_ORIENTATION_TOLERANCE_RAD)
        {
            return Err(MoveError::MissedTarget {
                arm: name,
                position_error_m,
                orientation_error_rad,
            });
        }
        out[arm] = trajectory;
    }
    Ok(out)
}
