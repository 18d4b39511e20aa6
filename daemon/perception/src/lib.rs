//! The perception process of bilbo: one [`bilbo_shm_types::MarkerFrame`] in, one
//! [`bilbo_shm_types::BagMetricsMsg`] out.
//!
//! The library part is pure (no IPC, no threads, no clock): [`Perception`] checks a frame,
//! computes the bag metrics with [`bilbo_metrics::compute_metrics`] and converts them into the
//! wire message. The binaries `bilbo-perception` (the process) and `bilbo-mocap-replay` (a
//! Motive CSV export replayed as marker frames) are thin shells around it and iceoryx2.

mod perception;
mod rejection;
mod to_wire;

pub use perception::{Perception, RejectionCounts};
pub use rejection::Rejection;
pub use to_wire::to_wire;
