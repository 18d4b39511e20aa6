//! Dynamic movement primitives under the kinematic limits of a Franka arm: the three methods the
//! BILBO paper compares, as pure functions of a demonstration, a configuration and the limits.
//!
//! - [`classical`]: the Ijspeert/Dahlin DMP (exponential phase, LWR fit, Euler rollout).
//! - [`tau_dmp`]: uniform slow-down until the limits hold (one or several arms sharing τ).
//! - [`tc_dmp`]: Dahlin & Karayiannidis' temporal coupling and the offline γ_a search.
//! - [`gmp`] and [`opt_dmp`]: the reversible/GMP basis and the Opt-DMP QP, solved with Clarabel.

pub mod arms;
pub mod classical;
pub mod error;
pub mod gmp;
pub mod opt_dmp;
mod opt_qp;
pub mod tau_dmp;
pub mod tc_dmp;

pub use arms::ArmSlot;
pub use classical::{ClassicalDmp, Rollout, StopRule};
pub use error::DmpError;
pub use gmp::GmpBasis;
pub use opt_dmp::{JointSolve, OptDmp, OptPlan, plan_together};
pub use tau_dmp::{TauPlanArms, plan_tau_arms};
pub use tc_dmp::{
    TcLimits, TcParams, TcPlanArms, jerk_bounded_start, plan_tc_arms, rollout_tc, rollout_tc_from,
};
