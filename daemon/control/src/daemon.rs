//! The supervisor thread of bilbo-control: everything that is not the 1 kHz tick.
//!
//! Each cycle (every [`CYCLE`]): take termination signals, peers' heartbeats, the arm threads'
//! events, records and statistics; take new trajectories off the trajectory service; serve
//! episode commands; decide with the [`Supervisor`] whether both arms must stop; publish the
//! status, the heartbeat and systemd's watchdog. A stop is one flag both arm threads read every
//! tick, so both start their synchronised stop on the same tick (or the next).

use std::sync::Arc;
use std::sync::atomic::Ordering;
use std::thread::JoinHandle;
use std::time::Duration;

use bilbo_config::{BilboConfig, JointLimits};
use bilbo_control_core::{
    CommandedState, Freshness, LoopStatsSnapshot, StopDynamics, StopReason, StopSettings,
    Supervisor, SupervisorBounds, SupervisorInputs, accept_trajectory,
};
use bilbo_process::rt::{self, CpuDmaLatency, RtSettings};
use bilbo_process::{
    HeartbeatSender, PeerWatch, Termination, create_node, monotonic_ns, notify, robot_model_code,
};
use bilbo_shm_types::open::{self, Blackboard, EpisodeService, TrajectoryService};
use bilbo_shm_types::setpoint::BLACKBOARD_KEY;
use bilbo_shm_types::{
    Arm, BimanualSample, CommandCode, ControlStatus, EpisodeCommand, EpisodeReply, EpisodeStage,
    EventKind, HealthStatus, LoopMode, MAX_TRAJECTORY_SAMPLES, ProcessKind, ReplyStatus,
    RobotModelCode, ServiceNames, TrajectoryHeader, qos, validate_trajectory,
};
use iceoryx2::node::Node;
use iceoryx2::port::client::Client;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::server::Server;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::port::writer::EntryHandleMut;
use iceoryx2::prelude::ipc;

mod episode_run;

use crate::arm_thread::{self, ArmThreadConfig};
use crate::handoff::{ArmShared, Commanded, PlanBuffer, PlanProgress, RtCommand, RtEvent, Shared};
use crate::wire;

/// The supervisor's cycle.
pub const CYCLE: Duration = Duration::from_millis(2);
/// Status and STATUS= lines.
const STATUS_EVERY_NS: u64 = 100_000_000;
const STATUS_LINE_EVERY_NS: u64 = 1_000_000_000;
/// A latched fault clears once its cause is gone and both arms have held for this long.
const FAULT_CLEAR_NS: u64 = 1_000_000_000;

/// What the daemon is started with.
#[derive(Debug, Clone)]
pub struct DaemonOptions {
    /// iceoryx2 domain.
    pub domain: Option<String>,
    /// Service names.
    pub names: ServiceNames,
    /// The configuration.
    pub config: BilboConfig,
    /// The bag the stack's perception measures: episodes for another bag are refused (None:
    /// not checked).
    pub stack_bag: Option<String>,
    /// The simulated bag's initial state: episodes asking for the other are refused (None: a
    /// real bag, not checked).
    pub sim_state: Option<bilbo_shm_types::InitialState>,
}

/// A trajectory received and copied into the daemon's own buffers.
#[derive(Debug)]
struct Received {
    header: TrajectoryHeader,
    left: PlanBuffer,
    right: PlanBuffer,
}

/// One arm's configuration as the daemon uses it.
#[derive(Debug, Clone)]
struct ArmSetup {
    limits: JointLimits,
    model: RobotModelCode,
}

