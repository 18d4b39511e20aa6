//! The pure core of the bilbo 1 kHz control daemon.
//!
//! Everything the real-time threads and the supervisor of `bilbo-control` decide, without IPC,
//! threads or a clock inside (time is a parameter; a [`clock::Clock`] is injected), so every
//! behaviour is tested deterministically with [`clock::SimClock`]:
//!
//! - [`acceptance`]: the gate a bimanual trajectory passes before it is streamed.
//! - [`stop`]: the synchronised jerk-limited stop of both arms, verified before it is used.
//! - [`streamer`]: the per-arm 1 kHz state machine; every setpoint passes the FCI check before it
//!   is emitted.
//! - [`schedule`]: absolute deadlines, overruns skipped and counted.
//! - [`pacing`]: how many setpoints an arm thread writes per tick so that each robot is fed at
//!   its own clock.
//! - [`stats`]: preallocated latency histograms and their snapshot for the status service.
//! - [`supervisor`]: when to stop (stale arm state, arm errors, lost heartbeats, signals).
//!
//! The safety invariant (`docs/architecture.md`, "Invariants") rests on one rule kept everywhere
//! here: a setpoint leaves the core only after the arm's [`bilbo_trajectory::FciChecker`] has
//! accepted it, and a stop is used only after all its samples have passed a copy of that checker.

pub mod acceptance;
pub mod arm;
pub mod clock;
pub mod commanded;
pub mod pacing;
pub mod schedule;
pub mod stats;
pub mod stop;
pub mod streamer;
pub mod supervisor;

pub use acceptance::{AcceptedPlan, Rejection, accept_trajectory, verify_bimanual};
pub use arm::ArmSide;
pub use clock::{Clock, SimClock};
pub use commanded::CommandedState;
pub use pacing::{Due, Pacer, Pacing};
pub use schedule::{Schedule, ScheduleError, Wake, wait_for_next_tick};
pub use stats::{HistogramSummary, LoopStats, LoopStatsSnapshot, StatsError};
pub use stop::{
    RUNGS, RungFailure, StopDynamics, StopError, StopPlan, StopPlanner, StopRung,
    common_stop_duration, ticks, worst_case_stop_duration,
};
pub use streamer::{
    ArmStreamer, CheckedSetpoint, Mode, StopCause, StopSettings, StreamerCounters, StreamerError,
    TickOutput,
};
pub use supervisor::{
    FAULT_CLEAR_NS, Freshness, Release, Staleness, StopReason, Supervisor, SupervisorBounds,
    SupervisorInputs, TerminationSignal, check,
};
