//! The synchronised, jerk-limited stop of both arms (`docs/fci.md`, "Stops").
//!
//! A stop is a velocity-interface brake to `v = 0, a = 0` from the arm's last commanded state,
//! planned with rsruckig (`Ruckig<7>`, `ControlInterface::Velocity`, `Synchronization::Time`) at a
//! configurable fraction of the arm's acceleration and jerk limits. Both arms hold a bag together,
//! so they must come to rest at the same tick without talking to each other: both plan with the
//! same `minimum_duration`, either
//!
//! - [`worst_case_stop_duration`]: a bound on the stop time from *any* state a checked stream can
//!   be in, computed from the limits alone (each RT thread knows it without any exchange), or
//! - [`common_stop_duration`] of both arms' [`StopPlanner::time_optimal_duration`]s, when a
//!   supervisor knows both arms' commanded states (shorter stops from slow motions).
//!
//! **The junction.** FCI's state is the backward difference of the stream: `dq_k` is the mean
//! velocity over the last millisecond and `ddq_k` the mean acceleration over the last two. Starting
//! a continuous profile from `(q_k, dq_k, ddq_k)` taken literally makes the first sample's
//! backward-difference acceleration `ddq_k/2` and its jerk `-ddq_k/(2·dt)` (−3.7 krad/s³ at
//! 7.35 rad/s², near the FER joint 2 limit). The planner starts rsruckig instead from the state at
//! `t_k` of a cubic through the last three commanded samples with a chosen jerk `J` over them:
//! `V = dq_k + ddq_k·dt/2 + J·dt²/3`, `A = ddq_k + J·dt`. The first stop sample then has the
//! backward-difference jerk `5J/6 + J0/6` (J0: the profile's initial jerk), and every later
//! backward difference is a kernel average of the derivatives of that cubic-then-profile curve,
//! so it stays within the profile's limits. Pass 1 plans from the parabola (`J = 0`) to learn
//! `J0`; pass 2 plans from the cubic with `J = J0` (clamped to the jerk limit, and so that `|A|`
//! stays within the larger of `|ddq_k|` and the stop's acceleration limit), so braking starts at
//! full jerk on the first sample rather than at a sixth of it — which decides whether a stop near
//! a joint limit or along the FR3 velocity curve fits (the property tests start stops from
//! accepted-plan states, where the parabola alone is not enough). If the pass-2 stop does not
//! verify, the pass-1 stop is tried: rsruckig 3.0.1 can return a degenerate profile (a 1e-19 s
//! phase at 2.5e19 rad/s³) from a shifted junction state.
//!
//! **Verified before it is used.** The stop is precomputed into a fixed buffer owned by the planner
//! (allocated once, at construction) by sampling `Trajectory::at_time` every millisecond, and the
//! whole stop plus the hold after it is run through a copy of the arm's [`FciChecker`] before the
//! first sample is emitted. The checker enforces the position limits and the FR3's
//! position-dependent velocity curves, which rsruckig does not know. If the stop would violate
//! anything, the planner falls back along a fixed ladder ([`StopRung`]): the same synchronised
//! duration at the hardest dynamics, the time-optimal (unsynchronised) stop at the configured and
//! at the hardest dynamics, and finally every joint braking on its own. Only a verified stop is
//! returned; if no rung verifies, the caller gets [`StopError::NoSafeStop`] with the reason of
//! each rung — never a silent violation. The tests check that every refusal is justified: the
//! hardest possible discrete brake from those states violates too.
//!
//! **Position limits are not handed to rsruckig.** With them, its velocity interface checks the
//! profile after the fact and tries to reshape it: for a stop that would cross a position limit it
//! finds no profile, and each failure allocates (it formats the whole input into its error
//! message). The verifier's position check and the ladder do the job without allocating.
//!
//! Allocation: planning, sampling, verifying and every fallback rung allocate nothing once the
//! planner is built (proved by `tests/zero_alloc.rs`). rsruckig's `calculate` could still fail
//! for another reason and format its message; no test produced such a failure.

// The errors carry each rung's reason by value: they are built on the 1 kHz path, where boxing
// them would allocate.
#![allow(clippy::result_large_err)]

