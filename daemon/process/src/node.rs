//! An iceoryx2 node in the stack's domain.

use bilbo_shm_types::domain::domain_config;
use iceoryx2::node::{Node, NodeBuilder};
use iceoryx2::prelude::{NodeName, SignalHandlingMode, ipc};

/// An iceoryx2 node could not be created.
#[derive(Debug, thiserror::Error)]
#[error("iceoryx2 node {name:?} in domain {domain:?}: {cause}")]
pub struct NodeError {
    /// The node's name.
    pub name: String,
    /// The domain (`None`: iceoryx2's default).
    pub domain: Option<String>,
    /// Why (boxed: an access refusal carries paths and users).
    #[source]
    pub cause: Box<NodeErrorCause>,
}

impl NodeError {
    /// Refused by the access checks ([`crate::access`]): another user's stack, or an unsafe
    /// iceoryx2 directory.
    pub fn denied(&self) -> bool {
        matches!(*self.cause, NodeErrorCause::Access(_))
    }
}

/// Why a node could not be created.
#[derive(Debug, thiserror::Error)]
pub enum NodeErrorCause {
    /// This user may not join or create the stack.
    #[error(transparent)]
    Access(#[from] crate::access::AccessError),
    /// iceoryx2 does not accept the node's name.
    #[error("bad node name: {0}")]
    Name(#[source] iceoryx2::prelude::SemanticStringError),
    /// The domain's configuration.
    #[error(transparent)]
    Domain(#[from] bilbo_shm_types::domain::DomainError),
    /// iceoryx2 refused to create it.
    #[error(transparent)]
    Create(#[from] iceoryx2::node::NodeCreationFailure),
}

/// A node named `name` in `domain` (iceoryx2's default domain when `None`), with iceoryx2's
/// signal handling disabled: the process polls its own [`crate::Termination`] flag. The access
/// checks run before and after.
pub fn create_node(domain: Option<&str>, name: &str) -> Result<Node<ipc::Service>, NodeError> {
    let fail = |cause: NodeErrorCause| NodeError {
        name: name.to_owned(),
        domain: domain.map(str::to_owned),
        cause: Box::new(cause),
    };
    crate::access::before_node(domain).map_err(|e| fail(e.into()))?;
    let node_name = NodeName::new(name).map_err(|e| fail(NodeErrorCause::Name(e)))?;
    let builder = NodeBuilder::new()
        .name(&node_name)
        .signal_handling_mode(SignalHandlingMode::Disabled);
    let node = match domain {
        Some(d) => {
            let config = domain_config(d).map_err(|e| fail(e.into()))?;
            builder.config(&config).create::<ipc::Service>()
        }
        None => builder.create::<ipc::Service>(),
    }
    .map_err(|e| fail(e.into()))?;
    crate::access::after_node(domain).map_err(|e| fail(e.into()))?;
    Ok(node)
}
