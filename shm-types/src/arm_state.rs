//! What one arm reports back every tick: measured state, what it last applied, its errors.
//!
//! Each arm process writes its [`ArmState`] into its own arm-state blackboard
//! (`<prefix>/v1/arm/<arm>/state`) once per 1 ms tick, for the same reason the setpoints go
//! through a blackboard (no allocation and no syscall per tick on either side; the arm's own loop
//! is real-time too, `docs/realtime.md`). bilbo-control reads it every
//! tick; `seq` tells it whether the state is new and how many ticks it missed, and
//! `last_setpoint_seq` which of its setpoints the arm actually applied.

use iceoryx2::prelude::ZeroCopySend;

use crate::bounds::{MAX_ABS_DQ, MAX_ABS_Q};
use crate::codes::{wire_code, wire_flags};
use crate::error::{Field, WireError};
use crate::robot::{Arm, ArmBackend, RobotModelCode};
use crate::{Joints, WIRE_VERSION, validate};

wire_code! {
    /// What an arm is doing (the modes of bilbo-arm's `ArmMode`, same names).
    pub enum ArmMode: "arm mode" {
        /// Holding still, ready for a motion (FCI `Idle`).
        Idle = 1, "idle";
        /// A joint-position motion is running: the arm follows the setpoint stream (FCI `Move`).
        Moving = 2, "moving";
        /// A reflex stopped the arm; `error_flags` says why (FCI `Reflex`).
        Error = 3, "error";
        /// The robot cannot take a motion for a reason outside the driver: user stop pressed,
        /// guiding mode, recovery in progress (FCI `UserStopped`, `Guiding`, ...).
        Unavailable = 4, "unavailable";
    }
}

