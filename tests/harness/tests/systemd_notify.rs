//! bilbo-control speaks systemd's notify protocol (`docs/realtime.md`, "systemd"; tested without
//! systemd, a datagram socket standing in for it): READY=1 once both arm loops hold, WATCHDOG=1 while they
//! run, STATUS= lines, STOPPING=1 on SIGTERM.
#![allow(clippy::unwrap_used)]

use std::os::unix::net::UnixDatagram;
use std::time::{Duration, Instant};

use bilbo_harness::Stack;

fn messages(
    sock: &UnixDatagram,
    until: impl Fn(&[String]) -> bool,
    timeout: Duration,
) -> Vec<String> {
    let deadline = Instant::now() + timeout;
    let mut got = Vec::new();
    let mut buf = [0u8; 4096];
    while Instant::now() < deadline && !until(&got) {
        if let Ok(n) = sock.recv(&mut buf) {
            got.push(String::from_utf8_lossy(&buf[..n]).into_owned());
        }
    }
    got
}

#[test]
fn ready_watchdog_status_and_stopping_reach_systemd() {
    let mut s = Stack::new();
    let path = s.path("notify.sock");
    let sock = UnixDatagram::bind(&path).unwrap();
    sock.set_read_timeout(Some(Duration::from_millis(50)))
        .unwrap();
    s.spawn_arm("left", &[]);
    s.spawn_arm("right", &[]);
    let socket = path.to_str().unwrap().to_owned();
    let control = s.spawn_with_env(
        "bilbo-control",
        &["--set", "control.max_arm_state_age_ms=1000"],
        &[("NOTIFY_SOCKET", &socket), ("WATCHDOG_USEC", "500000")],
    );
    let got = messages(
        &sock,
        |m| {
            m.iter().any(|x| x.contains("READY=1"))
                && m.iter().filter(|x| x.contains("WATCHDOG=1")).count() >= 3
                && m.iter()
                    .any(|x| x.contains("STATUS=") && !x.contains("READY=1"))
        },
        Duration::from_secs(30),
    );
    let ready = got.iter().position(|x| x.contains("READY=1"));
    let first_ping = got.iter().position(|x| x.contains("WATCHDOG=1"));
    assert!(ready.is_some(), "READY=1 sent: {got:?}\n{}", s.logs());
    assert!(
        first_ping.is_some_and(|p| p > ready.unwrap_or(usize::MAX)),
        "watchdog pings only after READY: {got:?}"
    );
    assert!(
        got.iter()
            .any(|x| x.contains("STATUS=") && x.contains("holding")),
        "{got:?}"
    );
    s.proc(control).signal(libc::SIGTERM);
    let rest = messages(
        &sock,
        |m| m.iter().any(|x| x.contains("STOPPING=1")),
        Duration::from_secs(20),
    );
    assert!(
        rest.iter().any(|x| x.contains("STOPPING=1")),
        "STOPPING=1 on SIGTERM: {rest:?}"
    );
    assert!(s.proc(control).wait(Duration::from_secs(20)).success());
}
