//! `bilbo-mocap-replay` end to end: a recording (Motive CSV marker export or C3D) replayed
//! into a test-only iceoryx2 domain; the test subscribes first, the replay waits for it
//! (`--wait-subscribers 1`), and every frame is checked against the file as the library reads
//! it — the count received and the count the replay reports as delivered, not assumed.
#![allow(clippy::unwrap_used)]

mod common;

use std::path::{Path, PathBuf};

use bilbo_mocap::{
    LengthUnit, MarkerFrame as RecordedFrame, MarkerOptions, MarkerRecording, RigidBodyOptions,
    read_c3d_markers, read_motive_csv, read_motive_marker_csv, write_c3d_markers,
};
use bilbo_shm_types::domain::{domain_config, unique_test_prefix};
use bilbo_shm_types::{
    HealthStatus, Heartbeat, MAX_MARKERS, MarkerFrame, MarkerSource, ProcessKind, ServiceNames,
    open,
};
use common::{ChildGuard, DomainCleanup, TIMEOUT, round_rim, wait_until};
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::{NodeBuilder, ipc};

fn monotonic_ns() -> u64 {
    let t = rustix::time::clock_gettime(rustix::time::ClockId::Monotonic);
    t.tv_sec as u64 * 1_000_000_000 + t.tv_nsec as u64
}

/// One frame's marker slots, `None` where occluded.
type Slots = Vec<Option<[f64; 3]>>;

/// A Motive CSV marker export (millimetres) of `frames`, one column triple per label;
/// `None` cells are left empty (occluded).
fn write_motive_csv(path: &Path, rate_hz: f64, labels: &[String], frames: &[Slots]) {
    let triple = |s: &str| vec![s.to_owned(); 3].join(",");
    let mut lines = vec![
        format!(
            "Format Version,1.22,Take Name,bag,Capture Frame Rate,{rate_hz:.6},Export Frame Rate,{rate_hz:.6},Total Exported Frames,{},Rotation Type,Quaternion,Length Units,Millimeters,Coordinate Space,Global",
            frames.len()
        ),
        String::new(),
        format!(
            ",,{}",
            labels
                .iter()
                .map(|_| triple("Marker"))
                .collect::<Vec<_>>()
                .join(",")
        ),
        format!(
            ",,{}",
            labels
                .iter()
                .map(|l| triple(l))
                .collect::<Vec<_>>()
                .join(",")
        ),
        format!(
            ",,{}",
            (0..labels.len())
                .map(|i| triple(&format!("\"M{i}\"")))
                .collect::<Vec<_>>()
                .join(",")
        ),
        format!(
            ",,{}",
            labels
                .iter()
                .map(|_| triple("Position"))
                .collect::<Vec<_>>()
                .join(",")
        ),
        format!(
            "Frame,Time (Seconds),{}",
            labels.iter().map(|_| "X,Y,Z").collect::<Vec<_>>().join(",")
        ),
    ];
    for (i, markers) in frames.iter().enumerate() {
        let cells: Vec<String> = markers
            .iter()
            .map(|m| match m {
                Some(p) => format!("{:.4},{:.4},{:.4}", p[0] * 1e3, p[1] * 1e3, p[2] * 1e3),
                None => ",,".to_owned(),
            })
            .collect();
        lines.push(format!("{i},{:.6},{}", i as f64 / rate_hz, cells.join(",")));
    }
    std::fs::write(path, lines.join("\n") + "\n").unwrap();
}

/// 24 frames of a breathing bag (rim ring + bottom), a marker occluded now and then.
fn bag_frames() -> (Vec<String>, Vec<Slots>) {
    let n = round_rim(1.0).len();
    let labels = (0..n).map(|i| format!("bag_{i}")).collect();
    let frames = (0..24)
        .map(|k| {
            round_rim(1.0 + 0.01 * k as f64)
                .into_iter()
                .enumerate()
                .map(|(i, p)| ((i + k) % 9 != 0).then_some(p))
                .collect()
        })
        .collect();
    (labels, frames)
}

