//! Why the daemon could not start or run, and why it refuses an operator's command: typed,
//! with the cause kept (`#[source]`) until it is printed.

use bilbo_control_core::{Rejection, ScheduleError, StatsError, StopReason, StreamerError};
use bilbo_episode::EpisodeError;
use bilbo_shm_types::WireError;
use bilbo_shm_types::open::OpenError;
use iceoryx2::port::reader::{EntryHandleError, ReaderCreateError};
use iceoryx2::port::writer::{EntryHandleMutError, WriterCreateError};

/// The daemon cannot start or has to stop.
#[derive(Debug, thiserror::Error)]
pub enum ControlError {
    /// The signal handlers.
    #[error(transparent)]
    Signals(#[from] bilbo_process::SignalError),
    /// The stack flags or the configuration they load.
    #[error(transparent)]
    Stack(#[from] bilbo_process::StackArgsError),
    /// `--sim-state` names no state.
    #[error("--sim-state {given:?}: expected easy or hard")]
    SimState {
        /// What was given.
        given: String,
    },
    /// The iceoryx2 node.
    #[error(transparent)]
    Node(#[from] bilbo_process::NodeError),
    /// A service could not be opened or created.
    #[error(transparent)]
    Service(#[from] OpenError),
    /// A port (publisher, subscriber, server, client, writer) of an open service.
    #[error(transparent)]
    Port(#[from] bilbo_process::PortError),
    /// The status blackboard is held by someone else.
    #[error(
        "{0} (still held open by a reader of a previous daemon, or another bilbo-control runs \
         on this prefix)"
    )]
    StatusBoard(#[source] BoardError),
    /// A configuration value the daemon cannot run with.
    #[error("{key}: {reason}")]
    Config {
        /// The key.
        key: &'static str,
        /// Why.
        reason: String,
    },
    /// The heartbeat or the peers' watch.
    #[error("heartbeats: {0}")]
    Heartbeat(#[from] bilbo_process::HeartbeatError),
    /// An arm thread could not be spawned.
    #[error("cannot spawn the {arm} arm thread: {source}")]
    Spawn {
        /// Which arm.
        arm: &'static str,
        /// The OS's error.
        #[source]
        source: std::io::Error,
    },
    /// An arm thread ended while the daemon ran.
    #[error("{arm} arm thread: {end}")]
    ArmThread {
        /// Which arm.
        arm: &'static str,
        /// How it ended.
        #[source]
        end: ThreadEndCause,
    },
}

/// How an arm thread ended while the daemon ran.
#[derive(Debug, thiserror::Error)]
pub enum ThreadEndCause {
    /// It returned without an error (it should not while the daemon runs).
    #[error("ended")]
    Ended,
    /// It could not start its loop.
    #[error(transparent)]
    Failed(#[from] ArmThreadError),
    /// It panicked.
    #[error("panicked")]
    Panicked,
}

/// A blackboard (an arm's setpoint or state, the status) could not be opened or attached to.
#[derive(Debug, thiserror::Error)]
pub enum BoardError {
    /// Its service.
    #[error(transparent)]
    Open(#[from] OpenError),
    /// Its writer port (one writer per blackboard).
    #[error("{board} writer: {source}")]
    Writer {
        /// Which blackboard.
        board: &'static str,
        /// iceoryx2's error.
        #[source]
        source: WriterCreateError,
    },
    /// The writer's entry.
    #[error("{board} entry: {source}")]
    WriterEntry {
        /// Which blackboard.
        board: &'static str,
        /// iceoryx2's error.
        #[source]
        source: EntryHandleMutError,
    },
    /// Its reader port.
    #[error("{board} reader: {source}")]
    Reader {
        /// Which blackboard.
        board: &'static str,
        /// iceoryx2's error.
        #[source]
        source: ReaderCreateError,
    },
    /// The reader's entry.
    #[error("{board} entry: {source}")]
    ReaderEntry {
        /// Which blackboard.
        board: &'static str,
        /// iceoryx2's error.
        #[source]
        source: EntryHandleError,
    },
}

/// An arm thread cannot start its 1 kHz loop.
#[derive(Debug, thiserror::Error)]
pub enum ArmThreadError {
    /// The thread's iceoryx2 node.
    #[error(transparent)]
    Node(#[from] bilbo_process::NodeError),
    /// The setpoint blackboard stays held by another writer.
    #[error(
        "{arm} setpoint blackboard: {source} (a previous daemon's service is still held open — \
         is another bilbo-control running on this prefix?)"
    )]
    SetpointBoard {
        /// Which arm.
        arm: &'static str,
        /// The last attempt's error.
        #[source]
        source: BoardError,
    },
    /// The arm's state blackboard does not appear.
    #[error("{arm} arm state: {source} (is its bilbo-arm running?)")]
    StateBoard {
        /// Which arm.
        arm: &'static str,
        /// The last attempt's error.
        #[source]
        source: BoardError,
    },
    /// No valid state arrived in time.
    #[error("{arm} arm: no valid state from its bilbo-arm within {wait_ms} ms")]
    NoState {
        /// Which arm.
        arm: &'static str,
        /// How long it waited.
        wait_ms: u64,
    },
    /// The arm's commanded position kept moving.
    #[error(
        "{arm} arm: its commanded position did not stand still within {wait_ms} ms (the arm \
         still moves on a previous stream)"
    )]
    NotStill {
        /// Which arm.
        arm: &'static str,
        /// How long it waited.
        wait_ms: u64,
    },
    /// The arm is another robot model than configured.
    #[error(
        "{arm} arm: the arm reports robot model code {reported} but the configuration says \
         {configured} — refusing to drive it with the wrong limits"
    )]
    WrongModel {
        /// Which arm.
        arm: &'static str,
        /// The code in its state.
        reported: u8,
        /// The configured model.
        configured: &'static str,
    },
    /// The streamer refuses the limits or the start position.
    #[error("{arm} arm: {source}")]
    Streamer {
        /// Which arm.
        arm: &'static str,
        /// Why (boxed: it carries the joint, the value and the limit).
        #[source]
        source: Box<StreamerError>,
    },
    /// The loop statistics refuse the period or budget.
    #[error(transparent)]
    Stats(#[from] StatsError),
    /// The thread cannot join the shared grid.
    #[error(transparent)]
    Schedule(#[from] ScheduleError),
}

/// A trajectory is not started.
#[derive(Debug, Clone, thiserror::Error)]
pub enum ExecuteRefusal {
    /// A fault is latched.
    #[error(
        "refused: a fault is latched ({}); it clears once its cause is gone and the arms have \
         held for 1 s",
        crate::events::reason_text(.0)
    )]
    Latched(StopReason),
    /// Both arms are being stopped.
    #[error("refused: a stop is in progress")]
    StopInProgress,
    /// An arm is not holding.
    #[error("refused: the {arm} arm is {mode} (not holding)")]
    NotHolding {
        /// Which arm.
        arm: &'static str,
        /// Its loop mode.
        mode: &'static str,
    },
    /// An arm's newest state has it not following the hold ([`crate::rehold::not_following`]).
    #[error("refused: the {arm} arm does not follow the daemon's hold: it is {why}")]
    NotFollowing {
        /// Which arm.
        arm: &'static str,
        /// Why ([`crate::rehold::NotFollowing::text`]).
        why: &'static str,
    },
    /// Nothing to execute.
    #[error("refused: no trajectory has been received")]
    NoTrajectory,
    /// A half was planned for another robot model.
    #[error(
        "plan {plan_id} rejected: its {arm} half was planned for a {found} but the {arm} arm is \
         a {want}"
    )]
    WrongModel {
        /// The plan.
        plan_id: u64,
        /// Which arm.
        arm: &'static str,
        /// The model it was planned for.
        found: &'static str,
        /// The arm's model.
        want: &'static str,
    },
    /// An arm thread has not published its commanded state yet.
    #[error("the {arm} arm has no commanded state yet")]
    NoCommandedState {
        /// Which arm.
        arm: &'static str,
    },
    /// The acceptance gate refused the trajectory (joint, sample, quantity, value and limit
    /// are in the rejection).
    #[error("plan {plan_id} rejected before any setpoint was sent: {rejection}")]
    Rejected {
        /// The plan.
        plan_id: u64,
        /// Why.
        #[source]
        rejection: Rejection,
    },
    /// The planner announced a plan whose trajectory is not on the service.
    #[error("plan {plan_id} was announced but its trajectory did not arrive")]
    NotArrived {
        /// The plan.
        plan_id: u64,
    },
    /// An arm thread's command queue was full, so one arm might have started alone.
    #[error("an arm thread's command queue was full: both arms stop")]
    QueueFull,
}

