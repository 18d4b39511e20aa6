//! NatNet datagrams written byte by byte from the NatNet SDK's documented layout, for synthetic
//! servers: the loopback tests of bilbo-natnet, and anyone who wants to feed it without Motive.
//!
//! Deliberately independent of the `natnet` crate's encoder, so that a test that writes here
//! and reads with the crate checks the crate's decoder against the SDK layout instead of against
//! itself. The layout (NatNet SDK 4.0 and 4.1 `PacketClient.cpp`, bitstream ≥ 3.0; all
//! little-endian; NatNet 4.1 adds an `i32` byte size after every section count, an asset
//! section and the precision timestamp; `docs/natnet.md` has the sources):
//!
//! ```text
//! u16 message id (7), u16 payload bytes
//! i32 frame number
//! marker sets     i32 n [i32 bytes]  n × (cstr name, i32 m, m × 3 f32)
//! other markers   i32 n [i32 bytes]  n × 3 f32
//! rigid bodies    i32 n [i32 bytes]  n × rigid body
//!                 (rigid body = i32 id, 3 f32 pos, 4 f32 quat, f32 error, i16 params)
//! skeletons       i32 n [i32 bytes]  n × (i32 id, i32 m, m × rigid body)
//! assets          (4.1 only) i32 n, i32 bytes, n × (i32 id, i32 m, m × rigid body,
//!                                                   i32 k, k × labeled marker)
//! labeled markers i32 n [i32 bytes]  n × labeled marker
//!                 (labeled marker = i32 id, 3 f32 pos, f32 size, i16 params, f32 residual)
//! force plates    i32 0 [i32 0]
//! devices         i32 0 [i32 0]
//! u32 timecode, u32 timecode subframe, f64 timestamp,
//! u64 camera mid-exposure, u64 camera data received, u64 transmit,
//! (4.1; and 4.0 as natnetsdk reads it) u32 precision seconds, u32 precision fraction,
//! i16 frame params, i32 end of data (0)
//! ```
//!
//! SERVERINFO (message id 1, the reply to NAT_CONNECT): `char name[256]`, `u8 app version[4]`,
//! `u8 NatNet version[4]`, `u64 high-resolution clock frequency`, `u16 data port`,
//! `u8 multicast`, `u8 multicast group[4]`.

/// One labeled-marker entry (size 14 mm and residual 0.1 mm, as a lab's markers).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SyntheticMarker {
    /// Marker id.
    pub id: i32,
    /// Position (m).
    pub position: [f32; 3],
    /// `params` bits (0x01 occluded, 0x10 unlabeled).
    pub params: u16,
}

/// The size written for every labeled marker (diameter, m).
pub const MARKER_SIZE_M: f32 = 0.014;
/// The residual written for every labeled marker (m).
pub const MARKER_RESIDUAL_M: f32 = 0.0001;

/// One rigid-body entry.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SyntheticRigidBody {
    /// Streaming id.
    pub id: i32,
    /// Position (m).
    pub position: [f32; 3],
    /// Orientation (qx, qy, qz, qw).
    pub orientation: [f32; 4],
    /// Mean marker error (m).
    pub mean_error: f32,
    /// `params` bits (0x01 tracking valid).
    pub params: u16,
}

impl Default for SyntheticRigidBody {
    /// A tracked body at the origin with Motive's typical 0.2 mm mean marker error.
    fn default() -> Self {
        SyntheticRigidBody {
            id: 1,
            position: [0.0; 3],
            orientation: [0.0, 0.0, 0.0, 1.0],
            mean_error: 0.0002,
            params: 0x01,
        }
    }
}

/// One asset entry (NatNet 4.1): its rigid bodies and markers.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct SyntheticAsset {
    /// Asset id.
    pub id: i32,
    /// Rigid bodies.
    pub rigid_bodies: Vec<SyntheticRigidBody>,
    /// Markers (written like labeled markers).
    pub markers: Vec<SyntheticMarker>,
}

/// The content of one frame-of-data datagram.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct SyntheticFrame {
    /// NatNet frame number.
    pub frame_number: i32,
    /// Marker sets (name, positions).
    pub marker_sets: Vec<(String, Vec<[f32; 3]>)>,
    /// The legacy "other markers" list.
    pub other_markers: Vec<[f32; 3]>,
    /// Rigid bodies.
    pub rigid_bodies: Vec<SyntheticRigidBody>,
    /// Skeletons (id, rigid bodies).
    pub skeletons: Vec<(i32, Vec<SyntheticRigidBody>)>,
    /// Assets; written only in [`SyntheticLayout::V4_1`] (no other layout has the section).
    pub assets: Vec<SyntheticAsset>,
    /// The labeled-marker list (labeled and unlabeled).
    pub labeled_markers: Vec<SyntheticMarker>,
    /// SMPTE timecode and subframe.
    pub timecode: (u32, u32),
    /// Software timestamp (s).
    pub timestamp_s: f64,
    /// Camera mid-exposure time (server clock ticks).
    pub camera_mid_exposure: u64,
    /// Camera data received time (server clock ticks).
    pub camera_data_received: u64,
    /// Transmit time (server clock ticks).
    pub transmit: u64,
    /// Precision timestamp (seconds, fractional seconds); written only in the layouts that
    /// have it.
    pub precision_timestamp: (u32, u32),
    /// Frame params (0x01 recording, 0x02 tracked models changed).
    pub params: u16,
}

/// The NatNet bitstream layouts this writer produces.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SyntheticLayout {
    /// NatNet 3.0, 3.1 and 4.0 as the NatNet SDK 4.0 `PacketClient.cpp` reads them
    /// (count-only sections, no precision timestamp).
    V3,
    /// NatNet 4.0 as `natnetsdk` 4.1.1 (NaturalPoint's Python depacketizer) reads it: the V3
    /// layout plus the 8-byte precision timestamp before the frame params.
    V4_0WithPrecision,
    /// NatNet 4.1 (sized sections, assets, precision timestamp).
    V4_1,
}

