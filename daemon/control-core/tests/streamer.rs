//! The per-arm streamer: every setpoint it emits passes an independent FciChecker on every path
//! (plan, end, requested stop, prevented violation, lost plan, skipped ticks, fault), both arms
//! start on the shared tick and come to rest on the same tick, and misuse is a clear error.
#![allow(clippy::unwrap_used)]

mod common;

use std::cell::RefCell;

use bilbo_config::{JOINTS, JointLimits, RobotModel};
use bilbo_control_core::stop::{StopDynamics, StopError, StopRung};
use bilbo_control_core::streamer::{
    ArmStreamer, Mode, StopCause, StopSettings, StreamerError, TickOutput,
};
use bilbo_control_core::{ArmSide, CommandedState, accept_trajectory};
use bilbo_trajectory::{FciChecker, Joints, Quantity, RestTolerance, Violation};
use common::{HOME, Target, centre, coast, plan_through};
use proptest::prelude::*;
use proptest::test_runner::{Config, TestRunner};

fn limits() -> (JointLimits, JointLimits) {
    (RobotModel::Fer.limits(), RobotModel::Fr3.limits())
}

fn settings(l: &JointLimits, r: &JointLimits) -> StopSettings {
    StopSettings::worst_case(&[l, r], StopDynamics::DEFAULT)
}

/// Checks every emitted setpoint of one arm as the robot would, and that the streamer's
/// reported backward differences are the ones the robot sees.
struct Robot<'a> {
    checker: FciChecker<'a>,
    received: usize,
    first_violation: Option<Violation>,
}

impl<'a> Robot<'a> {
    fn new(limits: &'a JointLimits, q: &Joints) -> Self {
        Robot {
            checker: FciChecker::at_rest(limits, q),
            received: 0,
            first_violation: None,
        }
    }

    fn receive(&mut self, out: &TickOutput) {
        let Some(sp) = out.setpoint else { return };
        let k = self.received;
        let mut first = None;
        let d = self.checker.step(&sp.q, k, true, &mut |v| {
            if first.is_none() {
                first = Some(v);
            }
        });
        if self.first_violation.is_none() {
            self.first_violation = first;
        }
        assert_eq!(d.velocity, sp.dq);
        assert_eq!(d.acceleration, sp.ddq);
        self.received += 1;
    }

    fn at_rest(&self) -> bool {
        CommandedState::of(&self.checker).is_at_rest()
    }
}

/// A fast rest-to-rest plan of one arm through one via state (fractions of range and limits).
fn plan(
    lim: &JointLimits,
    from: &Joints,
    via_q: &[f64; 7],
    via_v: &[f64; 7],
    frac: f64,
) -> Option<Vec<Joints>> {
    let mid = centre(lim);
    let mut t = Target {
        q: [0.0; JOINTS],
        v: [0.0; JOINTS],
        a: [0.0; JOINTS],
    };
    for j in 0..JOINTS {
        let half = 0.5 * (lim.q_max[j] - lim.q_min[j]);
        t.q[j] = mid[j] + via_q[j] * half;
        t.v[j] = via_v[j] * frac * lim.dq_max[j];
    }
    plan_through(lim, from, &[t], from, frac)
}

/// Pads the shorter of two plans with holds of its last sample (both arms move sample for sample).
fn same_length(mut a: Vec<Joints>, mut b: Vec<Joints>) -> (Vec<Joints>, Vec<Joints>) {
    let n = a.len().max(b.len());
    let la = *a.last().unwrap();
    let lb = *b.last().unwrap();
    a.resize(n, la);
    b.resize(n, lb);
    (a, b)
}

/// An accepted pair moving joint `j` of both arms 0.6 rad out and back.
fn simple_pair(j: usize) -> (Vec<Joints>, Vec<Joints>) {
    let (l, r) = limits();
    let mut via_q = [0.0; 7];
    let mut via_v = [0.0; 7];
    let mid_l = centre(&l);
    for k in 0..JOINTS {
        via_q[k] = (HOME[k] - mid_l[k]) / (0.5 * (l.q_max[k] - l.q_min[k]));
    }
    via_q[j] += 0.2;
    via_v[j] = 0.5;
    let left = plan(&l, &HOME, &via_q, &via_v, 0.9).unwrap();
    let right = plan(&r, &HOME, &via_q, &via_v, 0.9).unwrap();
    let (left, right) = same_length(left, right);
    accept_trajectory(
        &left,
        &right,
        &l,
        &r,
        &CommandedState::at_rest(HOME),
        &CommandedState::at_rest(HOME),
        RestTolerance::default(),
    )
    .unwrap();
    (left, right)
}

