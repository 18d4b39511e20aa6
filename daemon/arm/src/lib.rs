//! Arm drivers of the bilbo control stack: the simulated Franka and the real one, behind one
//! trait ([`ArmDriver`]), so the control daemon cannot tell them apart.
//!
//! - [`setpoint`]: the 1 kHz setpoint and the rule that a repeated `seq` is not a new command.
//! - [`jitter_buffer`]: the fixed-capacity buffer between the setpoint stream and the arm's
//!   own tick.
//! - [`sim`]: a simulated arm that applies the Franka controller's checks
//!   ([`bilbo_trajectory::FciChecker`]) with the same error names, the lost-packet rule and
//!   FCI's extrapolation of a missing packet; [`tracking`] is how its joints follow.
//! - [`franka_backend`]: a real FER or FR3 over FCI with franka-rs; [`franka_convert`] holds
//!   the pure translations of its types.
//! - [`driver`]: the trait, and the sim as one of its implementations.
//! - [`rejoin`]: the verified way back onto the trajectory after robot cycles without a
//!   command.
//! - [`intake`]: from latest-value blackboard reads back to the writer's complete, ordered
//!   stream (stream start, rebuilding from the history, rebasing, silence); [`recovery`]:
//!   when a new stream may clear an error the lost one caused; [`wire`]: the translations to
//!   and from the shared-memory types.
//! - [`reconnect`]: when the arm process tries a lost robot again (the backoff);
//!   [`await_hold`]: what a robot connected to again (or recovered) may be sent first;
//!   [`recover_request`]: the daemon's requests for Franka's error recovery.
//!
//! Pure library: no IPC, no threads, no clocks (a tick is a parameter); the franka backend's
//! time is the robot's.

pub mod await_hold;
pub mod driver;
pub mod error;
pub mod exit;
pub mod franka_backend;
pub mod franka_convert;
pub mod intake;
pub mod jitter_buffer;
pub mod reconnect;
pub mod recover_request;
pub mod recovery;
pub mod rejoin;
pub mod setpoint;
pub mod sim;
pub mod state;
pub mod tracking;
pub mod wire;

pub use await_hold::AwaitHold;
pub use driver::{ArmDriver, SimDriver};
pub use error::ArmError;
pub use exit::{Ending, end_motion_at_exit, finish_if_still};
pub use franka_backend::{FrankaArm, FrankaConfig, FrankaRobot};
pub use franka_convert::ReportedVelocityLimits;
pub use intake::{HandedOn, IntakeCounters, IntakeSettings, IntakeStep, SetpointIntake};
pub use jitter_buffer::{JitterBuffer, JitterStats, PushOutcome};
pub use reconnect::{Reconnect, ReconnectPolicy, ReconnectPolicyError};
pub use recover_request::RecoverRequests;
pub use recovery::StreamRecovery;
pub use rejoin::{Rejoin, RejoinOutcome, RejoinStats, RobotHistory};
pub use setpoint::{DriverSetpoint, SeqGate};
pub use sim::{SimConfig, SimStats, SimulatedArm};
pub use state::{ArmMode, ArmState, COMMUNICATION_CONSTRAINTS_VIOLATION, ErrorFlags, Fault};
