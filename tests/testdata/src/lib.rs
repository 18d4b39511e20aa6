//! Where the real data lives for tests: `$BILBO_DATA_DIR`, else the data folder beside the
//! checkout (`../shared/data` from the workspace root). The data is never copied into the
//! project.
//!
//! Tests that need it call [`data_dir`] (or [`data_file`]): when the folder is absent the test is
//! skipped with a message on stderr, except under `CI=true`, where CI always has the data and its
//! absence must fail loudly rather than turn every golden test into a silent pass.

mod alloc_count;

pub use alloc_count::{CountingAllocator, allocations_in, allocations_with};

use std::path::{Path, PathBuf};

/// The candidate folder, whether or not it exists.
pub fn data_dir_candidate() -> PathBuf {
    if let Some(dir) = std::env::var_os("BILBO_DATA_DIR") {
        return PathBuf::from(dir);
    }
    workspace_root().join("..").join("shared").join("data")
}

/// The workspace root, found from this crate's manifest (tests/testdata → two levels up).
pub fn workspace_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..").join("..")
}

fn in_ci() -> bool {
    std::env::var("CI")
        .map(|v| v == "true" || v == "1")
        .unwrap_or(false)
}

/// The data folder, or `None` (with a "skipped" message) when it is absent outside CI.
///
/// # Panics
/// Under `CI=true` when the folder is absent: a missing data set in CI is a broken set-up.
pub fn data_dir(test: &str) -> Option<PathBuf> {
    let dir = data_dir_candidate();
    if dir.is_dir() {
        return Some(dir);
    }
    assert!(
        !in_ci(),
        "{test}: the real data folder {} is absent under CI=true (set BILBO_DATA_DIR or provide ../shared/data)",
        dir.display()
    );
    eprintln!(
        "SKIPPED {test}: the real data folder {} is absent (set BILBO_DATA_DIR to run it)",
        dir.display()
    );
    None
}

/// One file inside the data folder (e.g. `"bilbo-demo/10l_bag_flip.csv"`), with the same
/// skip/fail rule as [`data_dir`]; a folder that exists without the file is always a failure.
pub fn data_file(test: &str, relative: &str) -> Option<PathBuf> {
    let path = data_dir(test)?.join(relative);
    assert!(
        path.is_file(),
        "{test}: {} is missing from the data folder",
        path.display()
    );
    Some(path)
}
