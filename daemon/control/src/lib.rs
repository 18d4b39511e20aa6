//! bilbo-control, the 1 kHz control daemon: one real-time thread per arm ([`arm_loop`],
//! [`arm_thread`]) streams accepted bimanual trajectories into the arms' setpoint blackboards;
//! the supervisor thread ([`daemon`]) wires the role objects that accept plans, run episodes,
//! watch the peers and stop both arms together. The decisions themselves live in the pure
//! crates (`bilbo-control-core`, `bilbo-episode`); this crate is the plumbing around them.

pub mod arm_loop;
pub mod arm_thread;
pub mod arm_threads;
pub mod daemon;
pub mod episode_recording;
pub mod episode_runner;
pub mod error;
pub mod events;
pub mod handoff;
pub mod messages;
pub mod plan_gate;
pub mod ports;
pub mod rehold;
pub mod shm_io;
pub mod status_board;

pub use daemon::{Daemon, DaemonOptions};
pub use error::{ControlError, ExecuteRefusal, StartRefusal};
