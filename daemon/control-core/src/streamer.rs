//! The per-arm 1 kHz state machine the real-time thread runs.
//!
//! ```text
//!   Holding ──begin(plan, start_tick)──► Streaming{start_tick} ──last sample──► Holding
//!                                          │ stop requested / plan missing or changed /
//!                                          │ a sample would violate
//!                                          ▼
//!                                        Stopping ──at rest──► Holding
//!   (no verified stop exists) ──► Faulted ──recover(q)──► Holding
//!   Holding ──rehold(q)──► Holding at q (the arm's controller restarted elsewhere)
//! ```
//!
//! **The safety rule.** Every setpoint is run through the arm's [`FciChecker`] *before* it is
//! emitted (on a copy; the checker only advances when the setpoint passes). An accepted plan
//! never trips it, but the invariant must hold on every path: if a plan sample would violate, the
//! streamer emits the synchronised stop instead (planned from the last *emitted* command, verified
//! in full before its first sample) and reports the violation it prevented. In `Faulted` — no
//! verified stop exists, which the property tests reach only from unverified motions whose next
//! violation was already inevitable, never from a state of an accepted plan — the streamer emits
//! the hold of the last command only if that passes the check too, and otherwise emits nothing
//! ([`TickOutput::setpoint`] is `None`): the process then sends nothing, and the robot's own
//! lost-packet rule stops the arm, the last resort (`docs/realtime.md`).
//!
//! **Start together.** Both arms' streamers get the same `start_tick`; before it they hold (a
//! stop requested before the start cancels the plan). A stop, once started, runs to rest whatever
//! `stop_requested` says afterwards.
//!
//! **Skipped ticks.** When the loop wakes late, `tick` jumps by more than one. FCI extrapolates
//! the packets it did not get, and emitting the sample due at the new tick would be a jump of
//! several samples in one command — a velocity/acceleration step. So the streamer advances **one
//! sample per emitted setpoint**, always, and counts the skipped ticks: the stream the arm sees is
//! exactly the verified sequence, only later. The arm that skipped falls behind the other by the
//! skipped count (the supervisor bounds the divergence, `ArmsOutOfStep`). A `tick` that does not
//! advance (repeated or going back) emits nothing.
//!
//! Nothing here allocates once the streamer is built (`tests/zero_alloc.rs`).

// The errors carry each rung's reason by value: they are built on the 1 kHz path, where boxing
// them would allocate.
#![allow(clippy::result_large_err)]

use bilbo_config::{JOINTS, JointLimits};
use bilbo_trajectory::{FciChecker, Joints, Violation};
use serde::Serialize;

use crate::commanded::CommandedState;
use crate::stop::{StopDynamics, StopError, StopPlan, StopPlanner, worst_case_stop_duration};

/// Tolerance of the match between a plan's first sample and the commanded position (rad).
pub const START_TOLERANCE: f64 = 1e-9;

/// What one arm is doing.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(tag = "mode", rename_all = "snake_case")]
pub enum Mode {
    /// At (or coming to) rest on the last command.
    Holding,
    /// Streaming a plan that starts (started) at `start_tick`.
    Streaming {
        /// The shared tick at which the plan's first sample is emitted.
        start_tick: u64,
    },
    /// Running the synchronised stop.
    Stopping {
        /// Why.
        cause: StopCause,
    },
    /// No verified stop existed: only a hold that passes the check is emitted.
    Faulted,
}

/// Why the streamer is stopping.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum StopCause {
    /// The caller asked (supervisor, operator, signal).
    Requested,
    /// The plan was not passed to `tick` while streaming.
    PlanMissing,
    /// The plan passed to `tick` is not the one `begin` started (length differs).
    PlanChanged,
    /// The next plan sample would have violated the limits (see [`TickOutput::prevented`]).
    Prevented,
}

/// One commanded joint state that passed the arm's [`bilbo_trajectory::FciChecker`], with the
/// backward differences FCI will see: what the 1 kHz loop may send. The loop writes it to the
/// wire as a `bilbo_shm_types::JointSetpoint` (plus sequence, time stamp and history).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct CheckedSetpoint {
    /// Position (rad).
    pub q: Joints,
    /// Backward-difference velocity (rad/s).
    pub dq: Joints,
    /// Backward-difference acceleration (rad/s²).
    pub ddq: Joints,
}

