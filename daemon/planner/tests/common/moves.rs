//! What every planned pair of small-move trajectories must satisfy, shared by the joint-move
//! and refinement tests.
#![allow(dead_code)]

use bilbo_config::{BilboConfig, JOINTS, JointLimits};
use bilbo_motion_planning::moves::ARMS;
use bilbo_trajectory::{JointTrajectory, Joints, RestTolerance, verify};
use proptest::prelude::*;

pub fn config() -> BilboConfig {
    bilbo_config::defaults().unwrap()
}

/// Checks what every planned pair of trajectories must satisfy: equal lengths, the exact start,
/// and each arm passing the verifier against its own limits from that start.
pub fn check_pair(
    out: &[JointTrajectory; 2],
    start: &[Joints; 2],
    limits: [&JointLimits; 2],
    rest: RestTolerance,
) -> Result<(), TestCaseError> {
    prop_assert_eq!(out[0].len(), out[1].len(), "durations differ");
    prop_assert!(!out[0].is_empty());
    for arm in 0..2 {
        prop_assert_eq!(out[arm].positions[0], start[arm]);
        let v = verify(&out[arm].positions, limits[arm], rest, Some(&start[arm]));
        prop_assert!(
            v.passed(),
            "{} arm ({}): {}",
            ARMS[arm],
            limits[arm].name,
            v.first_violation.unwrap()
        );
        // At rest at the end: the last two samples agree to the rest band.
        let n = out[arm].len();
        if n > 1 {
            for j in 0..JOINTS {
                let v_end = (out[arm].positions[n - 1][j] - out[arm].positions[n - 2][j]) / 1e-3;
                prop_assert!(
                    v_end.abs() <= rest.velocity,
                    "joint {} ends at {v_end} rad/s",
                    j + 1
                );
            }
        }
    }
    Ok(())
}