wire_flags! {
    /// The errors an arm reports. Bits 0–40 are libfranka's 41 robot error flags **in
    /// libfranka's wire order** (`research_interface::robot::Error`, as `franka::ERROR_NAMES` of
    /// franka-rs 0.4 lists them; bit i = name i), so an FCI state's flags and the simulated
    /// arm's (which raises the streaming ones under the same conditions, `docs/fci.md`) go onto
    /// the wire unchanged. Bits 41–47 are left for future libfranka flags; bits 48+ are bilbo's
    /// own, raised by bilbo-arm, never by libfranka.
    pub struct ArmErrorFlags(u64) {
        /// A measured joint position left its limits (replaces the FCI position flag since libfranka 0.15). (Relevant to joint-position streaming, `docs/fci.md`.)
        JOINT_POSITION_LIMITS_VIOLATION = 0, "joint_position_limits_violation";
        /// libfranka `cartesian_position_limits_violation` (not raised by joint-position streaming; kept so the bit order is libfranka's).
        CARTESIAN_POSITION_LIMITS_VIOLATION = 1, "cartesian_position_limits_violation";
        /// The robot's self-collision avoidance stopped it. (Relevant to joint-position streaming, `docs/fci.md`.)
        SELF_COLLISION_AVOIDANCE_VIOLATION = 2, "self_collision_avoidance_violation";
        /// A measured joint velocity exceeded its limit. (Relevant to joint-position streaming, `docs/fci.md`.)
        JOINT_VELOCITY_VIOLATION = 3, "joint_velocity_violation";
        /// libfranka `cartesian_velocity_violation` (not raised by joint-position streaming; kept so the bit order is libfranka's).
        CARTESIAN_VELOCITY_VIOLATION = 4, "cartesian_velocity_violation";
        /// libfranka `force_control_safety_violation` (not raised by joint-position streaming; kept so the bit order is libfranka's).
        FORCE_CONTROL_SAFETY_VIOLATION = 5, "force_control_safety_violation";
        /// An external joint torque exceeded the collision threshold. (Relevant to joint-position streaming, `docs/fci.md`.)
        JOINT_REFLEX = 6, "joint_reflex";
        /// An external Cartesian force exceeded the collision threshold. (Relevant to joint-position streaming, `docs/fci.md`.)
        CARTESIAN_REFLEX = 7, "cartesian_reflex";
        /// libfranka `max_goal_pose_deviation_violation` (not raised by joint-position streaming; kept so the bit order is libfranka's).
        MAX_GOAL_POSE_DEVIATION_VIOLATION = 8, "max_goal_pose_deviation_violation";
        /// libfranka `max_path_pose_deviation_violation` (not raised by joint-position streaming; kept so the bit order is libfranka's).
        MAX_PATH_POSE_DEVIATION_VIOLATION = 9, "max_path_pose_deviation_violation";
        /// libfranka `cartesian_velocity_profile_safety_violation` (not raised by joint-position streaming; kept so the bit order is libfranka's).
        CARTESIAN_VELOCITY_PROFILE_SAFETY_VIOLATION = 10, "cartesian_velocity_profile_safety_violation";
        /// The first command was not the current commanded position. (Relevant to joint-position streaming, `docs/fci.md`.)
        JOINT_POSITION_MOTION_GENERATOR_START_POSE_INVALID = 11, "joint_position_motion_generator_start_pose_invalid";
        /// A commanded position outside the joint limits. (Relevant to joint-position streaming, `docs/fci.md`.)
        JOINT_MOTION_GENERATOR_POSITION_LIMITS_VIOLATION = 12, "joint_motion_generator_position_limits_violation";
        /// A commanded velocity (backward difference) outside the limits. (Relevant to joint-position streaming, `docs/fci.md`.)
        JOINT_MOTION_GENERATOR_VELOCITY_LIMITS_VIOLATION = 13, "joint_motion_generator_velocity_limits_violation";
        /// The commanded acceleration exceeded its limit. (Relevant to joint-position streaming, `docs/fci.md`.)
        JOINT_MOTION_GENERATOR_VELOCITY_DISCONTINUITY = 14, "joint_motion_generator_velocity_discontinuity";
        /// The commanded jerk exceeded its limit. (Relevant to joint-position streaming, `docs/fci.md`.)
        JOINT_MOTION_GENERATOR_ACCELERATION_DISCONTINUITY = 15, "joint_motion_generator_acceleration_discontinuity";
        /// libfranka `cartesian_position_motion_generator_start_pose_invalid` (not raised by joint-position streaming; kept so the bit order is libfranka's).
        CARTESIAN_POSITION_MOTION_GENERATOR_START_POSE_INVALID = 16, "cartesian_position_motion_generator_start_pose_invalid";
        /// libfranka `cartesian_motion_generator_elbow_limit_violation` (not raised by joint-position streaming; kept so the bit order is libfranka's).
        CARTESIAN_MOTION_GENERATOR_ELBOW_LIMIT_VIOLATION = 17, "cartesian_motion_generator_elbow_limit_violation";
        /// libfranka `cartesian_motion_generator_velocity_limits_violation` (not raised by joint-position streaming; kept so the bit order is libfranka's).
        CARTESIAN_MOTION_GENERATOR_VELOCITY_LIMITS_VIOLATION = 18, "cartesian_motion_generator_velocity_limits_violation";
        /// libfranka `cartesian_motion_generator_velocity_discontinuity` (not raised by joint-position streaming; kept so the bit order is libfranka's).
        CARTESIAN_MOTION_GENERATOR_VELOCITY_DISCONTINUITY = 19, "cartesian_motion_generator_velocity_discontinuity";
        /// libfranka `cartesian_motion_generator_acceleration_discontinuity` (not raised by joint-position streaming; kept so the bit order is libfranka's).
        CARTESIAN_MOTION_GENERATOR_ACCELERATION_DISCONTINUITY = 20, "cartesian_motion_generator_acceleration_discontinuity";
        /// libfranka `cartesian_motion_generator_elbow_sign_inconsistent` (not raised by joint-position streaming; kept so the bit order is libfranka's).
        CARTESIAN_MOTION_GENERATOR_ELBOW_SIGN_INCONSISTENT = 21, "cartesian_motion_generator_elbow_sign_inconsistent";
        /// libfranka `cartesian_motion_generator_start_elbow_invalid` (not raised by joint-position streaming; kept so the bit order is libfranka's).
        CARTESIAN_MOTION_GENERATOR_START_ELBOW_INVALID = 22, "cartesian_motion_generator_start_elbow_invalid";
        /// libfranka `force_controller_desired_force_tolerance_violation` (not raised by joint-position streaming; kept so the bit order is libfranka's).
        FORCE_CONTROLLER_DESIRED_FORCE_TOLERANCE_VIOLATION = 23, "force_controller_desired_force_tolerance_violation";
        /// libfranka `start_elbow_sign_inconsistent` (not raised by joint-position streaming; kept so the bit order is libfranka's).
        START_ELBOW_SIGN_INCONSISTENT = 24, "start_elbow_sign_inconsistent";
        /// 20 or more consecutive command packets lost or late. (Relevant to joint-position streaming, `docs/fci.md`.)
        COMMUNICATION_CONSTRAINTS_VIOLATION = 25, "communication_constraints_violation";
        /// The power limit was exceeded. (Relevant to joint-position streaming, `docs/fci.md`.)
        POWER_LIMIT_VIOLATION = 26, "power_limit_violation";
        /// libfranka `cartesian_motion_generator_joint_position_limits_violation` (not raised by joint-position streaming; kept so the bit order is libfranka's).
        CARTESIAN_MOTION_GENERATOR_JOINT_POSITION_LIMITS_VIOLATION = 27, "cartesian_motion_generator_joint_position_limits_violation";
        /// libfranka `cartesian_motion_generator_joint_velocity_limits_violation` (not raised by joint-position streaming; kept so the bit order is libfranka's).
        CARTESIAN_MOTION_GENERATOR_JOINT_VELOCITY_LIMITS_VIOLATION = 28, "cartesian_motion_generator_joint_velocity_limits_violation";
        /// libfranka `cartesian_motion_generator_joint_velocity_discontinuity` (not raised by joint-position streaming; kept so the bit order is libfranka's).
        CARTESIAN_MOTION_GENERATOR_JOINT_VELOCITY_DISCONTINUITY = 29, "cartesian_motion_generator_joint_velocity_discontinuity";
        /// libfranka `cartesian_motion_generator_joint_acceleration_discontinuity` (not raised by joint-position streaming; kept so the bit order is libfranka's).
        CARTESIAN_MOTION_GENERATOR_JOINT_ACCELERATION_DISCONTINUITY = 30, "cartesian_motion_generator_joint_acceleration_discontinuity";
        /// libfranka `cartesian_position_motion_generator_invalid_frame_flag` (not raised by joint-position streaming; kept so the bit order is libfranka's).
        CARTESIAN_POSITION_MOTION_GENERATOR_INVALID_FRAME_FLAG = 31, "cartesian_position_motion_generator_invalid_frame_flag";
        /// libfranka `controller_torque_discontinuity` (not raised by joint-position streaming; kept so the bit order is libfranka's).
        CONTROLLER_TORQUE_DISCONTINUITY = 32, "controller_torque_discontinuity";
        /// libfranka `joint_p2p_insufficient_torque_for_planning` (not raised by joint-position streaming; kept so the bit order is libfranka's).
        JOINT_P2P_INSUFFICIENT_TORQUE_FOR_PLANNING = 33, "joint_p2p_insufficient_torque_for_planning";
        /// A joint torque left its range. (Relevant to joint-position streaming, `docs/fci.md`.)
        TAU_J_RANGE_VIOLATION = 34, "tau_J_range_violation";
        /// libfranka `instability_detected` (not raised by joint-position streaming; kept so the bit order is libfranka's).
        INSTABILITY_DETECTED = 35, "instability_detected";
        /// libfranka `joint_move_in_wrong_direction` (not raised by joint-position streaming; kept so the bit order is libfranka's).
        JOINT_MOVE_IN_WRONG_DIRECTION = 36, "joint_move_in_wrong_direction";
        /// libfranka `cartesian_spline_motion_generator_violation` (not raised by joint-position streaming; kept so the bit order is libfranka's).
        CARTESIAN_SPLINE_MOTION_GENERATOR_VIOLATION = 37, "cartesian_spline_motion_generator_violation";
        /// libfranka `joint_via_motion_generator_planning_joint_limit_violation` (not raised by joint-position streaming; kept so the bit order is libfranka's).
        JOINT_VIA_MOTION_GENERATOR_PLANNING_JOINT_LIMIT_VIOLATION = 38, "joint_via_motion_generator_planning_joint_limit_violation";
        /// libfranka `base_acceleration_initialization_timeout` (not raised by joint-position streaming; kept so the bit order is libfranka's).
        BASE_ACCELERATION_INITIALIZATION_TIMEOUT = 39, "base_acceleration_initialization_timeout";
        /// libfranka `base_acceleration_invalid_reading` (not raised by joint-position streaming; kept so the bit order is libfranka's).
        BASE_ACCELERATION_INVALID_READING = 40, "base_acceleration_invalid_reading";
        /// bilbo: a setpoint read from the blackboard failed validation and was not applied.
        SETPOINT_INVALID = 48, "setpoint_invalid";
        /// bilbo: the newest setpoint was older than the arm's watchdog limit.
        SETPOINT_STALE = 49, "setpoint_stale";
    }
}