/// What one tick produced.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TickOutput {
    /// The checked setpoint to send, or `None`: send nothing this tick (a tick that did not
    /// advance, or `Faulted` while a hold would violate).
    pub setpoint: Option<CheckedSetpoint>,
    /// The mode after this tick.
    pub mode: Mode,
    /// The index of the emitted sample in its sequence: the plan sample while streaming, the
    /// stop sample while stopping; 0 otherwise.
    pub index: usize,
    /// This tick emitted the last sample of the plan or of the stop.
    pub done: bool,
    /// Ticks skipped since the previous call.
    pub skipped_ticks: u64,
    /// The violation the streamer prevented by stopping instead (this tick only).
    pub prevented: Option<Violation>,
    /// The stop planned this tick, if one was.
    pub stop: Option<StopPlan>,
}

/// Running totals.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Default)]
pub struct StreamerCounters {
    /// Calls to `tick` that advanced.
    pub ticks: u64,
    /// Ticks skipped in all.
    pub skipped_ticks: u64,
    /// Calls whose tick did not advance.
    pub stale_ticks: u64,
    /// Plan samples that would have violated and were replaced by a stop.
    pub prevented: u64,
    /// Stops started.
    pub stops: u64,
    /// Stops that needed a fallback rung.
    pub fallback_stops: u64,
    /// Stops that do not end at the common tick.
    pub unsynchronised_stops: u64,
    /// Ticks on which nothing could be emitted.
    pub silent_ticks: u64,
}

/// Misuse of the streamer, or bad construction input.
#[derive(Debug, Clone, PartialEq, Serialize, thiserror::Error)]
pub enum StreamerError {
    /// The arm's limits are unusable.
    #[error("the limits '{limits}' are unusable: {reason}")]
    BadLimits {
        /// Profile name.
        limits: String,
        /// What is wrong.
        reason: String,
    },
    /// The initial position is not finite or outside the position limits.
    #[error(
        "initial position of joint {joint} = {value} rad is not finite or outside [{min}, {max}]"
    )]
    BadInitialPosition {
        /// 1-based joint.
        joint: usize,
        /// The value.
        value: f64,
        /// Lower limit.
        min: f64,
        /// Upper limit.
        max: f64,
    },
    /// The stop could not be set up.
    #[error("stop: {0}")]
    Stop(StopError),
    /// `begin` outside `Holding`.
    #[error("a plan can only begin while holding, the arm is {mode:?}")]
    NotHolding {
        /// The current mode.
        mode: Mode,
    },
    /// `begin` while the last command is still moving (the hold after a motion has not settled).
    #[error("a plan can only begin at rest: joint {joint} is commanded at {velocity} rad/s")]
    NotAtRest {
        /// 1-based joint.
        joint: usize,
        /// Its velocity.
        velocity: f64,
    },
    /// An empty plan.
    #[error("the plan has no samples")]
    EmptyPlan,
    /// The plan does not start at the commanded position.
    #[error(
        "the plan starts at {found} rad on joint {joint}, the arm is commanded at {expected} rad"
    )]
    StartMismatch {
        /// 1-based joint.
        joint: usize,
        /// The commanded position.
        expected: f64,
        /// The plan's first sample.
        found: f64,
    },
    /// The start tick has already passed.
    #[error("start tick {start_tick} is not after the last tick {last_tick}")]
    StartInThePast {
        /// Requested.
        start_tick: u64,
        /// Last tick seen.
        last_tick: u64,
    },
    /// `recover` outside `Faulted`.
    #[error("recover is only for a faulted arm, the arm is {mode:?}")]
    NotFaulted {
        /// The current mode.
        mode: Mode,
    },
}

/// The stop every streamer of a bimanual setup uses: the dynamics and the common duration.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct StopSettings {
    /// How hard to brake.
    pub dynamics: StopDynamics,
    /// The common `minimum_duration` (s).
    pub duration_s: f64,
}

impl StopSettings {
    /// The common duration bounded from the limits of all `arms` (see
    /// [`worst_case_stop_duration`]): each RT thread computes the same value on its own.
    pub fn worst_case(arms: &[&JointLimits], dynamics: StopDynamics) -> Self {
        StopSettings {
            dynamics,
            duration_s: worst_case_stop_duration(arms, dynamics),
        }
    }
}

