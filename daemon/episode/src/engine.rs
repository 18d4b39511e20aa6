//! The whole episode sequence as one state machine: settle → measure → decide → plan → move →
//! settle ..., with the budgets and the reversal of [`Episode`], the retries and deadlines of
//! every wait, and the end.
//!
//! Sans-IO: the engine is fed [`EngineEvent`]s with the time they happened and answers
//! [`EngineCommand`]s; it never sends a request, reads a clock or sleeps. The control daemon
//! adapts it to shared memory and real time, the experiment runner to a simulated stack and
//! simulated time, so both run the same sequence by construction.
//!
//! The sequence, per observation:
//! 1. **Settling** until `settle` after the previous motion (no wait before the first one).
//! 2. **Measuring**: [`EngineCommand::MeasureSettled`] for frames captured since the settle
//!    ended; a not-ready answer is asked again after `settled_retry`; no answer within
//!    `settled_timeout` aborts.
//! 3. **Deciding** on the settled metrics ([`Episode::decide`]; the gripper distance is held
//!    to the bag's range, since the rim cannot be wider than the range's end even where the
//!    arms' end pose is): the end, or [`EngineCommand::Plan`].
//! 4. **Planning**: the adapter plans and starts the motion ([`EngineEvent::MotionStarted`]) or
//!    says why it could not ([`EngineEvent::PlanFailed`]); no answer within `plan_timeout`
//!    aborts.
//! 5. **Moving** until [`EngineEvent::MotionFinished`]; a motion that has not finished `motion_grace`
//!    after its duration, while no arm streams it any more, aborts.
//!
//! An adapter may end the episode at any point with [`EngineEvent::Abort`] (an operator abort,
//! a fault, perception gone quiet).
//!
//! ```
//! use bilbo_episode::{
//!     Action, EndKind, EngineCommand, EngineEvent, EngineTiming, EpisodeEngine,
//!     EpisodeSettings, Mode, SettledMetrics,
//! };
//!
//! let settings = EpisodeSettings::default();
//! let timing = EngineTiming::from_settings(&settings);
//! let mut engine = EpisodeEngine::new(Mode::DynamicOnly, &settings, (0.2, 0.5), timing, 0)?;
//! let tick = EngineEvent::Tick { arms_streaming: false };
//! // The first measurement is asked for at once.
//! assert_eq!(engine.handle(0, tick.clone()), [EngineCommand::MeasureSettled { since_ns: 0 }]);
//! // A closed bag: the engine orders a fling.
//! let closed = SettledMetrics {
//!     area_ratio: Some(0.1),
//!     volume_ratio: Some(0.2),
//!     elongation: Some(1.0),
//!     gripper_distance_m: 0.3,
//! };
//! let order = engine
//!     .handle(1_000, EngineEvent::Settled(closed))
//!     .into_iter()
//!     .find_map(|c| match c {
//!         EngineCommand::Plan(order) => Some(order),
//!         _ => None,
//!     })
//!     .expect("a fling is ordered");
//! assert_eq!(order.action, Action::Fling);
//! // The adapter plans and starts it; once it has finished and the bag has settled, the
//! // engine asks for the next measurement.
//! let started = EngineEvent::MotionStarted {
//!     request_id: order.request_id,
//!     plan_id: 1,
//!     duration_ns: 4_000_000_000,
//! };
//! engine.handle(2_000, started);
//! engine.handle(4_002_000, EngineEvent::MotionFinished);
//! let settled_at = 4_002_000 + timing.settle_ns;
//! assert_eq!(
//!     engine.handle(settled_at, tick),
//!     [EngineCommand::MeasureSettled { since_ns: settled_at }]
//! );
//! // An open bag ends a dynamic-only episode.
//! let open = SettledMetrics { area_ratio: Some(0.9), volume_ratio: Some(0.9), ..closed };
//! let end = engine.handle(settled_at + 1_000, EngineEvent::Settled(open));
//! assert!(matches!(end.last(), Some(EngineCommand::End(e)) if e.kind == EndKind::Succeeded));
//! # Ok::<(), bilbo_episode::EpisodeError>(())
//! ```

use crate::decision::{Action, DecisionRecord, Outcome, Reason, Step};
use crate::episode::Episode;
use crate::error::EpisodeError;
use crate::mode::{Mode, Stage};
use crate::observation::Observation;
use crate::settings::EpisodeSettings;

