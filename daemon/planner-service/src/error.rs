//! Why a request was not planned, and which wire status says so.
//!
//! Every failure becomes a [`bilbo_shm_types::PlanReply::failed`] whose text is this error's
//! message: it names what was wrong, where and why (the field, the arm, the joint, the sample,
//! the number and the limit), never just "failed".

use bilbo_control_core::Rejection;
use bilbo_motion_planning::MoveError;
use bilbo_shm_types::{MAX_TRAJECTORY_SAMPLES, PlanStatus, WireError};
use bilbo_trajectory::Violation;

use crate::approach::ApproachError;

/// A request the planner could not turn into a verified motion.
#[derive(Debug, Clone, thiserror::Error)]
pub enum ServeError {
    /// The request failed the wire contract's validation.
    #[error("invalid request: {0}")]
    Invalid(#[from] WireError),
    /// The request names a bag the configuration does not know.
    #[error("invalid request: unknown bag {name:?} (known: {known})")]
    UnknownBag {
        /// The name asked for.
        name: String,
        /// The names the configuration knows.
        known: String,
    },
    /// A start pose the arm cannot be in.
    #[error(
        "invalid request: {field} joint {joint} = {value} rad is outside [{min}, {max}] of the \
         {arm} arm's limits `{robot}`"
    )]
    StartOutsideLimits {
        /// "start_left" / "start_right".
        field: &'static str,
        /// "left" / "right".
        arm: &'static str,
        /// 1-based joint.
        joint: usize,
        /// The value (rad).
        value: f64,
        /// The arm's lower position limit (rad).
        min: f64,
        /// The arm's upper position limit (rad).
        max: f64,
        /// The arm's limit profile.
        robot: String,
    },
    /// The method could not plan the fling (the planner's own error, as text: the same
    /// failure is kept and repeated for every later request of the method).
    #[error("the {method} fling could not be planned: {reason}")]
    Fling {
        /// The method's name.
        method: &'static str,
        /// The planner's error.
        reason: String,
        /// It planned, but the result failed the arm's own limits.
        not_executable: bool,
    },
    /// The approach to the fling's first sample could not be planned.
    #[error("approach to the fling's start: {0}")]
    Approach(#[from] ApproachError),
    /// The refinement move could not be planned.
    #[error("refinement step of {step_m:+} m: {source}")]
    Refinement {
        /// The requested change of the gripper distance (m).
        step_m: f64,
        /// What failed.
        source: MoveError,
    },
    /// The motion does not fit one trajectory sample.
    #[error(
        "the motion has {samples} samples ({:.3} s), more than the {MAX_TRAJECTORY_SAMPLES} a \
         trajectory may hold",
        samples.saturating_sub(1) as f64 * 1e-3
    )]
    TooLong {
        /// Its samples.
        samples: usize,
    },
    /// The motion is a single pose (a trajectory has a start and an end).
    #[error("the motion has {samples} sample(s); a trajectory needs at least 2")]
    TooShort {
        /// Its samples.
        samples: usize,
    },
    /// The two arms' halves of a motion differ in length (a planner bug, never sent).
    #[error("the left half has {left} samples but the right half {right}")]
    Unsynchronised {
        /// Left samples.
        left: usize,
        /// Right samples.
        right: usize,
    },
    /// The motion fails the FCI-exact verification for an arm's own limits.
    #[error("verification failed on the {arm} arm (`{robot}`): {violation}")]
    NotExecutable {
        /// "left" / "right".
        arm: &'static str,
        /// The arm's limit profile.
        robot: String,
        /// The first violation.
        violation: Violation,
    },
    /// The bimanual gate refused the motion for another reason (an arm's limit profile is
    /// unusable).
    #[error("the motion was refused: {0}")]
    Rejected(Rejection),
}

impl ServeError {
    /// The reply status of this failure.
    pub fn status(&self) -> PlanStatus {
        match self {
            ServeError::Invalid(_)
            | ServeError::UnknownBag { .. }
            | ServeError::StartOutsideLimits { .. } => PlanStatus::InvalidRequest,
            ServeError::Fling { not_executable, .. } => {
                if *not_executable {
                    PlanStatus::VerificationFailed
                } else {
                    PlanStatus::PlanningFailed
                }
            }
            ServeError::Approach(e) => e.status(),
            ServeError::Refinement { source, .. } => move_error_status(source),
            ServeError::TooLong { .. }
            | ServeError::TooShort { .. }
            | ServeError::Unsynchronised { .. } => PlanStatus::PlanningFailed,
            ServeError::NotExecutable { .. } | ServeError::Rejected(_) => {
                PlanStatus::VerificationFailed
            }
        }
    }
}

/// The reply status of a small move's failure: a wrong start or step is the request's fault, a
/// verification failure is one, everything else is planning.
pub fn move_error_status(e: &MoveError) -> PlanStatus {
    match e {
        MoveError::InvalidConfiguration { what: "start", .. } | MoveError::InvalidDelta { .. } => {
            PlanStatus::InvalidRequest
        }
        MoveError::NotExecutable { .. } => PlanStatus::VerificationFailed,
        _ => PlanStatus::PlanningFailed,
    }
}
