//! The process end to end: `bilbo-planner` as a child process in a test-only iceoryx2 domain;
//! plan requests sent, replies, trajectories and heartbeats received by the test, which checks
//! every trajectory itself (wire validation, the FCI-exact verifier for both arms, the approach's
//! midpoint speed by forward kinematics, the refinement's gripper distance by forward
//! kinematics).
#![allow(clippy::unwrap_used)]

use std::io::{BufRead, BufReader};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use bilbo_config::BilboConfig;
use bilbo_motion_planning::GripperFrames;
use bilbo_planner_service::midpoint_speeds;
use bilbo_shm_types::domain::{remove_global_mgmt_files, unique_test_prefix};
use bilbo_shm_types::{
    BimanualSample, HealthStatus, Heartbeat, Joints, MethodCode, Name, PlanKind, PlanReply,
    PlanRequest, PlanStatus, ProcessKind, ServiceNames, TrajectoryFlags, TrajectoryHeader, open,
    validate_trajectory,
};
use bilbo_trajectory::verify;
use iceoryx2::port::client::Client;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::{PortFactory, ipc};

/// Long enough for a loaded machine to start the process and plan a fling.
const TIMEOUT: Duration = Duration::from_secs(120);

/// A child process; dropping it (also when an assertion fails) kills and reaps it. Its stderr
/// is collected and echoed.
struct ChildGuard {
    child: Option<Child>,
    stderr: Arc<Mutex<String>>,
    reader: Option<JoinHandle<()>>,
}

