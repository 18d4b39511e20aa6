//! What the arm process does with a running motion when it is asked to end, or when its
//! setpoint stream's writer (the daemon) has left in order.
//!
//! A robot whose motion generator stops receiving commands counts the cycles it lost and,
//! after 20, aborts the motion with a communication reflex (`communication_constraints_violation`),
//! which an operator then has to recover from before the next motion. A process that exits —
//! `systemctl stop`, Ctrl-C — therefore ends the motion itself, in the one cycle after its
//! last command ([`end_motion_at_exit`]); an arm whose daemon stopped in order finishes a
//! motion that holds still the same way ([`finish_if_still`]):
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
    if finish_if_still(driver, last)? {
        return Ok(Ending::Finished);
    }
    driver.stop()?;
    Ok(Ending::Stopped)
}

/// The same end for a stream whose writer has *left* (the daemon stopped in order and dropped
/// its setpoint port): the arm that holds still is finished at its last command and waits,
/// idle, for the next daemon's stream; an arm that moves is left to run dry and be stopped by
/// the robot, as when the daemon dies or freezes (a writer that is only frozen has not left).
/// True when it finished the motion.
pub fn finish_if_still<D: ArmDriver>(driver: &mut D, last: &ArmState) -> Result<bool, ArmError> {
    if last.mode != ArmMode::Moving || !holds_still(last) {
        return Ok(false);
    }
    driver.finish_motion()?;
    Ok(true)
}

/// The last command's velocity and acceleration are within [`STILL_VELOCITY`] and
/// [`STILL_ACCELERATION`] on every joint.
fn holds_still(state: &ArmState) -> bool {
    state
        .dq_d
        .iter()
        .zip(&state.ddq_d)
        .all(|(v, a)| v.abs() <= STILL_VELOCITY && a.abs() <= STILL_ACCELERATION)
}
