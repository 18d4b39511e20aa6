//! Why the daemon could not start or run, and why it refuses an operator's command: typed,
//! with the cause kept (`#[source]`) until it is printed.

use bilbo_control_core::{Rejection, StopReason};
use bilbo_episode::EpisodeError;
use bilbo_shm_types::WireError;

/// The daemon cannot start or has to stop.
#[derive(Debug, thiserror::Error)]
pub enum ControlError {
    /// The command line, the configuration file or the signal handlers.
    #[error("{what}: {reason}")]
    Setup {
        /// What was being set up.
        what: &'static str,
        /// Why it failed.
        reason: String,
    },
    /// The iceoryx2 node.
    #[error(transparent)]
    Node(#[from] bilbo_process::NodeError),
    /// A service could not be opened or created.
    #[error(transparent)]
    Service(#[from] bilbo_shm_types::open::OpenError),
    /// A port (publisher, subscriber, server, client, writer) of an open service.
    #[error("{what}: {reason}")]
    Port {
        /// Which port.
        what: &'static str,
        /// iceoryx2's error.
        reason: String,
    },
    /// The status blackboard is held by someone else.
    #[error(
        "status blackboard: {reason} (still held open by a reader of a previous daemon, or \
         another bilbo-control runs on this prefix)"
    )]
    StatusBoard {
        /// The last attempt's error.
        reason: String,
    },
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
    Heartbeat(String),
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
    #[error("{arm} arm thread: {reason}")]
    ArmThread {
        /// Which arm.
        arm: &'static str,
        /// Its error, "ended" or "panicked".
        reason: String,
    },
}

/// A trajectory is not started.
#[derive(Debug, Clone, thiserror::Error)]
pub enum ExecuteRefusal {
    /// A fault is latched.
    #[error(
        "refused: a fault is latched ({0}); it clears once its cause is gone and the arms have \
         held for 1 s"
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
    /// An arm thread's command queue was full, so one arm might have started alone.
    #[error("an arm thread's command queue was full: both arms stop")]
    QueueFull,
}

/// An episode is not started.
#[derive(Debug, thiserror::Error)]
pub enum StartRefusal {
    /// One runs.
    #[error("refused: an episode is already running")]
    AlreadyRunning,
    /// A fault is latched.
    #[error("refused: a fault is latched ({0})")]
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
