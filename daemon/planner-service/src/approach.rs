//! The slow approach: from where the arms are to the fling's first sample, slowly enough that
//! the bag does not take it for a fling.
//!
//! The bag hangs from the two grippers, so what it feels is their midpoint (the rim's centre):
//! a motion whose midpoint peaks above the bag's fling threshold counts as a (weak) fling
//! (`bilbo-surrogate`: `fling_min_speed_m_s` = 0.25 m/s by default; quasi-static moves must stay
//! below it). The approach is [`bilbo_motion_planning::plan_joint_move`] — one synchronised,
//! jerk-limited straight line in joint space for both arms, verified against each arm's own
//! limits — and its midpoint speed is measured by forward kinematics of every 1 ms sample.
//!
//! If the midpoint is too fast, the move is slowed by time scaling: the velocity, acceleration
//! and jerk fractions are multiplied by `k`, `k²` and `k³` (`k < 1`), which gives the same path
//! traversed `1/k` times slower (the time-optimal rest-to-rest profile under limits scaled like
//! that is the time-scaled one), so the peak midpoint speed scales by `k`. The profile's length
//! is rounded to whole milliseconds, so the result is measured again, and scaled again if needed.

use bilbo_config::JointLimits;
use bilbo_motion_planning::{GripperFrames, MoveError, MoveSettings, plan_joint_move};
use bilbo_shm_types::PlanStatus;
use bilbo_trajectory::{DT, Joints, RestTolerance};

use crate::error::move_error_status;

/// The approach's midpoint speed must stay below this (m/s), with margin to the bag's fling
/// threshold (0.25 m/s).
pub const MIDPOINT_SPEED_BOUND_M_S: f64 = 0.2;

/// How many times the move is re-timed before the approach is given up.
const MAX_ATTEMPTS: usize = 8;

/// Each re-timing aims this much below the target, so rounding to whole milliseconds does not
/// land just above it.
const RETIME_MARGIN: f64 = 0.98;

/// How the approach is timed.
#[derive(Debug, Clone, PartialEq)]
pub struct ApproachSettings {
    /// The joint move's fractions of each arm's limits before any slowing down (the refinement
    /// keys are not used).
    pub moves: MoveSettings,
    /// The midpoint's speed the approach must not exceed (m/s), in (0, [`MIDPOINT_SPEED_BOUND_M_S`]].
    pub max_midpoint_speed_m_s: f64,
}

impl Default for ApproachSettings {
    fn default() -> Self {
        ApproachSettings {
            moves: MoveSettings::default(),
            // Three quarters of the bound: clearly quasi-static.
            max_midpoint_speed_m_s: 0.15,
        }
    }
}

/// Why the approach could not be planned.
#[derive(Debug, Clone, thiserror::Error)]
pub enum ApproachError {
    /// The speed target is outside (0, [`MIDPOINT_SPEED_BOUND_M_S`]].
    #[error(
        "max_midpoint_speed_m_s = {0} m/s: must be positive and at most \
         {MIDPOINT_SPEED_BOUND_M_S} m/s"
    )]
    InvalidSpeed(f64),
    /// The joint move itself failed.
    #[error(transparent)]
    Move(#[from] MoveError),
    /// Re-timing did not bring the midpoint below the target.
    #[error(
        "the grippers' midpoint still peaks at {peak_m_s:.4} m/s (target {target_m_s} m/s) \
         after {attempts} re-timings"
    )]
    TooFast {
        /// The last peak (m/s).
        peak_m_s: f64,
        /// The target (m/s).
        target_m_s: f64,
        /// Re-timings tried.
        attempts: usize,
    },
}

impl ApproachError {
    /// The reply status of this failure.
    pub fn status(&self) -> PlanStatus {
        match self {
            ApproachError::Move(e) => move_error_status(e),
            ApproachError::InvalidSpeed(_) | ApproachError::TooFast { .. } => {
                PlanStatus::PlanningFailed
            }
        }
    }
}

