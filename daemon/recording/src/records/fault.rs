//! `/faults`: something went wrong (an arm error, a stale peer, a rejected trajectory, a bad
//! sample).

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// One fault, as the supervisor saw it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct Fault {
    /// When it was detected (CLOCK_MONOTONIC, ns).
    pub t_ns: u64,
    /// The episode running at the time, if any.
    pub episode_id: Option<u64>,
    /// Where it came from: `arm_left`, `arm_right`, `planner`, `perception`, `mocap`, `control`…
    pub source: String,
    /// A stable code: an arm error name (`joint_reflex`), a supervisor reason (`PLANNER_LOST`),
    /// a wire validation failure (`invalid_sample`)…
    pub code: String,
    /// The full message (the validation error, the rejected trajectory's violation…).
    pub message: String,
    /// What the control did about it (`stop`, `reject`, `ignore_sample`…).
    pub action: String,
}