/// The running daemon.
pub struct Daemon {
    options: DaemonOptions,
    arms: [ArmSetup; 2],
    shared: Arc<Shared>,
    threads: Vec<(Arm, JoinHandle<Result<(), String>>)>,
    termination: Termination,
    /// Kept for the lifetime of every port made from it.
    _node: Node<ipc::Service>,
    _trajectory_service: TrajectoryService<ipc::Service>,
    trajectories: Subscriber<ipc::Service, [BimanualSample], TrajectoryHeader>,
    _episode_service: EpisodeService<ipc::Service>,
    episode_server: Server<ipc::Service, EpisodeCommand, (), EpisodeReply, ()>,
    events: Publisher<ipc::Service, bilbo_shm_types::EpisodeEvent, ()>,
    _status_board: Blackboard<ipc::Service>,
    _status_writer: iceoryx2::port::writer::Writer<ipc::Service, u32>,
    status: EntryHandleMut<ipc::Service, u32, ControlStatus>,
    heartbeat: HeartbeatSender,
    peers: PeerWatch,
    supervisor: Supervisor,
    bounds: SupervisorBounds,
    pool: [Vec<PlanBuffer>; 2],
    newest: Option<Received>,
    stats: [Option<LoopStatsSnapshot>; 2],
    started_ns: u64,
    event_seq: u64,
    status_seq: u64,
    accepted: u64,
    rejected: u64,
    last_fault: String,
    clear_since_ns: Option<u64>,
    last_status_ns: u64,
    last_status_line_ns: u64,
    last_cycles: [u64; 2],
    ready: bool,
    epoch_ns: u64,
    run: Option<episode_run::EpisodeRun>,
    ended: Option<episode_run::Ended>,
    episode_seq: u64,
    request_seq: u64,
    _plan_service: Option<open::PlanService<ipc::Service>>,
    planner_client: Option<
        Client<ipc::Service, bilbo_shm_types::PlanRequest, (), bilbo_shm_types::PlanReply, ()>,
    >,
    _settled_service: Option<open::SettledService<ipc::Service>>,
    settled_client: Option<
        Client<
            ipc::Service,
            bilbo_shm_types::SettledRequest,
            (),
            bilbo_shm_types::SettledReply,
            (),
        >,
    >,
    gripper_frames: Option<bilbo_motion_planning::GripperFrames>,
    recorder: Option<episode_run::Recording>,
    metrics_sub: Option<Subscriber<ipc::Service, bilbo_shm_types::BagMetricsMsg, ()>>,
    markers_sub: Option<Subscriber<ipc::Service, bilbo_shm_types::MarkerFrame, ()>>,
    /// The age bound on the newest marker frame while an episode measures.
    marker_watch: bilbo_episode::MarkerWatch,
    _dma: Option<CpuDmaLatency>,
}

impl std::fmt::Debug for Daemon {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Daemon")
            .field("prefix", &self.options.names.prefix())
            .finish()
    }
}

fn err<E: std::fmt::Display>(what: &str) -> impl FnOnce(E) -> String + '_ {
    move |e| format!("{what}: {e}")
}

type StatusEnds = (
    Blackboard<ipc::Service>,
    iceoryx2::port::writer::Writer<ipc::Service, u32>,
    EntryHandleMut<ipc::Service, u32, ControlStatus>,
);

/// The status blackboard, created fresh: after a restart the previous daemon's one is removed
/// once its last reader lets go (bilboctl reads and closes), so creating is retried for a while.
fn status_blackboard(
    node: &Node<ipc::Service>,
    names: &ServiceNames,
    wait_ms: u64,
) -> Result<StatusEnds, String> {
    let deadline = monotonic_ns() + wait_ms * 1_000_000;
    loop {
        let attempt = open::create_status_blackboard(node, names)
            .map_err(|e| e.to_string())
            .and_then(|board| {
                let writer = board
                    .writer_builder()
                    .create()
                    .map_err(|e| format!("status writer: {e:?}"))?;
                let entry = writer
                    .entry::<ControlStatus>(&BLACKBOARD_KEY)
                    .map_err(|e| format!("status entry: {e:?}"))?;
                Ok((board, writer, entry))
            });
        match attempt {
            Ok(ends) => return Ok(ends),
            Err(e) if monotonic_ns() > deadline => {
                return Err(format!(
                    "status blackboard: {e} (still held open by a reader of a previous daemon, \
                     or another bilbo-control runs on this prefix)"
                ));
            }
            Err(_) => std::thread::sleep(Duration::from_millis(10)),
        }
    }
}

