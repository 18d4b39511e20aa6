//! The small moves between and after flings, as real, verified 1 kHz trajectories of both arms.
//!
//! - [`plan_joint_move`]: a synchronised, jerk-limited point-to-point move of both arms from rest
//!   to rest — what brings the arms from where they are to the start of the fling. The 14 joints
//!   follow one straight line in joint space, `q(s) = start + s·(goal − start)`, and the path
//!   parameter `s` gets one jerk-limited rest-to-rest profile (rsruckig, 1 DoF) whose velocity,
//!   acceleration and jerk limits are the tightest over the moving joints of `limit / |Δq|`: both
//!   arms start and stop on the same tick and every joint stays within its own limits. (A 14-DoF
//!   rsruckig profile with `Synchronization::Phase` does the same in principle, but rsruckig
//!   3.0.1 silently falls back to time synchronisation — curved, unsynchronised paths — when the
//!   joints are limited by different quantities; the property test found it.) The profile's
//!   duration is discretised to whole milliseconds, so the last sample is the goal exactly (the
//!   next trajectory's start-pose check needs that).
//! - [`plan_refinement_move`]: the paper's quasi-static refinement (§IV-C, §III-C): each gripper
//!   moves half the distance change along the world x axis (the axis joining the two robot
//!   bases), in opposite directions, orientation kept, on a straight Cartesian line. The path
//!   parameter gets the same kind of jerk-limited rest-to-rest time scaling, at Cartesian speed /
//!   acceleration / jerk limits over the line's length; the line is sampled at 1 kHz and solved
//!   by path IK per arm, both arms on one timeline.
//! - [`gripper_distance_m`] / [`GripperFrames::distance_m`]: the distance between the two TCPs
//!   along world x, from FK and the base frames of the configuration.
//!
//! Every result is verified with [`bilbo_trajectory::verify()`] against each arm's own limits (the
//! FR3 position-dependent velocity curves included) and its start; a refinement is also checked
//! by FK of its last sample. A failure is a [`MoveError`] naming the arm, the joint and the
//! number — never a trajectory that was not checked.
//!
//! **The FR3 velocity curves are not known to rsruckig.** The joint move therefore takes, per
//! joint, the smallest velocity the curve allows anywhere on the joint's segment between start and
//! goal (the curve decreases toward the limit the joint moves to, so that is its value at the
//! goal), times the configured fraction. The backward differences of a sampled jerk-limited
//! profile are averages of its continuous derivatives, so they stay within the profile's limits;
//! the verifier proves it for every move.

use bilbo_config::{BilboConfig, JOINTS, JointLimits};
use bilbo_kinematics::path_ik::{PathIkConfig, solve_path};
use bilbo_kinematics::{JointLimits as IkLimits, KinematicsError, Tool, forward};
use bilbo_trajectory::{DT, JointTrajectory, Joints, RestTolerance, Violation, verify};
use nalgebra::{Isometry3, Translation3, Vector3};
use rsruckig::prelude::{
    ControlInterface, DataArrayOrVec, DurationDiscretization, InputParameter, Ruckig,
    ThrowErrorHandler, Trajectory,
};
use serde::{Deserialize, Serialize};

use crate::plan::rest_tolerance;

/// The arms' names, in the order of every `[_; 2]` in this module.
pub const ARMS: [&str; 2] = ["left", "right"];

/// Largest accepted position error (m) of a refinement's last TCP position, per gripper.
pub const REFINEMENT_POSITION_TOLERANCE_M: f64 = 1e-4;

/// Largest accepted orientation change (rad) of a gripper over a refinement.
pub const REFINEMENT_ORIENTATION_TOLERANCE_RAD: f64 = 1e-4;

/// The longest move accepted (s): a guard against absurd settings (a 1 µm/s refinement speed).
pub const MAX_MOVE_DURATION_S: f64 = 120.0;

