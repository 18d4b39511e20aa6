//! The process end to end: `bilbo-sim-mocap` as a child process in a test-only iceoryx2
//! domain. The test plays both arms (it creates their state blackboards and writes valid
//! states at 1 kHz, as bilbo-arm does), plays bilbo-control's episode events, and receives the
//! marker frames and heartbeats: frames arrive at about the rate, all valid and marked
//! simulated; the default demonstration's Opt-DMP fling executed by the fake arms opens the
//! hard bag A as the markers' metrics show; a garbage state is skipped; silent arms degrade
//! the heartbeat; an episode start brings a fresh (shut) bag; SIGTERM ends it with exit 0.
#![allow(clippy::unwrap_used)]

mod common;

use std::io::{BufRead, BufReader};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use bilbo_control_core::{Schedule, wait_for_next_tick};
use bilbo_process::{MonotonicClock, monotonic_ns};
use bilbo_shm_types::domain::{domain_config, remove_global_mgmt_files, unique_test_prefix};
use bilbo_shm_types::open::{self, Blackboard};
use bilbo_shm_types::setpoint::BLACKBOARD_KEY;
use bilbo_shm_types::{
    Arm, ArmState, EpisodeEvent, EpisodeStage, EventKind, HealthStatus, Heartbeat, MarkerFrame,
    MarkerSource, ProcessKind, ServiceNames, WIRE_VERSION, qos,
};
use common::{Pair, arm_state, median_metrics, planned_fling};
use iceoryx2::node::Node;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::port::writer::{EntryHandleMut, Writer};
use iceoryx2::prelude::{NodeBuilder, PortFactory, ipc};

/// Long enough for a loaded machine to start a process and open its services.
const TIMEOUT: Duration = Duration::from_secs(30);
const MS: u64 = 1_000_000;

/// A child process, killed and reaped when dropped (also when an assertion fails); its stderr
/// is collected and echoed.
struct ChildGuard {
    child: Option<Child>,
    stderr: Arc<Mutex<String>>,
    reader: Option<JoinHandle<()>>,
}

