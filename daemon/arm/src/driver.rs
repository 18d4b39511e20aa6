//! The one interface the arm process drives, whichever arm is behind it.
//!
//! A cycle is one robot tick: [`ArmDriver::read_state`] opens it and returns the arm's state,
//! [`ArmDriver::command`] gives it its command. On the real robot `read_state` blocks until the
//! robot's state packet arrives, so the robot's 1 kHz clock paces the loop; the simulated arm
//! has no clock, so the caller's absolute-deadline loop paces it. Everything else is the same:
//! a cycle whose command is `None`, a repeated `seq`, or that is closed by the next
//! `read_state` without a command at all, is a lost packet, which the robot (or the sim, in the
//! same way) extrapolates and counts towards `communication_constraints_violation`; limit
//! violations come back as [`ArmMode::Error`](crate::ArmMode::Error) with the Franka error name
//! in [`ArmState::fault`]. `Err` is reserved for a driver that cannot talk to its arm.
//!
//! No method allocates in the simulated backend (proved by `tests/no_alloc.rs`).

use bilbo_config::JointLimits;
use bilbo_trajectory::Joints;

use crate::error::ArmError;
use crate::setpoint::DriverSetpoint;
use crate::sim::{SimConfig, SimulatedArm};
use crate::state::ArmState;

/// An arm the control stack can stream joint positions to.
pub trait ArmDriver {
    /// The backend's name ("sim", "franka").
    fn name(&self) -> &'static str;

    /// Opens the next cycle and returns the arm's state at its start.
    fn read_state(&mut self) -> Result<ArmState, ArmError>;

    /// This cycle's command: the setpoint due now, or `None` if none arrived. The first new
    /// setpoint while idle starts a motion and must equal the reported `q_d`.
    fn command(&mut self, setpoint: Option<&DriverSetpoint>) -> Result<(), ArmError>;

    /// Ends the running motion; its last command must be at rest.
    fn finish_motion(&mut self) -> Result<(), ArmError>;

    /// Stops the running motion now, without an error.
    fn stop(&mut self) -> Result<(), ArmError>;

    /// Clears an error so that a new motion can start (FCI `automaticErrorRecovery`).
    fn recover(&mut self) -> Result<(), ArmError>;
}

/// The robot takes one command per tick, after its state: anything else is a bug of the caller,
/// reported rather than guessed at.
pub(crate) fn check_cycle(open: bool, commanded: bool) -> Result<(), ArmError> {
    if !open {
        return Err(ArmError::CycleMisuse {
            what: "command before the first read_state",
        });
    }
    if commanded {
        return Err(ArmError::CycleMisuse {
            what: "a second command in one cycle",
        });
    }
    Ok(())
}

/// [`SimulatedArm`] as an [`ArmDriver`]: it numbers the cycles itself, starting at 0.
#[derive(Debug, Clone)]
pub struct SimDriver<'a> {
    arm: SimulatedArm<'a>,
    /// The tick of the open cycle.
    tick: u64,
    /// Whether the open cycle has had its command.
    commanded: bool,
    /// Whether a cycle is open at all.
    open: bool,
    state: ArmState,
}

impl<'a> SimDriver<'a> {
    /// A simulated arm at rest at `q0`.
    pub fn new(
        limits: &'a JointLimits,
        q0: Joints,
        config: SimConfig,
    ) -> Result<SimDriver<'a>, ArmError> {
        let arm = SimulatedArm::new(limits, q0, config)?;
        let state = arm.current_state();
        Ok(SimDriver {
            arm,
            tick: 0,
            commanded: false,
            open: false,
            state,
        })
    }

    /// The simulated arm, for its counters.
    pub fn arm(&self) -> &SimulatedArm<'a> {
        &self.arm
    }

    /// The tick of the open (or last) cycle.
    pub fn tick(&self) -> u64 {
        self.tick
    }
}

impl ArmDriver for SimDriver<'_> {
    fn name(&self) -> &'static str {
        "sim"
    }

    fn read_state(&mut self) -> Result<ArmState, ArmError> {
        if self.open {
            if !self.commanded {
                // The previous cycle ended without a command: the robot saw no packet.
                self.state = self.arm.step(self.tick, None);
            }
            self.tick += 1;
        }
        self.open = true;
        self.commanded = false;
        Ok(self.state.clone())
    }

    fn command(&mut self, setpoint: Option<&DriverSetpoint>) -> Result<(), ArmError> {
        check_cycle(self.open, self.commanded)?;
        self.state = self.arm.step(self.tick, setpoint);
        self.commanded = true;
        Ok(())
    }

    fn finish_motion(&mut self) -> Result<(), ArmError> {
        self.arm.finish_motion();
        self.state = self.arm.current_state();
        Ok(())
    }

    fn stop(&mut self) -> Result<(), ArmError> {
        self.arm.stop();
        self.state = self.arm.current_state();
        Ok(())
    }

    fn recover(&mut self) -> Result<(), ArmError> {
        self.arm.recover();
        self.state = self.arm.current_state();
        Ok(())
    }
}
