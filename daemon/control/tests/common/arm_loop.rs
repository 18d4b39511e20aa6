//! The daemon's arm loop for the left arm on a simulated clock, for the tests that drive it
//! tick by tick (included by path by the files that use it, so that the others sharing
//! `common` do not carry it unused).

use bilbo_config::JointLimits;
use bilbo_control::arm_loop::{ArmLoop, SetpointSink, StateSource};
use bilbo_control::handoff::Shared;
use bilbo_control_core::{ArmStreamer, LoopStats, Schedule, SimClock, StopDynamics, StopSettings};
use bilbo_shm_types::{Arm, Joints};

/// Runs `f` with an arm loop holding at `start` under `limits`, writing to `sink`, reading
/// `source`, and its hand-off to the supervisor.
pub fn with_arm_loop<O: SetpointSink, I: StateSource>(
    limits: &JointLimits,
    start: Joints,
    sink: O,
    source: I,
    f: impl FnOnce(&mut ArmLoop<'_, SimClock, O, I>, &Shared),
) {
    let stop = StopSettings::worst_case(&[limits], StopDynamics::default());
    let streamer = ArmStreamer::new(limits, start, stop).expect("a streamer at the start");
    let shared = Shared::default();
    let clock = SimClock::new(0);
    let mut arm_loop = ArmLoop::new(
        Arm::Left,
        &clock,
        Schedule::new(0, 1_000_000).expect("a schedule"),
        LoopStats::new(1_000_000, 1_000_000).expect("loop statistics"),
        streamer,
        sink,
        source,
        &shared,
    );
    f(&mut arm_loop, &shared);
}
