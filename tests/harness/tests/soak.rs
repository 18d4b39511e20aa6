//! The soak in CI (issue 7): a minute of simulated episodes through the real processes — both
//! simulated arms, bilbo-control, bilbo-planner, bilbo-perception, the surrogate bag — then the
//! checks that need no wall-clock bound: an episode completed, every episode ended, no process
//! died (and each exits 0 on SIGTERM), every setpoint both arms were sent during the episodes
//! passes the Franka controller's check of the arm's limits, and no process's private memory
//! grew beyond the allowance between the steady-state sample and the end.
//!
//! The schedule rotates two fling methods in the dynamic-only scheme, the shortest episodes: in
//! a debug build on a loaded machine each new kind's first use costs tens of seconds (the
//! first plan of a method, the refinement path) and several MiB of one-time allocation in the
//! planner, so the steady sample comes after one round of the schedule and the soak runs one
//! episode more even if the minute is over. The 30-minute bench (`examples/soak.rs`) rotates
//! all seven kinds. Wall-clock figures (latency, deadline misses) are printed, never asserted.
//!
//! Needs the process binaries (`cargo build --workspace --bins`; `cargo test --workspace`
//! builds them).
#![allow(clippy::unwrap_used)]

use std::time::Duration;

use bilbo_harness::soak::{self, EpisodeKind, SoakOptions};
use bilbo_shm_types::{EpisodeMode, MethodCode};

#[test]
fn a_minute_of_episodes_ends_every_episode_within_the_limits_without_deaths_or_memory_growth() {
    let mut o = SoakOptions::new(Duration::from_secs(60));
    o.schedule = vec![
        EpisodeKind::new(EpisodeMode::DynamicOnly, MethodCode::Opt),
        EpisodeKind::new(EpisodeMode::DynamicOnly, MethodCode::Tc),
    ];
    o.steady_after = o.schedule.len();
    o.min_episodes = o.steady_after + 1;
    let report = soak::run(&o, |e| eprintln!("{}", e.line())).expect("the soak's stack starts");
    eprintln!("{report}");

    assert!(
        report.episodes.iter().any(|e| e.completed()),
        "no episode completed\n{report}"
    );
    assert!(
        report.episodes.iter().all(|e| e.phase.is_some()) && report.stopped_early.is_none(),
        "an episode did not end, or a process died\n{report}"
    );
    assert!(
        report
            .lives
            .iter()
            .any(|l| l.steady_after_episode.is_some() && l.memory.iter().all(|m| m.end.is_some())),
        "the memory check spans at least one episode\n{report}"
    );
    assert!(
        report.setpoints_checked().iter().all(|&n| n > 1000),
        "the recordings' setpoints were checked\n{report}"
    );
    // Everything above and the rest (recordings, limits, memory, exits) in one verdict.
    assert!(report.problems().is_empty(), "{report}");
}