/// A planned approach: both arms' positions (first = start, last = goal, exactly), and what it
/// measured.
#[derive(Debug, Clone, PartialEq)]
pub struct Approach {
    /// Left arm positions (1 kHz).
    pub left: Vec<Joints>,
    /// Right arm positions (1 kHz).
    pub right: Vec<Joints>,
    /// The largest midpoint speed between two samples (m/s).
    pub peak_midpoint_speed_m_s: f64,
    /// The joint move's velocity fraction that was used (the others scaled alike).
    pub velocity_fraction: f64,
}

/// The grippers' midpoint (world, m) at one sample.
fn midpoint(frames: &GripperFrames, left: &Joints, right: &Joints) -> [f64; 3] {
    let l = frames.tcp_in_world(0, left).translation;
    let r = frames.tcp_in_world(1, right).translation;
    [0.5 * (l.x + r.x), 0.5 * (l.y + r.y), 0.5 * (l.z + r.z)]
}

/// The midpoint's speed between consecutive samples (m/s; one value fewer than samples),
/// from forward kinematics of both arms. The halves must have the same length (the shorter
/// one bounds the result).
pub fn midpoint_speeds(frames: &GripperFrames, left: &[Joints], right: &[Joints]) -> Vec<f64> {
    let points: Vec<[f64; 3]> = left
        .iter()
        .zip(right)
        .map(|(l, r)| midpoint(frames, l, r))
        .collect();
    points
        .windows(2)
        .map(|w| {
            let d = [w[1][0] - w[0][0], w[1][1] - w[0][1], w[1][2] - w[0][2]];
            (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt() / DT
        })
        .collect()
}

/// The largest of [`midpoint_speeds`] (0 for fewer than two samples; NaN propagates).
pub fn peak_midpoint_speed(frames: &GripperFrames, left: &[Joints], right: &[Joints]) -> f64 {
    midpoint_speeds(frames, left, right)
        .into_iter()
        .fold(0.0, |a: f64, v| {
            if v.is_nan() || a.is_nan() {
                f64::NAN
            } else {
                a.max(v)
            }
        })
}

/// The slow approach of both arms from `start` (at rest) to `goal` (the fling's first sample),
/// each arm within its own `limits`, the grippers' midpoint never faster than
/// `settings.max_midpoint_speed_m_s`.
///
/// # Errors
/// [`ApproachError::InvalidSpeed`], [`ApproachError::Move`] (the joint move's own error: an
/// invalid start or goal, a verification failure, a move over 120 s...),
/// [`ApproachError::TooFast`].
pub fn plan_approach(
    start: [Joints; 2],
    goal: [Joints; 2],
    limits: [&JointLimits; 2],
    frames: &GripperFrames,
    settings: &ApproachSettings,
    rest: RestTolerance,
) -> Result<Approach, ApproachError> {
    let target = settings.max_midpoint_speed_m_s;
    if !(target.is_finite() && target > 0.0 && target <= MIDPOINT_SPEED_BOUND_M_S) {
        return Err(ApproachError::InvalidSpeed(target));
    }
    let mut moves = settings.moves.clone();
    let mut peak = f64::NAN;
    for _ in 0..=MAX_ATTEMPTS {
        let [left, right] = plan_joint_move(start, goal, limits, &moves, rest)?;
        peak = peak_midpoint_speed(frames, &left.positions, &right.positions);
        if peak <= target {
            return Ok(Approach {
                left: left.positions,
                right: right.positions,
                peak_midpoint_speed_m_s: peak,
                velocity_fraction: moves.joint_velocity_fraction,
            });
        }
        if !peak.is_finite() {
            break;
        }
        let k = RETIME_MARGIN * target / peak;
        moves.joint_velocity_fraction *= k;
        moves.joint_acceleration_fraction *= k * k;
        moves.joint_jerk_fraction *= k * k * k;
    }
    Err(ApproachError::TooFast {
        peak_m_s: peak,
        target_m_s: target,
        attempts: MAX_ATTEMPTS,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn setup() -> (bilbo_config::BilboConfig, GripperFrames, [JointLimits; 2]) {
        let config = bilbo_config::defaults().unwrap();
        let frames = GripperFrames::from_config(&config).unwrap();
        let (l, r) = config.arm_limits();
        (config, frames, [l, r])
    }

    #[test]
    fn a_long_move_is_slowed_until_the_midpoint_stays_below_the_target() {
        let (config, frames, limits) = setup();
        let start = [config.arms.left.start_q, config.arms.right.start_q];
        let mut goal = start;
        // Both elbows open by 0.8 rad: the grippers rise together, and at the default
        // fractions the midpoint peaks at about 0.32 m/s — a fling to the bag.
        goal[0][3] += 0.8;
        goal[1][3] += 0.8;
        let rest = bilbo_motion_planning::rest_tolerance(&config);
        let fast = plan_joint_move(
            start,
            goal,
            [&limits[0], &limits[1]],
            &MoveSettings::default(),
            rest,
        )
        .unwrap();
        let fast_peak = peak_midpoint_speed(&frames, &fast[0].positions, &fast[1].positions);
        assert!(
            fast_peak > 0.25,
            "the default move must be too fast for this test: {fast_peak}"
        );

        let settings = ApproachSettings::default();
        let a = plan_approach(
            start,
            goal,
            [&limits[0], &limits[1]],
            &frames,
            &settings,
            rest,
        )
        .unwrap();
        assert!(
            a.peak_midpoint_speed_m_s <= 0.15,
            "{}",
            a.peak_midpoint_speed_m_s
        );
        // Not slowed more than needed: within the re-timing margin and rounding of the target.
        assert!(
            a.peak_midpoint_speed_m_s > 0.9 * 0.15,
            "{}",
            a.peak_midpoint_speed_m_s
        );
        assert!(a.velocity_fraction < MoveSettings::default().joint_velocity_fraction);
        assert_eq!(a.left[0], start[0]);
        assert_eq!(a.right[0], start[1]);
        assert_eq!(*a.left.last().unwrap(), goal[0]);
        assert_eq!(*a.right.last().unwrap(), goal[1]);
        assert_eq!(a.left.len(), a.right.len());
        assert!(a.left.len() > fast[0].len());
        // The measured peak is the peak of the returned samples.
        let again = peak_midpoint_speed(&frames, &a.left, &a.right);
        assert_eq!(again, a.peak_midpoint_speed_m_s);
        for (arm, q) in [&a.left, &a.right].into_iter().enumerate() {
            let v = bilbo_trajectory::verify(q, &limits[arm], rest, Some(&start[arm]));
            assert!(v.passed(), "{:?}", v.first_violation);
        }
    }

    #[test]
    fn a_short_move_keeps_its_settings_and_bad_targets_are_refused() {
        let (config, frames, limits) = setup();
        let start = [config.arms.left.start_q, config.arms.right.start_q];
        let mut goal = start;
        goal[0][6] += 0.1; // a wrist turn barely moves the TCP
        let rest = bilbo_motion_planning::rest_tolerance(&config);
        let s = ApproachSettings::default();
        let a = plan_approach(start, goal, [&limits[0], &limits[1]], &frames, &s, rest).unwrap();
        assert_eq!(a.velocity_fraction, s.moves.joint_velocity_fraction);
        assert!(a.peak_midpoint_speed_m_s < 0.15);
        for bad in [0.0, -0.1, 0.21, f64::NAN] {
            let s = ApproachSettings {
                max_midpoint_speed_m_s: bad,
                ..ApproachSettings::default()
            };
            let e = plan_approach(start, goal, [&limits[0], &limits[1]], &frames, &s, rest)
                .unwrap_err();
            assert!(matches!(e, ApproachError::InvalidSpeed(_)), "{e}");
        }
    }

    #[test]
    fn still_arms_have_a_still_midpoint_and_nan_propagates() {
        let (config, frames, _) = setup();
        let q = [config.arms.left.start_q, config.arms.right.start_q];
        assert_eq!(peak_midpoint_speed(&frames, &[q[0]], &[q[1]]), 0.0);
        let both = [q[0], q[0]];
        assert_eq!(midpoint_speeds(&frames, &both, &[q[1], q[1]]), vec![0.0]);
        let mut nan = q[0];
        nan[0] = f64::NAN;
        assert!(peak_midpoint_speed(&frames, &[q[0], nan], &[q[1], q[1]]).is_nan());
    }
}
