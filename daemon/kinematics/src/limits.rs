//! Joint position limits, the one thing that differs between the FER and the FR3 kinematically.
//!
//! **Limits are inclusive**: `q_min[j] <= q[j] <= q_max[j]` counts as inside. The limits handed to
//! this crate are meant to be a safety box already shrunk inside the robot's own limits (the
//! project uses 98 % of the strictest range, shrunk about its centre, see
//! [`JointLimits::shrunk_about_centre`]); FCI's strict `q_min < q < q_max` test is then met with
//! room to spare. Closed intervals also make clamping consistent: a value clamped onto a limit
//! (as the damped-least-squares fallback does) is a valid value, not an off-by-one-ulp violation.
//! (The He & Liu reference code tests strictly; the only visible difference is at the exact
//! limit value, e.g. its `q7 = 2.8973` returning nothing.)

use crate::KinematicsError;
use crate::dh::DOF;

/// Rounding tolerance (rad) of [`JointLimits::wrap_into`]: how far beyond a limit an angle
/// computed in closed form may land and still count as on it.
pub const WRAP_TOLERANCE: f64 = 1e-12;
/// Joint position limits (rad), inclusive.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointLimits {
    /// Lower limits.
    pub q_min: [f64; DOF],
    /// Upper limits.
    pub q_max: [f64; DOF],
}

impl JointLimits {
    /// FER (Panda) limits, unchanged since 2018 (Franka's documentation; `docs/fci.md`).
    pub const FER: JointLimits = JointLimits {
        q_min: [
            -2.8973, -1.7628, -2.8973, -3.0718, -2.8973, -0.0175, -2.8973,
        ],
        q_max: [2.8973, 1.7628, 2.8973, -0.0698, 2.8973, 3.7525, 2.8973],
    };

    /// FR3 limits of the Franka docs from 2022-08-31 to 2025-10-13, the table the BILBO paper
    /// used; the same values as franka_description's `fr3/joint_limits.yaml`. Franka's newer
    /// table and the robot's own URDF differ slightly (`docs/fci.md`): the project takes the
    /// robot's values from its configuration, this constant is a default.
    pub const FR3: JointLimits = JointLimits {
        q_min: [-2.7437, -1.7837, -2.9007, -3.0421, -2.8065, 0.5445, -3.0159],
        q_max: [2.7437, 1.7837, 2.9007, -0.1518, 2.8065, 4.5169, 3.0159],
    };

    /// Checked constructor.
    ///
    /// # Errors
    /// [`KinematicsError::InvalidJointLimits`] when a limit is not finite or `q_min >= q_max`.
    pub fn new(q_min: [f64; DOF], q_max: [f64; DOF]) -> Result<Self, KinematicsError> {
        let limits = Self { q_min, q_max };
        limits.validate()?;
        Ok(limits)
    }

    /// Checks that every joint has finite `q_min < q_max` (for limits built as a struct literal).
    ///
    /// # Errors
    /// [`KinematicsError::InvalidJointLimits`] naming the first bad joint.
    pub fn validate(&self) -> Result<(), KinematicsError> {
        for j in 0..DOF {
            let (lo, hi) = (self.q_min[j], self.q_max[j]);
            if !(lo.is_finite() && hi.is_finite() && lo < hi) {
                return Err(KinematicsError::InvalidJointLimits {
                    joint: j,
                    q_min: lo,
                    q_max: hi,
                });
            }
        }
        Ok(())
    }

    /// Whether joint `j`'s value lies inside its (inclusive) limits. False for NaN and for a
    /// joint index `j >= 7`.
    #[inline]
    pub fn joint_contains(&self, j: usize, value: f64) -> bool {
        match (self.q_min.get(j), self.q_max.get(j)) {
            (Some(&lo), Some(&hi)) => value >= lo && value <= hi,
            _ => false,
        }
    }

    /// Whether every joint lies inside its (inclusive) limits. False if any value is NaN.
    #[inline]
    pub fn contains(&self, q: &[f64; DOF]) -> bool {
        (0..DOF).all(|j| self.joint_contains(j, q[j]))
    }