struct Replay {
    domain: String,
    names: ServiceNames,
    _cleanup: DomainCleanup,
    node: iceoryx2::node::Node<ipc::Service>,
}

impl Replay {
    fn new() -> Replay {
        let domain = unique_test_prefix();
        let cleanup = DomainCleanup(domain.clone());
        let node = NodeBuilder::new()
            .config(&domain_config(&domain).unwrap())
            .create::<ipc::Service>()
            .unwrap();
        Replay {
            domain,
            names: ServiceNames::new("bilbo").unwrap(),
            _cleanup: cleanup,
            node,
        }
    }

    fn markers(&self) -> Subscriber<ipc::Service, MarkerFrame, ()> {
        open::markers(&self.node, &self.names)
            .unwrap()
            .subscriber_builder()
            .create()
            .unwrap()
    }

    fn spawn(&self, file: &Path, extra: &[&str]) -> ChildGuard {
        let file = file.to_str().unwrap();
        let mut args = vec![file, "--domain", &self.domain, "--wait-subscribers", "1"];
        args.extend_from_slice(extra);
        ChildGuard::spawn(env!("CARGO_BIN_EXE_bilbo-mocap-replay"), &args)
    }
}

/// Receives frames until the replay exits and nothing is left; then its status and stderr.
fn collect(
    child: ChildGuard,
    markers: &Subscriber<ipc::Service, MarkerFrame, ()>,
) -> (Vec<MarkerFrame>, std::process::ExitStatus, String) {
    let (got, _, status, stderr) = collect_with_heartbeats(child, markers, None);
    (got, status, stderr)
}

/// [`collect`], also receiving the replay's heartbeats (while it runs: a subscriber that never
/// received from a publisher may not get its queued samples once that publisher is gone).
fn collect_with_heartbeats(
    child: ChildGuard,
    markers: &Subscriber<ipc::Service, MarkerFrame, ()>,
    heartbeats: Option<&Subscriber<ipc::Service, Heartbeat, ()>>,
) -> (
    Vec<MarkerFrame>,
    Vec<Heartbeat>,
    std::process::ExitStatus,
    String,
) {
    let mut child = child;
    let mut got = Vec::new();
    let mut beats = Vec::new();
    let drain = |got: &mut Vec<MarkerFrame>, beats: &mut Vec<Heartbeat>| {
        while let Some(s) = markers.receive().unwrap() {
            got.push(*s);
        }
        if let Some(h) = heartbeats {
            while let Some(b) = h.receive().unwrap() {
                beats.push(*b);
            }
        }
    };
    wait_until("the replay to finish", || {
        drain(&mut got, &mut beats);
        !child.still_running()
    });
    drain(&mut got, &mut beats);
    let (status, stderr) = child.wait_exit(TIMEOUT);
    (got, beats, status.expect("exited"), stderr)
}

fn summary(stderr: &str, key: &str) -> u64 {
    let line = stderr
        .lines()
        .find(|l| l.contains("bilbo-mocap-replay: done"))
        .unwrap_or_else(|| panic!("no summary in:\n{stderr}"));
    line.split_whitespace()
        .find_map(|t| t.strip_prefix(&format!("{key}=")))
        .unwrap_or_else(|| panic!("no {key}= in {line}"))
        .parse()
        .unwrap()
}

/// Every frame of `recording` arrived, in order, with its visible markers, frame number and
/// recording time.
fn assert_replayed(got: &[MarkerFrame], recording: &MarkerRecording) {
    assert_eq!(got.len(), recording.frames.len(), "frames received");
    for (msg, frame) in got.iter().zip(&recording.frames) {
        msg.validate().unwrap();
        assert_eq!(msg.source, MarkerSource::Replay.code());
        assert_eq!(msg.frame_number, frame.frame_number);
        assert_eq!(msg.t_ns, (frame.time_s * 1e9).round() as u64);
        assert_eq!(msg.points(), frame.visible().collect::<Vec<_>>().as_slice());
    }
}

