//! Nothing on the 1 kHz path allocates once it is constructed (`docs/realtime.md`):
//! `ArmStreamer::tick` while holding, streaming, starting a stop (planning and verifying it),
//! preventing a violation and stopping; the fallback ladder; `StopPlanner::plan` and `time_optimal_duration`; the schedule with a `SimClock`;
//! `LoopStats` recording and snapshots; the supervisor's check. Counted by a global allocator
//! wrapper on this test's thread.
#![allow(clippy::unwrap_used)]
// The stop errors are large by design (no boxing on the 1 kHz path).
#![allow(clippy::result_large_err)]

mod common;

use bilbo_config::{JOINTS, RobotModel};
use bilbo_control_core::stop::{StopDynamics, StopPlanner, StopRung};
use bilbo_control_core::streamer::{ArmStreamer, Mode, StopSettings};
use bilbo_control_core::supervisor::{Freshness, SupervisorBounds, SupervisorInputs, check};
use bilbo_control_core::{LoopStats, Schedule, SimClock, wait_for_next_tick};
use bilbo_testdata::{CountingAllocator, allocations_with};
use bilbo_trajectory::Joints;
use common::{HOME, Target, approach, centre, coast, plan_through, replay};

#[global_allocator]
static GLOBAL: CountingAllocator = CountingAllocator;

fn plan(model: RobotModel) -> Vec<Joints> {
    let lim = model.limits();
    let mut t = Target {
        q: HOME,
        v: [0.0; JOINTS],
        a: [0.0; JOINTS],
    };
    t.q[0] += 0.5;
    t.q[3] += 0.4;
    t.v[0] = 1.0;
    t.v[3] = -0.8;
    plan_through(&lim, &HOME, &[t], &HOME, 0.9).unwrap()
}

#[test]
fn the_streamer_allocates_nothing_while_holding_streaming_and_stopping() {
    let fer = RobotModel::Fer.limits();
    let fr3 = RobotModel::Fr3.limits();
    let settings = StopSettings::worst_case(&[&fer, &fr3], StopDynamics::DEFAULT);
    let p = plan(RobotModel::Fer);
    let mut arm = ArmStreamer::new(&fer, HOME, settings).unwrap();
    arm.begin(&p, 10).unwrap();
    // Holding, then streaming half the plan (with one late wake-up).
    let (n, ()) = allocations_with(|| {
        for tick in 0..(p.len() / 2) as u64 {
            let t = if tick > 100 { tick + 2 } else { tick };
            let out = arm.tick(t, Some(&p), false);
            assert!(out.setpoint.is_some());
        }
    });
    assert_eq!(n, 0, "holding and streaming allocated");
    assert!(matches!(arm.mode(), Mode::Streaming { .. }));
    // The tick that plans, verifies and starts the stop.
    let t0 = p.len() as u64 / 2 + 3;
    let (n, out) = allocations_with(|| arm.tick(t0, Some(&p), true));
    assert_eq!(n, 0, "starting the stop allocated");
    assert_eq!(out.stop.as_ref().unwrap().rung, StopRung::Synchronised);
    // Stopping to rest, then holding.
    let (n, ()) = allocations_with(|| {
        for tick in t0 + 1..t0 + 700 {
            arm.tick(tick, Some(&p), true);
        }
    });
    assert_eq!(n, 0, "stopping allocated");
    assert_eq!(arm.mode(), Mode::Holding);
    assert_eq!(arm.counters().stops, 1);
    // The from-states duration query.
    let (n, d) = allocations_with(|| arm.time_optimal_stop_duration());
    assert_eq!(n, 0);
    assert_eq!(d.unwrap(), 0.0);
}