use bilbo_config::{JOINTS, JointLimits};
use bilbo_trajectory::{DT, FciChecker, Joints, Violation};
use rsruckig::prelude::{
    ControlInterface, DataArrayOrVec, InputParameter, Ruckig, RuckigError, Synchronization,
    ThrowErrorHandler, Trajectory,
};
use serde::Serialize;

use crate::commanded::CommandedState;

/// Hold samples after the last stop sample that are verified with it: the backward differences
/// of the stop settle to exact zeros within three held samples.
pub const STOP_TAIL: usize = 3;

/// Extra buffer samples beyond the computed bound (rounding of durations to ticks).
const CAPACITY_MARGIN: usize = 4;

/// How hard a stop brakes: fractions of the arm's acceleration and jerk limits.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct StopDynamics {
    /// Fraction of `ddq_max` (0, 1].
    pub acceleration_fraction: f64,
    /// Fraction of `dddq_max` (0, 1].
    pub jerk_fraction: f64,
}

impl StopDynamics {
    /// The configured default: 90 % of the acceleration and jerk limits (the plans use up to the
    /// 98 % envelope; a stop does not need to be harder than the motion it ends).
    pub const DEFAULT: StopDynamics = StopDynamics {
        acceleration_fraction: 0.9,
        jerk_fraction: 0.9,
    };

    /// The fallback: 98 % of the limits, the share the planner's envelope itself may use.
    pub const HARDEST: StopDynamics = StopDynamics {
        acceleration_fraction: 0.98,
        jerk_fraction: 0.98,
    };

    /// Both fractions in (0, 1].
    pub fn check(&self) -> Result<(), StopError> {
        for (name, value) in [
            ("acceleration_fraction", self.acceleration_fraction),
            ("jerk_fraction", self.jerk_fraction),
        ] {
            if !(value > 0.0 && value <= 1.0) {
                return Err(StopError::BadDynamics { name, value });
            }
        }
        Ok(())
    }

    /// True if either fraction is larger than `other`'s.
    pub fn is_harder_than(&self, other: &StopDynamics) -> bool {
        self.acceleration_fraction > other.acceleration_fraction
            || self.jerk_fraction > other.jerk_fraction
    }

    fn acceleration(&self, limits: &JointLimits, j: usize) -> f64 {
        self.acceleration_fraction * limits.ddq_max[j]
    }

    fn jerk(&self, limits: &JointLimits, j: usize) -> f64 {
        self.jerk_fraction * limits.dddq_max[j]
    }
}

impl Default for StopDynamics {
    fn default() -> Self {
        StopDynamics::DEFAULT
    }
}

/// Why a stop could not be planned.
#[derive(Debug, Clone, PartialEq, Serialize, thiserror::Error)]
pub enum StopError {
    /// A dynamics fraction outside (0, 1].
    #[error("stop dynamics: {name} = {value} is not in (0, 1]")]
    BadDynamics {
        /// Which fraction.
        name: &'static str,
        /// Its value.
        value: f64,
    },
    /// A synchronised duration that is negative, not finite, or longer than the buffer.
    #[error(
        "stop duration {duration_s} s is not usable (must be finite, >= 0 and at most \
         {capacity} ticks)"
    )]
    BadDuration {
        /// The requested duration (s).
        duration_s: f64,
        /// Buffer capacity (samples).
        capacity: usize,
    },
    /// The commanded state is not finite.
    #[error("the commanded state is not finite")]
    NotFinite,
    /// rsruckig could not calculate a time-optimal brake from this state.
    #[error("no time-optimal stop from this state: {0}")]
    Calculation(RungFailure),
    /// No rung of the fallback ladder produced a stop that passes the FCI check.
    #[error(
        "no stop from this state passes the FCI check: synchronised: {}; synchronised at the \
         hardest dynamics: {}; time-optimal: {}; time-optimal at the hardest dynamics: {}; \
         each joint on its own at the hardest dynamics: {}",
        show(&.failures[0]), show(&.failures[1]), show(&.failures[2]), show(&.failures[3]),
        show(&.failures[4])
    )]
    NoSafeStop {
        /// Why each rung failed, in ladder order (`None`: rung skipped).
        failures: [Option<RungFailure>; RUNGS],
    },
}

fn show(f: &Option<RungFailure>) -> String {
    match f {
        Some(f) => f.to_string(),
        None => "skipped".into(),
    }
}

