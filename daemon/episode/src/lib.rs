//! The decision logic of one BILBO episode, driven by the control daemon's supervisor.
//!
//! The paper's three schemes ([`Mode`]): dynamic-only repeats the fling until the bag is open;
//! refine-only makes quasi-static refinement steps alone; BILBO flings until open, then refines
//! the gripper distance until the opening is round. The supervisor calls [`Episode::decide`]
//! with the settled [`Observation`] before the first action and after every action, executes the
//! [`Action`] it gets back, and stops at [`Step::Done`]. Every decision is kept as a
//! [`DecisionRecord`] with the metrics and [`Verdicts`] that caused it.
//!
//! The rules, their order and the handling of undefined metrics are documented in [`episode`]
//! and [`observation`]. [`MarkerWatch`] bounds the age of the newest marker frame while the
//! supervisor measures. Pure: no IPC, no threads, no clock — the settle time, frame count and
//! timeouts in [`EpisodeSettings`] are for the supervisor, which owns time.

pub mod decision;
pub mod engine;
pub mod episode;
pub mod error;
pub mod marker_watch;
pub mod mode;
pub mod observation;
pub mod settings;

pub use decision::{Action, DecisionRecord, Outcome, RangeEnd, Reason, Step};
pub use engine::{
    EndKind, Ending, EngineCommand, EngineEvent, EnginePhase, EngineTiming, EpisodeEngine, Notice,
    PlanOrder, SettledMetrics,
};
pub use episode::Episode;
pub use error::{EpisodeError, ObservationError};
pub use marker_watch::{MarkerWatch, QuietMocap};
pub use mode::{Mode, Stage};
pub use observation::{ElongationCheck, Observation, TargetCheck, Verdicts};
pub use settings::EpisodeSettings;
