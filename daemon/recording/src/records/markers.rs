//! `/markers`: one motion-capture frame.

use bilbo_shm_types::markers::TooManyMarkers;
use bilbo_shm_types::{MarkerFrame, MarkerSource, WIRE_VERSION};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use crate::codes::{code_of, name_of};
use crate::records::ToWireError;

/// A [`MarkerFrame`] as recorded: only the `count` markers in use (log time = `t_ns`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct MarkerFrameRecord {
    /// When the frame was captured (ns; for replay and sim the replayed time).
    pub t_ns: u64,
    /// The source's frame counter.
    pub frame_number: u64,
    /// `natnet`, `replay`, `sim`.
    pub source: String,
    /// Marker positions (m, mocap frame).
    #[serde(with = "crate::nullable::points")]
    #[schemars(with = "Vec<[Option<f64>; 3]>")]
    pub markers: Vec<[f64; 3]>,
}

impl From<&MarkerFrame> for MarkerFrameRecord {
    fn from(f: &MarkerFrame) -> Self {
        MarkerFrameRecord {
            t_ns: f.t_ns,
            frame_number: f.frame_number,
            source: name_of::<MarkerSource>(f.source),
            markers: f.points().to_vec(),
        }
    }
}

impl MarkerFrameRecord {
    /// The wire frame again (unused entries zero).
    pub fn to_wire(&self) -> Result<MarkerFrame, ToWireError> {
        let source = code_of::<MarkerSource>(&self.source)
            .map_err(|r| ToWireError::new("MarkerFrameRecord", "source", r))?;
        let mut f = MarkerFrame {
            version: WIRE_VERSION,
            ..MarkerFrame::default()
        };
        if self.markers.len() > f.markers.len() {
            let e = TooManyMarkers {
                count: self.markers.len(),
                capacity: f.markers.len(),
            };
            return Err(ToWireError::new(
                "MarkerFrameRecord",
                "markers",
                e.to_string(),
            ));
        }
        f.count = self.markers.len() as u32;
        f.frame_number = self.frame_number;
        f.t_ns = self.t_ns;
        f.source = source;
        f.markers[..self.markers.len()].copy_from_slice(&self.markers);
        Ok(f)
    }
}
