//! The library behind `bilbo-planner`, the planner process (`docs/architecture.md`, "The
//! processes").
//!
//! The binary is a thin shell that wires this library to iceoryx2; everything it decides is
//! here, pure (no IPC, no threads, no clock of its own) and tested:
//!
//! - [`demonstration`]: where the demonstration comes from (a Motive recording or the embedded
//!   synthetic fling) and its conversion into both arms' joint-space demonstrations.
//! - [`request`]: the checks a [`bilbo_shm_types::PlanRequest`] must pass before any planning
//!   (wire validation, a known bag, start poses inside each arm's position limits).
//! - [`approach`]: the slow joint move from where the arms are to the fling's first sample,
//!   slowed until the grippers' midpoint stays below a speed the bag does not take for a fling.
//! - [`motion`]: one bimanual motion, its FCI-exact verification against each arm's own
//!   limits, and its wire form (header and samples).
//! - [`service`]: the planner itself: the fling planned once per method and kept, each request
//!   turned into a verified motion or a [`ServeError`] whose [`ServeError::status`] is the
//!   reply's status.
//! - [`error`]: why a request was not planned, classified into the wire's
//!   [`bilbo_shm_types::PlanStatus`].
//! - [`codes`]: configuration names ↔ wire codes (robot models, methods).

pub mod approach;
pub mod codes;
pub mod demonstration;
pub mod episode_orders;
pub mod error;
pub mod motion;
pub mod request;
pub mod service;

pub use approach::{
    Approach, ApproachError, ApproachSettings, MIDPOINT_SPEED_BOUND_M_S, midpoint_speeds,
    peak_midpoint_speed, plan_approach,
};
pub use demonstration::{DemoSource, load_demonstration};
pub use error::ServeError;
pub use motion::{Motion, VerifiedMotion};
pub use request::{CheckedRequest, Task, check_request};
pub use service::{Fling, PlannerService, Settings, SetupError};
