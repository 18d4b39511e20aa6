//! Our NatNet datagrams and our decoder held against NaturalPoint's own depacketizer: the
//! frame unpacking of `NatNetClient.py` from natnetsdk 4.1.1 (PyPI), run by
//! `tests/natnetsdk_decode.py`.
//!
//! For every case — datagrams from [`bilbo_mocap::natnet_synthetic`] in NatNet 3.0, 3.1, 4.0
//! (both suffix layouts) and 4.1, from a two-marker frame up to what a lab's Motive streams
//! (several marker sets, legacy markers, occluded and unlabeled markers, tracked and lost rigid
//! bodies with their errors, 130 markers, skeletons, a 4.1 frame without and one with
//! assets) — every field is compared both ways: what the official code reads equals what the
//! writer meant (and it consumed exactly the datagram, up to a zero end-of-data marker), and
//! what [`bilbo_mocap::decode_frame`] reads from the same bytes equals what the official code
//! read. Floats are compared by their bits.
//!
//! The one disagreement is asserted too: natnetsdk reads the precision timestamp for every
//! 4.x stream, so it cannot read a 4.0 frame in the layout of NaturalPoint's C/C++ SDK 4.0
//! (`docs/natnet.md`); those bytes are compared with natnetsdk reading them as 3.1, which is
//! the same layout.
//!
//! The interpreter is `$BILBO_NATNETSDK_PYTHON`, a python with `natnetsdk==4.1.1`
//! (`daemon/mocap/tests/natnetsdk-requirements.txt`; `.ci/run` makes one). Without it the test
//! prints `SKIPPED` with the reason and passes, except under `CI=true`, where it fails.
#![allow(clippy::unwrap_used)]

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

use bilbo_mocap::natnet_synthetic::{
    MARKER_RESIDUAL_M, MARKER_SIZE_M, SyntheticAsset, SyntheticFrame, SyntheticLayout,
    SyntheticMarker, SyntheticRigidBody,
};
use bilbo_mocap::{FrameSuffix, MARKER_OCCLUDED, MARKER_UNLABELED, decode_frame};
use natnet::{FrameOfData, LabeledMarker, RigidBody, Version};
use serde_json::{Value, json};

/// `$BILBO_NATNETSDK_PYTHON`, or `None` after saying why the test is skipped (a failure under
/// CI).
fn python(test: &str) -> Option<PathBuf> {
    match std::env::var_os("BILBO_NATNETSDK_PYTHON").filter(|p| !p.is_empty()) {
        Some(p) => Some(PathBuf::from(p)),
        None => {
            let why = "BILBO_NATNETSDK_PYTHON is unset (a python with natnetsdk==4.1.1: \
                       `python3 -m venv V && V/bin/pip install -r \
                       daemon/mocap/tests/natnetsdk-requirements.txt`, then \
                       BILBO_NATNETSDK_PYTHON=V/bin/python)";
            assert!(
                std::env::var("CI").as_deref() != Ok("true"),
                "{test}: {why}; under CI=true the official depacketizer must be run"
            );
            eprintln!("SKIPPED {test}: {why}");
            None
        }
    }
}

/// natnetsdk's reading of each `(major.minor, datagram)`, in order.
fn natnetsdk(python: &Path, datagrams: &[((u8, u8), Vec<u8>)]) -> Vec<Value> {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/natnetsdk_decode.py");
    let mut child = Command::new(python)
        .arg(&script)
        .env("PYTHONDONTWRITEBYTECODE", "1")
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap_or_else(|e| panic!("cannot run {} {}: {e}", python.display(), script.display()));
    let mut input = String::new();
    for ((major, minor), d) in datagrams {
        input.push_str(&format!("{major}.{minor} "));
        d.iter().for_each(|b| input.push_str(&format!("{b:02x}")));
        input.push('\n');
    }
    // Written from a thread: the script answers line by line, so writing everything before
    // reading would fill both pipes.
    let mut stdin = child.stdin.take().unwrap();
    let writer = std::thread::spawn(move || stdin.write_all(input.as_bytes()));
    let out = child.wait_with_output().unwrap();
    writer.join().unwrap().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        out.status.success(),
        "natnetsdk_decode.py failed:\n{stderr}"
    );
    let lines: Vec<Value> = String::from_utf8(out.stdout)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap_or_else(|e| panic!("{e}: {l}")))
        .collect();
    assert_eq!(lines.len(), datagrams.len(), "{stderr}");
    lines
}

