//! The episode logic's decisions and the episode's outcome, as the supervisor records them on
//! `/episode/events` (inside an [`crate::records::EpisodeEventRecord`]).
//!
//! Plain structs, not bilbo-episode's types: the recording must stay readable when the episode
//! library changes, and the supervisor maps its decision into this in one place.

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// The settled measurement a decision was made on (issue 6: "every decision is recorded with
/// the metrics that caused it"). `None` = undefined (perception could not compute it).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize, JsonSchema)]
pub struct Observation {
    /// Alpha-shape area / the demonstration's.
    pub area_ratio: Option<f64>,
    /// Volume / the demonstration's.
    pub volume_ratio: Option<f64>,
    /// Directed elongation E (round = 1).
    pub elongation: Option<f64>,
    /// Distance of the two grippers along robot x (m).
    pub gripper_distance_m: Option<f64>,
}

impl Observation {
    /// |1 − E|, the paper's ΔElongation.
    pub fn delta_elongation(&self) -> Option<f64> {
        self.elongation.map(|e| (1.0 - e).abs())
    }
}

/// One decision of the episode logic.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct Decision {
    /// When it was made (CLOCK_MONOTONIC, ns).
    pub t_ns: u64,
    /// The episode.
    pub episode_id: u64,
    /// Actions done before this decision (0: the decision on the initial state).
    pub actions_done: u32,
    /// The stage it was made in: `dynamic` or `refinement` (EpisodeStage names).
    pub stage: String,
    /// What was decided, e.g. `fling`, `refine`, `reverse`, `step_back`, `stop`.
    pub action: String,
    /// For a refinement move: the signed change of the gripper distance (m).
    pub delta_m: Option<f64>,
    /// Why, in words (e.g. "area 0.41 < 0.60: fling again").
    pub reason: String,
    /// The observation that caused it.
    pub observation: Observation,
}

/// How an episode ended (EpisodePhase names).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum OutcomeResult {
    /// Reached its targets.
    Succeeded,
    /// Spent its actions without reaching them.
    Failed,
    /// Aborted by the operator or a fault.
    Aborted,
}

impl OutcomeResult {
    /// The stable name (`succeeded`, `failed`, `aborted`).
    pub fn name(self) -> &'static str {
        match self {
            OutcomeResult::Succeeded => "succeeded",
            OutcomeResult::Failed => "failed",
            OutcomeResult::Aborted => "aborted",
        }
    }
}

/// The end of an episode.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct Outcome {
    /// When it ended (CLOCK_MONOTONIC, ns).
    pub t_ns: u64,
    /// The episode.
    pub episode_id: u64,
    /// Succeeded, failed or aborted.
    pub result: OutcomeResult,
    /// Why, in words (the logic's outcome, or the abort reason).
    pub reason: String,
    /// Actions done in all.
    pub actions: u32,
    /// The last settled observation, if there was one.
    pub final_observation: Option<Observation>,
}