    /// The smallest distance (rad) of any joint to its nearer limit; negative when outside.
    pub fn margin(&self, q: &[f64; DOF]) -> f64 {
        (0..DOF)
            .map(|j| (q[j] - self.q_min[j]).min(self.q_max[j] - q[j]))
            .fold(f64::INFINITY, f64::min)
    }

    /// `q` with every joint clamped into its limits.
    pub fn clamp(&self, q: &[f64; DOF]) -> [f64; DOF] {
        std::array::from_fn(|j| q[j].clamp(self.q_min[j], self.q_max[j]))
    }

    /// An error for the first joint of `q` outside the limits (or NaN), naming the input `what`.
    ///
    /// # Errors
    /// [`KinematicsError::NonFinite`] for a NaN/infinite joint,
    /// [`KinematicsError::JointLimitViolation`] for a joint outside its limits.
    pub fn check(&self, what: &'static str, q: &[f64; DOF]) -> Result<(), KinematicsError> {
        for (j, &value) in q.iter().enumerate() {
            if !value.is_finite() {
                return Err(KinematicsError::NonFinite { what, index: None });
            }
            if !self.joint_contains(j, value) {
                return Err(KinematicsError::JointLimitViolation {
                    what,
                    joint: j,
                    value,
                    q_min: self.q_min[j],
                    q_max: self.q_max[j],
                });
            }
        }
        Ok(())
    }

    /// The box shrunk to `fraction` of each range **about the range's centre**.
    ///
    /// Not `fraction · q_max`: joints 4 and 6 have ranges that are not symmetric about zero, and
    /// scaling their limits towards zero *widens* the range on one side (`docs/fci.md`).
    ///
    /// # Errors
    /// [`KinematicsError::InvalidParameter`] unless `0 < fraction <= 1`.
    pub fn shrunk_about_centre(&self, fraction: f64) -> Result<Self, KinematicsError> {
        if !(fraction > 0.0 && fraction <= 1.0) {
            return Err(KinematicsError::InvalidParameter {
                what: "fraction",
                value: fraction,
                why: "must lie in (0, 1]",
            });
        }
        let centre = |j: usize| 0.5 * (self.q_min[j] + self.q_max[j]);
        let half = |j: usize| 0.5 * fraction * (self.q_max[j] - self.q_min[j]);
        Self::new(
            std::array::from_fn(|j| centre(j) - half(j)),
            std::array::from_fn(|j| centre(j) + half(j)),
        )
    }

    /// The elementwise intersection of two boxes ("the strictest of both arms").
    ///
    /// # Errors
    /// [`KinematicsError::InvalidJointLimits`] if the boxes do not overlap on some joint.
    pub fn intersection(&self, other: &Self) -> Result<Self, KinematicsError> {
        Self::new(
            std::array::from_fn(|j| self.q_min[j].max(other.q_min[j])),
            std::array::from_fn(|j| self.q_max[j].min(other.q_max[j])),
        )
    }

