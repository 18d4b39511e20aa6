//! NatNet datagrams → marker frames: packets written byte by byte from the SDK layout
//! ([`bilbo_mocap::natnet_synthetic`]), read through [`NatNetStream`].
#![allow(clippy::unwrap_used)]

use std::net::{IpAddr, Ipv4Addr, SocketAddr};

use bilbo_mocap::natnet_synthetic::{
    SyntheticFrame, SyntheticLayout, SyntheticMarker, SyntheticRigidBody, server_info_datagram,
};
use bilbo_mocap::{
    Datagram, DatagramRejection, FrameDefect, FrameLimits, MARKER_OCCLUDED, MARKER_UNLABELED,
    MarkerSelection, NatNetStream, NatNetStreamConfig, NatNetStreamError, StreamFrame,
};
use natnet::{ParsePolicy, Version};
use proptest::prelude::*;

const SERVER: IpAddr = IpAddr::V4(Ipv4Addr::new(10, 0, 0, 5));
const FREQ: u64 = 10_000_000; // 10 MHz, Motive's usual high-resolution clock

fn from_server() -> SocketAddr {
    SocketAddr::new(SERVER, 1511)
}

fn config(version: Version) -> NatNetStreamConfig {
    NatNetStreamConfig {
        server: SERVER,
        version,
        high_res_clock_frequency: FREQ,
        markers: MarkerSelection::All,
        limits: FrameLimits {
            max_markers: 512,
            max_abs_coordinate_m: 100.0,
        },
        restart_gap_frames: 120,
    }
}

fn layout_of(version: Version) -> SyntheticLayout {
    if version == Version::V4_1 {
        SyntheticLayout::V4_1
    } else {
        SyntheticLayout::V3
    }
}

/// Five markers: two labeled, two unlabeled, one labeled but occluded.
fn frame(n: i32) -> SyntheticFrame {
    let m = |id, x: f32, params| SyntheticMarker {
        id,
        position: [x, 1.0 + 0.01 * (n % 10) as f32, -0.25],
        params,
    };
    SyntheticFrame {
        frame_number: n,
        marker_sets: vec![("bag".into(), vec![[0.1, 0.2, 0.3]])],
        rigid_bodies: vec![SyntheticRigidBody {
            id: 3,
            position: [0.5, 1.5, 0.0],
            orientation: [0.0, 0.0, 0.0, 1.0],
            ..SyntheticRigidBody::default()
        }],
        labeled_markers: vec![
            m(65537, 0.1, 0),
            m(1001, 0.2, MARKER_UNLABELED),
            m(65538, 0.3, MARKER_OCCLUDED),
            m(1002, 0.4, MARKER_UNLABELED),
            m(65539, 0.5, 0x04), // model-solved, visible
        ],
        timestamp_s: f64::from(n) / 120.0,
        camera_mid_exposure: 1_000_000,
        transmit: 1_020_000, // 2 ms after mid-exposure at 10 MHz
        ..SyntheticFrame::default()
    }
}

fn accepted(result: Result<Datagram, DatagramRejection>) -> StreamFrame {
    match result {
        Ok(Datagram::Frame(f)) => f,
        other => panic!("expected a frame, got {other:?}"),
    }
}

fn xs(f: &StreamFrame) -> Vec<f64> {
    f.points.iter().map(|p| p[0]).collect()
}

