//! bilbo-sim-mocap: the simulated-bag mocap source. A surrogate bag (bilbo-surrogate — **not a
//! physics simulation**) held by the two arms, driven by their published joint states, and
//! published as marker frames on `<prefix>/v1/markers` like a NatNet source.
//!
//! One absolute-deadline 1 kHz loop (CLOCK_MONOTONIC): read both arms' state blackboards
//! (opened as soon as the arms have created them), take the episode events, publish the frame
//! due at the mocap rate, send the heartbeat. Everything read is validated; bad input is
//! counted and logged (throttled), never fatal. SIGTERM/SIGINT end the loop: a last `stopping`
//! heartbeat, a summary line, exit 0. Flags, services and exit codes: README.md of this crate.

use std::process::ExitCode;

use bilbo_control_core::{Schedule, wait_for_next_tick};
use bilbo_process::monotonic_ns;
use bilbo_process::{
    HeartbeatSender, LogThrottle, MonotonicClock, PortResult, StackArgs, Termination, create_node,
};
use bilbo_shm_types::open::{self, Blackboard};
use bilbo_shm_types::setpoint::BLACKBOARD_KEY;
use bilbo_shm_types::{
    Arm, ArmState, EpisodeEvent, HealthStatus, MarkerFrame, ProcessKind, ServiceNames, qos,
};
use bilbo_sim_mocap::{
    BagSetup, EventOutcome, FrameClock, FrameOutcome, InitialState, Offer, SimMocap,
};
use clap::{Parser, ValueEnum};
use iceoryx2::node::Node;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::reader::{EntryHandle, Reader};
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::ipc;

/// The bag's initial state (the paper's two).
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum State {
    /// Hanging extended, rim shut.
    Easy,
    /// Bottom crumpled and folded in, rim shut.
    Hard,
}

impl State {
    fn name(self) -> &'static str {
        match self {
            State::Easy => "easy",
            State::Hard => "hard",
        }
    }
}

/// The simulated-bag mocap source: a surrogate bag (not a physics simulation) driven by the
/// arms' published states, published as marker frames.
#[derive(Debug, Parser)]
#[command(version)]
struct Args {
    #[command(flatten)]
    stack: StackArgs,
    /// The bag: one of the paper's bags A, B, C, D, E.
    #[arg(long, default_value = "A")]
    bag: String,
    /// The bag's initial state at the start of every episode.
    #[arg(long, value_enum, default_value = "hard")]
    state: State,
    /// Seed of the bag before any episode; episode N's bag is seeded seed + N.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Frames per second (1–1000), on a fixed capture grid.
    #[arg(long, default_value_t = 120.0)]
    rate_hz: f64,
}

/// The loop's period: the arms' state rate.
const TICK_NS: u64 = 1_000_000;
/// How often (ticks) a missing arm-state blackboard is looked for again.
const RETRY_TICKS: u64 = 50;
/// At most one line per second per repeating complaint.
const LOG_INTERVAL_NS: u64 = 1_000_000_000;

fn main() -> ExitCode {
    bilbo_process::log::init("bilbo-sim-mocap");
    let args = Args::parse();
    match run(&args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            tracing::error!("{e}");
            ExitCode::FAILURE
        }
    }
}

/// One arm's state blackboard, read side (the entry lives as long as its reader and service).
struct ArmBoard {
    _service: Blackboard<ipc::Service>,
    _reader: Reader<ipc::Service, u32>,
    entry: EntryHandle<ipc::Service, u32, ArmState>,
}

fn open_arm(node: &Node<ipc::Service>, names: &ServiceNames, arm: Arm) -> Option<ArmBoard> {
    let service = open::open_arm_state_blackboard(node, names, arm).ok()?;
    let reader = service.reader_builder().create().ok()?;
    let entry = reader.entry::<ArmState>(&BLACKBOARD_KEY).ok()?;
    Some(ArmBoard {
        _service: service,
        _reader: reader,
        entry,
    })
}

