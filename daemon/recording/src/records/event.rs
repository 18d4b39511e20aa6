//! `/episode/events`: what happened in the episode, in order — the control's published
//! [`EpisodeEvent`]s (actions, metrics, faults, the end), the logic's [`Decision`]s and the
//! [`Outcome`], all on one channel with one schema so a viewer shows them as one timeline.

use bilbo_shm_types::text::TEXT_CAPACITY;
use bilbo_shm_types::{BagMetricsMsg, EpisodeEvent, EpisodeStage, EventKind, Text, WIRE_VERSION};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use crate::codes::{code_of, name_of};
use crate::records::{BagMetricsRecord, Decision, Outcome, OutcomeResult, ToWireError};

/// One entry of the episode's timeline (log time = `t_ns`).
///
/// Written three ways: from a wire [`EpisodeEvent`] (then `decision` and `outcome` are `None`),
/// from a [`Decision`] (`kind` = `decision`, `decision` set) and from an [`Outcome`] (`kind` =
/// `episode_succeeded` / `_failed` / `_aborted`, `outcome` set).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct EpisodeEventRecord {
    /// When it happened (CLOCK_MONOTONIC, ns).
    pub t_ns: u64,
    /// The publisher's event counter (0 for entries that were not published on the wire).
    pub seq: u64,
    /// The episode.
    pub episode_id: u64,
    /// The action it belongs to (0-based).
    pub action_index: u32,
    /// An EventKind name (`action_started`, `decision`, `episode_succeeded`…).
    pub kind: String,
    /// `not_running`, `dynamic`, `refinement`.
    pub stage: String,
    /// Human-readable detail.
    pub text: String,
    /// The metrics snapshot, if the event carries one.
    pub metrics: Option<BagMetricsRecord>,
    /// The decision, for entries written from one.
    pub decision: Option<Decision>,
    /// The outcome, for the entry that ends the episode.
    pub outcome: Option<Outcome>,
}

impl From<&EpisodeEvent> for EpisodeEventRecord {
    fn from(e: &EpisodeEvent) -> Self {
        let len = (e.text.len as usize).min(TEXT_CAPACITY);
        EpisodeEventRecord {
            t_ns: e.t_ns,
            seq: e.seq,
            episode_id: e.episode_id,
            action_index: e.action_index,
            kind: name_of::<EventKind>(e.kind),
            stage: name_of::<EpisodeStage>(e.stage),
            // Invalid UTF-8 (a corrupt sample) is kept readable rather than dropped.
            text: String::from_utf8_lossy(&e.text.bytes[..len]).into_owned(),
            metrics: e.metrics().map(BagMetricsRecord::from),
            decision: None,
            outcome: None,
        }
    }
}

impl From<&Decision> for EpisodeEventRecord {
    fn from(d: &Decision) -> Self {
        EpisodeEventRecord {
            t_ns: d.t_ns,
            seq: 0,
            episode_id: d.episode_id,
            action_index: d.actions_done,
            kind: EventKind::Decision.name().to_string(),
            stage: d.stage.clone(),
            text: format!("{}: {}", d.action, d.reason),
            metrics: None,
            decision: Some(d.clone()),
            outcome: None,
        }
    }
}

impl From<&Outcome> for EpisodeEventRecord {
    fn from(o: &Outcome) -> Self {
        let kind = match o.result {
            OutcomeResult::Succeeded => EventKind::EpisodeSucceeded,
            OutcomeResult::Failed => EventKind::EpisodeFailed,
            OutcomeResult::Aborted => EventKind::EpisodeAborted,
        };
        EpisodeEventRecord {
            t_ns: o.t_ns,
            seq: 0,
            episode_id: o.episode_id,
            action_index: o.actions,
            kind: kind.name().to_string(),
            stage: EpisodeStage::NotRunning.name().to_string(),
            text: o.reason.clone(),
            metrics: None,
            decision: None,
            outcome: Some(o.clone()),
        }
    }
}

impl EpisodeEventRecord {
    /// The wire event again (for entries written from one; the text is cut to the wire's
    /// 256 bytes if a decision or outcome made it longer).
    pub fn to_wire(&self) -> Result<EpisodeEvent, ToWireError> {
        let e = |field| move |r| ToWireError::new("EpisodeEventRecord", field, r);
        let (metrics, has_metrics) = match &self.metrics {
            Some(m) => (m.to_wire()?, 1),
            None => (BagMetricsMsg::default(), 0),
        };
        Ok(EpisodeEvent {
            version: WIRE_VERSION,
            kind: code_of::<EventKind>(&self.kind).map_err(e("kind"))?,
            stage: code_of::<EpisodeStage>(&self.stage).map_err(e("stage"))?,
            has_metrics,
            reserved: 0,
            seq: self.seq,
            t_ns: self.t_ns,
            episode_id: self.episode_id,
            action_index: self.action_index,
            reserved2: [0; 4],
            metrics,
            text: Text::new_truncated(&self.text).0,
            reserved3: [0; 4],
        })
    }
}
