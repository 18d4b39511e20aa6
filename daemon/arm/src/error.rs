//! Errors of the arm drivers: bad configuration, bad input, and a robot that cannot be reached.
//!
//! A limit violation is *not* an error here: it is what the arm reports in its state
//! ([`crate::ArmMode::Error`] with a [`crate::Fault`]), exactly as a real Franka reports a reflex.

use thiserror::Error;

/// Why an arm driver refused to be built or to act.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ArmError {
    /// A configuration number that cannot work.
    #[error("arm config: {what} = {value} is invalid: {why}")]
    InvalidConfig {
        /// The field.
        what: &'static str,
        /// Its value.
        value: f64,
        /// What it must be.
        why: &'static str,
    },
    /// The limit profile itself is unusable.
    #[error("arm limits '{name}': {reason}")]
    InvalidLimits {
        /// The profile's name.
        name: String,
        /// What is wrong with it.
        reason: String,
    },
    /// The pose a simulated arm is asked to start in is not a pose the robot can be in.
    #[error(
        "initial pose: joint {joint} = {value} rad is outside [{min}, {max}] of the '{limits}' limits"
    )]
    InvalidInitialPose {
        /// 1-based joint.
        joint: usize,
        /// The value.
        value: f64,
        /// Lower limit.
        min: f64,
        /// Upper limit.
        max: f64,
        /// Limit profile name.
        limits: String,
    },
    /// A jitter buffer that cannot hold its own delay.
    #[error(
        "jitter buffer: capacity {capacity} must be larger than the depth {depth} (and depth at least 1)"
    )]
    InvalidJitterBuffer {
        /// Requested capacity.
        capacity: usize,
        /// Requested depth in ticks.
        depth: u64,
    },
    /// The driver was called out of its cycle (see [`crate::ArmDriver`]).
    #[error("arm driver misuse: {what}")]
    CycleMisuse {
        /// What was done.
        what: &'static str,
    },
    /// The robot address is not an IP address (with optional port).
    #[error("franka address '{address}': {reason}")]
    InvalidAddress {
        /// What was given.
        address: String,
        /// Why it was rejected.
        reason: &'static str,
    },
    /// Nothing answered at the robot's address.
    #[error("cannot reach the Franka control box at {address}: {reason}")]
    Unreachable {
        /// The socket address tried.
        address: String,
        /// Refused, timed out, no route...
        reason: String,
    },
    /// The control box answered but speaks another FCI version than the configured robot.
    #[error(
        "the robot at {address} is not a '{configured}': it speaks FCI version {server_version} \
         (franka-rs asked for {library_version})"
    )]
    ModelMismatch {
        /// Robot address.
        address: String,
        /// The configured robot model.
        configured: &'static str,
        /// What the server announced.
        server_version: u16,
        /// What we asked for.
        library_version: u16,
    },
    /// A real-time requirement of the real robot is not met (kernel, priority).
    #[error(
        "franka at {address}: real-time requirement not met: {message} (a real arm needs a \
         PREEMPT_RT kernel and SCHED_FIFO rights; for a simulator or a first trial on a stock \
         kernel set arms.<arm>.realtime = \"ignore\")"
    )]
    Realtime {
        /// Robot address.
        address: String,
        /// franka-rs's message.
        message: String,
    },
    /// Any other failure reported by franka-rs while doing `operation`.
    #[error("franka at {address}: {operation} failed: {message}")]
    Franka {
        /// Robot address.
        address: String,
        /// What we were doing ("connect", "read state", "start motion", ...).
        operation: &'static str,
        /// franka-rs's message.
        message: String,
    },
}

impl ArmError {
    /// Whether this is the robot's connection failing (nothing answers, or franka-rs reports
    /// the exchange broken), as opposed to a configuration or a caller's mistake: the arm
    /// process then connects again rather than ending (see [`crate::reconnect`]).
    pub fn is_robot_link(&self) -> bool {
        matches!(self, ArmError::Unreachable { .. } | ArmError::Franka { .. })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_a_failing_robot_link_is_one() {
        let lost = ArmError::Franka {
            address: "127.0.0.1:1337".into(),
            operation: "read state",
            message: "connection closed".into(),
        };
        assert!(lost.is_robot_link());
        assert!(
            ArmError::Unreachable {
                address: "127.0.0.1:1337".into(),
                reason: "connection refused".into(),
            }
            .is_robot_link()
        );
        assert!(!ArmError::CycleMisuse { what: "x" }.is_robot_link());
        assert!(
            !ArmError::ModelMismatch {
                address: "a".into(),
                configured: "fr3",
                server_version: 5,
                library_version: 10,
            }
            .is_robot_link()
        );
    }
}