/// The process's ports.
struct Ports {
    node: Node<ipc::Service>,
    names: ServiceNames,
    markers: Publisher<ipc::Service, MarkerFrame, ()>,
    events: Subscriber<ipc::Service, EpisodeEvent, ()>,
    heartbeat: HeartbeatSender,
    left: Option<ArmBoard>,
    right: Option<ArmBoard>,
}

impl Ports {
    fn open(args: &Args) -> Result<Ports, SimMocapProcessError> {
        let names = args.stack.names()?;
        let node = create_node(args.stack.domain.as_deref(), "bilbo-sim-mocap")?;
        let marker_service = open::markers(&node, &names)?;
        let markers = open::publisher(&marker_service, &qos::MARKERS)?;
        let events = open::events(&node, &names)?
            .subscriber_builder()
            .create()
            .port("episode events subscriber")?;
        let heartbeat = HeartbeatSender::new(&node, &names, ProcessKind::Mocap)?;
        Ok(Ports {
            node,
            names,
            markers,
            events,
            heartbeat,
            left: None,
            right: None,
        })
    }

    /// Opens the arm-state blackboards that are still missing (bilbo-arm creates them).
    fn connect_arms(&mut self) {
        for arm in Arm::BOTH {
            let slot = match arm {
                Arm::Left => &mut self.left,
                Arm::Right => &mut self.right,
            };
            if slot.is_none() {
                *slot = open_arm(&self.node, &self.names, arm);
                if slot.is_some() {
                    tracing::info!(
                        "{} arm state connected ({})",
                        arm.name(),
                        self.names.arm_state(arm).as_str()
                    );
                }
            }
        }
    }
}

/// Throttled complaints, one per kind.
struct Complaints {
    arm: [LogThrottle; 2],
    frame: LogThrottle,
    send: LogThrottle,
    event: LogThrottle,
}

impl Complaints {
    fn new() -> Self {
        Complaints {
            arm: [
                LogThrottle::new(LOG_INTERVAL_NS),
                LogThrottle::new(LOG_INTERVAL_NS),
            ],
            frame: LogThrottle::new(LOG_INTERVAL_NS),
            send: LogThrottle::new(LOG_INTERVAL_NS),
            event: LogThrottle::new(LOG_INTERVAL_NS),
        }
    }
}

fn describe(offer: &Offer) -> String {
    match offer {
        Offer::Invalid(e) => format!("invalid: {e}"),
        Offer::FromTheFuture { t_ns, now_ns } => format!(
            "stamped {:.3} ms after the reader's clock",
            (*t_ns - *now_ns) as f64 * 1e-6
        ),
        Offer::OutOfOrder { t_ns, newest_t_ns } => format!(
            "stamped {:.3} ms before the newest state taken",
            newest_t_ns.saturating_sub(*t_ns) as f64 * 1e-6
        ),
        Offer::New | Offer::Repeat | Offer::Unset => String::new(),
    }
}

