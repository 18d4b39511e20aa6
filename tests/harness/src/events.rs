//! The test's own subscriber to the control's episode events: every event kept in order, so a
//! test can wait for a step of the episode (the fling started, the episode ended) instead of
//! sleeping.

use bilbo_shm_types::open::{self, PubSubService};
use bilbo_shm_types::{EpisodeEvent, EpisodeStage, EventKind};
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::PortFactory;
use iceoryx2::prelude::ipc;

use crate::Stack;

/// Every valid event seen so far (invalid ones are counted: the control never sends one).
pub struct EventLog {
    _service: PubSubService<ipc::Service, EpisodeEvent>,
    subscriber: Subscriber<ipc::Service, EpisodeEvent, ()>,
    /// The events, in arrival order.
    pub events: Vec<EpisodeEvent>,
    /// Events that failed validation.
    pub invalid: u64,
}

impl std::fmt::Debug for EventLog {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("EventLog")
            .field("events", &self.events.len())
            .field("invalid", &self.invalid)
            .finish()
    }
}

/// An event's kind (events are validated on arrival, so the code is known).
pub fn kind(e: &EpisodeEvent) -> EventKind {
    EventKind::from_code(e.kind).expect("a validated event")
}

/// An event's stage.
pub fn stage(e: &EpisodeEvent) -> EpisodeStage {
    EpisodeStage::from_code(e.stage).expect("a validated event")
}

/// An event's text.
pub fn text(e: &EpisodeEvent) -> &str {
    e.text.as_str().unwrap_or("")
}

impl EventLog {
    /// Subscribes in the stack's domain (the control's history of 32 events arrives with the
    /// first poll after the control's next publish or connection update).
    pub fn new(stack: &Stack) -> EventLog {
        let service = open::events(stack.node(), &stack.names).expect("events service");
        let subscriber = service
            .subscriber_builder()
            .create()
            .expect("events subscriber");
        EventLog {
            _service: service,
            subscriber,
            events: Vec::new(),
            invalid: 0,
        }
    }

    /// Subscribers the events service has now (dead ones count until iceoryx2 reclaims them).
    pub fn subscribers(&self) -> usize {
        self._service.dynamic_config().number_of_subscribers()
    }

    /// Takes whatever arrived.
    pub fn poll(&mut self) {
        while let Some(sample) = self.subscriber.receive().expect("events receive") {
            let e = *sample.payload();
            if e.validate().is_ok() {
                // The history can repeat what was already seen (a reconnect): keep each once.
                if !self
                    .events
                    .iter()
                    .any(|x| x.seq == e.seq && x.t_ns == e.t_ns)
                {
                    self.events.push(e);
                }
            } else {
                self.invalid += 1;
            }
        }
    }

    /// The first event of `episode_id` matching `pred`, if it arrived.
    pub fn find(
        &mut self,
        episode_id: u64,
        mut pred: impl FnMut(&EpisodeEvent) -> bool,
    ) -> Option<EpisodeEvent> {
        self.poll();
        self.events
            .iter()
            .find(|e| e.episode_id == episode_id && pred(e))
            .copied()
    }

    /// The event that ended `episode_id`, if it arrived.
    pub fn end_of(&mut self, episode_id: u64) -> Option<EpisodeEvent> {
        self.find(episode_id, |e| {
            matches!(
                kind(e),
                EventKind::EpisodeSucceeded | EventKind::EpisodeFailed | EventKind::EpisodeAborted
            )
        })
    }

    /// Every fault event since the log was opened, as text.
    pub fn faults(&mut self) -> Vec<String> {
        self.poll();
        self.events
            .iter()
            .filter(|e| kind(e) == EventKind::Fault)
            .map(|e| text(e).to_owned())
            .collect()
    }

    /// The log as lines (for failure messages).
    pub fn describe(&self) -> String {
        self.events
            .iter()
            .map(|e| {
                format!(
                    "ep {} #{} {} [{}] {}",
                    e.episode_id,
                    e.action_index,
                    kind(e).name(),
                    stage(e).name(),
                    text(e)
                )
            })
            .collect::<Vec<_>>()
            .join("\n")
    }
}
