//! The mocap source bounded while an episode measures: the stack's mocap source is a replay of
//! a recorded (oval, so not round) bag instead of the surrogate; the episode measures it, the
//! replay is stopped mid-episode, and the next measurement ends the episode — a fault event
//! naming the source `replay`, the outcome "perception cannot measure" — after the settle time
//! plus `episode.max_marker_age_s`, long before the settled-metrics timeout, which is set to
//! 60 s here so that only the marker bound can end it in time.
#![allow(clippy::unwrap_used)]

use std::time::Instant;

use bilbo_harness::events;
use bilbo_harness::faults::{Expect, assert_aborted, check_recording};
use bilbo_harness::full::{FullStack, Peer, STEP};
use bilbo_mocap::{LengthUnit, MarkerFrame, MarkerRecording, write_c3d_markers};
use bilbo_recording::OutcomeResult;
use bilbo_shm_types::{EpisodeMode, EventKind, MarkerSource, open};

/// 60 s of an oval bag rim (16 rim markers, 8 just inside, 8 on the bottom) at 120 Hz,
/// breathing slightly so no two frames are equal.
fn oval_bag() -> MarkerRecording {
    let n = 60 * 120;
    let frames = (0..n)
        .map(|k| {
            let breath = 1.0 + 0.002 * ((k as f64) * 0.05).sin();
            let ring = |count: usize, a: f64, b: f64, y: f64| {
                (0..count).map(move |i| {
                    let t = i as f64 * std::f64::consts::TAU / count as f64;
                    Some([a * breath * t.cos(), y, b * breath * t.sin()])
                })
            };
            MarkerFrame {
                frame_number: 1 + k as u64,
                time_s: k as f64 / 120.0,
                markers: ring(16, 0.16, 0.07, 1.0)
                    .chain(ring(8, 0.13, 0.05, 0.985))
                    .chain(ring(8, 0.05, 0.04, 0.8))
                    .collect(),
            }
        })
        .collect();
    MarkerRecording {
        rate_hz: 120.0,
        labels: (0..32).map(|i| format!("bag_{i}")).collect(),
        frames,
        source_length_unit: LengthUnit::Meters,
    }
}

#[test]
fn a_replay_stopped_mid_episode_ends_it_at_the_next_measurement_naming_the_source() {
    let t0 = Instant::now();
    let mut f = FullStack::start(&["--set", "episode.settled_timeout_s=60"]);
    // The replay takes the surrogate's place as the mocap source.
    f.stop(Peer::Mocap);
    let file = f.stack.path("oval_bag.c3d");
    write_c3d_markers(&file, &oval_bag()).unwrap();
    let replay = f.stack.spawn(
        "bilbo-mocap-replay",
        &[file.to_str().unwrap(), "--stamp", "monotonic"],
    );

    // The first measurement comes at once: start when the replay streams.
    let markers = open::markers(f.stack.node(), &f.stack.names)
        .unwrap()
        .subscriber_builder()
        .create()
        .unwrap();
    let deadline = Instant::now() + STEP;
    loop {
        if let Some(s) = markers.receive().unwrap()
            && s.payload().source == MarkerSource::Replay.code()
        {
            break;
        }
        assert!(Instant::now() < deadline, "the replay published no frame");
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    drop(markers);
    let id = f.start_accepted(EpisodeMode::RefinementOnly);
    f.wait_event("the first measurement of the replayed bag", id, |e| {
        events::kind(e) == EventKind::MetricsMeasured
    });
    f.wait_event("the refinement step to start", id, |e| {
        events::kind(e) == EventKind::ActionStarted
    });
    // Stopped mid-episode: the step runs on, the next measurement has no new frame.
    f.stack.proc(replay).signal(libc::SIGTERM);
    assert!(
        f.stack
            .proc(replay)
            .wait(std::time::Duration::from_secs(10))
            .success()
    );
    let finished = f.wait_event("the step to finish", id, |e| {
        events::kind(e) == EventKind::ActionFinished
    });
    let quiet = "the mocap source 'replay': no marker frame for";
    let end = assert_aborted(&mut f, id, "perception cannot measure");
    assert!(events::text(&end).contains(quiet), "{}", events::text(&end));
    let fault = f.wait_event("the fault naming the source", id, |e| {
        events::kind(e) == EventKind::Fault && events::text(e).contains(quiet)
    });
    // After the settle time (1 s) plus the bound (0.5 s), with the supervisor's polling and a
    // loaded machine's delays, not after the 60 s settled timeout.
    let after_motion_s = end.t_ns.saturating_sub(finished.t_ns) as f64 / 1e9;
    eprintln!("  the episode ended {after_motion_s:.3} s after the step finished");
    assert!(
        (1.5..10.0).contains(&after_motion_s),
        "ended {after_motion_s} s after the motion"
    );
    assert!(fault.t_ns <= end.t_ns);
    f.wait_clear();
    check_recording(
        &f.finished_recording(id),
        Expect {
            outcome: Some(OutcomeResult::Aborted),
            complete: true,
            reason: quiet,
            fault: Some(quiet),
        },
    );
    let (_ended, leftovers) = f.finish();
    leftovers.assert_none();
    eprintln!("mocap quiet: passed in {:.1} s", t0.elapsed().as_secs_f64());
}