/// The waits of the sequence (ns).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct EngineTiming {
    /// After a motion, before measuring (`episode.settle_time_s`).
    pub settle_ns: u64,
    /// Between two settled requests while perception has too few frames.
    pub settled_retry_ns: u64,
    /// The longest a measurement may wait (`episode.settled_timeout_s`).
    pub settled_timeout_ns: u64,
    /// The longest the planner may take for one motion.
    pub plan_timeout_ns: u64,
    /// How much longer than its duration a motion may run before the episode gives up on it
    /// (only once no arm streams it any more: each arm's plan advances at its robot's clock,
    /// which is not the PC's).
    pub motion_grace_ns: u64,
}

/// Between two settled requests while perception has too few frames.
pub const SETTLED_RETRY_NS: u64 = 50_000_000;
/// How long the planner may take for one motion (the first Opt-DMP plan of a method is the
/// longest: seconds in a debug build).
pub const PLAN_TIMEOUT_NS: u64 = 60_000_000_000;
/// A motion may run this much longer than its duration while no arm streams it.
pub const MOTION_GRACE_NS: u64 = 10_000_000_000;

impl EngineTiming {
    /// The waits for `settings`, with the fixed retry, plan timeout and motion grace.
    pub fn from_settings(settings: &EpisodeSettings) -> EngineTiming {
        EngineTiming {
            settle_ns: seconds_to_ns(settings.settle_time_s),
            settled_retry_ns: SETTLED_RETRY_NS,
            settled_timeout_ns: seconds_to_ns(settings.settled_timeout_s),
            plan_timeout_ns: PLAN_TIMEOUT_NS,
            motion_grace_ns: MOTION_GRACE_NS,
        }
    }
}

/// Settings are validated finite and bounded (at most [`crate::settings::MAX_WAIT_S`]), so the
/// conversion cannot overflow.
fn seconds_to_ns(s: f64) -> u64 {
    (s * 1e9) as u64
}

/// Perception's settled metrics, as the decision uses them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SettledMetrics {
    /// Area ratio (None: undefined).
    pub area_ratio: Option<f64>,
    /// Volume ratio (None: undefined).
    pub volume_ratio: Option<f64>,
    /// Elongation E (None: undefined).
    pub elongation: Option<f64>,
    /// The gripper distance the arms are commanded to (FK of the commanded joints, m), before
    /// it is held to the bag's range.
    pub gripper_distance_m: f64,
}

/// What happened, fed to [`EpisodeEngine::handle`] with the time it happened.
#[derive(Debug, Clone, PartialEq)]
pub enum EngineEvent {
    /// Time passed; `arms_streaming` says whether an arm still streams the current motion.
    Tick {
        /// An arm still streams the motion being executed.
        arms_streaming: bool,
    },
    /// Perception's settled metrics for the last [`EngineCommand::MeasureSettled`].
    Settled(SettledMetrics),
    /// Perception could not answer yet (too few frames, a failed or invalid reply, a lost
    /// request): ask again after the retry interval.
    SettledNotReady,
    /// The motion of the last [`EngineCommand::Plan`] was planned, accepted and both arms
    /// started it.
    MotionStarted {
        /// The request it answers.
        request_id: u64,
        /// The plan's id.
        plan_id: u64,
        /// How long it runs (ns).
        duration_ns: u64,
    },
    /// The motion of the last [`EngineCommand::Plan`] could not be planned or started.
    PlanFailed {
        /// The request it answers.
        request_id: u64,
        /// Why (the planner's or the acceptance's words).
        reason: String,
    },
    /// Both arms finished the motion and hold.
    MotionFinished,
    /// The arms were stopped before the motion finished.
    MotionStopped,
    /// The adapter ends the episode (operator abort, fault, perception gone quiet).
    Abort {
        /// Why.
        reason: String,
    },
}

/// A motion the adapter is to plan from where the arms are, and start.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlanOrder {
    /// Numbers the request; the answer names it.
    pub request_id: u64,
    /// What to plan.
    pub action: Action,
    /// Why it was decided.
    pub reason: Reason,
}

/// How an episode ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EndKind {
    /// The mode's goal was reached.
    Succeeded,
    /// The episode ran to a decision that ends it without the goal.
    Failed,
    /// Something kept it from running to a decision.
    Aborted,
}

