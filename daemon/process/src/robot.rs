//! The configured robot model as its wire code: every process that reports or checks an arm's
//! model (bilbo-arm, bilbo-control, bilbo-planner) maps it the same way.

use bilbo_config::RobotModel;
use bilbo_shm_types::RobotModelCode;

/// The wire code of a configured robot model (same names on both sides).
pub fn robot_model_code(model: RobotModel) -> RobotModelCode {
    match model {
        RobotModel::Fer => RobotModelCode::Fer,
        RobotModel::Fr3 => RobotModelCode::Fr3,
        RobotModel::Fr3_2025 => RobotModelCode::Fr3_2025,
    }
}