#[test]
fn an_accepted_plan_streams_sample_for_sample_from_the_shared_start_tick() {
    let (l, r) = limits();
    let (left, right) = simple_pair(0);
    let s = settings(&l, &r);
    let mut arms = [
        ArmStreamer::new(&l, HOME, s).unwrap(),
        ArmStreamer::new(&r, HOME, s).unwrap(),
    ];
    let plans = [&left, &right];
    let mut robots = [Robot::new(&l, &HOME), Robot::new(&r, &HOME)];
    for tick in 0..10 {
        for a in 0..2 {
            let out = arms[a].tick(tick, None, false);
            assert_eq!(out.mode, Mode::Holding);
            assert_eq!(out.setpoint.unwrap().q, HOME);
            robots[a].receive(&out);
        }
    }
    let start = 20;
    for a in 0..2 {
        arms[a].begin(plans[a], start).unwrap();
    }
    let mut done_at = [None, None];
    for tick in 10..start + left.len() as u64 + 10 {
        for a in 0..2 {
            let out = arms[a].tick(tick, Some(plans[a]), false);
            robots[a].receive(&out);
            let sp = out.setpoint.unwrap();
            if tick < start {
                assert_eq!(out.mode, Mode::Streaming { start_tick: start });
                assert_eq!(sp.q, HOME);
            } else if tick < start + left.len() as u64 {
                let k = (tick - start) as usize;
                assert_eq!(out.index, k);
                assert_eq!(sp.q, plans[a][k]);
            }
            if out.done {
                done_at[a] = Some(tick);
                assert_eq!(out.mode, Mode::Holding);
            }
        }
    }
    assert_eq!(done_at[0], Some(start + left.len() as u64 - 1));
    assert_eq!(done_at[0], done_at[1]);
    for a in 0..2 {
        assert!(
            robots[a].first_violation.is_none(),
            "{:?}",
            robots[a].first_violation
        );
        assert!(robots[a].at_rest());
        assert_eq!(arms[a].counters().prevented, 0);
        assert_eq!(arms[a].counters().stops, 0);
    }
}

#[test]
fn a_requested_stop_mid_plan_brings_both_arms_to_rest_on_the_same_tick() {
    let (l, r) = limits();
    let (left, right) = simple_pair(3);
    let s = settings(&l, &r);
    let mut arms = [
        ArmStreamer::new(&l, HOME, s).unwrap(),
        ArmStreamer::new(&r, HOME, s).unwrap(),
    ];
    let plans = [&left, &right];
    let mut robots = [Robot::new(&l, &HOME), Robot::new(&r, &HOME)];
    for a in 0..2 {
        arms[a].begin(plans[a], 0).unwrap();
    }
    let stop_at = left.len() as u64 / 3;
    let mut done_at = [None, None];
    for tick in 0..stop_at + 1000 {
        for a in 0..2 {
            let out = arms[a].tick(tick, Some(plans[a]), tick >= stop_at);
            robots[a].receive(&out);
            if tick == stop_at {
                assert_eq!(
                    out.mode,
                    Mode::Stopping {
                        cause: StopCause::Requested
                    }
                );
                let plan = out.stop.as_ref().unwrap();
                assert_eq!(plan.rung, StopRung::Synchronised);
                assert_eq!(out.index, 0);
            }
            if out.done && done_at[a].is_none() {
                done_at[a] = Some(tick);
            }
        }
    }
    let expected = stop_at + (s.duration_s * 1000.0).round() as u64 - 1;
    assert_eq!(done_at, [Some(expected), Some(expected)]);
    for a in 0..2 {
        assert!(robots[a].first_violation.is_none());
        assert!(robots[a].at_rest());
        assert_eq!(arms[a].mode(), Mode::Holding);
        assert_eq!(arms[a].counters().stops, 1);
        assert_eq!(arms[a].counters().unsynchronised_stops, 0);
    }
}

