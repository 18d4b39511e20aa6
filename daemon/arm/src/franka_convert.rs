//! Translations between franka-rs and this crate's types: robot state, robot modes, error
//! flags, motion aborts and failures. Pure functions, so they are tested without a robot.

use bilbo_config::{JOINTS, JointLimits, RobotModel};
use bilbo_trajectory::Joints;
use franka::{ControlException, FciVersion, FrankaError, MoveStatus, RobotMode, RobotState};

use crate::error::ArmError;
use crate::state::{ArmMode, ArmState, ErrorFlags, Fault};

/// The FCI version a robot model speaks: the FER FCI v5, the FR3 FCI v10 (`docs/fci.md`, "What the franka backend asks of FCI").
pub fn fci_version_for(model: RobotModel) -> FciVersion {
    match model {
        RobotModel::Fer => FciVersion::V5,
        RobotModel::Fr3 | RobotModel::Fr3_2025 => FciVersion::V10,
    }
}

/// Our mode for the robot's.
pub fn arm_mode(mode: RobotMode) -> ArmMode {
    match mode {
        RobotMode::Idle => ArmMode::Idle,
        RobotMode::Move => ArmMode::Moving,
        RobotMode::Reflex => ArmMode::Error,
        RobotMode::Other
        | RobotMode::Guiding
        | RobotMode::UserStopped
        | RobotMode::AutomaticErrorRecovery => ArmMode::Unavailable,
    }
}

/// The arm state for a robot state. The driver fills in what only it knows (`last_seq`,
/// `lost_in_row`, and the fault of an aborted motion).
pub fn arm_state(rs: &RobotState) -> ArmState {
    let errors = ErrorFlags::from(&rs.current_errors);
    let mode = arm_mode(rs.robot_mode);
    let tick = rs.time.as_millis();
    let fault = if mode == ArmMode::Error || errors.any() {
        let flags = if errors.any() {
            errors
        } else {
            ErrorFlags::from(&rs.last_motion_errors)
        };
        flags.first().map(|error| Fault {
            error,
            tick,
            violation: None,
        })
    } else {
        None
    };
    ArmState {
        tick,
        mode,
        q: rs.q,
        dq: rs.dq,
        q_d: rs.q_d,
        dq_d: rs.dq_d,
        ddq_d: rs.ddq_d,
        last_seq: None,
        lost_in_row: 0,
        command_success_rate: rs.control_command_success_rate,
        errors,
        fault,
    }
}

/// A stable name for a move status, for a motion that ended without an error flag.
pub fn move_status_name(status: MoveStatus) -> &'static str {
    match status {
        MoveStatus::Success => "success",
        MoveStatus::MotionStarted => "motion_started",
        MoveStatus::Preempted => "preempted",
        MoveStatus::PreemptedDueToActivatedSafetyFunctions => {
            "preempted_due_to_activated_safety_functions"
        }
        MoveStatus::CommandRejectedDueToActivatedSafetyFunctions => {
            "command_rejected_due_to_activated_safety_functions"
        }
        MoveStatus::CommandNotPossibleRejected => "command_not_possible_rejected",
        MoveStatus::StartAtSingularPoseRejected => "start_at_singular_pose_rejected",
        MoveStatus::InvalidArgumentRejected => "invalid_argument_rejected",
        MoveStatus::ReflexAborted => "reflex_aborted",
        MoveStatus::EmergencyAborted => "emergency_aborted",
        MoveStatus::InputErrorAborted => "input_error_aborted",
        MoveStatus::Aborted => "aborted",
    }
}

/// Why a motion was aborted: the first of the robot's flags that aborted it, or else the move
/// status, or else `"control_exception"`.
pub fn fault_from_control_exception(e: &ControlException, tick: u64) -> (Fault, ErrorFlags) {
    let flags = ErrorFlags::from(&e.last_motion_errors);
    let error = flags
        .first()
        .or_else(|| e.move_status.map(move_status_name))
        .unwrap_or("control_exception");
    (
        Fault {
            error,
            tick,
            violation: None,
        },
        flags,
    )
}