impl Daemon {
    /// Opens every service, allocates every buffer and starts both arm threads.
    pub fn start(options: DaemonOptions, termination: Termination) -> Result<Daemon, String> {
        let c = &options.config;
        let (left_limits, right_limits) = c.arm_limits();
        let arms = [
            ArmSetup {
                limits: left_limits,
                model: robot_model_code(c.arms.left.robot),
            },
            ArmSetup {
                limits: right_limits,
                model: robot_model_code(c.arms.right.robot),
            },
        ];
        let k = &c.control;
        if k.lock_memory
            && let Err(w) = rt::lock_memory()
        {
            tracing::warn!("{w}");
        }
        let dma = if k.cpu_dma_latency {
            match CpuDmaLatency::hold_zero() {
                Ok(d) => Some(d),
                Err(w) => {
                    tracing::warn!("{w}");
                    None
                }
            }
        } else {
            None
        };

        let names = &options.names;
        let node =
            create_node(options.domain.as_deref(), "bilbo-control").map_err(|e| e.to_string())?;
        let trajectory_service = open::trajectory(&node, names).map_err(|e| e.to_string())?;
        let trajectories = trajectory_service
            .subscriber_builder()
            .create()
            .map_err(|e| format!("trajectory subscriber: {e:?}"))?;
        let episode_service = open::episode(&node, names).map_err(|e| e.to_string())?;
        let episode_server = episode_service.server_builder().create().map_err(|e| {
            format!("episode server: {e:?} (is another bilbo-control running on this prefix?)")
        })?;
        let events_service = open::events(&node, names).map_err(|e| e.to_string())?;
        let events = open::publisher(&events_service, &qos::EVENTS).map_err(|e| e.to_string())?;
        let (status_board, status_writer, status) = status_blackboard(&node, names, k.arm_wait_ms)?;
        let heartbeat =
            HeartbeatSender::new(&node, names, ProcessKind::Control).map_err(|e| e.to_string())?;
        let peers = PeerWatch::new(
            &node,
            names,
            &[
                ProcessKind::Planner,
                ProcessKind::Perception,
                ProcessKind::ArmLeft,
                ProcessKind::ArmRight,
                ProcessKind::Mocap,
            ],
        )?;

        // Episodes need the planner and perception; the daemon runs without them (it then
        // refuses episodes with the reason).
        let (plan_service, planner_client) = match open::plan(&node, names) {
            Ok(svc) => match svc.client_builder().create() {
                Ok(c) => (Some(svc), Some(c)),
                Err(e) => {
                    tracing::warn!("plan client: {e:?}");
                    (Some(svc), None)
                }
            },
            Err(e) => {
                tracing::warn!("{e}");
                (None, None)
            }
        };
        let (settled_service, settled_client) = match open::settled(&node, names) {
            Ok(svc) => match svc.client_builder().create() {
                Ok(c) => (Some(svc), Some(c)),
                Err(e) => {
                    tracing::warn!("settled client: {e:?}");
                    (Some(svc), None)
                }
            },
            Err(e) => {
                tracing::warn!("{e}");
                (None, None)
            }
        };
        let gripper_frames = match bilbo_motion_planning::GripperFrames::from_config(c) {
            Ok(f) => Some(f),
            Err(e) => {
                tracing::warn!(
                    "gripper frames: {e} (episodes cannot measure the gripper distance)"
                );
                None
            }
        };

        // What perception sees and computes, for the recording (and the marker frames' age).
        let metrics_sub = open::bag_metrics(&node, names)
            .ok()
            .and_then(|svc| svc.subscriber_builder().create().ok());
        let markers_sub = open::markers(&node, names)
            .ok()
            .and_then(|svc| svc.subscriber_builder().create().ok());

        let bounds = SupervisorBounds {
            max_arm_state_age_ns: k.max_arm_state_age_ms * 1_000_000,
            max_planner_age_ns: None,
            max_perception_age_ns: None,
            max_index_divergence: Some(k.max_index_divergence),
        };
        let dynamics = StopDynamics {
            acceleration_fraction: k.stop_acceleration_fraction,
            jerk_fraction: k.stop_jerk_fraction,
        };
        dynamics.check().map_err(err("control.stop_*"))?;
        let stop = StopSettings::worst_case(&[&arms[0].limits, &arms[1].limits], dynamics);

        // Two buffers per arm: one streaming, one receiving the next plan.
        let pool = [
            vec![
                PlanBuffer::with_capacity(MAX_TRAJECTORY_SAMPLES),
                PlanBuffer::with_capacity(MAX_TRAJECTORY_SAMPLES),
            ],
            vec![
                PlanBuffer::with_capacity(MAX_TRAJECTORY_SAMPLES),
                PlanBuffer::with_capacity(MAX_TRAJECTORY_SAMPLES),
            ],
        ];

        let shared = Arc::new(Shared::default());
        let epoch_ns = monotonic_ns();
        let mut threads = Vec::new();
        for arm in Arm::BOTH {
            let cpu = k.cpu[arm.index()];
            let cfg = ArmThreadConfig {
                arm,
                domain: options.domain.clone(),
                names: names.clone(),
                limits: arms[arm.index()].limits.clone(),
                model: arms[arm.index()].model,
                stop,
                rt: RtSettings {
                    fifo_priority: (k.rt_priority > 0).then_some(k.rt_priority),
                    cpu: usize::try_from(cpu).ok(),
                    prefault_stack_kib: 256,
                },
                epoch_ns,
                deadline_budget_ns: k.deadline_budget_us * 1_000,
                arm_wait_ns: k.arm_wait_ms * 1_000_000,
                pacing: bilbo_control_core::Pacing::new(
                    k.setpoint_lead,
                    bilbo_shm_types::setpoint::SETPOINT_HISTORY as u64,
                ),
            };
            let handle = arm_thread::spawn(cfg, Arc::clone(&shared))
                .map_err(err("cannot spawn an arm thread"))?;
            threads.push((arm, handle));
        }

        Ok(Daemon {
            arms,
            shared,
            threads,
            termination,
            _node: node,
            _trajectory_service: trajectory_service,
            trajectories,
            _episode_service: episode_service,
            episode_server,
            events,
            _status_board: status_board,
            _status_writer: status_writer,
            status,
            heartbeat,
            peers,
            supervisor: Supervisor::new(bounds),
            bounds,
            pool,
            newest: None,
            stats: [None, None],
            started_ns: monotonic_ns(),
            event_seq: 0,
            status_seq: 0,
            accepted: 0,
            rejected: 0,
            last_fault: String::new(),
            clear_since_ns: None,
            last_status_ns: 0,
            last_status_line_ns: 0,
            last_cycles: [0, 0],
            ready: false,
            epoch_ns,
            run: None,
            ended: None,
            episode_seq: 0,
            request_seq: 0,
            _plan_service: plan_service,
            planner_client,
            _settled_service: settled_service,
            settled_client,
            gripper_frames,
            recorder: None,
            metrics_sub,
            markers_sub,
            marker_watch: bilbo_episode::MarkerWatch::new(
                options.config.episode.max_marker_age_ns(),
            ),
            _dma: dma,
            options,
        })
    }