/// How the small moves are timed (a `[planner.moves]`-style section; every key has a default).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MoveSettings {
    /// Joint move: fraction of each arm's own velocity limit (box and FR3 curve), in (0, 1).
    pub joint_velocity_fraction: f64,
    /// Joint move: fraction of each arm's own acceleration limit, in (0, 1).
    pub joint_acceleration_fraction: f64,
    /// Joint move: fraction of each arm's own jerk limit, in (0, 1).
    pub joint_jerk_fraction: f64,
    /// Refinement: top speed of each TCP along its line (m/s).
    pub refinement_speed_m_s: f64,
    /// Refinement: top acceleration along the line (m/s²).
    pub refinement_acceleration_m_s2: f64,
    /// Refinement: top jerk along the line (m/s³).
    pub refinement_jerk_m_s3: f64,
    /// Refinement: the largest |change of the gripper distance| one move may make (m).
    pub max_refinement_delta_m: f64,
}

impl Default for MoveSettings {
    fn default() -> Self {
        MoveSettings {
            // A calm repositioning move, well inside the limits the fling uses.
            joint_velocity_fraction: 0.3,
            joint_acceleration_fraction: 0.2,
            joint_jerk_fraction: 0.05,
            // Quasi-static: a 1 cm distance step (5 mm per gripper) takes about half a second.
            refinement_speed_m_s: 0.02,
            refinement_acceleration_m_s2: 0.1,
            refinement_jerk_m_s3: 1.0,
            max_refinement_delta_m: 0.1,
        }
    }
}

impl MoveSettings {
    /// Checks every key's domain.
    pub fn validate(&self) -> Result<(), MoveError> {
        for (key, value) in [
            ("joint_velocity_fraction", self.joint_velocity_fraction),
            (
                "joint_acceleration_fraction",
                self.joint_acceleration_fraction,
            ),
            ("joint_jerk_fraction", self.joint_jerk_fraction),
        ] {
            if !(value.is_finite() && value > 0.0 && value < 1.0) {
                return Err(MoveError::InvalidSetting {
                    key,
                    value,
                    reason: "must be a fraction in (0, 1): the verifier needs the margin",
                });
            }
        }
        for (key, value, max) in [
            ("refinement_speed_m_s", self.refinement_speed_m_s, 0.5),
            (
                "refinement_acceleration_m_s2",
                self.refinement_acceleration_m_s2,
                5.0,
            ),
            ("refinement_jerk_m_s3", self.refinement_jerk_m_s3, 100.0),
            ("max_refinement_delta_m", self.max_refinement_delta_m, 0.5),
        ] {
            if !(value.is_finite() && value > 0.0 && value <= max) {
                return Err(MoveError::InvalidSetting {
                    key,
                    value,
                    reason: "must be positive and small (refinement moves are quasi-static: \
                             speed <= 0.5 m/s, acceleration <= 5 m/s^2, jerk <= 100 m/s^3, \
                             delta <= 0.5 m)",
                });
            }
        }
        Ok(())
    }
}

