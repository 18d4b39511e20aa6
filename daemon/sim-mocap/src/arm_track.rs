//! One arm's published states as this source reads them: which are new, which are valid, and
//! the last few, so the two arms can be compared at one instant.
//!
//! The arm writes its [`ArmState`] into its blackboard every 1 ms; this source reads the
//! blackboard on its own 1 kHz loop, so a read may see the same state again (same `seq`: nothing
//! new), skip one, or catch a state just written. The state's own stamp `t_ns` (CLOCK_MONOTONIC,
//! when the arm measured it) is the time that belongs to its `q`, not the time of the read: the
//! read's jitter would otherwise go straight into the speeds the bag computes. Everything read is
//! untrusted: a state that fails [`ArmState::validate_for`], claims a time later than now, or does
//! not advance in time is counted and skipped, never used.

use bilbo_shm_types::{Arm, ArmState, Joints, WireError};

/// An arm whose newest state is older than this (ns) is stale: the source reports
/// [`bilbo_shm_types::HealthStatus::Degraded`] (100 ms: a hundred missed arm ticks).
pub const STALE_ARM_STATE_NS: u64 = 100_000_000;

/// How far (ns) a state's stamp may lie ahead of the reader's clock: the reader takes "now"
/// before it reads, so an arm that measures and writes in between is legitimately a little
/// ahead. One arm period.
pub const FUTURE_TOLERANCE_NS: u64 = 1_000_000;

/// How many recent states each arm keeps (32 ms when read at 1 kHz): enough to find both arms
/// at one instant when their loops run out of phase or one of them is up to
/// [`crate::MAX_ARM_SKEW_NS`] behind.
pub const RECENT_STATES: usize = 32;

/// The widest span (ns) of three states that [`ArmTrack::q_at`] fits a parabola through
/// (5 ms: a missed read or two); wider gaps are bridged by a straight line, which cannot
/// overshoot.
pub const QUADRATIC_SPAN_NS: u64 = 5_000_000;

/// `q` at `t_ns` on the straight line through two states.
fn line(a: &TimedJoints, b: &TimedJoints, t_ns: u64) -> Joints {
    let s = (t_ns - a.t_ns) as f64 / (b.t_ns - a.t_ns) as f64;
    let mut q = a.q;
    for j in 0..q.len() {
        q[j] += s * (b.q[j] - a.q[j]);
    }
    q
}

/// `q` at `t_ns` on the parabola through three states (stamps strictly increasing).
fn parabola([a, b, c]: [&TimedJoints; 3], t_ns: u64) -> Joints {
    // Times relative to t (ns, exact in f64 at these spans).
    let rel = |s: &TimedJoints| s.t_ns as f64 - t_ns as f64;
    let (x0, x1, x2) = (rel(a), rel(b), rel(c));
    let w0 = x1 * x2 / ((x0 - x1) * (x0 - x2));
    let w1 = x0 * x2 / ((x1 - x0) * (x1 - x2));
    let w2 = x0 * x1 / ((x2 - x0) * (x2 - x1));
    let mut q = [0.0; 7];
    for j in 0..q.len() {
        q[j] = w0 * a.q[j] + w1 * b.q[j] + w2 * c.q[j];
    }
    q
}

/// A state's measured joint positions and when they were measured.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TimedJoints {
    /// When the arm measured them (CLOCK_MONOTONIC, ns).
    pub t_ns: u64,
    /// Measured joint positions (rad).
    pub q: Joints,
}

/// What became of one read of an arm's blackboard.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Offer {
    /// A new, valid state: taken.
    New,
    /// The same `seq` as the last read: nothing new.
    Repeat,
    /// The blackboard still holds its placeholder: the arm has not measured anything yet.
    Unset,
    /// The state failed validation (skipped, counted).
    Invalid(WireError),
    /// The stamp lies ahead of the reader's clock by more than [`FUTURE_TOLERANCE_NS`]: not a
    /// measurement of this host's CLOCK_MONOTONIC (skipped, counted).
    FromTheFuture {
        /// The state's stamp (ns).
        t_ns: u64,
        /// The reader's clock (ns).
        now_ns: u64,
    },
    /// A new `seq` whose stamp is not later than the newest state taken (skipped, counted).
    OutOfOrder {
        /// The state's stamp (ns).
        t_ns: u64,
        /// The newest state's stamp (ns).
        newest_t_ns: u64,
    },
}

