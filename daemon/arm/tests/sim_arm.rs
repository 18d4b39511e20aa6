//! The simulated arm applies the Franka controller's checks, with its error names, at the tick
//! the offending command is consumed, and then holds.

mod common;

use bilbo_arm::{
    ArmDriver, ArmMode, COMMUNICATION_CONSTRAINTS_VIOLATION, JitterBuffer, PushOutcome, SimConfig,
    SimDriver, SimulatedArm,
};
use bilbo_config::RobotModel;
use bilbo_trajectory::{DT, Joints, Quantity, RestTolerance, verify};
use common::{HOME, min_jerk, sp, stream, with_hold};

const DEPTH: u64 = 2;

#[test]
fn a_smooth_trajectory_streams_without_error_and_the_arm_converges() {
    let fer = RobotModel::Fer.limits();
    let traj = with_hold(min_jerk(0, 0.5, 1.5, HOME), 300);
    assert!(verify(&traj, &fer, RestTolerance::default(), Some(&HOME)).passed());

    let mut arm = SimulatedArm::new(&fer, HOME, SimConfig::default()).unwrap();
    let mut buf = JitterBuffer::new(16, DEPTH).unwrap();
    let states = stream(&mut arm, &mut buf, &traj, 1000);

    for s in &states {
        assert_eq!(s.fault, None, "tick {}", s.tick);
    }
    let s = buf.stats();
    assert_eq!(s.missed, 0, "every setpoint on time: {s:?}");
    assert_eq!(s.consumed, traj.len() as u64);
    assert!(s.duplicates > 0, "the harness re-reads: {s:?}");

    // The last setpoint is consumed DEPTH ticks after it arrived.
    let last = &states[traj.len() - 1 + DEPTH as usize];
    assert_eq!(last.last_seq, Some(traj.len() as u64 - 1));
    assert_eq!(last.mode, ArmMode::Moving);
    assert_eq!(last.q_d, *traj.last().unwrap());
    // 300 ms of hold at 30 Hz: the measured joints sit on the command.
    for j in 0..7 {
        assert!(
            (last.q[j] - last.q_d[j]).abs() < 1e-9,
            "J{} {}",
            j + 1,
            last.q[j]
        );
        assert!(last.dq[j].abs() < 1e-6);
    }
    // During the move the measured joint follows closely (the lag is about -a / w^2) and
    // barely overshoots the target.
    let peak = states.iter().map(|s| s.q[0]).fold(f64::MIN, f64::max);
    assert!(peak <= HOME[0] + 0.5 + 1e-5, "{peak}");
    let worst_lag = states
        .iter()
        .map(|s| (s.q[0] - s.q_d[0]).abs())
        .fold(0.0, f64::max);
    assert!(worst_lag < 2e-3 && worst_lag > 1e-6, "{worst_lag}");
    assert_eq!(last.command_success_rate, 1.0);

    arm.finish_motion();
    assert_eq!(arm.mode(), ArmMode::Idle);
    assert_eq!(arm.current_state().fault, None);
}