#[test]
fn sdk_layout_packets_decode_in_every_supported_version() {
    for version in [
        Version::new(3, 0, 0, 0),
        Version::new(3, 1, 0, 0),
        Version::new(4, 0, 0, 0),
        Version::V4_1,
    ] {
        let bytes = frame(7).datagram(layout_of(version));
        // The hand-written layout is exact: the crate's strict policy finds no residue.
        natnet::FrameOfData::parse_with_policy(&bytes, version, ParsePolicy::Strict)
            .unwrap_or_else(|e| panic!("{version}: {e}"));
        let mut stream = NatNetStream::new(config(version)).unwrap();
        let f = accepted(stream.accept(&bytes, from_server(), 5_000_000_000));
        assert_eq!((f.frame_number, f.natnet_frame_number), (7, 7), "{version}");
        // Every visible entry of the labeled-marker list in order, occluded one skipped,
        // f32 widened exactly; marker sets and rigid bodies are not markers of the cloud.
        assert_eq!(
            f.points,
            [0.1f32, 0.2, 0.4, 0.5]
                .iter()
                .map(|&x| [f64::from(x), f64::from(1.07f32), f64::from(-0.25f32)])
                .collect::<Vec<_>>(),
            "{version}"
        );
        assert_eq!(f.occluded_skipped, 1);
        assert_eq!(f.server_latency_ns, Some(2_000_000));
        assert_eq!(f.t_ns, 5_000_000_000 - 2_000_000);
        assert_eq!(stream.counts().frames, 1);
        assert_eq!(stream.counts().occluded_skipped, 1);
    }
}

/// NatNet 4.0 in both suffix layouts (docs/natnet.md): the SDK 4.0 one, and with the 8-byte
/// precision timestamp natnetsdk reads; the length decides, the markers are the same.
#[test]
fn natnet_4_0_frames_decode_with_or_without_the_precision_timestamp() {
    let v40 = Version::new(4, 0, 0, 0);
    let mut f = frame(7);
    f.precision_timestamp = (1_766_500_000, 12_345);
    f.params = 0x01;
    let sdk = f.datagram(SyntheticLayout::V3);
    let with_precision = f.datagram(SyntheticLayout::V4_0WithPrecision);
    assert_eq!(with_precision.len(), sdk.len() + 8);

    let a = bilbo_mocap::decode_frame(&sdk, v40).unwrap();
    assert_eq!(a.suffix, bilbo_mocap::FrameSuffix::AsVersion);
    assert_eq!(a.frame.params, 0x01);
    assert_eq!(a.frame.timing.precision_timestamp_secs, 0);
    let b = bilbo_mocap::decode_frame(&with_precision, v40).unwrap();
    assert_eq!(b.suffix, bilbo_mocap::FrameSuffix::PrecisionIn4_0);
    assert_eq!(b.frame.params, 0x01);
    assert_eq!(
        (
            b.frame.timing.precision_timestamp_secs,
            b.frame.timing.precision_timestamp_fractional_secs
        ),
        (1_766_500_000, 12_345)
    );
    assert_eq!(b.frame.labeled_markers, a.frame.labeled_markers);
    assert_eq!(b.frame.rigid_bodies, a.frame.rigid_bodies);
    // Other versions have one layout: the 4.0 variant is not looked for in 3.1.
    let c = bilbo_mocap::decode_frame(&sdk, Version::new(3, 1, 0, 0)).unwrap();
    assert_eq!(c.suffix, bilbo_mocap::FrameSuffix::AsVersion);

    let mut stream = NatNetStream::new(config(v40)).unwrap();
    let x = accepted(stream.accept(&sdk, from_server(), 5_000_000_000));
    let mut g = f.clone();
    g.frame_number = 8;
    let y = accepted(stream.accept(
        &g.datagram(SyntheticLayout::V4_0WithPrecision),
        from_server(),
        5_010_000_000,
    ));
    assert_eq!(x.points, y.points);
    assert_eq!((x.frame_number, y.frame_number), (7, 8));
    assert_eq!(stream.counts().frames, 2);
    assert_eq!(stream.counts().precision_in_4_0, 1);
}

#[test]
fn marker_selection_picks_labeled_or_unlabeled() {
    let bytes = frame(1).datagram(SyntheticLayout::V4_1);
    let pick = |markers| {
        let mut s = NatNetStream::new(NatNetStreamConfig {
            markers,
            ..config(Version::V4_1)
        })
        .unwrap();
        xs(&accepted(s.accept(&bytes, from_server(), 1)))
    };
    let f = |x: f32| f64::from(x);
    assert_eq!(
        pick(MarkerSelection::All),
        vec![f(0.1), f(0.2), f(0.4), f(0.5)]
    );
    assert_eq!(pick(MarkerSelection::Labeled), vec![f(0.1), f(0.5)]);
    assert_eq!(pick(MarkerSelection::Unlabeled), vec![f(0.2), f(0.4)]);
}

