//! An iceoryx2 node in the stack's domain.

use bilbo_shm_types::domain::domain_config;
use iceoryx2::node::{Node, NodeBuilder};
use iceoryx2::prelude::{NodeName, SignalHandlingMode, ipc};

/// A node could not be created.
#[derive(Debug, thiserror::Error)]
#[error("iceoryx2 node {name:?} in domain {domain:?}: {reason}")]
pub struct NodeError {
    /// The node's name.
    pub name: String,
    /// The domain (`None`: iceoryx2's default).
    pub domain: Option<String>,
    /// Why.
    pub reason: String,
    /// Refused by the access checks ([`crate::access`]): another user's stack, or an unsafe
    /// iceoryx2 directory.
    pub denied: bool,
}

/// A node named `name` in `domain` (iceoryx2's default domain when `None`), with iceoryx2's
/// signal handling disabled: the process polls its own [`crate::Termination`] flag.
pub fn create_node(domain: Option<&str>, name: &str) -> Result<Node<ipc::Service>, NodeError> {
    let fail = |reason: String| NodeError {
        name: name.to_owned(),
        domain: domain.map(str::to_owned),
        reason,
        denied: false,
    };
    crate::access::before_node(domain).map_err(|e| NodeError {
        denied: true,
        ..fail(e.to_string())
    })?;
    let node_name = NodeName::new(name).map_err(|e| fail(format!("bad node name: {e:?}")))?;
    let builder = NodeBuilder::new()
        .name(&node_name)
        .signal_handling_mode(SignalHandlingMode::Disabled);
    let node = match domain {
        Some(d) => {
            let config = domain_config(d).map_err(|e| fail(e.to_string()))?;
            builder.config(&config).create::<ipc::Service>()
        }
        None => builder.create::<ipc::Service>(),
    }
    .map_err(|e| fail(format!("{e:?}")))?;
    crate::access::after_node(domain).map_err(|e| fail(e.to_string()))?;
    Ok(node)
}