#[test]
fn a_prevented_violation_and_the_fallback_ladder_allocate_nothing() {
    let fer = RobotModel::Fer.limits();
    let fr3 = RobotModel::Fr3.limits();
    let settings = StopSettings::worst_case(&[&fer, &fr3], StopDynamics::DEFAULT);
    // A plan corrupted mid-motion: the streamer stops instead of emitting the bad sample.
    let mut p = plan(RobotModel::Fr3);
    let k = p.len() / 3;
    p[k][1] += 0.02;
    let mut arm = ArmStreamer::new(&fr3, HOME, settings).unwrap();
    arm.begin(&p, 0).unwrap();
    let (n, prevented) = allocations_with(|| {
        let mut prevented = 0;
        for tick in 0..(k + 800) as u64 {
            if arm.tick(tick, Some(&p), false).prevented.is_some() {
                prevented += 1;
            }
        }
        prevented
    });
    assert_eq!(prevented, 1);
    assert_eq!(n, 0, "preventing a violation allocated");

    // A stop near a joint limit that needs the fallback ladder (the rungs that would cross the
    // limit are rejected by the verifier, not by rsruckig, whose failures allocate a message).
    let j = 0;
    let gap = 0.06;
    let v = (2.0 * 0.955 * fer.ddq_max[j] * gap).sqrt();
    let mut t = Target {
        q: centre(&fer),
        v: [0.0; JOINTS],
        a: [0.0; JOINTS],
    };
    t.q[j] = fer.q_max[j] - gap;
    t.v[j] = v;
    let mut from = t.q;
    from[j] -= 1.0;
    let samples = approach(&fer, &from, &t, 0.98).unwrap();
    let (checker, _) = replay(&fer, &samples);
    let mut planner = StopPlanner::new(&fer, StopDynamics::DEFAULT, settings.duration_s).unwrap();
    let (n, plan) = allocations_with(|| planner.plan(&fer, &checker, settings.duration_s));
    let plan = plan.unwrap();
    let failed = plan.failures.iter().filter(|f| f.is_some()).count();
    assert!(failed > 0, "{plan:?}");
    assert_eq!(n, 0, "the fallback ladder allocated");
}

#[test]
fn stop_planning_allocates_nothing_from_the_first_call() {
    let fr3 = RobotModel::Fr3.limits();
    let mut t = Target {
        q: centre(&fr3),
        v: [0.0; JOINTS],
        a: [0.0; JOINTS],
    };
    t.v[4] = 4.0;
    t.v[1] = -1.5;
    t.a[1] = 5.0;
    let mut from = t.q;
    from[4] -= 1.5;
    from[1] += 0.5;
    let mut samples = approach(&fr3, &from, &t, 0.9).unwrap();
    coast(&mut samples, &t, 2);
    let (checker, v) = replay(&fr3, &samples);
    assert!(v.is_none());
    let sync = 0.6;
    let mut planner = StopPlanner::new(&fr3, StopDynamics::DEFAULT, sync).unwrap();
    let (n, r) = allocations_with(|| planner.plan(&fr3, &checker, sync));
    assert_eq!(n, 0, "first plan allocated");
    assert_eq!(r.unwrap().rung, StopRung::Synchronised);
    let (n, _) = allocations_with(|| {
        for _ in 0..10 {
            planner.plan(&fr3, &checker, sync).unwrap();
            planner.plan(&fr3, &checker, 0.0).unwrap();
        }
    });
    assert_eq!(n, 0);
}

#[test]
fn schedule_stats_and_supervisor_allocate_nothing() {
    let clock = SimClock::new(0);
    let mut schedule = Schedule::new(0, 1_000_000).unwrap();
    let mut stats = LoopStats::new(1_000_000, 1_000_000).unwrap();
    let bounds = SupervisorBounds::default();
    let (n, missed) = allocations_with(|| {
        let mut stops = 0;
        for k in 0..20_000u64 {
            if k % 997 == 0 {
                clock.delay_next_wakeup_ns(3_500_000);
            } else {
                clock.delay_next_wakeup_ns(k * 7 % 50_000);
            }
            let wake = wait_for_next_tick(&clock, &mut schedule);
            stats.record_wake(&wake);
            stats.record_compute(20_000 + k % 1000);
            let inputs = SupervisorInputs {
                now_ns: wake.woke_ns,
                arm_state: [Freshness::seen_at(wake.woke_ns); 2],
                arm_error_flags: [0; 2],
                planner: Freshness::seen_at(wake.woke_ns),
                perception: Freshness::default(),
                signal: None,
                plan_indices: None,
            };
            if check(&bounds, &inputs).is_some() {
                stops += 1;
            }
        }
        let snap = stats.snapshot();
        assert_eq!(stops, 0);
        snap.missed_deadlines
    });
    assert_eq!(n, 0, "the loop's bookkeeping allocated");
    assert!(missed > 0);
    assert!(schedule.skipped_periods() > 0);
    let (n, ()) = allocations_with(|| stats.reset());
    assert_eq!(n, 0);
}
