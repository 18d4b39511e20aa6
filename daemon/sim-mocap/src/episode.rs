//! When the bag is replaced by a fresh one: at the start of every episode.
//!
//! bilbo-control publishes an [`EpisodeEvent`] of kind [`EventKind::EpisodeStarted`] on
//! `<prefix>/v1/events` when an episode starts. That event carries the episode's id, but not
//! its bag or initial state (only a free text; shm-types `episode.rs`), so the source keeps the
//! bag and state it was started with and re-seeds: episode N's bag is
//! [`crate::BagSetup::bag_for_episode`]`(N)`, seeded `--seed + N`. An operator who starts an
//! episode with another bag must restart the source with that `--bag`/`--state` (bilboctl does,
//! when it brings a stack up).
//!
//! The events service keeps a history, so a source that starts while episodes already ran
//! receives their EpisodeStarted events too, oldest first; each replaces the bag, and the last
//! one — the current or last episode — wins. A repeated delivery of the same event (same
//! episode id and stamp) does not replace the bag again, so an episode's flings are never lost
//! to a duplicate, while a restarted control that counts its episodes from 1 again still gets a
//! fresh bag (its events carry later stamps).

use bilbo_shm_types::{EpisodeEvent, EventKind, WireError};

/// An episode that started: its id and its event's stamp.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct EpisodeStart {
    /// The episode (≥ 1).
    pub episode_id: u64,
    /// When it started (CLOCK_MONOTONIC, ns).
    pub t_ns: u64,
}

/// What one event asks of the bag.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum EventDecision {
    /// A new episode started: replace the bag.
    Reset(EpisodeStart),
    /// Nothing for the bag (another kind of event, or the start already acted on).
    Ignore,
    /// The event failed validation (skipped).
    Invalid(WireError),
}

/// Decides on each event against the last start acted on.
#[derive(Debug, Clone, Default)]
pub struct EpisodeWatch {
    current: Option<EpisodeStart>,
}

impl EpisodeWatch {
    /// No episode seen yet.
    pub fn new() -> Self {
        EpisodeWatch::default()
    }

    /// The last episode start acted on.
    pub fn current(&self) -> Option<EpisodeStart> {
        self.current
    }

    /// One event from the events service (untrusted: validated first).
    pub fn decide(&mut self, event: &EpisodeEvent) -> EventDecision {
        if let Err(e) = event.validate() {
            return EventDecision::Invalid(e);
        }
        match event.kind() {
            Ok(EventKind::EpisodeStarted) => {}
            Ok(_) => return EventDecision::Ignore,
            Err(e) => return EventDecision::Invalid(e),
        }
        let start = EpisodeStart {
            episode_id: event.episode_id,
            t_ns: event.t_ns,
        };
        if self.current == Some(start) {
            return EventDecision::Ignore;
        }
        self.current = Some(start);
        EventDecision::Reset(start)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use bilbo_shm_types::{EpisodeStage, WIRE_VERSION};

    fn event(kind: EventKind, episode_id: u64, seq: u64, t_ns: u64) -> EpisodeEvent {
        EpisodeEvent {
            version: WIRE_VERSION,
            kind: kind.code(),
            stage: EpisodeStage::Dynamic.code(),
            seq,
            t_ns,
            episode_id,
            ..EpisodeEvent::default()
        }
    }

    #[test]
    fn each_new_episode_start_resets_the_bag_once() {
        let mut w = EpisodeWatch::new();
        let start = event(EventKind::EpisodeStarted, 3, 1, 100);
        start.validate().unwrap();
        let s3 = EpisodeStart {
            episode_id: 3,
            t_ns: 100,
        };
        assert_eq!(w.decide(&start), EventDecision::Reset(s3));
        assert_eq!(w.decide(&start), EventDecision::Ignore, "a duplicate");
        assert_eq!(
            w.decide(&event(EventKind::ActionStarted, 3, 2, 150)),
            EventDecision::Ignore
        );
        assert_eq!(
            w.decide(&event(EventKind::EpisodeStarted, 4, 9, 200)),
            EventDecision::Reset(EpisodeStart {
                episode_id: 4,
                t_ns: 200
            })
        );
        // A restarted control counts from 1 again: a new start, later stamp.
        assert!(matches!(
            w.decide(&event(EventKind::EpisodeStarted, 1, 1, 300)),
            EventDecision::Reset(_)
        ));
        assert_eq!(w.current().unwrap().episode_id, 1);
    }

    #[test]
    fn invalid_events_are_reported_and_change_nothing() {
        let mut w = EpisodeWatch::new();
        let mut bad = event(EventKind::EpisodeStarted, 3, 1, 100);
        bad.version = 99;
        assert!(matches!(w.decide(&bad), EventDecision::Invalid(_)));
        let mut kind = event(EventKind::EpisodeStarted, 3, 1, 100);
        kind.kind = 200;
        assert!(matches!(w.decide(&kind), EventDecision::Invalid(_)));
        // An episode start needs an episode (id ≥ 1).
        assert!(matches!(
            w.decide(&event(EventKind::EpisodeStarted, 0, 1, 100)),
            EventDecision::Invalid(_)
        ));
        assert_eq!(w.current(), None);
    }
}
