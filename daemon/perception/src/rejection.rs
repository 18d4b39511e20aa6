//! Why a marker frame is not turned into metrics.
//!
//! A rejected frame is dropped and counted, never published: a NaN on the wire or a frame that
//! goes back in time means that something upstream broke, and metrics computed from it would
//! look just as trustworthy as good ones to the controller.

use bilbo_metrics::MetricsError;
use bilbo_shm_types::WireError;

/// Why [`crate::Perception::process`] rejected a frame.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Rejection {
    /// `count` exceeds the frame's capacity.
    #[error("frame {frame_number}: {count} markers, at most {capacity} fit a frame")]
    TooManyMarkers {
        /// The frame.
        frame_number: u64,
        /// The claimed marker count.
        count: u32,
        /// [`bilbo_shm_types::MAX_MARKERS`].
        capacity: usize,
    },
    /// A used coordinate is NaN or infinite.
    #[error("frame {frame_number}: marker {marker} has a non-finite coordinate {value}")]
    NonFinite {
        /// The frame.
        frame_number: u64,
        /// Index of the marker.
        marker: usize,
        /// The coordinate.
        value: f64,
    },
    /// A used coordinate is beyond [`bilbo_shm_types::bounds::MAX_ABS_MARKER_M`].
    #[error("frame {frame_number}: marker {marker} coordinate {value} m is beyond ±{limit_m} m")]
    AbsurdCoordinate {
        /// The frame.
        frame_number: u64,
        /// Index of the marker.
        marker: usize,
        /// The coordinate (m).
        value: f64,
        /// The bound (m).
        limit_m: f64,
    },
    /// The frame number is not above the last accepted one.
    #[error("frame {frame_number} arrived after frame {last_accepted} (out of order or repeated)")]
    OutOfOrder {
        /// The frame.
        frame_number: u64,
        /// The last accepted frame.
        last_accepted: u64,
    },
    /// The time stamp is not after the last accepted frame's (a source clock that went back,
    /// or a replayed file with repeated times): a settled request selects frames by time, so
    /// the order of time stamps must hold as well as that of frame numbers.
    #[error(
        "frame {frame_number}: time stamp {t_ns} ns is not after the last accepted frame's {last_t_ns} ns"
    )]
    TimeNotIncreasing {
        /// The frame.
        frame_number: u64,
        /// Its time stamp (ns).
        t_ns: u64,
        /// The last accepted frame's time stamp (ns).
        last_t_ns: u64,
    },
    /// Another wire-level defect (version, source code, reserved bytes).
    #[error("frame {frame_number}: {error}")]
    Malformed {
        /// The frame.
        frame_number: u64,
        /// What the wire validation found.
        error: WireError,
    },
    /// The metrics pipeline refused (cannot happen with the bag and configuration checked by
    /// [`crate::Perception::new`]; kept so that it would be reported, not unwrapped).
    #[error("frame {frame_number}: metrics: {error}")]
    Metrics {
        /// The frame.
        frame_number: u64,
        /// The pipeline's error.
        error: MetricsError,
    },
    /// The computed message fails its own wire validation (e.g. a volume beyond the bound).
    #[error("frame {frame_number}: the computed metrics are not a valid message: {error}")]
    InvalidMetrics {
        /// The frame.
        frame_number: u64,
        /// What the wire validation found.
        error: WireError,
    },
}
