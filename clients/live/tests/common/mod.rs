//! Shared by the integration tests: a fake stack (the writers and publishers the arms,
//! perception, the mocap source and the control would hold) in a private iceoryx2 domain, the
//! live view's loop on a thread of its own, and wire samples with known values.
#![allow(dead_code, clippy::unwrap_used)]

use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use bilbo_live::metrics::Targets;
use bilbo_live::run::{self, Options};
use bilbo_live::sink::Sink;
use bilbo_process::Termination;
use bilbo_shm_types::domain::{remove_global_mgmt_files, unique_test_prefix};
use bilbo_shm_types::open::{self, Blackboard, PubSubService};
use bilbo_shm_types::setpoint::BLACKBOARD_KEY;
use bilbo_shm_types::{
    Arm, ArmBackend, ArmMode, ArmState, BagMetricsMsg, ControlStatus, EpisodeEvent, EpisodeStage,
    EventKind, LoopMode, MarkerFrame, MarkerSource, Metric, MetricsModeCode, RobotModelCode,
    ServiceNames, Text, WIRE_VERSION, qos,
};
use iceoryx2::node::Node;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::writer::{EntryHandleMut, Writer};
use iceoryx2::prelude::{PortFactory, ZeroCopySend, ipc};

/// Longest wait for anything in these tests: a watchdog against hanging, never an assertion
/// about speed.
pub const WATCHDOG: Duration = Duration::from_secs(30);

/// The targets every test runs with.
pub fn targets() -> Targets {
    Targets::new(0.6, 0.7, 0.2).unwrap()
}

/// One of `bilbo_shm_types::open`'s pub/sub service openers.
pub type Opener<T> = fn(
    &Node<ipc::Service>,
    &ServiceNames,
) -> Result<PubSubService<ipc::Service, T>, open::OpenError>;

/// One test's private domain with a node standing for the stack's processes. Dropping it drops
/// the node, then removes the file the domain leaves in /dev/shm.
pub struct FakeStack {
    node: Option<Node<ipc::Service>>,
    pub domain: String,
    pub names: ServiceNames,
}

impl FakeStack {
    pub fn new() -> Self {
        let domain = unique_test_prefix();
        let node = bilbo_process::create_node(Some(&domain), "fake-stack").unwrap();
        FakeStack {
            node: Some(node),
            domain,
            names: ServiceNames::new("bilbo").unwrap(),
        }
    }

    pub fn node(&self) -> &Node<ipc::Service> {
        self.node.as_ref().unwrap()
    }

    /// The live view's options for this stack.
    pub fn options(&self, period: Duration) -> Options {
        Options {
            domain: Some(self.domain.clone()),
            names: self.names.clone(),
            period,
            targets: targets(),
        }
    }

    /// What an arm process holds: its state blackboard, created with the placeholder.
    pub fn arm(&self, arm: Arm) -> ArmWriter {
        let board = open::create_arm_state_blackboard(self.node(), &self.names, arm).unwrap();
        let writer = board.writer_builder().create().unwrap();
        let entry = writer.entry::<ArmState>(&BLACKBOARD_KEY).unwrap();
        ArmWriter {
            entry,
            _writer: writer,
            board,
        }
    }

    /// What the control holds: its status blackboard, holding `report`.
    pub fn status(&self, report: ControlStatus) -> StatusWriter {
        let board = open::create_status_blackboard(self.node(), &self.names).unwrap();
        let writer = board.writer_builder().create().unwrap();
        let entry = writer.entry::<ControlStatus>(&BLACKBOARD_KEY).unwrap();
        entry.update_with_copy(report);
        StatusWriter {
            _entry: entry,
            _writer: writer,
            _board: board,
        }
    }

    /// A publisher on a pub/sub service of the stack, with the stack's QoS.
    pub fn publisher<T: core::fmt::Debug + ZeroCopySend + Copy + 'static>(
        &self,
        open: Opener<T>,
        q: &qos::PubSubQos,
    ) -> Feed<T> {
        let service = open(self.node(), &self.names).unwrap();
        let publisher = open::publisher(&service, q).unwrap();
        Feed { publisher, service }
    }
}

impl Drop for FakeStack {
    fn drop(&mut self) {
        drop(self.node.take());
        let _ = remove_global_mgmt_files(&self.domain);
    }
}

/// An arm's end of its state blackboard (fields drop in order).
pub struct ArmWriter {
    entry: EntryHandleMut<ipc::Service, u32, ArmState>,
    _writer: Writer<ipc::Service, u32>,
    pub board: Blackboard<ipc::Service>,
}

impl ArmWriter {
    pub fn write(&self, state: ArmState) {
        self.entry.update_with_copy(state);
    }

    /// Readers on the blackboard other than the arm (the live view's, here).
    pub fn readers(&self) -> usize {
        self.board.dynamic_config().number_of_readers()
    }
}

/// The control's end of its status blackboard (fields drop in order).
pub struct StatusWriter {
    _entry: EntryHandleMut<ipc::Service, u32, ControlStatus>,
    _writer: Writer<ipc::Service, u32>,
    _board: Blackboard<ipc::Service>,
}

