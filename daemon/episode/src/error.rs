//! Why an episode could not be set up, and why an observation could not be decided on.

use serde::Serialize;

/// A configuration the episode cannot run with.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EpisodeError {
    /// A key of the `[episode]` section is out of its domain.
    #[error("episode.{key} = {value}: {reason}")]
    InvalidSetting {
        /// The key inside `[episode]`.
        key: &'static str,
        /// The rejected value, as written.
        value: String,
        /// What would be accepted.
        reason: &'static str,
    },
    /// The gripper-distance range (from the bag profile) is unusable.
    #[error("gripper-distance range [{min_m}, {max_m}] m: {reason}")]
    InvalidDistanceRange {
        /// Lower end (m).
        min_m: f64,
        /// Upper end (m).
        max_m: f64,
        /// What is wrong.
        reason: &'static str,
    },
}

/// An observation the episode refuses to decide on. Ending the episode with it (rather than
/// guessing) is the point: a NaN from a broken pipeline must not turn into a motion.
#[derive(Debug, Clone, PartialEq, Serialize, thiserror::Error)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum ObservationError {
    /// A value is NaN or infinite.
    #[error("{field} = {value} is not a finite number")]
    NotFinite {
        /// `area_ratio`, `volume_ratio`, `elongation` or `gripper_distance_m`.
        field: &'static str,
        /// The value.
        value: f64,
    },
    /// A metric is negative (areas, volumes and their ratios, and the elongation, are not).
    #[error("{field} = {value} is negative")]
    Negative {
        /// The metric.
        field: &'static str,
        /// The value.
        value: f64,
    },
    /// The grippers are not where a refinement may start from or continue: the arms did not end
    /// where the last step commanded, or the fling ends outside the bag's range.
    #[error(
        "gripper distance {distance_m} m is outside the refinement range [{min_m}, {max_m}] m \
         (tolerance {tolerance_m} m): a refinement does not start or continue from there"
    )]
    DistanceOutsideRange {
        /// The observed distance (m).
        distance_m: f64,
        /// Lower end of the range (m).
        min_m: f64,
        /// Upper end of the range (m).
        max_m: f64,
        /// `distance_tolerance_m`.
        tolerance_m: f64,
    },
}
