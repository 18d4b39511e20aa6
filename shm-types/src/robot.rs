//! Which arm, which robot model, which backend: the identity codes of the two arms.

use crate::codes::wire_code;

wire_code! {
    /// One of the two arms, as the wire codes it. The left arm is the one on the robot's left
    /// seen from behind it (the `left` half of every bimanual trajectory sample). The pure
    /// libraries, which may not depend on this IPC contract, have their own
    /// (`bilbo_control_core::ArmSide`), with the same variants in the same order.
    pub enum Arm: "arm" {
        /// The left arm.
        Left = 1, "left";
        /// The right arm.
        Right = 2, "right";
    }
}

impl Arm {
    /// Both arms, left first (the order of every per-arm array in this crate).
    pub const BOTH: [Arm; 2] = [Arm::Left, Arm::Right];

    /// 0 for the left arm, 1 for the right one.
    pub const fn index(self) -> usize {
        match self {
            Arm::Left => 0,
            Arm::Right => 1,
        }
    }
}

wire_code! {
    /// The robot model an arm is (or a trajectory was verified for). Same names as
    /// `bilbo_config::RobotModel` (config), whose limit tables they select.
    pub enum RobotModelCode: "robot model" {
        /// Franka Emika Robot (Panda).
        Fer = 1, "fer";
        /// Franka Research 3, 2022-08 limit table (the paper's).
        Fr3 = 2, "fr3";
        /// Franka Research 3, 2025-10-14 limit table.
        Fr3_2025 = 3, "fr3-2025";
    }
}

wire_code! {
    /// What drives an arm process.
    pub enum ArmBackend: "arm backend" {
        /// The simulated Franka (same checks and error names as the real controller).
        Sim = 1, "sim";
        /// A real arm over FCI.
        Franka = 2, "franka";
    }
}