impl Offer {
    /// The state was rejected (invalid, from the future, out of order).
    pub fn is_rejection(&self) -> bool {
        matches!(
            self,
            Offer::Invalid(_) | Offer::FromTheFuture { .. } | Offer::OutOfOrder { .. }
        )
    }
}

/// How one arm's reads went so far.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct ArmCounts {
    /// New valid states taken.
    pub accepted: u64,
    /// States that failed validation.
    pub invalid: u64,
    /// States stamped in the future.
    pub from_the_future: u64,
    /// States that did not advance in time.
    pub out_of_order: u64,
    /// Times the `seq` went backwards (the arm process restarted; its new states are taken).
    pub restarts: u64,
}

impl ArmCounts {
    /// All rejected states.
    pub fn rejected(&self) -> u64 {
        self.invalid + self.from_the_future + self.out_of_order
    }
}

/// One arm's recent valid states.
#[derive(Debug, Clone)]
pub struct ArmTrack {
    arm: Arm,
    last_seen_seq: Option<u64>,
    last_accepted_seq: Option<u64>,
    /// A ring of the newest states, `newest` its latest slot.
    recent: [TimedJoints; RECENT_STATES],
    len: usize,
    newest: usize,
    counts: ArmCounts,
}

impl ArmTrack {
    /// A track of `arm` with no state yet.
    pub fn new(arm: Arm) -> Self {
        ArmTrack {
            arm,
            last_seen_seq: None,
            last_accepted_seq: None,
            recent: [TimedJoints {
                t_ns: 0,
                q: [0.0; 7],
            }; RECENT_STATES],
            len: 0,
            newest: 0,
            counts: ArmCounts::default(),
        }
    }

    /// Which arm.
    pub fn arm(&self) -> Arm {
        self.arm
    }

    /// Takes one read of the arm's blackboard at `now_ns`.
    pub fn offer(&mut self, state: &ArmState, now_ns: u64) -> Offer {
        if self.last_seen_seq == Some(state.seq) {
            return Offer::Repeat;
        }
        // Each new seq is judged once, whatever the verdict.
        self.last_seen_seq = Some(state.seq);
        if let Err(e) = state.validate_for(self.arm) {
            self.counts.invalid += 1;
            return Offer::Invalid(e);
        }
        if state.is_unset() {
            return Offer::Unset;
        }
        if state.t_ns > now_ns.saturating_add(FUTURE_TOLERANCE_NS) {
            self.counts.from_the_future += 1;
            return Offer::FromTheFuture {
                t_ns: state.t_ns,
                now_ns,
            };
        }
        if let Some(newest) = self.newest()
            && state.t_ns <= newest.t_ns
        {
            self.counts.out_of_order += 1;
            return Offer::OutOfOrder {
                t_ns: state.t_ns,
                newest_t_ns: newest.t_ns,
            };
        }
        if self.last_accepted_seq.is_some_and(|s| state.seq < s) {
            self.counts.restarts += 1;
        }
        self.last_accepted_seq = Some(state.seq);
        self.push(TimedJoints {
            t_ns: state.t_ns,
            q: state.q,
        });
        self.counts.accepted += 1;
        Offer::New
    }

    fn push(&mut self, s: TimedJoints) {
        self.newest = if self.len == 0 {
            0
        } else {
            (self.newest + 1) % RECENT_STATES
        };
        self.recent[self.newest] = s;
        self.len = (self.len + 1).min(RECENT_STATES);
    }

    /// The `back`-th newest state (0: the newest).
    fn back(&self, back: usize) -> Option<&TimedJoints> {
        (back < self.len)
            .then(|| &self.recent[(self.newest + RECENT_STATES - back) % RECENT_STATES])
    }

    /// The newest valid state.
    pub fn newest(&self) -> Option<TimedJoints> {
        self.back(0).copied()
    }

    /// The newest kept state measured at or before `t_ns`.
    pub fn newest_until(&self, t_ns: u64) -> Option<TimedJoints> {
        (0..self.len)
            .filter_map(|back| self.back(back))
            .find(|s| s.t_ns <= t_ns)
            .copied()
    }

