//! Dynamic movement primitives under the kinematic limits of a Franka arm: the three methods the
//! BILBO paper compares, as pure functions of a demonstration, a configuration and the limits.
//!
//! - [`classical`]: the Ijspeert/Dahlin DMP (exponential phase, LWR fit, Euler rollout).
//! - [`tau_dmp`]: uniform slow-down until the limits hold.
//! - [`tc_dmp`]: Dahlin & Karayiannidis' temporal coupling and the offline γ_a search.
//! - [`gmp`] and [`opt_dmp`]: the reversible/GMP basis and the Opt-DMP QP, solved with Clarabel.

pub mod classical;
pub mod error;
pub mod gmp;
pub mod opt_dmp;
pub mod tau_dmp;
pub mod tc_dmp;

pub use classical::{ClassicalDmp, Rollout, StopRule};
pub use error::DmpError;
pub use gmp::GmpBasis;
pub use opt_dmp::{JointSolve, OptDmp, OptPlan};
pub use tau_dmp::{TauPlan, plan_tau};
pub use tc_dmp::{TcLimits, TcParams, TcPlan, plan_tc, rollout_tc};
