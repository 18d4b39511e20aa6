//! The robot's clock is the master, through the real processes: the two simulated arms run
//! their own clocks at 0.95 and 1.04 of nominal (`arms.<arm>.sim_clock_rate`), and a whole
//! fling streams from bilbo-control to them. Each arm's robot must be commanded every
//! verified setpoint exactly once, in order, one per robot cycle.
#![allow(clippy::unwrap_used)]

use std::collections::HashMap;
use std::time::Instant;

use bilbo_harness::events;
use bilbo_harness::faults::check_everything_received;
use bilbo_harness::full::FullStack;
use bilbo_harness::stack::{CommandedSetpoint, RecordedSetpoint};
use bilbo_shm_types::{EpisodeMode, EventKind};

/// The commands of one arm, checked against what it received.
fn check_arm(received: &[RecordedSetpoint], commanded: &[CommandedSetpoint], arm: &str) -> usize {
    let by_seq: HashMap<u64, &RecordedSetpoint> = received.iter().map(|r| (r.seq, r)).collect();
    assert!(!commanded.is_empty(), "{arm}: nothing commanded");
    // One command per robot cycle from the first to the last: no cycle without one.
    for w in commanded.windows(2) {
        assert_eq!(
            w[1].tick,
            w[0].tick + 1,
            "{arm}: a robot cycle without a command"
        );
        assert_eq!(
            w[1].seq,
            w[0].seq + 1,
            "{arm}: setpoint {} followed by {} (dropped, repeated or skipped)",
            w[0].seq,
            w[1].seq
        );
    }
    // Exactly what was received, bit for bit.
    for c in commanded {
        let r = by_seq
            .get(&c.seq)
            .unwrap_or_else(|| panic!("{arm}: commanded seq {} never received", c.seq));
        assert_eq!(r.q, c.q, "{arm}: seq {} commanded as received", c.seq);
    }
    // Every plan's samples at the robot: 0, 1, 2, ... each once, none missing.
    let mut plans: HashMap<u64, Vec<u32>> = HashMap::new();
    for c in commanded {
        let r = by_seq[&c.seq];
        if r.plan_id != 0 {
            plans.entry(r.plan_id).or_default().push(r.sample);
        }
    }
    assert!(!plans.is_empty(), "{arm}: no plan was streamed");
    let mut samples = 0;
    for (plan, got) in &plans {
        let n = received
            .iter()
            .filter(|r| r.plan_id == *plan)
            .map(|r| r.sample)
            .max()
            .unwrap();
        let expected: Vec<u32> = (0..=n).collect();
        assert_eq!(got, &expected, "{arm}: plan {plan}'s samples at the robot");
        samples += got.len();
    }
    samples
}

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
    let id = f.start_accepted(EpisodeMode::DynamicOnly);
    let end = f.wait_end(id);
    assert_ne!(
        events::kind(&end),
        EventKind::EpisodeAborted,
        "{}",
        events::text(&end)
    );
    let (ended, leftovers) = f.finish();
    check_everything_received(&ended);
    leftovers.assert_none();
    for (k, arm) in [(0, "left"), (1, "right")] {
        let samples = check_arm(&ended.records[k][0], &ended.commanded[k][0], arm);
        eprintln!("{arm}: {samples} plan samples, each commanded once in order");
    }
    eprintln!("done in {:.1} s", t0.elapsed().as_secs_f64());
}
