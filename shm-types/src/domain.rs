//! iceoryx2 domains: the `Config` every bilbo node is created with.
//!
//! An iceoryx2 domain is the pair (`global.prefix`, `global.root-path`): every file a node
//! creates — `/dev/shm/<prefix>…` segments, `<root>/nodes`, `<root>/services` — carries it, and
//! node listing and dead-node cleanup only see their own domain (`docs/shared-memory.md`). Tests
//! give each case its own prefix ([`unique_test_prefix`]) so they can run in parallel without
//! seeing each other; the harness hands the prefix to child processes.
//!
//! Nodes should always be created with an explicit config (`NodeBuilder::new().config(&cfg)`),
//! so behaviour does not depend on `$PWD/config/iceoryx2.toml` or `$HOME`.
//! `Config::default()` is iceoryx2's built-in default and reads no file.

use std::path::PathBuf;
use std::sync::atomic::{AtomicU32, Ordering};

use iceoryx2::config::Config;
use iceoryx2::prelude::{FileName, Path, SemanticString, SemanticStringError};

use crate::services::{PrefixError, check_prefix};

/// iceoryx2's own default domain prefix.
pub const ICEORYX2_DEFAULT_PREFIX: &str = "iox2_";

/// Why a domain config cannot be built.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum DomainError {
    /// The prefix breaks the naming rules.
    #[error("iceoryx2 domain prefix: {0}")]
    Prefix(#[from] PrefixError),
    /// iceoryx2 does not accept the prefix as a file name.
    #[error("iceoryx2 domain prefix {prefix:?}: {source}")]
    PrefixRejected {
        /// The prefix.
        prefix: String,
        /// iceoryx2's error.
        #[source]
        source: SemanticStringError,
    },
    /// The root path is not absolute.
    #[error("iceoryx2 root path {path:?}: must be absolute")]
    RootPathRelative {
        /// The path.
        path: String,
    },
    /// iceoryx2 does not accept the root path.
    #[error("iceoryx2 root path {path:?}: {source}")]
    RootPath {
        /// The path.
        path: String,
        /// iceoryx2's error.
        #[source]
        source: SemanticStringError,
    },
}

/// iceoryx2's defaults with `global.prefix = prefix` (files `/dev/shm/<prefix>…`).
///
/// The prefix follows the service-prefix rules without `/` (`[A-Za-z0-9_.-]`, ≤ 64 bytes); end
/// it with `_` so the files stay readable (`bilbo_…`).
pub fn domain_config(prefix: &str) -> Result<Config, DomainError> {
    check_prefix(prefix, false)?;
    let mut config = Config::default();
    config.global.prefix =
        FileName::new(prefix.as_bytes()).map_err(|source| DomainError::PrefixRejected {
            prefix: prefix.to_owned(),
            source,
        })?;
    Ok(config)
}

/// [`domain_config`] plus `global.root-path = root` (instead of `/tmp/iceoryx2/`), e.g.
/// `/run/bilbo/` for a systemd service whose tmp cleaner must not touch the node files.
pub fn domain_config_with_root(prefix: &str, root: &str) -> Result<Config, DomainError> {
    let mut config = domain_config(prefix)?;
    if !root.starts_with('/') {
        return Err(DomainError::RootPathRelative {
            path: root.to_owned(),
        });
    }
    let path = Path::new(root.as_bytes()).map_err(|source| DomainError::RootPath {
        path: root.to_owned(),
        source,
    })?;
    config.global.set_root_path(&path);
    Ok(config)
}

/// A domain prefix unique to this process and call: `bilbo_t<pid>_<n>_`. Different test
/// processes differ by pid, tests in one process by the counter.
pub fn unique_test_prefix() -> String {
    static COUNTER: AtomicU32 = AtomicU32::new(0);
    let n = COUNTER.fetch_add(1, Ordering::Relaxed);
    format!("bilbo_t{}_{n}_", std::process::id())
}

/// Removes the `/dev/shm/<prefix>*global_mgmt` files a domain leaves behind after its last node
/// is gone (16 bytes each, `docs/shared-memory.md`), and returns what it removed.
///
/// Only for a domain that no process uses any more (a finished test): never for a live one,
/// and never for the default `iox2_` domain (#601). Refuses the default prefix.
pub fn remove_global_mgmt_files(prefix: &str) -> std::io::Result<Vec<PathBuf>> {
    if prefix.is_empty() || prefix == ICEORYX2_DEFAULT_PREFIX || prefix.contains('/') {
        return Err(std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            format!("refusing to clean the shared-memory files of domain prefix {prefix:?}"),
        ));
    }
    let mut removed = Vec::new();
    for entry in std::fs::read_dir("/dev/shm")? {
        let entry = entry?;
        let name = entry.file_name();
        let name = name.to_string_lossy();
        if name.starts_with(prefix) && name.ends_with("global_mgmt") {
            std::fs::remove_file(entry.path())?;
            removed.push(entry.path());
        }
    }
    Ok(removed)
}

/// The files under `/dev/shm` of a domain, with their sizes (bytes), sorted by name.
pub fn shm_files(prefix: &str) -> std::io::Result<Vec<(PathBuf, u64)>> {
    let mut files = Vec::new();
    for entry in std::fs::read_dir("/dev/shm")? {
        let entry = entry?;
        if entry.file_name().to_string_lossy().starts_with(prefix) {
            files.push((entry.path(), entry.metadata()?.len()));
        }
    }
    files.sort();
    Ok(files)
}
