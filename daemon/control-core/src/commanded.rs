//! The last commanded state of an arm, as the Franka controller sees it.
//!
//! FCI differentiates the commanded positions by backward differences at 1 ms (`docs/fci.md`),
//! so the velocity and acceleration that matter for the next command are those differences, not
//! whatever a generator believed it was doing. They are read from the [`FciChecker`] that checked
//! the stream, so the stop, the acceptance of a new plan and the robot agree on one state.

use bilbo_config::JOINTS;
use bilbo_trajectory::{FciChecker, Joints};
use serde::Serialize;

/// Position, backward-difference velocity and backward-difference acceleration of the last
/// command sent to an arm.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct CommandedState {
    /// Last commanded position (rad).
    pub q: Joints,
    /// Its backward-difference velocity (rad/s).
    pub dq: Joints,
    /// Its backward-difference acceleration (rad/s²).
    pub ddq: Joints,
}

impl CommandedState {
    /// An arm standing still at `q`.
    pub fn at_rest(q: Joints) -> Self {
        CommandedState {
            q,
            dq: [0.0; JOINTS],
            ddq: [0.0; JOINTS],
        }
    }

    /// The state `checker` has reached (the last command it accepted).
    pub fn of(checker: &FciChecker<'_>) -> Self {
        let (dq, ddq) = checker.last_derivatives();
        CommandedState {
            q: *checker.last_position(),
            dq: *dq,
            ddq: *ddq,
        }
    }

    /// At rest exactly as FCI requires it at the start of a motion: velocity and acceleration
    /// both zero (a held command gives exact zeros after two ticks).
    pub fn is_at_rest(&self) -> bool {
        self.dq.iter().chain(self.ddq.iter()).all(|v| *v == 0.0)
    }

    /// The first joint that is not at rest, 0-based, if any.
    pub fn first_moving_joint(&self) -> Option<usize> {
        (0..JOINTS).find(|&j| self.dq[j] != 0.0 || self.ddq[j] != 0.0)
    }
}