/// An operator's command is refused; printed only into its reply.
#[derive(Debug, thiserror::Error)]
pub enum CommandRefusal {
    /// The command does not decode.
    #[error("invalid command: {0}")]
    Invalid(#[source] WireError),
    /// A trajectory of the operator's own while an episode runs.
    #[error("refused: an episode is running")]
    EpisodeRunning,
    /// The trajectory is not started.
    #[error(transparent)]
    Execute(#[from] ExecuteRefusal),
    /// The episode is not started.
    #[error(transparent)]
    Start(#[from] StartRefusal),
}

/// An episode is not started.
#[derive(Debug, thiserror::Error)]
pub enum StartRefusal {
    /// One runs.
    #[error("refused: an episode is already running")]
    AlreadyRunning,
    /// A fault is latched.
    #[error("refused: a fault is latched ({})", crate::events::reason_text(.0))]
    Latched(StopReason),
    /// An arm is not holding.
    #[error("refused: the {arm} arm is {mode}")]
    NotHolding {
        /// Which arm.
        arm: &'static str,
        /// Its loop mode.
        mode: &'static str,
    },
    /// The command names no configured bag.
    #[error("refused: unknown bag {bag:?}; known: {known}")]
    UnknownBag {
        /// The name asked for.
        bag: String,
        /// The configured ones.
        known: String,
    },
    /// A code in the command is invalid.
    #[error(transparent)]
    Command(#[from] WireError),
    /// The stack's perception measures another bag.
    #[error(
        "refused: this stack's perception measures bag {measured}, not {bag}; restart it for \
         bag {bag} (`bilboctl down`, `bilboctl up --bag {bag}`)"
    )]
    OtherBag {
        /// The stack's bag.
        measured: String,
        /// The one asked for.
        bag: String,
    },
    /// The simulated bag starts in the other state.
    #[error(
        "refused: the simulated bag starts every episode in the {simulated} state, not \
         {state}; restart the stack with `--state {state}`"
    )]
    OtherState {
        /// The stack's state.
        simulated: &'static str,
        /// The one asked for.
        state: &'static str,
    },
    /// The episode logic refuses its settings or the bag's range.
    #[error("refused: {0}")]
    Episode(#[from] EpisodeError),
    /// The planner's or perception's service is missing.
    #[error("refused: the planner or perception services could not be opened")]
    NoServices,
    /// The recording cannot be written.
    #[error(
        "refused: the recording {path} cannot be written: {reason} (nothing is lost: no \
         episode runs unrecorded)"
    )]
    Recording {
        /// The file.
        path: String,
        /// Why.
        reason: String,
    },
}