/// One arm's streaming state machine.
///
/// The real-time thread calls [`ArmStreamer::tick`] once per period and sends what it returns;
/// whatever happens, the stream it sends passes the arm's FCI check:
///
/// ```
/// use bilbo_config::RobotModel;
/// use bilbo_control_core::{ArmStreamer, Mode, StopCause, StopDynamics, StopSettings};
/// use bilbo_trajectory::{RestTolerance, verify};
///
/// let fer = RobotModel::Fer.limits();
/// let hold = [0.0, 0.0, 0.0, -1.5, 0.0, 1.5, 0.0];
/// let stop = StopSettings::worst_case(&[&fer], StopDynamics::DEFAULT);
/// let mut arm = ArmStreamer::new(&fer, hold, stop)?;
///
/// // A verified plan: joint 1 turns 0.5 rad in 1 s, from rest to rest.
/// let plan: Vec<[f64; 7]> = (0..=1000)
///     .map(|k| {
///         let s = k as f64 / 1000.0;
///         let mut q = hold;
///         q[0] += 0.5 * s * s * s * (10.0 - 15.0 * s + 6.0 * s * s);
///         q
///     })
///     .collect();
/// arm.begin(&plan, 10)?;
///
/// let mut sent = Vec::new();
/// for tick in 1..=9 {
///     sent.extend(arm.tick(tick, Some(&plan), false).setpoint.map(|sp| sp.q));
/// }
/// // Before its start tick the arm holds; from it, one plan sample per tick.
/// assert!(sent.iter().all(|q| *q == hold));
/// for tick in 10..=509 {
///     sent.extend(arm.tick(tick, Some(&plan), false).setpoint.map(|sp| sp.q));
/// }
/// assert_eq!(&sent[9..], &plan[..500]);
///
/// // Mid-motion, at 0.94 rad/s, the supervisor asks for a stop: the arm brakes to rest.
/// let out = arm.tick(510, Some(&plan), true);
/// assert_eq!(out.mode, Mode::Stopping { cause: StopCause::Requested });
/// sent.extend(out.setpoint.map(|sp| sp.q));
/// for tick in 511..=3000 {
///     sent.extend(arm.tick(tick, Some(&plan), false).setpoint.map(|sp| sp.q));
/// }
/// assert_eq!(arm.mode(), Mode::Holding);
/// // Everything it sent, the hold, the motion and the stop, passes the controller's check.
/// assert!(verify(&sent, &fer, RestTolerance::default(), Some(&hold)).passed());
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Debug, Clone)]
pub struct ArmStreamer<'a> {
    limits: &'a JointLimits,
    checker: FciChecker<'a>,
    planner: StopPlanner,
    stop_duration_s: f64,
    mode: Mode,
    plan_len: usize,
    index: usize,
    last_tick: Option<u64>,
    counters: StreamerCounters,
    last_stop: Option<StopPlan>,
    last_fault: Option<StopError>,
}

impl<'a> ArmStreamer<'a> {
    /// A streamer for an arm with `limits`, holding at `initial_q` (its current commanded
    /// position), stopping as `stop` says (both arms must get the same `stop`).
    pub fn new(
        limits: &'a JointLimits,
        initial_q: Joints,
        stop: StopSettings,
    ) -> Result<Self, StreamerError> {
        limits.check().map_err(|reason| StreamerError::BadLimits {
            limits: limits.name.clone(),
            reason,
        })?;
        check_position(limits, &initial_q)?;
        let planner = StopPlanner::new(limits, stop.dynamics, stop.duration_s)
            .map_err(StreamerError::Stop)?;
        Ok(ArmStreamer {
            limits,
            checker: FciChecker::at_rest(limits, &initial_q),
            planner,
            stop_duration_s: stop.duration_s,
            mode: Mode::Holding,
            plan_len: 0,
            index: 0,
            last_tick: None,
            counters: StreamerCounters::default(),
            last_stop: None,
            last_fault: None,
        })
    }

    /// The current mode.
    pub fn mode(&self) -> Mode {
        self.mode
    }

    /// The last emitted command and its backward differences.
    pub fn commanded(&self) -> CommandedState {
        CommandedState::of(&self.checker)
    }

    /// Running totals.
    pub fn counters(&self) -> &StreamerCounters {
        &self.counters
    }

    /// The last stop planned.
    pub fn last_stop(&self) -> Option<&StopPlan> {
        self.last_stop.as_ref()
    }

    /// Why the streamer faulted, if it did.
    pub fn last_fault(&self) -> Option<&StopError> {
        self.last_fault.as_ref()
    }

    /// The common stop duration in use (s).
    pub fn stop_duration_s(&self) -> f64 {
        self.stop_duration_s
    }

    /// Uses `duration_s` as the common stop duration from now on (e.g. the
    /// [`crate::stop::common_stop_duration`] of both arms' current states, computed by a
    /// supervisor that knows both). Must fit the buffer sized at construction.
    pub fn set_stop_duration(&mut self, duration_s: f64) -> Result<(), StreamerError> {
        if !duration_s.is_finite()
            || duration_s < 0.0
            || crate::stop::ticks(duration_s) > self.planner.capacity()
        {
            return Err(StreamerError::Stop(StopError::BadDuration {
                duration_s,
                capacity: self.planner.capacity(),
            }));
        }
        self.stop_duration_s = duration_s;
        Ok(())
    }

