//! The per-tick wire path allocates nothing: writing a setpoint and an arm state to their
//! blackboards, reading them back, and validating them — good or corrupt — counted by a global
//! allocator wrapper on this test's thread. (A pub/sub loan would allocate once per call in
//! iceoryx2 0.10; that is why per-tick data goes through blackboards.)
#![allow(clippy::unwrap_used)]

mod common;

use bilbo_shm_types::setpoint::BLACKBOARD_KEY;
use bilbo_shm_types::*;
use bilbo_testdata::{CountingAllocator, allocations_in};
use common::{TestDomain, samples};

#[global_allocator]
static GLOBAL: CountingAllocator = CountingAllocator;

#[test]
fn the_tick_path_allocates_nothing() {
    // The counter counts: a Vec is one allocation.
    assert_eq!(
        allocations_in(|| drop(std::hint::black_box(vec![1u8; 16]))),
        1
    );

    let d = TestDomain::new();
    let arm_node = d.second_node();
    // Set-up (allocates; done before the loop in the real processes too).
    let sp_board = open::create_setpoint_blackboard(d.node(), &d.names, Arm::Left).unwrap();
    let st_board = open::create_arm_state_blackboard(&arm_node, &d.names, Arm::Left).unwrap();
    let sp_writer = sp_board.writer_builder().create().unwrap();
    let sp_out = sp_writer.entry::<JointSetpoint>(&BLACKBOARD_KEY).unwrap();
    let st_writer = st_board.writer_builder().create().unwrap();
    let st_out = st_writer.entry::<ArmState>(&BLACKBOARD_KEY).unwrap();
    let sp_reader = open::open_setpoint_blackboard(&arm_node, &d.names, Arm::Left)
        .unwrap()
        .reader_builder()
        .create()
        .unwrap();
    let sp_in = sp_reader.entry::<JointSetpoint>(&BLACKBOARD_KEY).unwrap();
    let st_reader = open::open_arm_state_blackboard(d.node(), &d.names, Arm::Left)
        .unwrap()
        .reader_builder()
        .create()
        .unwrap();
    let st_in = st_reader.entry::<ArmState>(&BLACKBOARD_KEY).unwrap();
    let mut corrupt = samples::setpoint(1);
    corrupt.q[4] = f64::NAN;
    // Warm up once outside the count.
    sp_out.update_with_copy(samples::setpoint(1));
    let _ = sp_in.get();

    let (mut accepted, mut rejected) = (0u32, 0u32);
    let n = allocations_in(|| {
        for seq in 1..=2000u64 {
            // Control, tick `seq`: write the setpoint, read the arm's state, validate it.
            sp_out.update_with_copy(samples::setpoint(seq));
            let state = *st_in.get();
            match state.validate_for(Arm::Left) {
                Ok(()) => accepted += 1,
                Err(_) => rejected += 1,
            }
            // Arm, same tick: read and validate the setpoint, publish its state.
            let sp = if seq % 100 == 0 {
                corrupt
            } else {
                *sp_in.get()
            };
            match sp.validate() {
                Ok(()) => accepted += 1,
                Err(e) => {
                    // Looking at the error does not allocate either.
                    std::hint::black_box(e.at());
                    rejected += 1;
                }
            }
            st_out.update_with_copy(ArmState {
                arm: Arm::Left.code(),
                ..samples::arm_state(seq)
            });
        }
    });
    assert_eq!(n, 0, "allocations on the tick path");
    assert_eq!((accepted, rejected), (4000 - 20, 20));
}