#[test]
fn a_jump_is_named_at_the_tick_it_is_consumed_and_the_arm_holds() {
    let fer = RobotModel::Fer.limits();
    let mut traj = with_hold(min_jerk(0, 0.5, 1.5, HOME), 300);
    let jump_at = 700;
    for q in traj.iter_mut().skip(jump_at) {
        q[2] += 1e-3; // J3: 1 rad/s in one tick (inside the box), 1000 rad/s^2 (not)
    }
    // The verifier names the same thing at the same sample.
    let v = verify(&traj, &fer, RestTolerance::default(), Some(&HOME));
    let first = v.first_violation.unwrap();
    assert_eq!(
        (first.joint, first.sample, first.quantity),
        (3, jump_at, Quantity::Acceleration)
    );

    let mut arm = SimulatedArm::new(&fer, HOME, SimConfig::default()).unwrap();
    let mut buf = JitterBuffer::new(16, DEPTH).unwrap();
    let t0 = 5000;
    let states = stream(&mut arm, &mut buf, &traj, t0);

    // Seq k is consumed at t0 + k + DEPTH.
    let at = jump_at + DEPTH as usize;
    let before = &states[at - 1];
    assert_eq!(before.mode, ArmMode::Moving);
    assert_eq!(before.fault, None);
    let s = &states[at];
    assert_eq!(s.mode, ArmMode::Error);
    let f = s.fault.clone().unwrap();
    assert_eq!(f.error, "joint_motion_generator_velocity_discontinuity");
    assert_eq!(f.tick, t0 + at as u64);
    let v = f.violation.unwrap();
    assert_eq!((v.joint, v.quantity), (3, Quantity::Acceleration));
    assert!(v.value.abs() > fer.ddq_max[2]);
    // The jerk broke too: both flags are up, as on the robot.
    assert!(
        s.errors
            .contains("joint_motion_generator_velocity_discontinuity")
    );
    assert!(
        s.errors
            .contains("joint_motion_generator_acceleration_discontinuity")
    );
    assert!(
        !s.errors
            .contains("joint_motion_generator_velocity_limits_violation")
    );

    // It holds the last command that passed, and ignores everything after.
    let held = traj[jump_at - 1];
    for s in &states[at..] {
        assert_eq!(s.q_d, held);
        assert_eq!(s.dq_d, [0.0; 7]);
        assert_eq!(s.mode, ArmMode::Error);
    }
    assert!(arm.stats().ignored_in_error > 0);
    let end = states.last().unwrap();
    assert!(
        (end.q[0] - held[0]).abs() < 1e-3,
        "measured converges on the hold"
    );

    // After recovery a motion from the held position runs again.
    arm.recover();
    assert_eq!(arm.mode(), ArmMode::Idle);
    buf.reset();
    let restart = with_hold(vec![held], 50);
    for (i, q) in restart.iter().enumerate() {
        let (seq, t) = (10_000 + i as u64, end.tick + 1 + i as u64);
        buf.push(sp(seq, *q));
        let s = arm.step(t, buf.pop_for_tick(t).as_ref());
        assert_eq!(s.fault, None);
    }
    assert_eq!(arm.mode(), ArmMode::Moving);
    assert_eq!(arm.current_state().errors.bits(), 0);
}

#[test]
fn the_fr3_velocity_curve_is_caught_near_the_limit_but_not_on_the_fer() {
    // Joint 2 from 1.5 rad, +0.25 rad in 0.5 s: peak 0.94 rad/s, inside both boxes
    // (2.175 / 2.62) but above the FR3's curve near its upper limit.
    let mut base = HOME;
    base[1] = 1.5;
    let traj = with_hold(min_jerk(1, 0.25, 0.5, base), 100);

    let fr3 = RobotModel::Fr3.limits();
    let mut arm = SimulatedArm::new(&fr3, base, SimConfig::default()).unwrap();
    let mut buf = JitterBuffer::new(16, DEPTH).unwrap();
    let states = stream(&mut arm, &mut buf, &traj, 0);
    let f = states
        .iter()
        .find_map(|s| s.fault.clone())
        .expect("FR3 faults");
    assert_eq!(f.error, "joint_motion_generator_velocity_limits_violation");
    let v = f.violation.unwrap();
    assert_eq!((v.joint, v.quantity), (2, Quantity::Velocity));
    assert!(v.value < fr3.dq_max[1], "inside the box: {}", v.value);
    assert!(v.value > v.limit, "above the curve {}", v.limit);
    // The same sample is where the verifier puts it.
    let first = verify(&traj, &fr3, RestTolerance::default(), Some(&base))
        .first_violation
        .unwrap();
    assert_eq!(f.tick, first.sample as u64 + DEPTH);

    let fer = RobotModel::Fer.limits();
    let mut arm = SimulatedArm::new(&fer, base, SimConfig::default()).unwrap();
    let mut buf = JitterBuffer::new(16, DEPTH).unwrap();
    let states = stream(&mut arm, &mut buf, &traj, 0);
    assert!(states.iter().all(|s| s.fault.is_none()));
}

/// A started motion holding `HOME`, at tick 10.
fn moving_arm(limits: &bilbo_config::JointLimits) -> SimulatedArm<'_> {
    let mut arm = SimulatedArm::new(limits, HOME, SimConfig::default()).expect("valid arm");
    for t in 0..10u64 {
        let s = arm.step(t, Some(&sp(t, HOME)));
        assert_eq!(s.mode, ArmMode::Moving);
    }
    arm
}

