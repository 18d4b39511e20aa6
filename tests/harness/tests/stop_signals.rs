//! Every long-running process ends cleanly (exit 0) when SIGTERM and SIGCONT arrive together,
//! as systemd sends them: `systemctl stop` is SIGTERM followed at once by SIGCONT, so that a
//! stopped unit wakes up to see its SIGTERM.
//!
//! A process that keeps only the *last* signal it caught — iceoryx2's own signal handling does,
//! for SIGCONT as for SIGTERM — loses the SIGTERM when the SIGCONT lands before its loop has
//! looked: it never ends. The bilbo processes poll a flag that SIGTERM and SIGINT alone set.
//! That window is microseconds wide, so this end-to-end check of systemd's stop sequence is not
//! a deterministic reproduction of the lost SIGTERM; the flag's own property (SIGCONT after
//! SIGTERM leaves the request in place) is tested in bilbo-process (`tests/termination.rs`).
#![allow(clippy::unwrap_used)]

use bilbo_harness::Stack;
use bilbo_harness::full::{FullStack, Peer, STEP};
use bilbo_mocap::{LengthUnit, MarkerFrame, MarkerRecording, write_c3d_markers};
use bilbo_shm_types::{ProcessKind, open};

/// SIGTERM and at once SIGCONT; then the exit, which must be 0 (a process that lost the
/// SIGTERM is killed after [`STEP`] and fails the test).
fn stop_as_systemd_does(stack: &mut Stack, index: usize, name: &str) {
    let proc = stack.proc(index);
    proc.signal(libc::SIGTERM);
    proc.signal(libc::SIGCONT);
    let status = proc.wait(STEP);
    assert!(
        status.success(),
        "{name} did not end cleanly on SIGTERM + SIGCONT ({status})\n{}",
        stack.logs()
    );
}

/// Waits for a heartbeat of `kind` from `pid` (the process is up and in its loop).
fn wait_heartbeat(stack: &mut Stack, kind: ProcessKind, pid: u32, name: &str) {
    let service = open::heartbeat(stack.node(), &stack.names, kind).unwrap();
    let sub = service.subscriber_builder().create().unwrap();
    stack.wait_for(&format!("a heartbeat of {name}"), STEP, |_| {
        let mut seen = false;
        while let Ok(Some(b)) = sub.receive() {
            seen |= b.payload().validate().is_ok() && b.payload().pid == pid;
        }
        seen
    });
}

#[test]
fn every_process_of_the_stack_ends_on_sigterm_and_sigcont_together() {
    let mut f = FullStack::start(&[]);
    for p in Peer::STOP_ORDER {
        let i = f.index(p);
        stop_as_systemd_does(&mut f.stack, i, p.name());
        eprintln!("{}: ended cleanly on SIGTERM + SIGCONT", p.name());
    }
}

#[test]
fn the_replay_ends_on_sigterm_and_sigcont_together() {
    let mut s = Stack::new();
    let file = s.path("still_bag.c3d");
    let frames = (0..120)
        .map(|k| MarkerFrame {
            frame_number: 1 + k,
            time_s: k as f64 / 120.0,
            markers: vec![Some([0.1, 1.0, 0.0]), Some([-0.1, 1.0, 0.0])],
        })
        .collect();
    let recording = MarkerRecording {
        rate_hz: 120.0,
        labels: vec!["a".into(), "b".into()],
        frames,
        source_length_unit: LengthUnit::Meters,
    };
    write_c3d_markers(&file, &recording).unwrap();
    // Waiting for subscribers that never come: the process stays in its waiting loop.
    let i = s.spawn(
        "bilbo-mocap-replay",
        &[file.to_str().unwrap(), "--wait-subscribers", "99"],
    );
    let pid = s.proc(i).pid();
    wait_heartbeat(&mut s, ProcessKind::Mocap, pid, "bilbo-mocap-replay");
    stop_as_systemd_does(&mut s, i, "bilbo-mocap-replay");
}

#[test]
fn the_natnet_bridge_ends_on_sigterm_and_sigcont_together() {
    let mut s = Stack::new();
    // No Motive at this address: the bridge keeps retrying the connection, once a second.
    let i = s.spawn("bilbo-natnet", &["--server", "127.0.0.1:9"]);
    let pid = s.proc(i).pid();
    wait_heartbeat(&mut s, ProcessKind::Mocap, pid, "bilbo-natnet");
    stop_as_systemd_does(&mut s, i, "bilbo-natnet");
}