/// One tick of one arm's state.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[type_name("bilbo::v1::ArmState")]
pub struct ArmState {
    /// [`WIRE_VERSION`].
    pub version: u32,
    /// [`Arm`] code: which arm wrote this (so a crossed-over service is detected).
    pub arm: u8,
    /// [`ArmMode`] code.
    pub mode: u8,
    /// [`RobotModelCode`] of this arm.
    pub robot_model: u8,
    /// [`ArmBackend`] code.
    pub backend: u8,
    /// The arm's tick counter, +1 per tick; 0 only in the [`ArmState::unset`] placeholder.
    pub seq: u64,
    /// When the state was measured (CLOCK_MONOTONIC, ns).
    pub t_ns: u64,
    /// `seq` of the last [`crate::JointSetpoint`] the arm applied (0: none yet).
    pub last_setpoint_seq: u64,
    /// [`ArmErrorFlags`] bits; empty unless something went wrong.
    pub error_flags: u64,
    /// Measured positions (rad).
    pub q: Joints,
    /// Measured velocities (rad/s).
    pub dq: Joints,
    /// The position last commanded to the joints (Franka `q_d`), rad.
    pub q_commanded: Joints,
}

const _: () = assert!(size_of::<ArmState>() == 4 + 4 + 4 * 8 + 3 * 56);