#[test]
fn nineteen_lost_packets_pass_the_twentieth_aborts() {
    let fer = RobotModel::Fer.limits();
    let mut arm = moving_arm(&fer);
    for i in 1..=19u64 {
        let s = arm.step(9 + i, None);
        assert_eq!(s.mode, ArmMode::Moving, "lost {i}");
        assert_eq!(s.lost_in_row, i as u32);
    }
    // A new setpoint resets the count.
    let s = arm.step(29, Some(&sp(29, HOME)));
    assert_eq!((s.mode, s.lost_in_row), (ArmMode::Moving, 0));
    assert!(
        (s.command_success_rate - 11.0 / 30.0).abs() < 1e-12,
        "{}",
        s.command_success_rate
    );

    for i in 1..=19u64 {
        assert_eq!(arm.step(29 + i, None).mode, ArmMode::Moving);
    }
    let s = arm.step(49, None);
    assert_eq!(s.mode, ArmMode::Error);
    let f = s.fault.unwrap();
    assert_eq!(f.error, COMMUNICATION_CONSTRAINTS_VIOLATION);
    assert_eq!(f.tick, 49);
    assert!(f.violation.is_none());
    assert!(s.errors.contains(COMMUNICATION_CONSTRAINTS_VIOLATION));
    assert_eq!(arm.stats().lost_packets, 39);
}

#[test]
fn a_stalled_caller_is_lost_packets_too() {
    let fer = RobotModel::Fer.limits();
    let mut arm = moving_arm(&fer);
    // The caller skips 19 ticks: the robot saw 19 ticks without a packet, then this one.
    let s = arm.step(9 + 20, Some(&sp(100, HOME)));
    assert_eq!(s.mode, ArmMode::Moving);
    assert_eq!(arm.stats().lost_packets, 19);
    // Skipping 20 is fatal, and the fault is at the 20th skipped tick.
    let s = arm.step(29 + 21, Some(&sp(101, HOME)));
    assert_eq!(s.mode, ArmMode::Error);
    assert_eq!(s.fault.unwrap().tick, 29 + 20);
    // A tick that does not advance is ignored.
    let before = arm.stats().ticks;
    arm.step(10, Some(&sp(102, HOME)));
    assert_eq!(arm.stats().ticks, before);
    assert_eq!(arm.stats().stale_ticks, 1);
}

/// A cubic from rest (constant jerk 20 rad/s^3 on every joint): acceleration is not zero, so
/// extrapolation is visible.
fn cubic(n: usize) -> Vec<Joints> {
    (0..n)
        .map(|k| {
            let t = k as f64 * DT;
            let mut q = HOME;
            for x in q.iter_mut() {
                *x += 20.0 * t * t * t / 6.0;
            }
            q
        })
        .collect()
}

