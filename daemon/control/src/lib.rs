//! bilbo-control, the 1 kHz control daemon (DESIGN.md): one real-time thread per arm
//! ([`arm_loop`], [`arm_thread`]) streams accepted bimanual trajectories into the arms'
//! setpoint blackboards; the supervisor thread ([`daemon`]) accepts plans, watches the peers and
//! stops both arms together. The decisions themselves live in `bilbo-control-core` (pure);
//! this crate is the plumbing around them.

pub mod arm_loop;
pub mod arm_thread;
pub mod daemon;
pub mod handoff;
pub mod shm_io;
pub mod wire;

pub use daemon::{Daemon, DaemonOptions};
