//! `/arm/<arm>/setpoint`: the joint setpoint bilbo-control sent to one arm at one tick.

use bilbo_shm_types::setpoint::SETPOINT_HISTORY;
use bilbo_shm_types::{JointSetpoint, Joints, WIRE_VERSION};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// A [`JointSetpoint`] as recorded (log time = `t_ns`).
///
/// The wire's history fields (`q_history`, `plan_history`, `sample_history`: the previous
/// [`SETPOINT_HISTORY`] setpoints, repeated so an arm that missed blackboard updates can rebuild
/// them) are not recorded: the recorder gets every setpoint from the control, so they are the
/// previous messages of this very channel, and storing them would multiply the size of the
/// busiest channel by ~10 for nothing. [`SetpointRecord::to_wire`] rebuilds them.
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
        }
    }
}

impl SetpointRecord {
    /// The wire setpoint again (non-finite values come back as NaN), its history rebuilt from
    /// `earlier`, the records recorded before it on the same channel (oldest first; only the
    /// last [`SETPOINT_HISTORY`] are used). Where `earlier` does not reach back far enough, the
    /// oldest setpoint available repeats — the wire's own rule at the start of a stream — so
    /// for the first setpoints of a recording that began mid-stream those entries are not the
    /// ones that were sent.
    pub fn to_wire(&self, earlier: &[SetpointRecord]) -> JointSetpoint {
        let recent = &earlier[earlier.len().saturating_sub(SETPOINT_HISTORY)..];
        let oldest = recent.first().unwrap_or(self);
        let back = |i: usize| -> &SetpointRecord {
            // History entry i is the setpoint i + 1 before this one.
            recent
                .len()
                .checked_sub(i + 1)
                .map_or(oldest, |k| &recent[k])
        };
        JointSetpoint {
            version: WIRE_VERSION,
            sample: self.sample,
            seq: self.seq,
            t_ns: self.t_ns,
            plan_id: self.plan_id,
            q: self.q,
            dq: self.dq,
            ddq: self.ddq,
            q_history: std::array::from_fn(|i| back(i).q),
            plan_history: std::array::from_fn(|i| back(i).plan_id),
            sample_history: std::array::from_fn(|i| back(i).sample),
        }
    }
}