#[test]
fn a_late_packet_is_extrapolated_with_constant_acceleration() {
    let fer = RobotModel::Fer.limits();
    let traj = cubic(200);
    let mut arm = SimulatedArm::new(&fer, HOME, SimConfig::default()).unwrap();
    let mut buf = JitterBuffer::new(8, DEPTH).unwrap();
    let late = 120u64;
    let mut states = Vec::new();
    // Seq k arrives during tick k, except `late`, which arrives 3 ticks late (DEPTH + 1).
    for t in 0..(traj.len() as u64 + DEPTH) {
        if t < traj.len() as u64 && t != late {
            assert_eq!(buf.push(sp(t, traj[t as usize])), PushOutcome::Accepted);
        }
        if t == late + DEPTH + 1 {
            assert_eq!(buf.push(sp(late, traj[late as usize])), PushOutcome::Late);
        }
        states.push(arm.step(t, buf.pop_for_tick(t).as_ref()));
    }
    let at = (late + DEPTH) as usize;
    let s = &states[at];
    assert_eq!(s.mode, ArmMode::Moving);
    assert_eq!(s.lost_in_row, 1);
    assert_eq!(s.last_seq, Some(late - 1));
    let (q1, q2, q3) = (
        traj[late as usize - 1],
        traj[late as usize - 2],
        traj[late as usize - 3],
    );
    for j in 0..7 {
        // Constant acceleration: v' = v + a dt, q' = q + v' dt, i.e. 3 q1 - 3 q2 + q3.
        let v1 = (q1[j] - q2[j]) / DT;
        let a1 = (v1 - (q2[j] - q3[j]) / DT) / DT;
        let expected = q1[j] + (v1 + a1 * DT) * DT;
        assert!((s.q_d[j] - expected).abs() < 1e-12, "J{}", j + 1);
        assert!((s.q_d[j] - (3.0 * q1[j] - 3.0 * q2[j] + q3[j])).abs() < 1e-12);
        // What the controller derives from it: the same acceleration, velocity one step on.
        assert!((s.ddq_d[j] - a1).abs() < 1e-6, "{} vs {a1}", s.ddq_d[j]);
        assert!((s.dq_d[j] - (v1 + a1 * DT)).abs() < 1e-9);
        // And it is not the true sample, which had more acceleration (jerk > 0).
        assert!(traj[late as usize][j] > s.q_d[j]);
    }
    // The next packet is taken as it is, differenced against the extrapolated command.
    let next = &states[at + 1];
    assert_eq!(next.last_seq, Some(late + 1));
    assert_eq!(next.q_d, traj[late as usize + 1]);
    let dq = (traj[late as usize + 1][0] - s.q_d[0]) / DT;
    assert!((next.dq_d[0] - dq).abs() < 1e-9);
    assert!(states.iter().all(|s| s.fault.is_none()));
}

#[test]
fn a_repeated_seq_is_not_a_new_command() {
    let fer = RobotModel::Fer.limits();
    let traj = cubic(200);
    let mut arm = SimulatedArm::new(&fer, HOME, SimConfig::default()).unwrap();
    for t in 0..150u64 {
        arm.step(t, Some(&sp(t, traj[t as usize])));
    }
    // Seq 149 again at tick 150: extrapolated like a lost packet, not commanded again.
    let s = arm.step(150, Some(&sp(149, traj[149])));
    assert_eq!(s.mode, ArmMode::Moving);
    assert_eq!(s.lost_in_row, 1);
    assert_eq!(s.last_seq, Some(149));
    assert_eq!(arm.stats().repeated_setpoints, 1);
    assert!(s.q_d[0] > traj[149][0], "moved on by extrapolation");
    let s = arm.step(151, Some(&sp(151, traj[151])));
    assert_eq!((s.mode, s.lost_in_row), (ArmMode::Moving, 0));

    // What the rule prevents: the same q under a new seq is a fresh command that stops the
    // joints in one tick.
    let mut arm = SimulatedArm::new(&fer, HOME, SimConfig::default()).unwrap();
    for t in 0..150u64 {
        arm.step(t, Some(&sp(t, traj[t as usize])));
    }
    let s = arm.step(150, Some(&sp(150, traj[149])));
    assert_eq!(s.mode, ArmMode::Error);
    assert_eq!(
        s.fault.unwrap().error,
        "joint_motion_generator_velocity_discontinuity"
    );
}

#[test]
fn a_start_pose_mismatch_is_rejected() {
    let fer = RobotModel::Fer.limits();
    let mut arm = SimulatedArm::new(&fer, HOME, SimConfig::default()).unwrap();
    arm.step(0, None);
    let mut off = HOME;
    off[3] += 1e-4;
    let s = arm.step(1, Some(&sp(0, off)));
    assert_eq!(s.mode, ArmMode::Error);
    let f = s.fault.unwrap();
    assert_eq!(
        f.error,
        "joint_position_motion_generator_start_pose_invalid"
    );
    assert_eq!(f.tick, 1);
    let v = f.violation.unwrap();
    assert_eq!(
        (v.joint, v.quantity, v.value, v.limit),
        (4, Quantity::StartPose, off[3], HOME[3])
    );
    assert_eq!(s.q_d, HOME);

    // Within the tolerance (1e-9 rad) the motion starts.
    let mut arm = SimulatedArm::new(&fer, HOME, SimConfig::default()).unwrap();
    let mut near = HOME;
    near[3] += 5e-10;
    assert_eq!(arm.step(0, Some(&sp(0, near))).mode, ArmMode::Moving);
}

