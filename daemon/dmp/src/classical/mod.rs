//! The classical (Ijspeert/Dahlin) DMP behind tau-DMP and TC-DMP.

pub mod dmp;
pub mod kernels;
pub mod rollout;

pub use dmp::{ClassicalDmp, DmpState};
pub use kernels::Kernels;
pub use rollout::{Rollout, RolloutSample, StopRule, rollout_constant_tau};
