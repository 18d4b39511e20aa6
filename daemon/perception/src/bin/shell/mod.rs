//! What the binaries of this crate share: the clock, the node, the heartbeat port.
//!
//! Included by each binary (`mod shell;`); not every binary uses every item.
#![allow(dead_code)]

use bilbo_process::Termination;
use bilbo_shm_types::{Heartbeat, ProcessKind, ServiceNames, open, qos};
use iceoryx2::node::Node;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::prelude::ipc;

/// CLOCK_MONOTONIC now (ns): the time base of every bilbo time stamp.
pub fn monotonic_ns() -> u64 {
    let t = rustix::time::clock_gettime(rustix::time::ClockId::Monotonic);
    // CLOCK_MONOTONIC is never negative.
    (t.tv_sec as u64) * 1_000_000_000 + t.tv_nsec as u64
}

/// An iceoryx2 node named `name` in the domain `domain` (iceoryx2's default domain when
/// `None`), with iceoryx2's own signal handling off: the loops poll a [`Termination`] flag
/// instead.
///
/// iceoryx2 keeps only the *last* signal that arrived, for every signal it catches, SIGCONT
/// among them. systemd stops a unit with SIGTERM followed at once by SIGCONT, and a process
/// that is stopped (or simply not scheduled) between the two runs both handlers in signal-number
/// order: SIGCONT's overwrites SIGTERM's, and the termination request is lost. The flag
/// registered by [`Termination::register`] is set by SIGTERM and SIGINT alone and stays set.
pub fn create_node(domain: Option<&str>, name: &str) -> Result<Node<ipc::Service>, ShellError> {
    Ok(bilbo_process::create_node(domain, name)?)
}

/// Sleeps for `cycle`; false once a termination signal (SIGTERM, SIGINT) has arrived. Any
/// other signal — the process was stopped and continued (SIGSTOP, SIGCONT), a debugger — is
/// not a reason to end.
pub fn keep_running(stop: &Termination, cycle: std::time::Duration) -> bool {
    if !cycle.is_zero() {
        std::thread::sleep(cycle);
    }
    stop.requested().is_none()
}

/// The heartbeat publisher of `process`.
pub fn heartbeat_publisher(
    node: &Node<ipc::Service>,
    names: &ServiceNames,
    process: ProcessKind,
) -> Result<Publisher<ipc::Service, Heartbeat, ()>, ShellError> {
    let service = open::heartbeat(node, names, process)?;
    Ok(open::publisher(&service, &qos::HEARTBEAT)?)
}

/// Why a perception-side process cannot start or has to stop. Each binary uses the variants
/// it meets.
#[derive(Debug, thiserror::Error)]
pub enum ShellError {
    /// `--prefix` breaks the naming rules.
    #[error("--prefix: {0}")]
    Prefix(#[from] bilbo_shm_types::services::PrefixError),
    /// This user may not join the stack.
    #[error(transparent)]
    Access(#[from] bilbo_process::access::AccessError),
    /// The node could not be created (or this user may not create it).
    #[error(transparent)]
    Node(#[from] bilbo_process::NodeError),
    /// The termination signals' handlers could not be registered.
    #[error(transparent)]
    Signal(#[from] bilbo_process::SignalError),
    /// A service could not be opened.
    #[error(transparent)]
    Service(#[from] bilbo_shm_types::open::OpenError),
    /// A port could not be created or used.
    #[error(transparent)]
    Port(#[from] bilbo_process::PortError),
    /// The configuration does not load.
    #[error(transparent)]
    Config(#[from] bilbo_config::ConfigError),
    /// `--bag` names no configured bag.
    #[error("unknown bag {bag:?}; known: {known}")]
    UnknownBag {
        /// What was given.
        bag: String,
        /// The configured bags.
        known: String,
    },
    /// The metric pipeline refuses the bag or its settings.
    #[error(transparent)]
    Metrics(#[from] bilbo_metrics::MetricsError),
    /// A recording could not be read.
    #[error(transparent)]
    Recording(#[from] bilbo_mocap::MocapError),
    /// A command-line value.
    #[error("{flag} {value:?}: {expected}")]
    Argument {
        /// The flag.
        flag: &'static str,
        /// What was given.
        value: String,
        /// What is accepted.
        expected: &'static str,
    },
    /// A frame has more markers than the wire carries.
    #[error("frame {frame}: {source}")]
    Frame {
        /// Its number.
        frame: u64,
        /// Why.
        #[source]
        source: bilbo_shm_types::markers::TooManyMarkers,
    },
}