/// A franka-rs failure while doing `operation` with the robot at `address`.
pub fn arm_error(
    address: &str,
    model: RobotModel,
    operation: &'static str,
    e: FrankaError,
) -> ArmError {
    match e {
        FrankaError::Network(message) => ArmError::Unreachable {
            address: address.to_string(),
            reason: message,
        },
        FrankaError::IncompatibleVersion {
            server_version,
            library_version,
        } => ArmError::ModelMismatch {
            address: address.to_string(),
            configured: model.name(),
            server_version,
            library_version,
        },
        FrankaError::Realtime(message) => ArmError::Realtime {
            address: address.to_string(),
            message,
        },
        FrankaError::Control(c) => ArmError::Franka {
            address: address.to_string(),
            operation,
            message: c.message,
        },
        FrankaError::Protocol(m)
        | FrankaError::Command(m)
        | FrankaError::InvalidOperation(m)
        | FrankaError::InvalidArgument(m)
        | FrankaError::Model(m) => ArmError::Franka {
            address: address.to_string(),
            operation,
            message: m,
        },
    }
}

/// The velocity limits the robot reported at connect time, next to our profile's at the same
/// pose. The FR3 reads its position-based curves from the URDF the robot serves
/// (`docs/fci.md`, "The FR3's velocity curves"), so the firmware, not the docs, is the truth: log this, and a difference means the
/// profile the planner used does not match the robot.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReportedVelocityLimits {
    /// The measured pose they were evaluated at.
    pub q: Joints,
    /// The robot's upper limits at `q` (rad/s).
    pub robot_upper: Joints,
    /// The robot's lower limits at `q` (rad/s).
    pub robot_lower: Joints,
    /// Our profile's upper limits at `q`.
    pub profile_upper: Joints,
    /// Our profile's lower limits at `q`.
    pub profile_lower: Joints,
}

impl ReportedVelocityLimits {
    /// Puts the robot's limits, as `Robot::{upper,lower}_joint_velocity_limits` returns them,
    /// next to `profile`'s at `q`. franka-rs returns the curves less its rate limiter's margin
    /// (`franka::JOINT_VELOCITY_LIMITS_TOLERANCE`, 1e-3 rad/s on the FR3); that margin is
    /// added back so that the curves themselves are compared with what FCI checks.
    pub fn compare(
        q: Joints,
        robot_upper: Joints,
        robot_lower: Joints,
        profile: &JointLimits,
    ) -> ReportedVelocityLimits {
        let mut profile_upper = [0.0; JOINTS];
        let mut profile_lower = [0.0; JOINTS];
        let (mut robot_upper, mut robot_lower) = (robot_upper, robot_lower);
        for j in 0..JOINTS {
            profile_upper[j] = profile.velocity_upper(j, q[j]);
            profile_lower[j] = profile.velocity_lower(j, q[j]);
            robot_upper[j] += franka::JOINT_VELOCITY_LIMITS_TOLERANCE[j];
            robot_lower[j] -= franka::JOINT_VELOCITY_LIMITS_TOLERANCE[j];
        }
        ReportedVelocityLimits {
            q,
            robot_upper,
            robot_lower,
            profile_upper,
            profile_lower,
        }
    }

    /// The joint (1-based) where the robot is *stricter* than our profile, and by how much
    /// (rad/s), if anywhere: the dangerous direction, since the planner trusted the profile.
    pub fn robot_stricter(&self) -> Option<(usize, f64)> {
        let mut worst: Option<(usize, f64)> = None;
        for j in 0..JOINTS {
            let by = (self.profile_upper[j] - self.robot_upper[j])
                .max(self.robot_lower[j] - self.profile_lower[j]);
            if by > 0.0 && worst.is_none_or(|(_, w)| by > w) {
                worst = Some((j + 1, by));
            }
        }
        worst
    }
}