/// Why a small move could not be planned.
#[derive(Debug, Clone, thiserror::Error)]
pub enum MoveError {
    /// A [`MoveSettings`] key is out of its domain.
    #[error("moves.{key} = {value}: {reason}")]
    InvalidSetting {
        /// The key.
        key: &'static str,
        /// The value.
        value: f64,
        /// What is accepted.
        reason: &'static str,
    },
    /// A joint limit profile is unusable.
    #[error("{arm} arm limits `{robot}`: {reason}")]
    InvalidLimits {
        /// "left" / "right".
        arm: &'static str,
        /// Profile name.
        robot: String,
        /// What is wrong.
        reason: String,
    },
    /// A start or goal configuration is not finite or outside the arm's position limits.
    #[error("{arm} arm {what}: joint {joint} = {value} rad {reason}")]
    InvalidConfiguration {
        /// "left" / "right".
        arm: &'static str,
        /// "start" / "goal".
        what: &'static str,
        /// 1-based joint.
        joint: usize,
        /// The value.
        value: f64,
        /// Why it is refused.
        reason: String,
    },
    /// The FR3 position-dependent velocity curve allows no motion toward the goal.
    #[error(
        "{arm} arm joint {joint}: the velocity curve allows {allowed} rad/s at the goal \
         {goal} rad, so the joint cannot move there"
    )]
    VelocityCurveBlocks {
        /// "left" / "right".
        arm: &'static str,
        /// 1-based joint.
        joint: usize,
        /// The goal position (rad).
        goal: f64,
        /// The velocity the curve allows there (rad/s).
        allowed: f64,
    },
    /// The refinement's distance change is unusable.
    #[error("refinement delta {delta_m} m: {reason}")]
    InvalidDelta {
        /// The requested change (m).
        delta_m: f64,
        /// Why.
        reason: String,
    },
    /// The configuration's frames could not be resolved.
    #[error("frames: {0}")]
    Frames(String),
    /// rsruckig found no profile.
    #[error("{what}: the jerk-limited profile could not be computed: {message}")]
    Profile {
        /// "joint move" / "refinement time scaling".
        what: &'static str,
        /// rsruckig's message.
        message: String,
    },
    /// The profile would take longer than [`MAX_MOVE_DURATION_S`].
    #[error("{what} would take {duration_s:.1} s (more than {MAX_MOVE_DURATION_S} s)")]
    TooSlow {
        /// "joint move" / "refinement".
        what: &'static str,
        /// The duration (s).
        duration_s: f64,
    },
    /// A gripper's Cartesian line cannot be followed (out of reach, a branch jump, a limit).
    #[error("{arm} arm refinement path: {source}")]
    Kinematics {
        /// "left" / "right".
        arm: &'static str,
        /// What failed, with the sample index and pose.
        source: KinematicsError,
    },
    /// The trajectory fails the verifier for the arm's own limits.
    #[error("the {what} is not executable on the {arm} arm ({robot}): {violation}")]
    NotExecutable {
        /// "joint move" / "refinement".
        what: &'static str,
        /// "left" / "right".
        arm: &'static str,
        /// Profile name.
        robot: String,
        /// The first violation.
        violation: Violation,
    },
    /// FK of the refinement's last sample is not where the line ends.
    #[error(
        "{arm} arm refinement ends {position_error_m:.2e} m from its target and turned \
         {orientation_error_rad:.2e} rad"
    )]
    MissedTarget {
        /// "left" / "right".
        arm: &'static str,
        /// Distance between FK of the last sample and the line's end (m).
        position_error_m: f64,
        /// Rotation between FK of the last sample and the start orientation (rad).
        orientation_error_rad: f64,
    },
}

/// The base frames of both arms in the world and the tool: what turns joint angles into TCP
/// positions in the shared world frame. Built once from the configuration; the distance then
/// costs two FKs and allocates nothing.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GripperFrames {
    /// World ← base, per arm.
    pub world_from_base: [Isometry3<f64>; 2],
    /// The gripper (TCP) mounted on both arms.
    pub tool: Tool,
}

impl GripperFrames {
    /// The frames of `config` (`demonstration.frames`) with the Franka Hand's TCP, the frame the
    /// planner's IK uses for the demonstration too.
    pub fn from_config(config: &BilboConfig) -> Result<Self, MoveError> {
        let frames = config
            .demonstration
            .frames
            .resolve()
            .map_err(|e| MoveError::Frames(e.to_string()))?;
        Ok(GripperFrames {
            world_from_base: [frames.world_from_left_base, frames.world_from_right_base],
            tool: Tool::franka_hand(),
        })
    }

    /// The TCP pose of arm `arm` (0 left, 1 right) in the world. NaN joints give NaN.
    pub fn tcp_in_world(&self, arm: usize, q: &Joints) -> Isometry3<f64> {
        self.world_from_base[arm.min(1)] * forward::tcp_pose(q, &self.tool)
    }

    /// The gripper distance along world x: `x_right − x_left` of the TCPs (m), positive in the
    /// set-up where the right arm's gripper is on the +x side. Refinement moves change it by
    /// their `delta`. NaN joints give NaN.
    pub fn distance_m(&self, q_left: &Joints, q_right: &Joints) -> f64 {
        self.tcp_in_world(1, q_right).translation.x - self.tcp_in_world(0, q_left).translation.x
    }
}

/// The gripper distance along world x of `config`'s set-up (see [`GripperFrames::distance_m`]).
///
/// # Errors
/// [`MoveError::Frames`] for unusable frames; [`MoveError::InvalidConfiguration`] for a
/// non-finite joint.
pub fn gripper_distance_m(
    q_left: &Joints,
    q_right: &Joints,
    config: &BilboConfig,
) -> Result<f64, MoveError> {
    for (arm, q) in ARMS.iter().zip([q_left, q_right]) {
        check_finite(arm, "configuration", q)?;
    }
    Ok(GripperFrames::from_config(config)?.distance_m(q_left, q_right))
}