    /// Runs until SIGTERM/SIGINT (both arms stopped and at rest, then exit) or an arm thread
    /// that cannot run.
    pub fn run(mut self) -> Result<(), String> {
        let result = self.cycle_until_done();
        self.shared.stop_requested.store(true, Ordering::Relaxed);
        // Give a running stop time to reach rest before the threads end.
        let deadline = monotonic_ns() + 10_000_000_000;
        // The stop's records go on into the last episode's recording, finished at rest.
        while !self.arms_quiet() && monotonic_ns() < deadline {
            self.drain_arm_threads(monotonic_ns());
            std::thread::sleep(CYCLE);
        }
        self.shared.exit.store(true, Ordering::Relaxed);
        self.drain_arm_threads(monotonic_ns());
        self.finish_recording(monotonic_ns(), true);
        notify::stopping("stopping: arms at rest");
        let _ = self.heartbeat.send(HealthStatus::Stopping, monotonic_ns());
        for (arm, handle) in self.threads.drain(..) {
            match handle.join() {
                Ok(Ok(())) => {}
                Ok(Err(e)) => tracing::error!("{} arm thread: {e}", arm.name()),
                Err(_) => tracing::error!("{} arm thread panicked", arm.name()),
            }
        }
        self.publish_status(monotonic_ns());
        result
    }

    fn arms_quiet(&self) -> bool {
        self.shared.arms.iter().all(|a| {
            matches!(
                a.mode(),
                LoopMode::Holding | LoopMode::Faulted | LoopMode::Starting | LoopMode::Ended
            )
        })
    }

    fn cycle_until_done(&mut self) -> Result<(), String> {
        loop {
            let now = monotonic_ns();
            if let Some(signal) = self.termination.requested() {
                tracing::info!("{signal:?}: stopping both arms");
                self.latch(StopReason::Signal { signal }, now);
                return Ok(());
            }
            for (arm, handle) in &self.threads {
                if handle.is_finished() {
                    let arm = *arm;
                    let idx = self
                        .threads
                        .iter()
                        .position(|(a, _)| *a == arm)
                        .unwrap_or(0);
                    let (_, h) = self.threads.remove(idx);
                    let why = match h.join() {
                        Ok(Ok(())) => "ended".to_owned(),
                        Ok(Err(e)) => e,
                        Err(_) => "panicked".to_owned(),
                    };
                    return Err(format!("{} arm thread: {why}", arm.name()));
                }
            }
            self.peers.poll(now);
            self.drain_arm_threads(now);
            self.receive_trajectories(now);
            self.serve_commands(now);
            self.supervise(now);
            self.step_episode(now);
            self.record_perception(now);
            if !self.ready
                && self
                    .shared
                    .arms
                    .iter()
                    .all(|a| a.mode() != LoopMode::Starting)
            {
                self.ready = true;
                tracing::info!("both arm loops running");
                notify::ready("ready: both arms holding");
            }
            self.housekeeping(now);
            std::thread::sleep(CYCLE);
        }
    }

