//! Issue 7's fault matrix, `kill -9`: each process of a simulated stack killed at each point
//! of an episode (idle, mid-refinement, mid-fling, mid-stop), then restarted, on one stack per
//! process. After every case: the daemon keeps reporting (or, when it is the one killed, a
//! restarted daemon comes up on the same domain and the arms accept it); the episode's outcome
//! and the fault are in its recording; at the end every setpoint each arm received and every
//! setpoint the daemon recorded sending passes the FCI check of the arm's limits, every
//! recording is readable, and nothing is left behind. The table of what happens is in
//! docs/faults.md.
#![allow(clippy::unwrap_used)]

use std::time::{Duration, Instant};

use bilbo_harness::cli::Cli;
use bilbo_harness::events;
use bilbo_harness::faults::{
    ARM_STATE_BOUND_NS, Expect, HEARTBEAT_BOUND_NS, Point, assert_aborted, assert_both_stopped,
    assert_daemon_reports, assert_detected_in_bound, check_everything_received, check_recording,
    fault_event, reach, staleness, wait_holding,
};
use bilbo_harness::full::{FullStack, Peer, STEP, nodes};
use bilbo_process::monotonic_ns;
use bilbo_recording::OutcomeResult;
use bilbo_shm_types::{EpisodeMode, EpisodePhase, EventKind, LoopMode, ReplyStatus, qos};

/// The planner or perception killed: its heartbeat bound (while an episode runs) stops both
/// arms and aborts the episode; with no episode nothing happens until the next one starts,
/// which the bound then aborts at once. A restarted peer is taken up again.
fn heartbeat_peer(peer: Peer, lost: &str) {
    let t0 = Instant::now();
    let mut f = FullStack::start(&[]);
    let mut expect: Vec<(u64, OutcomeResult, String, Option<String>)> = Vec::new();
    for point in Point::ALL {
        let at = reach(&mut f, point);
        eprintln!("{}: kill -9 at {}", peer.name(), point.name());
        let injected = monotonic_ns();
        f.kill(peer);
        match point {
            Point::Idle => {
                // No bound while no episode runs: nothing latches.
                let st = assert_daemon_reports(&mut f, &at.status);
                assert!(
                    !st.last_fault
                        .as_str()
                        .is_some_and(|t| t.starts_with("latched")),
                    "a {} death with no episode latched a fault: {:?}",
                    peer.name(),
                    st.last_fault.as_str()
                );
                // An episode started without it is aborted by the bound straight away.
                let id = f.start_accepted(EpisodeMode::Bilbo);
                let end = assert_aborted(&mut f, id, lost);
                let text = events::text(&end);
                assert!(
                    staleness(text).is_some_and(|(age, bound)| age > bound)
                        || text.contains("Never"),
                    "{text}"
                );
                expect.push((id, OutcomeResult::Aborted, lost.into(), Some(lost.into())));
            }
            Point::MidFling | Point::MidRefinement => {
                let id = at.episode.unwrap();
                let fault = fault_event(&mut f, lost, injected);
                assert_detected_in_bound(
                    events::text(&fault),
                    fault.t_ns,
                    injected,
                    HEARTBEAT_BOUND_NS,
                    qos::HEARTBEAT_PERIOD_NS,
                );
                assert_aborted(&mut f, id, lost);
                if point == Point::MidFling {
                    assert_both_stopped(&mut f, &at.status);
                } else {
                    // A refinement step (0.56 s) is over before the bound: the arms are
                    // found holding; the stop from a hold is the hold.
                    wait_holding(&mut f);
                }
                expect.push((id, OutcomeResult::Aborted, lost.into(), Some(lost.into())));
            }
            Point::MidStop => {
                // The operator's abort already ended the episode (and its bound): the stop
                // runs to rest undisturbed.
                let id = at.episode.unwrap();
                assert_aborted(&mut f, id, "aborted by the operator");
                wait_holding(&mut f);
                expect.push((
                    id,
                    OutcomeResult::Aborted,
                    "aborted by the operator".into(),
                    None,
                ));
            }
        }
        assert_daemon_reports(&mut f, &at.status);
        f.restart(peer);
    }
    // The restarted peer serves the next episode: it starts moving.
    f.wait_clear();
    let (reply, id) = f.start_episode(EpisodeMode::RefinementOnly);
    assert_eq!(reply.status, ReplyStatus::Accepted.code());
    f.wait_step_started(id, bilbo_shm_types::EpisodeStage::Refinement);
    f.abort();
    f.wait_end(id);
    expect.push((
        id,
        OutcomeResult::Aborted,
        "aborted by the operator".into(),
        None,
    ));
    for (id, result, reason, fault) in &expect {
        check_recording(
            &f.finished_recording(*id),
            Expect {
                outcome: Some(*result),
                complete: true,
                reason,
                fault: fault.as_deref(),
            },
        );
    }
    let (ended, leftovers) = f.finish();
    assert_eq!(
        ended.recordings.len(),
        expect.len(),
        "one recording per episode"
    );
    let checked = check_everything_received(&ended);
    leftovers.assert_none();
    eprintln!(
        "{}: every case passed in {:.1} s; checked {checked:?}",
        peer.name(),
        t0.elapsed().as_secs_f64()
    );
}

