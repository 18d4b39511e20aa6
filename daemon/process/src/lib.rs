//! The plumbing every bilbo process binary shares, so that each binary stays a thin shell:
//!
//! - [`access`]: who may join a stack (its Unix user), checked before a node is created, and
//!   the domain's shared memory restricted to that user after.
//! - [`node`]: an iceoryx2 node in the stack's domain, with iceoryx2's own signal handling off
//!   (a node that handles SIGTERM itself swallows it unless `wait` is polled; we poll our own
//!   flag instead, `docs/shared-memory.md`).
//! - [`signals`]: SIGTERM/SIGINT as a flag the loops poll (signal-hook).
//! - [`heartbeat`]: publishing one's own heartbeat and watching the peers'.
//! - [`rt`]: the real-time side of a 1 kHz thread: CLOCK_MONOTONIC, `clock_nanosleep` with
//!   TIMER_ABSTIME, SCHED_FIFO, `mlockall`, CPU affinity, stack prefaulting,
//!   `/dev/cpu_dma_latency` — each granted or refused with a clear warning.
//! - [`port_error`]: a port that could not be created or used, iceoryx2's error kept.
//! - [`notify`]: systemd's notify protocol (sd-notify), a no-op outside systemd.
//! - [`log`]: tracing to journald when its socket exists, to stderr otherwise.
//! - [`log_throttle`]: a repeating complaint logged once, then once per interval with a count.
//! - [`args`]: the command-line flags every process takes (domain, prefix, config).
//! - [`robot`]: the configured robot model as its wire code.

pub mod access;
pub mod args;
pub mod heartbeat;
pub mod log;
pub mod log_throttle;
pub mod node;
pub mod notify;
pub mod port_error;
pub mod robot;
pub mod rt;
pub mod signals;

pub use args::{StackArgs, StackArgsError};
pub use heartbeat::{HeartbeatError, HeartbeatSender, PeerWatch};
pub use log_throttle::LogThrottle;
pub use node::{NodeError, NodeErrorCause, create_node};
pub use port_error::{PortError, PortResult};
pub use robot::robot_model_code;
pub use rt::{MonotonicClock, RtError, RtReport, RtSettings, monotonic_ns};
pub use signals::{SignalError, Termination};
