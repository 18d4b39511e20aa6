//! When to stop both arms: the supervisor's pure decision (`docs/realtime.md`, "When both arms
//! stop").
//!
//! Every tick the supervisor thread gathers when it last saw each input (stamps on the loop's
//! monotonic clock) and asks [`check`] whether anything calls for the synchronised stop. Staleness
//! is judged from ages, not from duplicate counts (a blackboard read twice is not a lost sample),
//! with configurable bounds; a heartbeat that is not needed in the current phase has no bound
//! (`None`). A stamp that was never set, or that lies in the future of `now` (a mixed-up clock),
//! counts as stale: fail safe.
//!
//! Several reasons can hold at once; the one reported is the likeliest root cause, in this order:
//! an arm error, a stale arm state, a termination signal, the planner lost, perception lost, the
//! arms out of step. [`Supervisor`] latches the first reason until it is cleared, so a stop is
//! not "un-requested" when the input recovers mid-stop.

use serde::Serialize;

use crate::arm::ArmSide;

/// A termination signal the process received.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "UPPERCASE")]
pub enum TerminationSignal {
    /// SIGTERM (systemd stop).
    Sigterm,
    /// SIGINT (Ctrl-C).
    Sigint,
}

/// How stale an input is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Staleness {
    /// Never seen.
    Never,
    /// Stamped after `now` (clocks mixed up): not trusted.
    FromTheFuture {
        /// The stamp (ns).
        stamp_ns: u64,
    },
    /// Seen, but longer ago than the bound.
    Old {
        /// Its age (ns).
        age_ns: u64,
    },
}

/// When an input was last seen (ns on the loop's clock); `None`: never.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Default)]
pub struct Freshness {
    /// The stamp of the last good sample.
    pub last_seen_ns: Option<u64>,
}

impl Freshness {
    /// Seen at `ns`.
    pub fn seen_at(ns: u64) -> Self {
        Freshness {
            last_seen_ns: Some(ns),
        }
    }

    /// Stale at `now_ns` with respect to `bound_ns` (an age equal to the bound is still fresh).
    pub fn staleness(&self, now_ns: u64, bound_ns: u64) -> Option<Staleness> {
        match self.last_seen_ns {
            None => Some(Staleness::Never),
            Some(stamp_ns) if stamp_ns > now_ns => Some(Staleness::FromTheFuture { stamp_ns }),
            Some(stamp_ns) => {
                let age_ns = now_ns - stamp_ns;
                (age_ns > bound_ns).then_some(Staleness::Old { age_ns })
            }
        }
    }
}

/// The configurable bounds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct SupervisorBounds {
    /// Largest age of an arm's state (ns). Franka aborts after 20 lost packets (20 ms); the
    /// default 50 ms leaves room for a non-RT host's stalls (tens of ms) and is meant to be
    /// tightened on the robot PC.
    pub max_arm_state_age_ns: u64,
    /// Largest age of the planner's heartbeat (ns), when the planner is needed.
    pub max_planner_age_ns: Option<u64>,
    /// Largest age of perception's heartbeat (ns), when perception is needed.
    pub max_perception_age_ns: Option<u64>,
    /// Largest difference of the two arms' plan indices (samples): a skipped tick on one arm's
    /// thread delays that arm by one sample (see the streamer); both hold one bag.
    pub max_index_divergence: Option<u64>,
}

impl Default for SupervisorBounds {
    fn default() -> Self {
        SupervisorBounds {
            max_arm_state_age_ns: 50_000_000,
            max_planner_age_ns: Some(500_000_000),
            max_perception_age_ns: None,
            max_index_divergence: Some(20),
        }
    }
}