#[test]
fn skipped_ticks_advance_one_sample_per_setpoint_and_are_counted() {
    let (l, r) = limits();
    let (left, _) = simple_pair(1);
    let mut arm = ArmStreamer::new(&l, HOME, settings(&l, &r)).unwrap();
    let mut robot = Robot::new(&l, &HOME);
    arm.begin(&left, 5).unwrap();
    // A loop that wakes late: every 7th tick it jumps by 4 (3 skipped).
    let mut tick = 5;
    let mut skipped = 0;
    let mut emitted = 0;
    loop {
        let out = arm.tick(tick, Some(&left), false);
        robot.receive(&out);
        assert_eq!(out.index, emitted, "one sample per emitted setpoint");
        assert_eq!(out.setpoint.unwrap().q, left[emitted]);
        emitted += 1;
        skipped += out.skipped_ticks;
        if out.done {
            break;
        }
        tick += if emitted % 7 == 0 { 4 } else { 1 };
    }
    assert_eq!(emitted, left.len());
    assert!(skipped > 0);
    assert_eq!(arm.counters().skipped_ticks, skipped);
    assert_eq!(
        tick - 5,
        left.len() as u64 - 1 + skipped,
        "late by the skipped ticks"
    );
    assert!(
        robot.first_violation.is_none(),
        "{:?}",
        robot.first_violation
    );
    // A tick that does not advance emits nothing.
    let out = arm.tick(tick, Some(&left), false);
    assert!(out.setpoint.is_none());
    assert_eq!(arm.counters().stale_ticks, 1);
}

#[test]
fn a_violating_sample_is_never_emitted_the_stop_is_and_the_violation_is_reported() {
    let (l, r) = limits();
    let (mut left, _) = simple_pair(2);
    // Corrupt the plan mid-motion (it was accepted, then changed in memory).
    let k = left.len() / 2;
    left[k][2] += 0.01;
    let mut arm = ArmStreamer::new(&l, HOME, settings(&l, &r)).unwrap();
    let mut robot = Robot::new(&l, &HOME);
    arm.begin(&left, 0).unwrap();
    let mut prevented = None;
    for tick in 0..left.len() as u64 + 1000 {
        let out = arm.tick(tick, Some(&left), false);
        robot.receive(&out);
        if let Some(v) = &out.prevented {
            assert!(prevented.is_none());
            prevented = Some((tick, v.clone()));
            assert_eq!(
                out.mode,
                Mode::Stopping {
                    cause: StopCause::Prevented
                }
            );
            assert_ne!(out.setpoint.unwrap().q, left[k]);
        }
    }
    let (tick, v) = prevented.unwrap();
    assert_eq!(tick as usize, k);
    assert_eq!((v.joint, v.sample), (3, k));
    assert!(matches!(
        v.quantity,
        Quantity::Velocity | Quantity::Acceleration | Quantity::Jerk
    ));
    assert!(
        robot.first_violation.is_none(),
        "{:?}",
        robot.first_violation
    );
    assert!(robot.at_rest());
    assert_eq!(arm.counters().prevented, 1);
}

#[test]
fn a_step_at_the_start_of_an_unaccepted_plan_is_prevented_and_the_arm_holds() {
    let (l, r) = limits();
    let mut plan = vec![HOME; 100];
    for q in plan.iter_mut().skip(1) {
        q[0] += 0.05;
    }
    let mut arm = ArmStreamer::new(&l, HOME, settings(&l, &r)).unwrap();
    arm.begin(&plan, 0).unwrap();
    let out = arm.tick(0, Some(&plan), false);
    assert_eq!(out.setpoint.unwrap().q, HOME);
    let out = arm.tick(1, Some(&plan), false);
    let v = out.prevented.unwrap();
    assert_eq!((v.joint, v.sample, v.quantity), (1, 1, Quantity::Velocity));
    assert_eq!(out.setpoint.unwrap().q, HOME, "held instead");
    assert_eq!(out.mode, Mode::Holding);
}

