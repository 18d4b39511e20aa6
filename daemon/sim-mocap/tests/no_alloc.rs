//! The per-tick path allocates nothing: reading both arms ([`SimMocap::arm_states`], with the
//! pairing, FK and the bag's observation, through a whole fling and its settling) and building
//! each frame ([`SimMocap::frame`]: markers, assembly, validation), counted by a global
//! allocator wrapper on this test's thread. (Sending a frame is iceoryx2's `send_copy`, one
//! allocation per call in 0.10, `docs/shared-memory.md` — and is not part of this.)
#![allow(clippy::unwrap_used)]

mod common;

use bilbo_shm_types::Arm;
use bilbo_sim_mocap::{BagSetup, FrameClock, FrameOutcome, InitialState, SimMocap};
use bilbo_testdata::{CountingAllocator, allocations_in};
use common::{arm_state, config, planned_fling};

#[global_allocator]
static GLOBAL: CountingAllocator = CountingAllocator;

const MS: u64 = 1_000_000;

#[test]
fn reading_the_arms_and_building_frames_allocates_nothing() {
    // The counter counts: a Vec is one allocation.
    assert_eq!(
        allocations_in(|| drop(std::hint::black_box(vec![1u8; 16]))),
        1
    );
    let path = planned_fling();
    let frames = config().demonstration.frames.resolve().unwrap();
    let setup = BagSetup::new("A", InitialState::Hard, 7).unwrap();
    let t0 = 1_000 * MS;
    let mut sim = SimMocap::new(setup, frames, t0).unwrap();
    let mut clock = FrameClock::new(120.0, t0).unwrap();
    let (start, end) = (path[0], *path.last().unwrap());
    // Rest, the fling, rest: the right arm 0.3 ms out of phase.
    let mut samples = vec![start; 500];
    samples.extend_from_slice(path);
    samples.extend(std::iter::repeat_n(end, 1500));
    let (mut built, mut prev) = (0u64, start);
    let n = allocations_in(|| {
        for (k, &p) in samples.iter().enumerate() {
            let (seq, t) = (k as u64 + 1, t0 + (k as u64 + 1) * MS);
            let l = arm_state(Arm::Left, seq, t, p.0, prev.0, 1e-3);
            let r = arm_state(Arm::Right, seq, t + 300_000, p.1, prev.1, 1e-3);
            sim.arm_states(&l, &r, t + 400_000);
            if let Some(c) = clock.due(t + 400_000)
                && let FrameOutcome::Frame(_) = sim.frame(c)
            {
                built += 1;
            }
            prev = p;
        }
    });
    assert_eq!(sim.bag_state().flings, 1, "the fling ran");
    assert!(built > 800, "{built} frames");
    assert_eq!(n, 0, "{n} allocations in {} ticks", samples.len());
}
