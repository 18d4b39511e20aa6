//! Joint trajectories on the Franka controller's 1 kHz grid, their CSV form, and the verifier.
//!
//! The verifier is the project's safety gate: it computes velocity, acceleration and jerk from
//! backward differences of the commanded positions at 1 ms exactly as the Franka controller does
//! (`docs/fci.md`), including the step into the motion from rest and the stop at its end, and
//! names the first violation.

pub mod csv;
pub mod error;
pub mod joint_demo;
pub mod trajectory;
pub mod verify;

pub use error::TrajectoryError;
pub use joint_demo::JointDemo;
pub use trajectory::{DT, JointTrajectory, Joints, RATE_HZ};
pub use verify::{
    FciChecker, Peaks, Quantity, RestTolerance, SampleDerivatives, Verification, Violation, verify,
};