/// One rung of the fallback ladder, in the order tried.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum StopRung {
    /// The common `minimum_duration` at the configured dynamics (the normal case).
    Synchronised,
    /// The common `minimum_duration` at [`StopDynamics::HARDEST`].
    SynchronisedHardest,
    /// The time-optimal stop at the configured dynamics (the arms may not stop at the same tick).
    TimeOptimal,
    /// The time-optimal stop at [`StopDynamics::HARDEST`].
    TimeOptimalHardest,
    /// Every joint brakes time-optimally on its own (`Synchronization::None`) at the hardest
    /// dynamics: the shortest stopping distance of every joint. Synchronising the joints of an
    /// arm stretches the faster joints' brakes to the slowest one's duration, which can carry a
    /// joint near its limit past it.
    Independent,
}

/// Rungs of the ladder.
pub const RUNGS: usize = 5;

impl StopRung {
    /// The ladder, in order.
    pub const LADDER: [StopRung; RUNGS] = [
        StopRung::Synchronised,
        StopRung::SynchronisedHardest,
        StopRung::TimeOptimal,
        StopRung::TimeOptimalHardest,
        StopRung::Independent,
    ];

    /// True for the rungs that keep the common duration.
    pub fn is_synchronised(self) -> bool {
        matches!(self, StopRung::Synchronised | StopRung::SynchronisedHardest)
    }
}

/// Why one rung did not give a usable stop.
#[derive(Debug, Clone, PartialEq, Serialize, thiserror::Error)]
#[serde(rename_all = "snake_case")]
pub enum RungFailure {
    /// rsruckig rejected the input.
    #[error("rsruckig rejected the input")]
    InvalidInput,
    /// rsruckig found no profile for another reason.
    #[error("rsruckig found no profile")]
    NoProfile,
    /// The stop needs more samples than the buffer holds.
    #[error("the stop needs {needed} samples, the buffer holds {capacity}")]
    TooLong {
        /// Samples needed.
        needed: usize,
        /// Buffer capacity.
        capacity: usize,
    },
    /// A sample of the stop (index `violation.sample`, 0-based from the first stop sample;
    /// indices past the stop are the hold) would violate the arm's limits.
    #[error("the stop would violate: {0}")]
    Violates(Violation),
    /// The rung is the same as an earlier one (the configured dynamics are the hardest).
    #[error("same as an earlier rung")]
    SameAsEarlier,
}

/// A planned, verified stop.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StopPlan {
    /// Which rung produced it.
    pub rung: StopRung,
    /// The duration asked for (s), 0 for an unsynchronised rung.
    pub requested_duration_s: f64,
    /// The continuous duration of the stop (s).
    pub duration_s: f64,
    /// Samples in the buffer: the arm is at rest after the last one.
    pub samples: usize,
    /// Why the earlier rungs were not used (index = rung order; `None` for rungs not tried).
    pub failures: [Option<RungFailure>; RUNGS],
}

impl StopPlan {
    /// True when the stop ends at the common tick (its rung is synchronised and the time-optimal
    /// duration did not exceed the requested one).
    pub fn is_synchronised(&self) -> bool {
        self.rung.is_synchronised() && ticks(self.duration_s) == ticks(self.requested_duration_s)
    }
}

/// The number of whole ticks a duration takes (rounded up; 1e-9 tick of slack for rounding).
pub fn ticks(duration_s: f64) -> usize {
    if duration_s <= 0.0 || !duration_s.is_finite() {
        return 0;
    }
    (duration_s / DT - 1e-9).ceil() as usize
}

