//! Amplitude scaling so that the hand path stays within the robots' reach.
//!
//! The paper: "the motion range of the demonstration should be within the robot's reach, or its
//! amplitude must be scaled down". Each hand's displacement from its *start* is multiplied by
//! one factor s ≤ 1 shared by both hands (as the authors scaled positions relative to the first
//! sample, `preprocess.m`), so the timing and shape are kept and the start poses do not move.
//! The reach of each arm is a sphere about its shoulder (joint 2 axis, at z = 0.333 m in the
//! base frame for the Franka FER/FR3) with the Franka's 0.855 m maximum reach. The sphere is a
//! necessary condition only: IK decides the rest.
//!
//! s is exact, not searched: for a sample at displacement d from start c, with e = c − o (o the
//! shoulder), |e + s d| ≤ R holds for s up to the positive root of |d|² s² + 2 (e·d) s + |e|² − R².

use crate::error::{DemonstrationError, Hand};
use bilbo_mocap::Pose;
use nalgebra::{Point3, Translation3, Vector3};

/// Franka FER/FR3: shoulder (joint 2 axis) height above the base (m).
pub const FRANKA_SHOULDER_HEIGHT_M: f64 = 0.333;
/// Franka FER/FR3: maximum reach from the shoulder (m), the datasheet's 855 mm.
pub const FRANKA_MAX_REACH_M: f64 = 0.855;

/// A reach sphere in the world frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReachSphere {
    pub center: Point3<f64>,
    pub radius: f64,
}

/// The scaled paths and the factor used (1 when already in reach).
#[derive(Debug, Clone, PartialEq)]
pub struct Scaled {
    pub left: Vec<Pose>,
    pub right: Vec<Pose>,
    pub factor: f64,
}

/// The largest s in (0, 1] that keeps `start + s (p − start)` inside `sphere` for every p.
pub fn reach_scale_factor(
    positions: &[Vector3<f64>],
    sphere: &ReachSphere,
    hand: Hand,
) -> Result<f64, DemonstrationError> {
    let Some(start) = positions.first() else {
        return Ok(1.0);
    };
    let e = start - sphere.center.coords;
    let slack = sphere.radius * sphere.radius - e.norm_squared();
    if slack < 0.0 {
        return Err(DemonstrationError::CentreOutOfReach {
            hand,
            distance_m: e.norm(),
            reach_m: sphere.radius,
        });
    }
    let mut s = 1.0f64;
    for p in positions {
        let d = p - start;
        let dd = d.norm_squared();
        if dd == 0.0 {
            continue;
        }
        let ed = e.dot(&d);
        let root = (-ed + (ed * ed + dd * slack).sqrt()) / dd;
        s = s.min(root);
    }
    if !s.is_finite() {
        return Err(DemonstrationError::NonFinite {
            what: format!("{hand} hand reach scale"),
        });
    }
    Ok(s)
}

/// Each pose's displacement from the first pose, times `factor`; rotations unchanged.
pub fn scale_about_start(poses: &[Pose], factor: f64) -> Vec<Pose> {
    let Some(start) = poses.first().map(|p| p.translation.vector) else {
        return Vec::new();
    };
    poses
        .iter()
        .map(|p| {
            let v = start + (p.translation.vector - start) * factor;
            Pose::from_parts(Translation3::from(v), p.rotation)
        })
        .collect()
}

/// Scales both hands by the largest common factor that keeps each inside its arm's sphere.
pub fn scale_to_reach(
    left: &[Pose],
    right: &[Pose],
    left_sphere: &ReachSphere,
    right_sphere: &ReachSphere,
) -> Result<Scaled, DemonstrationError> {
    let positions = |poses: &[Pose]| {
        poses
            .iter()
            .map(|p| p.translation.vector)
            .collect::<Vec<_>>()
    };
    let factor = reach_scale_factor(&positions(left), left_sphere, Hand::Left)?.min(
        reach_scale_factor(&positions(right), right_sphere, Hand::Right)?,
    );
    Ok(Scaled {
        left: scale_about_start(left, factor),
        right: scale_about_start(right, factor),
        factor,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::UnitQuaternion;
    use proptest::prelude::*;

    fn at(p: Vector3<f64>) -> Pose {
        Pose::from_parts(Translation3::from(p), UnitQuaternion::identity())
    }

    #[test]
    fn a_path_in_reach_is_untouched_and_one_beyond_it_touches_the_sphere() {
        let sphere = ReachSphere {
            center: Point3::new(0.0, 0.0, 0.333),
            radius: 0.855,
        };
        let inside: Vec<Pose> = (0..10)
            .map(|i| at(Vector3::new(0.4, 0.0, 0.333 + 0.03 * i as f64)))
            .collect();
        let s = scale_to_reach(&inside, &inside, &sphere, &sphere).unwrap();
        assert_eq!(s.factor, 1.0);
        assert_eq!(s.left, inside);
        // Start at 0.4 m straight out, lift by 1 m: |(0.4, 0, s)| = 0.855 gives s = 0.7557.
        let lift = [
            at(Vector3::new(0.4, 0.0, 0.333)),
            at(Vector3::new(0.4, 0.0, 1.333)),
        ];
        let s = scale_to_reach(&lift, &inside, &sphere, &sphere).unwrap();
        let want = (0.855f64.powi(2) - 0.16).sqrt();
        assert!((s.factor - want).abs() < 1e-12, "{}", s.factor);
        assert!(
            ((s.left[1].translation.vector - sphere.center.coords).norm() - 0.855).abs() < 1e-12
        );
        // Both hands get the same factor.
        assert!((s.right[9].translation.z - (0.333 + 0.27 * want)).abs() < 1e-12);
    }

    #[test]
    fn a_start_out_of_reach_is_an_error() {
        let sphere = ReachSphere {
            center: Point3::origin(),
            radius: 0.5,
        };
        let path = [at(Vector3::new(1.0, 0.0, 0.0))];
        assert!(matches!(
            scale_to_reach(&path, &path, &sphere, &sphere),
            Err(DemonstrationError::CentreOutOfReach { .. })
        ));
    }

    proptest! {
        /// Whatever the path, the scaled path is inside the sphere (and touches it if scaled).
        #[test]
        fn the_scaled_motion_is_inside_the_reach(
            start in proptest::array::uniform3(-0.3..0.3f64),
            points in proptest::collection::vec(proptest::array::uniform3(-2.0..2.0f64), 1..50),
        ) {
            let sphere = ReachSphere { center: Point3::new(0.0, 0.0, 0.333), radius: 0.855 };
            let mut path = vec![at(Vector3::from(start) + sphere.center.coords)];
            path.extend(points.iter().map(|p| at(Vector3::from(*p))));
            let s = scale_to_reach(&path, &path, &sphere, &sphere).unwrap();
            prop_assert!(s.factor > 0.0 && s.factor <= 1.0);
            let worst = s.left.iter().map(|p| (p.translation.vector - sphere.center.coords).norm()).fold(0.0, f64::max);
            prop_assert!(worst <= 0.855 + 1e-9);
            if s.factor < 1.0 {
                prop_assert!(worst > 0.855 - 1e-9);
            }
        }
    }
}
