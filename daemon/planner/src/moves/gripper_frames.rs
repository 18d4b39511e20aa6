//! The distance between the two TCPs along world x, from FK and the base frames of the
//! configuration: what a refinement move changes by its `delta`.

use bilbo_config::BilboConfig;
use bilbo_kinematics::{Tool, forward};
use bilbo_trajectory::Joints;
use nalgebra::Isometry3;

use super::checks::check_finite;
use super::{ARMS, MoveError};

/// The base frames of both arms in the world and the tool: what turns joint angles into TCP
/// positions in the shared world frame. Built once from the configuration; the distance then
/// costs two FKs and allocates nothing.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GripperFrames {
    /// World ← base, per arm.
    pub world_from_base: [Isometry3<f64>; 2],
    /// The gripper (TCP) mounted on both arms.
    pub tool: Tool,
}

impl GripperFrames {
    /// The frames of `config` (`demonstration.frames`) with the Franka Hand's TCP, the frame the
    /// planner's IK uses for the demonstration too.
    pub fn from_config(config: &BilboConfig) -> Result<Self, MoveError> {
        let frames = config
            .demonstration
            .frames
            .resolve()
            .map_err(|e| MoveError::Frames(e.to_string()))?;
        Ok(GripperFrames {
            world_from_base: [frames.world_from_left_base, frames.world_from_right_base],
            tool: Tool::franka_hand(),
        })
    }

    /// The TCP pose of arm `arm` (0 left, 1 right) in the world. NaN joints give NaN.
    pub fn tcp_in_world(&self, arm: usize, q: &Joints) -> Isometry3<f64> {
        self.world_from_base[arm.min(1)] * forward::tcp_pose(q, &self.tool)
    }

    /// The gripper distance along world x: `x_right − x_left` of the TCPs (m), positive in the
    /// set-up where the right arm's gripper is on the +x side. Refinement moves change it by
    /// their `delta`. NaN joints give NaN.
    pub fn distance_m(&self, q_left: &Joints, q_right: &Joints) -> f64 {
        self.tcp_in_world(1, q_right).translation.x - self.tcp_in_world(0, q_left).translation.x
    }
}

/// The gripper distance along world x of `config`'s set-up (see [`GripperFrames::distance_m`]).
///
/// # Errors
/// [`MoveError::Frames`] for unusable frames; [`MoveError::InvalidConfiguration`] for a
/// non-finite joint.
pub fn gripper_distance_m(
    q_left: &Joints,
    q_right: &Joints,
    config: &BilboConfig,
) -> Result<f64, MoveError> {
    for (arm, q) in ARMS.iter().zip([q_left, q_right]) {
        check_finite(arm, "configuration", q)?;
    }
    Ok(GripperFrames::from_config(config)?.distance_m(q_left, q_right))
}
