//! The rigid transform from the motion-capture frame to the robot frame.
//!
//! BILBO hard-codes an axis swap (robot x = OptiTrack z, robot y = OptiTrack x, robot z =
//! OptiTrack y; `ROS_BagMetrics.py`). That is [`RigidTransform::BILBO_AXIS_SWAP`], a proper
//! rotation with no translation. The robust mode takes a calibrated transform instead, so a tilted
//! or shifted mocap frame does not distort the top-down projection. The metrics are translation
//! invariant, but the translation is kept so the same value can serve the rest of the stack.

use serde::{Deserialize, Serialize};

use crate::MetricsError;

/// `p_robot = rotation · p_mocap + translation` (rotation row-major, metres).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RigidTransform {
    /// Rotation matrix, row-major: `rotation[i]` is row i.
    pub rotation: [[f64; 3]; 3],
    /// Translation (m).
    pub translation: [f64; 3],
}

/// How far from orthonormal a configured rotation may be (calibration files carry rounding).
const ORTHONORMAL_TOLERANCE: f64 = 1e-6;

impl RigidTransform {
    /// BILBO's fixed axis swap: robot (x, y, z) = OptiTrack (z, x, y).
    pub const BILBO_AXIS_SWAP: RigidTransform = RigidTransform {
        rotation: [[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
        translation: [0.0, 0.0, 0.0],
    };

    /// From a homogeneous 4x4 matrix (row-major); the last row must be `[0, 0, 0, 1]`.
    pub fn from_matrix4(m: [[f64; 4]; 4]) -> Result<RigidTransform, MetricsError> {
        if m[3] != [0.0, 0.0, 0.0, 1.0] {
            return Err(MetricsError::InvalidConfig {
                field: "robust.mocap_to_robot",
                value: format!("{:?}", m[3]),
                reason: "the last row of a rigid 4x4 transform must be [0, 0, 0, 1]",
            });
        }
        let t = RigidTransform {
            rotation: [
                [m[0][0], m[0][1], m[0][2]],
                [m[1][0], m[1][1], m[1][2]],
                [m[2][0], m[2][1], m[2][2]],
            ],
            translation: [m[0][3], m[1][3], m[2][3]],
        };
        t.validate()?;
        Ok(t)
    }

    /// Applies the transform to a point.
    pub fn apply(&self, p: [f64; 3]) -> [f64; 3] {
        let r = &self.rotation;
        let t = &self.translation;
        [
            r[0][0] * p[0] + r[0][1] * p[1] + r[0][2] * p[2] + t[0],
            r[1][0] * p[0] + r[1][1] * p[1] + r[1][2] * p[2] + t[1],
            r[2][0] * p[0] + r[2][1] * p[1] + r[2][2] * p[2] + t[2],
        ]
    }

    /// Checks that every entry is finite and the rotation is orthonormal with determinant +1
    /// (a reflection would mirror the bag and flip the sign convention of the elongation).
    pub fn validate(&self) -> Result<(), MetricsError> {
        let invalid = |reason: &'static str| MetricsError::InvalidConfig {
            field: "robust.mocap_to_robot",
            value: format!("{self:?}"),
            reason,
        };
        let all = self
            .rotation
            .iter()
            .flatten()
            .chain(self.translation.iter());
        if all.into_iter().any(|v| !v.is_finite()) {
            return Err(invalid("every entry must be finite"));
        }
        let r = nalgebra::Matrix3::from_fn(|i, j| self.rotation[i][j]);
        let deviation = (r.transpose() * r - nalgebra::Matrix3::identity()).amax();
        if deviation > ORTHONORMAL_TOLERANCE {
            return Err(invalid(
                "the rotation is not orthonormal (|RᵀR − I| > 1e-6)",
            ));
        }
        if r.determinant() <= 0.0 {
            return Err(invalid(
                "the rotation has determinant −1 (a reflection), not +1",
            ));
        }
        Ok(())
    }
}

impl Default for RigidTransform {
    fn default() -> Self {
        RigidTransform::BILBO_AXIS_SWAP
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn axis_swap_is_bilbos_projection() {
        let t = RigidTransform::BILBO_AXIS_SWAP;
        t.validate().unwrap();
        // OptiTrack (x, y, z) = (1, 2, 3) -> robot (z, x, y) = (3, 1, 2).
        assert_eq!(t.apply([1.0, 2.0, 3.0]), [3.0, 1.0, 2.0]);
    }

    #[test]
    fn rejects_reflections_scales_and_bad_rows() {
        let mut t = RigidTransform::BILBO_AXIS_SWAP;
        t.rotation[0] = [0.0, 0.0, -1.0];
        assert!(t.validate().unwrap_err().to_string().contains("reflection"));
        t.rotation[0] = [0.0, 0.0, 1.01];
        assert!(
            t.validate()
                .unwrap_err()
                .to_string()
                .contains("orthonormal")
        );
        t.rotation[0] = [0.0, 0.0, f64::NAN];
        assert!(t.validate().is_err());

        let m = [
            [1.0, 0.0, 0.0, 0.5],
            [0.0, 1.0, 0.0, -0.2],
            [0.0, 0.0, 1.0, 0.1],
            [0.0, 0.0, 0.0, 1.0],
        ];
        let t = RigidTransform::from_matrix4(m).unwrap();
        assert_eq!(t.apply([0.0, 0.0, 0.0]), [0.5, -0.2, 0.1]);
        let mut bad = m;
        bad[3] = [0.0, 0.0, 1.0, 1.0];
        assert!(RigidTransform::from_matrix4(bad).is_err());
    }
}