#[test]
fn a_motive_csv_marker_export_is_replayed_frame_by_frame() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bag.csv");
    let (labels, frames) = bag_frames();
    write_motive_csv(&path, 30.0, &labels, &frames);
    let recording = read_motive_marker_csv(&path, &MarkerOptions::default()).unwrap();
    assert_eq!(recording.source_length_unit, LengthUnit::Millimeters);

    let r = Replay::new();
    let markers = r.markers();
    let heartbeats = open::heartbeat(&r.node, &r.names, ProcessKind::Mocap)
        .unwrap()
        .subscriber_builder()
        .create()
        .unwrap();
    let child = r.spawn(&path, &[]);
    let pid = child.pid();
    let (got, beats, status, stderr) = collect_with_heartbeats(child, &markers, Some(&heartbeats));
    assert!(status.success(), "{status:?}\n{stderr}");
    assert_replayed(&got, &recording);
    assert_eq!(summary(&stderr, "published"), 24);
    assert_eq!(summary(&stderr, "delivered"), 24);
    assert_eq!(summary(&stderr, "skipped"), 0);
    // Ready while publishing (0.8 s at 30 Hz: several beats), stopping at the end.
    let field = bilbo_shm_types::Field::new("Heartbeat", "status");
    let statuses: Vec<HealthStatus> = beats
        .iter()
        .map(|b| {
            b.validate().unwrap();
            assert_eq!((b.pid, b.process), (pid, ProcessKind::Mocap.code()));
            HealthStatus::decode(b.status, field).unwrap()
        })
        .collect();
    assert!(statuses.contains(&HealthStatus::Ready), "{statuses:?}");
    assert_eq!(
        statuses.last(),
        Some(&HealthStatus::Stopping),
        "{statuses:?}"
    );
    assert!(beats.windows(2).all(|w| w[1].seq > w[0].seq));
}

#[test]
fn a_c3d_file_is_replayed_with_monotonic_stamps() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bag.c3d");
    let (labels, frames) = bag_frames();
    let written = MarkerRecording {
        rate_hz: 30.0,
        labels,
        frames: frames
            .into_iter()
            .enumerate()
            .map(|(i, markers)| RecordedFrame {
                frame_number: 1 + i as u64,
                time_s: i as f64 / 30.0,
                markers,
            })
            .collect(),
        source_length_unit: LengthUnit::Meters,
    };
    write_c3d_markers(&path, &written).unwrap();
    let recording = read_c3d_markers(&path, &MarkerOptions::default()).unwrap();

    let r = Replay::new();
    let markers = r.markers();
    let before = monotonic_ns();
    let (got, status, stderr) = collect(r.spawn(&path, &["--stamp", "monotonic"]), &markers);
    let after = monotonic_ns();
    assert!(status.success(), "{status:?}\n{stderr}");
    assert_eq!(got.len(), 24);
    assert_eq!(summary(&stderr, "delivered"), 24);
    for (i, (msg, frame)) in got.iter().zip(&recording.frames).enumerate() {
        assert_eq!(msg.frame_number, frame.frame_number);
        assert_eq!(msg.points(), frame.visible().collect::<Vec<_>>().as_slice());
        assert!(before < msg.t_ns && msg.t_ns < after);
        if i > 0 {
            // Published at the recording's rate (30 Hz): never early.
            assert!(msg.t_ns - got[i - 1].t_ns > 0);
            assert!(msg.t_ns - got[0].t_ns >= (frame.time_s * 1e9) as u64);
        }
    }
}