fn bits(v: &[f32]) -> Value {
    v.iter().map(|c| c.to_bits()).collect()
}

/// natnetsdk's "not read" value for the precision timestamp.
const NOT_READ: i64 = -1;

// ---------------------------------------------------------------------------------------------
// What the writer meant

fn meant_body(b: &SyntheticRigidBody) -> Value {
    json!({
        "id": b.id, "pos": bits(&b.position), "rot": bits(&b.orientation),
        "error": b.mean_error.to_bits(), "tracking_valid": b.params & 0x01 != 0,
    })
}

fn meant_marker(m: &SyntheticMarker) -> Value {
    json!({
        "id": m.id, "pos": bits(&m.position), "size": MARKER_SIZE_M.to_bits(),
        "params": m.params as i16,
        "residual_mm": (f64::from(MARKER_RESIDUAL_M) * 1000.0).to_bits(),
    })
}

fn meant(f: &SyntheticFrame, layout: SyntheticLayout, len: usize) -> Value {
    let assets: &[SyntheticAsset] = if layout == SyntheticLayout::V4_1 {
        &f.assets
    } else {
        &[]
    };
    let precision = layout != SyntheticLayout::V3;
    json!({
        "message_id": 7,
        "frame_number": f.frame_number,
        "marker_sets": f.marker_sets.iter().map(|(name, m)| json!({
            "name": name, "markers": m.iter().map(|p| bits(p)).collect::<Vec<_>>(),
        })).collect::<Vec<_>>(),
        "other_markers": f.other_markers.iter().map(|p| bits(p)).collect::<Vec<_>>(),
        "rigid_bodies": f.rigid_bodies.iter().map(meant_body).collect::<Vec<_>>(),
        "skeletons": f.skeletons.iter().map(|(id, b)| json!({
            "id": id, "rigid_bodies": b.iter().map(meant_body).collect::<Vec<_>>(),
        })).collect::<Vec<_>>(),
        "assets": assets.iter().map(|a| json!({
            "id": a.id,
            "rigid_bodies": a.rigid_bodies.iter().map(|b| json!({
                "id": b.id, "pos": bits(&b.position), "rot": bits(&b.orientation),
                "error": b.mean_error.to_bits(), "params": b.params as i16,
            })).collect::<Vec<_>>(),
            "markers": a.markers.iter().map(|m| json!({
                "id": m.id, "pos": bits(&m.position), "size": MARKER_SIZE_M.to_bits(),
                "params": m.params as i16, "residual": MARKER_RESIDUAL_M.to_bits(),
            })).collect::<Vec<_>>(),
        })).collect::<Vec<_>>(),
        "labeled_markers": f.labeled_markers.iter().map(meant_marker).collect::<Vec<_>>(),
        "force_plates": 0,
        "devices": 0,
        "timecode": f.timecode.0 as i32,
        "timecode_sub": f.timecode.1 as i32,
        "timestamp": f.timestamp_s.to_bits(),
        "camera_mid_exposure": f.camera_mid_exposure as i64,
        "camera_data_received": f.camera_data_received as i64,
        "transmit": f.transmit as i64,
        "precision_secs": if precision { i64::from(f.precision_timestamp.0 as i32) } else { NOT_READ },
        "precision_frac_secs":
            if precision { i64::from(f.precision_timestamp.1 as i32) } else { NOT_READ },
        "params": f.params as i16,
        "consumed": len - 4,
        "end_of_data": 0,
        "length": len,
    })
}

// ---------------------------------------------------------------------------------------------
// What our decoder read

fn our_body(b: &RigidBody) -> Value {
    json!({
        "id": b.id, "pos": bits(&b.position), "rot": bits(&b.orientation),
        "error": b.mean_marker_error.to_bits(), "tracking_valid": b.tracking_valid(),
    })
}