    fn drain_arm_threads(&mut self, now: u64) {
        for arm in Arm::BOTH {
            let i = arm.index();
            let a = &self.shared.arms[i];
            while let Some(b) = a.returned.pop() {
                self.pool[i].push(b);
            }
            while let Some(s) = a.stats.pop() {
                self.stats[i] = Some(s);
            }
            while let Some(r) = a.records.pop() {
                // Outside an episode nothing is recorded (the counters in ArmShared saw it).
                if let Some(rec) = &mut self.recorder {
                    rec.tick(arm, &r);
                }
            }
            let mut events = Vec::new();
            while let Some(e) = a.events.pop() {
                events.push(e);
            }
            for e in events {
                self.on_rt_event(arm, e, now);
            }
        }
    }

    fn on_rt_event(&mut self, arm: Arm, e: RtEvent, now: u64) {
        match e {
            RtEvent::Began { plan_id } => {
                tracing::info!("{} arm: streaming plan {plan_id}", arm.name())
            }
            RtEvent::Finished { plan_id } => {
                tracing::info!("{} arm: plan {plan_id} done", arm.name())
            }
            RtEvent::BeginRefused { plan_id, error } => {
                let msg = format!(
                    "{} arm refused plan {plan_id} at its start: {error}",
                    arm.name()
                );
                self.fault(&msg, now);
                // The other arm may have begun: stop both.
                self.shared.stop_requested.store(true, Ordering::Relaxed);
                self.clear_since_ns = None;
            }
            RtEvent::StopStarted { cause } => {
                tracing::warn!("{} arm: synchronised stop ({cause:?})", arm.name());
            }
            RtEvent::Prevented { violation } => {
                let msg = format!("{} arm: a setpoint was held back: {violation}", arm.name());
                self.fault(&msg, now);
            }
            RtEvent::AtRest => tracing::info!("{} arm: at rest after the stop", arm.name()),
        }
    }

    fn fault(&mut self, msg: &str, now: u64) {
        tracing::error!("{msg}");
        self.last_fault = msg.to_owned();
        self.publish_event(EventKind::Fault, 0, msg, now);
    }

    fn publish_event(&mut self, kind: EventKind, episode_id: u64, msg: &str, now: u64) {
        if kind == EventKind::Fault
            && let Some(rec) = &mut self.recorder
        {
            rec.fault(now, msg);
        }
        self.event_seq += 1;
        let ev = wire::event(
            self.event_seq,
            now,
            kind,
            EpisodeStage::NotRunning,
            episode_id,
            0,
            None,
            msg,
        );
        if let Err(e) = self.events.send_copy(ev) {
            tracing::warn!("event not published: {e:?}");
        }
    }

    fn receive_trajectories(&mut self, now: u64) {
        loop {
            let sample = match self.trajectories.receive() {
                Ok(Some(s)) => s,
                Ok(None) => return,
                Err(e) => {
                    tracing::warn!("trajectory receive: {e:?}");
                    return;
                }
            };
            let header = *sample.user_header();
            let samples = sample.payload();
            if let Err(e) = validate_trajectory(&header, samples) {
                self.rejected += 1;
                let msg = format!("trajectory rejected on arrival: {e}");
                self.fault(&msg, now);
                self.forget_newest();
                continue;
            }
            let Some((mut left, mut right)) = self.free_buffers() else {
                self.rejected += 1;
                self.fault("trajectory dropped: both plan buffers are in use", now);
                continue;
            };
            let n = samples.len();
            let filled = left
                .fill(samples.iter().map(|s| s.q_left))
                .and_then(|()| right.fill(samples.iter().map(|s| s.q_right)));
            if filled.is_err() || n == 0 {
                self.pool[0].push(left);
                self.pool[1].push(right);
                self.rejected += 1;
                self.fault(
                    &format!("trajectory of {n} samples does not fit the buffers"),
                    now,
                );
                self.forget_newest();
                continue;
            }
            if let Some(old) = self.newest.replace(Received {
                header,
                left,
                right,
            }) {
                self.pool[0].push(old.left);
                self.pool[1].push(old.right);
            }
        }
    }

    /// A pair of plan buffers for an arriving trajectory: a free one, or else the buffers of
    /// the newest received trajectory that was never executed — the arriving one supersedes
    /// it. (One pair stays with the arm threads, holding the last plan they streamed; without
    /// this, a planner's late answer to an episode that had ended took the other pair, and the
    /// next episode's plan was dropped as "both plan buffers are in use".)
    fn free_buffers(&mut self) -> Option<(PlanBuffer, PlanBuffer)> {
        match (self.pool[0].pop(), self.pool[1].pop()) {
            (Some(l), Some(r)) => Some((l, r)),
            (l, r) => {
                if let Some(l) = l {
                    self.pool[0].push(l);
                }
                if let Some(r) = r {
                    self.pool[1].push(r);
                }
                self.newest.take().map(|old| (old.left, old.right))
            }
        }
    }

