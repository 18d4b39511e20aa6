//! A full simulated BILBO episode through the real processes (`bilboctl demo`: both simulated
//! arms, bilbo-control, bilbo-planner, bilbo-perception, the surrogate bag): the episode ends
//! open and round, every setpoint the arms were sent passes the Franka controller's check, the
//! recording is complete, and nothing is left behind.
#![allow(clippy::unwrap_used)]

use std::process::Command;

use bilbo_harness::bin_path;
use bilbo_trajectory::FciChecker;

#[test]
fn a_simulated_bilbo_episode_ends_open_and_round_with_every_setpoint_within_the_limits() {
    let out = tempfile::tempdir().unwrap();
    let running = Command::new(bin_path("bilboctl"))
        .args(["demo", "--seed", "1", "--out"])
        .arg(out.path())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("bilboctl demo starts");
    let pid = running.id();
    let child = running.wait_with_output().expect("bilboctl demo runs");
    let stdout = String::from_utf8_lossy(&child.stdout);
    let stderr = String::from_utf8_lossy(&child.stderr);
    let logs = || {
        let mut all = String::new();
        for e in std::fs::read_dir(out.path().join("logs"))
            .into_iter()
            .flatten()
            .flatten()
        {
            all.push_str(&format!("----- {} -----\n", e.path().display()));
            all.push_str(&std::fs::read_to_string(e.path()).unwrap_or_default());
        }
        all
    };
    assert!(
        child.status.success(),
        "the demo episode did not succeed ({})\n{stdout}\n{stderr}\n{}",
        child.status,
        logs()
    );
    assert!(stdout.contains("episode_succeeded"), "{stdout}");

    // The recording: complete, with the outcome, and every setpoint within each arm's limits.
    let mcap: Vec<_> = std::fs::read_dir(out.path())
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == "mcap"))
        .collect();
    assert_eq!(mcap.len(), 1, "one episode, one recording: {mcap:?}");
    let rec = bilbo_recording::read_recording(&mcap[0]).unwrap();
    assert!(
        rec.complete,
        "the recording is complete: {:?}",
        rec.warnings
    );
    assert!(rec.outcome().is_some(), "the outcome is recorded");
    assert!(!rec.plans.is_empty(), "the plans are recorded");
    let (left, right) = bilbo_config::defaults().unwrap().arm_limits();
    for (arm, limits) in [(0, &left), (1, &right)] {
        let sps = &rec.setpoints[arm];
        assert!(sps.len() > 10_000, "arm {arm}: {} setpoints", sps.len());
        for w in sps.windows(2) {
            assert_eq!(
                w[1].seq,
                w[0].seq + 1,
                "arm {arm}: every setpoint is recorded, in order"
            );
        }
        let mut checker = FciChecker::at_rest(limits, &sps[0].q);
        let mut first = None;
        for (k, sp) in sps.iter().enumerate() {
            checker.step(&sp.q, k, true, &mut |v| {
                if first.is_none() {
                    first = Some(v);
                }
            });
        }
        assert!(
            first.is_none(),
            "arm {arm} was sent a violating setpoint: {first:?}"
        );
    }
    // The stack went down cleanly: its domain left nothing in /dev/shm but iceoryx2's
    // management file, which the demo removes too.
    let prefix = format!("bilbo_demo{pid}_");
    let left_over: Vec<_> = std::fs::read_dir("/dev/shm")
        .unwrap()
        .flatten()
        .filter(|e| e.file_name().to_string_lossy().starts_with(&prefix))
        .collect();
    assert!(left_over.is_empty(), "left in /dev/shm: {left_over:?}");
}