#[test]
fn foreign_senders_and_other_messages() {
    let mut s = NatNetStream::new(config(Version::V4_1)).unwrap();
    let bytes = frame(1).datagram(SyntheticLayout::V4_1);
    let intruder = SocketAddr::new(IpAddr::V4(Ipv4Addr::new(10, 0, 0, 6)), 1511);
    assert_eq!(
        s.accept(&bytes, intruder, 1),
        Err(DatagramRejection::ForeignSender {
            from: intruder,
            server: SERVER
        })
    );
    // Same IP, another port (multicast data comes from the server's ephemeral port): accepted.
    let other_port = SocketAddr::new(SERVER, 49152);
    accepted(s.accept(&bytes, other_port, 2));
    let info = server_info_datagram("Motive", [4, 1, 0, 0], FREQ, 1511, None);
    assert_eq!(
        s.accept(&info, from_server(), 3),
        Ok(Datagram::Other { message_id: 1 })
    );
    let c = *s.counts();
    assert_eq!((c.foreign, c.frames, c.other_messages), (1, 1, 1));
    assert_eq!(c.rejected(), 1);
}

#[test]
fn garbage_and_truncated_datagrams_are_undecodable_errors() {
    let mut s = NatNetStream::new(config(Version::V4_1)).unwrap();
    let good = frame(1).datagram(SyntheticLayout::V4_1);
    for bad in [
        vec![],
        vec![7],
        vec![7, 0, 0],
        good[..good.len() - 1].to_vec(),
        good[..40].to_vec(),
        {
            // A labeled-marker count far beyond the bytes present.
            let mut b = frame(1);
            b.labeled_markers.clear();
            let mut d = b.datagram(SyntheticLayout::V3);
            // From the end: end marker 4, params 2, 3 × u64, f64, 2 × u32, devices 4,
            // force plates 4, then the 4-byte labeled-marker count.
            let pos = d.len() - (4 + 2 + 24 + 8 + 8 + 4 + 4 + 4);
            d[pos..pos + 4].copy_from_slice(&1_000_000i32.to_le_bytes());
            d
        },
    ] {
        match s.accept(&bad, from_server(), 1) {
            Err(DatagramRejection::Undecodable { len, error, .. }) => {
                assert_eq!(len, bad.len());
                assert!(!error.to_string().is_empty());
            }
            other => panic!("{} bytes: {other:?}", bad.len()),
        }
    }
    assert_eq!(s.counts().undecodable, 6);
    // The stream is not disturbed.
    accepted(s.accept(&good, from_server(), 2));
}

#[test]
fn nan_absurd_and_too_many_markers_reject_the_frame_with_the_reason() {
    let mut s = NatNetStream::new(NatNetStreamConfig {
        limits: FrameLimits {
            max_markers: 4,
            max_abs_coordinate_m: 100.0,
        },
        ..config(Version::V4_1)
    })
    .unwrap();
    let mut nan = frame(1);
    nan.labeled_markers[1].position[2] = f32::NAN;
    match s.accept(&nan.datagram(SyntheticLayout::V4_1), from_server(), 1) {
        Err(DatagramRejection::Defect {
            natnet_frame_number: 1,
            defect:
                FrameDefect::NonFinite {
                    marker: 1,
                    axis: "z",
                    ..
                },
        }) => {}
        other => panic!("{other:?}"),
    }
    let mut mm = frame(2);
    mm.labeled_markers[0].position[0] = 1500.0; // millimetres
    assert!(matches!(
        s.accept(&mm.datagram(SyntheticLayout::V4_1), from_server(), 2),
        Err(DatagramRejection::Defect {
            defect: FrameDefect::AbsurdCoordinate { marker: 0, .. },
            ..
        })
    ));
    let mut many = frame(3);
    many.labeled_markers.push(many.labeled_markers[0]);
    assert!(matches!(
        s.accept(&many.datagram(SyntheticLayout::V4_1), from_server(), 3),
        Err(DatagramRejection::Defect {
            defect: FrameDefect::TooManyMarkers { count: 5, max: 4 },
            ..
        })
    ));
    // An occluded NaN is skipped before the check: Motive's guess is not published.
    let mut occluded_nan = frame(4);
    occluded_nan.labeled_markers[2].position = [f32::NAN; 3];
    accepted(s.accept(
        &occluded_nan.datagram(SyntheticLayout::V4_1),
        from_server(),
        4,
    ));
    let c = *s.counts();
    assert_eq!(
        (
            c.non_finite,
            c.absurd_coordinate,
            c.too_many_markers,
            c.frames
        ),
        (1, 1, 1, 1)
    );
}