/// A status report: the left loop half-way through a 2000-sample plan, the right one holding.
pub fn status_report(seq: u64, pid: u32) -> ControlStatus {
    let mut s = ControlStatus::unset();
    s.seq = seq;
    s.pid = pid;
    s.uptime_ns = 3_000_000_000;
    s.arms[0].mode = LoopMode::Streaming.code();
    s.arms[0].plan_id = 2;
    s.arms[0].sample = 1000;
    s.arms[0].samples = 2000;
    s.arms[1].mode = LoopMode::Holding.code();
    s
}

/// A publisher and its service (fields drop in order).
pub struct Feed<T: core::fmt::Debug + ZeroCopySend + 'static> {
    publisher: Publisher<ipc::Service, T, ()>,
    service: PubSubService<ipc::Service, T>,
}

impl<T: core::fmt::Debug + ZeroCopySend + Copy + 'static> Feed<T> {
    pub fn send(&self, value: T) {
        self.publisher.send_copy(value).unwrap();
    }

    pub fn subscribers(&self) -> usize {
        self.service.dynamic_config().number_of_subscribers()
    }

    /// Waits until the live view subscribed (a sample sent before would not reach it).
    pub fn wait_for_subscriber(&self) {
        wait_until("the live view subscribes", || self.subscribers() > 0);
    }
}

/// True while the stack's metrics service exists (opened with no requirement but the type).
pub fn metrics_service_exists(stack: &FakeStack) -> bool {
    stack
        .node()
        .service_builder(stack.names.bag_metrics())
        .publish_subscribe::<BagMetricsMsg>()
        .open()
        .is_ok()
}

/// Polls `done` every 10 ms until it holds; panics naming `what` after [`WATCHDOG`].
pub fn wait_until(what: &str, mut done: impl FnMut() -> bool) {
    let started = Instant::now();
    while !done() {
        assert!(started.elapsed() < WATCHDOG, "gave up waiting until {what}");
        std::thread::sleep(Duration::from_millis(10));
    }
}

/// The live view's loop on its own thread (its ports are `!Send`, so it makes them there).
pub struct LiveLoop {
    stop: Termination,
    thread: Option<JoinHandle<()>>,
}

impl LiveLoop {
    pub fn start<S: Sink + Send + 'static>(options: Options, mut sink: S) -> Self {
        let stop = Termination::manual();
        let flag = stop.clone();
        let thread = std::thread::spawn(move || {
            run::run(&options, &mut sink, &flag).unwrap();
        });
        LiveLoop {
            stop,
            thread: Some(thread),
        }
    }

    /// Asks the loop to stop and waits for it (and its node) to be gone.
    pub fn stop(mut self) {
        self.stop.request();
        if let Some(t) = self.thread.take() {
            t.join().unwrap();
        }
    }
}

impl Drop for LiveLoop {
    fn drop(&mut self) {
        self.stop.request();
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// Arm `arm`'s state at tick `seq`: moving, joint j at `base + 0.01·j` rad.
pub fn arm_state(arm: Arm, seq: u64, base: f64) -> ArmState {
    let mut s = ArmState::unset(arm);
    s.seq = seq;
    s.t_ns = 1_000_000 * seq;
    s.mode = ArmMode::Moving.code();
    s.robot_model = RobotModelCode::Fr3.code();
    s.backend = ArmBackend::Sim.code();
    for j in 0..7 {
        s.q[j] = base + 0.01 * j as f64;
        s.dq[j] = 0.1 * j as f64;
        s.q_commanded[j] = s.q[j];
    }
    s
}

/// A valid metrics sample of frame `frame` with these ratios.
pub fn metrics(frame: u64, area: f64, volume: f64, elongation: f64) -> BagMetricsMsg {
    let mut m = BagMetricsMsg {
        frame_number: frame,
        t_ns: 5_000 + frame,
        mode: MetricsModeCode::BilboCompatible.code(),
        n_in: 40,
        n_valid: 40,
        n_filtered: 38,
        n_rim: 14,
        hull2d_nverts: 8,
        ..BagMetricsMsg::default()
    };
    m.set(Metric::AreaRatio, Some(area));
    m.set(Metric::VolumeRatio, Some(volume));
    m.set(Metric::Elongation, Some(elongation));
    m.set(Metric::DeltaElongation, Some((1.0 - elongation).abs()));
    m.set_open(Some(area >= 0.6 && volume >= 0.7));
    m
}

/// A metrics sample that fails validation: a defined ratio that is not finite.
pub fn corrupt_metrics(frame: u64) -> BagMetricsMsg {
    let mut m = metrics(frame, 0.5, 0.5, 1.0);
    m.area_ratio = f64::NAN;
    m
}

/// A marker frame of `points`.
pub fn marker_frame(frame: u64, points: &[[f64; 3]]) -> MarkerFrame {
    MarkerFrame::from_points(frame, 7_000 + frame, MarkerSource::Sim, points).unwrap()
}

/// The event the control sends when an episode starts.
pub fn episode_started(seq: u64, episode_id: u64) -> EpisodeEvent {
    EpisodeEvent {
        version: WIRE_VERSION,
        kind: EventKind::EpisodeStarted.code(),
        stage: EpisodeStage::Dynamic.code(),
        seq,
        t_ns: 9_000,
        episode_id,
        text: Text::new("bag A, hard, opt").unwrap(),
        ..EpisodeEvent::default()
    }
}
