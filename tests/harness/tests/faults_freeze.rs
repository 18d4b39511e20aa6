//! Issue 7's fault matrix, `SIGSTOP`: each process of a simulated stack frozen — alive, its
//! ports open, but silent — at the point where it matters most, then thawed with `SIGCONT`.
//! A frozen peer must be found out by staleness within its configured bound (the daemon's
//! `control.max_*_age_ms`; for a frozen daemon, the arms' lost-packet rule) and handled like a
//! dead one; the thaw must not make anything move that nobody commanded. After every case the
//! checks of the kill matrix hold: the safety invariant on everything both arms received, the
//! daemon still reporting, the outcome and the fault in the recording. Table: docs/faults.md.
#![allow(clippy::unwrap_used)]

use std::time::{Duration, Instant};

use bilbo_harness::cli::Cli;
use bilbo_harness::events;
use bilbo_harness::faults::{
    ARM_STATE_BOUND_NS, DETECTION_MARGIN_NS, Expect, HEARTBEAT_BOUND_NS, Point, assert_aborted,
    assert_both_stopped, assert_daemon_reports, assert_detected_in_bound,
    check_everything_received, check_recording, fault_event, reach, staleness, wait_holding,
};
use bilbo_harness::full::{ArmStateWatch, FullStack, Peer, STEP};
use bilbo_process::monotonic_ns;
use bilbo_recording::OutcomeResult;
use bilbo_shm_types::{Arm, EpisodeMode, EventKind, Joints, LoopMode, qos};

/// The lost-packet limit the harness runs the simulated arms with (`--lost-packet-limit`,
/// ticks of 1 ms; Franka's is 20) and their jitter-buffer depth (`--jitter-depth`): an arm
/// whose stream stops runs on the buffered setpoints, then extrapolates, then stops.
const LOST_PACKET_LIMIT_NS: u64 = 500_000_000;
const JITTER_DEPTH_NS: u64 = 50_000_000;

/// After a thaw, for 1 s of the arms' own time: neither arm's commanded position changes (what
/// the arm executes, whatever the daemon streams), and no trajectory was accepted — nothing the
/// thawed process had pending, or the daemon had been doing when it froze, is carried out. The
/// arms run [`JITTER_DEPTH_NS`] behind the daemon, so the last setpoints of a stop the daemon
/// already finished may still be executed in the first moments: the comparison starts 200 ms
/// after the thaw.
fn assert_thaw_moves_nothing(f: &mut FullStack, accepted_before: u64) {
    let thawed = monotonic_ns();
    let watch = [
        ArmStateWatch::open(&f.stack, Arm::Left),
        ArmStateWatch::open(&f.stack, Arm::Right),
    ];
    let mut held: [Option<Joints>; 2] = [None, None];
    let mut done = [false, false];
    f.stack
        .wait_for("1 s of arm states after the thaw", STEP, |_| {
            for (k, w) in watch.iter().enumerate() {
                if let Some(s) = w.get().filter(|s| s.t_ns >= thawed + 200_000_000) {
                    let q = *held[k].get_or_insert(s.q_commanded);
                    assert_eq!(
                        s.q_commanded, q,
                        "arm {k} was commanded to move after the thaw"
                    );
                    done[k] |= s.t_ns >= thawed + 1_000_000_000;
                }
            }
            done.iter().all(|d| *d)
        });
    let st = f.status().unwrap();
    assert_eq!(
        st.accepted, accepted_before,
        "a trajectory was accepted after the thaw"
    );
}

