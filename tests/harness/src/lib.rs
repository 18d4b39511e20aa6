//! The shared-memory test harness (`docs/development.md`, "Testing").
//!
//! A [`Stack`] is a private iceoryx2 domain (a unique prefix per test, removed at the end) in
//! which tests start the real process binaries — bilbo-control, bilbo-arm, bilbo-planner,
//! bilbo-perception, ... — and talk to them over the same services the processes use. Waiting
//! is on observable state (the control's status blackboard, port counts), with generous
//! timeouts, never on fixed sleeps. Children are always reaped: killed on drop.
//!
//! The binaries are found next to the test executable (`target/<profile>/`): `cargo test
//! --workspace` builds them, because each process package has integration tests of its own.
//! Run `cargo build --workspace --bins` first when testing this package alone.
#![allow(clippy::unwrap_used, clippy::missing_panics_doc)]

pub mod cli;
pub mod commanded;
pub mod events;
pub mod faults;
pub mod franka_sim;
pub mod full;
pub mod motion;
pub mod safety;
pub mod soak;
pub mod stack;

pub use motion::{quintic_move, to_samples};
pub use stack::{Proc, Stack, bin_path, read_arm_record, release_bin_path};
