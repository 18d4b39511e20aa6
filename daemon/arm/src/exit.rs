//! What the arm process does with a running motion when it is asked to end.
//!
//! A robot whose motion generator stops receiving commands counts the cycles it lost and,
//! after 20, aborts the motion with a communication reflex (`communication_constraints_violation`),
//! which an operator then has to recover from before the next motion. A process that exits —
//! `systemctl stop`, Ctrl-C — therefore ends the motion itself, in the one cycle after its
//! last command:
//!
//! - **finished** at that last command when the arm holds still (FCI's `motion_finished`: the
//!   robot stays where it was commanded and is idle);
//! - **stopped** by the robot (FCI's stop: the robot brakes the motion itself) when it does
//!   not: a `motion_finished` repeating the last position of a moving arm would be a step of
//!   its velocity, which the robot refuses with a reflex.

use crate::driver::ArmDriver;
use crate::error::ArmError;
use crate::state::{ArmMode, ArmState};

/// Largest |velocity| (rad/s) of the last command at which the arm counts as holding still.
/// Finishing at the last command then changes the velocity by at most this much in one cycle.
pub const STILL_VELOCITY: f64 = 1e-4;
/// Largest |acceleration| (rad/s²) of the last command at which the arm counts as holding
/// still. With [`STILL_VELOCITY`], the finishing cycle's jerk stays under 200 rad/s³, far
/// inside every joint's limit.
pub const STILL_ACCELERATION: f64 = 0.1;

/// How the motion was ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Ending {
    /// No motion was running.
    NoMotion,
    /// Finished at the last command (the arm held still).
    Finished,
    /// Stopped by the robot (the arm was moving).
    Stopped,
}

/// Ends the running motion before the process exits; `last` is the state of the last cycle
/// commanded.
pub fn end_motion_at_exit<D: ArmDriver>(
    driver: &mut D,
    last: &ArmState,
) -> Result<Ending, ArmError> {
    if last.mode != ArmMode::Moving {
        return Ok(Ending::NoMotion);
    }
    let still = last
        .dq_d
        .iter()
        .zip(&last.ddq_d)
        .all(|(v, a)| v.abs() <= STILL_VELOCITY && a.abs() <= STILL_ACCELERATION);
    if still {
        driver.finish_motion()?;
        Ok(Ending::Finished)
    } else {
        driver.stop()?;
        Ok(Ending::Stopped)
    }
}