    /// `value + 2πk` for the integer `k` that puts it inside joint `j`'s limits, choosing the
    /// one nearest `near` when the range is wider than 2π; `None` if no such `k` exists (or
    /// `j >= 7`).
    ///
    /// Needed because closed forms return angles in (−π, π] while, for example, the FR3's joint
    /// 6 range is [0.5445, 4.5169].
    pub fn wrap_into(&self, j: usize, value: f64, near: f64) -> Option<f64> {
        use std::f64::consts::TAU;
        if !value.is_finite() {
            return None;
        }
        let (&lo, &hi) = (self.q_min.get(j)?, self.q_max.get(j)?);
        // A closed-form angle of a configuration that sits exactly on a limit comes back a few
        // ulps beyond it; within WRAP_TOLERANCE it is that limit.
        let k_lo = ((lo - WRAP_TOLERANCE - value) / TAU).ceil();
        let first = value + k_lo * TAU;
        if !(first >= lo - WRAP_TOLERANCE && first <= hi + WRAP_TOLERANCE) {
            return None;
        }
        let first = first.clamp(lo, hi);
        if hi - lo < TAU || !near.is_finite() {
            return Some(first);
        }
        // Range wider than 2π: several representatives; take the one nearest `near`.
        let k_near = ((near - first) / TAU).round();
        let k_max = ((hi - first) / TAU).floor();
        Some(first + k_near.clamp(0.0, k_max) * TAU)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shrinking_about_centre_keeps_asymmetric_ranges_inside() {
        // docs/fci.md, strictest box at 98 % about centre:
        // J4 [-3.0132, -0.1807], J6 [0.5766, 3.7204].
        let strictest = JointLimits::FER.intersection(&JointLimits::FR3).unwrap();
        let box98 = strictest.shrunk_about_centre(0.98).unwrap();
        assert!(
            (box98.q_max[3] - -0.1807).abs() < 5e-5,
            "{}",
            box98.q_max[3]
        );
        assert!(
            (box98.q_min[3] - -3.0132).abs() < 5e-5,
            "{}",
            box98.q_min[3]
        );
        assert!((box98.q_min[5] - 0.5766).abs() < 5e-5, "{}", box98.q_min[5]);
        assert!((box98.q_max[5] - 3.7204).abs() < 5e-5, "{}", box98.q_max[5]);
        for j in 0..DOF {
            assert!(box98.q_min[j] > strictest.q_min[j] && box98.q_max[j] < strictest.q_max[j]);
        }
        assert!(strictest.shrunk_about_centre(0.0).is_err());
        assert!(strictest.shrunk_about_centre(1.5).is_err());
    }

    #[test]
    fn limits_are_inclusive_and_reject_nan() {
        let l = JointLimits::FER;
        assert!(l.joint_contains(0, l.q_max[0]));
        assert!(l.joint_contains(0, l.q_min[0]));
        assert!(!l.joint_contains(0, f64::NAN));
        let mut q = [0.0, 0.0, 0.0, -1.5, 0.0, 1.5, 0.0];
        assert!(l.check("q", &q).is_ok());
        q[3] = 0.0;
        assert!(matches!(
            l.check("q", &q),
            Err(KinematicsError::JointLimitViolation { joint: 3, .. })
        ));
        q[3] = f64::NAN;
        assert!(matches!(
            l.check("q", &q),
            Err(KinematicsError::NonFinite { .. })
        ));
    }

    #[test]
    fn invalid_tables_are_rejected() {
        let mut q_min = JointLimits::FER.q_min;
        q_min[2] = 3.0;
        assert!(matches!(
            JointLimits::new(q_min, JointLimits::FER.q_max),
            Err(KinematicsError::InvalidJointLimits { joint: 2, .. })
        ));
        q_min[2] = f64::NAN;
        assert!(JointLimits::new(q_min, JointLimits::FER.q_max).is_err());
    }

    #[test]
    fn wrap_into_finds_the_representative_inside() {
        let l = JointLimits::FR3; // J6 in [0.5445, 4.5169]
        let w = l.wrap_into(5, -2.0, 0.0).unwrap();
        assert!((w - (-2.0 + std::f64::consts::TAU)).abs() < 1e-15);
        assert_eq!(l.wrap_into(5, 1.0, 0.0), Some(1.0));
        assert_eq!(l.wrap_into(5, 0.3, 0.0), None); // 0.3 and 0.3 + 2π both outside
        assert_eq!(l.wrap_into(7, 0.3, 0.0), None); // no joint 8
        assert!(!l.joint_contains(9, 0.0));
        let wide = JointLimits::new([-7.0; DOF], [7.0; DOF]).unwrap();
        let v = wide.wrap_into(0, 0.5, 6.0).unwrap();
        assert!((v - (0.5 + std::f64::consts::TAU)).abs() < 1e-15);
        assert_eq!(wide.wrap_into(0, 0.5, 0.4), Some(0.5));
    }
}
