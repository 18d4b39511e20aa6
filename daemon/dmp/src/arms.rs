//! Which DoFs of a multi-DoF primitive are which arm's joints: a bimanual classical DMP has 14
//! DoFs sharing one phase and one τ (so both arms stay synchronised), and each arm's 7 joints are
//! checked against that arm's own envelope.

use std::ops::Range;

use bilbo_config::{JOINTS, JointLimits};
use bilbo_trajectory::{JointTrajectory, Quantity, RestTolerance, Verification, Violation, verify};

use crate::classical::Rollout;

/// One arm of a primitive.
#[derive(Debug, Clone)]
pub struct ArmSlot<'a> {
    /// The arm's planner envelope.
    pub envelope: &'a JointLimits,
    /// The primitive's DoFs that are this arm's joints 1..7 (length 7).
    pub dofs: Range<usize>,
}

impl<'a> ArmSlot<'a> {
    /// A single 7-DoF arm.
    pub fn single(envelope: &'a JointLimits) -> Self {
        ArmSlot {
            envelope,
            dofs: 0..JOINTS,
        }
    }

    /// This arm's trajectory out of a rollout.
    pub fn trajectory<const N: usize>(&self, rollout: &Rollout<N>) -> JointTrajectory {
        let pick = |row: &[f64; N]| -> [f64; JOINTS] {
            std::array::from_fn(|j| row[(self.dofs.start + j).min(N - 1)])
        };
        JointTrajectory {
            positions: rollout.samples.iter().map(|s| pick(&s.y)).collect(),
            velocities: rollout.samples.iter().map(|s| pick(&s.yd)).collect(),
            accelerations: rollout.samples.iter().map(|s| pick(&s.ydd)).collect(),
        }
    }
}

/// Every arm's trajectory out of `rollout`, verified against that arm's envelope.
pub fn verify_arms<const N: usize>(
    arms: &[ArmSlot<'_>],
    rollout: &Rollout<N>,
    rest: RestTolerance,
) -> Vec<(JointTrajectory, Verification)> {
    arms.iter()
        .map(|arm| {
            let t = arm.trajectory(rollout);
            let v = verify(&t.positions, arm.envelope, rest, None);
            (t, v)
        })
        .collect()
}

/// Placeholder violation for a search that never ran (its bounds were empty); config validation
/// prevents it, and the message says so.
pub(crate) fn no_violation() -> Violation {
    Violation {
        joint: 0,
        sample: 0,
        quantity: Quantity::NotFinite,
        value: f64::NAN,
        limit: f64::NAN,
    }
}