#[test]
fn kill_9_of_the_planner_at_each_point_of_an_episode() {
    heartbeat_peer(Peer::Planner, "planner lost");
}

#[test]
fn kill_9_of_perception_at_each_point_of_an_episode() {
    heartbeat_peer(Peer::Perception, "perception lost");
}

/// The mocap source killed: it has no role in a motion's safety, so a motion runs to its end;
/// the loss shows when the episode next measures — no marker frame arrives within
/// `episode.max_marker_age_s`, a fault event names the source and the episode is aborted (not
/// after the settled-metrics timeout).
#[test]
fn kill_9_of_the_mocap_source_at_each_point_of_an_episode() {
    let t0 = Instant::now();
    let mut f = FullStack::start(&[]);
    let quiet = "the mocap source 'sim': no marker frame for";
    let mut expect: Vec<(u64, String, Option<&str>)> = Vec::new();
    for point in Point::ALL {
        let at = reach(&mut f, point);
        eprintln!("sim-mocap: kill -9 at {}", point.name());
        f.kill(Peer::Mocap);
        let id = match point {
            Point::Idle => f.start_accepted(EpisodeMode::RefinementOnly),
            _ => at.episode.unwrap(),
        };
        if point == Point::MidStop {
            assert_aborted(&mut f, id, "aborted by the operator");
            expect.push((id, "aborted by the operator".into(), None));
        } else {
            if point.episode_running() {
                // The motion is not stopped for it: it finishes.
                f.wait_event("the motion to finish", id, |e| {
                    events::kind(e) == EventKind::ActionFinished
                });
            }
            let end = assert_aborted(&mut f, id, "perception cannot measure");
            assert!(events::text(&end).contains(quiet), "{}", events::text(&end));
            f.wait_event("the fault naming the source", id, |e| {
                events::kind(e) == EventKind::Fault && events::text(e).contains(quiet)
            });
            expect.push((id, quiet.into(), Some(quiet)));
        }
        assert_daemon_reports(&mut f, &at.status);
        f.restart(Peer::Mocap);
    }
    for (id, reason, fault) in &expect {
        check_recording(
            &f.finished_recording(*id),
            Expect {
                outcome: Some(OutcomeResult::Aborted),
                complete: true,
                reason,
                fault: *fault,
            },
        );
    }
    let (ended, leftovers) = f.finish();
    assert_eq!(
        ended.recordings.len(),
        expect.len(),
        "one recording per episode"
    );
    check_everything_received(&ended);
    leftovers.assert_none();
    eprintln!(
        "sim-mocap: every case passed in {:.1} s",
        t0.elapsed().as_secs_f64()
    );
}

