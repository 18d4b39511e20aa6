//! One motion-capture frame of marker positions.
//!
//! The mocap source (NatNet, file replay or the bag simulation) publishes one [`MarkerFrame`]
//! per frame on `<prefix>/v1/markers`; bilbo-perception turns it into [`crate::BagMetricsMsg`].
//!
//! Fixed array, not a slice service: a BILBO bag carries 30–100 markers, so
//! [`MAX_MARKERS`] = 512 leaves ample room and a frame is a fixed 12.3 KB. A slice service would
//! save a few KB per chunk but brings the per-publisher `initial_max_slice_len` sizing, the
//! Python `Slice.len()` trap (#1533) and a user header, for nothing: at 120–360 Hz and 12 KB the
//! copy and the one allocation per loan in the (non-real-time) mocap process do not matter.
//! Every used coordinate must be finite: a source drops occluded or non-finite markers before
//! publishing (it knows why they are missing; a NaN on the wire only says that something broke).
//! Only the first `count` entries are meaningful; writers should zero the rest
//! ([`MarkerFrame::from_points`] does), readers must ignore them.

use iceoryx2::prelude::ZeroCopySend;

use crate::bounds::MAX_ABS_MARKER_M;
use crate::codes::wire_code;
use crate::error::{Field, WireError};
use crate::{WIRE_VERSION, validate};

/// Capacity of a marker frame.
pub const MAX_MARKERS: usize = 512;

wire_code! {
    /// Where the frame came from.
    pub enum MarkerSource: "marker source" {
        /// Live OptiTrack over NatNet.
        NatNet = 1, "natnet";
        /// Replay of a recorded file.
        Replay = 2, "replay";
        /// The simulated bag.
        Sim = 3, "sim";
    }
}

/// Why points cannot be put into a [`MarkerFrame`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("{count} markers do not fit a frame of {capacity}")]
pub struct TooManyMarkers {
    /// Markers offered.
    pub count: usize,
    /// [`MAX_MARKERS`].
    pub capacity: usize,
}

/// One frame of marker positions (m, in the mocap frame; the robot-frame transform is
/// perception's job).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("bilbo::v1::MarkerFrame")]
pub struct MarkerFrame {
    /// [`WIRE_VERSION`].
    pub version: u32,
    /// Markers in use (≤ [`MAX_MARKERS`]).
    pub count: u32,
    /// The source's frame counter.
    pub frame_number: u64,
    /// When the frame was captured (CLOCK_MONOTONIC, ns; for replay/sim the replayed time).
    pub t_ns: u64,
    /// [`MarkerSource`] code.
    pub source: u8,
    /// Zero.
    pub reserved: [u8; 7],
    /// Marker positions (x, y, z) in metres; entries from `count` on are ignored.
    pub markers: [[f64; 3]; MAX_MARKERS],
}

const _: () = assert!(size_of::<MarkerFrame>() == 4 + 4 + 8 + 8 + 8 + MAX_MARKERS * 24);

impl Default for MarkerFrame {
    fn default() -> Self {
        MarkerFrame {
            version: WIRE_VERSION,
            count: 0,
            frame_number: 0,
            t_ns: 0,
            source: 0,
            reserved: [0; 7],
            markers: [[0.0; 3]; MAX_MARKERS],
        }
    }
}

impl MarkerFrame {
    /// A frame holding `points` (unused entries zero), or an error if they do not fit.
    pub fn from_points(
        frame_number: u64,
        t_ns: u64,
        source: MarkerSource,
        points: &[[f64; 3]],
    ) -> Result<Self, TooManyMarkers> {
        if points.len() > MAX_MARKERS {
            return Err(TooManyMarkers {
                count: points.len(),
                capacity: MAX_MARKERS,
            });
        }
        let mut f = MarkerFrame {
            count: points.len() as u32,
            frame_number,
            t_ns,
            source: source.code(),
            ..MarkerFrame::default()
        };
        f.markers[..points.len()].copy_from_slice(points);
        Ok(f)
    }

    /// The markers in use. Call after [`MarkerFrame::validate`]; a corrupt `count` is clamped
    /// to the capacity here only so that this accessor can never panic.
    pub fn points(&self) -> &[[f64; 3]] {
        &self.markers[..(self.count as usize).min(MAX_MARKERS)]
    }

    /// Checks version, source, count against capacity, and every used coordinate.
    pub fn validate(&self) -> Result<(), WireError> {
        const TY: &str = "MarkerFrame";
        validate::version(TY, self.version)?;
        MarkerSource::decode(self.source, Field::new(TY, "source"))?;
        validate::reserved(Field::new(TY, "reserved"), &self.reserved)?;
        if self.count as usize > MAX_MARKERS {
            return Err(WireError::OverCapacity {
                at: Field::new(TY, "count"),
                count: u64::from(self.count),
                capacity: MAX_MARKERS as u64,
            });
        }
        for (i, p) in self.points().iter().enumerate() {
            for &c in p {
                validate::number(
                    Field::new(TY, "markers").at(i),
                    c,
                    -MAX_ABS_MARKER_M,
                    MAX_ABS_MARKER_M,
                )?;
            }
        }
        Ok(())
    }
}
