//! Why a small move could not be planned: every error names the arm, the joint or the key,
//! and the number.

use bilbo_kinematics::KinematicsError;
use bilbo_trajectory::Violation;

use super::MAX_MOVE_DURATION_S;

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