fn our_marker(m: &LabeledMarker) -> Value {
    json!({
        "id": m.id, "pos": bits(&m.position), "size": m.size.to_bits(),
        "params": m.params as i16, "residual_mm": (f64::from(m.residual) * 1000.0).to_bits(),
    })
}

/// Our reading in natnetsdk's terms (without its consumed/end-of-data/length bookkeeping).
fn ours(f: &FrameOfData, precision_read: bool) -> Value {
    let t = &f.timing;
    json!({
        "message_id": 7,
        "frame_number": f.frame_number,
        "marker_sets": f.marker_sets.iter().map(|s| json!({
            "name": s.name, "markers": s.markers.iter().map(|p| bits(p)).collect::<Vec<_>>(),
        })).collect::<Vec<_>>(),
        "other_markers": f.other_markers.iter().map(|p| bits(p)).collect::<Vec<_>>(),
        "rigid_bodies": f.rigid_bodies.iter().map(our_body).collect::<Vec<_>>(),
        "skeletons": f.decode_skeletons().unwrap().iter().map(|s| json!({
            "id": s.id, "rigid_bodies": s.rigid_bodies.iter().map(our_body).collect::<Vec<_>>(),
        })).collect::<Vec<_>>(),
        "assets": f.decode_assets().unwrap().iter().map(|a| json!({
            "id": a.id,
            "rigid_bodies": a.rigid_bodies.iter().map(|b| json!({
                "id": b.id, "pos": bits(&b.position), "rot": bits(&b.orientation),
                "error": b.mean_marker_error.to_bits(), "params": b.params as i16,
            })).collect::<Vec<_>>(),
            "markers": a.markers.iter().map(|m| json!({
                "id": m.id, "pos": bits(&m.position), "size": m.size.to_bits(),
                "params": m.params as i16, "residual": m.residual.to_bits(),
            })).collect::<Vec<_>>(),
        })).collect::<Vec<_>>(),
        "labeled_markers": f.labeled_markers.iter().map(our_marker).collect::<Vec<_>>(),
        "force_plates": f.decode_force_plates().unwrap().len(),
        "devices": f.decode_devices().unwrap().len(),
        "timecode": t.timecode as i32,
        "timecode_sub": t.timecode_subframe as i32,
        "timestamp": t.timestamp.to_bits(),
        "camera_mid_exposure": t.camera_mid_exposure as i64,
        "camera_data_received": t.camera_data_received as i64,
        "transmit": t.transmit as i64,
        "precision_secs":
            if precision_read { i64::from(t.precision_timestamp_secs as i32) } else { NOT_READ },
        "precision_frac_secs": if precision_read {
            i64::from(t.precision_timestamp_fractional_secs as i32)
        } else {
            NOT_READ
        },
        "params": f.params as i16,
    })
}

// ---------------------------------------------------------------------------------------------
// The frames

fn body(id: i32, x: f32, mean_error: f32, params: u16) -> SyntheticRigidBody {
    SyntheticRigidBody {
        id,
        position: [x, 1.2, -0.4],
        orientation: [0.0, 0.38268343, 0.0, 0.9238795],
        mean_error,
        params,
    }
}

/// The frame: two marker-set markers, one rigid body, a labeled and an unlabeled
/// marker, the time stamps.
fn small() -> SyntheticFrame {
    SyntheticFrame {
        frame_number: 4242,
        marker_sets: vec![("bag".into(), vec![[0.1, 0.2, 0.3], [-0.1, 0.25, 0.31]])],
        rigid_bodies: vec![body(3, 0.5, 0.0002, 0x01)],
        labeled_markers: vec![
            SyntheticMarker {
                id: (1 << 16) | 1,
                position: [0.1, 0.2, 0.3],
                params: 0,
            },
            SyntheticMarker {
                id: 50_001,
                position: [0.3, 0.9, -0.2],
                params: MARKER_UNLABELED,
            },
        ],
        timestamp_s: 35.35,
        camera_mid_exposure: 123_456_789_000,
        camera_data_received: 123_456_889_000,
        transmit: 123_456_989_000,
        precision_timestamp: (1_766_500_000, 2_147_000_000),
        ..SyntheticFrame::default()
    }
}

