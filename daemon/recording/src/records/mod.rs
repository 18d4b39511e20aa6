//! What one message on each channel holds: serde mirrors of the wire types, and the recorder's
//! own records of decisions, outcomes, faults, plans and the episode.
//!
//! The mirrors store codes by name ([`crate::codes`]), non-finite floats as `null`
//! ([`crate::nullable`]), and only the meaningful part of fixed arrays (the used markers, the
//! text up to its length). Each mirror converts back to its wire type (`to_wire`), which is what
//! the round-trip tests check field by field. Reserved wire bytes are zero by contract and are
//! not recorded.

pub mod arm_state;
pub mod bag_metrics;
pub mod decision;
pub mod episode_info;
pub mod event;
pub mod fault;
pub mod markers;
pub mod plan;
pub mod setpoint;

pub use arm_state::ArmStateRecord;
pub use bag_metrics::BagMetricsRecord;
pub use decision::{Decision, Observation, Outcome, OutcomeResult};
pub use episode_info::{EpisodeInfo, Targets};
pub use event::EpisodeEventRecord;
pub use fault::Fault;
pub use markers::MarkerFrameRecord;
pub use plan::{ArmPeaks, PeakRatios, PlanRecord};
pub use setpoint::SetpointRecord;

/// A record that could not be turned back into its wire type: which field and why.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{record}.{field}: {reason}")]
pub struct ToWireError {
    /// The record type.
    pub record: &'static str,
    /// The field.
    pub field: &'static str,
    /// Why.
    pub reason: String,
}

impl ToWireError {
    pub(crate) fn new(
        record: &'static str,
        field: &'static str,
        reason: impl Into<String>,
    ) -> Self {
        ToWireError {
            record,
            field,
            reason: reason.into(),
        }
    }
}