    /// Drops the trajectory received before one that was refused on arrival: the newest offer
    /// is the one an `execute` means, so an older one must not run in its place.
    fn forget_newest(&mut self) {
        if let Some(old) = self.newest.take() {
            self.pool[0].push(old.left);
            self.pool[1].push(old.right);
        }
    }

    fn serve_commands(&mut self, now: u64) {
        loop {
            let active = match self.episode_server.receive() {
                Ok(Some(a)) => a,
                Ok(None) => return,
                Err(e) => {
                    tracing::warn!("episode receive: {e:?}");
                    return;
                }
            };
            let cmd = *active.payload();
            let request_id = cmd.request_id.max(1);
            let reply = match cmd.validate() {
                Err(e) => self.reject(request_id, &format!("invalid command: {e}")),
                Ok(()) => match cmd.command() {
                    Ok(CommandCode::Execute) if self.run.is_some() => {
                        self.reject(request_id, "refused: an episode is running")
                    }
                    Ok(CommandCode::Execute) => match self.receive_then_execute(now) {
                        Ok(msg) => self.accept(request_id, &msg),
                        Err(msg) => {
                            self.rejected += 1;
                            self.last_fault = msg.clone();
                            self.publish_event(EventKind::Fault, 0, &msg, now);
                            self.reject(request_id, &msg)
                        }
                    },
                    Ok(CommandCode::Abort) => {
                        self.shared.stop_requested.store(true, Ordering::Relaxed);
                        self.clear_since_ns = None;
                        self.abort_episode("aborted by the operator", now);
                        self.accept(request_id, "aborting: both arms stop together")
                    }
                    Ok(CommandCode::Status) => self.accept(request_id, &self.status_line()),
                    Ok(CommandCode::Start) => match self.start_episode(&cmd, now) {
                        Ok(msg) => self.accept(request_id, &msg),
                        Err(msg) => self.reject(request_id, &msg),
                    },
                    Err(e) => self.reject(request_id, &e.to_string()),
                },
            };
            if let Err(e) = active.send_copy(reply) {
                tracing::warn!("episode reply not sent: {e:?}");
            }
        }
    }

    fn accept(&self, request_id: u64, msg: &str) -> EpisodeReply {
        let (phase, stage, id, actions, _) = self.episode_report();
        wire::reply(
            request_id,
            ReplyStatus::Accepted,
            phase,
            stage,
            id,
            actions,
            msg,
        )
    }

    fn reject(&self, request_id: u64, msg: &str) -> EpisodeReply {
        let (phase, stage, id, actions, _) = self.episode_report();
        wire::reply(
            request_id,
            ReplyStatus::Rejected,
            phase,
            stage,
            id,
            actions,
            msg,
        )
    }

    /// A trajectory published just before the command is taken first, then executed.
    fn receive_then_execute(&mut self, now: u64) -> Result<String, String> {
        self.receive_trajectories(now);
        self.execute()
    }

    /// Accepts the newest received trajectory and starts it on both arms.
    fn execute(&mut self) -> Result<String, String> {
        if let Some(reason) = self.supervisor.latched() {
            return Err(format!(
                "refused: a fault is latched ({reason}); it clears once its cause is gone and the arms have held for 1 s"
            ));
        }
        if self.shared.stop_requested.load(Ordering::Relaxed) {
            return Err("refused: a stop is in progress".into());
        }
        for arm in Arm::BOTH {
            let mode = self.shared.arms[arm.index()].mode();
            if mode != LoopMode::Holding {
                return Err(format!(
                    "refused: the {} arm is {} (not holding)",
                    arm.name(),
                    mode.name()
                ));
            }
        }
        let Some(rx) = self.newest.take() else {
            return Err("refused: no trajectory has been received".into());
        };
        let result = self.check_plan(&rx);
        match result {
            Ok((msg, plan_id)) => {
                // The buffers now belong to the arm threads (they hand them back).
                let Received { left, right, .. } = rx;
                let start_tick = self.start_tick(monotonic_ns());
                let pushed_left = self.shared.arms[0].commands.push(RtCommand::Begin {
                    plan_id,
                    plan: left,
                    start_tick,
                });
                let pushed_right = self.shared.arms[1].commands.push(RtCommand::Begin {
                    plan_id,
                    plan: right,
                    start_tick,
                });
                let mut lost = false;
                if let Err(RtCommand::Begin { plan, .. }) = pushed_left {
                    self.pool[0].push(plan);
                    lost = true;
                }
                if let Err(RtCommand::Begin { plan, .. }) = pushed_right {
                    self.pool[1].push(plan);
                    lost = true;
                }
                if lost {
                    // One arm might start alone: stop both (never happens with queues drained
                    // every tick, but the invariant does not rest on timing).
                    self.shared.stop_requested.store(true, Ordering::Relaxed);
                    return Err("an arm thread's command queue was full: both arms stop".into());
                }
                self.accepted += 1;
                Ok(msg)
            }
            Err(msg) => {
                self.pool[0].push(rx.left);
                self.pool[1].push(rx.right);
                Err(msg)
            }
        }
    }
}

