//! When an arm thread takes its hold anew from the arm: the arm is idle, still, at a commanded
//! position that is not the hold.
//!
//! The daemon holds an arm by streaming its last command. An arm that follows the stream is
//! moving (a hold is a motion at rest) at exactly that command. An arm that reports itself
//! **idle** at another commanded position is not following it, and never will: its controller
//! takes a motion only from its own commanded position (FCI's start-pose check,
//! `joint_position_motion_generator_start_pose_invalid`). That is the case of a controller that
//! restarted (idle at its initial pose) or that the arm process reconnected to (idle where it
//! was left), and of an arm recovered from an error after the daemon's stop moved the hold on.
//! Waiting does not help; the hold has to move to the arm.
//!
//! Only when the daemon is holding too (not streaming a plan, not stopping), and only once the
//! arm's commanded position has stood still for [`STILL_STATES`] fresh states, as when the arm
//! thread takes its first hold (an arm that just connected may still be settling). "Still" and
//! "at the hold" are within [`START_TOLERANCE`] (1e-9 rad) per joint, the tolerance a plan's
//! start has: franka-sim, recovered from a reflex, reports a commanded position that moves by
//! about 1e-20 rad from state to state (the arm process takes a setpoint that close to the
//! robot's own as its start, `bilbo_arm::await_hold`). What the
//! new hold must pass is the streamer's ([`bilbo_control_core::ArmStreamer::rehold`]): inside
//! the position limits. A position that fails is not tried again until the arm reports another
//! one, so a refusal is reported once.
//!
//! Pure and allocation-free: it runs on the 1 kHz path.

use bilbo_control_core::streamer::START_TOLERANCE;
use bilbo_shm_types::{ArmMode, ArmState, Joints};

/// Fresh states with the same commanded position before the hold moves there (the arm
/// thread's first hold waits for as many).
pub const STILL_STATES: u32 = 10;

/// The rule's state (see the module docs).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Rehold {
    /// The idle arm's commanded position, and for how many fresh states it stood still.
    idle_at: Option<(Joints, u32)>,
    /// The last position the streamer refused (not tried again).
    refused: Option<Joints>,
}

impl Rehold {
    /// Nothing seen yet.
    pub fn new() -> Rehold {
        Rehold::default()
    }

    /// A fresh state of the arm while the daemon holds at `hold` (`holding`: the streamer is
    /// in `Holding`): `Some(q)` when the hold is to be taken anew at `q`.
    pub fn observe(&mut self, state: &ArmState, hold: &Joints, holding: bool) -> Option<Joints> {
        let idle = state.mode == ArmMode::Idle.code();
        if !(holding && idle) || within(&state.q_commanded, hold) {
            self.idle_at = None;
            return None;
        }
        let q = state.q_commanded;
        if self.refused.is_some_and(|r| within(&q, &r)) {
            return None;
        }
        // Still: within the tolerance of where the run of states began.
        let (anchor, still) = match self.idle_at {
            Some((at, n)) if within(&q, &at) => (at, n + 1),
            _ => (q, 0),
        };
        self.idle_at = Some((anchor, still));
        if still < STILL_STATES {
            return None;
        }
        self.idle_at = None;
        // The newest: the closest to where the arm is commanded when the hold reaches it.
        Some(q)
    }

    /// The streamer refused a hold at `q`.
    pub fn refused(&mut self, q: Joints) {
        self.refused = Some(q);
    }
}

/// Why an arm does not follow the daemon's hold ([`not_following`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NotFollowing {
    /// Idle at a commanded position of its own.
    IdleElsewhere,
    /// Unavailable to motions: guiding mode, user stop, error recovery in progress.
    Unavailable,
    /// In a reflex.
    InError,
}

impl NotFollowing {
    /// Its code in [`crate::handoff::ArmShared::not_following`] (0: following).
    pub fn code(self) -> u8 {
        match self {
            NotFollowing::IdleElsewhere => 1,
            NotFollowing::Unavailable => 2,
            NotFollowing::InError => 3,
        }
    }

    /// The reason of `code`, `None` for 0 (following) or an unknown code.
    pub fn from_code(code: u8) -> Option<NotFollowing> {
        match code {
            1 => Some(NotFollowing::IdleElsewhere),
            2 => Some(NotFollowing::Unavailable),
            3 => Some(NotFollowing::InError),
            _ => None,
        }
    }

    /// What the operator is told.
    pub fn text(self) -> &'static str {
        match self {
            NotFollowing::IdleElsewhere => {
                "idle at a commanded position of its own (a restarted, reconnected or recovered \
                 robot, which the hold moves to once it stands still; or one outside the limits, \
                 which the daemon's fault names: move it inside by hand)"
            }
            NotFollowing::Unavailable => {
                "unavailable to motions (guiding mode, user stop or error recovery at the robot)"
            }
            NotFollowing::InError => "in a reflex (recover it: bilboctl recover)",
        }
    }
}

/// Whether, and why, the arm by its fresh `state` does not follow the daemon's hold at `hold`.
/// A plan verified from the hold would start where the arm is not commanded, or on an arm that
/// takes no motion: the robot's controller would refuse its first sample (FCI's start-pose
/// check), or the plan would stream to an arm that stays put. The plan gate refuses plans
/// meanwhile, so the refusal names the cause instead of the robot. An arm idle *at* the hold
/// follows it: every arm starts so, and takes the motion from its first setpoint.
pub fn not_following(state: &ArmState, hold: &Joints) -> Option<NotFollowing> {
    match ArmMode::from_code(state.mode) {
        Some(ArmMode::Idle) if !within(&state.q_commanded, hold) => {
            Some(NotFollowing::IdleElsewhere)
        }
        Some(ArmMode::Idle | ArmMode::Moving) => None,
        Some(ArmMode::Error) => Some(NotFollowing::InError),
        Some(ArmMode::Unavailable) | None => Some(NotFollowing::Unavailable),
    }
}

