//! Why a plan failed.

use bilbo_dmp::DmpError;
use bilbo_trajectory::Violation;

/// A plan that could not be produced or would not be executable.
#[derive(Debug, thiserror::Error)]
pub enum PlanError {
    /// The recording could not be read.
    #[error(transparent)]
    Mocap(#[from] bilbo_mocap::MocapError),
    /// The recording could not be processed into a hand path.
    #[error("demonstration: {0}")]
    Demonstration(#[from] bilbo_demonstration::DemonstrationError),
    /// The hand path cannot be followed by an arm.
    #[error("{arm} arm inverse kinematics: {source}")]
    Kinematics {
        /// "left" / "right".
        arm: &'static str,
        /// What failed, with the sample index and pose where it applies.
        source: bilbo_kinematics::KinematicsError,
    },
    /// The take leaves the arms' workspace and no fit brings it back.
    #[error(transparent)]
    NoFit(#[from] crate::workspace_fit::NoFit),
    /// The trajectory generator failed.
    #[error(transparent)]
    Dmp(#[from] DmpError),
    /// The generated trajectory fails the verifier for an arm's own robot limits.
    #[error("the {method} trajectory is not executable on the {arm} arm ({robot}): {violation}")]
    NotExecutable {
        /// Method name.
        method: &'static str,
        /// "left" / "right".
        arm: &'static str,
        /// Robot profile name.
        robot: String,
        /// The first violation.
        violation: Violation,
    },
}