impl ChildGuard {
    fn spawn(args: &[&str]) -> ChildGuard {
        let mut child = Command::new(env!("CARGO_BIN_EXE_bilbo-sim-mocap"))
            .args(args)
            .env("RUST_LOG", "info")
            .stdin(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let pipe = child.stderr.take().unwrap();
        let stderr = Arc::new(Mutex::new(String::new()));
        let sink = Arc::clone(&stderr);
        let reader = std::thread::spawn(move || {
            for line in BufReader::new(pipe).lines() {
                let Ok(line) = line else { break };
                eprintln!("[bilbo-sim-mocap] {line}");
                let mut s = sink.lock().unwrap();
                s.push_str(&line);
                s.push('\n');
            }
        });
        ChildGuard {
            child: Some(child),
            stderr,
            reader: Some(reader),
        }
    }

    fn pid(&self) -> u32 {
        self.child.as_ref().unwrap().id()
    }

    fn still_running(&mut self) -> bool {
        self.child.as_mut().unwrap().try_wait().unwrap().is_none()
    }

    fn stderr(&self) -> String {
        self.stderr.lock().unwrap().clone()
    }

    /// Waits for the exit (killed after the deadline); its status and all of stderr.
    #[allow(clippy::zombie_processes)] // `try_wait` reaps it.
    fn wait_exit(mut self) -> (Option<ExitStatus>, String) {
        let mut child = self.child.take().unwrap();
        let deadline = Instant::now() + TIMEOUT;
        let mut status = None;
        while Instant::now() < deadline {
            if let Some(s) = child.try_wait().unwrap() {
                status = Some(s);
                break;
            }
            std::thread::sleep(Duration::from_millis(5));
        }
        if status.is_none() {
            let _ = child.kill();
            let _ = child.wait();
        }
        if let Some(r) = self.reader.take() {
            let _ = r.join();
        }
        (status, self.stderr())
    }

    fn terminate(self) -> (Option<ExitStatus>, String) {
        let pid = self.pid().to_string();
        assert!(
            Command::new("kill")
                .args(["-TERM", &pid])
                .status()
                .unwrap()
                .success()
        );
        self.wait_exit()
    }
}

impl Drop for ChildGuard {
    fn drop(&mut self) {
        if let Some(mut c) = self.child.take() {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

/// Removes the domain's global_mgmt file at the end, also when the test fails.
struct DomainCleanup(String);

impl Drop for DomainCleanup {
    fn drop(&mut self) {
        let _ = remove_global_mgmt_files(&self.0);
    }
}

fn wait_until(what: &str, mut cond: impl FnMut() -> bool) {
    let deadline = Instant::now() + TIMEOUT;
    while !cond() {
        assert!(Instant::now() < deadline, "timed out waiting for {what}");
        std::thread::sleep(Duration::from_millis(1));
    }
}

/// One arm as bilbo-arm presents it: its state blackboard, written by the test.
struct FakeArm {
    service: Blackboard<ipc::Service>,
    _writer: Writer<ipc::Service, u32>,
    entry: EntryHandleMut<ipc::Service, u32, ArmState>,
}

impl FakeArm {
    fn create(node: &Node<ipc::Service>, names: &ServiceNames, arm: Arm) -> FakeArm {
        let service = open::create_arm_state_blackboard(node, names, arm).unwrap();
        let writer = service.writer_builder().create().unwrap();
        let entry = writer.entry::<ArmState>(&BLACKBOARD_KEY).unwrap();
        FakeArm {
            service,
            _writer: writer,
            entry,
        }
    }
}

/// A received frame.
struct Received {
    frame_number: u64,
    t_ns: u64,
    points: Vec<[f64; 3]>,
}

/// The test's side of the stack: both fake arms on one 1 kHz grid, the marker and heartbeat
/// subscribers, the events publisher.
struct Rig {
    left: FakeArm,
    right: FakeArm,
    markers: Subscriber<ipc::Service, MarkerFrame, ()>,
    heartbeats: Subscriber<ipc::Service, Heartbeat, ()>,
    events: Publisher<ipc::Service, EpisodeEvent, ()>,
    schedule: Schedule,
    seq: u64,
    last: Option<(u64, Pair)>,
    received: Vec<Received>,
    statuses: Vec<(u64, HealthStatus)>,
    pid: u32,
}

impl Rig {
    /// One tick: sleep to its deadline, let `pair` (if any) be what both arms measured at it,
    /// then take what arrived. Returns the tick's number and deadline.
    fn tick(&mut self, pair: impl FnOnce(u64) -> Option<Pair>) -> u64 {
        let wake = wait_for_next_tick(&MonotonicClock, &mut self.schedule);
        if let Some(p) = pair(wake.tick) {
            self.seq += 1;
            let t = wake.deadline_ns;
            let (prev_t, prev) = self.last.unwrap_or((t - MS, p));
            let dt = (t - prev_t) as f64 * 1e-9;
            self.left
                .entry
                .update_with_copy(arm_state(Arm::Left, self.seq, t, p.0, prev.0, dt));
            self.right
                .entry
                .update_with_copy(arm_state(Arm::Right, self.seq, t, p.1, prev.1, dt));
            self.last = Some((t, p));
        }
        self.take();
        wake.tick
    }

    fn take(&mut self) {
        while let Some(s) = self.markers.receive().unwrap() {
            let f: &MarkerFrame = &s;
            f.validate().unwrap();
            assert_eq!(f.source, MarkerSource::Sim.code());
            if let Some(last) = self.received.last() {
                assert!(f.frame_number > last.frame_number && f.t_ns > last.t_ns);
            }
            self.received.push(Received {
                frame_number: f.frame_number,
                t_ns: f.t_ns,
                points: f.points().to_vec(),
            });
        }
        let field = bilbo_shm_types::Field::new("Heartbeat", "status");
        while let Some(h) = self.heartbeats.receive().unwrap() {
            h.validate().unwrap();
            assert_eq!((h.process, h.pid), (ProcessKind::Mocap.code(), self.pid));
            let status = HealthStatus::decode(h.status, field).unwrap();
            self.statuses.push((h.t_ns, status));
        }
    }

    fn hold(&mut self, pair: Pair, ms: u64) {
        for _ in 0..ms {
            self.tick(|_| Some(pair));
        }
    }

    /// The planned samples on the grid: tick k after the start plays sample k (a tick the
    /// test's loop skipped skips its sample, so positions always match their stamps).
    fn play(&mut self, path: &[Pair]) {
        let start = self.schedule.next_tick_number();
        loop {
            let mut done = false;
            self.tick(|tick| {
                let k = (tick - start) as usize;
                done = k + 1 >= path.len();
                Some(path[k.min(path.len() - 1)])
            });
            if done {
                return;
            }
        }
    }

    /// The arms write nothing for `ms`.
    fn silent(&mut self, ms: u64) {
        for _ in 0..ms {
            self.tick(|_| None);
        }
    }

    /// The points of the frames captured in `[from, to)` (ns).
    fn frames_between(&self, from: u64, to: u64) -> Vec<Vec<[f64; 3]>> {
        self.received
            .iter()
            .filter(|f| (from..to).contains(&f.t_ns))
            .map(|f| f.points.clone())
            .collect()
    }

    /// Whether a heartbeat with `status` was sent at or after `since`.
    fn saw(&self, status: HealthStatus, since: u64) -> bool {
        self.statuses
            .iter()
            .any(|&(t, s)| s == status && t >= since)
    }
}

#[test]
fn frames_of_the_bag_the_arms_fling_arrive_valid_and_at_the_rate() {
    let path = planned_fling();
    let (start, end) = (path[0], *path.last().unwrap());
    let prefix = unique_test_prefix();
    let _cleanup = DomainCleanup(prefix.clone());
    let names = ServiceNames::new("bilbo").unwrap();
    let node = NodeBuilder::new()
        .config(&domain_config(&prefix).unwrap())
        .create::<ipc::Service>()
        .unwrap();
    // The arms' blackboards exist before the source starts only by chance in a real stack;
    // here the source is started first and finds them when they appear.
    let mut child = ChildGuard::spawn(&[
        "--domain",
        &prefix,
        "--prefix",
        "bilbo",
        "--bag",
        "A",
        "--state",
        "hard",
        "--seed",
        "7",
        "--rate-hz",
        "120",
    ]);
    let pid = child.pid();
    let marker_service = open::markers(&node, &names).unwrap();
    let heartbeat_service = open::heartbeat(&node, &names, ProcessKind::Mocap).unwrap();
    let event_service = open::events(&node, &names).unwrap();
    let mut rig = Rig {
        left: FakeArm::create(&node, &names, Arm::Left),
        right: FakeArm::create(&node, &names, Arm::Right),
        markers: marker_service.subscriber_builder().create().unwrap(),
        heartbeats: heartbeat_service.subscriber_builder().create().unwrap(),
        events: open::publisher(&event_service, &qos::EVENTS).unwrap(),
        schedule: Schedule::new(monotonic_ns(), MS).unwrap(),
        seq: 0,
        last: None,
        received: Vec::new(),
        statuses: Vec::new(),
        pid,
    };
    wait_until("bilbo-sim-mocap to read both arms' states", || {
        assert!(child.still_running(), "bilbo-sim-mocap exited early");
        rig.left.service.dynamic_config().number_of_readers() > 0
            && rig.right.service.dynamic_config().number_of_readers() > 0
    });
    assert!(child.stderr().contains("NOT A PHYSICS SIMULATION"));
    // No arm state yet, no frame yet.
    rig.take();
    assert!(rig.received.is_empty());

    // Rest at the fling's start: frames come, of a shut hard bag.
    rig.schedule = Schedule::new(monotonic_ns(), MS).unwrap();
    let t_rest = monotonic_ns();
    rig.hold(start, 1500);
    let t_fling = monotonic_ns();
    assert!(rig.saw(HealthStatus::Ready, t_rest), "{:?}", rig.statuses);
    // About 120 Hz: frame numbers and capture stamps (the source's own grid), and what this
    // subscriber received in the time (generous bounds: no timing is asserted).
    let rest: Vec<&Received> = rig.received.iter().filter(|f| f.t_ns >= t_rest).collect();
    let (first, last) = (rest[0], rest[rest.len() - 1]);
    let rate =
        (last.frame_number - first.frame_number) as f64 / ((last.t_ns - first.t_ns) as f64 * 1e-9);
    eprintln!(
        "{} frames received in 1.5 s of rest; numbered at {rate:.1} Hz of capture time",
        rest.len()
    );
    assert!((60.0..=121.0).contains(&rate), "{rate} Hz");
    assert!((60..=200).contains(&rest.len()), "{} frames", rest.len());

    // A garbage state on the left blackboard: skipped, the source carries on.
    let mut garbage = arm_state(
        Arm::Left,
        rig.seq + 1,
        monotonic_ns(),
        start.0,
        start.0,
        1e-3,
    );
    garbage.q[2] = f64::NAN;
    rig.left.entry.update_with_copy(garbage);
    rig.seq += 1;
    // Left on the blackboard for 10 reads.
    rig.silent(10);
    rig.hold(start, 20);

    // The fling, then rest at its end: the bag measures open.
    rig.play(path);
    let t_end = monotonic_ns();
    rig.hold(end, 2000);
    let before = median_metrics(&rig.frames_between(t_rest + 500 * MS, t_fling), "A");
    let after = median_metrics(&rig.frames_between(t_end + 1000 * MS, u64::MAX), "A");
    eprintln!(
        "through the process: area ratio {:.2} → {:.2}, volume ratio {:.2} → {:.2}",
        before.0, after.0, before.1, after.1
    );
    assert!(
        after.0 > before.0 + 0.2 && after.1 > before.1 + 0.2,
        "{before:?} → {after:?}"
    );

    // The arms go silent: degraded, frames keep coming; back: ready.
    let t_silent = monotonic_ns();
    let n = rig.received.len();
    rig.silent(400);
    assert!(
        rig.saw(HealthStatus::Degraded, t_silent),
        "{:?}",
        rig.statuses
    );
    assert!(rig.received.len() > n + 10);
    let t_back = monotonic_ns();
    rig.hold(end, 400);
    assert!(rig.saw(HealthStatus::Ready, t_back), "{:?}", rig.statuses);

    // bilbo-control starts episode 4: the source makes a fresh, shut bag (seed 7 + 4).
    let started = EpisodeEvent {
        version: WIRE_VERSION,
        kind: EventKind::EpisodeStarted.code(),
        stage: EpisodeStage::Dynamic.code(),
        seq: 1,
        t_ns: monotonic_ns(),
        episode_id: 4,
        ..EpisodeEvent::default()
    };
    started.validate().unwrap();
    assert_eq!(rig.events.send_copy(started).unwrap(), 1);
    rig.hold(end, 100);
    let t_reset = monotonic_ns();
    rig.hold(end, 600);
    let reset = median_metrics(&rig.frames_between(t_reset, u64::MAX), "A");
    eprintln!("after the episode start: area ratio {:.2}", reset.0);
    assert!(reset.0 < 0.3 && reset.0 < after.0 - 0.3, "{reset:?}");

    assert!(child.still_running());
    let (status, stderr) = child.terminate();
    assert!(
        status.is_some_and(|s| s.success()),
        "bilbo-sim-mocap did not exit 0 on SIGTERM: {status:?}"
    );
    rig.take();
    assert_eq!(
        rig.statuses.last().map(|s| s.1),
        Some(HealthStatus::Stopping)
    );
    assert!(
        stderr.contains("left arm state skipped (invalid: ArmState.q[2]"),
        "{stderr}"
    );
    assert!(
        stderr.contains("episode 4 started: a fresh bag A (hard state, seed 11)"),
        "{stderr}"
    );
    assert!(stderr.contains("skipped left 1 right 0"), "{stderr}");
    assert!(stderr.contains("0 rejected"), "{stderr}");
}

#[test]
fn bad_arguments_are_clear_errors_and_exit_1() {
    let prefix = unique_test_prefix();
    let _cleanup = DomainCleanup(prefix.clone());
    for (args, message) in [
        (
            &["--bag", "Z"][..],
            "bag \"Z\": the surrogate bag has parameters only",
        ),
        (&["--rate-hz", "5000"][..], "frame rate 5000 Hz"),
        (&["--set", "demonstration.nope=1"][..], "nope"),
    ] {
        let mut all = vec!["--domain", prefix.as_str()];
        all.extend_from_slice(args);
        let (status, stderr) = ChildGuard::spawn(&all).wait_exit();
        assert_eq!(status.and_then(|s| s.code()), Some(1), "{args:?}: {stderr}");
        assert!(stderr.contains(message), "{args:?}: {stderr}");
    }
}

#[test]
fn without_arms_it_waits_starting_and_sigint_ends_it_with_exit_0() {
    let prefix = unique_test_prefix();
    let _cleanup = DomainCleanup(prefix.clone());
    let names = ServiceNames::new("bilbo").unwrap();
    let node = NodeBuilder::new()
        .config(&domain_config(&prefix).unwrap())
        .create::<ipc::Service>()
        .unwrap();
    let mut child = ChildGuard::spawn(&["--domain", &prefix, "--bag", "c", "--state", "easy"]);
    let pid = child.pid();
    let heartbeats = open::heartbeat(&node, &names, ProcessKind::Mocap)
        .unwrap()
        .subscriber_builder()
        .create()
        .unwrap();
    let markers = open::markers(&node, &names)
        .unwrap()
        .subscriber_builder()
        .create()
        .unwrap();
    // Half a second of `starting` heartbeats, no frame: there are no arms, so no bag yet.
    let field = bilbo_shm_types::Field::new("Heartbeat", "status");
    let mut starting = 0;
    let deadline = Instant::now() + TIMEOUT;
    while starting < 5 {
        assert!(Instant::now() < deadline, "no starting heartbeats");
        assert!(child.still_running(), "bilbo-sim-mocap exited early");
        while let Some(h) = heartbeats.receive().unwrap() {
            assert_eq!(h.pid, pid);
            assert_eq!(
                HealthStatus::decode(h.status, field).unwrap(),
                HealthStatus::Starting
            );
            starting += 1;
        }
        assert!(markers.receive().unwrap().is_none(), "a frame without arms");
        std::thread::sleep(Duration::from_millis(5));
    }
    assert!(
        Command::new("kill")
            .args(["-INT", &pid.to_string()])
            .status()
            .unwrap()
            .success()
    );
    let (status, stderr) = child.wait_exit();
    assert!(status.is_some_and(|s| s.success()), "{status:?}: {stderr}");
    assert!(stderr.contains("bag C (easy state, seed 0)"), "{stderr}");
    assert!(stderr.contains("stopping: 0 frames sent"), "{stderr}");
}
