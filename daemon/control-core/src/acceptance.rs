//! The gate every bimanual trajectory passes before the daemon streams it (and, as
//! [`verify_bimanual`], before the planner publishes it): the safety invariant,
//! `docs/architecture.md`, "Invariants".
//!
//! Both arms move together, so their trajectories must have the same number of 1 kHz samples.
//! Each arm's trajectory is verified with [`bilbo_trajectory::verify()`] against that arm's *own*
//! robot limits (an FER and an FR3 have different tables, and the FR3 its position-dependent
//! velocity curves), and must start exactly (1e-9 rad) at the position that arm is commanded to
//! hold, from rest — otherwise the first sample would be a step the controller rejects as
//! `joint_position_motion_generator_start_pose_invalid` or a velocity jump.
//!
//! Acceptance runs on the supervisor thread when a plan arrives, not in the 1 kHz loop; it
//! borrows the trajectories (they live in a zero-copy shared-memory sample) and allocates only
//! for its error message.

use bilbo_config::JointLimits;
use bilbo_trajectory::{DT, Joints, Peaks, Quantity, RestTolerance, Violation, verify};
use serde::Serialize;

use crate::arm::ArmSide;
use crate::commanded::CommandedState;

/// Why a trajectory pair was rejected. Every variant names the arm; a limit violation names
/// joint, sample, quantity, value and limit.
#[derive(Debug, Clone, PartialEq, Serialize, thiserror::Error)]
#[serde(tag = "code", rename_all = "snake_case")]
pub enum Rejection {
    /// No samples at all.
    #[error("the trajectory has no samples")]
    Empty,
    /// The two arms' trajectories have different lengths.
    #[error(
        "the arms' trajectories differ in length: left {left} samples, right {right} samples \
         (both arms move together, sample for sample)"
    )]
    LengthMismatch {
        /// Samples of the left arm's trajectory.
        left: usize,
        /// Samples of the right arm's trajectory.
        right: usize,
    },
    /// The limits to verify against are themselves unusable (a corrupted profile).
    #[error("{arm} arm: the limits '{limits}' are unusable: {reason}")]
    BadLimits {
        /// Which arm.
        arm: ArmSide,
        /// Name of the limit profile.
        limits: String,
        /// What is wrong with it.
        reason: String,
    },
    /// The arm is still moving: a new motion starts from rest.
    #[error(
        "{arm} arm is not at rest: joint {joint} is commanded at {velocity} rad/s and \
         {acceleration} rad/s^2 (a new trajectory can only start from rest)"
    )]
    NotAtRest {
        /// Which arm.
        arm: ArmSide,
        /// 1-based joint number.
        joint: usize,
        /// Its commanded backward-difference velocity.
        velocity: f64,
        /// Its commanded backward-difference acceleration.
        acceleration: f64,
    },
    /// The first violation of the arm's limits (or of the start pose).
    #[error("{arm} arm ({limits}): {} ({violations} violation(s) in all)", describe(.violation))]
    Violation {
        /// Which arm.
        arm: ArmSide,
        /// Name of the limit profile checked against.
        limits: String,
        /// The first violation in time.
        violation: Violation,
        /// How many (sample, joint, quantity) triples violate.
        violations: usize,
    },
}

fn describe(v: &Violation) -> String {
    match v.quantity {
        Quantity::StartPose => format!(
            "joint {} sample 0: the trajectory starts at {:.9} rad but the arm is commanded to \
             hold {:.9} rad (must match to 1e-9 rad)",
            v.joint, v.value, v.limit
        ),
        _ => v.to_string(),
    }
}

/// A trajectory pair that passed acceptance. It borrows the trajectories it vouches for, so it
/// cannot outlive or be separated from them.
#[derive(Debug, Clone, PartialEq)]
pub struct AcceptedPlan<'a> {
    left: &'a [Joints],
    right: &'a [Joints],
    peaks: [Peaks; 2],
}

impl<'a> AcceptedPlan<'a> {
    /// The trajectory of `arm`.
    pub fn trajectory(&self, arm: ArmSide) -> &'a [Joints] {
        match arm {
            ArmSide::Left => self.left,
            ArmSide::Right => self.right,
        }
    }

    /// Samples per arm (the same for both).
    pub fn samples(&self) -> usize {
        self.left.len()
    }

    /// Duration from the first to the last sample (s).
    pub fn duration_s(&self) -> f64 {
        self.samples().saturating_sub(1) as f64 * DT
    }

    /// Peak |value| / limit per joint of `arm`'s trajectory (1 = at the limit).
    pub fn peaks(&self, arm: ArmSide) -> &Peaks {
        &self.peaks[arm.index()]
    }
}

