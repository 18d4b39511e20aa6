//! Shared by the integration tests: an isolated iceoryx2 domain per test, cleaned up after.
#![allow(dead_code)]

use bilbo_shm_types::ServiceNames;
use bilbo_shm_types::domain::{
    domain_config, remove_global_mgmt_files, shm_files, unique_test_prefix,
};
use iceoryx2::config::Config;
use iceoryx2::node::Node;
use iceoryx2::prelude::{NodeBuilder, ipc};

/// One test's own iceoryx2 domain (unique `global.prefix`) and one node in it. Dropping it
/// drops the node, then removes the `global_mgmt` file the domain leaves in /dev/shm and checks
/// that nothing else of the domain is left there. Declare ports *after* it so they drop first.
pub struct TestDomain {
    node: Option<Node<ipc::Service>>,
    pub prefix: String,
    pub config: Config,
    pub names: ServiceNames,
}

impl TestDomain {
    pub fn new() -> Self {
        let prefix = unique_test_prefix();
        let config = domain_config(&prefix).expect("valid test prefix");
        let node = NodeBuilder::new()
            .config(&config)
            .create::<ipc::Service>()
            .expect("node in the test domain");
        TestDomain {
            node: Some(node),
            names: ServiceNames::new("bilbo").expect("default prefix"),
            prefix,
            config,
        }
    }

    pub fn node(&self) -> &Node<ipc::Service> {
        self.node.as_ref().expect("node lives until drop")
    }

    /// Another node in the same domain (a second "process" in one test).
    pub fn second_node(&self) -> Node<ipc::Service> {
        NodeBuilder::new()
            .config(&self.config)
            .create::<ipc::Service>()
            .expect("second node in the test domain")
    }

    /// This domain's files in /dev/shm: (name, apparent size, allocated bytes), sorted by name.
    pub fn shm_report(&self) -> Vec<(String, u64, u64)> {
        use std::os::unix::fs::MetadataExt;
        shm_files(&self.prefix)
            .expect("list /dev/shm")
            .into_iter()
            .map(|(path, len)| {
                let allocated = std::fs::metadata(&path)
                    .map(|m| m.blocks() * 512)
                    .unwrap_or(0);
                let name = path
                    .file_name()
                    .map(|n| n.to_string_lossy().into_owned())
                    .unwrap_or_default();
                (name, len, allocated)
            })
            .collect()
    }

    /// Total bytes of this domain's files in /dev/shm (apparent sizes).
    pub fn shm_bytes(&self) -> u64 {
        shm_files(&self.prefix)
            .expect("list /dev/shm")
            .iter()
            .map(|(_, n)| n)
            .sum()
    }
}

impl Drop for TestDomain {
    fn drop(&mut self) {
        drop(self.node.take());
        let removed = remove_global_mgmt_files(&self.prefix);
        if std::thread::panicking() {
            return;
        }
        let removed = removed.expect("clean the domain's global_mgmt file");
        assert!(
            removed.len() <= 1,
            "expected at most one global_mgmt file, removed {removed:?}"
        );
        let left = shm_files(&self.prefix).expect("list /dev/shm");
        assert!(left.is_empty(), "domain {} left {left:?}", self.prefix);
    }
}

pub mod samples;
