//! What the 1 kHz path costs: planning and verifying a stop (the tick a stop starts), one
//! streaming tick, and the loop's bookkeeping. Run: `cargo bench -p bilbo-control-core`.
#![allow(clippy::unwrap_used, missing_docs)]

#[path = "../tests/common/mod.rs"]
mod common;

use bilbo_config::{JOINTS, RobotModel};
use bilbo_control_core::stop::{StopDynamics, StopPlanner, worst_case_stop_duration};
use bilbo_control_core::streamer::{ArmStreamer, StopSettings};
use bilbo_control_core::{LoopStats, Wake};
use common::{HOME, Target, approach, centre, plan_through, replay};
use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;

fn stop_planning(c: &mut Criterion) {
    let fer = RobotModel::Fer.limits();
    let fr3 = RobotModel::Fr3.limits();
    let sync = worst_case_stop_duration(&[&fer, &fr3], StopDynamics::DEFAULT);
    // FR3 joint 5 at 98 % of its 5.26 rad/s: the longest stop (591 samples at 0.591 s).
    let mut t = Target {
        q: centre(&fr3),
        v: [0.0; JOINTS],
        a: [0.0; JOINTS],
    };
    t.v[4] = 0.98 * fr3.dq_max[4];
    let mut from = t.q;
    from[4] -= 1.2;
    let samples = approach(&fr3, &from, &t, 0.98).unwrap();
    let (checker, _) = replay(&fr3, &samples);
    let mut planner = StopPlanner::new(&fr3, StopDynamics::DEFAULT, sync).unwrap();
    c.bench_function(
        "stop plan+verify, FR3 J5 at max velocity, synchronised 591 samples",
        |b| b.iter(|| black_box(planner.plan(&fr3, black_box(&checker), sync).unwrap())),
    );
    c.bench_function("stop plan+verify, same state, time-optimal", |b| {
        b.iter(|| black_box(planner.plan(&fr3, black_box(&checker), 0.0).unwrap()))
    });
    c.bench_function(
        "time-optimal stop duration (for the from-states common duration)",
        |b| {
            let s = bilbo_control_core::CommandedState::of(&checker);
            b.iter(|| black_box(planner.time_optimal_duration(&fr3, black_box(&s)).unwrap()))
        },
    );
}

fn streaming(c: &mut Criterion) {
    let fer = RobotModel::Fer.limits();
    let fr3 = RobotModel::Fr3.limits();
    let settings = StopSettings::worst_case(&[&fer, &fr3], StopDynamics::DEFAULT);
    let mut via = Target {
        q: HOME,
        v: [0.0; JOINTS],
        a: [0.0; JOINTS],
    };
    via.q[0] += 0.6;
    via.v[0] = 1.2;
    let plan = plan_through(&fer, &HOME, &[via], &HOME, 0.9).unwrap();
    let mut arm = ArmStreamer::new(&fer, HOME, settings).unwrap();
    let mut tick = 0u64;
    c.bench_function("streamer tick while streaming (check + emit)", |b| {
        b.iter(|| {
            if arm.mode() == bilbo_control_core::Mode::Holding {
                arm.begin(&plan, tick + 1).unwrap();
            }
            tick += 1;
            black_box(arm.tick(tick, Some(&plan), false))
        })
    });
    let mut stats = LoopStats::new(1_000_000, 1_000_000).unwrap();
    let mut k = 0u64;
    c.bench_function("stats record_wake + record_compute", |b| {
        b.iter(|| {
            k += 1;
            let w = Wake {
                tick: k,
                deadline_ns: k * 1_000_000,
                woke_ns: k * 1_000_000 + (k * 7919) % 90_000,
                skipped: 0,
            };
            stats.record_wake(black_box(&w));
            stats.record_compute(black_box(20_000 + k % 5000));
        })
    });
}

criterion_group!(benches, stop_planning, streaming);
criterion_main!(benches);