/// Why the simulated mocap source cannot start.
#[derive(Debug, thiserror::Error)]
enum SimMocapProcessError {
    #[error(transparent)]
    Signals(#[from] bilbo_process::SignalError),
    #[error(transparent)]
    Stack(#[from] bilbo_process::StackArgsError),
    #[error(transparent)]
    Node(#[from] bilbo_process::NodeError),
    #[error(transparent)]
    Service(#[from] bilbo_shm_types::open::OpenError),
    #[error(transparent)]
    Port(#[from] bilbo_process::PortError),
    #[error(transparent)]
    Heartbeat(#[from] bilbo_process::HeartbeatError),
    #[error("configuration demonstration.frames: {0}")]
    Frames(#[source] bilbo_demonstration::DemonstrationError),
    #[error(transparent)]
    Bag(#[from] bilbo_sim_mocap::SimMocapError),
    #[error(transparent)]
    Schedule(#[from] bilbo_control_core::ScheduleError),
}

fn run(args: &Args) -> Result<(), SimMocapProcessError> {
    let termination = Termination::register()?;
    let mut source = Source::start(args)?;
    let clock = MonotonicClock;
    let mut schedule = Schedule::new(monotonic_ns(), TICK_NS)?;
    while termination.requested().is_none() {
        let wake = wait_for_next_tick(&clock, &mut schedule);
        if wake.tick % RETRY_TICKS == 0 {
            source.ports.connect_arms();
        }
        source.take_arm_states(monotonic_ns());
        source.take_episode_events();
        let now = monotonic_ns();
        source.publish_frame_due(now);
        source.beat(now);
    }
    let _ = source
        .ports
        .heartbeat
        .send(HealthStatus::Stopping, monotonic_ns());
    source.log_summary();
    Ok(())
}

/// What the loop counts of its own sending and receiving, for the summary.
#[derive(Debug, Default)]
struct Counts {
    sent: u64,
    delivered: u64,
    send_errors: u64,
    receive_errors: u64,
}

/// The source: the simulated bag, its ports, its frame clock, and what it reports.
struct Source {
    sim: SimMocap,
    ports: Ports,
    frame_clock: FrameClock,
    complaints: Complaints,
    counts: Counts,
    last_status: Option<HealthStatus>,
    state: State,
    seed: u64,
}

impl Source {
    /// The bag and the ports, checked before anything is published.
    fn start(args: &Args) -> Result<Source, SimMocapProcessError> {
        let config = args.stack.load_config()?.config;
        let frames = config
            .demonstration
            .frames
            .resolve()
            .map_err(SimMocapProcessError::Frames)?;
        let initial = match args.state {
            State::Easy => InitialState::Easy,
            State::Hard => InitialState::Hard,
        };
        let setup = BagSetup::new(&args.bag, initial, args.seed)?;
        // Checked before any port is opened; started on the loop's grid below.
        FrameClock::new(args.rate_hz, 0)?;
        let sim = SimMocap::new(setup, frames, monotonic_ns())?;
        let ports = Ports::open(args)?;
        tracing::warn!(
            "SIMULATED BAG — bag {} ({} state, seed {}) is a SURROGATE MODEL, NOT A PHYSICS \
             SIMULATION: its markers and every metric computed from them say nothing about real \
             bags. Publishing {} Hz on {}.",
            sim.setup().bag_name(),
            args.state.name(),
            args.seed,
            args.rate_hz,
            ports.names.markers().as_str()
        );
        Ok(Source {
            sim,
            ports,
            frame_clock: FrameClock::new(args.rate_hz, monotonic_ns())?,
            complaints: Complaints::new(),
            counts: Counts::default(),
            last_status: None,
            state: args.state,
            seed: args.seed,
        })
    }

    /// Both arms' newest states drive the bag.
    fn take_arm_states(&mut self, now: u64) {
        let (Some(l), Some(r)) = (&self.ports.left, &self.ports.right) else {
            return;
        };
        let (ls, rs) = (*l.entry.get(), *r.entry.get());
        let intake = self.sim.arm_states(&ls, &rs, now);
        for (arm, offer) in [(Arm::Left, intake.left), (Arm::Right, intake.right)] {
            if offer.is_rejection()
                && let Some(more) = self.complaints.arm[arm.index()].allow(now)
            {
                tracing::warn!(
                    "{} arm state skipped ({}); {more} more skipped since the last report, {} \
                     in all",
                    arm.name(),
                    describe(&offer),
                    self.sim.arm_counts(arm).rejected()
                );
            }
        }
    }

    /// Episode starts: a fresh bag each.
    fn take_episode_events(&mut self) {
        loop {
            let sample = match self.ports.events.receive() {
                Ok(Some(sample)) => sample,
                Ok(None) => return,
                Err(e) => {
                    self.counts.receive_errors += 1;
                    if let Some(more) = self.complaints.event.allow(monotonic_ns()) {
                        tracing::warn!("episode events: {e:?} ({more} more since the last report)");
                    }
                    return;
                }
            };
            match self.sim.episode_event(&sample) {
                EventOutcome::Reset { episode_id, seed } => tracing::info!(
                    "episode {episode_id} started: a fresh bag {} ({} state, seed {seed}) — \
                     simulated, a surrogate",
                    self.sim.setup().bag_name(),
                    self.state.name()
                ),
                EventOutcome::Ignored => {}
                EventOutcome::Invalid(e) => {
                    if let Some(more) = self.complaints.event.allow(monotonic_ns()) {
                        tracing::warn!(
                            "episode event skipped: {e} ({more} more since the last report)"
                        );
                    }
                }
                EventOutcome::ResetFailed(e) => {
                    tracing::error!("episode started but the bag was kept: {e}");
                }
            }
        }
    }

    /// The frame due at `now`, if one is.
    fn publish_frame_due(&mut self, now: u64) {
        let Some(capture_ns) = self.frame_clock.due(now) else {
            return;
        };
        match self.sim.frame(capture_ns) {
            FrameOutcome::Frame(frame) => match self.ports.markers.send_copy(*frame) {
                Ok(reached) => {
                    self.counts.sent += 1;
                    self.counts.delivered += u64::from(reached > 0);
                }
                Err(e) => {
                    self.counts.send_errors += 1;
                    if let Some(more) = self.complaints.send.allow(now) {
                        tracing::warn!(
                            "marker frame not sent: {e:?} ({more} more since the last report)"
                        );
                    }
                }
            },
            FrameOutcome::Empty => {}
            FrameOutcome::Rejected(e) => {
                if let Some(more) = self.complaints.frame.allow(now) {
                    tracing::error!(
                        "marker frame not sent: {e} ({more} more since the last report)"
                    );
                }
            }
        }
    }

    /// The heartbeat, and a line when the health changes.
    fn beat(&mut self, now: u64) {
        let status = self.sim.health(now);
        if self.last_status != Some(status) {
            let age = |arm| {
                self.sim
                    .arm(arm)
                    .age_ns(now)
                    .map_or("no state".to_owned(), |a| {
                        format!("{:.0} ms", a as f64 * 1e-6)
                    })
            };
            match status {
                HealthStatus::Ready => tracing::info!("ready: publishing marker frames"),
                HealthStatus::Degraded => tracing::warn!(
                    "degraded: an arm state is stale (left {}, right {}); the bag is held where \
                     the grippers were last seen",
                    age(Arm::Left),
                    age(Arm::Right)
                ),
                _ => {}
            }
            self.last_status = Some(status);
        }
        if let Err(e) = self.ports.heartbeat.tick(status, now) {
            tracing::warn!("{e}");
        }
    }

    fn log_summary(&self) {
        let sim = &self.sim;
        let k = &self.counts;
        let c = sim.counts();
        let (l, r) = (sim.arm_counts(Arm::Left), sim.arm_counts(Arm::Right));
        let bag = sim.bag_state();
        tracing::info!(
            "stopping: {} frames sent ({} reached a subscriber, {} send errors, {} rejected, {} \
             skipped by a late loop); arm states taken left {} right {}, skipped left {} right \
             {}, arm restarts left {} right {}; {} gripper observations; {} bag resets, {} \
             invalid events, {} receive errors; the simulated bag of episode {} (seed {}) ended \
             after {} fling(s) at openness {:.2}",
            k.sent,
            k.delivered,
            k.send_errors,
            c.frames_rejected,
            self.frame_clock.skipped(),
            l.accepted,
            r.accepted,
            l.rejected(),
            r.rejected(),
            l.restarts,
            r.restarts,
            c.observations,
            c.resets,
            c.events_invalid,
            k.receive_errors,
            sim.episode_id(),
            self.seed,
            bag.flings,
            bag.openness
        );
    }
}