/// The planner or perception frozen: at idle nothing happens until an episode starts, which
/// its heartbeat bound then aborts; mid-fling the bound stops both arms and aborts the episode.
/// After the thaw its heartbeats come back and the fault clears; nothing moves by itself.
fn heartbeat_peer(peer: Peer, lost: &str) {
    let t0 = Instant::now();
    let mut f = FullStack::start(&[]);
    let mut expect = Vec::new();
    for point in [Point::Idle, Point::MidFling] {
        let at = reach(&mut f, point);
        eprintln!("{}: SIGSTOP at {}", peer.name(), point.name());
        let injected = monotonic_ns();
        f.freeze(peer);
        let id = match point {
            Point::Idle => {
                let st = assert_daemon_reports(&mut f, &at.status);
                assert!(
                    !st.last_fault
                        .as_str()
                        .is_some_and(|t| t.starts_with("latched")),
                    "a frozen {} with no episode latched a fault",
                    peer.name()
                );
                f.start_accepted(EpisodeMode::Bilbo)
            }
            _ => at.episode.unwrap(),
        };
        let fault = fault_event(&mut f, lost, injected);
        // Stale past the bound (or, had the daemon not heard it before the freeze, never seen).
        let text = events::text(&fault);
        assert!(
            staleness(text).is_some_and(|(age, bound)| age > bound) || text.contains("Never"),
            "{text}"
        );
        if point == Point::MidFling {
            assert_detected_in_bound(
                events::text(&fault),
                fault.t_ns,
                injected,
                HEARTBEAT_BOUND_NS,
                qos::HEARTBEAT_PERIOD_NS,
            );
            assert_both_stopped(&mut f, &at.status);
        }
        assert_aborted(&mut f, id, lost);
        wait_holding(&mut f);
        expect.push(id);
        let accepted = f.status().unwrap().accepted;
        f.thaw(peer);
        assert_thaw_moves_nothing(&mut f, accepted);
        f.wait_clear();
        assert_daemon_reports(&mut f, &at.status);
    }
    for id in expect {
        check_recording(
            &f.finished_recording(id),
            Expect {
                outcome: Some(OutcomeResult::Aborted),
                complete: true,
                reason: lost,
                fault: Some(lost),
            },
        );
    }
    let (ended, leftovers) = f.finish();
    check_everything_received(&ended);
    leftovers.assert_none();
    eprintln!(
        "{}: every case passed in {:.1} s",
        peer.name(),
        t0.elapsed().as_secs_f64()
    );
}

#[test]
fn sigstop_of_the_planner_is_a_lost_planner_and_sigcont_moves_nothing() {
    heartbeat_peer(Peer::Planner, "planner lost");
}

#[test]
fn sigstop_of_perception_is_a_lost_perception_and_sigcont_moves_nothing() {
    heartbeat_peer(Peer::Perception, "perception lost");
}

/// The mocap source frozen mid-refinement: like its death, the motion is not stopped for it
/// (it has no safety role); when the episode measures, no marker frame arrives within
/// `episode.max_marker_age_s`, a fault event names the source and the episode is aborted.
/// Thawed, it is taken up again: the next episode measures.
#[test]
fn sigstop_of_the_mocap_source_fails_the_next_measurement_and_sigcont_recovers_it() {
    let t0 = Instant::now();
    let mut f = FullStack::start(&[]);
    let at = reach(&mut f, Point::MidRefinement);
    let id = at.episode.unwrap();
    eprintln!("sim-mocap: SIGSTOP at mid-refinement");
    f.freeze(Peer::Mocap);
    let finished = f.wait_event("the motion to finish", id, |e| {
        events::kind(e) == EventKind::ActionFinished
    });
    let quiet = "the mocap source 'sim': no marker frame for";
    let end = assert_aborted(&mut f, id, "perception cannot measure");
    assert!(events::text(&end).contains(quiet), "{}", events::text(&end));
    eprintln!(
        "  the episode ended {:.3} s after the motion (the settle time, then \
         episode.max_marker_age_s without a marker frame)",
        end.t_ns.saturating_sub(finished.t_ns) as f64 / 1e9
    );
    let st = f.wait_clear();
    f.thaw(Peer::Mocap);
    assert_thaw_moves_nothing(&mut f, st.accepted);
    // Perception takes the thawed source's frames: the next episode measures.
    let next = f.start_accepted(EpisodeMode::RefinementOnly);
    f.wait_event("the next episode's first measurement", next, |e| {
        events::kind(e) == EventKind::MetricsMeasured
    });
    f.abort();
    assert_aborted(&mut f, next, "aborted by the operator");
    check_recording(
        &f.finished_recording(id),
        Expect {
            outcome: Some(OutcomeResult::Aborted),
            complete: true,
            reason: quiet,
            fault: Some(quiet),
        },
    );
    let (ended, leftovers) = f.finish();
    check_everything_received(&ended);
    leftovers.assert_none();
    eprintln!(
        "sim-mocap: every case passed in {:.1} s",
        t0.elapsed().as_secs_f64()
    );
}