/// The end of an episode.
#[derive(Debug, Clone, PartialEq)]
pub struct Ending {
    /// How.
    pub kind: EndKind,
    /// The outcome's name, or why it was aborted.
    pub reason: String,
    /// The decision's outcome (None when aborted).
    pub outcome: Option<Outcome>,
}

/// Something the adapter reports (an event, a recording entry); the engine's own sequence does
/// not depend on it.
#[derive(Debug, Clone, PartialEq)]
pub enum Notice {
    /// Settled metrics arrived; `gripper_distance_m` is the commanded one, before the clamp.
    Measured {
        /// The metrics.
        metrics: SettledMetrics,
    },
    /// A decision was taken (the last of [`EpisodeEngine::decisions`]).
    Decided(DecisionRecord),
    /// The decision is a reversal of the previous step.
    Reversed(DecisionRecord),
    /// A motion finished: action number `action` (1-based; the count of actions done).
    ActionFinished {
        /// Which action (1-based).
        action: u32,
        /// Its plan.
        plan_id: u64,
    },
}

/// What the adapter is to do, in order.
#[derive(Debug, Clone, PartialEq)]
pub enum EngineCommand {
    /// Ask perception for the settled metrics of frames captured at or after `since_ns`, and
    /// answer with [`EngineEvent::Settled`] or [`EngineEvent::SettledNotReady`].
    MeasureSettled {
        /// The first capture time that counts.
        since_ns: u64,
    },
    /// Plan this motion and start it; answer with [`EngineEvent::MotionStarted`] or
    /// [`EngineEvent::PlanFailed`].
    Plan(PlanOrder),
    /// Report this.
    Notify(Notice),
    /// The episode has ended; nothing more will be asked.
    End(Ending),
}

/// Where the sequence is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EnginePhase {
    /// Waiting for the bag to settle.
    Settling {
        /// Until when.
        until_ns: u64,
    },
    /// Waiting for perception.
    Measuring {
        /// Frames from this capture time count.
        since_ns: u64,
        /// A request is out.
        asked: bool,
        /// When to ask again (if no request is out).
        next_try_ns: u64,
        /// When to give up.
        deadline_ns: u64,
    },
    /// Waiting for the planner and the start of the motion.
    Planning {
        /// The request out.
        request_id: u64,
        /// When to give up.
        deadline_ns: u64,
    },
    /// A motion runs.
    Moving {
        /// Its plan.
        plan_id: u64,
        /// When it is overdue.
        deadline_ns: u64,
    },
    /// Over.
    Ended,
}

impl EnginePhase {
    /// A stable name for status lines.
    pub fn name(&self) -> &'static str {
        match self {
            EnginePhase::Settling { .. } => "settling",
            EnginePhase::Measuring { .. } => "measuring",
            EnginePhase::Planning { .. } => "planning",
            EnginePhase::Moving { .. } => "moving",
            EnginePhase::Ended => "ended",
        }
    }
}

/// One episode's sequence (see the module docs).
#[derive(Debug, Clone)]
pub struct EpisodeEngine {
    episode: Episode,
    timing: EngineTiming,
    phase: EnginePhase,
    request_seq: u64,
    action: Option<(Action, Reason)>,
    last_observation: Option<Observation>,
    ending: Option<Ending>,
}

impl EpisodeEngine {
    /// An episode of `mode` beginning at `now_ns` with its first measurement (the arms are
    /// expected at rest).
    ///
    /// # Errors
    /// As [`Episode::new`].
    pub fn new(
        mode: Mode,
        settings: &EpisodeSettings,
        distance_range_m: (f64, f64),
        timing: EngineTiming,
        now_ns: u64,
    ) -> Result<EpisodeEngine, EpisodeError> {
        Ok(EpisodeEngine {
            episode: Episode::new(mode, settings, distance_range_m)?,
            timing,
            phase: EnginePhase::Settling { until_ns: now_ns },
            request_seq: 0,
            action: None,
            last_observation: None,
            ending: None,
        })
    }

    /// Numbers this episode's plan requests after `last_used`: an adapter whose planner lives
    /// longer than one episode keeps request ids unique across episodes, so a late answer to
    /// an earlier episode's request is never taken for this one's.
    pub fn with_request_ids_after(mut self, last_used: u64) -> EpisodeEngine {
        self.request_seq = last_used;
        self
    }

