//! Errors reading trajectories and demonstrations: file, line, column and why.

use std::path::PathBuf;

/// A trajectory or demonstration file that cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum TrajectoryError {
    /// The file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// A cell or row is malformed.
    #[error("{path}:{line}:{column}: {reason}")]
    Malformed {
        /// The file.
        path: PathBuf,
        /// 1-based line.
        line: usize,
        /// 1-based column (field index), 0 when the whole row is at fault.
        column: usize,
        /// What is wrong.
        reason: String,
    },
    /// The file is well-formed but unusable as a whole.
    #[error("{path}: {reason}")]
    Unusable {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
}
