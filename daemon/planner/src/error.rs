//! Why a plan failed.

use bilbo_dmp::DmpError;
use bilbo_trajectory::Violation;

/// A plan that could not be produced or would not be executable.
#[derive(Debug, thiserror::Error)]
pub enum PlanError {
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