#[test]
fn finishing_while_moving_is_a_fault_and_at_rest_is_not() {
    let fer = RobotModel::Fer.limits();
    let traj = cubic(100);
    let mut arm = SimulatedArm::new(&fer, HOME, SimConfig::default()).unwrap();
    for t in 0..100u64 {
        arm.step(t, Some(&sp(t, traj[t as usize])));
    }
    arm.finish_motion();
    let s = arm.current_state();
    assert_eq!(s.mode, ArmMode::Error);
    let f = s.fault.unwrap();
    assert_eq!(f.error, "joint_motion_generator_velocity_limits_violation");
    assert_eq!(f.violation.unwrap().quantity, Quantity::EndVelocity);

    let mut arm = moving_arm(&fer);
    arm.finish_motion();
    assert_eq!(arm.mode(), ArmMode::Idle);
    // A repeated seq while idle does not start a motion; a new one does.
    assert_eq!(arm.step(10, Some(&sp(9, HOME))).mode, ArmMode::Idle);
    assert_eq!(arm.step(11, Some(&sp(11, HOME))).mode, ArmMode::Moving);
}

#[test]
fn position_limits_and_nan_are_caught() {
    let fer = RobotModel::Fer.limits();
    let mut arm = moving_arm(&fer);
    let mut bad = HOME;
    bad[6] = f64::NAN;
    let s = arm.step(10, Some(&sp(10, bad)));
    let f = s.fault.unwrap();
    assert_eq!(f.error, "joint_motion_generator_position_limits_violation");
    assert_eq!(f.violation.unwrap().quantity, Quantity::NotFinite);
    assert_eq!(s.q_d, HOME);
    assert!(s.q_d.iter().all(|x| x.is_finite()));
}

#[test]
fn bad_construction_is_a_clear_error() {
    let fer = RobotModel::Fer.limits();
    let mut q = HOME;
    q[3] = 0.0; // above J4's q_max = -0.0698
    let e = SimulatedArm::new(&fer, q, SimConfig::default()).unwrap_err();
    let text = e.to_string();
    assert!(text.contains("joint 4") && text.contains("fer"), "{text}");
    let cfg = SimConfig {
        tracking_natural_frequency_hz: 0.0,
        ..SimConfig::default()
    };
    let e = SimulatedArm::new(&fer, HOME, cfg).unwrap_err();
    assert!(
        e.to_string().contains("tracking_natural_frequency_hz"),
        "{e}"
    );
    let cfg = SimConfig {
        lost_packet_limit: 0,
        ..SimConfig::default()
    };
    assert!(SimulatedArm::new(&fer, HOME, cfg).is_err());
}

#[test]
fn the_sim_driver_runs_the_cycle_contract() {
    let fer = RobotModel::Fer.limits();
    let mut d: Box<dyn ArmDriver + '_> =
        Box::new(SimDriver::new(&fer, HOME, SimConfig::default()).unwrap());
    assert_eq!(d.name(), "sim");
    // A command before any read is a misuse, not a guess.
    assert!(d.command(Some(&sp(0, HOME))).is_err());
    let s = d.read_state().unwrap();
    assert_eq!((s.mode, s.q_d), (ArmMode::Idle, HOME));
    d.command(Some(&sp(0, HOME))).unwrap();
    assert!(
        d.command(Some(&sp(1, HOME))).is_err(),
        "two commands in one cycle"
    );
    let s = d.read_state().unwrap();
    assert_eq!((s.mode, s.last_seq), (ArmMode::Moving, Some(0)));
    // A cycle closed without a command is a lost packet.
    let s = d.read_state().unwrap();
    assert_eq!(s.lost_in_row, 1);
    d.command(Some(&sp(2, HOME))).unwrap();
    let s = d.read_state().unwrap();
    assert_eq!(s.lost_in_row, 0);
    d.stop().unwrap();
    let s = d.read_state().unwrap();
    assert_eq!(s.mode, ArmMode::Idle);
    assert_eq!(s.fault, None);
}