impl Daemon {
    fn commanded(&self, arm: Arm) -> Result<CommandedState, String> {
        let c: Commanded = self.shared.arms[arm.index()]
            .commanded
            .load()
            .ok_or_else(|| format!("the {} arm has no commanded state yet", arm.name()))?;
        Ok(CommandedState {
            q: c.q,
            dq: c.dq,
            ddq: c.ddq,
        })
    }

    /// The acceptance gate: robot models, then the FCI-exact verification of both halves
    /// against each arm's own limits, from the arms' commanded state at rest.
    fn check_plan(&self, rx: &Received) -> Result<(String, u64), String> {
        let h = &rx.header;
        for (arm, code) in [(Arm::Left, h.robot_left), (Arm::Right, h.robot_right)] {
            let want = self.arms[arm.index()].model;
            if code != want.code() {
                let found = RobotModelCode::from_code(code).map_or("unknown", |m| m.name());
                return Err(format!(
                    "plan {} rejected: its {} half was planned for a {found} but the {} arm is a {}",
                    h.plan_id,
                    arm.name(),
                    arm.name(),
                    want.name()
                ));
            }
        }
        let left_now = self.commanded(Arm::Left)?;
        let right_now = self.commanded(Arm::Right)?;
        let rest = bilbo_trajectory::RestTolerance {
            velocity: self.options.config.limits.rest_velocity,
            acceleration: self.options.config.limits.rest_acceleration,
        };
        let plan = accept_trajectory(
            rx.left.as_slice(),
            rx.right.as_slice(),
            &self.arms[0].limits,
            &self.arms[1].limits,
            &left_now,
            &right_now,
            rest,
        )
        .map_err(|r| {
            format!(
                "plan {} rejected before any setpoint was sent: {r}",
                h.plan_id
            )
        })?;
        Ok((
            format!(
                "plan {} accepted: {} samples ({:.3} s) on both arms",
                h.plan_id,
                plan.samples(),
                plan.duration_s()
            ),
            h.plan_id,
        ))
    }

    /// The shared tick both arms start an accepted plan on.
    fn start_tick(&self, now: u64) -> u64 {
        let delay = self.options.config.control.start_delay_ms;
        // Ticks are numbered on the grid that started at the daemon's epoch; `now` in ticks
        // since then plus the delay. Both threads hold until that tick.
        (now.saturating_sub(self.epoch_ns) / arm_thread::PERIOD_NS) + delay
    }

    fn latch(&mut self, reason: StopReason, now: u64) {
        let first = self.supervisor.latched().is_none();
        let inputs = self.inputs(now, None);
        let _ = self.supervisor.update(&inputs);
        self.shared.stop_requested.store(true, Ordering::Relaxed);
        self.clear_since_ns = None;
        if first {
            let msg = format!("stopping both arms: {reason}");
            self.fault(&msg, now);
        }
    }

    fn inputs(
        &self,
        now: u64,
        signal: Option<bilbo_control_core::TerminationSignal>,
    ) -> SupervisorInputs {
        // The arm threads stamp with their own wake-up time, which can be a moment after the
        // `now` this cycle read: that is fresh, not "from the future".
        let fresh = |ns: u64| Freshness {
            last_seen_ns: (ns != 0).then_some(ns.min(now)),
        };
        let a = &self.shared.arms;
        let beat = |p: ProcessKind| Freshness {
            last_seen_ns: self.peers.last(p).map(|b| b.received_ns.min(now)),
        };
        // One load per arm: plan and sample from the same moment of that arm's thread.
        let progress = |x: &ArmShared| PlanProgress::from_word(x.progress.load(Ordering::Relaxed));
        let both_streaming = a.iter().all(|x| x.mode() == LoopMode::Streaming);
        SupervisorInputs {
            now_ns: now,
            arm_state: [
                fresh(a[0].state_seen_ns.load(Ordering::Relaxed)),
                fresh(a[1].state_seen_ns.load(Ordering::Relaxed)),
            ],
            arm_error_flags: [
                a[0].error_flags.load(Ordering::Relaxed),
                a[1].error_flags.load(Ordering::Relaxed),
            ],
            planner: beat(ProcessKind::Planner),
            perception: beat(ProcessKind::Perception),
            signal,
            plan_indices: if both_streaming {
                PlanProgress::in_step_pair(progress(&a[0]), progress(&a[1]))
            } else {
                None
            },
        }
    }