fn check_finite(arm: &'static str, what: &'static str, q: &Joints) -> Result<(), MoveError> {
    match q.iter().position(|v| !v.is_finite()) {
        Some(j) => Err(MoveError::InvalidConfiguration {
            arm,
            what,
            joint: j + 1,
            value: q[j],
            reason: "is not a finite number".into(),
        }),
        None => Ok(()),
    }
}

fn check_inside(
    arm: &'static str,
    what: &'static str,
    q: &Joints,
    limits: &JointLimits,
) -> Result<(), MoveError> {
    check_finite(arm, what, q)?;
    for j in 0..JOINTS {
        if q[j] < limits.q_min[j] || q[j] > limits.q_max[j] {
            return Err(MoveError::InvalidConfiguration {
                arm,
                what,
                joint: j + 1,
                value: q[j],
                reason: format!(
                    "is outside [{}, {}] of `{}`",
                    limits.q_min[j], limits.q_max[j], limits.name
                ),
            });
        }
    }
    Ok(())
}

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

/// A jerk-limited rest-to-rest profile of a path parameter from 0 to 1 under `[velocity,
/// acceleration, jerk]` limits (per unit of the parameter), its duration a whole number of
/// milliseconds, sampled every millisecond as (s, ds/dt, d²s/dt²); the last sample is exactly 1.
fn time_scaling(limits: [f64; 3], what: &'static str) -> Result<Vec<(f64, f64, f64)>, MoveError> {
    let mut input = InputParameter::<1>::new(None);
    input.control_interface = ControlInterface::Position;
    input.duration_discretization = DurationDiscretization::Discrete;
    input.current_position = DataArrayOrVec::Stack([0.0]);
    input.current_velocity = DataArrayOrVec::Stack([0.0]);
    input.current_acceleration = DataArrayOrVec::Stack([0.0]);
    input.target_position = DataArrayOrVec::Stack([1.0]);
    input.target_velocity = DataArrayOrVec::Stack([0.0]);
    input.target_acceleration = DataArrayOrVec::Stack([0.0]);
    input.max_velocity = DataArrayOrVec::Stack([limits[0]]);
    input.max_acceleration = DataArrayOrVec::Stack([limits[1]]);
    input.max_jerk = DataArrayOrVec::Stack([limits[2]]);
    let mut otg = Ruckig::<1, ThrowErrorHandler>::new(None, DT);
    let mut profile = Trajectory::<1>::new(None);
    otg.calculate(&input, &mut profile)
        .map_err(|e| MoveError::Profile {
            what,
            message: e.to_string(),
        })?;
    let duration_s = profile.get_duration();
    if !(duration_s.is_finite() && duration_s <= MAX_MOVE_DURATION_S) {
        return Err(MoveError::TooSlow { what, duration_s });
    }
    let ticks = (duration_s / DT).round() as usize;
    let mut p = DataArrayOrVec::Stack([0.0]);
    let mut v = DataArrayOrVec::Stack([0.0]);
    let mut a = DataArrayOrVec::Stack([0.0]);
    let mut out: Vec<(f64, f64, f64)> = (0..=ticks)
        .map(|k| {
            profile.at_time(
                k as f64 * DT,
                &mut Some(&mut p),
                &mut Some(&mut v),
                &mut Some(&mut a),
                &mut None,
                &mut None,
            );
            (p[0], v[0], a[0])
        })
        .collect();
    if let Some(end) = out.last_mut() {
        *end = (1.0, 0.0, 0.0);
    }
    Ok(out)
}

fn verify_arm(
    what: &'static str,
    arm: usize,
    trajectory: &JointTrajectory,
    limits: &JointLimits,
    rest: RestTolerance,
    start: &Joints,
) -> Result<(), MoveError> {
    let verdict = verify(&trajectory.positions, limits, rest, Some(start));
    match verdict.first_violation {
        Some(violation) => Err(MoveError::NotExecutable {
            what,
            arm: ARMS[arm],
            robot: limits.name.clone(),
            violation,
        }),
        None => Ok(()),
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