/// One arm frozen mid-fling: its state goes stale and the daemon stops the other arm with it,
/// as for a dead arm. Thawed, the arm finds it missed the setpoints of the whole freeze and
/// stops itself (the Franka lost-packet rule): it takes nothing of what it missed, and the
/// daemon keeps the fault latched.
#[test]
fn sigstop_of_one_arm_is_a_stale_arm_and_sigcont_does_not_resume_it() {
    let t0 = Instant::now();
    let mut f = FullStack::start(&[]);
    let at = reach(&mut f, Point::MidFling);
    let id = at.episode.unwrap();
    eprintln!("left arm: SIGSTOP at mid-fling");
    let stale = "left arm state is stale";
    let injected = monotonic_ns();
    f.freeze(Peer::ArmLeft);
    let fault = fault_event(&mut f, stale, injected);
    assert_detected_in_bound(
        events::text(&fault),
        fault.t_ns,
        injected,
        ARM_STATE_BOUND_NS,
        1_000_000,
    );
    f.wait_status("the right arm stopped and holding", |st| {
        st.arms[1].mode == LoopMode::Holding.code() && st.arms[1].stops > at.status.arms[1].stops
    });
    assert_aborted(&mut f, id, stale);
    let accepted = f.status().unwrap().accepted;
    let left = ArmStateWatch::open(&f.stack, Arm::Left);
    f.thaw(Peer::ArmLeft);
    f.stack
        .wait_for("the thawed left arm to stop itself", STEP, |_| {
            left.get().is_some_and(|s| s.error_flags != 0)
        });
    assert_thaw_moves_nothing(&mut f, accepted);
    let st = assert_daemon_reports(&mut f, &at.status);
    assert!(
        st.last_fault
            .as_str()
            .is_some_and(|t| t.starts_with("latched")),
        "the fault stays latched while the left arm is in error: {:?}",
        st.last_fault.as_str()
    );
    check_recording(
        &f.finished_recording(id),
        Expect {
            outcome: Some(OutcomeResult::Aborted),
            complete: true,
            reason: stale,
            fault: Some(stale),
        },
    );
    let (ended, leftovers) = f.finish();
    let checked = check_everything_received(&ended);
    leftovers.assert_none();
    eprintln!(
        "left arm: every case passed in {:.1} s; checked {checked:?}",
        t0.elapsed().as_secs_f64()
    );
}

/// Waits until both arms report an error (their own stop for the lost stream) and returns the
/// arm-side time of the first error state of each (CLOCK_MONOTONIC).
fn wait_arms_stop_themselves(f: &mut FullStack) -> [u64; 2] {
    let watch = [
        ArmStateWatch::open(&f.stack, Arm::Left),
        ArmStateWatch::open(&f.stack, Arm::Right),
    ];
    let mut first = [None, None];
    f.stack.wait_for("both arms to stop themselves", STEP, |_| {
        for (k, w) in watch.iter().enumerate() {
            if first[k].is_none()
                && let Some(s) = w.get().filter(|s| s.error_flags != 0)
            {
                first[k] = Some(s.t_ns);
            }
        }
        first.iter().all(Option::is_some)
    });
    [first[0].unwrap(), first[1].unwrap()]
}