    /// This arm's time-optimal stop duration from its last command (allocation-free on success).
    pub fn time_optimal_stop_duration(&mut self) -> Result<f64, StopError> {
        let from = self.commanded();
        self.planner.time_optimal_duration(self.limits, &from)
    }

    /// Starts `plan` (this arm's trajectory of an accepted pair) at the shared `start_tick`.
    /// The arm must be holding at rest exactly on the plan's first sample.
    pub fn begin(&mut self, plan: &[Joints], start_tick: u64) -> Result<(), StreamerError> {
        if self.mode != Mode::Holding {
            return Err(StreamerError::NotHolding { mode: self.mode });
        }
        let now = self.commanded();
        if let Some(j) = now.first_moving_joint() {
            return Err(StreamerError::NotAtRest {
                joint: j + 1,
                velocity: now.dq[j],
            });
        }
        let Some(first) = plan.first() else {
            return Err(StreamerError::EmptyPlan);
        };
        for j in 0..JOINTS {
            let gap = (first[j] - now.q[j]).abs();
            if gap.is_nan() || gap > START_TOLERANCE {
                return Err(StreamerError::StartMismatch {
                    joint: j + 1,
                    expected: now.q[j],
                    found: first[j],
                });
            }
        }
        if let Some(last_tick) = self.last_tick
            && start_tick <= last_tick
        {
            return Err(StreamerError::StartInThePast {
                start_tick,
                last_tick,
            });
        }
        self.mode = Mode::Streaming { start_tick };
        self.plan_len = plan.len();
        self.index = 0;
        Ok(())
    }

    /// Leaves `Faulted` after the robot recovered, holding at `q` (its commanded position now).
    pub fn recover(&mut self, q: Joints) -> Result<(), StreamerError> {
        if self.mode != Mode::Faulted {
            return Err(StreamerError::NotFaulted { mode: self.mode });
        }
        check_position(self.limits, &q)?;
        self.checker = FciChecker::at_rest(self.limits, &q);
        self.mode = Mode::Holding;
        self.last_fault = None;
        Ok(())
    }

    /// Takes the hold anew at `q`, at rest, while holding: the arm's controller is idle at a
    /// commanded position of its own (it restarted, or was connected to again) and takes a
    /// motion only from there, so the old hold could never reach it. The robot starts a new
    /// motion from `q` at rest; what the stream sent before belongs to the motion that ended,
    /// so the check starts afresh at `q`, as at construction. `q` must be inside the position
    /// limits: no setpoint outside them, ever.
    pub fn rehold(&mut self, q: Joints) -> Result<(), StreamerError> {
        if self.mode != Mode::Holding {
            return Err(StreamerError::NotHolding { mode: self.mode });
        }
        check_position(self.limits, &q)?;
        self.checker = FciChecker::at_rest(self.limits, &q);
        Ok(())
    }

    /// One 1 kHz tick: `tick` is the schedule's tick number, `plan` this arm's trajectory while
    /// streaming (the one given to `begin`), `stop_requested` the supervisor's verdict.
    pub fn tick(&mut self, tick: u64, plan: Option<&[Joints]>, stop_requested: bool) -> TickOutput {
        let skipped_ticks = match self.last_tick {
            Some(last) if tick <= last => {
                self.counters.stale_ticks += 1;
                return self.output(None, 0, false, 0);
            }
            Some(last) => tick - last - 1,
            None => 0,
        };
        self.last_tick = Some(tick);
        self.counters.ticks += 1;
        self.counters.skipped_ticks += skipped_ticks;

        let mut out = match self.mode {
            Mode::Holding | Mode::Faulted => self.hold(),
            Mode::Streaming { start_tick } => {
                let cause = if stop_requested {
                    Some(StopCause::Requested)
                } else {
                    match plan {
                        None => Some(StopCause::PlanMissing),
                        Some(p) if p.len() != self.plan_len => Some(StopCause::PlanChanged),
                        Some(_) => None,
                    }
                };
                match (cause, plan) {
                    (Some(cause), _) => self.start_stop(cause, None),
                    (None, _) if tick < start_tick => self.hold(),
                    (None, Some(p)) => self.stream(p),
                    (None, None) => self.start_stop(StopCause::PlanMissing, None),
                }
            }
            Mode::Stopping { .. } => self.continue_stop(),
        };
        out.skipped_ticks = skipped_ticks;
        out
    }

