//! One bimanual motion: what a request becomes, its verification, and its wire form.
//!
//! A [`Motion`] is both arms' 1 kHz positions from the request's start. It can only reach the
//! wire as a [`VerifiedMotion`], which [`Motion::verify`] returns after the bimanual gate the
//! daemon applies again before streaming (`bilbo_control_core::verify_bimanual`: equal lengths,
//! and the FCI-exact verifier for each arm — backward differences at 1 ms, the start pose to
//! 1e-9 rad, the stop after the last sample, the arm's own limits with the FR3 velocity curves)
//! passed — so the `VERIFIED` flag of a header is never set on a motion that was not.

use bilbo_config::JointLimits;
use bilbo_control_core::{Rejection, verify_bimanual};
use bilbo_shm_types::trajectory::{MIN_TRAJECTORY_SAMPLES, trajectory_header};
use bilbo_shm_types::{
    BimanualSample, MAX_TRAJECTORY_SAMPLES, MethodCode, PlanKind, RobotModelCode, TrajectoryFlags,
    TrajectoryHeader,
};
use bilbo_trajectory::trajectory::backward_differences;
use bilbo_trajectory::{Joints, RestTolerance};

use crate::error::ServeError;

/// Both arms' motion for one request, not yet verified.
#[derive(Debug, Clone, PartialEq)]
pub struct Motion {
    /// The request it answers.
    pub request_id: u64,
    /// What kind of motion it is.
    pub kind: PlanKind,
    /// The method that made it.
    pub method: MethodCode,
    /// The arms' start (left, right): the request's, and the first sample, exactly.
    pub start: [Joints; 2],
    /// Left arm positions (1 kHz, rad).
    pub left: Vec<Joints>,
    /// Right arm positions (1 kHz, rad).
    pub right: Vec<Joints>,
    /// How many of the first samples are the approach (0: none; the approach's last sample is
    /// the fling's first, so the fling starts at index `approach_samples - 1`).
    pub approach_samples: usize,
    /// The approach's peak midpoint speed (m/s), when there is an approach.
    pub approach_peak_midpoint_speed_m_s: Option<f64>,
}

impl Motion {
    /// Samples per arm.
    pub fn samples(&self) -> usize {
        self.left.len()
    }

    /// Duration (s).
    pub fn duration_s(&self) -> f64 {
        self.samples().saturating_sub(1) as f64 * bilbo_trajectory::DT
    }

    /// Checks that the motion fits one trajectory sample and passes the bimanual gate
    /// ([`bilbo_control_core::verify_bimanual`], the daemon's own) for each arm's own `limits`
    /// from its start; the first failure is the error.
    ///
    /// # Errors
    /// [`ServeError::Unsynchronised`], [`ServeError::TooShort`], [`ServeError::TooLong`],
    /// [`ServeError::NotExecutable`], [`ServeError::Rejected`].
    pub fn verify(
        self,
        limits: [&JointLimits; 2],
        rest: RestTolerance,
    ) -> Result<VerifiedMotion, ServeError> {
        // A count is only meaningful for two halves of one length; unequal ones are the gate's
        // first refusal.
        if self.left.len() == self.right.len() {
            let n = self.samples();
            if n < MIN_TRAJECTORY_SAMPLES {
                return Err(ServeError::TooShort { samples: n });
            }
            if n > MAX_TRAJECTORY_SAMPLES {
                return Err(ServeError::TooLong { samples: n });
            }
        }
        let starts = [&self.start[0], &self.start[1]];
        verify_bimanual([&self.left, &self.right], limits, starts, rest).map_err(|rejection| {
            match rejection {
                Rejection::LengthMismatch { left, right } => {
                    ServeError::Unsynchronised { left, right }
                }
                Rejection::Violation {
                    arm,
                    limits,
                    violation,
                    ..
                } => ServeError::NotExecutable {
                    arm: arm.name(),
                    robot: limits,
                    violation,
                },
                other => ServeError::Rejected(other),
            }
        })?;
        Ok(VerifiedMotion(self))
    }
}

/// A [`Motion`] that passed [`Motion::verify`] for both arms.
#[derive(Debug, Clone, PartialEq)]
pub struct VerifiedMotion(Motion);

impl VerifiedMotion {
    /// The motion.
    pub fn motion(&self) -> &Motion {
        &self.0
    }

    /// The trajectory header for plan `plan_id`, verified for `robots` (left, right), with
    /// [`TrajectoryFlags::VERIFIED`] set.
    pub fn header(&self, plan_id: u64, robots: [RobotModelCode; 2]) -> TrajectoryHeader {
        let m = &self.0;
        // `verify` bounded the count by MAX_TRAJECTORY_SAMPLES, which fits a u32.
        let samples = u32::try_from(m.samples()).unwrap_or(u32::MAX);
        let mut header = trajectory_header(
            plan_id,
            m.request_id,
            samples,
            m.kind,
            m.method,
            robots,
            m.start[0],
            m.start[1],
        );
        header.flags = TrajectoryFlags::VERIFIED.bits();
        header
    }