/// The daemon frozen. Its staleness is the arms' to find: with no new setpoint for the
/// lost-packet limit (after the jitter buffer ran dry) each arm stops itself with
/// communication_constraints_violation — at idle exactly then, mid-fling possibly earlier, when
/// an extrapolated command already breaks a limit. Thawed at idle, the daemon holds where the
/// arms hold, so they take its stream again and the system recovers by itself; thawed
/// mid-fling it would go on with the plan, which the arms refuse (it does not start where they
/// stopped), and the daemon latches their error and stops.
#[test]
fn sigstop_of_the_control_daemon_stops_the_arms_and_sigcont_resumes_no_motion() {
    let t0 = Instant::now();
    let mut f = FullStack::start(&[]);
    // Idle.
    let at = reach(&mut f, Point::Idle);
    eprintln!("control: SIGSTOP at idle");
    let injected = monotonic_ns();
    f.freeze(Peer::Control);
    let stopped = wait_arms_stop_themselves(&mut f);
    for t in stopped {
        let after = t.saturating_sub(injected);
        assert!(
            (LOST_PACKET_LIMIT_NS..=LOST_PACKET_LIMIT_NS + JITTER_DEPTH_NS + DETECTION_MARGIN_NS)
                .contains(&after),
            "an arm stopped itself {after} ns after the daemon froze (lost-packet limit \
             {LOST_PACKET_LIMIT_NS} ns after a {JITTER_DEPTH_NS} ns buffer)"
        );
        eprintln!(
            "  an arm stopped itself {:.3} s after the freeze",
            after as f64 / 1e9
        );
    }
    f.thaw(Peer::Control);
    assert_thaw_moves_nothing(&mut f, at.status.accepted);
    f.wait_clear();
    // Mid-fling.
    let at = reach(&mut f, Point::MidFling);
    let id = at.episode.unwrap();
    eprintln!("control: SIGSTOP at mid-fling");
    let injected = monotonic_ns();
    f.freeze(Peer::Control);
    let stopped = wait_arms_stop_themselves(&mut f);
    for t in stopped {
        let after = t.saturating_sub(injected);
        assert!(
            after <= LOST_PACKET_LIMIT_NS + JITTER_DEPTH_NS + DETECTION_MARGIN_NS,
            "an arm stopped itself {after} ns after the daemon froze"
        );
    }
    f.thaw(Peer::Control);
    let st = f.wait_status("the daemon to latch the arms' errors", |st| {
        st.last_fault
            .as_str()
            .is_some_and(|t| t.starts_with("latched") && t.contains("arm"))
    });
    assert_thaw_moves_nothing(&mut f, st.accepted);
    let end = f.wait_end(id);
    assert_eq!(events::kind(&end), EventKind::EpisodeAborted);
    assert_daemon_reports(&mut f, &st);
    let rec = f.finished_recording(id);
    check_recording(
        &rec,
        Expect {
            outcome: Some(OutcomeResult::Aborted),
            complete: true,
            reason: "arm",
            fault: Some("arm"),
        },
    );
    // The arms stay in error until restarted (with the readers of their states).
    f.stop(Peer::Control);
    f.stop(Peer::Mocap);
    for arm in [Peer::ArmLeft, Peer::ArmRight] {
        f.stop(arm);
        f.restart(arm);
    }
    f.restart(Peer::Mocap);
    f.restart(Peer::Control);
    f.wait_clear();
    let (ended, leftovers) = f.finish();
    let checked = check_everything_received(&ended);
    leftovers.assert_none();
    eprintln!(
        "control: every case passed in {:.1} s; checked {checked:?}",
        t0.elapsed().as_secs_f64()
    );
}

/// bilboctl frozen mid-fling, watching and in the middle of a request: the daemon does not
/// wait for it (its events and replies overwrite the oldest when a reader lags), the motion
/// goes on; thawed, the CLI catches up and ends as it would have.
#[test]
fn sigstop_of_bilboctl_does_not_hold_up_the_daemon() {
    let t0 = Instant::now();
    let mut f = FullStack::start(&[]);
    let at = reach(&mut f, Point::MidFling);
    let id = at.episode.unwrap();
    eprintln!("bilboctl: SIGSTOP at mid-fling");
    let mut watch = Cli::spawn(&f, &["watch", "--until-end", "--json"], "watch");
    let mut status = Cli::spawn(&f, &["episode", "status"], "status");
    // Frozen as soon as it runs (wherever it is in its request).
    status.signal(libc::SIGSTOP);
    std::thread::sleep(Duration::from_millis(300));
    watch.signal(libc::SIGSTOP);
    // The motion goes on while both are frozen: 2 s of the daemon's reports, no stop.
    let frozen = monotonic_ns();
    f.stack
        .wait_for("2 s of reports with both CLIs frozen", STEP, |s| {
            s.status().is_some_and(|st| {
                for (a, before) in st.arms.iter().zip(&at.status.arms) {
                    assert_eq!(a.stops, before.stops, "the arms stopped: {st:?}");
                }
                st.t_ns >= frozen + 2_000_000_000
            })
        });
    let st = f.status().unwrap();
    assert!(
        st.arms.iter().all(|a| a.mode == LoopMode::Streaming.code()),
        "still moving: {st:?}"
    );
    status.signal(libc::SIGCONT);
    watch.signal(libc::SIGCONT);
    assert!(
        status.wait().success(),
        "bilboctl episode status: {}",
        status.log(&f)
    );
    f.abort();
    assert_aborted(&mut f, id, "aborted by the operator");
    let exit = watch.wait();
    assert_eq!(
        exit.code(),
        Some(1),
        "watch --until-end of an aborted episode: {}",
        watch.log(&f)
    );
    assert!(
        watch.log(&f).contains("episode_aborted"),
        "the thawed watcher saw the end: {}",
        watch.log(&f)
    );
    check_recording(
        &f.finished_recording(id),
        Expect {
            outcome: Some(OutcomeResult::Aborted),
            complete: true,
            reason: "aborted by the operator",
            fault: None,
        },
    );
    let (ended, leftovers) = f.finish();
    check_everything_received(&ended);
    leftovers.assert_none();
    eprintln!(
        "bilboctl: every case passed in {:.1} s",
        t0.elapsed().as_secs_f64()
    );
}
