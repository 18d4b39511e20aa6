//! The error type for input that cannot be turned into metrics at all.
//!
//! A bad *marker frame* (NaN, too few points, a flat cloud, ...) is not an error: it gets metrics
//! with undefined fields and status flags, because the perception process must keep publishing.
//! An error means the caller handed over something meaningless — a bag profile or configuration
//! that would make every frame's result wrong, or a frame time that runs backwards — and it names
//! what, where and why.

/// Invalid bag profile, configuration or frame time.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MetricsError {
    /// A bag profile field is out of its domain.
    #[error("bag profile `{bag}`: {field} = {value} is invalid: {reason}")]
    InvalidBag {
        /// The profile's name.
        bag: String,
        /// The offending field.
        field: &'static str,
        /// Its value, as written.
        value: String,
        /// Why it is rejected.
        reason: &'static str,
    },
    /// A configuration field is out of its domain.
    #[error("metrics config: {field} = {value} is invalid: {reason}")]
    InvalidConfig {
        /// The offending field, as a dotted path (`robust.height_split.low_quantile`).
        field: &'static str,
        /// Its value, as written.
        value: String,
        /// Why it is rejected.
        reason: &'static str,
    },
    /// A frame handed to the temporal aggregator has an unusable time stamp.
    #[error(
        "temporal aggregator: frame time {t_s} s is invalid: {reason} (previous frame at {previous_s:?} s)"
    )]
    InvalidFrameTime {
        /// The frame's time stamp in seconds.
        t_s: f64,
        /// The previous frame's time stamp, if any.
        previous_s: Option<f64>,
        /// Why it is rejected.
        reason: &'static str,
    },
}
