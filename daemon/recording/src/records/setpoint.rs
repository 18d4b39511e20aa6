//! `/arm/<arm>/setpoint`: the joint setpoint bilbo-control sent to one arm at one tick.

use bilbo_shm_types::setpoint::SETPOINT_HISTORY;
use bilbo_shm_types::{JointSetpoint, Joints, WIRE_VERSION};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// A [`JointSetpoint`] as recorded (log time = `t_ns`), every field. The history fields repeat
/// the previous setpoints (a blackboard redundancy); they are kept so the record is the wire
/// message exactly, and cost little after compression (they repeat the previous messages'
/// text, which zstd matches).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct SetpointRecord {
    /// When the setpoint is due (CLOCK_MONOTONIC, ns).
    pub t_ns: u64,
    /// The control's tick counter.
    pub seq: u64,
    /// The trajectory it samples (0: holding or stopping).
    pub plan_id: u64,
    /// Index in that trajectory.
    pub sample: u32,
    /// Commanded positions (rad); `null` = not finite.
    #[serde(with = "crate::nullable::array")]
    #[schemars(with = "[Option<f64>; 7]")]
    pub q: Joints,
    /// Commanded velocities (rad/s).
    #[serde(with = "crate::nullable::array")]
    #[schemars(with = "[Option<f64>; 7]")]
    pub dq: Joints,
    /// Commanded accelerations (rad/s²).
    #[serde(with = "crate::nullable::array")]
    #[schemars(with = "[Option<f64>; 7]")]
    pub ddq: Joints,
    /// Positions of the previous setpoints (`seq − 1` first).
    #[serde(with = "crate::nullable::rows")]
    #[schemars(with = "[[Option<f64>; 7]; SETPOINT_HISTORY]")]
    pub q_history: [Joints; SETPOINT_HISTORY],
    /// Their plan ids.
    pub plan_history: [u64; SETPOINT_HISTORY],
    /// Their samples.
    pub sample_history: [u32; SETPOINT_HISTORY],
}

impl From<&JointSetpoint> for SetpointRecord {
    fn from(s: &JointSetpoint) -> Self {
        SetpointRecord {
            t_ns: s.t_ns,
            seq: s.seq,
            plan_id: s.plan_id,
            sample: s.sample,
            q: s.q,
            dq: s.dq,
            ddq: s.ddq,
            q_history: s.q_history,
            plan_history: s.plan_history,
            sample_history: s.sample_history,
        }
    }
}

impl SetpointRecord {
    /// The wire setpoint again (non-finite values come back as NaN).
    pub fn to_wire(&self) -> JointSetpoint {
        JointSetpoint {
            version: WIRE_VERSION,
            sample: self.sample,
            seq: self.seq,
            t_ns: self.t_ns,
            plan_id: self.plan_id,
            q: self.q,
            dq: self.dq,
            ddq: self.ddq,
            q_history: self.q_history,
            plan_history: self.plan_history,
            sample_history: self.sample_history,
        }
    }
}