    /// The joint positions at `t_ns`, from the recent states around it: through the two
    /// around it and the one before them (a parabola, Lagrange), or linearly between the two
    /// when there is no earlier one or the three span more than [`QUADRATIC_SPAN_NS`]; the
    /// newest state's after it (an arm is taken to stand where it last was). `None` before the
    /// oldest state kept (nothing is known of the arm then) or before the first state.
    ///
    /// Why a parabola: a read that misses one of the arm's states leaves a 2 ms gap, and a
    /// straight line across it during a fling is off by micrometres — which the bag's second
    /// difference (its acceleration) would see as metres per second squared. The parabola's
    /// error is of third order (the jerk), a thousand times smaller.
    pub fn q_at(&self, t_ns: u64) -> Option<Joints> {
        let newest = self.back(0)?;
        if t_ns >= newest.t_ns {
            return Some(newest.q);
        }
        let mut later = newest;
        for back in 1..self.len {
            let Some(earlier) = self.back(back) else {
                break;
            };
            if t_ns >= earlier.t_ns {
                // earlier.t_ns <= t_ns < later.t_ns, and stamps strictly increase.
                let before = self
                    .back(back + 1)
                    .filter(|b| later.t_ns - b.t_ns <= QUADRATIC_SPAN_NS);
                return Some(match before {
                    Some(b) => parabola([b, earlier, later], t_ns),
                    None => line(earlier, later, t_ns),
                });
            }
            later = earlier;
        }
        None
    }

    /// How old the newest state is at `now_ns` (ns); `None` before the first state.
    pub fn age_ns(&self, now_ns: u64) -> Option<u64> {
        self.newest().map(|s| now_ns.saturating_sub(s.t_ns))
    }

    /// The newest state is at most [`STALE_ARM_STATE_NS`] old at `now_ns`.
    pub fn is_fresh(&self, now_ns: u64) -> bool {
        self.age_ns(now_ns).is_some_and(|a| a <= STALE_ARM_STATE_NS)
    }