    fn output(
        &self,
        setpoint: Option<CheckedSetpoint>,
        index: usize,
        done: bool,
        skipped: u64,
    ) -> TickOutput {
        TickOutput {
            setpoint,
            mode: self.mode,
            index,
            done,
            skipped_ticks: skipped,
            prevented: None,
            stop: None,
        }
    }

    /// Checks `q` as the next command; commits and returns the setpoint only if it passes.
    fn checked(&mut self, q: &Joints) -> Result<CheckedSetpoint, Violation> {
        let mut trial = self.checker.clone();
        let mut first: Option<Violation> = None;
        let d = trial.step(q, 0, true, &mut |v| {
            if first.is_none() {
                first = Some(v);
            }
        });
        match first {
            Some(v) => Err(v),
            None => {
                self.checker = trial;
                Ok(CheckedSetpoint {
                    q: *q,
                    dq: d.velocity,
                    ddq: d.acceleration,
                })
            }
        }
    }

    fn hold(&mut self) -> TickOutput {
        let q = *self.checker.last_position();
        match self.checked(&q) {
            Ok(sp) => self.output(Some(sp), 0, false, 0),
            Err(_) if self.mode == Mode::Faulted => {
                // Nothing safe to send; the robot's lost-packet rule takes over.
                self.counters.silent_ticks += 1;
                self.output(None, 0, false, 0)
            }
            Err(violation) => {
                // Holding a moving command (a plan that ended moving): stop it instead.
                self.start_stop(StopCause::Prevented, Some(violation))
            }
        }
    }

    fn stream(&mut self, plan: &[Joints]) -> TickOutput {
        let index = self.index;
        match self.checked(&plan[index]) {
            Ok(sp) => {
                self.index += 1;
                let done = self.index == self.plan_len;
                if done {
                    self.mode = Mode::Holding;
                }
                self.output(Some(sp), index, done, 0)
            }
            Err(mut violation) => {
                violation.sample = index;
                self.start_stop(StopCause::Prevented, Some(violation))
            }
        }
    }

    fn start_stop(&mut self, cause: StopCause, prevented: Option<Violation>) -> TickOutput {
        if prevented.is_some() {
            self.counters.prevented += 1;
        }
        if self.commanded().is_at_rest() {
            // Nothing to brake: hold (the hold of a command at rest always passes).
            self.mode = Mode::Holding;
            let mut out = self.hold();
            out.done = true;
            out.prevented = prevented;
            return out;
        }
        self.counters.stops += 1;
        match self
            .planner
            .plan(self.limits, &self.checker, self.stop_duration_s)
        {
            Ok(plan) => {
                if plan.rung != crate::stop::StopRung::Synchronised {
                    self.counters.fallback_stops += 1;
                }
                if !plan.is_synchronised() {
                    self.counters.unsynchronised_stops += 1;
                }
                self.mode = Mode::Stopping { cause };
                self.index = 0;
                self.last_stop = Some(plan.clone());
                let mut out = self.continue_stop();
                out.prevented = prevented;
                out.stop = Some(plan);
                out
            }
            Err(e) => {
                self.last_fault = Some(e);
                self.mode = Mode::Faulted;
                let mut out = self.hold();
                out.prevented = prevented;
                out
            }
        }
    }

    fn continue_stop(&mut self) -> TickOutput {
        let index = self.index;
        let samples = self.planner.samples();
        if index >= samples.len() {
            // Already at rest after the last sample.
            self.mode = Mode::Holding;
            let mut out = self.hold();
            out.done = true;
            return out;
        }
        let q = samples[index];
        let last = index + 1 == samples.len();
        match self.checked(&q) {
            Ok(sp) => {
                self.index += 1;
                if last {
                    self.mode = Mode::Holding;
                }
                self.output(Some(sp), index, last, 0)
            }
            Err(violation) => {
                // Cannot happen: the stop was verified from this very state. Keep the invariant.
                self.last_fault = Some(StopError::Calculation(crate::stop::RungFailure::Violates(
                    violation,
                )));
                self.mode = Mode::Faulted;
                self.hold()
            }
        }
    }
}

fn check_position(limits: &JointLimits, q: &Joints) -> Result<(), StreamerError> {
    for j in 0..JOINTS {
        if !(q[j] >= limits.q_min[j] && q[j] <= limits.q_max[j]) {
            return Err(StreamerError::BadInitialPosition {
                joint: j + 1,
                value: q[j],
                min: limits.q_min[j],
                max: limits.q_max[j],
            });
        }
    }
    Ok(())
}