/// One arm killed: its state goes stale, the daemon stops the other arm with it (one
/// synchronised stop) and latches the fault, refusing episodes. Recovery is a restart of the
/// arm together with the readers of its state blackboard, the daemon and the mocap source
/// (SIGTERM): iceoryx2 0.10 keeps a killed writer's blackboard entry taken while any reader
/// holds the blackboard, and a restarted simulated arm starts at its configured pose, not where
/// the daemon last commanded it. The arms accept the new daemon.
#[test]
fn kill_9_of_one_arm_at_each_point_of_an_episode() {
    let t0 = Instant::now();
    let mut f = FullStack::start(&[]);
    let stale = "left arm state is stale";
    let mut expect: Vec<(u64, String, Option<String>)> = Vec::new();
    for point in Point::ALL {
        let at = reach(&mut f, point);
        eprintln!("left arm: kill -9 at {}", point.name());
        let injected = monotonic_ns();
        f.kill(Peer::ArmLeft);
        let fault = fault_event(&mut f, stale, injected);
        // The state is read every 1 ms tick.
        assert_detected_in_bound(
            events::text(&fault),
            fault.t_ns,
            injected,
            ARM_STATE_BOUND_NS,
            1_000_000,
        );
        // A moving right arm stops; a refinement step (0.56 s) is over before the bound, and a
        // stop from a hold is the hold itself (not counted).
        let must_stop = point == Point::MidFling;
        let st = f.wait_status("the right arm stopped and holding", |st| {
            st.arms[1].mode == LoopMode::Holding.code()
                && (!must_stop || st.arms[1].stops > at.status.arms[1].stops)
                && st.last_fault.as_str().is_some_and(|t| t.contains(stale))
        });
        if let Some(id) = at.episode {
            let why = if point == Point::MidStop {
                "aborted by the operator"
            } else {
                stale
            };
            assert_aborted(&mut f, id, why);
            expect.push((
                id,
                why.into(),
                (point != Point::MidStop).then(|| stale.to_owned()),
            ));
        }
        // Latched: no episode until the cause is gone.
        let (reply, _) = f.start_episode(EpisodeMode::RefinementOnly);
        assert_eq!(reply.status, ReplyStatus::Rejected.code());
        assert!(
            reply
                .text
                .as_str()
                .unwrap_or("")
                .contains("fault is latched"),
            "{:?}",
            reply.text.as_str()
        );
        assert_daemon_reports(&mut f, &st);
        // The recordings of this daemon's episodes are checked before it goes.
        for (id, reason, fault) in expect.drain(..) {
            check_recording(
                &f.finished_recording(id),
                Expect {
                    outcome: Some(OutcomeResult::Aborted),
                    complete: true,
                    reason: &reason,
                    fault: fault.as_deref(),
                },
            );
        }
        f.stop(Peer::Control);
        f.stop(Peer::Mocap);
        f.restart(Peer::ArmLeft);
        f.restart(Peer::Mocap);
        f.restart(Peer::Control);
    }
    f.wait_clear();
    let (ended, leftovers) = f.finish();
    check_everything_received(&ended);
    assert_eq!(
        ended.killed_arms,
        [4, 0],
        "four left-arm processes were killed"
    );
    leftovers.assert_none();
    eprintln!(
        "left arm: every case passed in {:.1} s",
        t0.elapsed().as_secs_f64()
    );
}

/// The daemon itself killed: the arms lose the stream (a moving arm extrapolates, then stops
/// with the Franka error for it); the episode's recording stays readable up to the kill; a
/// restarted daemon comes up on the same domain, the arms accept it, and it runs the next
/// episode. No recording is lost (a restarted daemon numbers its episodes from 1 again).
#[test]
fn kill_9_of_the_control_daemon_at_each_point_of_an_episode() {
    let t0 = Instant::now();
    let mut f = FullStack::start(&[]);
    let mut started = 0;
    let mut killed_recordings = Vec::new();
    for point in Point::ALL {
        let at = reach(&mut f, point);
        eprintln!("control: kill -9 at {}", point.name());
        started += usize::from(at.episode.is_some());
        f.kill(Peer::Control);
        if let Some(id) = at.episode {
            let rec = f.recording(id);
            if point == Point::MidStop {
                // The operator's abort ended the episode and its outcome is written; the file
                // was still open for the stop when the daemon was killed.
                check_recording(
                    &rec,
                    Expect {
                        outcome: Some(OutcomeResult::Aborted),
                        complete: false,
                        reason: "aborted by the operator",
                        fault: None,
                    },
                );
            } else {
                // Flushed at least every 100 ms: readable up to about the kill.
                check_recording(
                    &rec,
                    Expect {
                        outcome: None,
                        complete: false,
                        reason: "",
                        fault: None,
                    },
                );
            }
            killed_recordings.push((rec.path.clone(), rec.message_count()));
        }
        f.restart(Peer::Control);
        // The arms take the new daemon's stream: both hold with no fault latched.
        let st = f.wait_clear();
        assert!(
            st.pid == f.pid(Peer::Control),
            "the status is the restarted daemon's"
        );
    }
    // The restarted daemon runs an episode to its first motion.
    let id = f.start_accepted(EpisodeMode::RefinementOnly);
    started += 1;
    f.wait_step_started(id, bilbo_shm_types::EpisodeStage::Refinement);
    f.abort();
    assert_aborted(&mut f, id, "aborted by the operator");
    let (ended, leftovers) = f.finish();
    // Nothing lost: every episode's recording is there, the killed ones as they were.
    assert_eq!(
        ended.recordings.len(),
        started,
        "one recording per episode: {:?}",
        ended.recordings.iter().map(|r| &r.path).collect::<Vec<_>>()
    );
    for (path, messages) in &killed_recordings {
        let r = ended.recordings.iter().find(|r| &r.path == path).unwrap();
        assert_eq!(r.message_count(), *messages, "{} changed", path.display());
    }
    check_everything_received(&ended);
    leftovers.assert_none();
    eprintln!(
        "control: every case passed in {:.1} s",
        t0.elapsed().as_secs_f64()
    );
}

