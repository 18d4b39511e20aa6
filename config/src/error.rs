//! Configuration errors: always name the source (file, override or the embedded defaults), the
//! key, the offending value and what was expected.

use std::path::PathBuf;

/// A configuration that cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    /// The file could not be read.
    #[error("config file {path}: cannot read it: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// The file is not valid TOML.
    #[error("config file {path}: not valid TOML at line {line}, column {column}: {message}")]
    Syntax {
        /// The file.
        path: PathBuf,
        /// 1-based line.
        line: usize,
        /// 1-based column.
        column: usize,
        /// The parser's message.
        message: String,
    },
    /// `--profile` names no embedded profile.
    #[error("unknown configuration profile `{name}` (known profiles: {known})")]
    UnknownProfile {
        /// The name as given.
        name: String,
        /// The known names, comma-separated.
        known: String,
    },
    /// A `--set KEY=VALUE` override is malformed.
    #[error("override `{text}`: {reason}")]
    Override {
        /// The override as given.
        text: String,
        /// Why it is rejected.
        reason: String,
    },
    /// A key has a wrong value, is unknown or is missing.
    #[error("{origin}: key `{key}` = {value}: expected {expected}")]
    Value {
        /// Where the value came from: a file path, `--set`, or `embedded defaults`.
        origin: String,
        /// Dotted key path.
        key: String,
        /// The value as written (TOML syntax), or `(unknown key)` / `(missing)`.
        value: String,
        /// What would have been accepted.
        expected: String,
    },
}
