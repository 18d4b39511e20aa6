//! Cost of one NatNet datagram in the live source: decode (natnet crate), marker selection,
//! frame checks, numbering, time stamp — for 40, 100 and 300 markers, NatNet 4.1.
//!
//! Run: `cargo bench -p bilbo-mocap --bench natnet`

use std::net::{IpAddr, Ipv4Addr, SocketAddr};

use bilbo_mocap::natnet_synthetic::{SyntheticFrame, SyntheticLayout, SyntheticMarker};
use bilbo_mocap::{FrameLimits, MarkerSelection, NatNetStream, NatNetStreamConfig};
use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};

fn natnet(c: &mut Criterion) {
    let server = IpAddr::V4(Ipv4Addr::LOCALHOST);
    let from = SocketAddr::new(server, 1511);
    let mut g = c.benchmark_group("natnet_accept");
    for markers in [40usize, 100, 300] {
        let datagrams: Vec<Vec<u8>> = (0..2)
            .map(|k| {
                SyntheticFrame {
                    frame_number: k,
                    labeled_markers: (0..markers)
                        .map(|i| SyntheticMarker {
                            id: i as i32,
                            position: [0.001 * i as f32, 1.0, 0.5],
                            params: if i % 2 == 0 { 0x10 } else { 0 },
                        })
                        .collect(),
                    camera_mid_exposure: 1_000,
                    transmit: 2_000,
                    ..SyntheticFrame::default()
                }
                .datagram(SyntheticLayout::V4_1)
            })
            .collect();
        let mut stream = NatNetStream::new(NatNetStreamConfig {
            server,
            version: natnet::Version::V4_1,
            high_res_clock_frequency: 10_000_000,
            markers: MarkerSelection::All,
            limits: FrameLimits {
                max_markers: 512,
                max_abs_coordinate_m: 100.0,
            },
            // Every datagram repeats one of two numbers: a huge gap makes each a "restart",
            // so every iteration takes the accepting path.
            restart_gap_frames: 0,
        })
        .expect("supported version");
        let mut t = 0u64;
        g.bench_with_input(BenchmarkId::from_parameter(markers), &datagrams, |b, d| {
            b.iter(|| {
                t += 8_333_333;
                stream.accept(&d[(t % 2) as usize], from, t)
            })
        });
        assert_eq!(stream.counts().rejected(), 0);
    }
    g.finish();
}

criterion_group!(benches, natnet);
criterion_main!(benches);
