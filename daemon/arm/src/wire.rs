//! The arm's state and setpoints on the wire (bilbo-shm-types), and back.

use bilbo_shm_types as wire;

use crate::setpoint::DriverSetpoint;
use crate::state::{ArmMode, ArmState};

/// The driver's state as the wire's [`wire::ArmState`], sequence `seq`, measured at `t_ns`.
pub fn arm_state(
    s: &ArmState,
    arm: wire::Arm,
    model: wire::RobotModelCode,
    backend: wire::ArmBackend,
    seq: u64,
    t_ns: u64,
) -> wire::ArmState {
    let mode = match s.mode {
        ArmMode::Idle => wire::ArmMode::Idle,
        ArmMode::Moving => wire::ArmMode::Moving,
        ArmMode::Error => wire::ArmMode::Error,
        ArmMode::Unavailable => wire::ArmMode::Unavailable,
    };
    wire::ArmState {
        version: wire::WIRE_VERSION,
        arm: arm.code(),
        mode: mode.code(),
        robot_model: model.code(),
        backend: backend.code(),
        seq,
        t_ns,
        last_setpoint_seq: s.last_seq.unwrap_or(0),
        error_flags: s.errors.bits(),
        q: s.q,
        dq: s.dq,
        q_commanded: s.q_d,
    }
}

/// A validated wire setpoint as the driver's.
pub fn setpoint(sp: &wire::JointSetpoint) -> DriverSetpoint {
    DriverSetpoint {
        seq: sp.seq,
        t_ns: sp.t_ns,
        q: sp.q,
        dq: sp.dq,
    }
}

/// The setpoint `back` updates before `sp`, rebuilt from its history: velocity by backward
/// difference from `before` (the position one update earlier, when known), acceleration 0 (the
/// driver recomputes both from positions; they are informational).
pub fn earlier(
    sp: &wire::JointSetpoint,
    back: usize,
    before: Option<wire::Joints>,
) -> Option<wire::JointSetpoint> {
    let (seq, plan_id, sample, q) = sp.earlier(back)?;
    let prev = sp.earlier(back + 1).map(|e| e.3).or(before).unwrap_or(q);
    let mut dq = [0.0; wire::JOINTS];
    for j in 0..wire::JOINTS {
        dq[j] = (q[j] - prev[j]) * 1000.0;
    }
    Some(wire::JointSetpoint {
        seq,
        t_ns: sp.t_ns.saturating_sub(back as u64 * 1_000_000),
        plan_id,
        sample,
        q,
        dq,
        ddq: [0.0; wire::JOINTS],
        ..*sp
    })
}