/// The time-optimal stop of one joint from `v0 = dq_max + ddq_max·dt/2` (the highest junction
/// velocity a checked stream can have) accelerating at `a0 = ddq_max` away from rest is bounded by
///
/// ```text
/// T = a0/J + A/J + (v0 + a0²/(2J)) / A,   A = f_a·ddq_max,  J = f_j·dddq_max
/// ```
///
/// the duration of a feasible brake: jerk −J until the acceleration is −A (velocity peaks at
/// `v0 + a0²/(2J)` on the way), hold −A, jerk +J back to zero acceleration at zero velocity. Any
/// state with smaller |v| or |a|, or already braking, stops sooner. The bound for several arms is
/// the largest over all their joints, rounded up to a whole tick (property-tested against
/// rsruckig's time-optimal durations in this module's tests).
pub fn worst_case_stop_duration(arms: &[&JointLimits], dynamics: StopDynamics) -> f64 {
    let mut worst: f64 = 0.0;
    for limits in arms {
        for j in 0..JOINTS {
            let a0 = limits.ddq_max[j];
            let v0 = limits.dq_max[j] + a0 * DT / 2.0;
            let a = dynamics.acceleration(limits, j);
            let jerk = dynamics.jerk(limits, j);
            let t = a0 / jerk + a / jerk + (v0 + a0 * a0 / (2.0 * jerk)) / a;
            worst = worst.max(t);
        }
    }
    ticks(worst) as f64 * DT
}

/// The common stop duration of several arms whose time-optimal stop durations are known: the
/// longest, rounded up to a whole tick.
pub fn common_stop_duration(durations: &[f64]) -> f64 {
    let longest = durations.iter().copied().fold(0.0, f64::max);
    ticks(longest) as f64 * DT
}

/// Plans one arm's stops: an rsruckig instance, its input and trajectory, and the fixed sample
/// buffer, all allocated once.
#[derive(Debug, Clone)]
pub struct StopPlanner {
    otg: Ruckig<JOINTS, ThrowErrorHandler>,
    input: InputParameter<JOINTS>,
    trajectory: Trajectory<JOINTS>,
    parabola: Trajectory<JOINTS>,
    samples: Vec<Joints>,
    capacity: usize,
    dynamics: StopDynamics,
}

impl StopPlanner {
    /// A planner for an arm with `limits` braking at `dynamics`, whose buffer holds a stop of
    /// `longest_duration_s` (use the synchronised duration) or of the arm's own worst case,
    /// whichever is longer.
    pub fn new(
        limits: &JointLimits,
        dynamics: StopDynamics,
        longest_duration_s: f64,
    ) -> Result<Self, StopError> {
        dynamics.check()?;
        if !longest_duration_s.is_finite() || longest_duration_s < 0.0 {
            return Err(StopError::BadDuration {
                duration_s: longest_duration_s,
                capacity: 0,
            });
        }
        let own = worst_case_stop_duration(&[limits], dynamics);
        let capacity = ticks(own.max(longest_duration_s)) + CAPACITY_MARGIN;
        let mut input = InputParameter::new(None);
        input.control_interface = ControlInterface::Velocity;
        input.synchronization = Synchronization::Time;
        input.target_velocity = DataArrayOrVec::Stack([0.0; JOINTS]);
        input.target_acceleration = DataArrayOrVec::Stack([0.0; JOINTS]);
        Ok(StopPlanner {
            otg: Ruckig::new(None, DT),
            input,
            trajectory: Trajectory::new(None),
            parabola: Trajectory::new(None),
            samples: Vec::with_capacity(capacity),
            capacity,
            dynamics,
        })
    }

    /// Samples the buffer can hold.
    pub fn capacity(&self) -> usize {
        self.capacity
    }

    /// The configured dynamics.
    pub fn dynamics(&self) -> StopDynamics {
        self.dynamics
    }

    /// The samples of the last successful [`StopPlanner::plan`] (the arm is at rest after the
    /// last one; empty when it already was).
    pub fn samples(&self) -> &[Joints] {
        &self.samples
    }

    /// The time-optimal stop duration (s) from `from` at the configured dynamics: what each arm
    /// contributes to [`common_stop_duration`].
    pub fn time_optimal_duration(
        &mut self,
        limits: &JointLimits,
        from: &CommandedState,
    ) -> Result<f64, StopError> {
        check_finite(from)?;
        self.set_input(limits, from, self.dynamics, None, &[0.0; JOINTS]);
        self.input.synchronization = Synchronization::Time;
        let result = self.otg.calculate(&self.input, &mut self.trajectory);
        result.map_err(|e| StopError::Calculation(failure_of(&e)))?;
        Ok(self.trajectory.get_duration())
    }