/// What a lab's Motive streams while the bag is measured: the bag's and both hands' marker
/// sets plus Motive's "all" set, legacy markers, two hands (one lost this frame) and a third
/// body, 130 labeled-list entries — labeled (model << 16 | member), occluded with Motive's
/// guessed position, point-cloud and model solved, 70 unlabeled — recording, timecode.
fn lab() -> SyntheticFrame {
    let bag: Vec<[f32; 3]> = (0..40)
        .map(|i| {
            let a = i as f32 * 0.157;
            [0.12 * a.cos(), 0.9 + 0.002 * i as f32, 0.12 * a.sin()]
        })
        .collect();
    let hand = |x: f32| -> Vec<[f32; 3]> {
        (0..4)
            .map(|i| [x + 0.01 * i as f32, 1.1, -0.02 * i as f32])
            .collect()
    };
    let mut all = bag.clone();
    all.extend(hand(-0.3));
    all.extend(hand(0.3));
    let mut labeled: Vec<SyntheticMarker> = all
        .iter()
        .enumerate()
        .map(|(i, &p)| SyntheticMarker {
            id: ((1 + i as i32 / 40) << 16) | (1 + i as i32 % 40),
            position: p,
            params: match i % 6 {
                0 => MARKER_OCCLUDED,
                1 => 0x02, // point-cloud solved
                2 => 0x04, // model solved
                _ => 0,
            },
        })
        .collect();
    labeled.extend((0..82).map(|i| SyntheticMarker {
        id: 20_000 + i,
        position: [-0.5 + 0.0121 * i as f32, 0.85 + 0.001 * i as f32, 0.07],
        params: if i % 9 == 0 {
            MARKER_UNLABELED | MARKER_OCCLUDED
        } else {
            MARKER_UNLABELED
        },
    }));
    SyntheticFrame {
        frame_number: 987_654,
        marker_sets: vec![
            ("bag".into(), bag),
            ("left_hand".into(), hand(-0.3)),
            ("right_hand".into(), hand(0.3)),
            ("all".into(), all),
        ],
        other_markers: vec![[0.01, 0.02, 0.03], [1.5, 0.0, -2.25]],
        rigid_bodies: vec![
            body(1, -0.3, 0.00031, 0x01),
            body(2, 0.3, 0.0, 0x00),
            body(7, 0.0, 0.0011, 0x01),
        ],
        labeled_markers: labeled,
        timecode: (0x1234_5678, 2),
        timestamp_s: 8230.008333333333,
        camera_mid_exposure: 82_300_083_333,
        camera_data_received: 82_300_093_333,
        transmit: 82_300_103_333,
        precision_timestamp: (1_766_500_123, 999_999),
        params: 0x01,
        ..SyntheticFrame::default()
    }
}

/// The lab frame with a skeleton and (written only in 4.1) two assets.
fn with_assets() -> SyntheticFrame {
    let mut f = lab();
    f.params = 0x03; // recording, tracked models changed
    f.skeletons = vec![(
        9,
        vec![
            body(0x0009_0001, 0.1, 0.0004, 0x01),
            body(0x0009_0002, 0.2, 0.0, 0x00),
        ],
    )];
    f.assets = vec![
        SyntheticAsset {
            id: 11,
            rigid_bodies: vec![body(0x000b_0001, -0.1, 0.0005, 0x01)],
            markers: (0..5)
                .map(|i| SyntheticMarker {
                    id: 0x000b_0000 | (i + 1),
                    position: [0.05 * i as f32, 1.0, 0.2],
                    params: if i == 4 { MARKER_OCCLUDED } else { 0 },
                })
                .collect(),
        },
        SyntheticAsset {
            id: 12,
            rigid_bodies: vec![],
            markers: vec![],
        },
    ];
    f
}

struct Case {
    name: &'static str,
    frame: SyntheticFrame,
    layout: SyntheticLayout,
    /// The version our decoder reads it as.
    version: Version,
    /// The version natnetsdk reads it as.
    reader: (u8, u8),
    suffix: FrameSuffix,
}