impl SyntheticLayout {
    fn sized(self) -> bool {
        self == SyntheticLayout::V4_1
    }
    fn precision(self) -> bool {
        self != SyntheticLayout::V3
    }
}

#[derive(Default)]
struct Bytes(Vec<u8>);

impl Bytes {
    fn i32(&mut self, v: i32) {
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    fn u16(&mut self, v: u16) {
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    fn u32(&mut self, v: u32) {
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    fn u64(&mut self, v: u64) {
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    fn f32(&mut self, v: f32) {
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    fn f64(&mut self, v: f64) {
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    fn f32s(&mut self, v: &[f32]) {
        v.iter().for_each(|&c| self.f32(c));
    }
    fn len_i32(n: usize) -> i32 {
        i32::try_from(n).unwrap_or(i32::MAX)
    }
    fn count(&mut self, n: usize) {
        self.i32(Self::len_i32(n));
    }
    /// A section: count, (4.1) its body size, then the body.
    fn section(&mut self, layout: SyntheticLayout, count: usize, body: Bytes) {
        self.count(count);
        if layout.sized() {
            self.i32(Self::len_i32(body.0.len()));
        }
        self.0.extend_from_slice(&body.0);
    }
    fn rigid_body(&mut self, b: &SyntheticRigidBody) {
        self.i32(b.id);
        self.f32s(&b.position);
        self.f32s(&b.orientation);
        self.f32(b.mean_error);
        self.u16(b.params);
    }
    fn marker(&mut self, m: &SyntheticMarker) {
        self.i32(m.id);
        self.f32s(&m.position);
        self.f32(MARKER_SIZE_M);
        self.u16(m.params);
        self.f32(MARKER_RESIDUAL_M);
    }
}

/// The 4-byte header plus `payload`.
fn message(id: u16, payload: Vec<u8>) -> Vec<u8> {
    let mut out = Vec::with_capacity(4 + payload.len());
    out.extend_from_slice(&id.to_le_bytes());
    out.extend_from_slice(
        &u16::try_from(payload.len())
            .unwrap_or(u16::MAX)
            .to_le_bytes(),
    );
    out.extend_from_slice(&payload);
    out
}

impl SyntheticFrame {
    /// The frame-of-data datagram (header included) in `layout`.
    pub fn datagram(&self, layout: SyntheticLayout) -> Vec<u8> {
        let mut p = Bytes::default();
        p.i32(self.frame_number);

        let mut sets = Bytes::default();
        for (name, markers) in &self.marker_sets {
            sets.0.extend_from_slice(name.as_bytes());
            sets.0.push(0);
            sets.count(markers.len());
            markers.iter().for_each(|m| sets.f32s(m));
        }
        p.section(layout, self.marker_sets.len(), sets);

        let mut other = Bytes::default();
        self.other_markers.iter().for_each(|m| other.f32s(m));
        p.section(layout, self.other_markers.len(), other);

        let mut bodies = Bytes::default();
        self.rigid_bodies.iter().for_each(|b| bodies.rigid_body(b));
        p.section(layout, self.rigid_bodies.len(), bodies);

        let mut skeletons = Bytes::default();
        for (id, bodies) in &self.skeletons {
            skeletons.i32(*id);
            skeletons.count(bodies.len());
            bodies.iter().for_each(|b| skeletons.rigid_body(b));
        }
        p.section(layout, self.skeletons.len(), skeletons);

        if layout == SyntheticLayout::V4_1 {
            let mut assets = Bytes::default();
            for a in &self.assets {
                assets.i32(a.id);
                assets.count(a.rigid_bodies.len());
                a.rigid_bodies.iter().for_each(|b| assets.rigid_body(b));
                assets.count(a.markers.len());
                a.markers.iter().for_each(|m| assets.marker(m));
            }
            p.section(layout, self.assets.len(), assets);
        }

        let mut markers = Bytes::default();
        self.labeled_markers.iter().for_each(|m| markers.marker(m));
        p.section(layout, self.labeled_markers.len(), markers);
        p.section(layout, 0, Bytes::default()); // force plates
        p.section(layout, 0, Bytes::default()); // devices

        p.u32(self.timecode.0);
        p.u32(self.timecode.1);
        p.f64(self.timestamp_s);
        p.u64(self.camera_mid_exposure);
        p.u64(self.camera_data_received);
        p.u64(self.transmit);
        if layout.precision() {
            p.u32(self.precision_timestamp.0);
            p.u32(self.precision_timestamp.1);
        }
        p.u16(self.params);
        p.i32(0); // end of data
        message(7, p.0)
    }
}

/// The SERVERINFO datagram a server answers NAT_CONNECT with.
pub fn server_info_datagram(
    application: &str,
    natnet_version: [u8; 4],
    high_res_clock_frequency: u64,
    data_port: u16,
    multicast_group: Option<[u8; 4]>,
) -> Vec<u8> {
    let mut p = Bytes::default();
    let mut name = [0u8; 256];
    let n = application.len().min(255);
    name[..n].copy_from_slice(&application.as_bytes()[..n]);
    p.0.extend_from_slice(&name);
    p.0.extend_from_slice(&[3, 1, 0, 0]); // application version
    p.0.extend_from_slice(&natnet_version);
    p.u64(high_res_clock_frequency);
    p.u16(data_port);
    p.0.push(u8::from(multicast_group.is_some()));
    p.0.extend_from_slice(&multicast_group.unwrap_or([0; 4]));
    message(1, p.0)
}
