//! What the episode logic answers after each observation — the next action with its reason, or
//! the end with its outcome — and the record kept of every decision.

use serde::Serialize;

use crate::error::ObservationError;
use crate::mode::Stage;
use crate::observation::{Observation, Verdicts};

/// A motion the supervisor is asked to plan and execute.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Action {
    /// The dynamic primitive, from its start pose (the supervisor moves the arms there first).
    Fling,
    /// A quasi-static refinement move: change the gripper distance along the world x axis by
    /// `delta_m` (signed; each gripper moves half of it), orientation kept.
    Refine {
        /// Signed change of the gripper distance (m).
        delta_m: f64,
    },
}

/// Which side of the gripper-distance range a step ran into.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum RangeEnd {
    /// The smallest allowed distance (grippers would collide or crush the rim).
    Min,
    /// The largest allowed distance (the bag would tear).
    Max,
}

/// Why an action was chosen.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Reason {
    /// Fling: the bag is not open (the record's verdicts say which metric is short).
    NotOpen,
    /// Refinement: E < 1 − tol, the opening is stretched along x: the grippers move closer.
    ElongatedAlongX,
    /// Refinement: E > 1 + tol, stretched along y: the grippers move apart.
    ElongatedAlongY,
    /// Refine-only: the step the elongation asks for would pass `end` of the range, so the step
    /// goes the other way (paper §V-C: the robots keep adjusting instead of stopping).
    SteppedBackFromLimit {
        /// The end the wanted step would have passed.
        end: RangeEnd,
    },
    /// The previous refinement step took the bag out of the open state: undo it exactly. The
    /// refinement ends after this action.
    Reversal,
}

/// Why an episode ended.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Outcome {
    /// The mode's goal was reached: dynamic-only and refine-only — the bag is open; BILBO — open
    /// and round (|1 − E| ≤ tol).
    Succeeded,
    /// The action budget is spent without the goal (BILBO's usual end when the bag stays open
    /// but never becomes round enough: the paper's strict tolerance is meant to use up the
    /// budget on the best reachable roundness).
    BudgetSpent,
    /// BILBO: a refinement step closed the bag, it was reversed, and the refinement (so the
    /// episode) ended after the reversal (paper §V-A).
    RefinementEndedByReversal,
    /// The next refinement step would leave the gripper-distance range (BILBO), or both
    /// directions would (refine-only with a range narrower than two steps).
    DistanceLimitReached,
    /// Refine-only: the opening is round, so the refinement has no direction left, but the bag
    /// is not open (the paper's point: refinement alone does not uncrumple a bag).
    RoundButNotOpen,
    /// A refinement was due but perception could not compute the elongation, so there is no
    /// direction to move in.
    ElongationUndefined,
    /// The observation was unusable (NaN, negative metric, grippers outside the range).
    InvalidObservation(ObservationError),
}

impl Outcome {
    /// Whether the mode's goal was reached.
    pub fn succeeded(&self) -> bool {
        matches!(self, Outcome::Succeeded)
    }

    /// A stable name for events and JSON.
    pub fn name(&self) -> &'static str {
        match self {
            Outcome::Succeeded => "succeeded",
            Outcome::BudgetSpent => "budget_spent",
            Outcome::RefinementEndedByReversal => "refinement_ended_by_reversal",
            Outcome::DistanceLimitReached => "distance_limit_reached",
            Outcome::RoundButNotOpen => "round_but_not_open",
            Outcome::ElongationUndefined => "elongation_undefined",
            Outcome::InvalidObservation(_) => "invalid_observation",
        }
    }
}

impl std::fmt::Display for Outcome {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Outcome::Succeeded => f.write_str("succeeded: the targets are reached"),
            Outcome::BudgetSpent => f.write_str("the action budget is spent"),
            Outcome::RefinementEndedByReversal => {
                f.write_str("a step closed the bag; it was reversed and the refinement ended")
            }
            Outcome::DistanceLimitReached => {
                f.write_str("the next step would leave the gripper-distance range")
            }
            Outcome::RoundButNotOpen => f.write_str("the opening is round but the bag is not open"),
            Outcome::ElongationUndefined => {
                f.write_str("the elongation is undefined: no direction to refine in")
            }
            Outcome::InvalidObservation(e) => write!(f, "invalid observation: {e}"),
        }
    }
}

/// The answer to one observation.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Step {
    /// Execute `action`, then observe the settled bag again and call
    /// [`crate::Episode::decide`].
    Act {
        /// What to do.
        action: Action,
        /// Why.
        reason: Reason,
    },
    /// The episode is over.
    Done(Outcome),
}

/// One decision with everything that caused it: what [`crate::Episode::decisions`] keeps for the
/// recording and the report.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DecisionRecord {
    /// 0-based number of the decision in the episode.
    pub index: u32,
    /// The stage the decision was taken in (a BILBO episode that finds the bag open moves to the
    /// refinement stage within the same decision).
    pub stage: Stage,
    /// Actions executed before this decision.
    pub actions_before: u32,
    /// The observation decided on.
    pub observation: Observation,
    /// How it compared with the targets (None when the observation was invalid).
    pub verdicts: Option<Verdicts>,
    /// The decision.
    pub step: Step,
    /// For a refinement action: the gripper distance it commands (observed distance + delta).
    pub target_distance_m: Option<f64>,
}

fn metric(f: &mut std::fmt::Formatter<'_>, name: &str, v: Option<f64>) -> std::fmt::Result {
    match v {
        Some(v) => write!(f, "{name} {v:.3}"),
        None => write!(f, "{name} undefined"),
    }
}

impl std::fmt::Display for DecisionRecord {
    /// One line for the event stream: `#3 refinement: refine -0.010 m (elongated along x);
    /// area 0.71, volume 0.80, E 0.62, d 0.340 m`.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "#{} {}: ", self.index, self.stage)?;
        match &self.step {
            Step::Act { action, reason } => {
                match action {
                    Action::Fling => f.write_str("fling")?,
                    Action::Refine { delta_m } => write!(f, "refine {delta_m:+.4} m")?,
                }
                let why = match reason {
                    Reason::NotOpen => "not open",
                    Reason::ElongatedAlongX => "elongated along x",
                    Reason::ElongatedAlongY => "elongated along y",
                    Reason::SteppedBackFromLimit { end: RangeEnd::Min } => {
                        "stepped back from the minimum distance"
                    }
                    Reason::SteppedBackFromLimit { end: RangeEnd::Max } => {
                        "stepped back from the maximum distance"
                    }
                    Reason::Reversal => "reversal: the step closed the bag",
                };
                write!(f, " ({why})")?;
            }
            Step::Done(outcome) => write!(f, "done, {outcome}")?,
        }
        f.write_str("; ")?;
        metric(f, "area", self.observation.area_ratio)?;
        f.write_str(", ")?;
        metric(f, "volume", self.observation.volume_ratio)?;
        f.write_str(", ")?;
        metric(f, "E", self.observation.elongation)?;
        write!(f, ", d {:.4} m", self.observation.gripper_distance_m)
    }
}
