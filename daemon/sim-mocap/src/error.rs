//! What can go wrong when the simulated-bag mocap source is set up.

use bilbo_surrogate::SurrogateError;
use thiserror::Error;

/// The source cannot start: which setting, its value, and why.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum SimMocapError {
    /// No surrogate parameters exist for the bag.
    #[error(
        "bag {bag:?}: the surrogate bag has parameters only for the paper's bags A, B, C, D and E \
         (a user-defined bag has a metrics profile but no surrogate model)"
    )]
    UnknownBag {
        /// The name given.
        bag: String,
    },
    /// The surrogate rejected its parameters.
    #[error(transparent)]
    Surrogate(#[from] SurrogateError),
    /// The frame rate is unusable.
    #[error(
        "frame rate {rate_hz} Hz: must be a finite number from {min} to {max} Hz (the source \
         runs on a 1 kHz loop, so it cannot publish faster than that)",
        min = crate::frame_clock::MIN_RATE_HZ,
        max = crate::frame_clock::MAX_RATE_HZ
    )]
    FrameRate {
        /// The rate given (Hz).
        rate_hz: f64,
    },
    /// The bag's markers do not fit a marker frame.
    #[error(
        "bag {bag:?}: {markers} markers per frame (rim, inside-rim, bottom and an outlier) do \
         not fit a marker frame of {capacity}"
    )]
    TooManyMarkers {
        /// The bag.
        bag: String,
        /// The most markers one of its frames can carry.
        markers: usize,
        /// [`bilbo_shm_types::MAX_MARKERS`].
        capacity: usize,
    },
}