    /// The wire samples: positions, and velocities as the backward differences the controller
    /// computes (0 at the first sample: the arms start at rest).
    pub fn wire_samples(&self) -> Vec<BimanualSample> {
        let m = &self.0;
        let (dq_left, _) = backward_differences(&m.left);
        let (dq_right, _) = backward_differences(&m.right);
        (0..m.samples())
            .map(|k| BimanualSample {
                q_left: m.left[k],
                dq_left: dq_left[k],
                q_right: m.right[k],
                dq_right: dq_right[k],
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use bilbo_shm_types::validate_trajectory;

    fn still(q: Joints, n: usize) -> Vec<Joints> {
        vec![q; n]
    }

    fn motion(left: Vec<Joints>, right: Vec<Joints>) -> Motion {
        Motion {
            request_id: 9,
            kind: PlanKind::RefinementStep,
            method: MethodCode::Linear,
            start: [left[0], right[0]],
            left,
            right,
            approach_samples: 0,
            approach_peak_midpoint_speed_m_s: None,
        }
    }

    fn limits() -> (JointLimits, JointLimits) {
        bilbo_config::defaults().unwrap().arm_limits()
    }

    #[test]
    fn a_verified_motion_gets_a_valid_verified_header_and_backward_difference_velocities() {
        let (l, r) = limits();
        let q = bilbo_config::defaults().unwrap().arms.left.start_q;
        // A tiny ramp on joint 1 of the left arm: 1e-7 rad per ms² of acceleration.
        let mut left = still(q, 40);
        for (k, s) in left.iter_mut().enumerate().take(30).skip(1) {
            s[0] += 1e-7 * (k * k) as f64 / 2.0;
        }
        for k in 30..40 {
            left[k] = left[29];
        }
        let m = motion(left.clone(), still(q, 40));
        let v = m.verify([&l, &r], RestTolerance::default()).unwrap();
        let h = v.header(5, [RobotModelCode::Fer, RobotModelCode::Fr3]);
        let samples = v.wire_samples();
        validate_trajectory(&h, &samples).unwrap();
        assert_eq!((h.plan_id, h.request_id, h.samples), (5, 9, 40));
        assert_eq!(h.flags, TrajectoryFlags::VERIFIED.bits());
        assert_eq!((h.robot_left, h.robot_right), (1, 2));
        assert_eq!(samples[0].dq_left, [0.0; 7]);
        assert!((samples[2].dq_left[0] - (left[2][0] - left[1][0]) * 1000.0).abs() < 1e-15);
        assert_eq!(samples[39].q_left, left[39]);
    }

    #[test]
    fn violations_lengths_and_starts_are_refused_with_the_arm_and_the_number() {
        let (l, r) = limits();
        let q = bilbo_config::defaults().unwrap().arms.right.start_q;
        // A 1 mrad step in one millisecond on the right arm: 1 rad/s and 1000 rad/s² at once.
        let mut right = still(q, 10);
        for s in right.iter_mut().skip(5) {
            s[1] += 1e-3;
        }
        let e = motion(still(q, 10), right)
            .verify([&l, &r], RestTolerance::default())
            .unwrap_err();
        assert_eq!(e.status(), bilbo_shm_types::PlanStatus::VerificationFailed);
        let text = e.to_string();
        assert!(text.contains("right arm (`fr3`)"), "{text}");
        assert!(text.contains("joint 2 sample 5"), "{text}");

        let e = motion(still(q, 3), still(q, 4)).verify([&l, &r], RestTolerance::default());
        assert!(matches!(
            e,
            Err(ServeError::Unsynchronised { left: 3, right: 4 })
        ));
        let e = motion(still(q, 1), still(q, 1)).verify([&l, &r], RestTolerance::default());
        assert!(matches!(e, Err(ServeError::TooShort { samples: 1 })));
        let n = MAX_TRAJECTORY_SAMPLES + 1;
        let e = motion(still(q, n), still(q, n)).verify([&l, &r], RestTolerance::default());
        assert!(
            e.unwrap_err()
                .to_string()
                .contains("30001 samples (30.000 s)")
        );

        let mut m = motion(still(q, 5), still(q, 5));
        m.start[0][3] += 1e-6;
        let e = m.verify([&l, &r], RestTolerance::default()).unwrap_err();
        assert!(e.to_string().contains("left arm"), "{e}");
    }
}