/// What the supervisor looks at on one tick.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct SupervisorInputs {
    /// The time of the check (ns, the loop's clock).
    pub now_ns: u64,
    /// Last good state sample per arm (index [`ArmSide::index`]).
    pub arm_state: [Freshness; 2],
    /// Error flags each arm reports (0: none; bits as on the wire).
    pub arm_error_flags: [u64; 2],
    /// Last planner heartbeat.
    pub planner: Freshness,
    /// Last perception heartbeat.
    pub perception: Freshness,
    /// A termination signal, if one was received.
    pub signal: Option<TerminationSignal>,
    /// The arms' current plan indices while both stream a plan.
    pub plan_indices: Option<[u64; 2]>,
}

/// Why both arms are being stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, thiserror::Error)]
#[serde(tag = "code", rename_all = "SCREAMING_SNAKE_CASE")]
pub enum StopReason {
    /// An arm reports an error.
    #[error("{arm} arm reports errors (flags {flags:#x})")]
    ArmError {
        /// Which arm.
        arm: ArmSide,
        /// Its error flags.
        flags: u64,
    },
    /// An arm's state is stale.
    #[error("{arm} arm state is stale ({staleness:?}, bound {bound_ns} ns)")]
    ArmStateStale {
        /// Which arm.
        arm: ArmSide,
        /// How stale.
        staleness: Staleness,
        /// The bound.
        bound_ns: u64,
    },
    /// SIGTERM or SIGINT.
    #[error("received {signal:?}")]
    Signal {
        /// Which signal.
        signal: TerminationSignal,
    },
    /// The planner's heartbeat is stale.
    #[error("planner lost ({staleness:?}, bound {bound_ns} ns)")]
    PlannerLost {
        /// How stale.
        staleness: Staleness,
        /// The bound.
        bound_ns: u64,
    },
    /// Perception's heartbeat is stale.
    #[error("perception lost ({staleness:?}, bound {bound_ns} ns)")]
    PerceptionLost {
        /// How stale.
        staleness: Staleness,
        /// The bound.
        bound_ns: u64,
    },
    /// The arms' plan indices drifted apart.
    #[error("arms out of step: left at sample {left}, right at {right} (bound {bound})")]
    ArmsOutOfStep {
        /// Left index.
        left: u64,
        /// Right index.
        right: u64,
        /// The bound.
        bound: u64,
    },
}

impl StopReason {
    /// A stable code for logs, the recording and `bilboctl --json`.
    pub fn code(&self) -> &'static str {
        match self {
            StopReason::ArmError { .. } => "ARM_ERROR",
            StopReason::ArmStateStale { .. } => "ARM_STATE_STALE",
            StopReason::Signal { .. } => "SIGNAL",
            StopReason::PlannerLost { .. } => "PLANNER_LOST",
            StopReason::PerceptionLost { .. } => "PERCEPTION_LOST",
            StopReason::ArmsOutOfStep { .. } => "ARMS_OUT_OF_STEP",
        }
    }
}

/// The stop reason for this tick, if any (priority order in the module docs).
pub fn check(bounds: &SupervisorBounds, inputs: &SupervisorInputs) -> Option<StopReason> {
    for arm in ArmSide::BOTH {
        let flags = inputs.arm_error_flags[arm.index()];
        if flags != 0 {
            return Some(StopReason::ArmError { arm, flags });
        }
    }
    for arm in ArmSide::BOTH {
        let bound_ns = bounds.max_arm_state_age_ns;
        if let Some(staleness) = inputs.arm_state[arm.index()].staleness(inputs.now_ns, bound_ns) {
            return Some(StopReason::ArmStateStale {
                arm,
                staleness,
                bound_ns,
            });
        }
    }
    if let Some(signal) = inputs.signal {
        return Some(StopReason::Signal { signal });
    }
    if let Some(bound_ns) = bounds.max_planner_age_ns
        && let Some(staleness) = inputs.planner.staleness(inputs.now_ns, bound_ns)
    {
        return Some(StopReason::PlannerLost {
            staleness,
            bound_ns,
        });
    }
    if let Some(bound_ns) = bounds.max_perception_age_ns
        && let Some(staleness) = inputs.perception.staleness(inputs.now_ns, bound_ns)
    {
        return Some(StopReason::PerceptionLost {
            staleness,
            bound_ns,
        });
    }
    if let (Some(bound), Some([left, right])) = (bounds.max_index_divergence, inputs.plan_indices)
        && left.abs_diff(right) > bound
    {
        return Some(StopReason::ArmsOutOfStep { left, right, bound });
    }
    None
}

