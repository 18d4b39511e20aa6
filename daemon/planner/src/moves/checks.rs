//! The checks every small move makes: a start or goal that is finite and inside the arm's
//! position limits, and the verifier's verdict on the result, as [`MoveError`]s naming the arm.

use bilbo_config::{JOINTS, JointLimits};
use bilbo_trajectory::{JointTrajectory, Joints, RestTolerance, verify};

use super::{ARMS, MoveError};

pub(super) fn check_finite(
    arm: &'static str,
    what: &'static str,
    q: &Joints,
) -> Result<(), MoveError> {
    match q.iter().position(|v| !v.is_finite()) {
        Some(j) => Err(MoveError::InvalidConfiguration {
            arm,
            what,
            joint: j + 1,
            value: q[j],
            reason: "is not a finite number".into(),
        }),
        None => Ok(()),
    }
}

pub(super) fn check_inside(
    arm: &'static str,
    what: &'static str,
    q: &Joints,
    limits: &JointLimits,
) -> Result<(), MoveError> {
    check_finite(arm, what, q)?;
    for j in 0..JOINTS {
        if q[j] < limits.q_min[j] || q[j] > limits.q_max[j] {
            return Err(MoveError::InvalidConfiguration {
                arm,
                what,
                joint: j + 1,
                value: q[j],
                reason: format!(
                    "is outside [{}, {}] of `{}`",
                    limits.q_min[j], limits.q_max[j], limits.name
                ),
            });
        }
    }
    Ok(())
}

/// The verifier's verdict on one arm's move against that arm's own `limits` from its `start`.
pub(super) fn verify_arm(
    what: &'static str,
    arm: usize,
    trajectory: &JointTrajectory,
    limits: &JointLimits,
    rest: RestTolerance,
    start: &Joints,
) -> Result<(), MoveError> {
    let verdict = verify(&trajectory.positions, limits, rest, Some(start));
    match verdict.first_violation {
        Some(violation) => Err(MoveError::NotExecutable {
            what,
            arm: ARMS[arm],
            robot: limits.name.clone(),
            violation,
        }),
        None => Ok(()),
    }
}
