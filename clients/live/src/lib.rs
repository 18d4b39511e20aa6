//! `bilbo-live`: a Foxglove WebSocket live view of a running bilbo stack.
//!
//! While an episode runs, an operator wants to *see* it: both arms' joints, the bag's marker
//! cloud, the metrics creeping towards their targets and every decision. `bilboctl watch` prints
//! the decisions; this crate serves all of it to the Foxglove app (Open connection →
//! `ws://127.0.0.1:8765`), where the Plot, 3D, Log and Raw Messages panels show it live.
//!
//! # Read-only, and never in the daemon's way
//!
//! The live view is an observer like `bilboctl watch`: it creates no publisher, writer, server
//! or client on any of the stack's services, so it can never become the second writer of a
//! single-writer service. It reads the per-tick arm states from their blackboards (a reader
//! costs the 1 kHz writer nothing: no allocation, no syscall, no notification), subscribes to the
//! metrics, markers and events with the stack's QoS (safe overflow: a live view that falls
//! behind loses its own oldest samples and never blocks a publisher), and reads the
//! control's status the way `bilboctl status` does (open, read, let go, so it never keeps a
//! dead daemon's blackboard alive). It never creates a service, and lets go of what the stack
//! stops using: a feed whose publisher left, an arm-state blackboard whose writer closed or
//! stopped ticking for [`pace::STALE_AFTER`] — so a restarted `bilbo-arm` is not kept waiting,
//! and a stopped stack leaves nothing behind.
//!
//! # Layout
//!
//! Always built (no Foxglove dependency), so `cargo test --workspace` checks it:
//!
//! - the translation of each wire message into what the live view shows, as plain structs that
//!   serialise to JSON: [`joints`], [`metrics`], [`markers`], [`events`], [`status`];
//! - [`topics`]: the topic names and the JSON Schemas Foxglove gets for them;
//! - [`stats`]: what was forwarded and what was rejected, per source;
//! - [`pace`]: the downsampling tick and the staleness of a blackboard;
//! - [`sink`]: what a server must do with the translated messages;
//! - [`shm`] and [`run`]: the shared-memory readers and the loop (IO, iceoryx2);
//! - [`args`]: the command line.
//!
//! Behind the cargo feature `foxglove`: `server` (the Foxglove SDK's WebSocket server as a
//! [`sink::Sink`]) and the `bilbo-live` binary.
//!
//! Every sample is untrusted: each is validated with `bilbo-shm-types`' own checks before it is
//! translated; an invalid one is counted ([`stats`]), logged at most every few seconds, and
//! skipped — never a panic.

pub mod args;
pub mod events;
pub mod joints;
pub mod markers;
pub mod metrics;
pub mod pace;
pub mod run;
#[cfg(feature = "foxglove")]
pub mod server;
pub mod shm;
pub mod sink;
pub mod stats;
pub mod status;
pub mod topics;
