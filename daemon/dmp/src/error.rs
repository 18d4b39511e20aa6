//! Why a trajectory could not be generated.

use bilbo_trajectory::Violation;

/// A planning failure, always with the reason a user can act on.
#[derive(Debug, thiserror::Error)]
pub enum DmpError {
    /// The demonstration cannot be fitted.
    #[error("demonstration: {0}")]
    Demo(String),
    /// A joint's start and goal coincide while the forcing term is scaled by their difference.
    #[error(
        "joint {joint}: |g - y0| = {offset:.2e} rad is below {min:.1e} with goal-offset scaling \
         (its shape would be lost); use amplitude scaling"
    )]
    GoalTooClose {
        /// 1-based joint.
        joint: usize,
        /// |g − y0|.
        offset: f64,
        /// The configured minimum.
        min: f64,
    },
    /// The rollout did not come to rest in time.
    #[error("the rollout did not settle within {max_duration} s (last |y - g| = {error:.3e} rad)")]
    NotSettled {
        /// The cap (s).
        max_duration: f64,
        /// Remaining distance to the goal (rad).
        error: f64,
    },
    /// A limit that slowing down cannot fix (positions, or a search exhausted).
    #[error("{method}: {reason}; first violation: {violation}")]
    Unreachable {
        /// "tau-DMP", "TC-DMP", "Opt-DMP".
        method: &'static str,
        /// What was tried.
        reason: String,
        /// The violation that remained.
        violation: Violation,
    },
    /// The QP has no solution even after lengthening τ.
    #[error("Opt-DMP joint {joint}: infeasible up to tau = {tau:.3} s ({reason})")]
    Infeasible {
        /// 1-based joint.
        joint: usize,
        /// The longest τ tried (s).
        tau: f64,
        /// Solver detail.
        reason: String,
    },
    /// The solver failed for a reason other than infeasibility.
    #[error("Opt-DMP joint {joint}: solver {status} after {iterations} iterations")]
    Solver {
        /// 1-based joint.
        joint: usize,
        /// Clarabel's status.
        status: String,
        /// Iterations used.
        iterations: u32,
    },
    /// Constraint generation did not converge.
    #[error("Opt-DMP joint {joint}: {rounds} constraint-generation rounds without convergence")]
    NoConvergence {
        /// 1-based joint.
        joint: usize,
        /// Rounds used.
        rounds: usize,
    },
}