/// Accepts `left` and `right` (1 kHz positions) for streaming, or says exactly why not.
///
/// `left_now`/`right_now` are the arms' last commanded states (from their streamers'
/// [`bilbo_trajectory::FciChecker`]s); each must be at rest, and then the pair must pass
/// [`verify_bimanual`] from their positions. `rest` is the band in which the last sample counts
/// as at rest. The arms are checked left first; the first failure is reported.
#[allow(clippy::too_many_arguments)]
pub fn accept_trajectory<'a>(
    left: &'a [Joints],
    right: &'a [Joints],
    left_limits: &JointLimits,
    right_limits: &JointLimits,
    left_now: &CommandedState,
    right_now: &CommandedState,
    rest: RestTolerance,
) -> Result<AcceptedPlan<'a>, Rejection> {
    if left.is_empty() && right.is_empty() {
        return Err(Rejection::Empty);
    }
    for (arm, now) in [(ArmSide::Left, left_now), (ArmSide::Right, right_now)] {
        if let Some(j) = now.first_moving_joint() {
            return Err(Rejection::NotAtRest {
                arm,
                joint: j + 1,
                velocity: now.dq[j],
                acceleration: now.ddq[j],
            });
        }
    }
    let peaks = verify_bimanual(
        [left, right],
        [left_limits, right_limits],
        [&left_now.q, &right_now.q],
        rest,
    )?;
    Ok(AcceptedPlan { left, right, peaks })
}

/// The bimanual gate, the one check both the planner (before it publishes a motion) and the
/// daemon (before it streams one) make: both arms' trajectories (`[left, right]`) have the same
/// number of samples, because the arms move together sample for sample, and each passes
/// [`bilbo_trajectory::verify()`] against that arm's *own* `limits` from that arm's `start`.
/// Returns each arm's peaks.
///
/// # Errors
/// Only [`Rejection::LengthMismatch`], [`Rejection::BadLimits`] or [`Rejection::Violation`];
/// the arms are checked left first and the first failure is reported.
pub fn verify_bimanual(
    trajectories: [&[Joints]; 2],
    limits: [&JointLimits; 2],
    start: [&Joints; 2],
    rest: RestTolerance,
) -> Result<[Peaks; 2], Rejection> {
    let [left, right] = trajectories;
    if left.len() != right.len() {
        return Err(Rejection::LengthMismatch {
            left: left.len(),
            right: right.len(),
        });
    }
    let mut peaks = [Peaks::default(); 2];
    for arm in ArmSide::BOTH {
        let (trajectory, limits) = (trajectories[arm.index()], limits[arm.index()]);
        limits.check().map_err(|reason| Rejection::BadLimits {
            arm,
            limits: limits.name.clone(),
            reason,
        })?;
        let verdict = verify(trajectory, limits, rest, Some(start[arm.index()]));
        if let Some(violation) = verdict.first_violation {
            return Err(Rejection::Violation {
                arm,
                limits: verdict.limits,
                violation,
                violations: verdict.violations,
            });
        }
        peaks[arm.index()] = verdict.peaks;
    }
    Ok(peaks)
}

#[cfg(test)]
mod tests {
    use super::*;
    use bilbo_config::RobotModel;

    const HOME: Joints = [0.0, -0.3, 0.0, -2.0, 0.0, 1.8, 0.8];

    /// A minimum-jerk rest-to-rest move of joint `j` by `amp` rad in `secs` s from `base`.
    fn min_jerk(j: usize, amp: f64, secs: f64, base: Joints) -> Vec<Joints> {
        let n = (secs / DT).round() as usize;
        (0..=n)
            .map(|k| {
                let u = k as f64 / n as f64;
                let s = 10.0 * u.powi(3) - 15.0 * u.powi(4) + 6.0 * u.powi(5);
                let mut q = base;
                q[j] += amp * s;
                q
            })
            .collect()
    }

