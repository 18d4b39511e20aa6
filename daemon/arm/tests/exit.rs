//! The arm process ends a running motion itself when it exits (`bilbo_arm::exit`): finished
//! at the last command while the arm holds still, stopped while it moves; either way the
//! simulated arm (which applies FCI's checks) ends idle and without a fault.

mod common;

use bilbo_arm::{
    ArmDriver, ArmMode, Ending, SimConfig, SimDriver, end_motion_at_exit, finish_if_still,
};
use bilbo_config::RobotModel;
use common::{HOME, min_jerk, sp, with_hold};

/// Streams `traj`, one setpoint per cycle, as the arm process does; returns the state the last
/// cycle opened with (what the process holds when it is asked to end).
fn stream(d: &mut SimDriver<'_>, traj: &[bilbo_trajectory::Joints]) -> bilbo_arm::ArmState {
    let mut last = None;
    for (k, q) in traj.iter().enumerate() {
        let state = d.read_state().expect("sim state");
        d.command(Some(&sp(k as u64, *q))).expect("sim command");
        last = Some(state);
    }
    last.expect("a non-empty trajectory")
}

#[test]
fn a_holding_arm_is_finished_at_its_last_command() {
    let fer = RobotModel::Fer.limits();
    let mut d = SimDriver::new(&fer, HOME, SimConfig::default()).unwrap();
    let traj = with_hold(min_jerk(0, 0.2, 1.0, HOME), 200);
    let last = stream(&mut d, &traj);
    assert_eq!(last.mode, ArmMode::Moving);
    assert_eq!(end_motion_at_exit(&mut d, &last).unwrap(), Ending::Finished);
    let after = d.read_state().unwrap();
    assert_eq!(after.mode, ArmMode::Idle, "{after:?}");
    assert!(after.fault.is_none(), "{:?}", after.fault);
    assert_eq!(after.q_d, *traj.last().unwrap());
}

#[test]
fn a_moving_arm_is_stopped_not_finished() {
    let fer = RobotModel::Fer.limits();
    let mut d = SimDriver::new(&fer, HOME, SimConfig::default()).unwrap();
    let traj = min_jerk(0, 0.4, 1.0, HOME);
    // Half way: the joint is at its fastest.
    let last = stream(&mut d, &traj[..traj.len() / 2]);
    assert!(last.dq_d[0] > 0.1, "moving: {:?}", last.dq_d);
    assert_eq!(end_motion_at_exit(&mut d, &last).unwrap(), Ending::Stopped);
    let after = d.read_state().unwrap();
    assert_eq!(after.mode, ArmMode::Idle, "{after:?}");
    assert!(after.fault.is_none(), "{:?}", after.fault);
}

#[test]
fn an_idle_arm_is_left_alone() {
    let fer = RobotModel::Fer.limits();
    let mut d = SimDriver::new(&fer, HOME, SimConfig::default()).unwrap();
    let state = d.read_state().unwrap();
    assert_eq!(state.mode, ArmMode::Idle);
    assert_eq!(
        end_motion_at_exit(&mut d, &state).unwrap(),
        Ending::NoMotion
    );
}

#[test]
fn a_left_stream_finishes_a_holding_arm_and_leaves_a_moving_one_alone() {
    let fer = RobotModel::Fer.limits();
    let mut d = SimDriver::new(&fer, HOME, SimConfig::default()).unwrap();
    let traj = with_hold(min_jerk(0, 0.2, 1.0, HOME), 200);
    let last = stream(&mut d, &traj);
    assert!(finish_if_still(&mut d, &last).unwrap());
    let after = d.read_state().unwrap();
    assert_eq!(after.mode, ArmMode::Idle, "{after:?}");
    assert!(after.fault.is_none(), "{:?}", after.fault);

    let mut d = SimDriver::new(&fer, HOME, SimConfig::default()).unwrap();
    let traj = min_jerk(0, 0.4, 1.0, HOME);
    let last = stream(&mut d, &traj[..traj.len() / 2]);
    assert!(!finish_if_still(&mut d, &last).unwrap());
    assert_eq!(d.read_state().unwrap().mode, ArmMode::Moving);
}
