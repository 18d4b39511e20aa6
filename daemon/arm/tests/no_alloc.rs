//! The 1 kHz path allocates nothing: `JitterBuffer::push`/`pop_for_tick`, `SimulatedArm::step`
//! (including a fault, recovery and a restart) and the `SimDriver` cycle, counted by a global
//! allocator wrapper on this test's thread.

mod common;

use bilbo_arm::{ArmDriver, ArmMode, JitterBuffer, SimConfig, SimDriver, SimulatedArm};
use bilbo_config::RobotModel;
use bilbo_testdata::{CountingAllocator, allocations_in};
use common::{HOME, min_jerk, sp, with_hold};

#[global_allocator]
static GLOBAL: CountingAllocator = CountingAllocator;

#[test]
fn the_tick_path_allocates_nothing() {
    // The counter counts: a Vec is one allocation.
    assert_eq!(
        allocations_in(|| drop(std::hint::black_box(vec![1u8; 16]))),
        1
    );

    let fer = RobotModel::Fer.limits();
    let mut traj = with_hold(min_jerk(0, 0.5, 1.0, HOME), 200);
    // A jump late in the motion, so that the fault path runs too.
    for q in traj.iter_mut().skip(900) {
        q[2] += 1e-3;
    }
    let mut arm = SimulatedArm::new(&fer, HOME, SimConfig::default()).unwrap();
    let mut buf = JitterBuffer::new(16, 2).unwrap();
    let mut faults = 0u64;
    let mut ticks = 0u64;

    let n = allocations_in(|| {
        let mut t = 0u64;
        for (k, q) in traj.iter().enumerate() {
            buf.push(sp(k as u64, *q));
            buf.push(sp(k as u64, *q)); // duplicate
            if k % 97 == 0 {
                t += 1; // a lost tick now and then
            }
            let s = arm.step(t, buf.pop_for_tick(t).as_ref());
            if s.fault.is_some() && s.mode == ArmMode::Error {
                faults += 1;
            }
            t += 1;
            ticks += 1;
        }
        // Recover and restart at the held position.
        let held = arm.current_state().q_d;
        arm.recover();
        buf.reset();
        for k in 0..100u64 {
            buf.push(sp(100_000 + k, held));
            let _ = arm.step(t, buf.pop_for_tick(t).as_ref());
            t += 1;
            ticks += 1;
        }
        arm.finish_motion();
    });
    assert!(faults > 0, "the fault path ran");
    assert_eq!(arm.mode(), ArmMode::Idle, "restarted and finished");
    assert!(ticks > 1000);
    assert_eq!(n, 0, "allocations over {ticks} ticks");

    // The driver's cycle.
    let mut d = SimDriver::new(&fer, HOME, SimConfig::default()).unwrap();
    let n = allocations_in(|| {
        for k in 0..2000u64 {
            let s = d.read_state().expect("sim state");
            std::hint::black_box(&s);
            if k % 50 != 7 {
                d.command(Some(&sp(k, HOME))).expect("sim command");
            }
        }
        d.finish_motion().expect("finish");
    });
    assert_eq!(n, 0);
}
