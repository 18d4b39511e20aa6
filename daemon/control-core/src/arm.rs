//! Which of the two arms a value belongs to, in the pure core.
//!
//! BILBO drives two arms that move together; every rejection, stop and statistic names its arm,
//! so the operator can tell which robot (FER or FR3) a figure is about.
//!
//! The wire has its own arm, `bilbo_shm_types::Arm`, a `u8` code checked on decode. This crate
//! cannot use it: it is pure (no IPC) and shm-types is the iceoryx2 contract. So there are two
//! enums by the dependency rule: [`ArmSide`] here, serialised by name in rejections and
//! statistics, and the wire code there; both have the same two variants in the same order
//! (`index()` 0 left, 1 right), which is what the process layer relies on when it maps one to
//! the other.

use serde::Serialize;

/// One of the two arms, as the pure core names it (the wire's is `bilbo_shm_types::Arm`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ArmSide {
    /// The left arm.
    Left,
    /// The right arm.
    Right,
}

impl ArmSide {
    /// Both arms, left first.
    pub const BOTH: [ArmSide; 2] = [ArmSide::Left, ArmSide::Right];

    /// A stable name for messages and JSON.
    pub fn name(self) -> &'static str {
        match self {
            ArmSide::Left => "left",
            ArmSide::Right => "right",
        }
    }

    /// 0 for the left arm, 1 for the right one (index into per-arm arrays).
    pub fn index(self) -> usize {
        match self {
            ArmSide::Left => 0,
            ArmSide::Right => 1,
        }
    }
}

impl std::fmt::Display for ArmSide {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}
