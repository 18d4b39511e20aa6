//! Which of the two arms a value belongs to.
//!
//! BILBO drives two arms that move together; every rejection, stop and statistic names its arm,
//! so the operator can tell which robot (FER or FR3) a figure is about.

use serde::Serialize;

/// One of the two arms.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Arm {
    /// The left arm.
    Left,
    /// The right arm.
    Right,
}

impl Arm {
    /// Both arms, left first.
    pub const BOTH: [Arm; 2] = [Arm::Left, Arm::Right];

    /// A stable name for messages and JSON.
    pub fn name(self) -> &'static str {
        match self {
            Arm::Left => "left",
            Arm::Right => "right",
        }
    }

    /// 0 for the left arm, 1 for the right one (index into per-arm arrays).
    pub fn index(self) -> usize {
        match self {
            Arm::Left => 0,
            Arm::Right => 1,
        }
    }
}

impl std::fmt::Display for Arm {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}
