//! How a recording is written: flush policy, chunk size, compression.
//!
//! # Flushing (kill -9 safety)
//!
//! Messages go into an MCAP chunk that is streamed to the file as it grows; only a *finished*
//! chunk (its header patched with lengths and CRC, its message indexes written after it) is
//! readable. [`crate::Recorder`] finishes the chunk and flushes the file:
//!
//! - after [`RecorderOptions::flush_messages`] messages (checked on every write), and
//! - in [`crate::Recorder::flush_if_due`] when [`RecorderOptions::flush_interval_ns`] has
//!   passed since the last flush. The library has no clock: the recorder thread must call
//!   `flush_if_due(now)` at least that often (e.g. every time it has drained its ring), or the
//!   time bound does not hold.
//!
//! A process killed at any moment therefore loses at most the messages since the last flush:
//! at most `flush_interval_ns` of data, at most `flush_messages` messages. A flush hands the data
//! to the kernel (`write`), which is enough for a killed process; surviving a power loss would
//! also need `fsync`, which this does not do.
//!
//! # Compression
//!
//! zstd (level 1, single-threaded) or none. zstd because the JSON of 1 kHz joint vectors
//! compresses several-fold at the same write speed (`docs/realtime.md`, "Recording", has the
//! figures; `benches/write.rs` measures them), which matters at ~4 000 messages/s; a higher level
//! gains nothing. It costs one C library build (zstd-sys) and negligible CPU at these rates.
//! Compression has no bearing on kill safety: a compressed chunk and an uncompressed one are both
//! readable exactly when finished. lz4 is not compiled in (it would add a second C library for a
//! worse ratio). Single-threaded, because zstd's
//! worker threads would compete with the control's real-time threads for the two cores.

/// Chunk compression.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Compression {
    /// Uncompressed chunks.
    None,
    /// zstd at this level (1–19; 1 is fastest).
    Zstd {
        /// Compression level.
        level: u32,
    },
}

/// The recorder's settings. See the module docs for what they guarantee.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RecorderOptions {
    /// Flush at least this often (ns), provided `flush_if_due` is called (default 100 ms).
    pub flush_interval_ns: u64,
    /// Flush after this many messages (default 1 000, a quarter second at 4 000 messages/s).
    pub flush_messages: u32,
    /// Finish a chunk once its uncompressed size exceeds this (bytes; default 1 MiB). Bounds the
    /// writer's memory along with the flush policy. The reader refuses chunks over
    /// [`crate::reader::MAX_CHUNK_BYTES`] (256 MiB).
    pub chunk_size_bytes: u64,
    /// Chunk compression (default zstd level 1).
    pub compression: Compression,
}

impl Default for RecorderOptions {
    fn default() -> Self {
        RecorderOptions {
            flush_interval_ns: 100_000_000,
            flush_messages: 1_000,
            chunk_size_bytes: 1 << 20,
            compression: Compression::Zstd { level: 1 },
        }
    }
}
