//! The daemon stopped in order (SIGTERM, as `systemctl stop` and `bilboctl` do) while both arms
//! hold: each arm sees its setpoint stream's writer leave and finishes its motion at its last
//! command, so it ends idle without a fault — not, after the lost-packet limit, in the
//! communication reflex a robot raises when its motion generator is left without commands.
//! A new daemon then holds both arms again. (A frozen or killed daemon is still left to the
//! arms' lost-packet stop: `faults_freeze`, `faults_kill`.)
#![allow(clippy::unwrap_used)]

use std::time::{Duration, Instant};

use bilbo_harness::full::{ArmStateWatch, FullStack, Peer, STEP};
use bilbo_shm_types::{Arm, ArmMode, EpisodeMode};

#[test]
fn the_daemon_stopped_in_order_leaves_both_arms_idle_without_a_fault() {
    let mut f = FullStack::start(&["--set", "episode.max_actions_dynamic_only=1"]);
    let watch = [
        ArmStateWatch::open(&f.stack, Arm::Left),
        ArmStateWatch::open(&f.stack, Arm::Right),
    ];
    let moving = |w: &ArmStateWatch| {
        w.get()
            .is_some_and(|s| s.mode() == Ok(ArmMode::Moving) && s.error_flags == 0)
    };
    f.stack
        .wait_for("both arms to hold", STEP, |_| watch.iter().all(moving));
    // A whole episode first: while the daemon lives, its writer never counts as left.
    // One fling, then the episode ends (the surrogate bag may or may not be open).
    f.run_episode_unaborted(EpisodeMode::DynamicOnly);
    f.wait_clear();
    let left = "the setpoint stream's writer left";
    assert!(!f.stack.logs().contains(left), "{}", f.stack.logs());
    f.stop(Peer::Control);
    let idle = |w: &ArmStateWatch| {
        w.get()
            .is_some_and(|s| s.mode() == Ok(ArmMode::Idle) && s.error_flags == 0)
    };
    f.stack
        .wait_for("both arms idle without a fault", STEP, |_| {
            watch.iter().all(idle)
        });
    assert_eq!(
        f.stack.logs().matches(left).count(),
        2,
        "{}",
        f.stack.logs()
    );
    // Past the arms' lost-packet limit (500 cycles in the harness): still idle, no fault.
    let until = Instant::now() + Duration::from_millis(1500);
    while Instant::now() < until {
        for (w, arm) in watch.iter().zip(["left", "right"]) {
            let s = w.get().unwrap();
            assert!(
                s.mode() == Ok(ArmMode::Idle) && s.error_flags == 0,
                "{arm} arm after the daemon's stop: mode {:?}, flags {:#x}\n{}",
                s.mode(),
                s.error_flags,
                f.stack.logs()
            );
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    f.restart(Peer::Control);
    f.stack
        .wait_for("both arms to hold for the new daemon", STEP, |_| {
            watch.iter().all(moving)
        });
    let (_ended, leftovers) = f.finish();
    leftovers.assert_none();
}