impl ArmState {
    /// The value an arm-state blackboard is created with: "no state measured yet".
    pub const fn unset(arm: Arm) -> ArmState {
        ArmState {
            version: WIRE_VERSION,
            arm: arm.code(),
            mode: 0,
            robot_model: 0,
            backend: 0,
            seq: 0,
            t_ns: 0,
            last_setpoint_seq: 0,
            error_flags: 0,
            q: [0.0; 7],
            dq: [0.0; 7],
            q_commanded: [0.0; 7],
        }
    }

    /// True for the [`ArmState::unset`] placeholder (check after [`ArmState::validate`]).
    pub fn is_unset(&self) -> bool {
        self.seq == 0
    }

    /// The arm, checked.
    pub fn arm(&self) -> Result<Arm, WireError> {
        Arm::decode(self.arm, Field::new("ArmState", "arm"))
    }

    /// The mode, checked.
    pub fn mode(&self) -> Result<ArmMode, WireError> {
        ArmMode::decode(self.mode, Field::new("ArmState", "mode"))
    }

    /// The error flags, checked.
    pub fn errors(&self) -> Result<ArmErrorFlags, WireError> {
        ArmErrorFlags::decode(self.error_flags, Field::new("ArmState", "error_flags"))
    }

    /// [`ArmState::validate`], and that the state was written by the `expected` arm (a reader
    /// of `arm/left/state` must never act on the right arm's state).
    pub fn validate_for(&self, expected: Arm) -> Result<(), WireError> {
        self.validate()?;
        if self.arm()? != expected {
            return Err(WireError::Inconsistent {
                at: Field::new("ArmState", "arm"),
                reason: "the state comes from the other arm",
            });
        }
        Ok(())
    }

    /// Checks version, codes, flags, finiteness, ranges and the mode/error consistency.
    pub fn validate(&self) -> Result<(), WireError> {
        const TY: &str = "ArmState";
        validate::version(TY, self.version)?;
        let arm = self.arm()?;
        if self.seq == 0 {
            if *self != Self::unset(arm) {
                return Err(WireError::Inconsistent {
                    at: Field::new(TY, "seq"),
                    reason: "seq 0 marks the unset placeholder, whose fields other than version and arm must all be zero",
                });
            }
            return Ok(());
        }
        let mode = self.mode()?;
        RobotModelCode::decode(self.robot_model, Field::new(TY, "robot_model"))?;
        ArmBackend::decode(self.backend, Field::new(TY, "backend"))?;
        let errors = self.errors()?;
        validate::joints(Field::new(TY, "q"), &self.q, MAX_ABS_Q)?;
        validate::joints(Field::new(TY, "dq"), &self.dq, MAX_ABS_DQ)?;
        validate::joints(Field::new(TY, "q_commanded"), &self.q_commanded, MAX_ABS_Q)?;
        match mode {
            ArmMode::Error if errors.is_empty() => Err(WireError::Inconsistent {
                at: Field::new(TY, "error_flags"),
                reason: "mode error requires at least one error flag",
            }),
            ArmMode::Moving if !errors.is_empty() => Err(WireError::Inconsistent {
                at: Field::new(TY, "error_flags"),
                reason: "a moving arm cannot have error flags set (an error aborts the motion)",
            }),
            _ => Ok(()),
        }
    }
}
