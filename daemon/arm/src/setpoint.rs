//! One 1 kHz setpoint as the arm process hands it to its driver: the sample of the wire's
//! `JointSetpoint` (which carries a history besides) that a robot cycle commands. One setpoint
//! type per layer: `CheckedSetpoint` in the control's streamer, `JointSetpoint` on the wire,
//! `DriverSetpoint` here.

use bilbo_trajectory::Joints;

/// One commanded sample of a joint trajectory.
///
/// Only `q` is commanded: FCI's joint-position motion generator takes positions and derives
/// velocity, acceleration and jerk itself by backward differences (`docs/fci.md`, "The
/// controller's check"). `dq` and `t_ns` travel with the sample so the arm process can record it and watch the setpoint's age;
/// the drivers do not use them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DriverSetpoint {
    /// Sequence number, one per control tick; a repeated `seq` is not a new setpoint
    /// (`docs/shared-memory.md`, "Setpoints").
    pub seq: u64,
    /// When the control daemon produced it (its CLOCK_MONOTONIC, nanoseconds).
    pub t_ns: u64,
    /// Commanded joint positions (rad).
    pub q: Joints,
    /// The trajectory's joint velocities at this sample (rad/s), for recording.
    pub dq: Joints,
}

impl DriverSetpoint {
    /// A setpoint that holds `q` (zero velocity).
    pub fn hold(seq: u64, t_ns: u64, q: Joints) -> DriverSetpoint {
        DriverSetpoint {
            seq,
            t_ns,
            q,
            dq: [0.0; bilbo_config::JOINTS],
        }
    }
}

/// Keeps the last consumed `seq` so that a repeated or older setpoint handed to a driver counts
/// as "no new setpoint" rather than as a fresh command (a fresh command with the same `q` would
/// read as a velocity step to the robot). Shared by both backends so they treat it alike.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct SeqGate {
    last: Option<u64>,
}

impl SeqGate {
    /// A gate that has seen nothing.
    pub fn new() -> SeqGate {
        SeqGate { last: None }
    }

    /// The last consumed sequence number.
    pub fn last(&self) -> Option<u64> {
        self.last
    }

    /// `Some(setpoint)` when it is newer than everything consumed so far (and marks it
    /// consumed), `None` when it is a repeat or older.
    pub fn admit<'s>(
        &mut self,
        setpoint: Option<&'s DriverSetpoint>,
    ) -> Option<&'s DriverSetpoint> {
        let sp = setpoint?;
        match self.last {
            Some(last) if sp.seq <= last => None,
            _ => {
                self.last = Some(sp.seq);
                Some(sp)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gate_admits_only_newer_seqs() {
        let mut g = SeqGate::new();
        let a = DriverSetpoint::hold(5, 0, [0.0; 7]);
        let b = DriverSetpoint::hold(6, 0, [0.0; 7]);
        assert!(g.admit(Some(&a)).is_some());
        assert!(g.admit(Some(&a)).is_none(), "repeat");
        assert!(g.admit(None).is_none());
        assert!(g.admit(Some(&b)).is_some());
        assert!(g.admit(Some(&a)).is_none(), "older");
        assert_eq!(g.last(), Some(6));
    }
}