    /// Plans and verifies a stop from the state `checker` has reached (the arm's last command),
    /// ending after `minimum_duration_s` (the common duration) unless a fallback rung is needed.
    /// `limits` must be the limits `checker` checks against. On success the stop is in
    /// [`StopPlanner::samples`].
    pub fn plan(
        &mut self,
        limits: &JointLimits,
        checker: &FciChecker<'_>,
        minimum_duration_s: f64,
    ) -> Result<StopPlan, StopError> {
        if !minimum_duration_s.is_finite()
            || minimum_duration_s < 0.0
            || ticks(minimum_duration_s) > self.capacity
        {
            return Err(StopError::BadDuration {
                duration_s: minimum_duration_s,
                capacity: self.capacity,
            });
        }
        let from = CommandedState::of(checker);
        check_finite(&from)?;
        let mut failures: [Option<RungFailure>; RUNGS] = [None, None, None, None, None];
        let configured = self.dynamics;
        for (i, rung) in StopRung::LADDER.into_iter().enumerate() {
            let hardest = if StopDynamics::HARDEST.is_harder_than(&configured) {
                StopDynamics::HARDEST
            } else {
                configured
            };
            let (dynamics, duration, sync) = match rung {
                StopRung::Synchronised => {
                    (configured, Some(minimum_duration_s), Synchronization::Time)
                }
                StopRung::SynchronisedHardest => {
                    (hardest, Some(minimum_duration_s), Synchronization::Time)
                }
                StopRung::TimeOptimal => (configured, None, Synchronization::Time),
                StopRung::TimeOptimalHardest => (hardest, None, Synchronization::Time),
                StopRung::Independent => (hardest, None, Synchronization::None),
            };
            let repeats = matches!(
                rung,
                StopRung::SynchronisedHardest | StopRung::TimeOptimalHardest
            ) && hardest == configured;
            if repeats {
                failures[i] = Some(RungFailure::SameAsEarlier);
                continue;
            }
            match self.attempt(limits, checker, &from, dynamics, duration, sync) {
                Ok(duration_s) => {
                    return Ok(StopPlan {
                        rung,
                        requested_duration_s: duration.unwrap_or(0.0),
                        duration_s,
                        samples: self.samples.len(),
                        failures,
                    });
                }
                Err(f) => failures[i] = Some(f),
            }
        }
        self.samples.clear();
        Err(StopError::NoSafeStop { failures })
    }

    fn set_input(
        &mut self,
        limits: &JointLimits,
        from: &CommandedState,
        dynamics: StopDynamics,
        minimum_duration_s: Option<f64>,
        past_jerk: &Joints,
    ) {
        let mut p = [0.0; JOINTS];
        let mut v = [0.0; JOINTS];
        let mut a = [0.0; JOINTS];
        let mut a_max = [0.0; JOINTS];
        let mut j_max = [0.0; JOINTS];
        for j in 0..JOINTS {
            // The cubic through the last three commanded samples with jerk `past_jerk` over
            // them (see the module docs).
            p[j] = from.q[j];
            v[j] = from.dq[j] + from.ddq[j] * DT / 2.0 + past_jerk[j] * DT * DT / 3.0;
            a[j] = from.ddq[j] + past_jerk[j] * DT;
            a_max[j] = dynamics.acceleration(limits, j);
            j_max[j] = dynamics.jerk(limits, j);
        }
        let input = &mut self.input;
        input.current_position = DataArrayOrVec::Stack(p);
        input.current_velocity = DataArrayOrVec::Stack(v);
        input.current_acceleration = DataArrayOrVec::Stack(a);
        input.max_acceleration = DataArrayOrVec::Stack(a_max);
        input.max_jerk = DataArrayOrVec::Stack(j_max);
        input.minimum_duration = minimum_duration_s;
    }

