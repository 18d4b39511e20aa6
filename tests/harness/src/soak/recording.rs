//! The per-episode check of a soak, on the episode's own MCAP recording: the file is complete,
//! it holds the outcome the control reported, both arms' setpoints are all there in order, and
//! every one of them passes the Franka controller's check against that arm's limits (the
//! safety invariant on what left bilbo-control).
//!
//! A soak checks the recording rather than `bilbo-arm --record`, because the arm keeps its
//! record in memory until it exits: over a soak that buffer alone would be the arm's memory
//! growth (about 8 MB a minute), hiding the figure the soak exists to measure.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use bilbo_config::JointLimits;
use bilbo_recording::{OutcomeResult, Recording};
use bilbo_shm_types::EpisodePhase;
use bilbo_trajectory::{FciChecker, Quantity};

/// What the check found in one episode's recording.
#[derive(Debug, Clone, PartialEq)]
pub struct RecordingCheck {
    /// The file.
    pub path: PathBuf,
    /// Its size (bytes).
    pub bytes: u64,
    /// Setpoints checked per arm (left, right).
    pub setpoints: [usize; 2],
    /// Setpoints missing from the recording per arm: gaps in the control's tick sequence.
    pub missing: [u64; 2],
    /// How many gaps those are, per arm.
    pub gaps: [usize; 2],
    /// The recorded outcome's reason (why the episode ended), if recorded.
    pub reason: Option<String>,
    /// Everything wrong with it (empty: it passed). Gaps are not in here (see
    /// [`RecordingCheck::missing`]): they are what the daemon failed to record, not what the
    /// arms were sent.
    pub problems: Vec<String>,
}

/// The recording of episode `id` in `dir` (the control names it `episode-<id>-...mcap`).
pub fn find(dir: &Path, id: u64) -> Option<PathBuf> {
    let prefix = format!("episode-{id}-");
    std::fs::read_dir(dir).ok()?.flatten().find_map(|e| {
        let name = e.file_name();
        let name = name.to_string_lossy();
        (name.starts_with(&prefix) && name.ends_with(".mcap")).then(|| e.path())
    })
}

/// Moves a recording into `dir` (created if needed); returns its new path.
pub fn keep(path: &Path, dir: &Path) -> Result<PathBuf, String> {
    let fail = |e: std::io::Error| format!("keeping {} in {}: {e}", path.display(), dir.display());
    std::fs::create_dir_all(dir).map_err(fail)?;
    let to = dir.join(path.file_name().unwrap_or_default());
    // A rename across file systems fails: copy, then delete.
    if std::fs::rename(path, &to).is_err() {
        std::fs::copy(path, &to).map_err(fail)?;
        std::fs::remove_file(path).map_err(fail)?;
    }
    Ok(to)
}

/// Reads episode `id`'s recording, waiting up to `wait` for the control to finish it (it
/// closes the file on its next supervisor cycles after the episode ends).
pub fn read_finished(dir: &Path, id: u64, wait: Duration) -> Result<Recording, String> {
    let deadline = Instant::now() + wait;
    loop {
        let found = find(dir, id);
        let last = match &found {
            None => format!("no recording episode-{id}-*.mcap in {}", dir.display()),
            Some(path) => match bilbo_recording::read_recording(path) {
                Ok(r) if r.complete => return Ok(r),
                Ok(r) => format!(
                    "{} is not complete ({} bytes; {})",
                    path.display(),
                    r.file_len,
                    r.warnings
                        .iter()
                        .map(ToString::to_string)
                        .collect::<Vec<_>>()
                        .join("; ")
                ),
                Err(e) => format!("{}: {e}", path.display()),
            },
        };
        if Instant::now() > deadline {
            return Err(format!("{last}, {wait:?} after the episode ended"));
        }
        std::thread::sleep(Duration::from_millis(100));
    }
}

fn outcome_phase(r: OutcomeResult) -> EpisodePhase {
    match r {
        OutcomeResult::Succeeded => EpisodePhase::Succeeded,
        OutcomeResult::Failed => EpisodePhase::Failed,
        OutcomeResult::Aborted => EpisodePhase::Aborted,
    }
}

