//! The arm error bits are libfranka's: bit i is `franka::ERROR_NAMES[i]` (franka-rs 0.4, the
//! version bilbo-arm drives real arms with), so FCI flags go onto the wire unchanged.

use bilbo_shm_types::ArmErrorFlags;

#[test]
fn bits_0_to_40_are_libfrankas_error_flags_in_wire_order() {
    let franka: Vec<(u64, &str)> = franka::ERROR_NAMES
        .iter()
        .enumerate()
        .map(|(i, n)| (1u64 << i, *n))
        .collect();
    let ours: Vec<(u64, &str)> = ArmErrorFlags::ALL
        .iter()
        .map(|(f, n)| (f.bits(), *n))
        .filter(|(bits, _)| *bits < 1 << franka::errors::ERROR_COUNT)
        .collect();
    assert_eq!(ours, franka);
}

#[test]
fn the_streaming_errors_of_franka_md_are_there() {
    // docs/fci.md, "Error names": the flags relevant to joint-position streaming.
    for name in [
        "joint_position_motion_generator_start_pose_invalid",
        "joint_motion_generator_position_limits_violation",
        "joint_motion_generator_velocity_limits_violation",
        "joint_motion_generator_velocity_discontinuity",
        "joint_motion_generator_acceleration_discontinuity",
        "communication_constraints_violation",
        "joint_reflex",
        "cartesian_reflex",
        "self_collision_avoidance_violation",
        "power_limit_violation",
        "tau_J_range_violation",
        "joint_position_limits_violation",
        "joint_velocity_violation",
    ] {
        assert!(
            ArmErrorFlags::ALL.iter().any(|(_, n)| *n == name),
            "{name} missing"
        );
    }
    // bilbo's own flags sit above libfranka's range.
    assert!(ArmErrorFlags::SETPOINT_INVALID.bits() >= 1 << 41);
    assert!(ArmErrorFlags::SETPOINT_STALE.bits() >= 1 << 41);
}
