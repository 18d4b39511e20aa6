//! The episode-events publisher: one sequence number for every event the daemon publishes,
//! whoever in it publishes.

use bilbo_shm_types::{BagMetricsMsg, EpisodeEvent, EpisodeStage, EventKind};
use iceoryx2::port::publisher::Publisher;
use iceoryx2::prelude::ipc;

use crate::messages;

/// Where an event belongs: which episode, in which stage, after how many actions.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct EventContext {
    /// The episode (0: none).
    pub episode_id: u64,
    /// Its stage.
    pub stage: EpisodeStage,
    /// Actions decided so far.
    pub actions: u32,
}

impl EventContext {
    /// Outside any episode.
    pub const NONE: EventContext = EventContext {
        episode_id: 0,
        stage: EpisodeStage::NotRunning,
        actions: 0,
    };
}

/// The events service's publisher and its sequence.
pub struct EventSink {
    publisher: Publisher<ipc::Service, EpisodeEvent, ()>,
    seq: u64,
}

impl std::fmt::Debug for EventSink {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("EventSink").field("seq", &self.seq).finish()
    }
}

impl EventSink {
    /// Publishing on `publisher`, from sequence number 1.
    pub fn new(publisher: Publisher<ipc::Service, EpisodeEvent, ()>) -> EventSink {
        EventSink { publisher, seq: 0 }
    }

    /// Publishes one event and returns it (for the recording). A publisher error is logged: an
    /// event lost on the wire is still in the recording.
    pub fn publish(
        &mut self,
        kind: EventKind,
        context: EventContext,
        metrics: Option<&BagMetricsMsg>,
        message: &str,
        now_ns: u64,
    ) -> EpisodeEvent {
        self.seq += 1;
        let ev = messages::event(
            self.seq,
            now_ns,
            kind,
            context.stage,
            context.episode_id,
            context.actions,
            metrics,
            message,
        );
        if let Err(e) = self.publisher.send_copy(ev) {
            tracing::warn!("event not published: {e:?}");
        }
        ev
    }

    /// Lets late subscribers of the events' history get it.
    pub fn update_connections(&self) {
        let _ = iceoryx2::port::update_connections::UpdateConnections::update_connections(
            &self.publisher,
        );
    }
}
