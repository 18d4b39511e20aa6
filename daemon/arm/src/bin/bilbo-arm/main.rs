//! bilbo-arm: one arm (`--arm left|right`) behind the stack's blackboards.
//!
//! Each tick it opens the driver's cycle (the arm's state), publishes that state on
//! `<prefix>/v1/arm/<arm>/state`, reads the newest setpoint from `<prefix>/v1/arm/<arm>/setpoint`
//! (validated; a repeated `seq` is not a new command), passes it through the jitter buffer and
//! gives the driver the setpoint due this tick. The `sim` backend runs its own absolute-deadline
//! 1 kHz loop; the `franka` backend is paced by the robot (its `read_state` blocks on the
//! robot's packet). A limit violation stops the arm with the Franka error name, exactly as the
//! controller would; the state reports it and bilbo-control stops the other arm.
//!
//! A franka backend that loses its robot (the controller restarted, a simulator killed) does
//! not end: it stops publishing its state, so the daemon's supervisor stops both arms on the
//! state's age, and connects again on the backoff of [`bilbo_arm::reconnect`]. Connected
//! again, it sends the robot nothing until the daemon's stream holds at the robot's own
//! commanded position ([`bilbo_arm::await_hold`]).

use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::{AtomicU8, AtomicU64, Ordering};
use std::time::Duration;

use bilbo_arm::ArmError;
use bilbo_arm::{
    ArmDriver, AwaitHold, FrankaConfig, FrankaRobot, IntakeSettings, IntakeStep, JitterBuffer,
    Reconnect, ReconnectPolicy, RecoverRequests, Rejoin, RejoinOutcome, RobotHistory,
    SetpointIntake, SimConfig, SimDriver, StreamRecovery, end_motion_at_exit, finish_if_still,
    wire,
};
use bilbo_config::{ArmBackendKind, BilboConfig, JointLimits, RealtimePolicy};
use bilbo_control_core::{Schedule, ScheduleError, wait_for_next_tick};
use bilbo_process::rt::{self, MonotonicClock, RtSettings};
use bilbo_process::{
    HeartbeatSender, NodeError, SignalError, StackArgs, StackArgsError, Termination, create_node,
    monotonic_ns,
};
use bilbo_shm_types::arm_request::ARM_REQUEST_KEY;
use bilbo_shm_types::open::{self, OpenError};
use bilbo_shm_types::setpoint::BLACKBOARD_KEY;
use bilbo_shm_types::{
    Arm, ArmBackend, ArmRequest, HealthStatus, JointSetpoint, ProcessKind, RobotModelCode,
    ServiceNames,
};
use clap::{Parser, ValueEnum};
use iceoryx2::port::reader::EntryHandle;
use iceoryx2::port::writer::{EntryHandleMutError, WriterCreateError};
use iceoryx2::prelude::{PortFactory, ipc};

#[derive(Debug, Clone, Copy, ValueEnum)]
enum Which {
    Left,
    Right,
}

/// One arm of the bilbo stack (simulated or real, as the configuration says).
#[derive(Debug, Parser)]
#[command(version)]
struct Args {
    #[command(flatten)]
    stack: StackArgs,
    /// Which arm.
    #[arg(long, value_enum)]
    arm: Which,
    /// Jitter-buffer depth (ticks) between the setpoint stream and the arm's tick.
    #[arg(long, default_value_t = 2)]
    jitter_depth: u64,
    /// SCHED_FIFO priority of the arm loop (0: SCHED_OTHER).
    #[arg(long, default_value_t = 79)]
    rt_priority: i32,
    /// Write every setpoint received (as CSV: seq,t_ns,plan_id,sample,q1..q7) to this file at
    /// exit, for the test harness and debugging; kept in a preallocated buffer of
    /// `--record-capacity` setpoints (the oldest beyond it are counted, not kept).
    #[arg(long, value_name = "FILE")]
    record: Option<std::path::PathBuf>,
    /// Consecutive ticks without a new setpoint after which the simulated arm stops with
    /// communication_constraints_violation (Franka: 20). Raise it only on a host whose
    /// scheduling stalls exceed 20 ms (a shared VM): the rule itself is unchanged.
    #[arg(long, default_value_t = 20)]
    lost_packet_limit: u32,
    /// Write every setpoint given to the driver — what the robot was commanded, cycle by cycle
    /// (as CSV: seq,tick,q1..q7; `seq` in the daemon's numbering) — to this file at exit. With
    /// the franka backend, every rejoin after robot cycles without a command (see
    /// `bilbo_arm::rejoin`) goes to the same name with the extension `rejoins.csv`
    /// (seq,tick,missed,window,outcome: the first sample of the join, the robot cycles without
    /// a command before it, the samples sent corrected, 0 verified / 1 no history / 2 not
    /// verified).
    #[arg(long, value_name = "FILE")]
    record_commanded: Option<std::path::PathBuf>,
    /// Capacity of the `--record` and `--record-commanded` buffers (setpoints).
    #[arg(long, default_value_t = 600_000)]
    record_capacity: usize,
}

