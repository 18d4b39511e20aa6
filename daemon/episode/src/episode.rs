//! One episode's state machine: fed the settled observation before the first action and after
//! every action, it answers the next action or the end.
//!
//! **Dynamic stage** (dynamic-only, and BILBO until the bag is open): open ⇔ area ratio ≥ target
//! and volume ratio ≥ target. Not open → fling (if the budget allows). Open → dynamic-only ends
//! [`Outcome::Succeeded`]; BILBO moves to the refinement stage and decides a refinement on the
//! same observation.
//!
//! **Refinement stage** (refine-only from the start, BILBO once open), in this order:
//! 1. The previous action was a reversal → [`Outcome::RefinementEndedByReversal`].
//! 2. Refine-only and open → [`Outcome::Succeeded`] (the §V-C run stops at the targets).
//! 3. The gripper distance is outside the range by more than `distance_tolerance_m` →
//!    [`Outcome::InvalidObservation`]: the arms are not where the refinement left them.
//! 4. The previous action was a refinement step, the bag was open before it and is not now →
//!    reverse it: `delta = −previous delta`, exactly (if the budget allows; the reversal is an
//!    action and counts). Only a step that *closes an open bag* is reversed; in refine-only the
//!    bag is never open before a step (the run ends when it is), so refine-only never reverses.
//! 5. E undefined → [`Outcome::ElongationUndefined`].
//! 6. |1 − E| ≤ tol → open: [`Outcome::Succeeded`]; not open: [`Outcome::RoundButNotOpen`].
//! 7. Budget spent → [`Outcome::BudgetSpent`].
//! 8. E < 1 → `delta = −step_m`, E > 1 → `delta = +step_m`. If `d + delta` leaves the range
//!    `[min, max]` by at most `distance_tolerance_m`, the step is shortened to end on the edge;
//!    by more: BILBO ends with [`Outcome::DistanceLimitReached`] (it "prevents motion outside the
//!    range"), refine-only steps the other way instead (same shortening rule) and ends only when
//!    that does not fit either.
//!
//! The budget is checked before every action: the episode never asks for more than the mode's
//! budget. After the end, [`Episode::decide`] keeps answering the same outcome and records
//! nothing more.

use crate::decision::{Action, DecisionRecord, Outcome, RangeEnd, Reason, Step};
use crate::error::{EpisodeError, ObservationError};
use crate::mode::{Mode, Stage};
use crate::observation::{ElongationCheck, Observation, Verdicts};
use crate::settings::EpisodeSettings;

/// What the previous action was, as far as the next decision cares.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Previous {
    /// No action yet.
    Nothing,
    /// A fling.
    Fling,
    /// A refinement step (not a reversal) of `delta_m`, taken when the bag was `open_before`.
    Step { delta_m: f64, open_before: bool },
    /// A reversal.
    Reversal,
}

/// The decision logic of one episode. Pure: it keeps no clock and does no I/O; the supervisor
/// executes the actions and measures.
#[derive(Debug, Clone)]
pub struct Episode {
    mode: Mode,
    settings: EpisodeSettings,
    range: (f64, f64),
    budget: u32,
    stage: Stage,
    actions_done: u32,
    previous: Previous,
    outcome: Option<Outcome>,
    decisions: Vec<DecisionRecord>,
}

impl Episode {
    /// An episode of `mode` with `settings`, refining the gripper distance within
    /// `distance_range_m = (min, max)` (from the bag profile).
    ///
    /// # Errors
    /// [`EpisodeError::InvalidSetting`] from [`EpisodeSettings::validate`];
    /// [`EpisodeError::InvalidDistanceRange`] when the range is not finite, not ordered, or
    /// narrower than one step.
    pub fn new(
        mode: Mode,
        settings: &EpisodeSettings,
        distance_range_m: (f64, f64),
    ) -> Result<Self, EpisodeError> {
        settings.validate()?;
        let (min_m, max_m) = distance_range_m;
        let bad = |reason| EpisodeError::InvalidDistanceRange {
            min_m,
            max_m,
            reason,
        };
        if !(min_m.is_finite() && max_m.is_finite()) {
            return Err(bad("both ends must be finite"));
        }
        if min_m < 0.0 {
            return Err(bad("the minimum must not be negative"));
        }
        if min_m >= max_m {
            return Err(bad("the minimum must be below the maximum"));
        }
        if max_m - min_m < settings.step_m {
            return Err(bad(
                "the range must be at least one refinement step (step_m) wide",
            ));
        }
        Ok(Episode {
            mode,
            budget: mode.budget(settings),
            settings: settings.clone(),
            range: distance_range_m,
            stage: mode.first_stage(),
            actions_done: 0,
            previous: Previous::Nothing,
            outcome: None,
            decisions: Vec::new(),
        })
    }

    /// The mode.
    pub fn mode(&self) -> Mode {
        self.mode
    }

    /// The settings it runs with.
    pub fn settings(&self) -> &EpisodeSettings {
        &self.settings
    }

    /// The gripper-distance range (m).
    pub fn distance_range_m(&self) -> (f64, f64) {
        self.range
    }

    /// The mode's action budget.
    pub fn budget(&self) -> u32 {
        self.budget
    }

    /// The current stage.
    pub fn stage(&self) -> Stage {
        self.stage
    }

    /// Actions asked for so far (each [`Step::Act`] counts once, reversals included).
    pub fn actions_done(&self) -> u32 {
        self.actions_done
    }

    /// The outcome, once the episode has ended.
    pub fn outcome(&self) -> Option<&Outcome> {
        self.outcome.as_ref()
    }

