//! `/arm/<arm>/state`: what one arm reported at one tick.

use bilbo_shm_types::{
    Arm, ArmBackend, ArmErrorFlags, ArmMode, ArmState, Joints, RobotModelCode, WIRE_VERSION,
};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use crate::codes::{code_of, flag_names, name_of};
use crate::records::ToWireError;

/// An [`ArmState`] as recorded (log time = `t_ns`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct ArmStateRecord {
    /// When it was measured (CLOCK_MONOTONIC, ns).
    pub t_ns: u64,
    /// The arm's tick counter.
    pub seq: u64,
    /// Which arm wrote it (`left`, `right`, or `unknown(N)`).
    pub arm: String,
    /// `idle`, `moving`, `error`, `unavailable`.
    pub mode: String,
    /// `fer`, `fr3`, `fr3-2025`.
    pub robot_model: String,
    /// `sim`, `franka`.
    pub backend: String,
    /// The last setpoint the arm applied.
    pub last_setpoint_seq: u64,
    /// The raw error bits (libfranka's order, then bilbo's from bit 48).
    pub error_flags: u64,
    /// The names of the set bits (derived from `error_flags`, for viewers; ignored on reading).
    #[serde(default)]
    pub errors: Vec<String>,
    /// Measured positions (rad).
    #[serde(with = "crate::nullable::array")]
    #[schemars(with = "[Option<f64>; 7]")]
    pub q: Joints,
    /// Measured velocities (rad/s).
    #[serde(with = "crate::nullable::array")]
    #[schemars(with = "[Option<f64>; 7]")]
    pub dq: Joints,
    /// Last commanded positions (rad).
    #[serde(with = "crate::nullable::array")]
    #[schemars(with = "[Option<f64>; 7]")]
    pub q_commanded: Joints,
}

pub(crate) fn error_flag_table() -> Vec<(u64, &'static str)> {
    ArmErrorFlags::ALL
        .iter()
        .map(|(f, n)| (f.bits(), *n))
        .collect()
}

impl From<&ArmState> for ArmStateRecord {
    fn from(s: &ArmState) -> Self {
        ArmStateRecord {
            t_ns: s.t_ns,
            seq: s.seq,
            arm: name_of::<Arm>(s.arm),
            mode: name_of::<ArmMode>(s.mode),
            robot_model: name_of::<RobotModelCode>(s.robot_model),
            backend: name_of::<ArmBackend>(s.backend),
            last_setpoint_seq: s.last_setpoint_seq,
            error_flags: s.error_flags,
            errors: flag_names(s.error_flags, &error_flag_table()),
            q: s.q,
            dq: s.dq,
            q_commanded: s.q_commanded,
        }
    }
}

impl ArmStateRecord {
    /// The wire state again.
    pub fn to_wire(&self) -> Result<ArmState, ToWireError> {
        let e = |field| move |r| ToWireError::new("ArmStateRecord", field, r);
        Ok(ArmState {
            version: WIRE_VERSION,
            arm: code_of::<Arm>(&self.arm).map_err(e("arm"))?,
            mode: code_of::<ArmMode>(&self.mode).map_err(e("mode"))?,
            robot_model: code_of::<RobotModelCode>(&self.robot_model).map_err(e("robot_model"))?,
            backend: code_of::<ArmBackend>(&self.backend).map_err(e("backend"))?,
            seq: self.seq,
            t_ns: self.t_ns,
            last_setpoint_seq: self.last_setpoint_seq,
            error_flags: self.error_flags,
            q: self.q,
            dq: self.dq,
            q_commanded: self.q_commanded,
        })
    }
}