/// Checks a finished recording against the phase and action count the control reported and
/// each arm's limits (`limits[0]` left, `limits[1]` right).
///
/// Setpoints carry the control's tick counter as `seq`, one per tick, so a jump in `seq` is a
/// stretch the recording lacks. Checking across it would difference two setpoints that were
/// not consecutive, so the check starts afresh after each gap: positions at once, the
/// backward-difference velocity, acceleration and jerk once the setpoints each needs are all
/// recorded ones (the first setpoint after a gap is checked for position, the second also for
/// velocity, the third also for acceleration, the fourth for everything).
pub fn check(
    rec: &Recording,
    phase: EpisodePhase,
    actions: u32,
    limits: [&JointLimits; 2],
) -> RecordingCheck {
    let mut problems = Vec::new();
    let name = rec.path.display();
    match rec.outcome() {
        None => problems.push(format!("{name}: no outcome recorded")),
        Some(o) if outcome_phase(o.result) != phase => problems.push(format!(
            "{name}: the recorded outcome is {} but the control reported {}",
            o.result.name(),
            phase.name()
        )),
        Some(_) => {}
    }
    let mut counts = [0; 2];
    let mut missing = [0; 2];
    let mut gaps = [0; 2];
    for (arm, arm_name) in [(0, "left"), (1, "right")] {
        let sps = &rec.setpoints[arm];
        counts[arm] = sps.len();
        let Some(first_sp) = sps.first() else {
            // An episode aborted before its first tick (a fault latched at its start) has
            // none; one that acted must have them.
            if actions > 0 {
                problems.push(format!(
                    "{name}: no {arm_name} setpoint recorded in an episode of {actions} actions"
                ));
            }
            continue;
        };
        // The episode starts with both arms holding, so the first setpoint is at rest.
        let mut checker = FciChecker::at_rest(limits[arm], &first_sp.q);
        let mut since_gap = usize::MAX;
        let mut first = None;
        let mut violations = 0usize;
        for (k, sp) in sps.iter().enumerate() {
            if k > 0 && sp.seq != sps[k - 1].seq + 1 {
                if sp.seq <= sps[k - 1].seq {
                    problems.push(format!(
                        "{name}: {arm_name} setpoint seq {} follows seq {} (out of order)",
                        sp.seq,
                        sps[k - 1].seq
                    ));
                } else {
                    gaps[arm] += 1;
                    missing[arm] += sp.seq - sps[k - 1].seq - 1;
                }
                checker = FciChecker::at_rest(limits[arm], &sp.q);
                since_gap = 0;
            } else {
                since_gap = since_gap.saturating_add(1);
            }
            checker.step(&sp.q, k, true, &mut |v| {
                // Differences that reach back across the gap are not the arm's.
                let across_gap = match v.quantity {
                    Quantity::Acceleration => since_gap < 2,
                    Quantity::Jerk => since_gap < 3,
                    _ => false,
                };
                if across_gap {
                    return;
                }
                violations += 1;
                first.get_or_insert(v);
            });
        }
        if let Some(v) = first {
            problems.push(format!(
                "{name}: {violations} limit violation(s) in the {arm_name} arm's setpoints, the \
                 first at recorded {v} (seq {})",
                sps[v.sample].seq
            ));
        }
    }
    RecordingCheck {
        path: rec.path.clone(),
        bytes: rec.file_len,
        setpoints: counts,
        missing,
        gaps,
        reason: rec.outcome().map(|o| o.reason.clone()),
        problems,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use bilbo_recording::{EpisodeEventRecord, Outcome, SetpointRecord};
    use bilbo_shm_types::Joints;

    const START: Joints = [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785];

    fn limits() -> (JointLimits, JointLimits) {
        bilbo_config::defaults().unwrap().arm_limits()
    }

    /// A recording of one 2 s quintic move of 0.3 rad per joint on both arms (well within the
    /// limits), ticks from seq 1000, ending as `result`.
    fn recording(result: Option<OutcomeResult>) -> Recording {
        let mut to = START;
        for q in &mut to {
            *q += 0.3;
        }
        let q = crate::quintic_move(&START, &to, 2.0);
        let sps: Vec<SetpointRecord> = q
            .iter()
            .enumerate()
            .map(|(k, q)| SetpointRecord {
                t_ns: k as u64 * 1_000_000,
                seq: 1000 + k as u64,
                plan_id: 1,
                sample: k as u32,
                q: *q,
                dq: [0.0; 7],
                ddq: [0.0; 7],
            })
            .collect();
        let events = result
            .map(|result| EpisodeEventRecord {
                t_ns: 0,
                seq: 0,
                episode_id: 1,
                action_index: 1,
                kind: "episode_succeeded".into(),
                stage: "dynamic".into(),
                text: String::new(),
                metrics: None,
                decision: None,
                outcome: Some(Outcome {
                    t_ns: 0,
                    episode_id: 1,
                    result,
                    reason: "targets reached".into(),
                    actions: 1,
                    final_observation: None,
                }),
            })
            .into_iter()
            .collect();
        Recording {
            path: PathBuf::from("episode-1-test.mcap"),
            setpoints: [sps.clone(), sps],
            events,
            complete: true,
            ..Recording::default()
        }
    }

    fn run(rec: &Recording, phase: EpisodePhase) -> RecordingCheck {
        let (l, r) = limits();
        check(rec, phase, 1, [&l, &r])
    }

    #[test]
    fn a_clean_recording_passes_and_counts_every_setpoint() {
        let rec = recording(Some(OutcomeResult::Succeeded));
        let c = run(&rec, EpisodePhase::Succeeded);
        assert!(c.problems.is_empty(), "{:?}", c.problems);
        assert_eq!(c.setpoints, [2004, 2004]);
        assert_eq!((c.missing, c.gaps), ([0, 0], [0, 0]));
        assert_eq!(c.reason.as_deref(), Some("targets reached"));
    }

    #[test]
    fn a_jump_is_a_violation_named_by_arm_and_seq() {
        let mut rec = recording(Some(OutcomeResult::Succeeded));
        rec.setpoints[1][700].q[3] += 0.05; // 50 rad/s for one tick
        let c = run(&rec, EpisodePhase::Succeeded);
        assert_eq!(c.problems.len(), 1, "{:?}", c.problems);
        assert!(
            c.problems[0].contains("right arm") && c.problems[0].contains("seq 1700"),
            "{}",
            c.problems[0]
        );
    }

    #[test]
    fn a_gap_mid_motion_is_counted_not_differenced_across() {
        let mut rec = recording(Some(OutcomeResult::Succeeded));
        // 80 ticks mid-move (about 0.1 rad of motion) never recorded.
        rec.setpoints[0].drain(900..980);
        let c = run(&rec, EpisodePhase::Succeeded);
        assert!(c.problems.is_empty(), "{:?}", c.problems);
        assert_eq!((c.missing, c.gaps), ([80, 0], [1, 0]));
        // ... and a jump right after the gap is still caught (position and velocity are
        // checked from the first setpoints after it).
        rec.setpoints[0][901].q[0] += 0.05;
        let c = run(&rec, EpisodePhase::Succeeded);
        assert_eq!(c.problems.len(), 1, "{:?}", c.problems);
    }

    #[test]
    fn a_position_outside_the_limits_after_a_gap_is_caught() {
        let mut rec = recording(Some(OutcomeResult::Succeeded));
        let (l, _) = limits();
        rec.setpoints[0].drain(900..980);
        rec.setpoints[0][900].q[0] = l.q_max[0] + 0.01;
        let c = run(&rec, EpisodePhase::Succeeded);
        assert!(
            c.problems.iter().any(|p| p.contains("position")),
            "{:?}",
            c.problems
        );
    }

    #[test]
    fn missing_or_contradicting_outcomes_and_disorder_are_problems() {
        let c = run(&recording(None), EpisodePhase::Failed);
        assert!(c.problems[0].contains("no outcome"), "{:?}", c.problems);
        let c = run(
            &recording(Some(OutcomeResult::Aborted)),
            EpisodePhase::Succeeded,
        );
        assert!(
            c.problems[0].contains("aborted but the control reported succeeded"),
            "{:?}",
            c.problems
        );
        let mut rec = recording(Some(OutcomeResult::Succeeded));
        rec.setpoints[0].swap(10, 11);
        let c = run(&rec, EpisodePhase::Succeeded);
        assert!(
            c.problems.iter().any(|p| p.contains("out of order")),
            "{:?}",
            c.problems
        );
    }

    #[test]
    fn no_setpoints_is_a_problem_only_for_an_episode_that_acted() {
        let mut rec = recording(Some(OutcomeResult::Aborted));
        rec.setpoints = [Vec::new(), Vec::new()];
        let (l, r) = limits();
        assert!(
            check(&rec, EpisodePhase::Aborted, 0, [&l, &r])
                .problems
                .is_empty()
        );
        assert_eq!(
            check(&rec, EpisodePhase::Aborted, 2, [&l, &r])
                .problems
                .len(),
            2
        );
    }

    #[test]
    fn a_kept_recording_moves() {
        let dir = tempfile::tempdir().unwrap();
        let from = dir.path().join("episode-3-A-hard-bilbo-tau.mcap");
        std::fs::write(&from, b"mcap").unwrap();
        let to = keep(&from, &dir.path().join("kept/stack-1")).unwrap();
        assert!(!from.exists());
        assert_eq!(std::fs::read(&to).unwrap(), b"mcap");
        assert!(
            to.ends_with("kept/stack-1/episode-3-A-hard-bilbo-tau.mcap"),
            "{to:?}"
        );
    }

    #[test]
    fn the_recording_of_an_episode_is_found_by_its_id() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join("episode-12-A-hard-bilbo-opt.mcap"), b"").unwrap();
        std::fs::write(dir.path().join("episode-1-A-hard-bilbo-opt.mcap"), b"").unwrap();
        let found = find(dir.path(), 1).unwrap();
        assert!(
            found.ends_with("episode-1-A-hard-bilbo-opt.mcap"),
            "{found:?}"
        );
        assert!(find(dir.path(), 2).is_none());
        let e = read_finished(dir.path(), 2, Duration::from_millis(50)).unwrap_err();
        assert!(e.contains("no recording episode-2-"), "{e}");
        let e = read_finished(dir.path(), 1, Duration::from_millis(50)).unwrap_err();
        assert!(e.contains("episode-1-A-hard-bilbo-opt.mcap"), "{e}");
    }
}
