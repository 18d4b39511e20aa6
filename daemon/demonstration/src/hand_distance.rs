//! The distance between the hands as a fraction of its maximum, and the gripper distance it
//! gives for a bag.
//!
//! The paper: "at each time step of the demonstration, the distance between the hands is
//! calculated, as a percentage of the maximum observed distance, and used to define the desired
//! distance between the robot grippers when replaying the motion for bags of different widths".
//! The authors' code (`preprocess.m`) measured only the lateral component (|Δx| in Motive's
//! frame) and used `fraction · (bag_width − 0.02 m)`. [`DistanceMeasure::Euclidean`] (default)
//! follows the paper's words; [`DistanceMeasure::AlongWorldAxis`] reproduces the code.

use crate::error::DemonstrationError;
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

/// How the hand distance is measured (in the world frame).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "measure", rename_all = "snake_case", deny_unknown_fields)]
pub enum DistanceMeasure {
    /// The 3-D distance between the hands.
    Euclidean {},
    /// |(left − right) · axis| for a world axis (the authors' code: the lateral axis, world x).
    AlongWorldAxis { axis: [f64; 3] },
}

/// The authors' margin: the bag width minus 2 cm leaves room for the gripper fingers.
pub const DEFAULT_GRIPPER_CLEARANCE_M: f64 = 0.02;

/// The hand distance at each sample divided by its maximum (so the maximum is 1).
pub fn hand_distance_fraction(
    left: &[Vector3<f64>],
    right: &[Vector3<f64>],
    measure: DistanceMeasure,
) -> Result<Vec<f64>, DemonstrationError> {
    if left.len() != right.len() {
        return Err(DemonstrationError::LengthMismatch {
            left: left.len(),
            right: right.len(),
        });
    }
    let axis = match measure {
        DistanceMeasure::Euclidean {} => None,
        DistanceMeasure::AlongWorldAxis { axis } => {
            let a = Vector3::from(axis);
            if !a.iter().all(|v| v.is_finite()) || a.norm() < 1e-12 {
                return Err(DemonstrationError::InvalidConfig {
                    field: "hand_distance.axis",
                    reason: format!("{axis:?} is not a direction"),
                });
            }
            Some(a.normalize())
        }
    };
    let distances: Vec<f64> = left
        .iter()
        .zip(right)
        .map(|(l, r)| match axis {
            None => (l - r).norm(),
            Some(a) => (l - r).dot(&a).abs(),
        })
        .collect();
    let max = distances.iter().copied().fold(0.0, f64::max);
    if !max.is_finite() {
        return Err(DemonstrationError::NonFinite {
            what: "hand distance".into(),
        });
    }
    if max < 1e-9 {
        return Err(DemonstrationError::HandsCoincide { max_m: max });
    }
    Ok(distances.into_iter().map(|d| d / max).collect())
}

/// The gripper distance at each sample for a bag of `bag_width_m` (the bag profiles' width,
/// `bilbo_metrics::BagProfile`): `fraction · (bag_width − clearance)`.
pub fn gripper_distance_for_bag(
    fractions: &[f64],
    bag_width_m: f64,
    clearance_m: f64,
) -> Result<Vec<f64>, DemonstrationError> {
    if !(bag_width_m.is_finite()
        && clearance_m.is_finite()
        && bag_width_m > clearance_m
        && clearance_m >= 0.0)
    {
        return Err(DemonstrationError::InvalidConfig {
            field: "bag_width_m",
            reason: format!("width {bag_width_m} m must exceed the clearance {clearance_m} m"),
        });
    }
    Ok(fractions
        .iter()
        .map(|f| f * (bag_width_m - clearance_m))
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_fraction_peaks_at_one_where_the_hands_are_furthest() {
        let left = [
            Vector3::new(0.0, 0.0, 0.0),
            Vector3::new(0.1, 0.0, 0.0),
            Vector3::new(0.0, 0.0, 0.0),
        ];
        let right = [
            Vector3::new(0.4, 0.0, 0.0),
            Vector3::new(0.3, 0.0, 0.3),
            Vector3::new(0.2, 0.0, 0.0),
        ];
        let f = hand_distance_fraction(&left, &right, DistanceMeasure::Euclidean {}).unwrap();
        let d1 = (0.2f64 * 0.2 + 0.3 * 0.3).sqrt();
        let max = d1.max(0.4);
        assert!((f[0] - 0.4 / max).abs() < 1e-15);
        assert!((f[1] - d1 / max).abs() < 1e-15);
        assert!((f[2] - 0.2 / max).abs() < 1e-15);
        // Lateral only (the authors' code): 0.4, 0.2, 0.2.
        let g = hand_distance_fraction(
            &left,
            &right,
            DistanceMeasure::AlongWorldAxis {
                axis: [2.0, 0.0, 0.0],
            },
        )
        .unwrap();
        for (a, b) in g.iter().zip([1.0, 0.5, 0.5]) {
            assert!((a - b).abs() < 1e-15, "{g:?}");
        }
        // Bag A (0.38 m): 0.36 m at the widest.
        let d = gripper_distance_for_bag(&g, 0.38, DEFAULT_GRIPPER_CLEARANCE_M).unwrap();
        assert!((d[0] - 0.36).abs() < 1e-15 && (d[1] - 0.18).abs() < 1e-15);
    }

    #[test]
    fn coinciding_hands_are_an_error() {
        let p = [Vector3::new(1.0, 2.0, 3.0); 3];
        assert!(matches!(
            hand_distance_fraction(&p, &p, DistanceMeasure::Euclidean {}),
            Err(DemonstrationError::HandsCoincide { .. })
        ));
    }
}
