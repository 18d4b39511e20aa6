//! Kinematics of the Franka FER (Panda) and FR3 for the bilbo planner.
//!
//! - [`forward`]: joint angles → link frames, flange and TCP poses (modified DH, Craig).
//! - [`jacobian`]: the 6×7 geometric Jacobian.
//! - [`analytic_ik`]: closed-form IK with q7 free (He & Liu 2021), all branches, and the
//!   case-consistent variant for continuous motion.
//! - [`dls_ik`]: damped-least-squares IK with a null-space pull, the fallback where the closed
//!   form has no valid solution.
//! - [`path_ik`]: IK of a whole TCP path: q7 chosen along the path for continuity and limit
//!   margin, branch jumps detected and rejected (sample by sample, for short moves).
//! - [`global_path_ik`]: IK of a whole demonstration with the redundancy and branch chosen for
//!   the whole path by dynamic programming.
//!
//! The two arms share one kinematic chain ([`dh`]); they differ in their [`JointLimits`], which
//! every IK function takes as a parameter. Poses are [`nalgebra::Isometry3`] in the arm's base
//! frame, in metres and radians. Everything is pure: no allocation in FK, Jacobian and the
//! single-pose IK, no I/O, no clocks, and no panics on input (errors are [`KinematicsError`]).

pub mod analytic_ik;
pub mod dh;
pub mod dls_ik;

pub mod error;
pub mod forward;
pub mod global_path_ik;
pub mod jacobian;
pub mod limits;
pub mod path_ik;

pub mod tool;

pub use analytic_ik::{Elbow, IkCase, IkSolution, IkSolutions, Shoulder, Wrist};
pub use dh::DOF;
pub use error::KinematicsError;
pub use limits::JointLimits;
pub use tool::Tool;
