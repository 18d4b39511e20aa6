//! Why an experiment, or one of its episodes, could not run.

/// What went wrong.
#[derive(Debug, Clone, thiserror::Error)]
pub enum ExperimentError {
    /// The simulated stack could not be set up (bag, frames, perception configuration).
    #[error("set-up: {0}")]
    Setup(String),
    /// The episode logic refused its settings or the bag's distance range.
    #[error("episode: {0}")]
    Episode(String),
    /// The planner refused or failed a motion.
    #[error("planner: {0}")]
    Planner(String),
    /// `--repeats` out of its domain.
    #[error("repeats {0}: expected 1..={max}", max = crate::MAX_REPEATS)]
    Repeats(u32),
    /// Writing the results failed.
    #[error("{path}: {reason}")]
    Output {
        /// The file.
        path: String,
        /// Why.
        reason: String,
    },
}