    /// The last plan request id used.
    pub fn last_request_id(&self) -> u64 {
        self.request_seq
    }

    /// The decision logic (budget, stage, decisions so far).
    pub fn episode(&self) -> &Episode {
        &self.episode
    }

    /// Where the sequence is.
    pub fn phase(&self) -> EnginePhase {
        self.phase
    }

    /// The stage of the decision logic.
    pub fn stage(&self) -> Stage {
        self.episode.stage()
    }

    /// Actions decided so far (the one being executed included).
    pub fn actions_done(&self) -> u32 {
        self.episode.actions_done()
    }

    /// Every decision so far.
    pub fn decisions(&self) -> &[DecisionRecord] {
        self.episode.decisions()
    }

    /// The observation of the last decision.
    pub fn last_observation(&self) -> Option<&Observation> {
        self.last_observation.as_ref()
    }

    /// The motion being planned or executed.
    pub fn current_action(&self) -> Option<(Action, Reason)> {
        self.action
    }

    /// How it ended, once it has.
    pub fn ending(&self) -> Option<&Ending> {
        self.ending.as_ref()
    }

    /// While measuring: the capture time from which frames count.
    pub fn measuring_since_ns(&self) -> Option<u64> {
        match self.phase {
            EnginePhase::Measuring { since_ns, .. } => Some(since_ns),
            _ => None,
        }
    }

    /// The next time at which the engine acts without any other event (a simulated clock may
    /// jump there); None when it waits only for an answer, or has ended.
    pub fn next_wakeup_ns(&self) -> Option<u64> {
        match self.phase {
            EnginePhase::Settling { until_ns } => Some(until_ns),
            EnginePhase::Measuring {
                asked,
                next_try_ns,
                deadline_ns,
                ..
            } => Some(if asked {
                deadline_ns.saturating_add(1)
            } else {
                next_try_ns.min(deadline_ns.saturating_add(1))
            }),
            EnginePhase::Planning { deadline_ns, .. } => Some(deadline_ns.saturating_add(1)),
            EnginePhase::Moving { deadline_ns, .. } => Some(deadline_ns.saturating_add(1)),
            EnginePhase::Ended => None,
        }
    }

    /// Feeds `event`, which happened at `now_ns`; answers what to do, in order. After the end
    /// every event is ignored.
    pub fn handle(&mut self, now_ns: u64, event: EngineEvent) -> Vec<EngineCommand> {
        let mut out = Vec::new();
        if self.phase == EnginePhase::Ended {
            return out;
        }
        match event {
            EngineEvent::Abort { reason } => self.end_aborted(reason, &mut out),
            EngineEvent::Tick { arms_streaming } => self.tick(now_ns, arms_streaming, &mut out),
            EngineEvent::Settled(metrics) => self.settled(now_ns, metrics, &mut out),
            EngineEvent::SettledNotReady => {
                if let EnginePhase::Measuring {
                    asked, next_try_ns, ..
                } = &mut self.phase
                {
                    *asked = false;
                    *next_try_ns = now_ns.saturating_add(self.timing.settled_retry_ns);
                }
            }
            EngineEvent::MotionStarted {
                request_id,
                plan_id,
                duration_ns,
            } => {
                if self.is_planning(request_id) {
                    self.phase = EnginePhase::Moving {
                        plan_id,
                        deadline_ns: now_ns
                            .saturating_add(duration_ns)
                            .saturating_add(self.timing.motion_grace_ns),
                    };
                }
            }
            EngineEvent::PlanFailed { request_id, reason } => {
                if self.is_planning(request_id) {
                    let what = match self.action {
                        Some((_, Reason::Reversal)) => "the reversal",
                        Some((Action::Refine { .. }, _)) => "the refinement step",
                        _ => "the fling",
                    };
                    self.end_aborted(format!("{what} could not be planned: {reason}"), &mut out);
                }
            }
            EngineEvent::MotionFinished => {
                if let EnginePhase::Moving { plan_id, .. } = self.phase {
                    out.push(EngineCommand::Notify(Notice::ActionFinished {
                        action: self.episode.actions_done(),
                        plan_id,
                    }));
                    self.phase = EnginePhase::Settling {
                        until_ns: now_ns.saturating_add(self.timing.settle_ns),
                    };
                    self.action = None;
                }
            }
            EngineEvent::MotionStopped => {
                if matches!(self.phase, EnginePhase::Moving { .. }) {
                    self.end_aborted("the arms were stopped during the motion".into(), &mut out);
                }
            }
        }
        out
    }

