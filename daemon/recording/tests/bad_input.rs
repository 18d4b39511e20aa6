//! Truncated, garbage and wrong files: a truncation is a warning with everything before it
//! read; anything that is not a recording is an error naming file, channel and offset.

#![allow(clippy::unwrap_used)]

mod common;

use std::borrow::Cow;
use std::collections::BTreeMap;
use std::io::Cursor;
use std::path::Path;

use bilbo_recording::{OutcomeResult, ReadError, ReadWarning, read_recording};
use bilbo_shm_types::{EpisodeMode, InitialState, MethodCode};
use common::*;

fn episode(dir: &Path) -> (std::path::PathBuf, Vec<u8>) {
    let path = dir.join("full.mcap");
    let i = info(
        5,
        EpisodeMode::DynamicOnly,
        "A",
        InitialState::Easy,
        MethodCode::Tc,
    );
    let obs = [
        observation(0.2, 0.3, 1.6),
        observation(0.5, 0.75, 1.4),
        observation(0.65, 0.8, 1.3),
    ];
    write_episode(&path, &i, 400, &obs, OutcomeResult::Succeeded);
    let bytes = std::fs::read(&path).unwrap();
    (path, bytes)
}

#[test]
fn every_truncation_reads_a_prefix_with_a_warning() {
    let dir = tempfile::tempdir().unwrap();
    let (full_path, bytes) = episode(dir.path());
    let full = read_recording(&full_path).unwrap();
    assert!(
        full.complete && full.warnings.is_empty(),
        "{:?}",
        full.warnings
    );
    let total = full.message_count();
    assert_eq!(full.setpoints[0].len(), 400);

    let cut_path = dir.path().join("cut.mcap");
    let mut previous = 0;
    let mut cuts: Vec<usize> = (8..bytes.len()).step_by(bytes.len() / 300 + 1).collect();
    cuts.extend([8, 9, 16, bytes.len() - 8, bytes.len() - 1]);
    cuts.sort_unstable();
    for cut in cuts {
        std::fs::write(&cut_path, &bytes[..cut]).unwrap();
        let rec = read_recording(&cut_path)
            .unwrap_or_else(|e| panic!("cut at {cut} of {}: {e}", bytes.len()));
        assert!(!rec.complete, "cut at {cut}");
        let at = rec
            .truncated_at()
            .unwrap_or_else(|| panic!("cut at {cut}: no warning"));
        assert!(at as usize <= cut, "cut at {cut}: truncated at {at}");
        let n = rec.message_count();
        assert!(
            n >= previous && n <= total,
            "cut at {cut}: {n} messages after {previous}"
        );
        previous = n;
        // What was read is exactly the start of the full recording.
        for arm in 0..2 {
            assert_eq!(
                rec.setpoints[arm][..],
                full.setpoints[arm][..rec.setpoints[arm].len()]
            );
        }
        assert_eq!(rec.events[..], full.events[..rec.events.len()]);
        let w = rec
            .warnings
            .iter()
            .find(|w| matches!(w, ReadWarning::Truncated { .. }))
            .unwrap();
        assert!(
            w.to_string()
                .contains(&format!("truncated at byte {at} of {cut}")),
            "{w}"
        );
    }
    // Cutting only the closing magic loses no message.
    std::fs::write(&cut_path, &bytes[..bytes.len() - 8]).unwrap();
    assert_eq!(read_recording(&cut_path).unwrap().message_count(), total);
}

#[test]
fn not_mcap_is_an_error_naming_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("notes.mcap");
    std::fs::write(&p, b"# just some markdown\n").unwrap();
    let e = read_recording(&p).unwrap_err();
    assert!(matches!(e, ReadError::NotMcap { .. }), "{e}");
    let msg = e.to_string();
    assert!(
        msg.contains("notes.mcap") && msg.contains("not an MCAP file"),
        "{msg}"
    );
    // Shorter than the magic.
    std::fs::write(&p, b"\x89MC").unwrap();
    assert!(matches!(
        read_recording(&p).unwrap_err(),
        ReadError::NotMcap { .. }
    ));
    std::fs::write(&p, b"").unwrap();
    assert!(matches!(
        read_recording(&p).unwrap_err(),
        ReadError::NotMcap { .. }
    ));
    let missing = read_recording(&dir.path().join("missing.mcap")).unwrap_err();
    assert!(
        matches!(missing, ReadError::Io { .. }) && missing.to_string().contains("missing.mcap")
    );
}

/// (offset, opcode, length) of every top-level record, by the MCAP framing.
fn records(bytes: &[u8]) -> Vec<(usize, u8, usize)> {
    let mut out = Vec::new();
    let mut at = 8;
    while at + 9 <= bytes.len() {
        let len = u64::from_le_bytes(bytes[at + 1..at + 9].try_into().unwrap()) as usize;
        out.push((at, bytes[at], len));
        at += 9 + len;
    }
    out
}

