//! The episode-events publisher: one sequence number for every event the daemon publishes,
//! whoever in it publishes.

use bilbo_control_core::StopReason;
use bilbo_shm_types::{ArmErrorFlags, BagMetricsMsg, EpisodeEvent, EpisodeStage, EventKind};
use iceoryx2::port::publisher::Publisher;
use iceoryx2::prelude::ipc;

use crate::messages;

/// The fault text of a stop of both arms: `stopping both arms: ` and [`reason_text`].
pub fn stop_text(reason: &StopReason) -> String {
    format!("stopping both arms: {}", reason_text(reason))
}

/// The supervisor's reason for a stop as the daemon words it everywhere (faults, status,
/// refusals), with an arm's error flags named as Franka names them
/// (libfranka's order, [`ArmErrorFlags`]) before the number, e.g. `left arm reports errors:
/// joint_velocity_violation, joint_motion_generator_velocity_limits_violation (flags 0x2008)`.
/// Flags no name covers are left to the number.
pub fn reason_text(reason: &StopReason) -> String {
    match reason {
        StopReason::ArmError { arm, flags } => match ArmErrorFlags::from_bits(*flags) {
            Some(named) if *flags != 0 => format!(
                "{arm} arm reports errors: {} (flags {flags:#x})",
                named.names().collect::<Vec<_>>().join(", ")
            ),
            _ => reason.to_string(),
        },
        _ => reason.to_string(),
    }
}

/// The reply to a `recover` command: what each arm reported when it was asked (`flags`, left
/// then right; bits as on the wire), named as in [`reason_text`]. An arm without an error is
/// asked too; it has nothing to recover and does nothing.
pub fn recover_text(flags: [u64; 2]) -> String {
    let arm = |name: &str, bits: u64| match ArmErrorFlags::from_bits(bits) {
        _ if bits == 0 => format!("the {name} arm reports no error (nothing to recover)"),
        Some(named) => format!(
            "the {name} arm reports {} (flags {bits:#x})",
            named.names().collect::<Vec<_>>().join(", ")
        ),
        None => format!("the {name} arm reports flags {bits:#x}"),
    };
    format!(
        "recovery asked of both arms: {}; {}",
        arm("left", flags[0]),
        arm("right", flags[1])
    )
}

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
            tracing::warn!("event not published: {e}");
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

#[cfg(test)]
mod tests {
    use super::*;
    use bilbo_control_core::ArmSide;

    #[test]
    fn an_arm_error_is_named_as_franka_names_it_and_keeps_its_flags() {
        let text = stop_text(&StopReason::ArmError {
            arm: ArmSide::Left,
            flags: 0x2008,
        });
        assert_eq!(
            text,
            "stopping both arms: left arm reports errors: joint_velocity_violation, \
             joint_motion_generator_velocity_limits_violation (flags 0x2008)"
        );
        let cc = ArmErrorFlags::from_bits(1 << 25).unwrap();
        let text = stop_text(&StopReason::ArmError {
            arm: ArmSide::Right,
            flags: cc.bits(),
        });
        assert!(
            text.contains("right arm reports errors: communication_constraints_violation"),
            "{text}"
        );
    }

    #[test]
    fn other_reasons_read_as_before() {
        let reason = StopReason::ArmError {
            arm: ArmSide::Left,
            flags: 0,
        };
        assert_eq!(stop_text(&reason), format!("stopping both arms: {reason}"));
    }

    #[test]
    fn a_recover_reply_names_each_arms_errors_or_says_it_has_none() {
        let t = recover_text([(1 << 25) | (1 << 3), 0]);
        assert_eq!(
            t,
            "recovery asked of both arms: the left arm reports joint_velocity_violation, \
             communication_constraints_violation (flags 0x2000008); the right arm reports no \
             error (nothing to recover)"
        );
    }

    #[test]
    fn a_refusal_for_a_latched_arm_error_names_it_too() {
        let reason = StopReason::ArmError {
            arm: ArmSide::Left,
            flags: 0x2008,
        };
        for text in [
            crate::error::ExecuteRefusal::Latched(reason).to_string(),
            crate::error::StartRefusal::Latched(reason).to_string(),
        ] {
            assert!(
                text.contains("(left arm reports errors: joint_velocity_violation"),
                "{text}"
            );
        }
    }
}
