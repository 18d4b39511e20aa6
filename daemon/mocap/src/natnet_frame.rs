//! Frame-of-data decoding with the NatNet 4.0 frame suffix settled (`docs/natnet.md`).
//!
//! NatNet 4.0 (Motive 3.0) frames are read in the layout of NaturalPoint's NatNet SDK 4.0:
//! its `PacketClient.cpp` reads timecode, timestamp, the three high-resolution stamps, the
//! frame params and the end-of-data marker, with no precision timestamp, and its
//! `NatNetTypes.h` frame struct has no precision-timestamp fields; SDK 4.1 added both, gated
//! on "NatNet 4.1 and later". The `natnet` crate reads 4.0 the same way. NaturalPoint's
//! Python depacketizer (`natnetsdk` 4.1.1) disagrees: it reads the 8-byte precision
//! timestamp for every 4.x stream. The two layouts differ by exactly those 8 bytes before the
//! frame params and the end-of-data marker, so the length decides which one a 4.0 datagram
//! is in: a frame that parses strictly in the SDK 4.0 layout is that layout; one that parses
//! strictly only after taking out the 8 bytes before params and end marker carries a
//! precision timestamp. Accepting both costs nothing and keeps a stream from a writer that
//! followed the Python reader.
//!
//! Every other version (and a 4.0 datagram in neither exact layout) is parsed as before, with
//! [`ParsePolicy::Compatible`], so an extension a newer Motive appends inside a sized section
//! does not drop every frame.

use natnet::{FrameOfData, ParsePolicy, Version};

/// Bytes of the precision timestamp (u32 seconds, u32 fractional seconds).
const PRECISION_BYTES: usize = 8;
/// Bytes after the precision timestamp: i16 frame params, i32 end-of-data marker.
const TAIL_BYTES: usize = 6;

/// Which frame-suffix layout a datagram was in.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FrameSuffix {
    /// The layout of the negotiated version as the NatNet C/C++ SDK reads it.
    AsVersion,
    /// A NatNet 4.0 frame carrying the 8-byte precision timestamp before the frame params
    /// (the layout `natnetsdk` 4.1.1 reads for 4.0).
    PrecisionIn4_0,
}

/// A decoded frame and the suffix layout it was found in.
#[derive(Debug, Clone, PartialEq)]
pub struct DecodedFrame {
    /// The frame; for [`FrameSuffix::PrecisionIn4_0`] its precision timestamp is filled in.
    pub frame: FrameOfData,
    /// The suffix layout.
    pub suffix: FrameSuffix,
}

/// Decodes a frame-of-data datagram (header included) of a stream in `version`.
///
/// # Errors
/// The `natnet` crate's error (it names the offset and field) when the datagram is no
/// frame of `version`; for 4.0, the error of the compatible parse in the SDK 4.0 layout.
pub fn decode_frame(datagram: &[u8], version: Version) -> Result<DecodedFrame, natnet::Error> {
    if (version.major, version.minor) == (4, 0) {
        if let Ok(frame) = FrameOfData::parse_with_policy(datagram, version, ParsePolicy::Strict) {
            return Ok(DecodedFrame {
                frame,
                suffix: FrameSuffix::AsVersion,
            });
        }
        if let Some(frame) = precision_variant(datagram, version) {
            return Ok(DecodedFrame {
                frame,
                suffix: FrameSuffix::PrecisionIn4_0,
            });
        }
    }
    FrameOfData::parse_with_policy(datagram, version, ParsePolicy::Compatible).map(|frame| {
        DecodedFrame {
            frame,
            suffix: FrameSuffix::AsVersion,
        }
    })
}

/// The frame if `datagram` is exactly a 4.0 frame with 8 precision-timestamp bytes before
/// its frame params and end-of-data marker.
fn precision_variant(datagram: &[u8], version: Version) -> Option<FrameOfData> {
    let at = datagram.len().checked_sub(PRECISION_BYTES + TAIL_BYTES)?;
    let (head, rest) = datagram.split_at(at);
    let (precision, tail) = rest.split_at(PRECISION_BYTES);
    let mut without = Vec::with_capacity(head.len() + tail.len());
    without.extend_from_slice(head);
    without.extend_from_slice(tail);
    let mut frame = FrameOfData::parse_with_policy(&without, version, ParsePolicy::Strict).ok()?;
    let word = |i: usize| {
        u32::from_le_bytes([
            precision[i],
            precision[i + 1],
            precision[i + 2],
            precision[i + 3],
        ])
    };
    frame.timing.precision_timestamp_secs = word(0);
    frame.timing.precision_timestamp_fractional_secs = word(4);
    Some(frame)
}
