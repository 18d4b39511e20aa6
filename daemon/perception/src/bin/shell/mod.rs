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
pub fn create_node(domain: Option<&str>) -> Result<Node<ipc::Service>, String> {
    bilbo_process::access::before_node(domain).map_err(|e| e.to_string())?;
    let mut builder = NodeBuilder::new();
    let config;
    if let Some(prefix) = domain {
        config = domain_config(prefix).map_err(|e| e.to_string())?;
        builder = builder.config(&config);
    }
    let node = builder
        .create::<ipc::Service>()
        .map_err(|e| format!("iceoryx2 node: {e:?}"))?;
    bilbo_process::access::after_node(domain).map_err(|e| e.to_string())?;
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
) -> Result<Publisher<ipc::Service, Heartbeat, ()>, String> {
    let service = open::heartbeat(node, names, process).map_err(|e| e.to_string())?;
    open::publisher(&service, &qos::HEARTBEAT).map_err(|e| e.to_string())
}