impl ChildGuard {
    fn spawn(args: &[&str]) -> ChildGuard {
        let mut child = Command::new(env!("CARGO_BIN_EXE_bilbo-planner"))
            .args(args)
            .env("RUST_LOG", "info")
            .env("NO_COLOR", "1")
            .stdin(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .expect("spawn bilbo-planner");
        let pipe = child.stderr.take().expect("piped stderr");
        let stderr = Arc::new(Mutex::new(String::new()));
        let sink = Arc::clone(&stderr);
        let reader = std::thread::spawn(move || {
            for line in BufReader::new(pipe).lines() {
                let Ok(line) = line else { break };
                eprintln!("[bilbo-planner] {line}");
                let mut s = sink.lock().expect("stderr buffer");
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
        self.child.as_ref().expect("running").id()
    }

    fn still_running(&mut self) -> bool {
        let child = self.child.as_mut().expect("running");
        child.try_wait().expect("query child").is_none()
    }

    /// Waits for the exit (SIGKILL after the deadline), reaps; the status and all stderr.
    #[allow(clippy::zombie_processes)]
    fn wait_exit(mut self, timeout: Duration) -> (Option<ExitStatus>, String) {
        let mut child = self.child.take().expect("running");
        let deadline = Instant::now() + timeout;
        let mut status = None;
        while Instant::now() < deadline {
            if let Some(s) = child.try_wait().expect("query child") {
                status = Some(s);
                break;
            }
            std::thread::sleep(Duration::from_millis(5));
        }
        if status.is_none() {
            let _ = child.kill();
            let _ = child.wait();
        }
        if let Some(reader) = self.reader.take() {
            let _ = reader.join();
        }
        let text = self.stderr.lock().expect("stderr buffer").clone();
        (status, text)
    }

    /// SIGTERM, then [`ChildGuard::wait_exit`].
    fn terminate(self) -> (Option<ExitStatus>, String) {
        let pid = self.pid().to_string();
        let sent = Command::new("kill").args(["-TERM", &pid]).status().unwrap();
        assert!(sent.success(), "kill -TERM {pid}");
        self.wait_exit(TIMEOUT)
    }
}

impl Drop for ChildGuard {
    fn drop(&mut self) {
        if let Some(mut child) = self.child.take() {
            let _ = child.kill();
            let _ = child.wait();
        }
    }
}

/// Removes the domain's leftover files at the end, also when the test fails.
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

type PlanClient = Client<ipc::Service, PlanRequest, (), PlanReply, ()>;
type Pending =
    iceoryx2::pending_response::PendingResponse<ipc::Service, PlanRequest, (), PlanReply, ()>;
type TrajectorySubscriber = Subscriber<ipc::Service, [BimanualSample], TrajectoryHeader>;

/// A received trajectory: its header and both arms' positions.
struct Received {
    header: TrajectoryHeader,
    left: Vec<Joints>,
    right: Vec<Joints>,
}

/// The test's ends of the planner's services.
struct Ends {
    config: BilboConfig,
    frames: GripperFrames,
    client: PlanClient,
    trajectories: TrajectorySubscriber,
    heartbeats: Subscriber<ipc::Service, Heartbeat, ()>,
    /// Every heartbeat status seen, in order.
    seen: Vec<HealthStatus>,
    /// Heartbeats received.
    beats: usize,
    next_id: u64,
}

impl Ends {
    fn request(
        &mut self,
        kind: PlanKind,
        method: MethodCode,
        step_m: f64,
        start: [Joints; 2],
        bag: &str,
    ) -> PlanRequest {
        self.next_id += 1;
        PlanRequest::new(
            self.next_id,
            kind,
            method,
            step_m,
            start,
            Name::new_name(bag).unwrap(),
        )
    }

    fn ask(&mut self, request: PlanRequest) -> PlanReply {
        let pending = self.client.send_copy(request).unwrap();
        self.answer(&pending, &request)
    }

    /// Waits for the reply to `request` (sent as `pending`), counting the heartbeats meanwhile.
    fn answer(&mut self, pending: &Pending, request: &PlanRequest) -> PlanReply {
        let mut reply = None;
        wait_until(
            &format!("the reply to request {}", request.request_id),
            || {
                self.poll_heartbeats();
                if let Some(r) = pending.receive().unwrap() {
                    reply = Some(*r.payload());
                    return true;
                }
                false
            },
        );
        let reply = reply.unwrap();
        reply.validate().unwrap();
        assert_eq!(reply.request_id, request.request_id.max(1));
        reply
    }

    /// The trajectory published for `reply` (it was published before the reply was sent).
    fn trajectory(&mut self, reply: &PlanReply) -> Received {
        let sample = self
            .trajectories
            .receive()
            .unwrap()
            .expect("the trajectory is published before the reply");
        let header = *sample.user_header();
        validate_trajectory(&header, sample.payload()).unwrap();
        assert_eq!(header.plan_id, reply.plan_id);
        assert_eq!(header.request_id, reply.request_id);
        assert_eq!(header.samples, reply.samples);
        assert_eq!(header.flags, TrajectoryFlags::VERIFIED.bits());
        Received {
            header,
            left: sample.payload().iter().map(|s| s.q_left).collect(),
            right: sample.payload().iter().map(|s| s.q_right).collect(),
        }
    }

    fn no_trajectory(&mut self) {
        assert!(
            self.trajectories.receive().unwrap().is_none(),
            "a failed request published a trajectory"
        );
    }

    fn poll_heartbeats(&mut self) {
        while let Some(h) = self.heartbeats.receive().unwrap() {
            h.validate().unwrap();
            assert_eq!(h.process, ProcessKind::Planner.code());
            self.beats += 1;
            let status = HealthStatus::from_code(h.status).unwrap();
            if self.seen.last() != Some(&status) {
                self.seen.push(status);
            }
        }
    }

    /// Checks a planned trajectory as the control would and more: header against the request,
    /// the start, and the verifier for both arms' own limits from the start.
    fn check(&self, t: &Received, request: &PlanRequest) {
        let h = &t.header;
        assert_eq!((h.kind, h.method), (request.kind, request.method));
        assert_eq!(
            (h.start_left, h.start_right),
            (request.start_left, request.start_right)
        );
        assert_eq!(
            (h.robot_left, h.robot_right),
            (1, 2),
            "fer left, fr3 right (the defaults)"
        );
        assert_eq!(t.left[0], request.start_left);
        assert_eq!(t.right[0], request.start_right);
        let (l, r) = self.config.arm_limits();
        let rest = bilbo_motion_planning::rest_tolerance(&self.config);
        for (q, limits, start) in [
            (&t.left, &l, &request.start_left),
            (&t.right, &r, &request.start_right),
        ] {
            let v = verify(q, limits, rest, Some(start));
            assert!(v.passed(), "{}: {:?}", limits.name, v.first_violation);
        }
    }

    fn peak_speed(&self, left: &[Joints], right: &[Joints]) -> f64 {
        midpoint_speeds(&self.frames, left, right)
            .into_iter()
            .fold(0.0, f64::max)
    }
}

/// How many samples at the end of `a` and `b` are identical (both arms, bit for bit).
fn common_suffix(a: &Received, b: &Received) -> usize {
    let n = a.left.len().min(b.left.len());
    (0..n)
        .take_while(|&k| {
            let (i, j) = (a.left.len() - 1 - k, b.left.len() - 1 - k);
            a.left[i] == b.left[j] && a.right[i] == b.right[j]
        })
        .count()
}

#[test]
fn flings_refinements_and_refusals_then_exit_0_on_sigterm() {
    let prefix = unique_test_prefix();
    let _cleanup = DomainCleanup(prefix.clone());
    let config = bilbo_config::defaults().unwrap();
    let names = ServiceNames::new("bilbo").unwrap();
    let node = bilbo_process::create_node(Some(&prefix), "planner-test").unwrap();
    // Subscribed before the planner starts, so its first heartbeat reaches the test.
    let heartbeat_service = open::heartbeat(&node, &names, ProcessKind::Planner).unwrap();
    let heartbeats = heartbeat_service.subscriber_builder().create().unwrap();
    let trajectory_service = open::trajectory(&node, &names).unwrap();
    let trajectories = trajectory_service.subscriber_builder().create().unwrap();
    let plan_service = open::plan(&node, &names).unwrap();
    let client = plan_service.client_builder().create().unwrap();

    // Declared after the ports: on a failure it is dropped (killed and reaped) first.
    let mut child = ChildGuard::spawn(&["--domain", &prefix, "--prefix", "bilbo"]);
    let pid = child.pid();
    wait_until("bilbo-planner's plan server", || {
        assert!(child.still_running(), "bilbo-planner exited early");
        plan_service.dynamic_config().number_of_servers() > 0
            && trajectory_service.dynamic_config().number_of_publishers() > 0
    });

    let mut ends = Ends {
        frames: GripperFrames::from_config(&config).unwrap(),
        config: config.clone(),
        client,
        trajectories,
        heartbeats,
        seen: Vec::new(),
        beats: 0,
        next_id: 0,
    };
    let home = [config.arms.left.start_q, config.arms.right.start_q];

    // 1. The Opt-DMP fling from the arms' start pose: an approach, then the fling. Its first
    // plan takes a while; a bad request sent meanwhile is answered first, and the heartbeat
    // goes on.
    let r1 = ends.request(PlanKind::DynamicPrimitive, MethodCode::Opt, 0.0, home, "C");
    let sent = Instant::now();
    let pending = ends.client.send_copy(r1).unwrap();
    let mut early = ends.request(PlanKind::DynamicPrimitive, MethodCode::Opt, 0.0, home, "C");
    early.step_m = 0.5; // a dynamic primitive has no step
    let early_pending = ends.client.send_copy(early).unwrap();
    let refused = ends.answer(&early_pending, &early);
    assert_eq!(refused.status().unwrap(), PlanStatus::InvalidRequest);
    assert!(
        refused.error.as_str().unwrap().contains("step_m"),
        "{refused:?}"
    );
    assert!(
        pending.receive().unwrap().is_none(),
        "the first Opt plan was answered before a request that needs no planning"
    );
    let beats_before = ends.beats;
    let reply = ends.answer(&pending, &r1);
    let planning = sent.elapsed();
    // Two active requests per client at most: let go of these.
    drop((pending, early_pending));
    if planning > Duration::from_millis(500) {
        assert!(
            ends.beats > beats_before,
            "no heartbeat during {planning:?} of planning"
        );
    }
    eprintln!(
        "first Opt request answered after {planning:?}, {} heartbeats meanwhile",
        ends.beats - beats_before
    );
    assert_eq!(
        reply.status().unwrap(),
        PlanStatus::Planned,
        "{:?}",
        reply.error.as_str()
    );
    assert_eq!(reply.plan_id, 1);
    let t1 = ends.trajectory(&reply);
    ends.check(&t1, &r1);

    // 2. The same fling from where the first one ended: another approach, the same fling.
    let fling_end = [*t1.left.last().unwrap(), *t1.right.last().unwrap()];
    let r2 = ends.request(
        PlanKind::DynamicPrimitive,
        MethodCode::Opt,
        0.0,
        fling_end,
        "C",
    );
    let reply = ends.ask(r2);
    assert_eq!(
        reply.status().unwrap(),
        PlanStatus::Planned,
        "{:?}",
        reply.error.as_str()
    );
    assert_eq!(reply.plan_id, 2);
    let t2 = ends.trajectory(&reply);
    ends.check(&t2, &r2);

    // The common tail is the fling (from its first sample, where the approaches end).
    let fling = common_suffix(&t1, &t2);
    assert!(
        fling > 1000 && fling < t1.left.len() && fling < t2.left.len(),
        "fling {fling}"
    );
    for t in [&t1, &t2] {
        let junction = t.left.len() - fling;
        let approach = ends.peak_speed(&t.left[..=junction], &t.right[..=junction]);
        assert!(
            approach < 0.2,
            "the approach's midpoint peaks at {approach} m/s"
        );
        // At rest on the junction: the approach's last step and the fling's first are still.
        let around = midpoint_speeds(
            &ends.frames,
            &t.left[junction - 1..=junction + 1],
            &t.right[junction - 1..=junction + 1],
        );
        assert!(around.iter().all(|v| *v < 1e-3), "{around:?}");
        let whole = ends.peak_speed(&t.left, &t.right);
        assert!(whole > 0.25, "the fling itself is a fling: {whole} m/s");
        eprintln!(
            "plan {}: {} samples, approach {} samples peaking at {approach:.3} m/s, fling {fling} samples peaking at {whole:.3} m/s",
            t.header.plan_id,
            t.left.len(),
            junction + 1
        );
    }

    // 3. From the fling's first sample: no approach, exactly the fling.
    let junction = t1.left.len() - fling;
    let fling_start = [t1.left[junction], t1.right[junction]];
    let r3 = ends.request(
        PlanKind::DynamicPrimitive,
        MethodCode::Opt,
        0.0,
        fling_start,
        "A",
    );
    let reply = ends.ask(r3);
    assert_eq!(
        reply.status().unwrap(),
        PlanStatus::Planned,
        "{:?}",
        reply.error.as_str()
    );
    let t3 = ends.trajectory(&reply);
    ends.check(&t3, &r3);
    // Without an approach the trajectory is the fling alone: the tail of the first one (whose
    // approach ends holding the fling's first sample for a few ticks, which the common-suffix
    // measure above counts into the fling).
    assert!(t3.left.len() <= t1.left.len() - junction);
    let tail = t1.left.len() - t3.left.len();
    assert_eq!(t3.left, t1.left[tail..]);
    assert_eq!(t3.right, t1.right[tail..]);

    // 4. A refinement of +1 cm from the start pose widens the grippers by 1 cm (FK).
    let r4 = ends.request(
        PlanKind::RefinementStep,
        MethodCode::Linear,
        0.01,
        home,
        "A",
    );
    let reply = ends.ask(r4);
    assert_eq!(
        reply.status().unwrap(),
        PlanStatus::Planned,
        "{:?}",
        reply.error.as_str()
    );
    assert_eq!(reply.plan_id, 4);
    let t4 = ends.trajectory(&reply);
    ends.check(&t4, &r4);
    let d0 = ends.frames.distance_m(&t4.left[0], &t4.right[0]);
    let d1 = ends
        .frames
        .distance_m(t4.left.last().unwrap(), t4.right.last().unwrap());
    assert!((d1 - d0 - 0.01).abs() < 2e-4, "distance {d0} → {d1}");
    assert!(ends.peak_speed(&t4.left, &t4.right) < 0.2);

    // 5. Refusals, each with its reason, and no trajectory.
    let mut nan = home;
    nan[0][2] = f64::NAN;
    let refusals = [
        (
            ends.request(PlanKind::DynamicPrimitive, MethodCode::Opt, 0.0, nan, "A"),
            PlanStatus::InvalidRequest,
            "start_left",
        ),
        (
            ends.request(PlanKind::DynamicPrimitive, MethodCode::Opt, 0.0, home, "Z"),
            PlanStatus::InvalidRequest,
            "unknown bag \"Z\"",
        ),
        (
            {
                let mut r = ends.request(
                    PlanKind::RefinementStep,
                    MethodCode::Linear,
                    0.01,
                    home,
                    "A",
                );
                r.start_left[3] = -0.01; // a FER elbow cannot be straight
                r
            },
            PlanStatus::InvalidRequest,
            "start_left joint 4 = -0.01",
        ),
        // The unconstrained reproduction of the human fling exceeds the arms' limits.
        (
            ends.request(
                PlanKind::DynamicPrimitive,
                MethodCode::Unconstrained,
                0.0,
                home,
                "A",
            ),
            PlanStatus::VerificationFailed,
            "verification failed on the",
        ),
    ];
    for (request, status, reason) in refusals {
        let reply = ends.ask(request);
        let text = reply.error.as_str().unwrap().to_owned();
        assert_eq!(reply.status().unwrap(), status, "{text}");
        assert!(text.contains(reason), "{reason:?} not in {text:?}");
        eprintln!("request {} refused: {text}", request.request_id);
        ends.no_trajectory();
        assert!(child.still_running());
    }
    // A request whose id is 0 is refused with a valid reply (id 1).
    let mut zero = ends.request(PlanKind::DynamicPrimitive, MethodCode::Opt, 0.0, home, "A");
    zero.request_id = 0;
    let reply = ends.ask(zero);
    assert_eq!(reply.status().unwrap(), PlanStatus::InvalidRequest);
    assert!(reply.error.as_str().unwrap().contains("request_id"));

    // 6. Still serving; failures use no plan ids.
    let r6 = ends.request(
        PlanKind::RefinementStep,
        MethodCode::Linear,
        -0.01,
        home,
        "B",
    );
    let reply = ends.ask(r6);
    assert_eq!(
        reply.status().unwrap(),
        PlanStatus::Planned,
        "{:?}",
        reply.error.as_str()
    );
    assert_eq!(reply.plan_id, 5);
    let t6 = ends.trajectory(&reply);
    ends.check(&t6, &r6);

    // Heartbeats: starting, then ready, nothing else.
    ends.poll_heartbeats();
    assert_eq!(
        ends.seen.last(),
        Some(&HealthStatus::Ready),
        "{:?}",
        ends.seen
    );
    assert!(
        ends.seen == [HealthStatus::Ready]
            || ends.seen == [HealthStatus::Starting, HealthStatus::Ready],
        "{:?}",
        ends.seen
    );

    let (status, stderr) = child.terminate();
    assert!(
        status.is_some_and(|s| s.success()),
        "bilbo-planner (pid {pid}) did not exit 0 on SIGTERM: {status:?}"
    );
    ends.poll_heartbeats();
    assert_eq!(
        ends.seen.last(),
        Some(&HealthStatus::Stopping),
        "{:?}",
        ends.seen
    );
    assert!(stderr.contains("the opt fling planned in"), "{stderr}");
    assert!(
        stderr.contains("stopping: 5 requests planned, 6 failed"),
        "{stderr}"
    );
}

#[test]
fn an_unreadable_demonstration_is_a_clear_error_and_exit_1() {
    let prefix = unique_test_prefix();
    let _cleanup = DomainCleanup(prefix.clone());
    let dir = tempfile::tempdir().unwrap();
    let missing = dir.path().join("no-such-take.csv");
    let child = ChildGuard::spawn(&["--domain", &prefix, "--demo", missing.to_str().unwrap()]);
    let (status, stderr) = child.wait_exit(TIMEOUT);
    assert_eq!(status.and_then(|s| s.code()), Some(1), "{stderr}");
    assert!(
        stderr.contains("the demonstration could not be loaded"),
        "{stderr}"
    );
    assert!(stderr.contains("no-such-take.csv"), "{stderr}");

    let bad = dir.path().join("garbage.csv");
    std::fs::write(&bad, "this is not a Motive export\n1,2,3\n").unwrap();
    let child = ChildGuard::spawn(&["--domain", &prefix, "--demo", bad.to_str().unwrap()]);
    let (status, stderr) = child.wait_exit(TIMEOUT);
    assert_eq!(status.and_then(|s| s.code()), Some(1), "{stderr}");
    assert!(stderr.contains("garbage.csv"), "{stderr}");
}

#[test]
fn a_second_planner_on_the_prefix_is_refused_and_sigint_exits_0() {
    let prefix = unique_test_prefix();
    let _cleanup = DomainCleanup(prefix.clone());
    let names = ServiceNames::new("bilbo").unwrap();
    let node = bilbo_process::create_node(Some(&prefix), "planner-test").unwrap();
    let plan_service = open::plan(&node, &names).unwrap();
    let mut first = ChildGuard::spawn(&["--domain", &prefix]);
    wait_until("the first planner's server", || {
        assert!(
            first.still_running(),
            "the first bilbo-planner exited early"
        );
        plan_service.dynamic_config().number_of_servers() > 0
    });
    let second = ChildGuard::spawn(&["--domain", &prefix]);
    let (status, stderr) = second.wait_exit(TIMEOUT);
    assert_eq!(status.and_then(|s| s.code()), Some(1), "{stderr}");
    assert!(
        stderr.contains("is another bilbo-planner running on this prefix?"),
        "{stderr}"
    );
    assert!(first.still_running());

    let pid = first.pid().to_string();
    assert!(
        Command::new("kill")
            .args(["-INT", &pid])
            .status()
            .unwrap()
            .success()
    );
    let (status, stderr) = first.wait_exit(TIMEOUT);
    assert!(status.is_some_and(|s| s.success()), "{status:?}: {stderr}");
    assert!(stderr.contains("SIGINT received"), "{stderr}");
}

#[test]
fn a_bad_command_line_is_exit_2() {
    let child = ChildGuard::spawn(&["--no-such-flag"]);
    let (status, stderr) = child.wait_exit(TIMEOUT);
    assert_eq!(status.and_then(|s| s.code()), Some(2), "{stderr}");
    assert!(stderr.contains("--no-such-flag"), "{stderr}");
}
