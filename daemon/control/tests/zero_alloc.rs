//! The arm thread's tick makes no heap allocation once streaming (`docs/realtime.md`, "What a tick may do"):
//! the real `ArmLoop` on a simulated clock, streaming a plan, being stopped mid-plan and holding,
//! counted with a counting global allocator on this thread.
#![allow(clippy::unwrap_used)]

#[path = "common/arm_loop.rs"]
mod arm_loop;
mod common;

use std::sync::atomic::Ordering;

use bilbo_control::arm_loop::{ArmLoop, SetpointSink, StateSource};
use bilbo_control::handoff::{PlanBuffer, RtCommand, Shared};
use bilbo_control_core::{ArmStreamer, LoopStats, Schedule, SimClock, StopDynamics, StopSettings};
use bilbo_shm_types::{
    Arm, ArmBackend, ArmMode, ArmState, JOINTS, JointSetpoint, Joints, RobotModelCode, WIRE_VERSION,
};
use bilbo_testdata::{CountingAllocator, allocations_in};

#[global_allocator]
static ALLOC: CountingAllocator = CountingAllocator;

const START: Joints = [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785];

/// Keeps the newest setpoint and counts them (no allocation).
struct LastSetpoint {
    last: Option<JointSetpoint>,
    written: u64,
}

impl SetpointSink for LastSetpoint {
    fn write(&mut self, sp: &JointSetpoint) {
        self.last = Some(*sp);
        self.written += 1;
    }
}

/// An arm that reports a fresh, valid state every tick.
struct FreshState {
    seq: u64,
}

impl StateSource for FreshState {
    fn read(&mut self) -> ArmState {
        self.seq += 1;
        ArmState {
            version: WIRE_VERSION,
            arm: Arm::Left.code(),
            mode: ArmMode::Moving.code(),
            robot_model: RobotModelCode::Fer.code(),
            backend: ArmBackend::Sim.code(),
            seq: self.seq,
            t_ns: self.seq * 1_000_000,
            last_setpoint_seq: self.seq.saturating_sub(1),
            error_flags: 0,
            q: START,
            dq: [0.0; JOINTS],
            q_commanded: START,
        }
    }
}

#[test]
fn a_streaming_tick_a_stop_and_holding_make_no_heap_allocation() {
    let limits = bilbo_config::defaults().unwrap().arm_limits().0;
    let stop = StopSettings::worst_case(&[&limits], StopDynamics::default());
    let streamer = ArmStreamer::new(&limits, START, stop).unwrap();
    let shared = Shared::default();
    let clock = SimClock::new(0);
    let schedule = Schedule::new(0, 1_000_000).unwrap();
    let stats = LoopStats::new(1_000_000, 1_000_000).unwrap();
    let sink = LastSetpoint {
        last: None,
        written: 0,
    };
    let mut arm_loop = ArmLoop::new(
        Arm::Left,
        &clock,
        schedule,
        stats,
        streamer,
        sink,
        FreshState { seq: 0 },
        &shared,
    );
    // Warm-up outside the count: holding, and the plan handed over (the buffer is allocated
    // by the supervisor, before the loop needs it).
    for _ in 0..300 {
        arm_loop.tick();
    }
    // A quintic rest-to-rest move of 2 s, 0.3 rad on every joint.
    let samples = common::quintic_plan(START, 2000, 0.3);
    let mut buffer = PlanBuffer::with_capacity(30_000);
    buffer.fill(samples.iter().copied()).unwrap();
    shared.arms[0]
        .commands
        .push(RtCommand::Begin {
            plan_id: 1,
            plan: buffer,
            start_tick: 310,
        })
        .unwrap();

    let n = allocations_in(|| {
        // Start, stream 1.2 s of the plan, then the supervisor asks for a stop mid-motion.
        for _ in 0..1200 {
            arm_loop.tick();
        }
        shared.stop_requested.store(true, Ordering::Relaxed);
        for _ in 0..1500 {
            arm_loop.tick();
        }
        // Drain what the thread handed over, as the supervisor would (pops do not allocate).
        while shared.arms[0].records.pop().is_some() {}
        while shared.arms[0].events.pop().is_some() {}
    });
    assert_eq!(
        n, 0,
        "heap allocations in 2700 ticks of streaming, stopping and holding"
    );
    let sink = arm_loop.sink();
    assert!(
        sink.written >= 2700,
        "a setpoint every tick ({})",
        sink.written
    );
    let a = &shared.arms[0];
    assert_eq!(a.stops.load(Ordering::Relaxed), 1, "the stop ran");
    assert!(
        a.sample.load(Ordering::Relaxed) > 800,
        "the plan streamed before the stop"
    );
    // It ended at rest, holding.
    assert!(arm_loop.streamer().commanded().is_at_rest());
}

/// An arm that follows the hold, then comes back idle at a commanded position of its own (a
/// restarted controller).
struct BackElsewhere {
    seq: u64,
    back_at: u64,
}

/// Where the restarted controller is idle.
const BACK: Joints = [0.0, -0.3, 0.0, -2.0, 0.0, 1.9, 0.6];

impl StateSource for BackElsewhere {
    fn read(&mut self) -> ArmState {
        self.seq += 1;
        let back = self.seq >= self.back_at;
        ArmState {
            mode: if back { ArmMode::Idle } else { ArmMode::Moving }.code(),
            q: if back { BACK } else { START },
            q_commanded: if back { BACK } else { START },
            last_setpoint_seq: if back { 0 } else { self.seq.saturating_sub(1) },
            ..FreshState { seq: self.seq - 1 }.read()
        }
    }
}

#[test]
fn taking_the_hold_anew_from_an_arm_back_elsewhere_makes_no_heap_allocation() {
    let limits = bilbo_config::defaults().unwrap().arm_limits().0;
    let sink = LastSetpoint {
        last: None,
        written: 0,
    };
    let source = BackElsewhere {
        seq: 0,
        back_at: 400,
    };
    arm_loop::with_arm_loop(&limits, START, sink, source, |arm_loop, shared| {
        for _ in 0..300 {
            arm_loop.tick();
        }
        let n = allocations_in(|| {
            for _ in 0..500 {
                arm_loop.tick();
            }
            while shared.arms[0].records.pop().is_some() {}
            while shared.arms[0].events.pop().is_some() {}
        });
        assert_eq!(n, 0, "heap allocations in 500 ticks around a re-hold");
        // It did take the hold anew.
        assert_eq!(arm_loop.sink().last.unwrap().q, BACK);
    });
}