#[test]
fn frame_numbers_increase_strictly_through_reordering_wraps_and_restarts() {
    let mut s = NatNetStream::new(config(Version::V4_1)).unwrap();
    let mut send =
        |n: i32, t: u64| s.accept(&frame(n).datagram(SyntheticLayout::V4_1), from_server(), t);
    assert_eq!(accepted(send(1000, 10)).frame_number, 1000);
    assert_eq!(accepted(send(1002, 20)).frame_number, 1002); // a dropped frame: a gap
    for n in [1002, 1001, 1002 - 120] {
        assert_eq!(
            send(n, 30),
            Err(DatagramRejection::OutOfOrder {
                natnet_frame_number: n,
                last_natnet_frame_number: 1002
            })
        );
    }
    // A backward jump beyond the gap (120): the server restarted its counter; numbers go on.
    let r = accepted(send(1002 - 121, 40));
    assert_eq!((r.frame_number, r.natnet_frame_number), (1003, 881));
    assert_eq!(accepted(send(5, 50)).frame_number, 1004);
    assert_eq!(accepted(send(6, 60)).frame_number, 1005);
    assert_eq!(s.counts().restarts, 2);
    assert_eq!(s.counts().out_of_order, 3);

    // The i32 counter wraps: MAX → MIN is one step forward.
    let mut w = NatNetStream::new(config(Version::V4_1)).unwrap();
    let a = accepted(w.accept(
        &frame(i32::MAX).datagram(SyntheticLayout::V4_1),
        from_server(),
        1,
    ));
    let b = accepted(w.accept(
        &frame(i32::MIN).datagram(SyntheticLayout::V4_1),
        from_server(),
        2,
    ));
    assert_eq!(a.frame_number, i32::MAX as u64);
    assert_eq!(b.frame_number, i32::MAX as u64 + 1);
    assert_eq!(w.counts().restarts, 0);
}

#[test]
fn time_stamps_are_receive_time_minus_server_latency_and_strictly_increase() {
    let mut s = NatNetStream::new(config(Version::V4_1)).unwrap();
    let a = accepted(s.accept(
        &frame(1).datagram(SyntheticLayout::V4_1),
        from_server(),
        1_000_000_000,
    ));
    assert_eq!(a.t_ns, 998_000_000);
    // Received in the same nanosecond (a burst): still strictly later.
    let b = accepted(s.accept(
        &frame(2).datagram(SyntheticLayout::V4_1),
        from_server(),
        1_000_000_000,
    ));
    assert_eq!(b.t_ns, 998_000_001);
    // Unbelievable latency (transmit before exposure, or > 1 s) or no clock: receive time.
    let mut odd = frame(3);
    odd.transmit = 10;
    let c = accepted(s.accept(
        &odd.datagram(SyntheticLayout::V4_1),
        from_server(),
        2_000_000_000,
    ));
    assert_eq!((c.t_ns, c.server_latency_ns), (2_000_000_000, None));
    let mut slow = frame(4);
    slow.transmit = slow.camera_mid_exposure + 2 * FREQ;
    let d = accepted(s.accept(
        &slow.datagram(SyntheticLayout::V4_1),
        from_server(),
        3_000_000_000,
    ));
    assert_eq!(d.server_latency_ns, None);
    let mut no_clock = NatNetStream::new(NatNetStreamConfig {
        high_res_clock_frequency: 0,
        ..config(Version::V4_1)
    })
    .unwrap();
    let e = accepted(no_clock.accept(&frame(1).datagram(SyntheticLayout::V4_1), from_server(), 7));
    assert_eq!((e.t_ns, e.server_latency_ns), (7, None));
}

