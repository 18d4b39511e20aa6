//! The perception process of bilbo: one [`bilbo_shm_types::MarkerFrame`] in, one
//! [`bilbo_shm_types::BagMetricsMsg`] out.
//!
//! The library part is pure (no IPC, no threads, no clock):
//!
//! - [`Perception`] checks a frame, computes the bag metrics with
//!   [`bilbo_metrics::compute_metrics`], converts them into the wire message and keeps the
//!   frame in a ring for settled requests;
//! - [`SettledFrames`] answers a [`bilbo_shm_types::SettledRequest`] from that ring
//!   (newest frame in BILBO-compatible mode, temporal aggregation in robust mode);
//! - [`Health`] schedules the heartbeat and says Starting/Ready/Degraded from input freshness.
//!
//! The binaries are thin shells around it and iceoryx2 (their flags, exit codes and errors:
//! `README.md` of this crate):
//!
//! - `bilbo-perception`: marker frames in, bag metrics out, settled requests answered;
//! - `bilbo-natnet`: the live OptiTrack Motive source (NatNet over UDP, through
//!   [`bilbo_mocap::NatNetStream`]);
//! - `bilbo-mocap-replay`: a recorded Motive CSV marker export or C3D file replayed as marker
//!   frames.

mod health;
mod perception;
mod rejection;
mod settled;
mod to_wire;

pub use health::{Health, STALE_INPUT_NS};
pub use perception::{Perception, RejectionCounts};
pub use rejection::Rejection;
pub use settled::{SettledAnswer, SettledFrames, SettledOutcome};
pub use to_wire::to_wire;