#[test]
fn corruption_inside_the_file_is_an_error_with_its_offset() {
    let dir = tempfile::tempdir().unwrap();
    let (_, mut bytes) = episode(dir.path());
    // Flip a byte in the middle of the second chunk's compressed data.
    let chunks: Vec<_> = records(&bytes)
        .into_iter()
        .filter(|r| r.1 == 0x06)
        .collect();
    assert!(chunks.len() > 3, "{chunks:?}");
    let (offset, _, len) = chunks[1];
    bytes[offset + 9 + len - len / 3] ^= 0x5a;
    let p = dir.path().join("corrupt.mcap");
    std::fs::write(&p, &bytes).unwrap();
    match read_recording(&p) {
        Err(e @ ReadError::Record { .. }) => {
            let msg = e.to_string();
            assert!(
                msg.contains(&format!("at byte {offset}")) && msg.contains("chunk"),
                "{msg}"
            );
            assert!(msg.contains("corrupt.mcap"), "{msg}");
        }
        Err(e) => panic!("unexpected error {e}"),
        Ok(r) => panic!("read a corrupt file: {:?}", r.warnings),
    }
}

/// A hand-made MCAP with one channel on a bilbo topic.
fn custom(schema_name: &str, schema_encoding: &str, topic: &str, payloads: &[&[u8]]) -> Vec<u8> {
    let mut out = Cursor::new(Vec::new());
    {
        let mut w = mcap::WriteOptions::new()
            .compression(None)
            .create(&mut out)
            .unwrap();
        let schema = w.add_schema(schema_name, schema_encoding, b"{}").unwrap();
        let ch = w
            .add_channel(schema, topic, "json", &BTreeMap::new())
            .unwrap();
        for (i, p) in payloads.iter().enumerate() {
            w.write_to_known_channel(
                &mcap::records::MessageHeader {
                    channel_id: ch,
                    sequence: i as u32,
                    log_time: 10 + i as u64,
                    publish_time: 10,
                },
                p,
            )
            .unwrap();
        }
        w.attach(&mcap::Attachment {
            log_time: 0,
            create_time: 0,
            name: "other.bin".into(),
            media_type: "application/octet-stream".into(),
            data: Cow::Borrowed(b"x"),
        })
        .unwrap();
        w.finish().unwrap();
    }
    out.into_inner()
}

#[test]
fn wrong_schema_is_an_error_naming_the_channel() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("ros.mcap");
    std::fs::write(
        &p,
        custom(
            "sensor_msgs/JointState",
            "ros2msg",
            "/arm/left/setpoint",
            &[],
        ),
    )
    .unwrap();
    let e = read_recording(&p).unwrap_err();
    let msg = e.to_string();
    assert!(matches!(e, ReadError::WrongSchema { .. }), "{msg}");
    assert!(
        msg.contains("/arm/left/setpoint") && msg.contains("sensor_msgs/JointState"),
        "{msg}"
    );
    assert!(
        msg.contains("bilbo.recording.v1.JointSetpoint") && msg.contains("ros.mcap"),
        "{msg}"
    );
}

#[test]
fn a_message_that_does_not_parse_is_an_error_naming_channel_and_offset() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("bad-msg.mcap");
    let good = serde_json::to_vec(&bilbo_recording::SetpointRecord::from(&setpoint(
        bilbo_shm_types::Arm::Left,
        0,
    )))
    .unwrap();
    let bytes = custom(
        "bilbo.recording.v1.JointSetpoint",
        "jsonschema",
        "/arm/left/setpoint",
        &[&good, br#"{"t_ns": "soon"}"#],
    );
    std::fs::write(&p, &bytes).unwrap();
    let e = read_recording(&p).unwrap_err();
    let msg = e.to_string();
    match &e {
        ReadError::Message {
            topic,
            offset,
            sequence,
            log_time_ns,
            ..
        } => {
            assert_eq!(topic, "/arm/left/setpoint");
            assert_eq!(*sequence, 1);
            assert_eq!(*log_time_ns, 11);
            assert!(*offset > 8 && (*offset as usize) < bytes.len());
        }
        other => panic!("unexpected {other}"),
    }
    assert!(
        msg.contains("bad-msg.mcap") && msg.contains("t_ns"),
        "{msg}"
    );
}

#[test]
fn unknown_topics_are_skipped_with_a_warning() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("extra.mcap");
    std::fs::write(
        &p,
        custom("x.Timing", "jsonschema", "/timing", &[b"{}", b"{}"]),
    )
    .unwrap();
    let rec = read_recording(&p).unwrap();
    assert!(rec.complete);
    assert_eq!(
        rec.warnings,
        vec![ReadWarning::UnknownTopic {
            topic: "/timing".into(),
            messages: 2
        }]
    );
    assert!(rec.info.is_none() && rec.config_toml.is_none());
}

#[test]
fn mcap_magic_then_garbage_is_truncated_at_once() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("garbage.mcap");
    let mut bytes = mcap::MAGIC.to_vec();
    bytes.extend((0..4096u32).map(|i| (i.wrapping_mul(2_654_435_761) >> 24) as u8));
    std::fs::write(&p, &bytes).unwrap();
    match read_recording(&p) {
        Ok(rec) => {
            assert_eq!(rec.message_count(), 0);
            assert_eq!(rec.truncated_at(), Some(8));
        }
        Err(e) => assert!(matches!(e, ReadError::Record { offset: 8, .. }), "{e}"),
    }
}