#[test]
fn losing_or_changing_the_plan_stops() {
    let (l, r) = limits();
    let (left, _) = simple_pair(0);
    for case in 0..2 {
        let mut arm = ArmStreamer::new(&l, HOME, settings(&l, &r)).unwrap();
        let mut robot = Robot::new(&l, &HOME);
        arm.begin(&left, 0).unwrap();
        for tick in 0..300 {
            robot.receive(&arm.tick(tick, Some(&left), false));
        }
        let shorter = &left[..left.len() - 1];
        let out = if case == 0 {
            arm.tick(300, None, false)
        } else {
            arm.tick(300, Some(shorter), false)
        };
        let cause = if case == 0 {
            StopCause::PlanMissing
        } else {
            StopCause::PlanChanged
        };
        assert_eq!(out.mode, Mode::Stopping { cause });
        robot.receive(&out);
        for tick in 301..1200 {
            robot.receive(&arm.tick(tick, None, false));
        }
        assert!(robot.first_violation.is_none());
        assert!(robot.at_rest());
    }
}

#[test]
fn with_no_safe_stop_the_streamer_faults_emits_nothing_unsafe_and_recovers() {
    let (l, r) = limits();
    // Unaccepted: 1 rad/s into joint 1's limit (FER), from rest.
    let mut from = HOME;
    from[0] = l.q_max[0] - 0.6;
    let mut t = Target {
        q: from,
        v: [0.0; JOINTS],
        a: [0.0; JOINTS],
    };
    t.q[0] = l.q_max[0] - 0.3;
    t.v[0] = 1.0;
    let mut plan = common::approach(&l, &from, &t, 0.98).unwrap();
    coast(&mut plan, &t, 400);
    let mut arm = ArmStreamer::new(&l, from, settings(&l, &r)).unwrap();
    let mut robot = Robot::new(&l, &from);
    arm.begin(&plan, 0).unwrap();
    let mut faulted_at = None;
    for tick in 0..plan.len() as u64 {
        let out = arm.tick(tick, Some(&plan), false);
        robot.receive(&out);
        if out.mode == Mode::Faulted && faulted_at.is_none() {
            faulted_at = Some(tick);
            assert!(out.prevented.is_some());
        }
        if faulted_at.is_some() {
            assert!(
                out.setpoint.is_none(),
                "nothing is sent while faulted and moving"
            );
        }
    }
    assert!(faulted_at.is_some());
    assert!(
        robot.first_violation.is_none(),
        "{:?}",
        robot.first_violation
    );
    assert!(matches!(
        arm.last_fault(),
        Some(StopError::NoSafeStop { .. })
    ));
    assert!(arm.counters().silent_ticks > 0);
    // Misuse while faulted, then recovery at the position the robot reports.
    assert!(matches!(
        arm.begin(&plan, 10_000),
        Err(StreamerError::NotHolding { .. })
    ));
    let q = *robot.checker.last_position();
    arm.recover(q).unwrap();
    assert_eq!(arm.mode(), Mode::Holding);
    let out = arm.tick(20_000, None, false);
    assert_eq!(out.setpoint.unwrap().q, q);
}

#[test]
fn misuse_is_a_clear_error() {
    let (l, r) = limits();
    let s = settings(&l, &r);
    let (left, _) = simple_pair(0);
    let mut bad = HOME;
    bad[3] = 0.5; // above joint 4's q_max
    assert!(matches!(
        ArmStreamer::new(&l, bad, s),
        Err(StreamerError::BadInitialPosition { joint: 4, .. })
    ));
    bad[3] = f64::NAN;
    assert!(ArmStreamer::new(&l, bad, s).is_err());
    let mut arm = ArmStreamer::new(&l, HOME, s).unwrap();
    assert_eq!(arm.begin(&[], 0), Err(StreamerError::EmptyPlan));
    let mut shifted = left.clone();
    shifted[0][5] += 1e-6;
    assert!(matches!(
        arm.begin(&shifted, 0),
        Err(StreamerError::StartMismatch { joint: 6, .. })
    ));
    arm.tick(100, None, false);
    assert!(matches!(
        arm.begin(&left, 100),
        Err(StreamerError::StartInThePast { .. })
    ));
    arm.begin(&left, 101).unwrap();
    assert!(matches!(
        arm.begin(&left, 102),
        Err(StreamerError::NotHolding { .. })
    ));
    assert!(matches!(
        arm.recover(HOME),
        Err(StreamerError::NotFaulted { .. })
    ));
    for t in 101..400 {
        arm.tick(t, Some(&left), false);
    }
    // Stopping: the stop ends; right after the plan's last sample the hold is not yet at rest.
    assert!(arm.set_stop_duration(100.0).is_err());
    assert!(arm.set_stop_duration(-1.0).is_err());
}

