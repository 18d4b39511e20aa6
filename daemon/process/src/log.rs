//! Logging: to journald when its socket exists (the process runs under systemd), to stderr
//! otherwise. `RUST_LOG` filters (default `info`). Never from a real-time loop.

use std::path::Path;

use tracing_subscriber::EnvFilter;
use tracing_subscriber::layer::SubscriberExt;
use tracing_subscriber::util::SubscriberInitExt;

const JOURNALD_SOCKET: &str = "/run/systemd/journal/socket";

/// Installs the logger for process `name` (idempotent: a second call does nothing).
pub fn init(name: &str) {
    let filter = EnvFilter::try_from_default_env().unwrap_or_else(|_| EnvFilter::new("info"));
    let under_systemd = std::env::var_os("INVOCATION_ID").is_some();
    if under_systemd
        && Path::new(JOURNALD_SOCKET).exists()
        && let Ok(layer) = tracing_journald::layer()
    {
        let _ = tracing_subscriber::registry()
            .with(filter)
            .with(layer.with_syslog_identifier(name.to_owned()))
            .try_init();
        return;
    }
    let _ = tracing_subscriber::registry()
        .with(filter)
        .with(
            tracing_subscriber::fmt::layer()
                .with_writer(std::io::stderr)
                .with_target(false),
        )
        .try_init();
}
