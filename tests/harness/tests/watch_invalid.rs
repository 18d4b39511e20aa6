//! `bilboctl watch` and an event that does not validate. The events service is shared memory: a
//! sample from it is untrusted. Watch must neither show it as the daemon's nor drop it
//! silently: it says on stderr that it skipped it and why, and goes on to the next event.
//!
//! The test takes the daemon's place as the events service's one publisher (no daemon runs):
//! an event of another wire version, then the end of an episode.
#![allow(clippy::unwrap_used)]

use std::process::{Command, Stdio};

use std::time::{Duration, Instant};

use bilbo_harness::{Stack, bin_path};
use bilbo_shm_types::episode::{EpisodeStage, EventKind};
use bilbo_shm_types::{EpisodeEvent, Text, WIRE_VERSION, open, qos};

fn event(kind: EventKind, seq: u64, text: &str) -> EpisodeEvent {
    EpisodeEvent {
        version: WIRE_VERSION,
        kind: kind.code(),
        stage: EpisodeStage::Dynamic.code(),
        seq,
        t_ns: 1,
        episode_id: 7,
        text: Text::new(text).unwrap(),
        ..EpisodeEvent::default()
    }
}

#[test]
fn watch_says_it_skipped_an_invalid_event_and_shows_the_next_valid_one() {
    let stack = Stack::new();
    let service = open::events(stack.node(), &stack.names).unwrap();
    let publisher = open::publisher(&service, &qos::EVENTS).unwrap();
    let stderr_path = stack.path("watch.stderr");
    let mut watch = Command::new(bin_path("bilboctl"))
        .args(["watch", "--until-end", "--json"])
        .args(["--domain", &stack.domain, "--prefix", "bilbo"])
        .stdin(Stdio::null())
        .stdout(std::fs::File::create(stack.path("watch.stdout")).unwrap())
        .stderr(std::fs::File::create(&stderr_path).unwrap())
        .spawn()
        .unwrap();

    // Another wire version: valid in every other field.
    let mut bad = event(EventKind::Fault, 1, "from a writer of wire version 2");
    bad.version = 2;
    let deadline = Instant::now() + Duration::from_secs(60);
    while !std::fs::read_to_string(&stderr_path)
        .unwrap()
        .contains("skipped invalid event")
    {
        assert!(
            Instant::now() < deadline,
            "watch never said it skipped the invalid event; stderr: {}",
            std::fs::read_to_string(&stderr_path).unwrap()
        );
        publisher.send_copy(bad).unwrap();
        std::thread::sleep(Duration::from_millis(100));
    }
    publisher
        .send_copy(event(EventKind::EpisodeAborted, 2, "aborted by the test"))
        .unwrap();
    // The end event must end it; a watch that waits on is a failure, not a hang.
    let deadline = Instant::now() + Duration::from_secs(60);
    let status = loop {
        if let Some(status) = watch.try_wait().unwrap() {
            break status;
        }
        if Instant::now() > deadline {
            watch.kill().unwrap();
            panic!(
                "watch did not end on the end event; stderr: {}",
                std::fs::read_to_string(&stderr_path).unwrap()
            );
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    let stdout = std::fs::read_to_string(stack.path("watch.stdout")).unwrap();
    let stderr = std::fs::read_to_string(&stderr_path).unwrap();

    // The episode's end came through; the invalid event was never shown as an event.
    assert_eq!(
        status.code(),
        Some(1),
        "aborted → exit 1\n{stdout}\n{stderr}"
    );
    assert!(stdout.contains("aborted by the test"), "{stdout}");
    assert!(
        !stdout.contains("wire version 2"),
        "the invalid event was shown: {stdout}"
    );
    // Said, with the reason naming the field.
    let line = stderr
        .lines()
        .find(|l| l.contains("skipped invalid event #1"))
        .unwrap_or_else(|| panic!("{stderr}"));
    assert!(
        line.contains("version"),
        "the reason names the field: {line}"
    );
}
