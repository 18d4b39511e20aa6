//! What one arm reports back every tick: measured state, what it last applied, its errors.
//!
//! Each arm process writes its [`ArmState`] into its own arm-state blackboard
//! (`<prefix>/v1/arm/<arm>/state`) once per 1 ms tick, for the same reason the setpoints go
//! through a blackboard (no allocation and no syscall per tick on either side; the arm's own loop
//! is real-time too, franka.md §2: "in the loop: no allocation"). bilbo-control reads it every
//! tick; `seq` tells it whether the state is new and how many ticks it missed, and
//! `last_setpoint_seq` which of its setpoints the arm actually applied.

use iceoryx2::prelude::ZeroCopySend;

use crate::bounds::{MAX_ABS_DQ, MAX_ABS_Q};
use crate::codes::{wire_code, wire_flags};
use crate::error::{Field, WireError};
use crate::robot::{Arm, ArmBackend, RobotModelCode};
use crate::{Joints, WIRE_VERSION, validate};

wire_code! {
    /// What an arm is doing.
    pub enum ArmMode: "arm mode" {
        /// Connected and holding still, not following setpoints.
        Idle = 1, "idle";
        /// Following the setpoint stream.
        Following = 2, "following";
        /// The motion was aborted by an error; `error_flags` says which (Franka "Reflex" mode).
        Error = 3, "error";
        /// Automatic error recovery is running.
        Recovering = 4, "recovering";
        /// The user stop (external activation device) is pressed.
        UserStopped = 5, "user_stopped";
    }
}

wire_flags! {
    /// The errors an arm reports. Bits 0–12 are the libfranka error names relevant to
    /// joint-position streaming (franka.md §1.7, libfranka `errors.h`), which the simulated arm
    /// raises under the same conditions as the real controller; bits 32+ are bilbo's own.
    pub struct ArmErrorFlags(u64) {
        /// The first command was not the current (commanded) position.
        JOINT_POSITION_MOTION_GENERATOR_START_POSE_INVALID = 0, "joint_position_motion_generator_start_pose_invalid";
        /// A commanded position outside the joint limits.
        JOINT_MOTION_GENERATOR_POSITION_LIMITS_VIOLATION = 1, "joint_motion_generator_position_limits_violation";
        /// A commanded velocity (backward difference) outside the limits.
        JOINT_MOTION_GENERATOR_VELOCITY_LIMITS_VIOLATION = 2, "joint_motion_generator_velocity_limits_violation";
        /// The commanded acceleration exceeded its limit.
        JOINT_MOTION_GENERATOR_VELOCITY_DISCONTINUITY = 3, "joint_motion_generator_velocity_discontinuity";
        /// The commanded jerk exceeded its limit.
        JOINT_MOTION_GENERATOR_ACCELERATION_DISCONTINUITY = 4, "joint_motion_generator_acceleration_discontinuity";
        /// 20 or more consecutive command packets were lost or late (franka.md §2).
        COMMUNICATION_CONSTRAINTS_VIOLATION = 5, "communication_constraints_violation";
        /// An external joint torque exceeded the collision threshold.
        JOINT_REFLEX = 6, "joint_reflex";
        /// An external Cartesian force exceeded the collision threshold.
        CARTESIAN_REFLEX = 7, "cartesian_reflex";
        /// The robot's self-collision avoidance stopped it.
        SELF_COLLISION_AVOIDANCE_VIOLATION = 8, "self_collision_avoidance_violation";
        /// The power limit was exceeded.
        POWER_LIMIT_VIOLATION = 9, "power_limit_violation";
        /// A joint torque left its range.
        TAU_J_RANGE_VIOLATION = 10, "tau_j_range_violation";
        /// A measured joint position left its limits (replaces the FCI position flag since 0.15).
        JOINT_POSITION_LIMITS_VIOLATION = 11, "joint_position_limits_violation";
        /// A measured joint velocity exceeded its limit.
        JOINT_VELOCITY_VIOLATION = 12, "joint_velocity_violation";
        /// bilbo: a setpoint read from the blackboard failed validation and was not applied.
        SETPOINT_INVALID = 32, "setpoint_invalid";
        /// bilbo: the newest setpoint was older than the arm's watchdog limit.
        SETPOINT_STALE = 33, "setpoint_stale";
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
            ArmMode::Following if !errors.is_empty() => Err(WireError::Inconsistent {
                at: Field::new(TY, "error_flags"),
                reason: "an arm that is following setpoints cannot have error flags set",
            }),
            _ => Ok(()),
        }
    }
}