/// How long both arms must have held, with the cause gone, before a latched fault clears: long
/// enough that a cause which flickers (a peer's heartbeat at its age bound) does not release the
/// arms between two of its stops.
pub const FAULT_CLEAR_NS: u64 = 1_000_000_000;

/// [`check`] with a latch: the first reason is kept until the stop is released
/// ([`Supervisor::release_stop`]) or [`Supervisor::clear`]ed.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Supervisor {
    bounds: SupervisorBounds,
    latched: Option<StopReason>,
    /// Since when the cause has been gone and both arms have held (while a stop is in force).
    clear_since_ns: Option<u64>,
}

/// What [`Supervisor::release_stop`] decided.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Release {
    /// The stop stays in force.
    Keep,
    /// The stop is over; `was_latched`: it had a latched fault, now cleared.
    Released {
        /// A fault was latched (and is cleared now).
        was_latched: bool,
    },
}

impl Supervisor {
    /// A supervisor with `bounds`.
    pub fn new(bounds: SupervisorBounds) -> Self {
        Supervisor {
            bounds,
            latched: None,
            clear_since_ns: None,
        }
    }

    /// The latched reason after looking at this tick's inputs.
    pub fn update(&mut self, inputs: &SupervisorInputs) -> Option<StopReason> {
        if self.latched.is_none() {
            self.latched = check(&self.bounds, inputs);
        }
        self.latched
    }

    /// The latched reason.
    pub fn latched(&self) -> Option<StopReason> {
        self.latched
    }

    /// Forgets the latched reason (after the operator acknowledged it and the arms are at rest).
    pub fn clear(&mut self) {
        self.latched = None;
        self.clear_since_ns = None;
    }

    /// A stop was requested (a fault, the operator, a plan refused at its start): the wait
    /// before it may be released starts again.
    pub fn stop_requested(&mut self) {
        self.clear_since_ns = None;
    }

    /// Called every cycle while a stop is in force: whether it may be released now. It may once
    /// the cause is gone ([`check`] finds nothing in `inputs`) and both arms hold
    /// (`arms_holding`) — at once when no fault is latched (an operator's abort), after
    /// [`FAULT_CLEAR_NS`] of both when one is. Releasing clears the latch.
    pub fn release_stop(&mut self, inputs: &SupervisorInputs, arms_holding: bool) -> Release {
        let cause_gone = check(&self.bounds, inputs).is_none();
        if !(cause_gone && arms_holding) {
            self.clear_since_ns = None;
            return Release::Keep;
        }
        let since = *self.clear_since_ns.get_or_insert(inputs.now_ns);
        let was_latched = self.latched.is_some();
        if was_latched && inputs.now_ns.saturating_sub(since) < FAULT_CLEAR_NS {
            return Release::Keep;
        }
        self.clear();
        Release::Released { was_latched }
    }

