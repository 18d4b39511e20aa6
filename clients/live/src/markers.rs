//! The marker cloud as the live view shows it (`/bilbo/markers`, a Foxglove `PointCloud` in the
//! `mocap` frame), and where that frame sits in a Z-up `world`.
//!
//! A `PointCloud` carries its points as packed bytes described by named fields. The markers go
//! out as three little-endian `f64`s per point (x, y, z in metres, the mocap source's own
//! numbers, unconverted), so the cloud is exactly what perception measured.
//!
//! Motion capture is Y-up (Motive's default, and what bilbo-perception expects); Foxglove's 3D
//! panel is Z-up. [`MOCAP_IN_WORLD`] is the rotation of +90° about X that stands the mocap
//! frame up in a `world` frame, so with display frame `world` the bag's opening faces up. It is
//! an orientation for viewing only, not the calibrated mocap→robot transform.

use bilbo_shm_types::{MarkerFrame, MarkerSource, WireError};

/// The Foxglove frame id of the marker cloud.
pub const MOCAP_FRAME: &str = "mocap";
/// The Z-up frame the mocap frame is shown in.
pub const WORLD_FRAME: &str = "world";
/// Bytes per point: x, y, z as `f64`.
pub const POINT_STRIDE: u32 = 24;
/// The point fields and their byte offsets inside a point.
pub const POINT_FIELDS: [(&str, u32); 3] = [("x", 0), ("y", 8), ("z", 16)];
/// The rotation of the mocap frame in the world frame as a quaternion (x, y, z, w): +90° about
/// X, which takes mocap's up axis (+Y) to world's up axis (+Z).
pub const MOCAP_IN_WORLD: [f64; 4] = [
    std::f64::consts::FRAC_1_SQRT_2,
    0.0,
    0.0,
    std::f64::consts::FRAC_1_SQRT_2,
];

/// One marker frame, packed for a `PointCloud`.
#[derive(Debug, Clone, PartialEq)]
pub struct MarkerCloud {
    /// The source's frame counter.
    pub frame_number: u64,
    /// When it was captured (CLOCK_MONOTONIC, ns; replayed time for replay and simulation).
    pub t_ns: u64,
    /// `natnet`, `replay` or `sim`.
    pub source: &'static str,
    /// Markers in the frame.
    pub count: usize,
    /// `count` points of [`POINT_STRIDE`] bytes laid out as [`POINT_FIELDS`].
    pub data: Vec<u8>,
}

/// The packed cloud of a marker frame, or why the frame is invalid.
pub fn marker_cloud(frame: &MarkerFrame) -> Result<MarkerCloud, WireError> {
    frame.validate()?;
    let points = frame.points();
    let mut data = Vec::with_capacity(points.len() * POINT_STRIDE as usize);
    for p in points {
        for c in p {
            data.extend_from_slice(&c.to_le_bytes());
        }
    }
    Ok(MarkerCloud {
        frame_number: frame.frame_number,
        t_ns: frame.t_ns,
        source: MarkerSource::from_code(frame.source).map_or("unknown", MarkerSource::name),
        count: points.len(),
        data,
    })
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]

    use super::*;

    /// Reads point `i`'s field at `offset` back out of the packed bytes.
    fn field(cloud: &MarkerCloud, i: usize, offset: u32) -> f64 {
        let at = i * POINT_STRIDE as usize + offset as usize;
        f64::from_le_bytes(cloud.data[at..at + 8].try_into().unwrap())
    }

    #[test]
    fn every_marker_is_packed_at_its_field_offsets() {
        let points = [[0.1, 0.2, 0.3], [-1.5, 2.25, -0.125], [4.0, 0.0, -3.0]];
        let frame = MarkerFrame::from_points(17, 99, MarkerSource::Sim, &points).unwrap();
        let cloud = marker_cloud(&frame).unwrap();
        assert_eq!((cloud.frame_number, cloud.t_ns, cloud.count), (17, 99, 3));
        assert_eq!(cloud.source, "sim");
        assert_eq!(cloud.data.len(), 3 * POINT_STRIDE as usize);
        for (i, p) in points.iter().enumerate() {
            for (axis, (_, offset)) in POINT_FIELDS.iter().enumerate() {
                assert_eq!(field(&cloud, i, *offset), p[axis], "point {i} axis {axis}");
            }
        }
    }

    #[test]
    fn an_empty_frame_is_an_empty_cloud() {
        let frame = MarkerFrame::from_points(1, 2, MarkerSource::NatNet, &[]).unwrap();
        let cloud = marker_cloud(&frame).unwrap();
        assert_eq!(cloud.count, 0);
        assert!(cloud.data.is_empty());
    }

    #[test]
    fn corrupt_frames_are_rejected() {
        let mut frame =
            MarkerFrame::from_points(1, 2, MarkerSource::Replay, &[[0.0, 0.0, 0.0]]).unwrap();
        frame.count = 10_000;
        let e = marker_cloud(&frame).unwrap_err();
        assert!(e.to_string().contains("count"), "{e}");
        let mut frame =
            MarkerFrame::from_points(1, 2, MarkerSource::Replay, &[[0.0, f64::NAN, 0.0]]).unwrap();
        assert!(marker_cloud(&frame).is_err());
        frame.markers[0][1] = 0.0;
        frame.source = 0;
        assert!(marker_cloud(&frame).is_err());
    }

    /// Rotates `v` by the unit quaternion `q` = (x, y, z, w).
    fn rotate(q: [f64; 4], v: [f64; 3]) -> [f64; 3] {
        let [x, y, z, w] = q;
        // v' = v + 2w(u × v) + 2u × (u × v), u = (x, y, z).
        let cross = |a: [f64; 3], b: [f64; 3]| {
            [
                a[1] * b[2] - a[2] * b[1],
                a[2] * b[0] - a[0] * b[2],
                a[0] * b[1] - a[1] * b[0],
            ]
        };
        let u = [x, y, z];
        let t = cross(u, v);
        let tt = cross(u, t);
        [0, 1, 2].map(|i| v[i] + 2.0 * w * t[i] + 2.0 * tt[i])
    }

    #[test]
    fn mocap_up_is_world_up() {
        let norm: f64 = MOCAP_IN_WORLD.iter().map(|c| c * c).sum();
        assert!((norm - 1.0).abs() < 1e-12);
        let up = rotate(MOCAP_IN_WORLD, [0.0, 1.0, 0.0]);
        let expected = [0.0, 0.0, 1.0];
        for i in 0..3 {
            assert!((up[i] - expected[i]).abs() < 1e-12, "{up:?}");
        }
        // Mocap's X stays the world's X.
        let x = rotate(MOCAP_IN_WORLD, [1.0, 0.0, 0.0]);
        assert!((x[0] - 1.0).abs() < 1e-12 && x[1].abs() < 1e-12 && x[2].abs() < 1e-12);
    }
}