    /// One rung: calculate, sample into the buffer, verify. Returns the continuous duration.
    ///
    /// Two junctions are tried (module docs): the cubic (pass 2, seeded with the initial jerk of
    /// pass 1) and, if that does not verify, the parabola (pass 1 itself). The second guards
    /// against rsruckig returning a degenerate profile from the shifted junction state (seen:
    /// a 1e-19 s phase with 2.5e19 rad/s³ for a stretched velocity profile); the verification
    /// would reject such a profile either way.
    fn attempt(
        &mut self,
        limits: &JointLimits,
        checker: &FciChecker<'_>,
        from: &CommandedState,
        dynamics: StopDynamics,
        minimum_duration_s: Option<f64>,
        sync: Synchronization,
    ) -> Result<f64, RungFailure> {
        self.input.synchronization = sync;
        self.samples.clear();
        // Pass 1: from the parabola (no jerk over the last samples).
        self.set_input(limits, from, dynamics, minimum_duration_s, &[0.0; JOINTS]);
        self.otg
            .calculate(&self.input, &mut self.parabola)
            .map_err(|e| failure_of(&e))?;
        let mut jerk = DataArrayOrVec::Stack([0.0; JOINTS]);
        self.parabola.at_time(
            0.0,
            &mut None,
            &mut None,
            &mut None,
            &mut Some(&mut jerk),
            &mut None,
        );
        // Pass 2: from the cubic whose jerk over the last samples is that initial jerk (within
        // the stop's jerk limit), so the first stop sample brakes with the profile's jerk rather
        // than a sixth of it. The jerk is reduced where it would push the junction acceleration
        // past the larger of the current one and the stop's limit.
        let mut past_jerk = [0.0; JOINTS];
        for j in 0..JOINTS {
            let j_max = dynamics.jerk(limits, j);
            let wanted = if jerk[j].is_finite() {
                jerk[j].clamp(-j_max, j_max)
            } else {
                0.0
            };
            let bound = from.ddq[j].abs().max(dynamics.acceleration(limits, j));
            let a = (from.ddq[j] + wanted * DT).clamp(-bound, bound);
            past_jerk[j] = (a - from.ddq[j]) / DT;
        }
        self.set_input(limits, from, dynamics, minimum_duration_s, &past_jerk);
        let cubic = match self.otg.calculate(&self.input, &mut self.trajectory) {
            Ok(_) => sample_and_verify(
                &self.trajectory,
                &mut self.samples,
                self.capacity,
                checker,
                from,
            ),
            Err(e) => Err(failure_of(&e)),
        };
        match cubic {
            Ok(duration) => Ok(duration),
            Err(first) => sample_and_verify(
                &self.parabola,
                &mut self.samples,
                self.capacity,
                checker,
                from,
            )
            .map_err(|_| first),
        }
    }
}

/// Samples `trajectory` every tick into `samples` (up to `capacity`) and runs the samples and
/// the hold after them through a copy of `checker`. Returns the continuous duration; leaves the
/// buffer empty on failure.
fn sample_and_verify(
    trajectory: &Trajectory<JOINTS>,
    samples: &mut Vec<Joints>,
    capacity: usize,
    checker: &FciChecker<'_>,
    from: &CommandedState,
) -> Result<f64, RungFailure> {
    samples.clear();
    let duration = trajectory.get_duration();
    let n = ticks(duration);
    if n > capacity {
        return Err(RungFailure::TooLong {
            needed: n,
            capacity,
        });
    }
    let mut position = DataArrayOrVec::Stack([0.0; JOINTS]);
    let mut section = None;
    for m in 1..=n {
        trajectory.at_time(
            m as f64 * DT,
            &mut Some(&mut position),
            &mut None,
            &mut None,
            &mut None,
            &mut section,
        );
        let mut q = [0.0; JOINTS];
        q.copy_from_slice(&position);
        samples.push(q);
    }
    let mut trial = checker.clone();
    let mut first: Option<Violation> = None;
    let last = samples.last().copied().unwrap_or(from.q);
    for k in 0..n + STOP_TAIL {
        let q = if k < n { &samples[k] } else { &last };
        trial.step(q, k, true, &mut |v| {
            if first.is_none() {
                first = Some(v);
            }
        });
        if let Some(v) = first.take() {
            samples.clear();
            return Err(RungFailure::Violates(v));
        }
    }
    Ok(duration)
}

fn check_finite(from: &CommandedState) -> Result<(), StopError> {
    let finite = from
        .q
        .iter()
        .chain(from.dq.iter())
        .chain(from.ddq.iter())
        .all(|v| v.is_finite());
    if finite {
        Ok(())
    } else {
        Err(StopError::NotFinite)
    }
}

fn failure_of(e: &RuckigError) -> RungFailure {
    match e {
        RuckigError::ValidationError(_) => RungFailure::InvalidInput,
        RuckigError::CalculatorError(_) => RungFailure::NoProfile,
    }
}