    fn supervise(&mut self, now: u64) {
        if !self.ready {
            return;
        }
        let inputs = self.inputs(now, self.termination.requested());
        let was = self.supervisor.latched();
        if let Some(reason) = self.supervisor.update(&inputs) {
            self.shared.stop_requested.store(true, Ordering::Relaxed);
            if was.is_none() {
                self.clear_since_ns = None;
                let msg = format!("stopping both arms: {reason}");
                self.fault(&msg, now);
                self.abort_episode(&msg, now);
            }
        }
        // Clearing: the cause is gone and both arms have held for FAULT_CLEAR_NS.
        let stop = self.shared.stop_requested.load(Ordering::Relaxed);
        if stop {
            let cause_gone = bilbo_control_core::check(&self.bounds, &inputs).is_none();
            let holding = self
                .shared
                .arms
                .iter()
                .all(|a| a.mode() == LoopMode::Holding);
            if cause_gone && holding {
                let since = *self.clear_since_ns.get_or_insert(now);
                if now.saturating_sub(since) >= FAULT_CLEAR_NS
                    || self.supervisor.latched().is_none()
                {
                    if self.supervisor.latched().is_some() {
                        tracing::info!("fault cleared: its cause is gone and both arms hold");
                    }
                    self.supervisor.clear();
                    self.shared.stop_requested.store(false, Ordering::Relaxed);
                    self.clear_since_ns = None;
                }
            } else {
                self.clear_since_ns = None;
            }
        }
    }

    fn housekeeping(&mut self, now: u64) {
        let status = if self.supervisor.latched().is_some() {
            HealthStatus::Degraded
        } else if self.ready {
            HealthStatus::Ready
        } else {
            HealthStatus::Starting
        };
        if let Err(e) = self.heartbeat.tick(status, now) {
            tracing::warn!("{e}");
        }
        if now.saturating_sub(self.last_status_ns) >= STATUS_EVERY_NS {
            self.last_status_ns = now;
            self.publish_status(now);
            // The watchdog: only while both loops advance.
            let cycles = [
                self.shared.arms[0].cycles.load(Ordering::Relaxed),
                self.shared.arms[1].cycles.load(Ordering::Relaxed),
            ];
            if self.ready && cycles[0] > self.last_cycles[0] && cycles[1] > self.last_cycles[1] {
                notify::watchdog();
            }
            self.last_cycles = cycles;
            // Late subscribers of the events history get it on the next update.
            let _ = iceoryx2::port::update_connections::UpdateConnections::update_connections(
                &self.events,
            );
        }
        if now.saturating_sub(self.last_status_line_ns) >= STATUS_LINE_EVERY_NS {
            self.last_status_line_ns = now;
            notify::status(&self.status_line());
        }
    }

    fn publish_status(&mut self, now: u64) {
        self.status_seq += 1;
        let arms = [
            wire::arm_status(&self.shared.arms[0], self.stats[0].as_ref()),
            wire::arm_status(&self.shared.arms[1], self.stats[1].as_ref()),
        ];
        let fault = match self.supervisor.latched() {
            Some(r) => format!("latched: {r}"),
            None => self.last_fault.clone(),
        };
        let s = wire::control_status(
            self.status_seq,
            now,
            now.saturating_sub(self.started_ns),
            self.accepted,
            self.rejected,
            arms,
            &fault,
        );
        self.status.update_with_copy(s);
    }

    fn status_line(&self) -> String {
        let a = &self.shared.arms;
        let p99 = |i: usize| {
            self.stats[i]
                .as_ref()
                .map_or(0, |s| s.wakeup_latency.p99_ns / 1000)
        };
        let (_, _, _, _, episode) = self.episode_report();
        format!(
            "{episode} | left {} right {} | p99 {}/{} us | accepted {} rejected {}{}",
            a[0].mode().name(),
            a[1].mode().name(),
            p99(0),
            p99(1),
            self.accepted,
            self.rejected,
            match self.supervisor.latched() {
                Some(r) => format!(" | fault: {}", r.code()),
                None => String::new(),
            }
        )
    }
}
