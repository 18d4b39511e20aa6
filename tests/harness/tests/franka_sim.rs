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

use std::time::Instant;

use bilbo_harness::commanded::check_commanded;
use bilbo_harness::events;
use bilbo_harness::faults::{Point, assert_both_stopped, check_everything_received, reach};
use bilbo_harness::franka_sim::{self, FrankaSim};
use bilbo_harness::full::{Ended, FullStack, Peer};
use bilbo_shm_types::{EpisodeMode, EventKind, JOINTS};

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

/// Every process's configuration for the left arm on `sim` (an FR3, on a stock kernel).
fn left_on(sim: &FrankaSim) -> Vec<String> {
    [
        "arms.left.robot=fr3".to_owned(),
        "arms.left.backend=franka".to_owned(),
        format!("arms.left.address={}", sim.address()),
        "arms.left.realtime=ignore".to_owned(),
    ]
    .into_iter()
    .flat_map(|kv| ["--set".to_owned(), kv])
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
    let common = left_on(&sim);
    let common: Vec<&str> = common.iter().map(String::as_str).collect();
    let mut f = FullStack::start_configured(
        &common,
        // franka-sim's clock is its own: on this loaded 2-core VM its physics runs at 0.6–0.9
        // of real time, so the two arms' plans drift apart by far more than the default 20
        // samples and the daemon would (rightly) stop both; the bound is widened here.
        &[
            "--set",
            "episode.max_actions_dynamic_only=1",
            "--set",
            "control.max_index_divergence=100000",
        ],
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
    let left = check_commanded(
        &ended.records[0][0],
        &ended.commanded[0][0],
        "left (franka-sim)",
    );
    let right = check_commanded(&ended.records[1][0], &ended.commanded[1][0], "right (sim)");
    assert_eq!(
        left.cycles_without, 0,
        "robot cycles without a command on franka-sim"
    );
    assert_eq!(
        right.cycles_without, 0,
        "robot cycles without a command on the sim"
    );
    let plans = left.plans;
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

#[test]
fn franka_sim_killed_mid_fling_stops_the_other_arm_in_sync_inside_its_limits() {
    let test = "franka_sim_killed_mid_fling";
    let Some(setup) = franka_sim::setup(test) else {
        return;
    };
    let t0 = Instant::now();
    let dir = tempfile::tempdir().unwrap();
    let mut sim = FrankaSim::start(&setup, &dir.path().join("franka-sim-left.log"));
    let common = left_on(&sim);
    let common: Vec<&str> = common.iter().map(String::as_str).collect();
    let mut f = FullStack::start_configured(
        &common,
        &["--set", "control.max_index_divergence=100000"],
        [&[], &[]],
    );
    let at = reach(&mut f, Point::MidFling);
    let id = at.episode.unwrap();
    eprintln!("killing franka-sim mid-fling");
    sim.kill();
    assert_both_stopped(&mut f, &at.status);
    let end = f.wait_end(id);
    assert_eq!(
        events::kind(&end),
        EventKind::EpisodeAborted,
        "{}",
        events::text(&end)
    );
    eprintln!("episode {id}: {}", events::text(&end));
    // The left arm process lost its robot: it has ended with the error, or is killed now.
    f.kill(Peer::ArmLeft);
    let (ended, leftovers) = f.finish();
    // What the right arm received, and everything the daemon sent either arm, passes the
    // limits: the stop of the arm whose robot died was the same verified stop.
    check_everything_received(&ended);
    leftovers.assert_none();
    eprintln!("done in {:.1} s", t0.elapsed().as_secs_f64());
}
