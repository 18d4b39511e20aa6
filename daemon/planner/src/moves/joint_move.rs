//! A synchronised, jerk-limited point-to-point move of both arms from rest to rest — what
//! brings the arms from where they are to the start of the fling.
//!
//! The 14 joints follow one straight line in joint space, `q(s) = start + s·(goal − start)`, and
//! the path parameter `s` gets one jerk-limited rest-to-rest profile whose velocity,
//! acceleration and jerk limits are the tightest over the moving joints of `limit / |Δq|`: both
//! arms start and stop on the same tick and every joint stays within its own limits. (A 14-DoF
//! rsruckig profile with `Synchronization::Phase` does the same in principle, but rsruckig
//! 3.0.1 silently falls back to time synchronisation — curved, unsynchronised paths — when the
//! joints are limited by different quantities.)
//!
//! **The FR3 velocity curves are not known to rsruckig.** The move therefore takes, per joint,
//! the smallest velocity the curve allows anywhere on the joint's segment between start and
//! goal (the curve decreases toward the limit the joint moves to, so that is its value at the
//! goal), times the configured fraction. The backward differences of a sampled jerk-limited
//! profile are averages of its continuous derivatives, so they stay within the profile's limits;
//! the verifier proves it for every move.

use bilbo_config::{JOINTS, JointLimits};
use bilbo_trajectory::{JointTrajectory, Joints, RestTolerance};

use super::checks::{check_inside, verify_arm};
use super::time_scaling::time_scaling;
use super::{ARMS, MoveError, MoveSettings};

/// The fastest a joint may move from `start` to `goal` under `limits` (box and FR3 curve) at any
/// point of the segment: the curve is tightest at the end of the segment nearest the limit the
/// joint moves toward, i.e. at the goal.
fn segment_velocity_limit(limits: &JointLimits, j: usize, start: f64, goal: f64) -> f64 {
    if goal >= start {
        limits
            .velocity_upper(j, goal)
            .min(limits.velocity_upper(j, start))
    } else {
        (-limits.velocity_lower(j, goal)).min(-limits.velocity_lower(j, start))
    }
}

/// A synchronised, jerk-limited, rest-to-rest move of both arms from `start` to `goal` on a
/// straight line in joint space (module docs), within `settings`' fractions of each arm's own
/// `limits` (the FR3 velocity curve included), sampled at 1 kHz and verified against those limits. Both trajectories have the same length; the first
/// sample is `start` and the last is `goal`, exactly. A move of zero length is one sample.
///
/// # Errors
/// [`MoveError::InvalidSetting`], [`MoveError::InvalidLimits`], [`MoveError::InvalidConfiguration`]
/// (non-finite or outside the arm's position limits), [`MoveError::VelocityCurveBlocks`],
/// [`MoveError::Profile`], [`MoveError::TooSlow`], [`MoveError::NotExecutable`].
pub fn plan_joint_move(
    start: [Joints; 2],
    goal: [Joints; 2],
    limits: [&JointLimits; 2],
    settings: &MoveSettings,
    rest: RestTolerance,
) -> Result<[JointTrajectory; 2], MoveError> {
    settings.validate()?;
    for arm in 0..2 {
        limits[arm]
            .check()
            .map_err(|reason| MoveError::InvalidLimits {
                arm: ARMS[arm],
                robot: limits[arm].name.clone(),
                reason,
            })?;
        check_inside(ARMS[arm], "start", &start[arm], limits[arm])?;
        check_inside(ARMS[arm], "goal", &goal[arm], limits[arm])?;
    }

    // One path parameter s ∈ [0, 1] for all 14 joints: q(s) = start + s·(goal − start). Its
    // limits are the tightest over the moving joints of each joint's limit / |displacement|.
    let mut s_limits = [f64::INFINITY; 3];
    for arm in 0..2 {
        let l = limits[arm];
        for j in 0..JOINTS {
            let (s, g) = (start[arm][j], goal[arm][j]);
            let span = (g - s).abs();
            if span == 0.0 {
                continue;
            }
            let allowed = segment_velocity_limit(l, j, s, g);
            if allowed <= 0.0 {
                return Err(MoveError::VelocityCurveBlocks {
                    arm: ARMS[arm],
                    joint: j + 1,
                    goal: g,
                    allowed,
                });
            }
            let joint = [
                settings.joint_velocity_fraction * allowed,
                settings.joint_acceleration_fraction * l.ddq_max[j],
                settings.joint_jerk_fraction * l.dddq_max[j],
            ];
            for (limit, joint_limit) in s_limits.iter_mut().zip(joint) {
                *limit = limit.min(joint_limit / span);
            }
        }
    }
    if s_limits[0].is_infinite() {
        // Nothing moves.
        return Ok(start.map(|q| JointTrajectory::from_positions(vec![q])));
    }
    let samples = time_scaling(s_limits, "joint move")?;
    let last = samples.len() - 1;
    let trajectories: [JointTrajectory; 2] = std::array::from_fn(|arm| {
        let (q0, q1) = (start[arm], goal[arm]);
        let along = |x: f64| -> Joints { std::array::from_fn(|j| (q1[j] - q0[j]) * x) };
        let mut positions: Vec<Joints> = samples
            .iter()
            .map(|&(s, _, _)| std::array::from_fn(|j| q0[j] + (q1[j] - q0[j]) * s))
            .collect();
        // The ends exactly: the arm holds `start` now, and the next trajectory starts at `goal`.
        positions[0] = q0;
        positions[last] = q1;
        let mut velocities: Vec<Joints> = samples.iter().map(|&(_, v, _)| along(v)).collect();
        let mut accelerations: Vec<Joints> = samples.iter().map(|&(_, _, a)| along(a)).collect();
        // Hold the goal for three more ticks: the sampled profile's last step can leave a
        // backward-difference acceleration right at the rest band's edge; held samples settle
        // it to exactly zero, so the move always ends at rest as FCI sees it.
        for _ in 0..3 {
            positions.push(q1);
            velocities.push([0.0; JOINTS]);
            accelerations.push([0.0; JOINTS]);
        }
        JointTrajectory {
            positions,
            velocities,
            accelerations,
        }
    });
    for arm in 0..2 {
        verify_arm(
            "joint move",
            arm,
            &trajectories[arm],
            limits[arm],
            rest,
            &start[arm],
        )?;
    }
    Ok(trajectories)
}
