//! The small moves between and after flings, as real, verified 1 kHz trajectories of both arms.
//!
//! - [`plan_joint_move`] ([`joint_move`]): a synchronised, jerk-limited point-to-point move of
//!   both arms from rest to rest on a straight line in joint space — what brings the arms from
//!   where they are to the start of the fling.
//! - [`plan_refinement_move`] ([`refinement`]): the paper's quasi-static refinement, both
//!   grippers on straight Cartesian lines along world x, in opposite directions.
//! - [`gripper_distance_m`] / [`GripperFrames::distance_m`]: the distance between the two TCPs
//!   along world x, from FK and the base frames of the configuration.
//!
//! Both moves are timed by one jerk-limited rest-to-rest profile of a path parameter
//! ([`MoveSettings`]), and every result is verified with [`bilbo_trajectory::verify()`] against
//! each arm's own limits (the FR3 position-dependent velocity curves included) and its start. A
//! failure is a [`MoveError`] naming the arm, the joint and the number — never a trajectory that
//! was not checked.

mod checks;
mod error;
mod gripper_frames;
pub mod joint_move;
pub mod refinement;
mod settings;
mod time_scaling;

pub use error::MoveError;
pub use gripper_frames::{GripperFrames, gripper_distance_m};
pub use joint_move::plan_joint_move;
pub use refinement::{
    REFINEMENT_ORIENTATION_TOLERANCE_RAD, REFINEMENT_POSITION_TOLERANCE_M, plan_refinement_move,
};
pub use settings::MoveSettings;

/// The arms' names, in the order of every `[_; 2]` in this module.
pub const ARMS: [&str; 2] = ["left", "right"];

/// The longest move accepted (s): a guard against absurd settings (a 1 µm/s refinement speed).
pub const MAX_MOVE_DURATION_S: f64 = 120.0;