fn main() -> ExitCode {
    bilbo_process::log::init("bilbo-arm");
    let args = Args::parse();
    match run(&args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            tracing::error!("{e}");
            ExitCode::FAILURE
        }
    }
}

/// What the heartbeat thread reports.
#[derive(Debug, Default)]
struct Health {
    ticks: AtomicU64,
    /// 0 starting, 1 ready, 2 fault.
    state: AtomicU8,
}

/// Why the arm process cannot start or has to stop.
#[derive(Debug, thiserror::Error)]
enum ArmProcessError {
    #[error(transparent)]
    Signals(#[from] SignalError),
    #[error(transparent)]
    Stack(#[from] StackArgsError),
    #[error(transparent)]
    Node(#[from] NodeError),
    /// The driver (simulated or franka) refused or failed.
    #[error("{arm} arm: {source}")]
    Arm {
        arm: &'static str,
        #[source]
        source: Box<ArmError>,
    },
    #[error("{arm} arm (franka at {address}): {source}")]
    Connect {
        arm: &'static str,
        address: String,
        #[source]
        source: Box<ArmError>,
    },
    #[error(transparent)]
    Reconnect(#[from] bilbo_arm::ReconnectPolicyError),
    #[error("cannot spawn the heartbeat thread: {0}")]
    Spawn(#[source] std::io::Error),
    #[error("{arm} arm state blackboard: cannot create ({create}) nor open ({open})")]
    StateBoard {
        arm: &'static str,
        create: Box<OpenError>,
        #[source]
        open: Box<OpenError>,
    },
    #[error("{arm} arm state writer: {source} (is another bilbo-arm --arm {arm} running?)")]
    StateWriter {
        arm: &'static str,
        #[source]
        source: WriterCreateError,
    },
    #[error(
        "{arm} arm state entry: {source} (a killed bilbo-arm --arm {arm} still holds it; it is \
         released once every reader lets go of the blackboard: restart bilbo-control and the \
         mocap source)"
    )]
    StateEntry {
        arm: &'static str,
        #[source]
        source: EntryHandleMutError,
    },
    #[error(transparent)]
    Schedule(#[from] ScheduleError),
    #[error("{flag} {}: {source}", path.display())]
    Record {
        flag: &'static str,
        path: std::path::PathBuf,
        #[source]
        source: std::io::Error,
    },
}

/// `.map_err(arm_error(arm))`: a driver error, named by its arm.
fn arm_error(arm: Arm) -> impl Fn(ArmError) -> ArmProcessError {
    move |source| ArmProcessError::Arm {
        arm: arm.name(),
        source: Box::new(source),
    }
}

fn run(args: &Args) -> Result<(), ArmProcessError> {
    let termination = Termination::register()?;
    let config: BilboConfig = args.stack.load_config()?.config;
    let arm = match args.arm {
        Which::Left => Arm::Left,
        Which::Right => Arm::Right,
    };
    let (left, right) = config.arm_limits();
    let (arm_config, limits) = match arm {
        Arm::Left => (&config.arms.left, left),
        Arm::Right => (&config.arms.right, right),
    };
    let names = args.stack.names()?;
    let health = Arc::new(Health::default());
    let beat = spawn_heartbeat(
        args.stack.domain.clone(),
        names.clone(),
        arm,
        Arc::clone(&health),
        termination.clone(),
    )?;
    let model = bilbo_process::robot_model_code(arm_config.robot);
    let result = match arm_config.backend {
        ArmBackendKind::Sim => {
            let sim = SimConfig {
                lost_packet_limit: args.lost_packet_limit,
                ..SimConfig::default()
            };
            let mut driver =
                SimDriver::new(&limits, arm_config.start_q, sim).map_err(arm_error(arm))?;
            let mut loop_ = ArmProcess::new(args, &names, arm, model, ArmBackend::Sim, &limits)?;
            loop_.realtime();
            let period_ns = sim_period_ns(arm_config.sim_clock_rate);
            let ran = loop_.run(&mut driver, Some(period_ns), &termination, &health);
            ran.and(loop_.finish())
        }
        ArmBackendKind::Franka => {
            let mut fc = bilbo_arm::FrankaConfig::new(arm_config.address.clone(), arm_config.robot);
            fc.realtime = match arm_config.realtime {
                RealtimePolicy::Enforce => franka::RealtimeConfig::Enforce,
                RealtimePolicy::Ignore => franka::RealtimeConfig::Ignore,
            };
            // The first connection fails fast, naming why: a robot that was never reached is
            // a configuration to fix, not a robot to wait for.
            let robot = FrankaRobot::connect(&fc).map_err(|source| ArmProcessError::Connect {
                arm: arm.name(),
                address: arm_config.address.clone(),
                source: Box::new(source),
            })?;
            let mut loop_ = ArmProcess::new(args, &names, arm, model, ArmBackend::Franka, &limits)?;
            loop_.realtime();
            let ran = run_franka(&mut loop_, robot, &fc, &termination, &health);
            ran.and(loop_.finish())
        }
    };
    termination.request();
    let _ = beat.join();
    result
}

/// The franka loop, around the robot's connection: a lost robot is connected to again (see
/// the module docs) until termination.
fn run_franka(
    loop_: &mut ArmProcess<'_>,
    mut robot: FrankaRobot,
    fc: &FrankaConfig,
    termination: &Termination,
    health: &Health,
) -> Result<(), ArmProcessError> {
    let mut link = Reconnect::connected_at(ReconnectPolicy::default(), monotonic_ns())?;
    loop {
        let lost = {
            let mut driver = robot.driver();
            match loop_.run(&mut driver, None, termination, health) {
                Ok(()) => return Ok(()),
                Err(ArmProcessError::Arm { source, .. }) if source.is_robot_link() => source,
                Err(e) => return Err(e),
            }
        };
        link.lost(monotonic_ns());
        loop_.robot_lost(&lost);
        match reconnect(fc, &mut link, termination, loop_.arm) {
            Some(r) => {
                robot = r;
                loop_.reconnected(robot.address());
            }
            None => return Ok(()),
        }
    }
}

/// Connects to the robot again on `link`'s backoff; `None`: termination was asked for first.
fn reconnect(
    fc: &FrankaConfig,
    link: &mut Reconnect,
    termination: &Termination,
    arm: Arm,
) -> Option<FrankaRobot> {
    let mut attempt = 0u32;
    loop {
        if termination.requested().is_some() {
            return None;
        }
        let now = monotonic_ns();
        if let Some(wait) = link.wait_ns(now).filter(|&w| w > 0) {
            // In short steps, so that a termination is not kept waiting by the backoff.
            std::thread::sleep(Duration::from_nanos(wait.min(50_000_000)));
            continue;
        }
        match FrankaRobot::connect(fc) {
            Ok(robot) => {
                link.reconnected(monotonic_ns());
                return Some(robot);
            }
            Err(e) => {
                link.failed(monotonic_ns());
                attempt = attempt.saturating_add(1);
                if attempt == 1 || attempt.is_multiple_of(10) {
                    tracing::warn!(
                        "{} arm: the robot at {} is not back yet (attempt {attempt}): {e}",
                        arm.name(),
                        fc.address
                    );
                }
            }
        }
    }
}

/// The simulated robot's cycle at `rate` times the nominal 1 kHz (validated by the config to
/// [0.5, 2]).
fn sim_period_ns(rate: f64) -> u64 {
    (1e6 / rate).round() as u64
}

fn spawn_heartbeat(
    domain: Option<String>,
    names: ServiceNames,
    arm: Arm,
    health: Arc<Health>,
    termination: Termination,
) -> Result<std::thread::JoinHandle<()>, ArmProcessError> {
    let kind = match arm {
        Arm::Left => ProcessKind::ArmLeft,
        Arm::Right => ProcessKind::ArmRight,
    };
    std::thread::Builder::new()
        .name("heartbeat".into())
        .spawn(move || {
            let Ok(node) = create_node(domain.as_deref(), &format!("bilbo-arm-{}-hb", arm.name()))
            else {
                tracing::error!("heartbeat node could not be created");
                return;
            };
            let Ok(mut sender) = HeartbeatSender::new(&node, &names, kind) else {
                tracing::error!("heartbeat service could not be opened");
                return;
            };
            let mut last_ticks = 0;
            while termination.requested().is_none() {
                let ticks = health.ticks.load(Ordering::Relaxed);
                let status = match health.state.load(Ordering::Relaxed) {
                    _ if ticks == last_ticks => HealthStatus::Starting,
                    2 => HealthStatus::Fault,
                    1 => HealthStatus::Ready,
                    _ => HealthStatus::Starting,
                };
                last_ticks = ticks;
                let _ = sender.send(status, monotonic_ns());
                std::thread::sleep(Duration::from_nanos(
                    bilbo_shm_types::qos::HEARTBEAT_PERIOD_NS,
                ));
            }
            let _ = sender.send(HealthStatus::Stopping, monotonic_ns());
        })
        .map_err(ArmProcessError::Spawn)
}

/// The arm-state blackboard's writer side (kept together: the entry lives as long as its port).
type StateEnds = (
    open::Blackboard<ipc::Service>,
    iceoryx2::port::writer::Writer<ipc::Service, u32>,
    iceoryx2::port::writer::EntryHandleMut<ipc::Service, u32, bilbo_shm_types::ArmState>,
);

/// How many rejoins `--record-commanded` keeps.
const REJOIN_RECORDS: usize = 100_000;

/// How long a restarted arm waits for the state blackboard of a predecessor to be released.
const STATE_BLACKBOARD_WAIT: Duration = Duration::from_secs(5);

/// Creates this arm's state blackboard, or opens the one that exists. An arm process that was
/// killed leaves its entry taken in a blackboard that lives on while readers hold it (iceoryx2
/// 0.10 releases an entry's writer only when its handle is dropped), so a restarted arm waits a
/// while for the readers (bilbo-control, the mocap source) to let go, then fails saying so.
fn state_blackboard(
    node: &iceoryx2::node::Node<ipc::Service>,
    names: &ServiceNames,
    arm: Arm,
) -> Result<StateEnds, ArmProcessError> {
    let started = std::time::Instant::now();
    loop {
        let board = match open::create_arm_state_blackboard(node, names, arm) {
            Ok(b) => b,
            Err(create) => open::open_arm_state_blackboard(node, names, arm).map_err(|open| {
                ArmProcessError::StateBoard {
                    arm: arm.name(),
                    create: Box::new(create),
                    open: Box::new(open),
                }
            })?,
        };
        let writer =
            board
                .writer_builder()
                .create()
                .map_err(|source| ArmProcessError::StateWriter {
                    arm: arm.name(),
                    source,
                })?;
        match writer.entry::<bilbo_shm_types::ArmState>(&BLACKBOARD_KEY) {
            Ok(entry) => return Ok((board, writer, entry)),
            Err(source) if started.elapsed() > STATE_BLACKBOARD_WAIT => {
                return Err(ArmProcessError::StateEntry {
                    arm: arm.name(),
                    source,
                });
            }
            Err(_) => {
                drop(writer);
                drop(board);
                std::thread::sleep(Duration::from_millis(20));
            }
        }
    }
}

/// The setpoint blackboard's reader side (kept together: the entry lives as long as its port),
/// with the daemon's requests (`None` from a daemon without them).
type SetpointEnds = (
    open::Blackboard<ipc::Service>,
    iceoryx2::port::reader::Reader<ipc::Service, u32>,
    EntryHandle<ipc::Service, u32, JointSetpoint>,
    Option<EntryHandle<ipc::Service, u32, ArmRequest>>,
);

/// One setpoint given to the driver: its seq (in the daemon's numbering), the arm's cycle,
/// the position.
type Commanded = (u64, u64, bilbo_shm_types::Joints);

/// One rejoin: the seq (daemon's numbering) of its first sample, the arm's cycle, the robot
/// cycles without a command before it, the samples corrected, the outcome (0 verified, 1 no
/// history, 2 not verified).
type RejoinRecord = (u64, u64, u64, u64, u8);

/// The arm's ports and buffers.
struct ArmProcess<'a> {
    arm: Arm,
    model: RobotModelCode,
    backend: ArmBackend,
    names: &'a ServiceNames,
    node: iceoryx2::node::Node<ipc::Service>,
    _state_board: open::Blackboard<ipc::Service>,
    _state_writer: iceoryx2::port::writer::Writer<ipc::Service, u32>,
    state_out: iceoryx2::port::writer::EntryHandleMut<ipc::Service, u32, bilbo_shm_types::ArmState>,
    setpoint_in: Option<SetpointEnds>,
    jitter: JitterBuffer,
    rt_priority: i32,
    record: Option<(std::path::PathBuf, Vec<JointSetpoint>)>,
    /// `--record-commanded`: every setpoint given to the driver.
    commanded: Option<(std::path::PathBuf, Vec<Commanded>)>,
    /// The rejoins, next to `--record-commanded`.
    rejoins: Option<(std::path::PathBuf, Vec<RejoinRecord>)>,
    /// The verified way back onto the trajectory after robot cycles without a command (the
    /// franka backend only: the simulated arm runs every cycle it owes, see [`Self::run`]).
    rejoin: Option<Rejoin>,
    /// The arm's cycle of the last setpoint given to the driver.
    last_sent_tick: Option<u64>,
    _limits: &'a JointLimits,
    /// The loop's counts and stream state, kept across a robot's reconnect.
    cycle: Cycle,
    /// What a robot connected to again (or recovered) may be sent first.
    await_hold: AwaitHold,
    /// The daemon's recovery requests.
    requests: RecoverRequests,
}

/// What the loop keeps from one robot connection to the next: the state's and the cycles'
/// numbering (the daemon sees one arm whose state went stale for a while, not a new one), the
/// setpoint stream and its recovery rule.
struct Cycle {
    /// The published state's `seq`.
    seq: u64,
    /// The arm's cycle count.
    tick: u64,
    intake: SetpointIntake,
    recovery: StreamRecovery,
    /// Whether the current fault has been logged.
    faulted: bool,
    /// The robot's clock (ms) at the last state while a motion ran, for a driver that paces
    /// the loop.
    robot_ms: Option<u64>,
}

impl<'a> ArmProcess<'a> {
    fn new(
        args: &Args,
        names: &'a ServiceNames,
        arm: Arm,
        model: RobotModelCode,
        backend: ArmBackend,
        limits: &'a JointLimits,
    ) -> Result<ArmProcess<'a>, ArmProcessError> {
        let node = create_node(
            args.stack.domain.as_deref(),
            &format!("bilbo-arm-{}", arm.name()),
        )?;
        let (board, writer, state_out) = state_blackboard(&node, names, arm)?;
        // Room for the depth, a full history rebuild and more.
        let capacity = (4 * args.jitter_depth as usize).max(256);
        let jitter = JitterBuffer::new(capacity, args.jitter_depth).map_err(arm_error(arm))?;
        Ok(ArmProcess {
            arm,
            model,
            backend,
            names,
            node,
            _state_board: board,
            _state_writer: writer,
            state_out,
            setpoint_in: None,
            jitter,
            rt_priority: args.rt_priority,
            record: args
                .record
                .clone()
                .map(|p| (p, Vec::with_capacity(args.record_capacity))),
            commanded: args
                .record_commanded
                .clone()
                .map(|p| (p, Vec::with_capacity(args.record_capacity))),
            rejoins: args
                .record_commanded
                .as_ref()
                .filter(|_| backend == ArmBackend::Franka)
                .map(|p| {
                    (
                        p.with_extension("rejoins.csv"),
                        Vec::with_capacity(REJOIN_RECORDS),
                    )
                }),
            rejoin: (backend == ArmBackend::Franka).then(|| Rejoin::new(limits)),
            last_sent_tick: None,
            _limits: limits,
            cycle: Cycle {
                seq: 0,
                tick: 0,
                intake: SetpointIntake::new(IntakeSettings::default()),
                recovery: StreamRecovery::new(),
                faulted: false,
                robot_ms: None,
            },
            await_hold: AwaitHold::new(),
            requests: RecoverRequests::new(),
        })
    }

    /// The setpoint blackboard is open and has no writer any more: its daemon stopped in
    /// order (a frozen or killed one still counts as a writer until the dead node is cleaned
    /// up).
    fn writer_left(&self) -> bool {
        self.setpoint_in
            .as_ref()
            .is_some_and(|(board, ..)| board.dynamic_config().number_of_writers() == 0)
    }

    /// Opens the setpoint blackboard once bilbo-control has created it.
    fn connect_setpoints(&mut self) -> bool {
        if self.setpoint_in.is_some() {
            return true;
        }
        let Ok(board) = open::open_setpoint_blackboard(&self.node, self.names, self.arm) else {
            return false;
        };
        let Ok(reader) = board.reader_builder().create() else {
            return false;
        };
        let Ok(entry) = reader.entry::<JointSetpoint>(&BLACKBOARD_KEY) else {
            return false;
        };
        let requests = reader.entry::<ArmRequest>(&ARM_REQUEST_KEY).ok();
        self.requests.connected();
        self.jitter.reset();
        if let Some(r) = &mut self.rejoin {
            r.clear();
        }
        self.setpoint_in = Some((board, reader, entry, requests));
        true
    }

    /// Reads the newest setpoint through the intake (connecting first if need be) and stores
    /// everything it hands on, in order, in the jitter buffer (and the record).
    fn intake(&mut self, tick: u64) {
        let intake = &mut self.cycle.intake;
        if !intake.is_connected() {
            if !tick.is_multiple_of(10) || !self.connect_setpoints() {
                return;
            }
            self.cycle.intake.connected(tick);
        }
        let intake = &mut self.cycle.intake;
        let Some((_, _, entry, _)) = &self.setpoint_in else {
            return;
        };
        let sp = *entry.get();
        let waiting = self.jitter.fill();
        let jitter = &mut self.jitter;
        let record = &mut self.record;
        let rejoin = &mut self.rejoin;
        let step = intake.read(tick, &sp, waiting, |h| {
            if h.starts_stream {
                // Whatever waits of the old stream (a restarted writer's) is void.
                jitter.reset();
                if let Some(r) = rejoin {
                    r.clear();
                }
            }
            if let Some((_, buf)) = record
                && buf.len() < buf.capacity()
            {
                buf.push(*h.received);
            }
            let _ = jitter.push(h.for_driver);
        });
        match step {
            IntakeStep::Connected => {
                tracing::info!("{} arm: setpoint stream connected", self.arm.name());
            }
            IntakeStep::NewWriter => {
                tracing::info!(
                    "{} arm: a new setpoint stream (its writer restarted)",
                    self.arm.name()
                );
            }
            IntakeStep::Invalid => {
                let bad = intake.counters().invalid;
                if bad == 1 || bad.is_multiple_of(1000) {
                    tracing::warn!("{} arm: {bad} invalid setpoint(s) ignored", self.arm.name());
                }
            }
            IntakeStep::LetGo { was_streaming } => {
                // The writer is gone or frozen: let go of its service so a restarted daemon
                // can create a fresh one; reconnect when it exists again.
                if was_streaming {
                    tracing::warn!(
                        "{} arm: the setpoint stream went silent; reconnecting",
                        self.arm.name()
                    );
                }
                self.setpoint_in = None;
                self.jitter.reset();
                if let Some(r) = &mut self.rejoin {
                    r.clear();
                }
            }
            IntakeStep::Nothing | IntakeStep::Taken(_) => {}
        }
    }

    /// Recovers the arm for a new stream when the lost one stopped it (see
    /// [`bilbo_arm::recovery`]).
    fn recover_for_new_stream<D: ArmDriver>(
        &self,
        driver: &mut D,
        state: &bilbo_arm::ArmState,
    ) -> Result<(), ArmProcessError> {
        driver.recover().map_err(arm_error(self.arm))?;
        tracing::warn!(
            "{} arm: recovered from {} (the lost setpoint stream's) for a new stream; it holds \
             at its last command and takes a motion only from there",
            self.arm.name(),
            state
                .fault
                .as_ref()
                .map_or_else(|| state.errors.to_string(), ToString::to_string)
        );
        Ok(())
    }

    /// Whether the daemon asks for a recovery now (a new request, see
    /// [`bilbo_arm::recover_request`]).
    fn recovery_asked(&mut self) -> bool {
        let Some((_, _, _, Some(entry))) = &self.setpoint_in else {
            return false;
        };
        let request = *entry.get();
        request.validate().is_ok() && self.requests.read(request.recover)
    }

    /// Franka's error recovery, asked for by the daemon (the operator's `bilboctl recover`).
    /// An arm without an error has nothing to recover. Recovered, the robot is idle where the
    /// reflex left it: it takes a motion again only from there, once the daemon holds there
    /// ([`bilbo_arm::await_hold`]). A recovery the robot refuses is reported and changes
    /// nothing: the arm stays in error, the daemon's stop stays in force.
    fn recover_on_request<D: ArmDriver>(&mut self, driver: &mut D, state: &bilbo_arm::ArmState) {
        let arm = self.arm.name();
        if state.mode != bilbo_arm::ArmMode::Error && !state.errors.any() {
            tracing::info!("{arm} arm: recovery asked; it reports no error, so nothing to do");
            return;
        }
        let what = state
            .fault
            .as_ref()
            .map_or_else(|| state.errors.to_string(), ToString::to_string);
        match driver.recover() {
            Ok(()) => {
                self.void_what_waits();
                self.await_hold.await_new_hold();
                tracing::warn!(
                    "{arm} arm: recovered from {what} on the daemon's request; it is sent \
                     nothing until the daemon holds where it is commanded now"
                );
            }
            Err(e) => tracing::error!(
                "{arm} arm: automatic_error_recovery failed: {e} (is the user stop released? \
                 the arm stays in error)"
            ),
        }
    }

    /// One robot cycle's command: the setpoint due at `tick` from the jitter buffer (or
    /// nothing: the robot extrapolates and counts a lost packet). After robot cycles without a
    /// command during a motion (the loop was late, or nothing was due), the franka backend's
    /// command rejoins the verified trajectory from the robot's extrapolation (`state`'s
    /// commanded history; see [`bilbo_arm::rejoin`]).
    fn command<D: ArmDriver>(
        &mut self,
        driver: &mut D,
        tick: u64,
        state: &bilbo_arm::ArmState,
    ) -> Result<(), ArmProcessError> {
        let mut due = self
            .jitter
            .pop_for_tick(tick)
            .filter(|sp| self.await_hold.admit(&sp.q, state));
        let intake = &self.cycle.intake;
        if let Some(sp) = &mut due {
            self.cycle
                .recovery
                .executed(intake.generation(), state.mode);
            if let Some(rejoin) = &mut self.rejoin {
                if state.mode == bilbo_arm::ArmMode::Moving
                    && let Some(last) = self.last_sent_tick
                    && tick > last + 1
                {
                    let history = RobotHistory {
                        q: state.q_d,
                        dq: state.dq_d,
                        ddq: state.ddq_d,
                    };
                    let jitter = &self.jitter;
                    let outcome = rejoin.plan(&history, tick - last - 1, sp.seq, |seq| {
                        jitter
                            .recent_due(seq)
                            .or_else(|| jitter.peek(seq))
                            .map(|s| s.q)
                    });
                    if let Some((_, buf)) = &mut self.rejoins
                        && buf.len() < buf.capacity()
                    {
                        let (window, code) = match outcome {
                            RejoinOutcome::Verified { window } => (window, 0),
                            RejoinOutcome::NoHistory => (0, 1),
                            RejoinOutcome::Unverified => (0, 2),
                        };
                        buf.push((
                            intake.stream_seq(sp.seq),
                            tick,
                            tick - last - 1,
                            window,
                            code,
                        ));
                    }
                }
                rejoin.apply(sp.seq, &mut sp.q);
            }
            self.last_sent_tick = Some(tick);
            if let Some((_, buf)) = &mut self.commanded
                && buf.len() < buf.capacity()
            {
                buf.push((intake.stream_seq(sp.seq), tick, sp.q));
            }
        }
        driver.command(due.as_ref()).map_err(arm_error(self.arm))
    }

    /// The arm loop's real-time settings, once, on the thread that runs it.
    fn realtime(&self) {
        let report = rt::apply_to_current_thread(&RtSettings {
            fifo_priority: (self.rt_priority > 0).then_some(self.rt_priority),
            cpu: None,
            prefault_stack_kib: 256,
        });
        for w in &report.warnings {
            tracing::warn!("{} arm: {w}", self.arm.name());
        }
    }

    /// The robot's connection failed (`error`): what waits for it is void, and its state is
    /// no longer published until it is back.
    fn robot_lost(&mut self, error: &bilbo_arm::ArmError) {
        tracing::error!(
            "{} arm: lost the robot: {error}; its state is no longer published (the daemon \
             stops both arms on its age), and the robot is connected to again once it answers",
            self.arm.name()
        );
        self.void_what_waits();
    }

    /// What waits for the robot belongs to the motion that ended (the robot was lost, or
    /// stopped in a reflex): the jitter buffer's setpoints and their pinning to the arm's
    /// cycles (the stream that comes next is the daemon's keep-alive, one setpoint in several
    /// cycles, until the robot takes a hold again), the rejoin's history, the robot's clock.
    fn void_what_waits(&mut self) {
        self.jitter.reset();
        if let Some(r) = &mut self.rejoin {
            r.clear();
        }
        self.last_sent_tick = None;
        self.cycle.robot_ms = None;
    }

    /// Connected to the robot at `address` again.
    fn reconnected(&mut self, address: &str) {
        self.await_hold.await_new_hold();
        tracing::warn!(
            "{} arm: connected to the robot at {address} again; it is sent nothing until the \
             daemon holds at the robot's own commanded position",
            self.arm.name()
        );
    }

    /// The loop: `Some(period)` paces it here on an absolute-deadline clock of that period
    /// (the simulated robot's own clock); `None` leaves the pace to the driver (a real robot's
    /// `read_state` blocks on its next state packet). It returns at termination, or with the
    /// driver's error.
    fn run<D: ArmDriver>(
        &mut self,
        driver: &mut D,
        period_here: Option<u64>,
        termination: &Termination,
        health: &Health,
    ) -> Result<(), ArmProcessError> {
        let clock = MonotonicClock;
        let mut schedule = Schedule::new(monotonic_ns(), period_here.unwrap_or(1_000_000))?;
        health.state.store(1, Ordering::Relaxed);
        let mut last_commanded = None;
        while termination.requested().is_none() {
            let state = if period_here.is_some() {
                let wake = wait_for_next_tick(&clock, &mut schedule);
                // First what arrived (with the history of what this process missed while it
                // was not running), then the robot cycles it owes.
                self.intake(wake.tick);
                // The simulated arm's time is its cycle count: a stall of this process that
                // skipped periods must still pass as that many robot cycles (the real robot
                // does not stall with the PC; it extrapolates the packets it did not get), so
                // run them — with what the jitter buffer holds for them, or nothing.
                for skipped in (wake.tick - wake.skipped)..wake.tick {
                    let state = driver.read_state().map_err(arm_error(self.arm))?;
                    self.command(driver, skipped, &state)?;
                }
                self.cycle.tick = wake.tick;
                driver.read_state().map_err(arm_error(self.arm))?
            } else {
                // The robot's state opens the cycle (it blocks until the robot's packet); then
                // what arrived. During a motion the cycle count follows the robot's clock:
                // cycles this process was too late for passed without a command (the robot
                // extrapolated them), so their setpoints are passed over rather than sent late,
                // a step backwards. Outside a motion (and across its start, which takes a
                // command exchange) no cycle waits for a command.
                let state = driver.read_state().map_err(arm_error(self.arm))?;
                self.cycle.tick += match self.cycle.robot_ms {
                    Some(last) if state.tick > last => state.tick - last,
                    _ => 1,
                };
                self.cycle.robot_ms =
                    (state.mode == bilbo_arm::ArmMode::Moving).then_some(state.tick);
                self.intake(self.cycle.tick);
                state
            };
            if self.recovery_asked() {
                self.recover_on_request(driver, &state);
            }
            let generation = self.cycle.intake.generation();
            if self.cycle.recovery.recover_now(generation, &state) {
                // Takes effect from this cycle's command on (the state below is the one the
                // cycle opened with; the next shows the arm idle).
                self.recover_for_new_stream(driver, &state)?;
            }
            self.cycle.seq += 1;
            self.publish_state(&state, health);
            self.command(driver, self.cycle.tick, &state)?;
            if self.writer_left() && finish_if_still(driver, &state).map_err(arm_error(self.arm))? {
                // What the buffer still holds of the left stream would start a new motion
                // that nothing feeds.
                self.jitter.reset();
                if let Some(r) = &mut self.rejoin {
                    r.clear();
                }
                tracing::info!(
                    "{} arm: the setpoint stream's writer left while the arm held still: \
                     motion finished at its last command; idle until the next stream",
                    self.arm.name()
                );
            }
            last_commanded = Some(state);
        }
        // Asked to end: the motion ends here, not by the robot counting lost cycles into a
        // communication reflex (`bilbo_arm::exit`).
        // Best effort: a robot that cannot be reached any more cannot be told either.
        if let Some(state) = &last_commanded {
            match end_motion_at_exit(driver, state) {
                Ok(ending) => tracing::info!("{} arm: at exit: {ending:?}", self.arm.name()),
                Err(e) => tracing::warn!(
                    "{} arm: the motion could not be ended at exit: {e}",
                    self.arm.name()
                ),
            }
        }
        Ok(())
    }

    /// The arm's state to the daemon (in the current stream's numbering), a line when it
    /// faults, and the health the heartbeat reports.
    fn publish_state(&mut self, state: &bilbo_arm::ArmState, health: &Health) {
        let (seq, intake) = (self.cycle.seq, &self.cycle.intake);
        let faulted = &mut self.cycle.faulted;
        let now = monotonic_ns();
        let mut out = wire::arm_state(state, self.arm, self.model, self.backend, seq, now);
        // In the current stream's numbering (0: none of it consumed yet): the daemon paces
        // its writes by it.
        out.last_setpoint_seq = intake.stream_seq(out.last_setpoint_seq);
        self.state_out.update_with_copy(out);
        if state.errors.any() && !*faulted {
            *faulted = true;
            tracing::error!(
                "{} arm stopped: {} (violation {:?}); jitter buffer {:?}, fill {}, intake {:?}, \
                 rejoins {:?}",
                self.arm.name(),
                state.errors.names().collect::<Vec<_>>().join(", "),
                state
                    .fault
                    .as_ref()
                    .and_then(|f| f.violation.as_ref())
                    .map(|v| v.to_string()),
                self.jitter.stats(),
                self.jitter.fill(),
                intake.counters(),
                self.rejoin.as_ref().map(Rejoin::stats)
            );
        }
        *faulted &= state.errors.any();
        health
            .state
            .store(if state.errors.any() { 2 } else { 1 }, Ordering::Relaxed);
        health.ticks.fetch_add(1, Ordering::Relaxed);
    }

    /// The last line and the `--record` / `--record-commanded` files.
    fn finish(&self) -> Result<(), ArmProcessError> {
        tracing::info!(
            "{} arm: terminating (intake {:?}; jitter buffer {:?}; rejoins {:?}; setpoints \
             passed over after a reconnect {})",
            self.arm.name(),
            self.cycle.intake.counters(),
            self.jitter.stats(),
            self.rejoin.as_ref().map(Rejoin::stats),
            self.await_hold.passed_over()
        );
        if let Some((path, buf)) = &self.record {
            write_record(path, buf).map_err(|source| ArmProcessError::Record {
                flag: "--record",
                path: path.clone(),
                source,
            })?;
        }
        if let Some((path, buf)) = &self.commanded {
            write_commanded(path, buf).map_err(|source| ArmProcessError::Record {
                flag: "--record-commanded",
                path: path.clone(),
                source,
            })?;
        }
        if let Some((path, buf)) = &self.rejoins {
            write_rejoins(path, buf).map_err(|source| ArmProcessError::Record {
                flag: "--record-commanded",
                path: path.clone(),
                source,
            })?;
        }
        Ok(())
    }
}

/// Writes the `--record-commanded` CSV: what the driver was given, cycle by cycle.
fn write_commanded(path: &std::path::Path, commanded: &[Commanded]) -> std::io::Result<()> {
    use std::io::Write;
    let mut out = std::io::BufWriter::new(std::fs::File::create(path)?);
    writeln!(out, "seq,tick,q1,q2,q3,q4,q5,q6,q7")?;
    for (seq, tick, q) in commanded {
        write!(out, "{seq},{tick}")?;
        for v in q {
            write!(out, ",{v:?}")?;
        }
        writeln!(out)?;
    }
    out.flush()
}

/// Writes the rejoins next to the `--record-commanded` CSV.
fn write_rejoins(path: &std::path::Path, rejoins: &[RejoinRecord]) -> std::io::Result<()> {
    use std::io::Write;
    let mut out = std::io::BufWriter::new(std::fs::File::create(path)?);
    writeln!(out, "seq,tick,missed,window,outcome")?;
    for (seq, tick, missed, window, outcome) in rejoins {
        writeln!(out, "{seq},{tick},{missed},{window},{outcome}")?;
    }
    out.flush()
}

fn write_record(path: &std::path::Path, setpoints: &[JointSetpoint]) -> std::io::Result<()> {
    use std::io::Write;
    let mut out = std::io::BufWriter::new(std::fs::File::create(path)?);
    writeln!(out, "seq,t_ns,plan_id,sample,q1,q2,q3,q4,q5,q6,q7")?;
    for sp in setpoints {
        write!(out, "{},{},{},{}", sp.seq, sp.t_ns, sp.plan_id, sp.sample)?;
        for q in sp.q {
            write!(out, ",{q:?}")?;
        }
        writeln!(out)?;
    }
    out.flush()
}