    /// Every decision so far, with the observation and verdicts that caused it.
    pub fn decisions(&self) -> &[DecisionRecord] {
        &self.decisions
    }

    /// Decides on the settled observation taken before the first action or after the last one
    /// (see the module docs for the rules). Every call before the end records one
    /// [`DecisionRecord`].
    pub fn decide(&mut self, obs: &Observation) -> Step {
        if let Some(outcome) = &self.outcome {
            return Step::Done(outcome.clone());
        }
        let (step, verdicts, target) = match obs.validate() {
            Err(e) => (Step::Done(Outcome::InvalidObservation(e)), None, None),
            Ok(()) => {
                let v = Verdicts::of(obs, &self.settings);
                let (step, target) = self.decide_valid(obs, &v);
                (step, Some(v), target)
            }
        };
        self.decisions.push(DecisionRecord {
            index: self.decisions.len() as u32,
            // After the decision: the one that moves BILBO to refinement is a refinement one.
            stage: self.stage,
            actions_before: self.actions_done,
            observation: *obs,
            verdicts,
            step: step.clone(),
            target_distance_m: target,
        });
        match &step {
            Step::Act { action, reason } => {
                self.actions_done += 1;
                self.previous = match (action, reason) {
                    (Action::Fling, _) => Previous::Fling,
                    (Action::Refine { .. }, Reason::Reversal) => Previous::Reversal,
                    (Action::Refine { delta_m }, _) => Previous::Step {
                        delta_m: *delta_m,
                        open_before: verdicts.is_some_and(|v| v.open),
                    },
                };
            }
            Step::Done(outcome) => self.outcome = Some(outcome.clone()),
        }
        step
    }

    fn budget_left(&self) -> bool {
        self.actions_done < self.budget
    }

    fn decide_valid(&mut self, obs: &Observation, v: &Verdicts) -> (Step, Option<f64>) {
        if self.stage == Stage::Dynamic {
            if !v.open {
                return if self.budget_left() {
                    (act(Action::Fling, Reason::NotOpen), None)
                } else {
                    (Step::Done(Outcome::BudgetSpent), None)
                };
            }
            match self.mode {
                Mode::Bilbo => self.stage = Stage::Refinement,
                Mode::DynamicOnly | Mode::RefineOnly => {
                    return (Step::Done(Outcome::Succeeded), None);
                }
            }
        }
        self.decide_refinement(obs, v)
    }

    fn decide_refinement(&self, obs: &Observation, v: &Verdicts) -> (Step, Option<f64>) {
        let d = obs.gripper_distance_m;
        if self.previous == Previous::Reversal {
            return (Step::Done(Outcome::RefinementEndedByReversal), None);
        }
        if self.mode == Mode::RefineOnly && v.open {
            return (Step::Done(Outcome::Succeeded), None);
        }
        let (min, max) = self.range;
        let tol = self.settings.distance_tolerance_m;
        if d < min - tol || d > max + tol {
            return (
                Step::Done(Outcome::InvalidObservation(
                    ObservationError::DistanceOutsideRange {
                        distance_m: d,
                        min_m: min,
                        max_m: max,
                        tolerance_m: tol,
                    },
                )),
                None,
            );
        }
        if let Previous::Step {
            delta_m,
            open_before: true,
        } = self.previous
            && !v.open
        {
            return if self.budget_left() {
                let back = -delta_m;
                (
                    act(Action::Refine { delta_m: back }, Reason::Reversal),
                    Some(d + back),
                )
            } else {
                (Step::Done(Outcome::BudgetSpent), None)
            };
        }
        let (wanted, reason) = match v.elongation {
            ElongationCheck::Undefined => {
                return (Step::Done(Outcome::ElongationUndefined), None);
            }
            ElongationCheck::Round => {
                let outcome = if v.open {
                    Outcome::Succeeded
                } else {
                    Outcome::RoundButNotOpen
                };
                return (Step::Done(outcome), None);
            }
            ElongationCheck::AlongX => (-self.settings.step_m, Reason::ElongatedAlongX),
            ElongationCheck::AlongY => (self.settings.step_m, Reason::ElongatedAlongY),
        };
        if !self.budget_left() {
            return (Step::Done(Outcome::BudgetSpent), None);
        }
        match self.fit_in_range(d, wanted) {
            Ok(delta_m) => (act(Action::Refine { delta_m }, reason), Some(d + delta_m)),
            Err(end) => {
                if self.mode != Mode::RefineOnly {
                    return (Step::Done(Outcome::DistanceLimitReached), None);
                }
                match self.fit_in_range(d, -wanted) {
                    Ok(delta_m) => (
                        act(
                            Action::Refine { delta_m },
                            Reason::SteppedBackFromLimit { end },
                        ),
                        Some(d + delta_m),
                    ),
                    Err(_) => (Step::Done(Outcome::DistanceLimitReached), None),
                }
            }
        }
    }

    /// `delta` if `d + delta` is inside the range; shortened to end on the edge if it passes it
    /// by at most the tolerance; otherwise the end it would pass.
    fn fit_in_range(&self, d: f64, delta: f64) -> Result<f64, RangeEnd> {
        let (min, max) = self.range;
        let tol = self.settings.distance_tolerance_m;
        let target = d + delta;
        if target > max {
            if target - max <= tol && max - d > 0.0 {
                Ok(max - d)
            } else {
                Err(RangeEnd::Max)
            }
        } else if target < min {
            if min - target <= tol && min - d < 0.0 {
                Ok(min - d)
            } else {
                Err(RangeEnd::Min)
            }
        } else {
            Ok(delta)
        }
    }
}

fn act(action: Action, reason: Reason) -> Step {
    Step::Act { action, reason }
}