impl std::fmt::Display for ReportedVelocityLimits {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "velocity limits at q = {:?}: ", self.q)?;
        for j in 0..JOINTS {
            write!(
                f,
                "J{} robot [{:.4}, {:.4}] profile [{:.4}, {:.4}]; ",
                j + 1,
                self.robot_lower[j],
                self.robot_upper[j],
                self.profile_lower[j],
                self.profile_upper[j]
            )?;
        }
        match self.robot_stricter() {
            Some((j, by)) => write!(
                f,
                "robot stricter than the profile at J{j} by {by:.4} rad/s"
            ),
            None => write!(f, "robot no stricter than the profile"),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use franka::{Duration, Errors};

    fn errors(names: &[&str]) -> Errors {
        let mut e = Errors::default();
        for n in names {
            e.0[Errors::index_of(n).unwrap()] = true;
        }
        e
    }

    #[test]
    fn robot_state_maps_field_by_field() {
        let mut rs = RobotState {
            time: Duration::from_millis(123_456),
            robot_mode: RobotMode::Move,
            control_command_success_rate: 0.97,
            ..RobotState::default()
        };
        rs.q = [0.1, -0.2, 0.3, -2.0, 0.5, 1.6, 0.7];
        rs.q_d = [0.11, -0.2, 0.3, -2.0, 0.5, 1.6, 0.7];
        rs.dq = [0.01; 7];
        rs.dq_d = [0.02; 7];
        rs.ddq_d = [0.03; 7];
        let s = arm_state(&rs);
        assert_eq!(s.tick, 123_456);
        assert_eq!(s.mode, ArmMode::Moving);
        assert_eq!(
            (s.q, s.q_d, s.dq, s.dq_d, s.ddq_d),
            (rs.q, rs.q_d, rs.dq, rs.dq_d, rs.ddq_d)
        );
        assert_eq!(s.command_success_rate, 0.97);
        assert!(!s.errors.any());
        assert_eq!(s.fault, None);
    }

    #[test]
    fn modes_map_to_what_the_daemon_can_do() {
        assert_eq!(arm_mode(RobotMode::Idle), ArmMode::Idle);
        assert_eq!(arm_mode(RobotMode::Move), ArmMode::Moving);
        assert_eq!(arm_mode(RobotMode::Reflex), ArmMode::Error);
        for m in [
            RobotMode::Other,
            RobotMode::Guiding,
            RobotMode::UserStopped,
            RobotMode::AutomaticErrorRecovery,
        ] {
            assert_eq!(arm_mode(m), ArmMode::Unavailable, "{m}");
        }
    }

    #[test]
    fn a_reflex_state_carries_the_robot_error_names() {
        let rs = RobotState {
            robot_mode: RobotMode::Reflex,
            time: Duration::from_millis(7),
            current_errors: errors(&[
                "joint_motion_generator_acceleration_discontinuity",
                "joint_motion_generator_velocity_discontinuity",
            ]),
            ..RobotState::default()
        };
        let s = arm_state(&rs);
        assert_eq!(s.mode, ArmMode::Error);
        assert!(
            s.errors
                .contains("joint_motion_generator_acceleration_discontinuity")
        );
        // The first flag in wire order is the fault's name, as in the sim.
        let f = s.fault.unwrap();
        assert_eq!(f.error, "joint_motion_generator_velocity_discontinuity");
        assert_eq!(f.tick, 7);

        // In reflex with the current flags already cleared, the motion's flags name it.
        let rs = RobotState {
            robot_mode: RobotMode::Reflex,
            last_motion_errors: errors(&["communication_constraints_violation"]),
            ..RobotState::default()
        };
        assert_eq!(
            arm_state(&rs).fault.unwrap().error,
            "communication_constraints_violation"
        );
    }

    #[test]
    fn control_exceptions_name_the_flag_then_the_status() {
        let mut e =
            ControlException::new("libfranka: Move command aborted: motion aborted by reflex!");
        e.last_motion_errors = errors(&["joint_position_motion_generator_start_pose_invalid"]);
        e.move_status = Some(MoveStatus::ReflexAborted);
        let (f, flags) = fault_from_control_exception(&e, 42);
        assert_eq!(
            f.error,
            "joint_position_motion_generator_start_pose_invalid"
        );
        assert_eq!(f.tick, 42);
        assert!(flags.contains("joint_position_motion_generator_start_pose_invalid"));

        let mut e = ControlException::new("libfranka: Move command preempted!");
        e.move_status = Some(MoveStatus::Preempted);
        assert_eq!(fault_from_control_exception(&e, 0).0.error, "preempted");
        let e = ControlException::new("something");
        assert_eq!(
            fault_from_control_exception(&e, 0).0.error,
            "control_exception"
        );
    }

    #[test]
    fn failures_name_the_address_and_what_we_were_doing() {
        let a = "172.16.0.2:1337";
        let e = arm_error(
            a,
            RobotModel::Fer,
            "connect",
            FrankaError::Network("refused".into()),
        );
        assert!(matches!(e, ArmError::Unreachable { .. }));
        assert!(e.to_string().contains(a), "{e}");

        let e = arm_error(
            a,
            RobotModel::Fer,
            "connect",
            FrankaError::IncompatibleVersion {
                server_version: 10,
                library_version: 5,
            },
        );
        let text = e.to_string();
        assert!(
            text.contains("not a 'fer'") && text.contains("version 10"),
            "{text}"
        );

        let e = arm_error(
            a,
            RobotModel::Fr3,
            "read state",
            FrankaError::Protocol("bad".into()),
        );
        assert_eq!(
            e.to_string(),
            format!("franka at {a}: read state failed: bad")
        );
        let e = arm_error(
            a,
            RobotModel::Fr3,
            "connect",
            FrankaError::Realtime("no RT".into()),
        );
        assert!(matches!(e, ArmError::Realtime { .. }));
    }

    #[test]
    fn models_pick_their_fci_version() {
        assert_eq!(fci_version_for(RobotModel::Fer), FciVersion::V5);
        assert_eq!(fci_version_for(RobotModel::Fr3), FciVersion::V10);
        assert_eq!(fci_version_for(RobotModel::Fr3_2025), FciVersion::V10);
    }

    #[test]
    fn reported_limits_flag_a_robot_stricter_than_the_profile() {
        let fr3 = RobotModel::Fr3.limits();
        let mut q = [0.0, 1.5, 0.0, -2.0, 0.0, 1.8, 0.8];
        // The curves franka-rs reads from the FR3 URDF it bundles (the robot serves the same
        // one, `docs/fci.md`, "The FR3's velocity curves") against our FR3 profile: equal.
        let from_urdf =
            franka::JointVelocityLimitsConfig::from_urdf(franka::model::FR3_URDF).unwrap();
        let upper = from_urdf.upper_limits(&q);
        let lower = from_urdf.lower_limits(&q);
        let r = ReportedVelocityLimits::compare(q, upper, lower, &fr3);
        for j in 0..JOINTS {
            assert!(
                (r.robot_upper[j] - r.profile_upper[j]).abs() < 1e-9
                    && (r.robot_lower[j] - r.profile_lower[j]).abs() < 1e-9,
                "J{}: robot [{}, {}] profile [{}, {}]",
                j + 1,
                r.robot_lower[j],
                r.robot_upper[j],
                r.profile_lower[j],
                r.profile_upper[j]
            );
        }
        assert_eq!(r.robot_stricter(), None);
        // J2 at 1.5 rad is on its curve, well below the 2.62 rad/s box (`docs/fci.md`, "The FR3's velocity curves").
        let curve = (2.0 * 2.585 * (1.7918 - 1.5_f64)).sqrt() - 0.20;
        assert!(
            (r.profile_upper[1] - curve).abs() < 1e-12,
            "{}",
            r.profile_upper[1]
        );
        assert!(curve < 1.1);
        // A robot that allows less on J2 than the profile is caught and named.
        let mut stricter = upper;
        stricter[1] -= 0.1;
        let lower = from_urdf.lower_limits(&q);
        let r = ReportedVelocityLimits::compare(q, stricter, lower, &fr3);
        let (j, by) = r.robot_stricter().unwrap();
        assert_eq!(j, 2);
        assert!(by > 0.09, "{by}");
        assert!(
            r.to_string().contains("stricter than the profile at J2"),
            "{r}"
        );
        // A robot more permissive than the profile is not a danger.
        q[1] = 0.0;
        let r = ReportedVelocityLimits::compare(q, [10.0; 7], [-10.0; 7], &fr3);
        assert_eq!(r.robot_stricter(), None);
    }
}