    fn accept<'a>(l: &'a [Joints], r: &'a [Joints]) -> Result<AcceptedPlan<'a>, Rejection> {
        accept_trajectory(
            l,
            r,
            &RobotModel::Fer.limits(),
            &RobotModel::Fr3.limits(),
            &CommandedState::at_rest(HOME),
            &CommandedState::at_rest(HOME),
            RestTolerance::default(),
        )
    }

    #[test]
    fn a_smooth_pair_is_accepted_with_its_peaks() {
        let l = min_jerk(0, 0.5, 2.0, HOME);
        let r = min_jerk(2, -0.4, 2.0, HOME);
        let plan = accept(&l, &r).unwrap();
        assert_eq!(plan.samples(), 2001);
        assert!((plan.duration_s() - 2.0).abs() < 1e-12);
        assert!(plan.peaks(ArmSide::Left).velocity[0] > 0.1);
        assert_eq!(plan.peaks(ArmSide::Left).velocity[2], 0.0);
        assert!(plan.peaks(ArmSide::Right).velocity[2] > 0.1);
        assert_eq!(plan.trajectory(ArmSide::Right).as_ptr(), r.as_ptr());
    }

    #[test]
    fn different_lengths_are_rejected() {
        let l = min_jerk(0, 0.5, 2.0, HOME);
        let r = min_jerk(0, 0.5, 1.0, HOME);
        let e = accept(&l, &r).unwrap_err();
        assert_eq!(
            e,
            Rejection::LengthMismatch {
                left: 2001,
                right: 1001
            }
        );
        assert!(e.to_string().contains("2001"), "{e}");
        assert_eq!(accept(&[], &[]).unwrap_err(), Rejection::Empty);
    }

    #[test]
    fn each_arm_is_checked_against_its_own_limits() {
        // FR3 joint 2 at ~0.94 rad/s near its limit: inside the FER box, above the FR3 curve.
        let mut base = HOME;
        base[1] = 1.5;
        let fast_near_limit = min_jerk(1, 0.25, 0.5, base);
        let still = vec![base; fast_near_limit.len()];
        let fer = RobotModel::Fer.limits();
        let fr3 = RobotModel::Fr3.limits();
        let at = CommandedState::at_rest(base);
        // On the FER (left) it passes.
        accept_trajectory(
            &fast_near_limit,
            &still,
            &fer,
            &fr3,
            &at,
            &at,
            RestTolerance::default(),
        )
        .unwrap();
        // On the FR3 (right) it is a velocity violation of joint 2, naming the right arm.
        let e = accept_trajectory(
            &still,
            &fast_near_limit,
            &fer,
            &fr3,
            &at,
            &at,
            RestTolerance::default(),
        )
        .unwrap_err();
        let Rejection::Violation {
            arm,
            limits,
            violation,
            ..
        } = &e
        else {
            panic!("{e:?}")
        };
        assert_eq!(*arm, ArmSide::Right);
        assert_eq!(limits, "fr3");
        assert_eq!(
            (violation.joint, violation.quantity),
            (2, Quantity::Velocity)
        );
        assert!(violation.value > violation.limit && violation.limit < fr3.dq_max[1]);
        let msg = e.to_string();
        assert!(
            msg.contains("right arm (fr3)") && msg.contains("joint 2"),
            "{msg}"
        );
        assert!(msg.contains("velocity"), "{msg}");
    }

    #[test]
    fn too_fast_names_joint_sample_quantity_value_and_limit() {
        let l = min_jerk(3, 1.0, 0.4, HOME);
        let r = vec![HOME; l.len()];
        let e = accept(&l, &r).unwrap_err();
        let Rejection::Violation { arm, violation, .. } = e else {
            panic!()
        };
        assert_eq!(arm, ArmSide::Left);
        assert_eq!(violation.joint, 4);
        assert_eq!(violation.quantity, Quantity::Acceleration);
        assert!(violation.sample > 0 && violation.sample < l.len());
        assert!(violation.value.abs() > 12.5);
        assert_eq!(violation.limit.abs(), 12.5);
    }

