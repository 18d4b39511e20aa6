//! One BILBO episode, without I/O: its decision logic and its whole sequence.
//!
//! The paper's three schemes ([`Mode`]): dynamic-only repeats the fling until the bag is open;
//! refine-only makes quasi-static refinement steps alone; BILBO flings until open, then refines
//! the gripper distance until the opening is round. [`Episode::decide`] takes the settled
//! [`Observation`] before the first action and after every action and answers the next
//! [`Action`] or [`Step::Done`]; every decision is kept as a [`DecisionRecord`] with the
//! metrics and [`Verdicts`] that caused it. The rules, their order and the handling of
//! undefined metrics are documented in [`episode`] and [`observation`].
//!
//! [`EpisodeEngine`] is the whole sequence around the decisions — settle, measure, decide,
//! plan, move, with every retry and deadline — as a state machine fed events and answering
//! commands, with time as a parameter. The control daemon adapts it to shared memory and real
//! time, the experiment runner to a simulated stack, so both run one sequence.
//! [`MarkerWatch`] bounds the age of the newest marker frame while an episode measures. Pure:
//! no IPC, no threads, no clock.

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
