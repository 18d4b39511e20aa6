//! After a reconnect or a recovery: the robot takes a motion only from a setpoint at its own
//! commanded position.
//!
//! A robot the arm process has connected to again is idle at a pose of its own: a restarted
//! controller at its initial pose, one that lost the connection where its last motion ended.
//! So is a robot just recovered from a reflex, where the reflex stopped it.
//! The setpoint stream still carries the daemon's old hold (and the jitter buffer may hold
//! more of it). Started from there, the motion would be refused at its first command
//! (`joint_position_motion_generator_start_pose_invalid`), a reflex that needs a recovery.
//! So until a setpoint arrives that is exactly the robot's `q_d` — the daemon's new hold,
//! which it takes from the arm's reported commanded position once the arm is idle there
//! (`bilbo_control::rehold`) — every setpoint is passed over, and counted. Nothing reaches the
//! robot meanwhile: it stays idle, and an idle robot counts no lost packets.
//!
//! "Exactly" is within [`START_TOLERANCE`] (1e-9 rad) per joint, the tolerance of a plan's
//! start: the daemon's hold is the very `f64`s the arm reported, but a robot recovered from a
//! reflex may report a commanded position that moves by about 1e-20 rad from one state to the
//! next (franka-sim does), so the `q_d` of the cycle the hold arrives in is not always the one
//! the daemon held at.
//!
//! Pure and allocation-free: the caller passes the setpoint and the state of the cycle.

use bilbo_control_core::streamer::START_TOLERANCE;
use bilbo_trajectory::Joints;

use crate::state::{ArmMode, ArmState};

/// The guard (see the module docs).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct AwaitHold {
    awaiting: bool,
    passed_over: u64,
}

impl AwaitHold {
    /// Not awaiting: every setpoint passes.
    pub fn new() -> AwaitHold {
        AwaitHold::default()
    }

    /// The robot was connected to again, or recovered: await a setpoint at its commanded
    /// position.
    pub fn await_new_hold(&mut self) {
        self.awaiting = true;
    }

    /// Whether a setpoint at `q` may go to the robot, whose cycle opened with `state`. The
    /// first that may ends the wait.
    pub fn admit(&mut self, q: &Joints, state: &ArmState) -> bool {
        if !self.awaiting {
            return true;
        }
        let at_q_d = q
            .iter()
            .zip(&state.q_d)
            .all(|(a, b)| (a - b).abs() <= START_TOLERANCE);
        if state.mode == ArmMode::Idle && at_q_d {
            self.awaiting = false;
            return true;
        }
        self.passed_over += 1;
        false
    }

    /// Whether it still waits for the new hold.
    pub fn is_awaiting(&self) -> bool {
        self.awaiting
    }

    /// Setpoints passed over while waiting (over all reconnects).
    pub fn passed_over(&self) -> u64 {
        self.passed_over
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::state::ErrorFlags;

    const OLD: Joints = [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785];
    const NEW: Joints = [0.1, -0.7, 0.05, -2.3, 0.0, 1.6, 0.8];

    #[test]
    fn before_any_reconnect_everything_passes() {
        let mut g = AwaitHold::new();
        assert!(g.admit(&OLD, &ArmState::at_rest(0, NEW)));
        assert_eq!(g.passed_over(), 0);
    }

    #[test]
    fn after_a_reconnect_the_old_hold_is_passed_over_until_the_robots_own_pose_arrives() {
        let mut g = AwaitHold::new();
        g.await_new_hold();
        let idle = ArmState::at_rest(5, NEW);
        assert!(!g.admit(&OLD, &idle));
        assert!(!g.admit(&OLD, &idle));
        assert!(g.is_awaiting());
        // Off by more than the tolerance is not the robot's pose; within it is.
        let mut off = NEW;
        off[3] += 1e-6;
        assert!(!g.admit(&off, &idle));
        let mut near = NEW;
        near[0] += 1e-12;
        assert!(g.admit(&near, &idle));
        assert!(!g.is_awaiting());
        // Then the stream is the robot's to judge again.
        assert!(g.admit(&OLD, &idle));
        assert_eq!(g.passed_over(), 3);
    }

    #[test]
    fn a_robot_in_error_after_the_reconnect_takes_nothing_until_it_is_recovered() {
        let mut g = AwaitHold::new();
        g.await_new_hold();
        let mut reflex = ArmState::at_rest(5, NEW);
        reflex.mode = ArmMode::Error;
        reflex.errors = ErrorFlags::from_bits(1 << 25);
        assert!(!g.admit(&NEW, &reflex));
        assert!(g.admit(&NEW, &ArmState::at_rest(6, NEW)));
    }
}