#[test]
fn a_reconnect_to_another_version_keeps_the_numbering() {
    let mut s = NatNetStream::new(config(Version::new(3, 1, 0, 0))).unwrap();
    let a = accepted(s.accept(&frame(500).datagram(SyntheticLayout::V3), from_server(), 10));
    // Motive restarted and streams 4.1 now, counting from 1 again.
    assert!(s.reconnected(Version::new(4, 2, 0, 0), FREQ).is_err());
    assert_eq!(s.config().version, Version::new(3, 1, 0, 0));
    s.reconnected(Version::V4_1, FREQ).unwrap();
    let b = accepted(s.accept(&frame(1).datagram(SyntheticLayout::V4_1), from_server(), 20));
    assert_eq!((a.frame_number, b.frame_number), (500, 501));
    assert!(b.t_ns > a.t_ns);
    assert_eq!(s.counts().frames, 2);
}

#[test]
fn unsupported_versions_fail_at_construction() {
    for v in [Version::new(4, 2, 0, 0), Version::new(2, 10, 0, 0)] {
        assert!(matches!(
            NatNetStream::new(config(v)),
            Err(NatNetStreamError::UnsupportedVersion { version, .. }) if version == v
        ));
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    /// Random bytes, with or without a frame-of-data header, never panic, and whatever is
    /// accepted passed the frame checks.
    #[test]
    fn random_bytes_never_panic(
        bytes in proptest::collection::vec(any::<u8>(), 0..600),
        frame_header in any::<bool>(),
        v41 in any::<bool>(),
    ) {
        let version = if v41 { Version::V4_1 } else { Version::new(3, 1, 0, 0) };
        let mut s = NatNetStream::new(config(version)).unwrap();
        let mut d = bytes;
        if frame_header && d.len() >= 2 {
            d[0] = 7;
            d[1] = 0;
        }
        if let Ok(Datagram::Frame(f)) = s.accept(&d, from_server(), 1) {
            prop_assert!(f.points.iter().flatten().all(|c| c.is_finite() && c.abs() <= 100.0));
        }
    }

    /// Every strict prefix of a valid datagram (in each layout) is rejected as undecodable —
    /// except that a 4.0 frame with the precision timestamp, cut inside its last 8 bytes, is
    /// long enough for the compatible SDK 4.0 reading (the layouts differ only by those
    /// bytes), which then has the whole frame's markers; a random byte flipped anywhere never
    /// panics.
    #[test]
    fn truncated_or_corrupted_frames_never_panic(
        cut in 0usize..10_000,
        at in 0usize..10_000,
        value in any::<u8>(),
        which in 0usize..4,
    ) {
        let (version, layout) = [
            (Version::V4_1, SyntheticLayout::V4_1),
            (Version::new(3, 1, 0, 0), SyntheticLayout::V3),
            (Version::new(4, 0, 0, 0), SyntheticLayout::V3),
            (Version::new(4, 0, 0, 0), SyntheticLayout::V4_0WithPrecision),
        ][which];
        let mut f = frame(9);
        f.precision_timestamp = (1_766_500_000, 7);
        let good = f.datagram(layout);
        let mut s = NatNetStream::new(config(version)).unwrap();
        let cut = cut % good.len();
        let tolerated = layout == SyntheticLayout::V4_0WithPrecision && cut >= good.len() - 8;
        match s.accept(&good[..cut], from_server(), 1) {
            Err(DatagramRejection::Undecodable { .. }) => {}
            Ok(Datagram::Frame(got)) if tolerated => {
                let full = accepted(NatNetStream::new(config(version)).unwrap().accept(
                    &good,
                    from_server(),
                    1,
                ));
                prop_assert_eq!(got.points, full.points);
            }
            other => prop_assert!(false, "prefix of {} bytes: {:?}", cut, other),
        }
        let mut bad = good.clone();
        bad[at % good.len()] = value;
        let _ = s.accept(&bad, from_server(), 2);
    }
}
