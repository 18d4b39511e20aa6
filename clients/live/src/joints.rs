//! One arm's joint state as the live view shows it (`/bilbo/arm/<arm>/state`).
//!
//! Arrays indexed by joint (joint 1 first), so Foxglove's Plot panel takes
//! `/bilbo/arm/left/state.position[3]` directly; codes and flags become their wire names, so the
//! Raw Messages panel reads `"mode": "moving"` rather than `2`.

use bilbo_shm_types::{
    Arm, ArmBackend, ArmErrorFlags, ArmMode, ArmState, Joints, RobotModelCode, WireError,
};
use serde::Serialize;

/// The JSON message of one arm-state reading.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct JointStateView {
    /// `left` or `right`.
    pub arm: &'static str,
    /// The arm's tick counter.
    pub seq: u64,
    /// When the arm measured it (CLOCK_MONOTONIC, ns).
    pub t_ns: u64,
    /// `idle`, `moving`, `error`, `unavailable`.
    pub mode: &'static str,
    /// `fer`, `fr3`, `fr3-2025`.
    pub robot_model: &'static str,
    /// `sim` or `franka`.
    pub backend: &'static str,
    /// The names of the error flags set (empty when all is well).
    pub errors: Vec<&'static str>,
    /// Measured positions (rad).
    pub position: Joints,
    /// Measured velocities (rad/s).
    pub velocity: Joints,
    /// The position last commanded to the joints (rad).
    pub commanded: Joints,
}

/// The view of a state read from `arm`'s blackboard: `Ok(None)` for the "no state yet"
/// placeholder, an error when the state is invalid or was written by the other arm.
pub fn joint_state(arm: Arm, state: &ArmState) -> Result<Option<JointStateView>, WireError> {
    state.validate_for(arm)?;
    if state.is_unset() {
        return Ok(None);
    }
    // validate() decoded every code already; the fallbacks are unreachable, never a panic.
    let name_or = |n: Option<&'static str>| n.unwrap_or("unknown");
    Ok(Some(JointStateView {
        arm: arm.name(),
        seq: state.seq,
        t_ns: state.t_ns,
        mode: name_or(ArmMode::from_code(state.mode).map(ArmMode::name)),
        robot_model: name_or(
            RobotModelCode::from_code(state.robot_model).map(RobotModelCode::name),
        ),
        backend: name_or(ArmBackend::from_code(state.backend).map(ArmBackend::name)),
        errors: ArmErrorFlags::from_bits(state.error_flags)
            .map(|f| f.names().collect())
            .unwrap_or_default(),
        position: state.q,
        velocity: state.dq,
        commanded: state.q_commanded,
    }))
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]

    use super::*;

    fn moving_left(seq: u64) -> ArmState {
        let mut s = ArmState::unset(Arm::Left);
        s.seq = seq;
        s.t_ns = 1_000 + seq;
        s.mode = ArmMode::Moving.code();
        s.robot_model = RobotModelCode::Fer.code();
        s.backend = ArmBackend::Sim.code();
        for j in 0..7 {
            s.q[j] = 0.1 * j as f64;
            s.dq[j] = -0.01 * j as f64;
            s.q_commanded[j] = 0.1 * j as f64 + 0.001;
        }
        s
    }

    #[test]
    fn a_valid_state_keeps_every_joint_and_names_its_codes() {
        let s = moving_left(42);
        let v = joint_state(Arm::Left, &s).unwrap().unwrap();
        assert_eq!(v.arm, "left");
        assert_eq!((v.seq, v.t_ns), (42, 1_042));
        assert_eq!((v.mode, v.robot_model, v.backend), ("moving", "fer", "sim"));
        assert!(v.errors.is_empty());
        assert_eq!(v.position, s.q);
        assert_eq!(v.velocity, s.dq);
        assert_eq!(v.commanded, s.q_commanded);
        let json = serde_json::to_value(&v).unwrap();
        assert_eq!(json["position"][3], serde_json::json!(s.q[3]));
        assert_eq!(json["mode"], "moving");
    }

    #[test]
    fn error_flags_become_their_names() {
        let mut s = moving_left(7);
        s.mode = ArmMode::Error.code();
        s.error_flags =
            ArmErrorFlags::JOINT_VELOCITY_VIOLATION.bits() | ArmErrorFlags::SETPOINT_STALE.bits();
        let v = joint_state(Arm::Left, &s).unwrap().unwrap();
        assert_eq!(v.mode, "error");
        assert_eq!(v.errors, ["joint_velocity_violation", "setpoint_stale"]);
    }

    #[test]
    fn the_placeholder_is_no_reading_and_not_an_error() {
        assert_eq!(
            joint_state(Arm::Right, &ArmState::unset(Arm::Right)).unwrap(),
            None
        );
    }

    #[test]
    fn invalid_states_are_rejected_with_the_field() {
        let mut nan = moving_left(3);
        nan.q[2] = f64::NAN;
        let e = joint_state(Arm::Left, &nan).unwrap_err();
        assert!(e.to_string().contains("q"), "{e}");

        let crossed = moving_left(3);
        let e = joint_state(Arm::Right, &crossed).unwrap_err();
        assert!(e.to_string().contains("other arm"), "{e}");

        let mut bad_mode = moving_left(3);
        bad_mode.mode = 99;
        assert!(joint_state(Arm::Left, &bad_mode).is_err());
    }
}