    /// How the reads went so far.
    pub fn counts(&self) -> ArmCounts {
        self.counts
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use bilbo_shm_types::{ArmBackend, ArmMode, RobotModelCode, WIRE_VERSION};

    const MS: u64 = 1_000_000;

    fn state(arm: Arm, seq: u64, t_ns: u64, q0: f64) -> ArmState {
        let mut q = [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785];
        q[0] = q0;
        ArmState {
            version: WIRE_VERSION,
            arm: arm.code(),
            mode: ArmMode::Idle.code(),
            robot_model: RobotModelCode::Fer.code(),
            backend: ArmBackend::Sim.code(),
            seq,
            t_ns,
            last_setpoint_seq: 0,
            error_flags: 0,
            q,
            dq: [0.0; 7],
            q_commanded: q,
        }
    }

    #[test]
    fn new_states_are_taken_once_and_repeats_are_not_new() {
        let mut t = ArmTrack::new(Arm::Left);
        assert_eq!(t.offer(&ArmState::unset(Arm::Left), 0), Offer::Unset);
        assert_eq!(t.newest(), None);
        let s = state(Arm::Left, 1, 10 * MS, 0.1);
        assert_eq!(t.offer(&s, 10 * MS), Offer::New);
        assert_eq!(t.offer(&s, 11 * MS), Offer::Repeat);
        assert_eq!(
            t.offer(&state(Arm::Left, 2, 11 * MS, 0.2), 11 * MS),
            Offer::New
        );
        assert_eq!(t.newest().unwrap().q[0], 0.2);
        assert_eq!(t.counts().accepted, 2);
        assert_eq!(t.counts().rejected(), 0);
    }

    #[test]
    fn bad_states_are_counted_once_and_never_used() {
        let mut t = ArmTrack::new(Arm::Left);
        t.offer(&state(Arm::Left, 1, 10 * MS, 0.1), 10 * MS);
        let mut nan = state(Arm::Left, 2, 11 * MS, 0.2);
        nan.q[3] = f64::NAN;
        let o = t.offer(&nan, 11 * MS);
        assert!(matches!(o, Offer::Invalid(_)) && o.is_rejection(), "{o:?}");
        // The same bad state read again is not counted again.
        assert_eq!(t.offer(&nan, 12 * MS), Offer::Repeat);
        // The other arm's state on this arm's blackboard.
        assert!(matches!(
            t.offer(&state(Arm::Right, 3, 12 * MS, 0.3), 12 * MS),
            Offer::Invalid(_)
        ));
        // A stamp from the future, and one that does not advance.
        assert_eq!(
            t.offer(&state(Arm::Left, 4, 20 * MS, 0.4), 12 * MS),
            Offer::FromTheFuture {
                t_ns: 20 * MS,
                now_ns: 12 * MS
            }
        );
        assert_eq!(
            t.offer(&state(Arm::Left, 5, 10 * MS, 0.5), 13 * MS),
            Offer::OutOfOrder {
                t_ns: 10 * MS,
                newest_t_ns: 10 * MS
            }
        );
        // Within the tolerance a stamp a little ahead of the reader is fine.
        assert_eq!(
            t.offer(&state(Arm::Left, 6, 14 * MS, 0.6), 13 * MS + 1),
            Offer::New
        );
        let c = t.counts();
        assert_eq!(
            (c.accepted, c.invalid, c.from_the_future, c.out_of_order),
            (2, 2, 1, 1)
        );
        assert_eq!(t.newest().unwrap().q[0], 0.6);
    }

    #[test]
    fn a_restarted_arm_s_new_stream_is_taken_and_counted() {
        let mut t = ArmTrack::new(Arm::Right);
        t.offer(&state(Arm::Right, 500, 10 * MS, 0.1), 10 * MS);
        assert_eq!(
            t.offer(&state(Arm::Right, 1, 50 * MS, 0.2), 50 * MS),
            Offer::New
        );
        assert_eq!(t.counts().restarts, 1);
        assert_eq!(t.newest().unwrap().t_ns, 50 * MS);
    }

    #[test]
    fn positions_between_states_are_interpolated_in_time() {
        let mut t = ArmTrack::new(Arm::Left);
        assert_eq!(t.q_at(0), None);
        for k in 0..40u64 {
            // q0 = 0.01 rad per ms; only every other ms seen.
            let o = t.offer(
                &state(Arm::Left, k + 1, 2 * k * MS, 0.02 * k as f64),
                2 * k * MS,
            );
            assert_eq!(o, Offer::New);
        }
        // Inside the kept states: exact for a linear motion.
        let q = t.q_at(35 * MS + MS / 2).unwrap();
        assert!((q[0] - 0.355).abs() < 1e-12, "{q:?}");
        // After the newest: the newest (the arm is where it last was).
        assert!((t.q_at(90 * MS).unwrap()[0] - 0.78).abs() < 1e-12);
        assert!((t.q_at(78 * MS).unwrap()[0] - 0.78).abs() < 1e-12);
        // The oldest kept one (32 kept: 16..78 ms), and nothing before it.
        assert!((t.q_at(16 * MS).unwrap()[0] - 0.16).abs() < 1e-12);
        assert_eq!(t.q_at(16 * MS - 1), None);
        assert_eq!(t.newest_until(35 * MS).unwrap().t_ns, 34 * MS);
        assert_eq!(t.newest_until(34 * MS).unwrap().t_ns, 34 * MS);
        assert_eq!(t.newest_until(15 * MS), None);
    }

    #[test]
    fn a_missed_state_is_bridged_by_a_parabola_exact_for_constant_acceleration() {
        let mut t = ArmTrack::new(Arm::Left);
        // q0 = 5 t² (rad, t in s): constant acceleration; the state at 3 ms is missed.
        let q0 = |ms: u64| 5.0 * (ms as f64 * 1e-3).powi(2);
        for (seq, ms) in [(1, 1), (2, 2), (4, 4), (5, 5)] {
            assert_eq!(
                t.offer(&state(Arm::Left, seq, ms * MS, q0(ms)), ms * MS),
                Offer::New
            );
        }
        let at = 3 * MS + MS / 3;
        let exact = 5.0 * (at as f64 * 1e-9).powi(2);
        assert!((t.q_at(at).unwrap()[0] - exact).abs() < 1e-15);
        // Further apart than the span: a straight line between the two around it.
        let mut sparse = ArmTrack::new(Arm::Left);
        for (seq, ms) in [(1, 0), (2, 10), (3, 20)] {
            sparse.offer(&state(Arm::Left, seq, ms * MS, q0(ms)), ms * MS);
        }
        let mid = sparse.q_at(15 * MS).unwrap()[0];
        assert!((mid - 0.5 * (q0(10) + q0(20))).abs() < 1e-15);
    }

    #[test]
    fn freshness_is_the_newest_state_s_age() {
        let mut t = ArmTrack::new(Arm::Left);
        assert!(!t.is_fresh(0));
        t.offer(&state(Arm::Left, 1, 10 * MS, 0.1), 10 * MS);
        assert!(t.is_fresh(10 * MS + STALE_ARM_STATE_NS));
        assert!(!t.is_fresh(10 * MS + STALE_ARM_STATE_NS + 1));
        assert_eq!(t.age_ns(15 * MS), Some(5 * MS));
    }
}