/// The real demonstration (two hand rigid bodies, 120 Hz) as a two-marker C3D recording: real
/// positions through the C3D writer, reader and replay.
#[test]
fn the_real_demonstration_replays_as_markers() {
    let Some(demo) = bilbo_testdata::data_file(
        "the_real_demonstration_replays_as_markers",
        "bilbo-demo/10l_bag_flip.csv",
    ) else {
        return;
    };
    let hands = read_motive_csv(&demo, &RigidBodyOptions::two_hands()).unwrap();
    // The first second, every 4th frame (30 Hz), so the test takes a second.
    let step = 4;
    let frames: Vec<RecordedFrame> = (0..120)
        .step_by(step)
        .map(|i| RecordedFrame {
            frame_number: hands.first_frame_number + i as u64,
            time_s: i as f64 / hands.rate_hz,
            markers: hands
                .bodies
                .iter()
                .map(|b| b.frames[i].map(|p| p.translation.vector.into()))
                .collect(),
        })
        .collect();
    let written = MarkerRecording {
        rate_hz: hands.rate_hz / step as f64,
        labels: hands.bodies.iter().map(|b| b.name.clone()).collect(),
        frames,
        source_length_unit: LengthUnit::Meters,
    };
    let dir = tempfile::tempdir().unwrap();
    let path: PathBuf = dir.path().join("hands.c3d");
    write_c3d_markers(&path, &written).unwrap();
    let recording = read_c3d_markers(&path, &MarkerOptions::default()).unwrap();
    assert_eq!(recording.frames.len(), 30);

    let r = Replay::new();
    let markers = r.markers();
    let (got, status, stderr) = collect(r.spawn(&path, &[]), &markers);
    assert!(status.success(), "{status:?}\n{stderr}");
    assert_replayed(&got, &recording);
    // The hands are where the demonstration has them (metres, Y up, about 1.2 m high).
    for msg in &got {
        assert_eq!(msg.count, 2);
        assert!(
            msg.points().iter().all(|p| (1.0..1.5).contains(&p[1])),
            "{msg:?}"
        );
    }
}

#[test]
fn a_frame_with_more_markers_than_a_wire_frame_holds_is_skipped_and_counted() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("crowded.csv");
    let n = MAX_MARKERS + 1;
    let labels: Vec<String> = (0..n).map(|i| format!("m{i}")).collect();
    let full: Slots = (0..n).map(|i| Some([0.001 * i as f64, 1.0, 0.0])).collect();
    let few: Slots = (0..n)
        .map(|i| (i < 5).then_some([0.01 * i as f64, 1.0, 0.0]))
        .collect();
    write_motive_csv(&path, 30.0, &labels, &[full, few.clone(), few]);
    let r = Replay::new();
    let markers = r.markers();
    let (got, status, stderr) = collect(r.spawn(&path, &[]), &markers);
    assert!(status.success(), "{status:?}\n{stderr}");
    assert_eq!(
        got.iter().map(|f| f.frame_number).collect::<Vec<_>>(),
        [1, 2]
    );
    assert!(got.iter().all(|f| f.count == 5));
    assert_eq!(summary(&stderr, "published"), 2);
    assert_eq!(summary(&stderr, "skipped"), 1);
    assert!(
        stderr.contains("frame 0 skipped: 513 markers, at most 512 fit a frame"),
        "{stderr}"
    );
}

#[test]
fn unreadable_inputs_exit_1_with_the_reason() {
    let dir = tempfile::tempdir().unwrap();
    let missing = dir.path().join("missing.csv");
    let odd = dir.path().join("take.txt");
    std::fs::write(&odd, "whatever").unwrap();
    let not_c3d = dir.path().join("fake.c3d");
    std::fs::write(&not_c3d, "not a c3d file").unwrap();
    let r = Replay::new();
    for (path, expect) in [
        (&missing, "missing.csv"),
        (&odd, "cannot tell the format from the extension"),
        (&not_c3d, "fake.c3d"),
    ] {
        let (status, stderr) = r.spawn(path, &[]).wait_exit(TIMEOUT);
        assert_eq!(status.and_then(|s| s.code()), Some(1), "{stderr}");
        assert!(stderr.contains(expect), "{expect:?} not in {stderr}");
    }
}
