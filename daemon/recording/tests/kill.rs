//! kill -9 mid-episode: a child process records at 4 000 messages per (simulated) second,
//! reports every flush on stdout, and is SIGKILLed while it writes. Everything it had flushed
//! must read back, exactly, with a "truncated" warning and no error.
//!
//! The child is this test binary re-executed with `BILBO_RECORDING_KILL_CHILD` set to the file
//! to write; in a normal run `child_writer` does nothing.

#![allow(clippy::unwrap_used)]

mod common;

use std::io::{BufRead, BufReader, Write};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use bilbo_recording::{ReadWarning, Recorder, RecorderOptions, read_recording};
use bilbo_shm_types::{Arm, EpisodeMode, InitialState, MethodCode};
use common::*;

const CHILD_ENV: &str = "BILBO_RECORDING_KILL_CHILD";

/// The child's work: 1 kHz of both arms' setpoints and states, flushed every 20 ms of simulated
/// time; after each flush it prints how many setpoints of the left arm are on disk. Runs until
/// killed (or 120 s of wall time, so a lost parent cannot leave it behind forever).
#[test]
fn child_writer() {
    let Ok(path) = std::env::var(CHILD_ENV) else {
        return;
    };
    let info = info(
        9,
        EpisodeMode::Bilbo,
        "B",
        InitialState::Hard,
        MethodCode::Opt,
    );
    let options = RecorderOptions {
        flush_interval_ns: 20 * MS,
        flush_messages: 100_000,
        ..RecorderOptions::default()
    };
    let mut r =
        Recorder::create(std::path::Path::new(&path), &info, &config(), options, T0).unwrap();
    let started = Instant::now();
    let mut out = std::io::stdout().lock();
    let mut k = 0u64;
    while started.elapsed() < Duration::from_secs(120) {
        for arm in Arm::BOTH {
            r.setpoint(arm, &setpoint(arm, k)).unwrap();
            r.arm_state(arm, &state(arm, k)).unwrap();
        }
        k += 1;
        if r.flush_if_due(T0 + k * MS).unwrap() {
            writeln!(out, "FLUSHED {k}").unwrap();
            out.flush().unwrap();
        }
    }
}

#[test]
fn a_recording_killed_mid_write_reads_up_to_its_last_flush() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("killed.mcap");
    let mut child = Command::new(std::env::current_exe().unwrap())
        .args([
            "--exact",
            "child_writer",
            "--nocapture",
            "--test-threads",
            "1",
        ])
        .env(CHILD_ENV, &path)
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let mut lines = BufReader::new(child.stdout.take().unwrap()).lines();
    // Let it flush 25 times (≥ 0.5 s of simulated episode), then kill it while it writes.
    let mut flushed = 0u64;
    let mut seen = 0;
    while seen < 25 {
        let line = lines.next().expect("the child ended early").unwrap();
        if let Some(n) = line.strip_prefix("FLUSHED ") {
            flushed = n.parse().unwrap();
            seen += 1;
        }
    }
    child.kill().unwrap(); // SIGKILL
    let status = child.wait().unwrap();
    assert!(
        !status.success(),
        "the child must have died from the signal"
    );
    // Flushes the parent had not read yet may have happened too; the last one *reported*
    // is a lower bound on what is on disk.
    let rec = read_recording(&path).unwrap();
    assert!(!rec.complete);
    let truncated = rec
        .warnings
        .iter()
        .find_map(|w| match w {
            ReadWarning::Truncated {
                at_byte, file_len, ..
            } => Some((*at_byte, *file_len)),
            _ => None,
        })
        .expect("a truncation warning");
    assert!(truncated.0 <= truncated.1);
    eprintln!(
        "killed after {} reported ticks; read {} ticks; truncated at byte {} of {}",
        flushed,
        rec.setpoints[0].len(),
        truncated.0,
        truncated.1
    );
    assert_eq!(rec.info.as_ref().unwrap().episode_id, 9);
    assert!(rec.config_toml.is_some());
    let n = rec.setpoints[0].len() as u64;
    assert!(n >= flushed, "read {n} < flushed {flushed}");
    // Exactly what was written, in order, nothing torn: every tick of both arms.
    for arm in Arm::BOTH {
        let sp = &rec.setpoints[arm.index()];
        let st = &rec.states[arm.index()];
        assert_eq!(sp.len() as u64, n);
        assert_eq!(st.len() as u64, n);
        for (k, (s, a)) in sp.iter().zip(st).enumerate() {
            assert_eq!(
                s.to_wire(&sp[..k]),
                setpoint(arm, k as u64),
                "{arm:?} setpoint {k}"
            );
            assert_eq!(
                a.to_wire().unwrap(),
                state(arm, k as u64),
                "{arm:?} state {k}"
            );
        }
    }
}