    /// Replaces the bounds (e.g. perception becomes needed when an episode starts).
    pub fn set_bounds(&mut self, bounds: SupervisorBounds) {
        self.bounds = bounds;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::clock::{Clock, SimClock};

    const MS: u64 = 1_000_000;

    fn bounds() -> SupervisorBounds {
        SupervisorBounds {
            max_arm_state_age_ns: 20 * MS,
            max_planner_age_ns: Some(200 * MS),
            max_perception_age_ns: Some(100 * MS),
            max_index_divergence: Some(5),
        }
    }

    /// Inputs with everything seen "now" on `clock`.
    fn fresh(clock: &SimClock) -> SupervisorInputs {
        let now = clock.now_ns();
        SupervisorInputs {
            now_ns: now,
            arm_state: [Freshness::seen_at(now); 2],
            arm_error_flags: [0; 2],
            planner: Freshness::seen_at(now),
            perception: Freshness::seen_at(now),
            signal: None,
            plan_indices: Some([100, 100]),
        }
    }

    #[test]
    fn a_latched_fault_is_released_only_after_its_cause_has_been_gone_and_the_arms_held_for_the_clear_time()
     {
        let clock = SimClock::new(0);
        let mut s = Supervisor::new(bounds());
        let mut stale = fresh(&clock);
        stale.arm_error_flags = [0, 1];
        assert!(s.update(&stale).is_some());
        // Cause still there: kept, however long.
        clock.advance_ns(5_000 * MS);
        stale.now_ns = clock.now_ns();
        assert_eq!(s.release_stop(&stale, true), Release::Keep);
        // Cause gone, arms holding: kept until the clear time has passed.
        assert_eq!(s.release_stop(&fresh(&clock), true), Release::Keep);
        clock.advance_ns(FAULT_CLEAR_NS - 1);
        assert_eq!(s.release_stop(&fresh(&clock), true), Release::Keep);
        // An arm that moves (or a new stop) starts the wait again.
        clock.advance_ns(1);
        assert_eq!(s.release_stop(&fresh(&clock), false), Release::Keep);
        assert_eq!(s.release_stop(&fresh(&clock), true), Release::Keep);
        s.stop_requested();
        clock.advance_ns(FAULT_CLEAR_NS - 1);
        assert_eq!(s.release_stop(&fresh(&clock), true), Release::Keep);
        clock.advance_ns(FAULT_CLEAR_NS);
        assert_eq!(
            s.release_stop(&fresh(&clock), true),
            Release::Released { was_latched: true }
        );
        assert_eq!(s.latched(), None);
    }

    #[test]
    fn a_stop_without_a_latched_fault_is_released_as_soon_as_both_arms_hold() {
        let clock = SimClock::new(0);
        let mut s = Supervisor::new(bounds());
        assert_eq!(s.release_stop(&fresh(&clock), false), Release::Keep);
        assert_eq!(
            s.release_stop(&fresh(&clock), true),
            Release::Released { was_latched: false }
        );
    }

    #[test]
    fn all_fresh_means_no_stop() {
        let clock = SimClock::new(10 * MS);
        assert_eq!(check(&bounds(), &fresh(&clock)), None);
    }

    #[test]
    fn a_stale_arm_state_stops_after_the_bound_not_before() {
        let clock = SimClock::new(1_000 * MS);
        let mut i = fresh(&clock);
        let seen = clock.now_ns();
        clock.advance_ns(20 * MS);
        i.now_ns = clock.now_ns();
        i.arm_state[0] = Freshness::seen_at(i.now_ns);
        i.arm_state[1] = Freshness::seen_at(seen);
        i.planner = Freshness::seen_at(i.now_ns);
        i.perception = Freshness::seen_at(i.now_ns);
        assert_eq!(
            check(&bounds(), &i),
            None,
            "an age equal to the bound is fresh"
        );
        clock.advance_ns(1);
        i.now_ns = clock.now_ns();
        assert_eq!(
            check(&bounds(), &i),
            Some(StopReason::ArmStateStale {
                arm: ArmSide::Right,
                staleness: Staleness::Old {
                    age_ns: 20 * MS + 1
                },
                bound_ns: 20 * MS
            })
        );
        // Never seen and stamped in the future are stale too.
        i.arm_state[1] = Freshness::default();
        assert!(matches!(
            check(&bounds(), &i),
            Some(StopReason::ArmStateStale {
                staleness: Staleness::Never,
                ..
            })
        ));
        i.arm_state[1] = Freshness::seen_at(i.now_ns + 1);
        assert!(matches!(
            check(&bounds(), &i),
            Some(StopReason::ArmStateStale {
                staleness: Staleness::FromTheFuture { .. },
                ..
            })
        ));
    }

    #[test]
    fn an_arm_error_stops_and_outranks_everything_else() {
        let clock = SimClock::new(0);
        let mut i = fresh(&clock);
        i.arm_error_flags[1] = 0b100;
        i.signal = Some(TerminationSignal::Sigterm);
        i.arm_state[0] = Freshness::default();
        let r = check(&bounds(), &i).unwrap();
        assert_eq!(
            r,
            StopReason::ArmError {
                arm: ArmSide::Right,
                flags: 4
            }
        );
        assert_eq!(r.code(), "ARM_ERROR");
    }

    #[test]
    fn signals_stop() {
        let clock = SimClock::new(0);
        for signal in [TerminationSignal::Sigterm, TerminationSignal::Sigint] {
            let mut i = fresh(&clock);
            i.signal = Some(signal);
            assert_eq!(check(&bounds(), &i), Some(StopReason::Signal { signal }));
        }
    }

    #[test]
    fn heartbeat_loss_of_planner_and_perception_with_sim_clock_ages() {
        let clock = SimClock::new(5_000 * MS);
        let start = fresh(&clock);
        // 150 ms later, arms still fresh: perception (100 ms) is lost, the planner (200) not.
        clock.advance_ns(150 * MS);
        let mut i = start;
        i.now_ns = clock.now_ns();
        i.arm_state = [Freshness::seen_at(i.now_ns); 2];
        let r = check(&bounds(), &i).unwrap();
        assert_eq!(
            r,
            StopReason::PerceptionLost {
                staleness: Staleness::Old { age_ns: 150 * MS },
                bound_ns: 100 * MS
            }
        );
        assert_eq!(r.code(), "PERCEPTION_LOST");
        // Perception not needed: no stop until the planner is 200 ms old.
        let mut b = bounds();
        b.max_perception_age_ns = None;
        assert_eq!(check(&b, &i), None);
        clock.advance_ns(51 * MS);
        i.now_ns = clock.now_ns();
        i.arm_state = [Freshness::seen_at(i.now_ns); 2];
        let r = check(&b, &i).unwrap();
        assert_eq!(r.code(), "PLANNER_LOST");
        assert!(r.to_string().contains("planner lost"), "{r}");
        b.max_planner_age_ns = None;
        assert_eq!(check(&b, &i), None);
    }

    #[test]
    fn arms_out_of_step() {
        let clock = SimClock::new(0);
        let mut i = fresh(&clock);
        i.plan_indices = Some([105, 100]);
        assert_eq!(check(&bounds(), &i), None);
        i.plan_indices = Some([100, 106]);
        assert_eq!(
            check(&bounds(), &i),
            Some(StopReason::ArmsOutOfStep {
                left: 100,
                right: 106,
                bound: 5
            })
        );
    }

    #[test]
    fn the_supervisor_latches_the_first_reason() {
        let clock = SimClock::new(0);
        let mut s = Supervisor::new(bounds());
        assert_eq!(s.update(&fresh(&clock)), None);
        let mut i = fresh(&clock);
        i.signal = Some(TerminationSignal::Sigint);
        let first = s.update(&i);
        assert!(matches!(first, Some(StopReason::Signal { .. })));
        // The input recovers; the stop stays requested; a later error does not replace it.
        let mut later = fresh(&clock);
        later.arm_error_flags[0] = 1;
        assert_eq!(s.update(&later), first);
        s.clear();
        assert_eq!(s.update(&fresh(&clock)), None);
        let json = serde_json::to_string(&first.unwrap()).unwrap();
        assert!(json.contains("\"SIGNAL\""), "{json}");
    }
}