#[test]
fn the_common_stop_duration_from_both_states_shortens_the_stop() {
    let (l, r) = limits();
    let (left, right) = simple_pair(0);
    let s = settings(&l, &r);
    let mut arms = [
        ArmStreamer::new(&l, HOME, s).unwrap(),
        ArmStreamer::new(&r, HOME, s).unwrap(),
    ];
    let plans = [&left, &right];
    for a in 0..2 {
        arms[a].begin(plans[a], 0).unwrap();
    }
    let stop_at = left.len() as u64 / 2;
    for tick in 0..stop_at {
        for a in 0..2 {
            arms[a].tick(tick, Some(plans[a]), false);
        }
    }
    let durations = [
        arms[0].time_optimal_stop_duration().unwrap(),
        arms[1].time_optimal_stop_duration().unwrap(),
    ];
    let common = bilbo_control_core::common_stop_duration(&durations);
    assert!(common < s.duration_s);
    let mut done_at = [0, 0];
    let mut robots = [Robot::new(&l, &HOME), Robot::new(&r, &HOME)];
    for a in 0..2 {
        arms[a].set_stop_duration(common).unwrap();
        // Re-play the stream so far into the robot model.
        for q in plans[a].iter().take(stop_at as usize) {
            robots[a].receive(&TickOutput {
                setpoint: Some(bilbo_control_core::CheckedSetpoint {
                    q: *q,
                    dq: robots[a].peek(q).0,
                    ddq: robots[a].peek(q).1,
                }),
                mode: Mode::Holding,
                index: 0,
                done: false,
                skipped_ticks: 0,
                prevented: None,
                stop: None,
            });
        }
    }
    for tick in stop_at..stop_at + 700 {
        for a in 0..2 {
            let out = arms[a].tick(tick, Some(plans[a]), true);
            robots[a].receive(&out);
            if out.done && done_at[a] == 0 {
                done_at[a] = tick;
            }
        }
    }
    assert_eq!(done_at[0], done_at[1]);
    assert_eq!(done_at[0] - stop_at + 1, (common * 1000.0).round() as u64);
    println!(
        "stop from mid-plan: common from states {common:.3} s vs worst case {:.3} s",
        s.duration_s
    );
    for robot in &robots {
        assert!(robot.first_violation.is_none());
    }
    let _ = ArmSide::Left;
}

impl Robot<'_> {
    /// The backward differences `q` would have as the next command.
    fn peek(&self, q: &Joints) -> (Joints, Joints) {
        let mut c = self.checker.clone();
        let d = c.step(q, 0, true, &mut |_| {});
        (d.velocity, d.acceleration)
    }
}

#[derive(Debug, Clone)]
struct PairCase {
    via_q: [[f64; 7]; 2],
    via_v: [[f64; 7]; 2],
    frac: [f64; 2],
    stop_at: f64,
    skip_every: [usize; 2],
}

fn pair_cases() -> impl Strategy<Value = PairCase> {
    (
        prop::array::uniform2(prop::array::uniform7(-0.8f64..0.8)),
        prop::array::uniform2(prop::array::uniform7(-1.0f64..1.0)),
        prop::array::uniform2(0.3f64..0.98),
        0.0f64..1.1,
        prop::array::uniform2(prop_oneof![Just(0usize), 3usize..40]),
    )
        .prop_map(|(via_q, via_v, frac, stop_at, skip_every)| PairCase {
            via_q,
            via_v,
            frac,
            stop_at,
            skip_every,
        })
}

