//! The grippers' TCP positions in the world frame from the arms' joint positions: what the bag
//! is driven by (the simulated arms report joints; the bag needs where the rim is held).
//!
//! Forward kinematics of each arm with the Franka Hand's TCP (`bilbo_kinematics`), then each
//! arm's base pose in the world (`bilbo_demonstration::Frames`, the same frames the planner
//! plans the demonstration in). The gripper distance the bag uses is `|x_right − x_left|` of
//! the result, the same quantity as `bilbo_motion_planning::moves::gripper_distance_m`.

use bilbo_demonstration::Frames;
use bilbo_kinematics::Tool;
use bilbo_kinematics::forward::tcp_pose_matrix;
use nalgebra::Point3;

/// Both TCPs (world, m) for the left and right arms' joint positions (rad).
/// `frames` is the resolved frame configuration, e.g.
/// `BilboConfig::demonstration.frames.resolve()`.
pub fn tcp_positions_world(
    q_left: &[f64; 7],
    q_right: &[f64; 7],
    frames: &Frames,
) -> ([f64; 3], [f64; 3]) {
    let tool = Tool::franka_hand();
    let world = |q: &[f64; 7], base: &nalgebra::Isometry3<f64>| {
        let tcp = tcp_pose_matrix(q, &tool);
        let p = base * Point3::from(tcp.translation.vector);
        [p.x, p.y, p.z]
    };
    (
        world(q_left, &frames.world_from_left_base),
        world(q_right, &frames.world_from_right_base),
    )
}

/// The gripper distance along the world x-axis (m) of two TCP positions.
pub fn gripper_distance_m(left: [f64; 3], right: [f64; 3]) -> f64 {
    (right[0] - left[0]).abs()
}

#[cfg(test)]
mod tests {
    use super::*;
    use bilbo_demonstration::FrameConfig;

    #[test]
    fn mirrored_ready_poses_face_each_other_across_the_world_origin() {
        let frames = FrameConfig::default().resolve().unwrap();
        let ready = [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785];
        let (l, r) = tcp_positions_world(&ready, &ready, &frames);
        // Same pose in bases at x = ∓0.75 facing each other: mirror images through x = 0.
        assert!((l[0] + r[0]).abs() < 1e-12 && (l[1] + r[1]).abs() < 1e-12);
        assert!((l[2] - r[2]).abs() < 1e-12);
        // The ready pose's TCP is ~0.31 m in front of the base.
        assert!((l[0] + 0.75 - 0.307).abs() < 0.01, "{l:?}");
        assert!((gripper_distance_m(l, r) - 2.0 * l[0].abs()).abs() < 1e-12);
    }
}
