//! A port of an open service (publisher, subscriber, server, client, reader, writer) that could
//! not be created or used, with iceoryx2's error kept as the source.

/// A port could not be created or used.
#[derive(Debug, thiserror::Error)]
#[error("{what}: {source}")]
pub struct PortError {
    /// Which port, and what the operator should check (e.g. "plan server (is another
    /// bilbo-planner running on this prefix?)").
    pub what: &'static str,
    /// iceoryx2's error.
    #[source]
    pub source: Box<dyn std::error::Error + Send + Sync>,
}

/// `.port("what")` on any iceoryx2 result.
pub trait PortResult<T> {
    /// The error, named.
    fn port(self, what: &'static str) -> Result<T, PortError>;
}

impl<T, E: std::error::Error + Send + Sync + 'static> PortResult<T> for Result<T, E> {
    fn port(self, what: &'static str) -> Result<T, PortError> {
        self.map_err(|e| PortError {
            what,
            source: Box::new(e),
        })
    }
}
