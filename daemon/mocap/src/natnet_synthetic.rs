//! NatNet datagrams written byte by byte from the NatNet SDK's documented layout, for synthetic
//! servers: the loopback tests of bilbo-natnet, and anyone who wants to feed it without Motive.
//!
//! Deliberately independent of the `natnet` crate's encoder, so that a test that writes here
//! and reads with the crate checks the crate's decoder against the SDK layout instead of against
//! itself. The layout (NatNet SDK 4.1 `PacketClient.cpp` / `NatNetClient.py`, bitstream ≥ 3.0;
//! all little-endian; NatNet 4.1 adds an `i32` byte size after every section count, an asset
//! section and the precision timestamp):
//!
//! ```text
//! u16 message id (7), u16 payload bytes
//! i32 frame number
//! marker sets     i32 n [i32 bytes]  n × (cstr name, i32 m, m × 3 f32)
//! other markers   i32 n [i32 bytes]  n × 3 f32
//! rigid bodies    i32 n [i32 bytes]  n × (i32 id, 3 f32 pos, 4 f32 quat, f32 error, i16 params)
//! skeletons       i32 0 [i32 0]
//! assets          (4.1 only) i32 0, i32 0
//! labeled markers i32 n [i32 bytes]  n × (i32 id, 3 f32 pos, f32 size, i16 params, f32 residual)
//! force plates    i32 0 [i32 0]
//! devices         i32 0 [i32 0]
//! u32 timecode, u32 timecode subframe, f64 timestamp,
//! u64 camera mid-exposure, u64 camera data received, u64 transmit,
//! (4.1 only) u32 precision seconds, u32 precision fraction,
//! i16 frame params, i32 end of data (0)
//! ```
//!
//! SERVERINFO (message id 1, the reply to NAT_CONNECT): `char name[256]`, `u8 app version[4]`,
//! `u8 NatNet version[4]`, `u64 high-resolution clock frequency`, `u16 data port`,
//! `u8 multicast`, `u8 multicast group[4]`.

/// One labeled-marker entry.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SyntheticMarker {
    /// Marker id.
    pub id: i32,
    /// Position (m).
    pub position: [f32; 3],
    /// `params` bits (0x01 occluded, 0x10 unlabeled).
    pub params: u16,
}

/// One rigid-body entry.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SyntheticRigidBody {
    /// Streaming id.
    pub id: i32,
    /// Position (m).
    pub position: [f32; 3],
    /// Orientation (qx, qy, qz, qw).
    pub orientation: [f32; 4],
}

/// The content of one frame-of-data datagram.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct SyntheticFrame {
    /// NatNet frame number.
    pub frame_number: i32,
    /// Marker sets (name, positions).
    pub marker_sets: Vec<(String, Vec<[f32; 3]>)>,
    /// Rigid bodies.
    pub rigid_bodies: Vec<SyntheticRigidBody>,
    /// The labeled-marker list (labeled and unlabeled).
    pub labeled_markers: Vec<SyntheticMarker>,
    /// Software timestamp (s).
    pub timestamp_s: f64,
    /// Camera mid-exposure time (server clock ticks).
    pub camera_mid_exposure: u64,
    /// Transmit time (server clock ticks).
    pub transmit: u64,
}

/// The NatNet bitstream layouts this writer produces.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SyntheticLayout {
    /// NatNet 3.0, 3.1 and 4.0 (count-only sections).
    V3,
    /// NatNet 4.1 (sized sections, assets, precision timestamp).
    V4_1,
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
    fn len_i32(n: usize) -> i32 {
        i32::try_from(n).unwrap_or(i32::MAX)
    }
    /// A section: count, (4.1) its body size, then the body.
    fn section(&mut self, layout: SyntheticLayout, count: usize, body: Bytes) {
        self.i32(Self::len_i32(count));
        if layout == SyntheticLayout::V4_1 {
            self.i32(Self::len_i32(body.0.len()));
        }
        self.0.extend_from_slice(&body.0);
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
            sets.i32(Bytes::len_i32(markers.len()));
            for m in markers {
                m.iter().for_each(|&c| sets.f32(c));
            }
        }
        p.section(layout, self.marker_sets.len(), sets);
        p.section(layout, 0, Bytes::default()); // other (legacy unlabeled) markers

        let mut bodies = Bytes::default();
        for b in &self.rigid_bodies {
            bodies.i32(b.id);
            b.position.iter().for_each(|&c| bodies.f32(c));
            b.orientation.iter().for_each(|&c| bodies.f32(c));
            bodies.f32(0.0002); // mean marker error
            bodies.u16(0x01); // tracking valid
        }
        p.section(layout, self.rigid_bodies.len(), bodies);
        p.section(layout, 0, Bytes::default()); // skeletons
        if layout == SyntheticLayout::V4_1 {
            p.section(layout, 0, Bytes::default()); // assets
        }

        let mut markers = Bytes::default();
        for m in &self.labeled_markers {
            markers.i32(m.id);
            m.position.iter().for_each(|&c| markers.f32(c));
            markers.f32(0.014); // size (diameter, m)
            markers.u16(m.params);
            markers.f32(0.0001); // residual
        }
        p.section(layout, self.labeled_markers.len(), markers);
        p.section(layout, 0, Bytes::default()); // force plates
        p.section(layout, 0, Bytes::default()); // devices

        p.u32(0); // timecode
        p.u32(0); // timecode subframe
        p.f64(self.timestamp_s);
        p.u64(self.camera_mid_exposure);
        p.u64(self.camera_mid_exposure); // camera data received
        p.u64(self.transmit);
        if layout == SyntheticLayout::V4_1 {
            p.u32(0);
            p.u32(0);
        }
        p.u16(0); // frame params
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
