//! What can go wrong writing or reading a recording. Every error names the file; reading errors
//! also name the byte offset and, for a message, the channel.

use std::path::PathBuf;

/// Writing a recording failed.
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    /// The file could not be created.
    #[error("recording {path}: cannot create it: {source}")]
    Create {
        /// The file.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// The MCAP writer failed (usually an I/O error: disk full, file gone).
    #[error("recording {path}: {what}: {source}")]
    Mcap {
        /// The file (or `<stream>`).
        path: String,
        /// What was being written (`message on /arm/left/setpoint`, `flush`, `config`…).
        what: String,
        /// The writer's error.
        source: mcap::McapError,
    },
    /// A record could not be serialised (cannot happen for the crate's own records; kept so a
    /// failure is an error, not a panic).
    #[error("recording {path}: cannot encode {what}: {reason}")]
    Encode {
        /// The file.
        path: String,
        /// What.
        what: String,
        /// Why.
        reason: String,
    },
    /// The recorder was used after an earlier error left the file in an unknown state.
    #[error("recording {path}: an earlier write failed; the recorder no longer writes")]
    Poisoned {
        /// The file.
        path: String,
    },
}

/// Reading a recording failed (a file that is only truncated is *not* an error: see
/// [`crate::ReadWarning::Truncated`]).
#[derive(Debug, thiserror::Error)]
pub enum ReadError {
    /// The file could not be opened or read.
    #[error("recording {path}: cannot read it: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// The file does not start with the MCAP magic.
    #[error(
        "recording {path}: not an MCAP file (starts with {found:02x?}, expected {expected:02x?})"
    )]
    NotMcap {
        /// The file.
        path: PathBuf,
        /// Its first bytes.
        found: Vec<u8>,
        /// The MCAP magic.
        expected: Vec<u8>,
    },
    /// A complete record could not be parsed.
    #[error("recording {path}: record 0x{opcode:02x} at byte {offset} is malformed: {reason}")]
    Record {
        /// The file.
        path: PathBuf,
        /// Byte offset of the record.
        offset: u64,
        /// Its opcode.
        opcode: u8,
        /// Why.
        reason: String,
    },
    /// A channel uses a schema or encoding this reader does not expect for its topic.
    #[error(
        "recording {path}: channel {topic} (defined at byte {offset}) has schema `{found}`, expected `{expected}`"
    )]
    WrongSchema {
        /// The file.
        path: PathBuf,
        /// The topic.
        topic: String,
        /// Byte offset of the record that defined it (the chunk's, for one inside a chunk).
        offset: u64,
        /// What was found (schema name and encodings).
        found: String,
        /// What was expected.
        expected: String,
    },
    /// A message names a channel that was never defined before it.
    #[error(
        "recording {path}: message at byte {offset} is on channel id {channel_id}, which is not defined before it"
    )]
    UnknownChannel {
        /// The file.
        path: PathBuf,
        /// Byte offset of the record (the chunk's, for a message inside a chunk).
        offset: u64,
        /// The channel id.
        channel_id: u16,
    },
    /// A message's payload does not parse as its channel's record.
    #[error(
        "recording {path}: message {sequence} on {topic} (log time {log_time_ns} ns, in the record at byte {offset}) does not parse: {reason}"
    )]
    Message {
        /// The file.
        path: PathBuf,
        /// The topic.
        topic: String,
        /// Byte offset of the record (the chunk's, for a message inside a chunk).
        offset: u64,
        /// The message's sequence number.
        sequence: u32,
        /// Its log time.
        log_time_ns: u64,
        /// The JSON error (line and column within the payload).
        reason: String,
    },
    /// The `bilbo.episode` metadata is malformed.
    #[error("recording {path}: metadata `{name}` at byte {offset}: key `{key}`: {reason}")]
    Metadata {
        /// The file.
        path: PathBuf,
        /// The metadata record's name.
        name: String,
        /// Byte offset.
        offset: u64,
        /// The key.
        key: String,
        /// Why.
        reason: String,
    },
}
