//! What the binaries of this crate share: the clock, the node, the heartbeat port.
//!
//! Included by each binary (`mod shell;`); not every binary uses every item.
#![allow(dead_code)]

use bilbo_shm_types::domain::domain_config;
use bilbo_shm_types::{Heartbeat, ProcessKind, ServiceNames, open, qos};
use iceoryx2::node::Node;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::prelude::{NodeBuilder, ipc};

/// CLOCK_MONOTONIC now (ns): the time base of every bilbo time stamp.
pub fn monotonic_ns() -> u64 {
    let t = rustix::time::clock_gettime(rustix::time::ClockId::Monotonic);
    // CLOCK_MONOTONIC is never negative.
    (t.tv_sec as u64) * 1_000_000_000 + t.tv_nsec as u64
}

/// An iceoryx2 node in the domain `domain` (iceoryx2's default domain when `None`).
///
/// iceoryx2's own SIGTERM/SIGINT handling stays on: the loops poll `node.wait`, which returns
/// an error once a termination signal arrived, and the process then shuts down in order.
pub fn create_node(domain: Option<&str>) -> Result<Node<ipc::Service>, ShellError> {
    bilbo_process::access::before_node(domain)?;
    let mut builder = NodeBuilder::new();
    let config;
    if let Some(prefix) = domain {
        config = domain_config(prefix)?;
        builder = builder.config(&config);
    }
    let node = builder.create::<ipc::Service>()?;
    bilbo_process::access::after_node(domain)?;
    Ok(node)
}

/// Sleeps on the node for `cycle`; false once a termination signal (SIGTERM, SIGINT) arrived.
/// A sleep cut short by any other signal — the process was stopped and continued (SIGSTOP,
/// SIGCONT), a debugger — is not a reason to end: the loop goes on.
pub fn keep_running(node: &Node<ipc::Service>, cycle: std::time::Duration) -> bool {
    !matches!(
        node.wait(cycle),
        Err(iceoryx2::node::NodeWaitFailure::TerminationRequest)
    )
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
    /// `--domain` breaks the naming rules.
    #[error("--domain: {0}")]
    Domain(#[from] bilbo_shm_types::domain::DomainError),
    /// This user may not join the stack.
    #[error(transparent)]
    Access(#[from] bilbo_process::access::AccessError),
    /// iceoryx2 refused the node.
    #[error("iceoryx2 node: {0}")]
    Node(#[from] iceoryx2::node::NodeCreationFailure),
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