fn cases() -> Vec<Case> {
    let v = |major, minor| Version::new(major, minor, 0, 0);
    let mut cases = Vec::new();
    for (name, frame) in [
        ("small", small()),
        ("lab", lab()),
        ("assets", with_assets()),
    ] {
        let mut add = |layout, version: Version, reader, suffix| {
            cases.push(Case {
                name,
                frame: frame.clone(),
                layout,
                version,
                reader,
                suffix,
            })
        };
        use SyntheticLayout::{V3, V4_0WithPrecision, V4_1};
        add(V3, v(3, 0), (3, 0), FrameSuffix::AsVersion);
        add(V3, v(3, 1), (3, 1), FrameSuffix::AsVersion);
        // SDK 4.0's layout: natnetsdk cannot read it as 4.0, and reads it as 3.1.
        add(V3, v(4, 0), (3, 1), FrameSuffix::AsVersion);
        add(
            V4_0WithPrecision,
            v(4, 0),
            (4, 0),
            FrameSuffix::PrecisionIn4_0,
        );
        add(V4_1, Version::V4_1, (4, 1), FrameSuffix::AsVersion);
    }
    cases
}

#[test]
fn natnetsdk_reads_every_field_we_write_and_our_decoder_reads_what_it_reads() {
    let Some(python) =
        python("natnetsdk_reads_every_field_we_write_and_our_decoder_reads_what_it_reads")
    else {
        return;
    };
    let cases = cases();
    let datagrams: Vec<((u8, u8), Vec<u8>)> = cases
        .iter()
        .map(|c| (c.reader, c.frame.datagram(c.layout)))
        .collect();
    // The SDK 4.0 layout read as 4.0 by natnetsdk, after the comparisons.
    let mut sdk_4_0: Vec<((u8, u8), Vec<u8>)> = cases
        .iter()
        .filter(|c| c.layout == SyntheticLayout::V3 && c.version.minor == 0 && c.version.major == 4)
        .map(|c| ((4, 0), c.frame.datagram(c.layout)))
        .collect();
    let n_sdk_4_0 = sdk_4_0.len();
    let mut all = datagrams.clone();
    all.append(&mut sdk_4_0);
    let read = natnetsdk(&python, &all);

    for (i, c) in cases.iter().enumerate() {
        let what = format!(
            "{} in {:?} (ours as {}, natnetsdk as {}.{})",
            c.name, c.layout, c.version, c.reader.0, c.reader.1
        );
        let d = &datagrams[i].1;
        let official = read[i]
            .get("frame")
            .unwrap_or_else(|| panic!("{what}: natnetsdk failed: {}", read[i]));
        assert_eq!(
            *official,
            meant(&c.frame, c.layout, d.len()),
            "{what}: natnetsdk read other than we meant"
        );
        let decoded = decode_frame(d, c.version).unwrap_or_else(|e| panic!("{what}: {e}"));
        assert_eq!(decoded.suffix, c.suffix, "{what}");
        let mut official = official.clone();
        for key in ["consumed", "end_of_data", "length"] {
            official.as_object_mut().unwrap().remove(key);
        }
        let precision_read = c.layout != SyntheticLayout::V3;
        assert_eq!(
            ours(&decoded.frame, precision_read),
            official,
            "{what}: our decoder read other than natnetsdk"
        );
        // natnetsdk sees only the tracking bit of a frame's rigid-body params; all of them.
        let params: Vec<u16> = decoded
            .frame
            .rigid_bodies
            .iter()
            .map(|b| b.params)
            .collect();
        let meant_params: Vec<u16> = c.frame.rigid_bodies.iter().map(|b| b.params).collect();
        assert_eq!(params, meant_params, "{what}");
    }
    for r in &read[cases.len()..] {
        let error = r["error"].as_str().unwrap_or_else(|| {
            panic!("natnetsdk read the SDK 4.0 layout as 4.0; docs/natnet.md is wrong: {r}")
        });
        assert!(error.contains("unpack requires a buffer"), "{error}");
    }
    assert_eq!(read.len(), cases.len() + n_sdk_4_0);
}
