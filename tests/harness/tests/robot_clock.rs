//! The robot's clock is the master, through the real processes: the two simulated arms run
//! their own clocks at 0.95 and 1.04 of nominal (`arms.<arm>.sim_clock_rate`), and a whole
//! fling streams from bilbo-control to them. Each arm's robot must be commanded every
//! verified setpoint exactly once, in order, one per robot cycle.
#![allow(clippy::unwrap_used)]

use std::time::Instant;

use bilbo_harness::commanded::check_commanded;
use bilbo_harness::faults::check_everything_received;
use bilbo_harness::full::FullStack;
use bilbo_shm_types::EpisodeMode;

#[test]
fn arms_at_0_95_and_1_04_of_nominal_get_every_setpoint_of_a_fling_exactly_once_in_order() {
    let t0 = Instant::now();
    // The two arms' plans progress at their robots' rates, 9 % apart: over the fling's
    // approach and fling they drift apart by more than the default bound of 20 samples (the
    // daemon would rightly stop both, see docs/robot-clock.md), so the bound is widened here.
    let mut f = FullStack::start_with_arms(
        &[
            "--set",
            "control.max_index_divergence=100000",
            "--set",
            "episode.max_actions_dynamic_only=1",
        ],
        [
            &["--set", "arms.left.sim_clock_rate=0.95"],
            &["--set", "arms.right.sim_clock_rate=1.04"],
        ],
    );
    f.run_episode_unaborted(EpisodeMode::DynamicOnly);
    let (ended, leftovers) = f.finish();
    check_everything_received(&ended);
    leftovers.assert_none();
    for (k, arm) in [(0, "left"), (1, "right")] {
        let c = check_commanded(&ended.records[k][0], &ended.commanded[k][0], arm);
        assert_eq!(c.cycles_without, 0, "{arm}: robot cycles without a command");
    }
    eprintln!("done in {:.1} s", t0.elapsed().as_secs_f64());
}