/// Starts `bilboctl watch` and kills it once it has subscribed to the events: its node is alive
/// in the domain, no dead node is left (the watcher's own start reclaims the previous one's) and
/// the events service counts one subscriber more than the stack's own `base`.
fn kill_a_watcher(f: &mut FullStack, base: usize, label: &str) {
    let mut w = Cli::spawn(f, &["watch", "--json"], label);
    let pid = w.pid();
    let deadline = Instant::now() + STEP;
    loop {
        let seen = nodes(&f.stack.domain);
        let live = seen.iter().any(|n| n.alive && n.pid == pid);
        let dead: Vec<_> = seen.iter().filter(|n| !n.alive).collect();
        if live && dead.is_empty() && f.events.subscribers() == base + 1 {
            break;
        }
        assert!(w.running(), "bilboctl watch ended: {}", w.log(f));
        assert!(
            Instant::now() < deadline,
            "bilboctl watch never subscribed (subscribers {}, base {base}, dead nodes {dead:?})",
            f.events.subscribers()
        );
        std::thread::sleep(Duration::from_millis(5));
    }
    w.kill();
}

/// bilboctl killed during `watch` and during `episode start`, at each point: nothing it did
/// or left half-done disturbs the daemon or the arms — a running motion goes on, a stop goes to
/// rest — and its dead ports are reclaimed, so more CLIs than the services have slots for can
/// come and go (events: 4 subscribers; episode: 4 clients).
#[test]
#[ignore = "flaky under load: with the other kill cases' five stacks running beside it on this \
            2-core VM, a bilboctl watch did not subscribe, or a killed start did not end, within \
            the step deadline (3 of 3 runs on 2026-12-22; alone it passed 4 of 4); run with \
            --ignored"]
fn kill_9_of_bilboctl_during_episode_start_and_watch_at_each_point() {
    let t0 = Instant::now();
    let mut f = FullStack::start(&[]);
    // The stack's own subscribers of the events: the test's and bilbo-sim-mocap's.
    let base = f.events.subscribers();
    for point in Point::ALL {
        let at = reach(&mut f, point);
        eprintln!("bilboctl: kill -9 at {}", point.name());
        for k in 0..5 {
            kill_a_watcher(&mut f, base, &format!("watch-{}-{k}", point.name()));
        }
        // Nothing was stopped for it: a motion went on (or finished), a stop ran to rest.
        let st = f.fresh_status(&at.status);
        for (a, before) in st.arms.iter().zip(&at.status.arms) {
            assert_eq!(a.stops, before.stops, "a dead CLI stopped the arms: {st:?}");
        }
        // `episode start` killed at several moments of its request: the daemon answers a
        // dead client or never sees the request; either way it keeps serving.
        for (k, delay_ms) in [0u64, 2, 5, 10, 20, 50].into_iter().enumerate() {
            let mut c = Cli::spawn(
                &f,
                &[
                    "episode",
                    "start",
                    "--bag",
                    "A",
                    "--state",
                    "hard",
                    "--mode",
                    "refine-only",
                ],
                &format!("start-{}-{k}", point.name()),
            );
            std::thread::sleep(Duration::from_millis(delay_ms));
            c.kill();
        }
        let st = assert_daemon_reports(&mut f, &at.status);
        assert!(
            !st.last_fault
                .as_str()
                .is_some_and(|t| t.starts_with("latched")),
            "a dead CLI latched a fault: {:?}",
            st.last_fault.as_str()
        );
        // A new CLI still gets answers.
        let mut c = Cli::spawn(
            &f,
            &["episode", "status"],
            &format!("status-{}", point.name()),
        );
        assert!(
            c.wait().success(),
            "bilboctl episode status after the kills"
        );
        // Whatever episode runs now (the point's, or one a killed `start` got in at idle)
        // ends with the operator's abort.
        let running = f.stack.command(|id| {
            bilbo_shm_types::EpisodeCommand::simple(id, bilbo_shm_types::CommandCode::Status)
        });
        if running.phase == EpisodePhase::Running.code() {
            f.abort();
            assert_aborted(&mut f, running.episode_id, "aborted by the operator");
        }
    }
    for path in f.recording_files() {
        let rec = f.finished_recording_at(&path);
        check_recording(
            &rec,
            Expect {
                outcome: Some(OutcomeResult::Aborted),
                complete: true,
                reason: "aborted by the operator",
                fault: None,
            },
        );
    }
    let (ended, leftovers) = f.finish();
    check_everything_received(&ended);
    leftovers.assert_none();
    eprintln!(
        "bilboctl: every case passed in {:.1} s",
        t0.elapsed().as_secs_f64()
    );
}
