//! The real-arm path against an independent FCI simulator: `bilbo-arm` with the `franka`
//! backend (franka-rs) driving franka-sim, a MuJoCo FR3 that runs its own 1 kHz clock and
//! applies the controller's motion-limit checks and its 20-lost-cycles rule
//! (`bilbo_harness::franka_sim`). Skipped with `SKIPPED ...` when franka-sim is not installed,
//! a failure under `CI=true`.
//!
//! What is checked is what the robot was sent (`bilbo-arm --record-commanded`) against the
//! verified setpoints the arm received (`--record`): every verified sample exactly once, in
//! order, one per robot cycle, and no reflex on the simulator. The tracking error (commanded
//! vs measured position, per joint) over the fling is measured from the episode's recording
//! and printed, not asserted: it is the simulator's controller's, not ours.
#![allow(clippy::unwrap_used)]

use std::collections::HashMap;
use std::time::Instant;

use bilbo_harness::events;
use bilbo_harness::faults::check_everything_received;
use bilbo_harness::franka_sim::{self, FrankaSim};
use bilbo_harness::full::{Ended, FullStack};
use bilbo_harness::stack::{CommandedSetpoint, RecordedSetpoint};
use bilbo_shm_types::{EpisodeMode, EventKind, JOINTS};

/// What the robot was commanded, checked against what the arm received: each plan's samples
/// once, in order, one per robot cycle, bit for bit. Returns the plans' lengths.
fn check_commanded(
    received: &[RecordedSetpoint],
    commanded: &[CommandedSetpoint],
    arm: &str,
) -> HashMap<u64, usize> {
    let by_seq: HashMap<u64, &RecordedSetpoint> = received.iter().map(|r| (r.seq, r)).collect();
    assert!(
        !commanded.is_empty(),
        "{arm}: the robot was commanded nothing"
    );
    let mut cycles_without = 0;
    for w in commanded.windows(2) {
        assert!(
            w[1].seq == w[0].seq + 1,
            "{arm}: setpoint {} followed by {} at the robot (dropped, repeated or skipped)",
            w[0].seq,
            w[1].seq
        );
        cycles_without += w[1].tick - w[0].tick - 1;
    }
    let mut plans: HashMap<u64, Vec<u32>> = HashMap::new();
    for c in commanded {
        let r = by_seq
            .get(&c.seq)
            .unwrap_or_else(|| panic!("{arm}: commanded seq {} was never received", c.seq));
        assert_eq!(r.q, c.q, "{arm}: seq {} sent as received", c.seq);
        if r.plan_id != 0 {
            plans.entry(r.plan_id).or_default().push(r.sample);
        }
    }
    let mut lengths = HashMap::new();
    for (plan, got) in &plans {
        let n = received
            .iter()
            .filter(|r| r.plan_id == *plan)
            .map(|r| r.sample)
            .max()
            .unwrap();
        assert_eq!(
            got,
            &(0..=n).collect::<Vec<_>>(),
            "{arm}: plan {plan}'s verified samples at the robot"
        );
        lengths.insert(*plan, got.len());
    }
    eprintln!(
        "{arm}: {} setpoints commanded over {} robot cycles ({} cycles without a command \
         between the first and the last); plans {:?}",
        commanded.len(),
        commanded.last().unwrap().tick - commanded[0].tick + 1,
        cycles_without,
        lengths
    );
    assert_eq!(cycles_without, 0, "{arm}: robot cycles without a command");
    lengths
}

/// Percentile `p` (0–1) of `v` (sorted in place).
fn percentile(v: &mut [f64], p: f64) -> f64 {
    v.sort_by(f64::total_cmp);
    v[((v.len() - 1) as f64 * p).round() as usize]
}

/// Tracking error per joint (|q_commanded − q| of the arm's states) while the last plan, the
/// fling, streamed, as (p50, max) in rad.
fn tracking_error(ended: &Ended, arm: usize, plan_id: u64) -> [(f64, f64); JOINTS] {
    let rec = ended.recordings.last().expect("a recording");
    let seqs: Vec<u64> = rec.setpoints[arm]
        .iter()
        .filter(|s| s.plan_id == plan_id)
        .map(|s| s.seq)
        .collect();
    let (first, last) = (seqs[0], *seqs.last().unwrap());
    let states: Vec<_> = rec.states[arm]
        .iter()
        .filter(|s| (first..=last).contains(&s.last_setpoint_seq))
        .collect();
    assert!(!states.is_empty(), "no arm state during plan {plan_id}");
    let mut out = [(0.0, 0.0); JOINTS];
    for (j, o) in out.iter_mut().enumerate() {
        let mut e: Vec<f64> = states
            .iter()
            .map(|s| (s.q_commanded[j] - s.q[j]).abs())
            .collect();
        *o = (percentile(&mut e, 0.5), percentile(&mut e, 1.0));
    }
    out
}

/// Lines of the simulator's log that report a violated limit, a lost cycle or a reflex.
fn simulator_complaints(log: &str) -> Vec<&str> {
    log.lines()
        .filter(|l| {
            let l = l.to_ascii_lowercase();
            l.contains("violat")
                || l.contains("reflex")
                || l.contains("lost") && l.contains("cycle")
        })
        .collect()
}

#[test]
fn one_arm_on_franka_sim_gets_the_approach_and_the_fling_sample_for_sample_without_a_reflex() {
    let test = "one_arm_on_franka_sim";
    let Some(setup) = franka_sim::setup(test) else {
        return;
    };
    let t0 = Instant::now();
    let dir = tempfile::tempdir().unwrap();
    let sim = FrankaSim::start(&setup, &dir.path().join("franka-sim-left.log"));
    let address = format!("arms.left.address={}", sim.address());
    let common = [
        "--set",
        "arms.left.robot=fr3",
        "--set",
        "arms.left.backend=franka",
        "--set",
        &address,
        "--set",
        "arms.left.realtime=ignore",
    ];
    let mut f = FullStack::start_configured(
        &common,
        &["--set", "episode.max_actions_dynamic_only=1"],
        [&[], &[]],
    );
    let id = f.start_accepted(EpisodeMode::DynamicOnly);
    let end = f.wait_end(id);
    let (ended, leftovers) = f.finish();
    let log = sim.log_text();
    assert_ne!(
        events::kind(&end),
        EventKind::EpisodeAborted,
        "{}\nfranka-sim:\n{log}",
        events::text(&end)
    );
    check_everything_received(&ended);
    leftovers.assert_none();
    let plans = check_commanded(
        &ended.records[0][0],
        &ended.commanded[0][0],
        "left (franka-sim)",
    );
    check_commanded(&ended.records[1][0], &ended.commanded[1][0], "right (sim)");
    let complaints = simulator_complaints(&log);
    assert!(
        complaints.is_empty(),
        "franka-sim complained:\n{}",
        complaints.join("\n")
    );
    let fling = *plans.keys().max().unwrap();
    for (j, (p50, max)) in tracking_error(&ended, 0, fling).iter().enumerate() {
        eprintln!(
            "tracking error during the fling (plan {fling}), joint {}: p50 {:.2e} rad, max {:.2e} rad",
            j + 1,
            p50,
            max
        );
    }
    eprintln!("done in {:.1} s", t0.elapsed().as_secs_f64());
}
