//! Why a demonstration could not be processed: which step, which hand, which sample.

/// The hand a problem concerns.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Hand {
    Left,
    Right,
}

impl std::fmt::Display for Hand {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Hand::Left => "left",
            Hand::Right => "right",
        })
    }
}

#[derive(Debug, thiserror::Error, PartialEq)]
pub enum DemonstrationError {
    #[error("invalid configuration: {field}: {reason}")]
    InvalidConfig { field: &'static str, reason: String },
    #[error("the recording is invalid: {reason}")]
    InvalidRecording { reason: String },
    #[error("the recording has no rigid body {name:?} (bodies: {available:?})")]
    MissingBody {
        name: String,
        available: Vec<String>,
    },
    #[error("rigid body {name:?} is not tracked at frame index {index} (fill or trim gaps first)")]
    IncompleteTrack { name: String, index: usize },
    #[error("{step} needs at least {needed} samples, got {found}")]
    TooFewSamples {
        step: &'static str,
        found: usize,
        needed: usize,
    },
    #[error("the two hands have different sample counts ({left} left, {right} right)")]
    LengthMismatch { left: usize, right: usize },
    #[error(
        "{hand} hand: the motion has no rotation (peak angular speed {peak_rad_s} rad/s), so it has no main rotation axis; disable the rotation filter"
    )]
    NoRotation { hand: Hand, peak_rad_s: f64 },
    #[error(
        "{hand} hand, sample {sample}: the rotation is a half-turn about an axis perpendicular to the main axis, so its part about the main axis is undefined"
    )]
    TwistUndefined { hand: Hand, sample: usize },
    #[error(
        "the hands never separate (maximum distance {max_m} m): the distance fraction is undefined"
    )]
    HandsCoincide { max_m: f64 },
    #[error(
        "{hand} hand: the scaling centre is {distance_m} m from the shoulder, outside the reach of {reach_m} m, so no amplitude scaling can bring the motion in reach; move the placement"
    )]
    CentreOutOfReach {
        hand: Hand,
        distance_m: f64,
        reach_m: f64,
    },
    #[error("a value is not finite: {what}")]
    NonFinite { what: String },
}
