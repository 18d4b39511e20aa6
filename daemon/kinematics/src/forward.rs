//! Forward kinematics: joint angles → link frames, flange and TCP poses.
//!
//! Fixed-size, allocation-free, one `sin_cos` per joint. Internally the chain is composed with
//! rotation matrices ([`IsometryMatrix3`]): nine multiply-adds per step, exact orthonormality to
//! rounding, and the matrices are what the IK and the Jacobian need anyway. The public pose type
//! is [`Isometry3`] (unit quaternion), converted once at the end.
//!
//! Joint values are used as given; they are not checked against limits (FK of any configuration
//! is well defined). NaN in gives NaN out; callers that take `q` from outside validate it first
//! (e.g. with [`crate::JointLimits::check`]).

use nalgebra::{Isometry3, IsometryMatrix3, Translation3, UnitQuaternion};

use crate::dh::{DOF, FLANGE_OFFSET, FRANKA_DH};
use crate::tool::Tool;

/// Frames 1..7 and the flange (index 7) in the base frame, for one configuration.
///
/// `frames[i]` is the pose of DH frame `i + 1`; joint `i + 1` turns about its z axis.
pub type LinkFrames = [IsometryMatrix3<f64>; DOF + 1];

/// All link frames and the flange (as rotation-matrix isometries).
pub fn link_frames(q: &[f64; DOF]) -> LinkFrames {
    let mut frames = [IsometryMatrix3::identity(); DOF + 1];
    let mut t = IsometryMatrix3::identity();
    for (i, row) in FRANKA_DH.iter().enumerate() {
        t *= row.transform(q[i]);
        frames[i] = t;
    }
    frames[DOF] = t * Translation3::new(0.0, 0.0, FLANGE_OFFSET);
    frames
}

/// The flange pose (frame 7 moved 0.107 m along z7), rotation-matrix form.
pub fn flange_pose_matrix(q: &[f64; DOF]) -> IsometryMatrix3<f64> {
    let mut t = IsometryMatrix3::identity();
    for (i, row) in FRANKA_DH.iter().enumerate() {
        t *= row.transform(q[i]);
    }
    t * Translation3::new(0.0, 0.0, FLANGE_OFFSET)
}

/// The TCP pose for `tool`, rotation-matrix form.
pub fn tcp_pose_matrix(q: &[f64; DOF], tool: &Tool) -> IsometryMatrix3<f64> {
    flange_pose_matrix(q) * tool.flange_to_tcp()
}

/// The flange pose (`O_T_F` in libfranka's names).
pub fn flange_pose(q: &[f64; DOF]) -> Isometry3<f64> {
    to_isometry(&flange_pose_matrix(q))
}

/// The TCP pose for `tool` (`O_T_EE` for [`Tool::franka_hand`]).
pub fn tcp_pose(q: &[f64; DOF], tool: &Tool) -> Isometry3<f64> {
    to_isometry(&tcp_pose_matrix(q, tool))
}

/// Rotation-matrix isometry → unit-quaternion isometry.
#[inline]
pub fn to_isometry(t: &IsometryMatrix3<f64>) -> Isometry3<f64> {
    Isometry3::from_parts(
        t.translation,
        UnitQuaternion::from_rotation_matrix(&t.rotation),
    )
}

/// Unit-quaternion isometry → rotation-matrix isometry.
#[inline]
pub fn to_isometry_matrix(t: &Isometry3<f64>) -> IsometryMatrix3<f64> {
    IsometryMatrix3::from_parts(t.translation, t.rotation.to_rotation_matrix())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flange_position_matches_the_reference_note() {
        // The flange position of docs/fci.md, "Kinematics": (0.65035, -0.00526, 0.59950) m.
        let q = [0.3, 0.2, -0.4, -1.5, 0.6, 2.0, -0.7];
        let p = flange_pose(&q).translation.vector;
        assert!((p.x - 0.65035).abs() < 5e-6, "{p}");
        assert!((p.y - -0.00526).abs() < 5e-6, "{p}");
        assert!((p.z - 0.59950).abs() < 5e-6, "{p}");
    }

    #[test]
    fn zero_configuration_is_the_known_straight_arm() {
        // q = 0: x = a4 + a5 + a7 = 0.088, z = d1 + d3 + d5 - d_F = 0.333 + 0.316 + 0.384 - 0.107.
        let t = flange_pose_matrix(&[0.0; DOF]);
        let p = t.translation.vector;
        assert!((p.x - 0.088).abs() < 1e-15);
        assert!(p.y.abs() < 1e-15);
        assert!((p.z - 0.926).abs() < 1e-15);
        // The flange points down (z_F = -z_0) at q = 0.
        assert!((t.rotation.matrix()[(2, 2)] + 1.0).abs() < 1e-15);
    }

    #[test]
    fn link_frames_end_at_the_flange() {
        let q = [0.1, -0.4, 0.9, -2.0, 0.3, 1.9, -0.2];
        let frames = link_frames(&q);
        let f = flange_pose_matrix(&q);
        assert!((frames[DOF].translation.vector - f.translation.vector).norm() < 1e-15);
        // Frames 1 and 2 share their origin (0, 0, 0.333): the shoulder point.
        assert!((frames[0].translation.vector - frames[1].translation.vector).norm() < 1e-15);
    }
}