/// Whether `a` and `b` agree within [`START_TOLERANCE`] on every joint (a NaN never does).
fn within(a: &Joints, b: &Joints) -> bool {
    a.iter()
        .zip(b)
        .all(|(x, y)| (x - y).abs() <= START_TOLERANCE)
}

#[cfg(test)]
mod tests {
    use super::*;
    use bilbo_shm_types::{Arm, ArmBackend, RobotModelCode, WIRE_VERSION};

    const HOLD: Joints = [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785];
    const BACK: Joints = [0.1, -0.7, 0.05, -2.3, 0.0, 1.6, 0.8];

    fn state(mode: ArmMode, q_commanded: Joints) -> ArmState {
        ArmState {
            version: WIRE_VERSION,
            arm: Arm::Left.code(),
            mode: mode.code(),
            robot_model: RobotModelCode::Fr3.code(),
            backend: ArmBackend::Franka.code(),
            seq: 1,
            t_ns: 1,
            last_setpoint_seq: 0,
            error_flags: 0,
            q: q_commanded,
            dq: [0.0; 7],
            q_commanded,
        }
    }

    /// How many fresh states until the rule answers, up to 100.
    fn states_until(r: &mut Rehold, s: &ArmState, holding: bool) -> Option<(usize, Joints)> {
        (1..=100).find_map(|k| r.observe(s, &HOLD, holding).map(|q| (k, q)))
    }

    #[test]
    fn an_idle_arm_elsewhere_gets_the_hold_after_it_stood_still() {
        let mut r = Rehold::new();
        let (k, q) = states_until(&mut r, &state(ArmMode::Idle, BACK), true).unwrap();
        assert_eq!((k, q), (STILL_STATES as usize + 1, BACK));
    }

    #[test]
    fn a_commanded_position_that_moves_starts_the_count_again() {
        let mut r = Rehold::new();
        for _ in 0..STILL_STATES {
            assert_eq!(r.observe(&state(ArmMode::Idle, BACK), &HOLD, true), None);
        }
        let mut other = BACK;
        other[6] += 1e-6;
        assert_eq!(r.observe(&state(ArmMode::Idle, other), &HOLD, true), None);
        let (k, _) = states_until(&mut r, &state(ArmMode::Idle, other), true).unwrap();
        assert_eq!(k, STILL_STATES as usize);
    }

    #[test]
    fn an_arm_that_follows_the_stream_or_is_in_error_or_a_daemon_that_moves_is_left_alone() {
        let mut r = Rehold::new();
        // Following the hold (moving), at the hold, in error, or the daemon streaming/stopping.
        assert_eq!(
            states_until(&mut r, &state(ArmMode::Moving, BACK), true),
            None
        );
        assert_eq!(
            states_until(&mut r, &state(ArmMode::Idle, HOLD), true),
            None
        );
        assert_eq!(
            states_until(&mut r, &state(ArmMode::Error, BACK), true),
            None
        );
        assert_eq!(
            states_until(&mut r, &state(ArmMode::Idle, BACK), false),
            None
        );
    }

    #[test]
    fn a_commanded_position_that_trembles_below_the_tolerance_is_still_and_the_newest_is_held() {
        let mut r = Rehold::new();
        let mut got = None;
        for k in 0..=STILL_STATES {
            let mut q = BACK;
            q[0] = (k % 3) as f64 * 1e-20;
            got = r.observe(&state(ArmMode::Idle, q), &HOLD, true);
        }
        let mut newest = BACK;
        newest[0] = (STILL_STATES % 3) as f64 * 1e-20;
        assert_eq!(got, Some(newest));
        // And an arm within the tolerance of the hold is at the hold.
        let mut near = HOLD;
        near[3] += 1e-12;
        assert_eq!(
            states_until(&mut r, &state(ArmMode::Idle, near), true),
            None
        );
    }

    #[test]
    fn a_refused_position_is_not_tried_again_until_the_arm_reports_another() {
        let mut r = Rehold::new();
        let idle = state(ArmMode::Idle, BACK);
        assert!(states_until(&mut r, &idle, true).is_some());
        r.refused(BACK);
        assert_eq!(states_until(&mut r, &idle, true), None);
        let mut other = BACK;
        other[0] = 0.2;
        assert!(states_until(&mut r, &state(ArmMode::Idle, other), true).is_some());
    }

    #[test]
    fn an_arm_idle_off_the_hold_unavailable_or_in_error_does_not_follow_it() {
        let why = |mode, q| not_following(&state(mode, q), &HOLD);
        assert_eq!(why(ArmMode::Idle, BACK), Some(NotFollowing::IdleElsewhere));
        assert_eq!(
            why(ArmMode::Idle, HOLD),
            None,
            "idle at the hold: every arm starts so"
        );
        assert_eq!(why(ArmMode::Moving, BACK), None);
        assert_eq!(
            why(ArmMode::Unavailable, HOLD),
            Some(NotFollowing::Unavailable)
        );
        assert_eq!(why(ArmMode::Error, HOLD), Some(NotFollowing::InError));
        let mut nan = HOLD;
        nan[3] = f64::NAN;
        assert_eq!(why(ArmMode::Idle, nan), Some(NotFollowing::IdleElsewhere));
        for r in [
            NotFollowing::IdleElsewhere,
            NotFollowing::Unavailable,
            NotFollowing::InError,
        ] {
            assert_eq!(NotFollowing::from_code(r.code()), Some(r));
        }
        assert_eq!(NotFollowing::from_code(0), None);
    }
}
