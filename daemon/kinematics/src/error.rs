//! The one error type of the crate.
//!
//! Every variant names *what* went wrong, *where* (joint, path sample) and *why*, so that the
//! planner can pass it on to the operator unchanged. No function of this crate panics on input:
//! bad input comes back as one of these.

use nalgebra::Isometry3;

/// Why a kinematics request could not be answered.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum KinematicsError {
    /// A joint angle, a pose, a parameter or a configuration value is NaN or infinite.
    #[error("non-finite input: {what}{}", index_suffix(*.index))]
    NonFinite {
        /// Which input (e.g. "pose", "q7", "q_start", "max_joint_step").
        what: &'static str,
        /// The path sample, when the input is part of a path.
        index: Option<usize>,
    },

    /// A joint-limit table is unusable (non-finite, or `q_min >= q_max`).
    #[error("invalid joint limits for joint {}: q_min = {q_min}, q_max = {q_max} (need finite q_min < q_max)", joint + 1)]
    InvalidJointLimits {
        /// Zero-based joint index.
        joint: usize,
        /// The offending lower limit.
        q_min: f64,
        /// The offending upper limit.
        q_max: f64,
    },

    /// A configuration given as input (a start or reference configuration) lies outside the joint
    /// limits. Limits are inclusive (see [`crate::JointLimits`]).
    #[error("{what}: joint {} = {value} rad is outside [{q_min}, {q_max}]", joint + 1)]
    JointLimitViolation {
        /// Which input configuration (e.g. "q_start").
        what: &'static str,
        /// Zero-based joint index.
        joint: usize,
        /// The value.
        value: f64,
        /// Lower limit.
        q_min: f64,
        /// Upper limit.
        q_max: f64,
    },

    /// A tuning parameter is out of its meaningful range.
    #[error("invalid parameter {what} = {value}: {why}")]
    InvalidParameter {
        /// The parameter's name.
        what: &'static str,
        /// Its value.
        value: f64,
        /// What it has to be.
        why: &'static str,
    },

    /// The analytical solver has no solution with the requested q7 in the requested
    /// elbow/wrist/shoulder case (case-consistent IK).
    #[error("no solution in case {case} with q7 = {q7} rad ({reason})")]
    NoCaseConsistentSolution {
        /// The case that was asked for.
        case: crate::IkCase,
        /// The redundancy parameter.
        q7: f64,
        /// Whether the pose was out of reach for this q7 or the case's solution violated a limit.
        reason: &'static str,
    },

    /// Damped least squares did not reach the pose within its iteration budget.
    #[error(
        "damped least squares did not converge in {iterations} iterations: position error {position_error:.3e} m, orientation error {orientation_error:.3e} rad"
    )]
    DlsNotConverged {
        /// Iterations used.
        iterations: usize,
        /// Remaining position error (m).
        position_error: f64,
        /// Remaining orientation error (rad).
        orientation_error: f64,
    },

    /// A path sample whose pose neither the analytical solver (in the q7 search window) nor the
    /// damped-least-squares fallback could reach within the joint limits.
    #[error(
        "path sample {index}: pose unreachable within the joint limits (position ({x:.5}, {y:.5}, {z:.5}) m, quaternion (w {qw:.5}, x {qx:.5}, y {qy:.5}, z {qz:.5})); {detail}",
        x = .pose.translation.x, y = .pose.translation.y, z = .pose.translation.z,
        qw = .pose.rotation.w, qx = .pose.rotation.i, qy = .pose.rotation.j, qz = .pose.rotation.k
    )]
    Unreachable {
        /// The path sample.
        index: usize,
        /// The requested TCP pose in the base frame.
        pose: Isometry3<f64>,
        /// What the fallback reported (remaining error).
        detail: String,
    },

    /// Solutions exist for a path sample, but every one of them is further from the previous
    /// sample's configuration than the allowed per-sample step: taking it would be a jump between
    /// IK branches (or through a singularity), which the robot cannot follow.
    #[error(
        "path sample {index}: nearest solution jumps {size:.4} rad at joint {} (allowed {max_step:.4} rad per sample)",
        joint + 1
    )]
    BranchJump {
        /// The path sample.
        index: usize,
        /// Zero-based joint with the largest step.
        joint: usize,
        /// The largest absolute joint step of the best candidate (rad).
        size: f64,
        /// The configured threshold (rad).
        max_step: f64,
    },

    /// Every way along the path needs a joint faster than the bound at this sample: a jump
    /// between IK branches or through a singularity (the bound is in rad/s of demonstration
    /// time, so the same motion exported at another rate gives the same verdict).
    #[error(
        "path sample {index} (t = {time_s:.3} s): following the hand needs joint {} at {velocity:.2} rad/s, more than the {max_velocity:.2} rad/s a continuous arm motion may take (a jump between IK branches or through a singularity)",
        joint + 1
    )]
    TooFast {
        /// The path sample.
        index: usize,
        /// Its time from the path's start (s).
        time_s: f64,
        /// Zero-based joint with the largest speed.
        joint: usize,
        /// The speed the best candidate needs (rad/s).
        velocity: f64,
        /// The bound (rad/s).
        max_velocity: f64,
    },
}

fn index_suffix(index: Option<usize>) -> String {
    match index {
        Some(i) => format!(" (path sample {i})"),
        None => String::new(),
    }
}