    #[test]
    fn the_start_must_match_the_commanded_position_to_1e_9() {
        let mut start = HOME;
        start[5] += 2e-9;
        let l = min_jerk(0, 0.2, 1.0, HOME);
        let r = min_jerk(0, 0.2, 1.0, HOME);
        let e = accept_trajectory(
            &l,
            &r,
            &RobotModel::Fer.limits(),
            &RobotModel::Fr3.limits(),
            &CommandedState::at_rest(HOME),
            &CommandedState::at_rest(start),
            RestTolerance::default(),
        )
        .unwrap_err();
        let Rejection::Violation { arm, violation, .. } = &e else {
            panic!("{e:?}")
        };
        assert_eq!((*arm, violation.joint), (ArmSide::Right, 6));
        assert_eq!(violation.quantity, Quantity::StartPose);
        assert!(e.to_string().contains("commanded to hold"), "{e}");
        // Within 1e-9 it is accepted.
        start[5] = HOME[5] + 0.5e-9;
        accept_trajectory(
            &l,
            &r,
            &RobotModel::Fer.limits(),
            &RobotModel::Fr3.limits(),
            &CommandedState::at_rest(HOME),
            &CommandedState::at_rest(start),
            RestTolerance::default(),
        )
        .unwrap();
    }

    #[test]
    fn a_moving_arm_cannot_take_a_new_plan() {
        let l = min_jerk(0, 0.2, 1.0, HOME);
        let mut moving = CommandedState::at_rest(HOME);
        moving.dq[2] = 0.01;
        let e = accept_trajectory(
            &l,
            &l,
            &RobotModel::Fer.limits(),
            &RobotModel::Fr3.limits(),
            &moving,
            &CommandedState::at_rest(HOME),
            RestTolerance::default(),
        )
        .unwrap_err();
        assert!(matches!(
            e,
            Rejection::NotAtRest {
                arm: ArmSide::Left,
                joint: 3,
                ..
            }
        ));
    }

    #[test]
    fn nan_and_corrupt_limits_are_rejected() {
        let mut l = min_jerk(0, 0.2, 1.0, HOME);
        l[300][6] = f64::NAN;
        let r = min_jerk(0, 0.2, 1.0, HOME);
        let e = accept(&l, &r).unwrap_err();
        let Rejection::Violation { violation, .. } = e else {
            panic!()
        };
        assert_eq!(
            (violation.joint, violation.sample, violation.quantity),
            (7, 300, Quantity::NotFinite)
        );
        let mut bad = RobotModel::Fer.limits();
        bad.ddq_max[1] = f64::NAN;
        let e = accept_trajectory(
            &r,
            &r,
            &RobotModel::Fer.limits(),
            &bad,
            &CommandedState::at_rest(HOME),
            &CommandedState::at_rest(HOME),
            RestTolerance::default(),
        )
        .unwrap_err();
        assert!(
            matches!(
                e,
                Rejection::BadLimits {
                    arm: ArmSide::Right,
                    ..
                }
            ),
            "{e}"
        );
    }

    #[test]
    fn the_gate_alone_verifies_each_arm_from_its_own_start() {
        let mut right_start = HOME;
        right_start[0] = 0.3;
        let l = min_jerk(0, 0.2, 1.0, HOME);
        let r = min_jerk(0, 0.2, 1.0, right_start);
        let (fer, fr3) = (RobotModel::Fer.limits(), RobotModel::Fr3.limits());
        let peaks = verify_bimanual(
            [&l, &r],
            [&fer, &fr3],
            [&HOME, &right_start],
            RestTolerance::default(),
        )
        .unwrap();
        assert!(peaks[0].velocity[0] > 0.1 && peaks[1].velocity[0] > 0.1);
        // The right trajectory checked from the left arm's start is a start-pose violation.
        let e = verify_bimanual(
            [&l, &r],
            [&fer, &fr3],
            [&HOME, &HOME],
            RestTolerance::default(),
        )
        .unwrap_err();
        assert!(
            matches!(&e, Rejection::Violation { arm: ArmSide::Right, violation, .. }
                if violation.quantity == Quantity::StartPose && violation.joint == 1),
            "{e}"
        );
    }

    #[test]
    fn a_trajectory_cut_off_while_moving_is_rejected() {
        let mut l = min_jerk(0, 0.4, 1.0, HOME);
        l.truncate(500);
        let r = vec![HOME; 500];
        let e = accept(&l, &r).unwrap_err();
        assert!(
            matches!(
                e,
                Rejection::Violation {
                    arm: ArmSide::Left,
                    ..
                }
            ),
            "{e}"
        );
    }
}
