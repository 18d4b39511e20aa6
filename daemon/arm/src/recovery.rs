//! When an arm in error may be recovered (FCI `automaticErrorRecovery`) without anyone asking:
//! only for a new setpoint stream, and only when the error came from losing the old one.
//!
//! The rule: the last command before the fault must have been the controller's own
//! extrapolation of a missing packet (`lost_in_row > 0`: the writer died or froze), never a
//! setpoint the arm was sent — an arm stopped by a limit violation stays stopped until an
//! operator recovers it. And a stream may recover the arm at most once: a stream that has
//! already had a setpoint executed by the arm (while not in error) is the one that failed.
//! Recovery leaves the arm idle where it was last commanded; it then takes a motion only if its
//! first setpoint is exactly there (the start-pose check), which a restarted daemon's hold is
//! (it starts from the arm's reported `q_d`).
//!
//! Pure: the caller tells it which stream generation ([`crate::intake::SetpointIntake::generation`])
//! is running and what the arm did.

use crate::state::{ArmMode, ArmState};

/// Whether `state` is an error a lost stream caused.
pub fn lost_stream_error(state: &ArmState) -> bool {
    state.mode == ArmMode::Error && state.lost_in_row > 0
}

/// Which stream last had a setpoint executed (see the module docs).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct StreamRecovery {
    executed_generation: u64,
}

impl StreamRecovery {
    /// No stream executed yet.
    pub fn new() -> StreamRecovery {
        StreamRecovery::default()
    }

    /// A setpoint of stream `generation` was handed to the arm in `mode`.
    pub fn executed(&mut self, generation: u64, mode: ArmMode) {
        if mode != ArmMode::Error {
            self.executed_generation = generation;
        }
    }

    /// Whether to recover the arm now for stream `generation`; if so the stream counts as
    /// having used its recovery.
    pub fn recover_now(&mut self, generation: u64, state: &ArmState) -> bool {
        if generation > self.executed_generation && lost_stream_error(state) {
            self.executed_generation = generation;
            return true;
        }
        false
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::state::ErrorFlags;

    fn state(mode: ArmMode, lost_in_row: u32) -> ArmState {
        ArmState {
            mode,
            lost_in_row,
            errors: ErrorFlags::NONE,
            ..ArmState::at_rest(0, [0.0; 7])
        }
    }

    #[test]
    fn only_a_new_stream_recovers_an_arm_the_lost_stream_stopped_and_only_once() {
        let mut r = StreamRecovery::new();
        r.executed(1, ArmMode::Moving);
        let lost = state(ArmMode::Error, 20);
        assert!(!r.recover_now(1, &lost), "the stream that failed does not");
        assert!(r.recover_now(2, &lost), "a new one does");
        assert!(!r.recover_now(2, &lost), "once");
    }

    #[test]
    fn an_error_from_a_sent_setpoint_is_never_recovered_automatically() {
        let mut r = StreamRecovery::new();
        let violation = state(ArmMode::Error, 0);
        assert!(!r.recover_now(5, &violation));
        assert!(!r.recover_now(5, &state(ArmMode::Idle, 3)));
    }

    #[test]
    fn setpoints_handed_to_an_arm_in_error_do_not_use_up_the_streams_recovery() {
        let mut r = StreamRecovery::new();
        r.executed(3, ArmMode::Error);
        assert!(r.recover_now(3, &state(ArmMode::Error, 20)));
    }
}
