//! The planner: from a demonstration to verified, executable trajectories. Pure library (no IPC,
//! no threads); the `bilbo-planner` process and `bilboctl plan` are shells around it.

pub mod compare;
pub mod error;
pub mod from_recording;
pub mod moves;
pub mod plan;
pub mod report;
pub mod workspace_fit;

pub use error::PlanError;
pub use from_recording::{DemonstrationSummary, JointDemos, joint_demos_from_motive};
pub use moves::{
    GripperFrames, MoveError, MoveSettings, gripper_distance_m, plan_joint_move,
    plan_refinement_move,
};
pub use plan::{ArmInput, ArmPlan, plan_arms, plan_bimanual, plan_joint_demo, rest_tolerance};
pub use report::PlanReport;