    fn is_planning(&self, id: u64) -> bool {
        matches!(self.phase, EnginePhase::Planning { request_id, .. } if request_id == id)
    }

    fn tick(&mut self, now_ns: u64, arms_streaming: bool, out: &mut Vec<EngineCommand>) {
        match self.phase {
            EnginePhase::Settling { until_ns } if now_ns >= until_ns => {
                self.phase = EnginePhase::Measuring {
                    since_ns: until_ns,
                    asked: true,
                    next_try_ns: now_ns,
                    deadline_ns: now_ns.saturating_add(self.timing.settled_timeout_ns),
                };
                out.push(EngineCommand::MeasureSettled { since_ns: until_ns });
            }
            EnginePhase::Measuring { deadline_ns, .. } if now_ns > deadline_ns => {
                self.end_aborted("perception gave no settled metrics in time".into(), out);
            }
            EnginePhase::Measuring {
                since_ns,
                asked: false,
                next_try_ns,
                deadline_ns,
            } if now_ns >= next_try_ns => {
                self.phase = EnginePhase::Measuring {
                    since_ns,
                    asked: true,
                    next_try_ns,
                    deadline_ns,
                };
                out.push(EngineCommand::MeasureSettled { since_ns });
            }
            EnginePhase::Planning { deadline_ns, .. } if now_ns > deadline_ns => {
                self.end_aborted("the planner did not answer in time".into(), out);
            }
            EnginePhase::Moving {
                plan_id,
                deadline_ns,
            } if now_ns > deadline_ns && !arms_streaming => {
                self.end_aborted(format!("plan {plan_id} did not finish"), out);
            }
            _ => {}
        }
    }

    fn settled(&mut self, now_ns: u64, metrics: SettledMetrics, out: &mut Vec<EngineCommand>) {
        if !matches!(self.phase, EnginePhase::Measuring { .. }) {
            return;
        }
        out.push(EngineCommand::Notify(Notice::Measured { metrics }));
        let (min, max) = self.episode.distance_range_m();
        // NaN stays NaN through the clamp, and the decision refuses it by name.
        let seen = if metrics.gripper_distance_m.is_nan() {
            metrics.gripper_distance_m
        } else {
            metrics.gripper_distance_m.clamp(min, max)
        };
        let obs = Observation {
            area_ratio: metrics.area_ratio,
            volume_ratio: metrics.volume_ratio,
            elongation: metrics.elongation,
            gripper_distance_m: seen,
        };
        self.last_observation = Some(obs);
        let step = self.episode.decide(&obs);
        if let Some(record) = self.episode.decisions().last() {
            out.push(EngineCommand::Notify(Notice::Decided(record.clone())));
        }
        match step {
            Step::Done(outcome) => {
                let kind = if outcome.succeeded() {
                    EndKind::Succeeded
                } else {
                    EndKind::Failed
                };
                self.end(
                    Ending {
                        kind,
                        reason: outcome.name().to_owned(),
                        outcome: Some(outcome),
                    },
                    out,
                );
            }
            Step::Act { action, reason } => {
                if reason == Reason::Reversal
                    && let Some(record) = self.episode.decisions().last()
                {
                    out.push(EngineCommand::Notify(Notice::Reversed(record.clone())));
                }
                self.request_seq += 1;
                self.action = Some((action, reason));
                self.phase = EnginePhase::Planning {
                    request_id: self.request_seq,
                    deadline_ns: now_ns.saturating_add(self.timing.plan_timeout_ns),
                };
                out.push(EngineCommand::Plan(PlanOrder {
                    request_id: self.request_seq,
                    action,
                    reason,
                }));
            }
        }
    }

    fn end_aborted(&mut self, reason: String, out: &mut Vec<EngineCommand>) {
        self.end(
            Ending {
                kind: EndKind::Aborted,
                reason,
                outcome: None,
            },
            out,
        );
    }

    fn end(&mut self, ending: Ending, out: &mut Vec<EngineCommand>) {
        self.phase = EnginePhase::Ended;
        self.ending = Some(ending.clone());
        out.push(EngineCommand::End(ending));
    }
}
