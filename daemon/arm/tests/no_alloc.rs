//! The 1 kHz path allocates nothing: `JitterBuffer::push`/`pop_for_tick`, `SimulatedArm::step`
//! (including a fault, recovery and a restart), the `SimDriver` cycle, and the rejoin after
//! missed robot cycles (`Rejoin::plan`/`apply`, with the jitter buffer's `recent_due`/`peek`),
//! counted by a global allocator wrapper on this test's thread.

mod common;

use bilbo_arm::{
    ArmDriver, ArmMode, JitterBuffer, Rejoin, RobotHistory, SimConfig, SimDriver, SimulatedArm,
};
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

#[test]
fn the_rejoin_after_missed_cycles_allocates_nothing() {
    let fr3 = RobotModel::Fr3.limits();
    let traj = min_jerk(5, 0.4, 0.6, HOME);
    let mut arm = SimulatedArm::new(&fr3, HOME, SimConfig::default()).unwrap();
    let mut buf = JitterBuffer::new(128, 50).unwrap();
    let mut rejoin = Rejoin::new(&fr3);
    let mut planned = 0u64;
    let n = allocations_in(|| {
        let mut state = arm.current_state();
        let mut last_sent: Option<u64> = None;
        for (k, q) in traj.iter().enumerate() {
            let t = k as u64;
            buf.push(sp(t, *q));
            let due = buf.pop_for_tick(t);
            if t % 150 == 120 {
                // A missed robot cycle: nothing sent, the robot extrapolates.
                state = arm.step(t, None);
                continue;
            }
            let Some(mut d) = due else {
                state = arm.step(t, None);
                continue;
            };
            if let Some(last) = last_sent
                && t > last + 1
            {
                let h = RobotHistory {
                    q: state.q_d,
                    dq: state.dq_d,
                    ddq: state.ddq_d,
                };
                let b = &buf;
                let _ = rejoin.plan(&h, t - last - 1, d.seq, |s| {
                    b.recent_due(s).or_else(|| b.peek(s)).map(|x| x.q)
                });
                planned += 1;
            }
            rejoin.apply(d.seq, &mut d.q);
            state = arm.step(t, Some(&d));
            last_sent = Some(t);
        }
    });
    assert!(planned > 0, "the rejoin ran");
    assert_eq!(n, 0, "allocations over {planned} rejoins");
}
