//! Keep only the rotation about the main rotation axis of the motion.
//!
//! The paper: "any rotation that is not around the main rotation axis of the motion is filtered
//! out". The authors' code assumed the axis (Motive's x) and kept the quaternion's x part. Here
//! the axis is *found*: the angular velocity ω_k = log(Δ_{k+1} Δ_k⁻¹)·rate between consecutive
//! samples (world frame), and the main axis is the principal eigenvector of Σ ω ωᵀ (PCA about
//! the origin, not the mean: a fling rotates back and forth, so the mean angular velocity is
//! near zero while its axis is well defined). The rotation since the start is then split into a
//! *twist* about that axis and a *swing* about a perpendicular axis (swing–twist decomposition:
//! twist = normalise(w, (v·a) a) for Δ = (w, v)); only the twist is kept.

use crate::error::{DemonstrationError, Hand};
use bilbo_mocap::Pose;
use nalgebra::{Matrix3, Quaternion, Unit, UnitQuaternion, Vector3};

/// Below this peak angular speed (rad/s) a motion is considered not to rotate at all.
const MIN_PEAK_ANGULAR_SPEED: f64 = 1e-6;

/// The main rotation axis and how much of the rotation it carries.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MainAxis {
    /// Unit axis in the frame of the rotations (the world frame in the pipeline). Its sign is
    /// arbitrary (an axis, not a direction).
    pub axis: Unit<Vector3<f64>>,
    /// Share of Σ|ω|² about the axis (λ_max / trace): 1 for a rotation about one fixed axis.
    pub explained: f64,
    /// Peak angular speed (rad/s).
    pub peak_angular_speed: f64,
}

/// The angular velocities between consecutive rotations (rad/s), world frame.
pub fn angular_velocities(rotations: &[UnitQuaternion<f64>], rate_hz: f64) -> Vec<Vector3<f64>> {
    rotations
        .windows(2)
        .map(|w| (w[1] * w[0].inverse()).scaled_axis() * rate_hz)
        .collect()
}

/// PCA of the angular velocity of `poses`' rotations.
pub fn main_rotation_axis(
    poses: &[Pose],
    rate_hz: f64,
    hand: Hand,
) -> Result<MainAxis, DemonstrationError> {
    if poses.len() < 2 {
        return Err(DemonstrationError::TooFewSamples {
            step: "main_rotation_axis",
            found: poses.len(),
            needed: 2,
        });
    }
    let rotations: Vec<UnitQuaternion<f64>> = poses.iter().map(|p| p.rotation).collect();
    let omegas = angular_velocities(&rotations, rate_hz);
    let peak = omegas.iter().map(|w| w.norm()).fold(0.0, f64::max);
    if !peak.is_finite() {
        return Err(DemonstrationError::NonFinite {
            what: format!("{hand} hand angular velocity"),
        });
    }
    if peak < MIN_PEAK_ANGULAR_SPEED {
        return Err(DemonstrationError::NoRotation {
            hand,
            peak_rad_s: peak,
        });
    }
    let second_moment: Matrix3<f64> = omegas.iter().map(|w| w * w.transpose()).sum();
    let eigen = second_moment.symmetric_eigen();
    let (best, lambda) =
        eigen
            .eigenvalues
            .iter()
            .enumerate()
            .fold(
                (0, f64::NEG_INFINITY),
                |acc, (i, &l)| if l > acc.1 { (i, l) } else { acc },
            );
    let trace = second_moment.trace();
    Ok(MainAxis {
        axis: Unit::new_normalize(eigen.eigenvectors.column(best).into_owned()),
        explained: lambda / trace,
        peak_angular_speed: peak,
    })
}

/// The part of each rotation about `axis` (the twist), with the positions unchanged.
pub fn keep_rotation_about_axis(
    poses: &[Pose],
    axis: &Unit<Vector3<f64>>,
    hand: Hand,
) -> Result<Vec<Pose>, DemonstrationError> {
    poses
        .iter()
        .enumerate()
        .map(|(sample, p)| {
            let q = p.rotation.quaternion();
            let along = q.imag().dot(axis) * axis.into_inner();
            let twist = Quaternion::from_parts(q.w, along);
            let norm = twist.norm();
            if norm < 1e-9 {
                return Err(DemonstrationError::TwistUndefined { hand, sample });
            }
            Ok(Pose::from_parts(
                p.translation,
                UnitQuaternion::new_unchecked(twist / norm),
            ))
        })
        .collect()
}