#[test]
fn property_every_setpoint_of_both_arms_passes_the_fci_check_including_on_abort() {
    let (l, r) = limits();
    let lims = [&l, &r];
    let s = settings(&l, &r);
    let stats = RefCell::new([0usize; 4]); // cases, synchronised, fallback, skipped-tick cases
    let mut runner = TestRunner::new(Config {
        cases: 300,
        failure_persistence: None,
        ..Config::default()
    });
    runner
        .run(&pair_cases(), |c| {
            let mut plans = Vec::new();
            for a in 0..2 {
                // Accepted plans only: slow down until the arm's verifier accepts (FR3 curve).
                let mut frac = c.frac[a];
                let p = loop {
                    let p = plan(lims[a], &HOME, &c.via_q[a], &c.via_v[a], frac);
                    if let Some(p) = p
                        && bilbo_trajectory::verify(
                            &p,
                            lims[a],
                            RestTolerance::default(),
                            Some(&HOME),
                        )
                        .passed()
                    {
                        break Some(p);
                    }
                    frac *= 0.8;
                    if frac < 0.05 {
                        break None;
                    }
                };
                let Some(p) = p else { return Ok(()) };
                plans.push(p);
            }
            let right = plans.pop().unwrap();
            let left = plans.pop().unwrap();
            let (left, right) = same_length(left, right);
            let accepted = accept_trajectory(
                &left,
                &right,
                &l,
                &r,
                &CommandedState::at_rest(HOME),
                &CommandedState::at_rest(HOME),
                RestTolerance::default(),
            );
            prop_assert!(accepted.is_ok(), "{:?}", accepted.err());
            let plans = [&left, &right];
            let mut arms = [
                ArmStreamer::new(&l, HOME, s).unwrap(),
                ArmStreamer::new(&r, HOME, s).unwrap(),
            ];
            let mut robots = [Robot::new(&l, &HOME), Robot::new(&r, &HOME)];
            let start = 3;
            for a in 0..2 {
                arms[a].begin(plans[a], start).unwrap();
            }
            let stop_tick = start + (c.stop_at * left.len() as f64) as u64;
            let mut ticks = [0u64, 0u64];
            let mut emitted = [0usize; 2];
            let mut stopped_sync = [false; 2];
            for _ in 0..left.len() + 1500 {
                for a in 0..2 {
                    // One arm's loop may wake late now and then.
                    let jump = if c.skip_every[a] > 0
                        && emitted[a] % c.skip_every[a] == c.skip_every[a] - 1
                    {
                        3
                    } else {
                        1
                    };
                    ticks[a] += jump;
                    let out = arms[a].tick(ticks[a], Some(plans[a]), ticks[a] >= stop_tick);
                    robots[a].receive(&out);
                    if out.setpoint.is_some() {
                        emitted[a] += 1;
                    }
                    if let Some(p) = &out.stop {
                        stopped_sync[a] = p.is_synchronised();
                    }

                    prop_assert!(
                        out.prevented.is_none(),
                        "accepted plan tripped the check: {:?}",
                        out.prevented
                    );
                }
            }
            for a in 0..2 {
                prop_assert!(
                    robots[a].first_violation.is_none(),
                    "{:?} arm: {:?}",
                    ArmSide::BOTH[a],
                    robots[a].first_violation
                );
                prop_assert!(robots[a].at_rest());
                prop_assert_eq!(arms[a].mode(), Mode::Holding);
                prop_assert_ne!(arms[a].mode(), Mode::Faulted);
            }
            let mut st = stats.borrow_mut();
            st[0] += 1;
            if stopped_sync[0] && stopped_sync[1] {
                st[1] += 1;
            }
            st[2] += arms[0].counters().fallback_stops as usize
                + arms[1].counters().fallback_stops as usize;
            if c.skip_every.iter().any(|&k| k > 0) {
                st[3] += 1;
            }
            Ok(())
        })
        .unwrap();
    let st = stats.into_inner();
    println!(
        "pairs {}, both stops synchronised {}, fallback stops {}, cases with skipped ticks {}",
        st[0], st[1], st[2], st[3]
    );
    assert!(st[0] > 100, "{st:?}");
}