/// The largest angle (rad) between each rotation and its kept twist: how much was removed.
pub fn removed_rotation_peak(original: &[Pose], filtered: &[Pose]) -> f64 {
    original
        .iter()
        .zip(filtered)
        .map(|(a, b)| a.rotation.angle_to(&b.rotation))
        .fold(0.0, f64::max)
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Translation3;
    use proptest::prelude::*;

    fn about(axis: &Unit<Vector3<f64>>, angles: impl Iterator<Item = f64>) -> Vec<Pose> {
        angles
            .map(|a| {
                Pose::from_parts(
                    Translation3::identity(),
                    UnitQuaternion::from_axis_angle(axis, a),
                )
            })
            .collect()
    }

    #[test]
    fn a_rotation_about_a_known_axis_is_recovered() {
        let axis = Unit::new_normalize(Vector3::new(0.2, -0.9, 0.4));
        // Back and forth, like a fling: the mean angular velocity is ~0.
        let poses = about(&axis, (0..240).map(|k| 1.2 * (k as f64 / 40.0).sin()));
        let main = main_rotation_axis(&poses, 120.0, Hand::Left).unwrap();
        assert!(main.axis.dot(&axis).abs() > 1.0 - 1e-12, "{:?}", main.axis);
        assert!(main.explained > 1.0 - 1e-12);
        // The filter keeps such a motion unchanged.
        let kept = keep_rotation_about_axis(&poses, &main.axis, Hand::Left).unwrap();
        assert!(removed_rotation_peak(&poses, &kept) < 1e-9);
    }

    #[test]
    fn a_perpendicular_wobble_is_removed_and_the_main_rotation_kept() {
        let main_axis = Vector3::x_axis();
        let wobble_axis = Vector3::z_axis();
        let poses: Vec<Pose> = (0..240)
            .map(|k| {
                let t = k as f64 / 120.0;
                let main = UnitQuaternion::from_axis_angle(&main_axis, 1.0 * (3.0 * t).sin());
                let wobble = UnitQuaternion::from_axis_angle(&wobble_axis, 0.1 * (3.0 * t).sin());
                Pose::from_parts(Translation3::identity(), wobble * main)
            })
            .collect();
        let found = main_rotation_axis(&poses, 120.0, Hand::Right).unwrap();
        assert!(found.axis.dot(&main_axis).abs() > 0.99, "{:?}", found.axis);
        assert!(found.explained < 1.0 - 1e-4);
        let kept = keep_rotation_about_axis(&poses, &main_axis, Hand::Right).unwrap();
        for (k, p) in kept.iter().enumerate() {
            let t = k as f64 / 120.0;
            let want = UnitQuaternion::from_axis_angle(&main_axis, 1.0 * (3.0 * t).sin());
            // Swing-twist with a perpendicular swing: the twist angle is recovered to O(wobble²).
            assert!(p.rotation.angle_to(&want) < 0.01, "sample {k}");
            let axis_of_kept = p
                .rotation
                .axis()
                .map(|a| a.dot(&main_axis).abs())
                .unwrap_or(1.0);
            assert!(axis_of_kept > 1.0 - 1e-12);
        }
        assert!(removed_rotation_peak(&poses, &kept) > 0.09);
    }

    #[test]
    fn no_rotation_has_no_axis() {
        let poses = about(&Vector3::x_axis(), std::iter::repeat_n(0.3, 10));
        assert!(matches!(
            main_rotation_axis(&poses, 120.0, Hand::Left),
            Err(DemonstrationError::NoRotation { .. })
        ));
    }

    #[test]
    fn a_half_turn_perpendicular_to_the_axis_has_no_twist() {
        let poses = about(&Vector3::y_axis(), [0.0, std::f64::consts::PI].into_iter());
        assert_eq!(
            keep_rotation_about_axis(&poses, &Vector3::x_axis(), Hand::Left).unwrap_err(),
            DemonstrationError::TwistUndefined {
                hand: Hand::Left,
                sample: 1
            }
        );
    }

    proptest! {
        /// Any rotation about any axis, sampled back and forth, gives back that axis.
        #[test]
        fn pca_recovers_any_axis(ax in -1.0..1.0f64, ay in -1.0..1.0f64, az in -1.0..1.0f64, amp in 0.1..2.5f64) {
            let axis = Vector3::new(ax, ay, az);
            prop_assume!(axis.norm() > 0.05);
            let axis = Unit::new_normalize(axis);
            let poses = about(&axis, (0..100).map(|k| amp * (k as f64 / 15.0).sin()));
            let main = main_rotation_axis(&poses, 120.0, Hand::Left).unwrap();
            prop_assert!(main.axis.dot(&axis).abs() > 1.0 - 1e-9);
        }
    }
}
