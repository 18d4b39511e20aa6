//! Settled requests answered from the ring of recent frames (pure: no IPC).
#![allow(clippy::unwrap_used)]

mod common;

use bilbo_metrics::{
    AggregationConfig, BagProfile, MetricsConfig, MetricsMode, TemporalAggregator, compute_metrics,
};
use bilbo_perception::{Perception, SettledFrames, SettledOutcome, to_wire};
use bilbo_shm_types::{
    BagMetricsMsg, MAX_SETTLED_FRAMES, MarkerFrame, MarkerSource, SettledRequest, SettledStatus,
};
use common::round_rim;

const MS: u64 = 1_000_000;

fn bag() -> BagProfile {
    BagProfile::builtin("B").unwrap().clone()
}

fn robust() -> MetricsConfig {
    MetricsConfig {
        mode: MetricsMode::Robust,
        ..MetricsConfig::default()
    }
}

/// A rim with a deterministic sub-millimetre jitter that differs per frame and marker, moved
/// by `offset` metres along x.
fn jittered(k: u64, offset: f64) -> Vec<[f64; 3]> {
    round_rim(1.0)
        .into_iter()
        .enumerate()
        .map(|(i, p)| {
            let j = 0.0004 * ((((i as u64) * 7 + k * 13) % 11) as f64 / 5.0 - 1.0);
            [p[0] + offset + j, p[1] - j, p[2] + 0.5 * j]
        })
        .collect()
}

fn frame(n: u64, t_ns: u64, points: &[[f64; 3]]) -> MarkerFrame {
    MarkerFrame::from_points(n, t_ns, MarkerSource::Sim, points).unwrap()
}

/// A perception fed frames 1..=count, 8 ms apart (t = 8 ms · n), from `points(n)`.
fn fed(cfg: MetricsConfig, count: u64, points: impl Fn(u64) -> Vec<[f64; 3]>) -> Perception {
    let mut p = Perception::new(bag(), cfg).unwrap();
    for n in 1..=count {
        p.process(&frame(n, 8 * MS * n, &points(n))).unwrap();
    }
    p
}

#[test]
fn bilbo_mode_answers_with_the_newest_frame_once_enough_frames_arrived() {
    let mut p = Perception::new(bag(), MetricsConfig::default()).unwrap();
    let mut published: Vec<BagMetricsMsg> = Vec::new();
    for n in 1..=10 {
        published.push(
            p.process(&frame(n, 8 * MS * n, &round_rim(0.9 + 0.02 * n as f64)))
                .unwrap(),
        );
    }
    // Frames 5..=10 are at or after 40 ms: 6 seen.
    let a = p.settled(&SettledRequest::new(1, 3, 40 * MS));
    a.reply.validate().unwrap();
    assert_eq!(a.reply.status().unwrap(), SettledStatus::Ready);
    assert_eq!(a.outcome, SettledOutcome::Ready { frames_used: 1 });
    assert_eq!((a.reply.frames_used, a.reply.frames_seen), (1, 6));
    assert_eq!(a.reply.metrics, published[9]);
    assert_eq!(a.reply.request_id, 1);
    // `since` between two frames; exactly enough frames.
    let b = p.settled(&SettledRequest::new(2, 6, 33 * MS));
    assert_eq!(
        (b.reply.status().unwrap(), b.reply.frames_seen),
        (SettledStatus::Ready, 6)
    );
    let c = p.settled(&SettledRequest::new(3, 7, 40 * MS));
    c.reply.validate().unwrap();
    assert_eq!(
        (
            c.reply.status().unwrap(),
            c.reply.frames_seen,
            c.reply.frames_used
        ),
        (SettledStatus::NotEnoughFrames, 6, 0)
    );
    assert_eq!(
        c.outcome,
        SettledOutcome::NotEnoughFrames { seen: 6, needed: 7 }
    );
    assert!(c.reply.metrics.is_empty());
    let d = p.settled(&SettledRequest::new(4, 1, 81 * MS));
    assert_eq!(
        (d.reply.status().unwrap(), d.reply.frames_seen),
        (SettledStatus::NotEnoughFrames, 0)
    );
}

#[test]
fn rejected_frames_are_not_kept() {
    let mut p = Perception::new(bag(), MetricsConfig::default()).unwrap();
    p.process(&frame(1, 10 * MS, &round_rim(1.0))).unwrap();
    let mut nan = round_rim(1.0);
    nan[0][1] = f64::NAN;
    assert!(p.process(&frame(2, 20 * MS, &nan)).is_err());
    assert!(p.process(&frame(1, 30 * MS, &round_rim(1.0))).is_err()); // out of order
    let r = p.settled(&SettledRequest::new(1, 1, 0));
    assert_eq!(r.reply.frames_seen, 1);
    assert_eq!(p.recent_frames().len(), 1);
}

#[test]
fn the_ring_keeps_the_newest_frames_and_counts_only_those_since_the_request() {
    let mut ring = SettledFrames::new();
    let metrics = |n: u64| BagMetricsMsg {
        frame_number: n,
        t_ns: n * MS,
        ..BagMetricsMsg::default()
    };
    let cap = MAX_SETTLED_FRAMES as u64;
    for n in 1..=cap + 60 {
        ring.push(&frame(n, n * MS, &[[0.0, 1.0, 0.0]]), &metrics(n));
    }
    assert_eq!(ring.len(), cap as usize);
    let cfg = MetricsConfig::default();
    // Held: frames 61..=300. All newer than t = 0: a full ring, enough for the largest request.
    let all = ring.answer(&SettledRequest::new(1, MAX_SETTLED_FRAMES, 0), &bag(), &cfg);
    assert_eq!(
        (all.reply.status().unwrap(), all.reply.frames_seen),
        (SettledStatus::Ready, MAX_SETTLED_FRAMES)
    );
    assert_eq!(all.reply.metrics.frame_number, cap + 60);
    // Since frame 100: frames 100..=300.
    let some = ring.answer(
        &SettledRequest::new(2, MAX_SETTLED_FRAMES, 100 * MS),
        &bag(),
        &cfg,
    );
    assert_eq!(
        (some.reply.status().unwrap(), some.reply.frames_seen),
        (SettledStatus::NotEnoughFrames, 201)
    );
    ring.clear();
    assert!(ring.is_empty());
    let none = ring.answer(&SettledRequest::new(3, 1, 0), &bag(), &cfg);
    assert_eq!(none.reply.frames_seen, 0);
}

#[test]
fn invalid_requests_fail_with_their_reason() {
    let p = fed(MetricsConfig::default(), 3, |_| round_rim(1.0));
    for request in [
        SettledRequest::new(5, 0, 0),
        SettledRequest::new(5, MAX_SETTLED_FRAMES + 1, 0),
        SettledRequest {
            version: 99,
            ..SettledRequest::new(5, 1, 0)
        },
    ] {
        let a = p.settled(&request);
        assert_eq!(a.reply.status().unwrap(), SettledStatus::Failed);
        assert_eq!(a.reply.request_id, 5);
        assert!(
            matches!(a.outcome, SettledOutcome::InvalidRequest(_)),
            "{:?}",
            a.outcome
        );
        a.reply.validate().unwrap();
    }
    // A request id of 0 is invalid too; the refusal still carries a valid id.
    let a = p.settled(&SettledRequest::new(0, 1, 0));
    assert_eq!(a.reply.status().unwrap(), SettledStatus::Failed);
    assert_eq!(a.reply.request_id, 1);
    assert!(matches!(a.outcome, SettledOutcome::InvalidRequest(_)));
    a.reply.validate().unwrap();
}

#[test]
fn robust_mode_aggregates_the_newest_n_settled_frames() {
    let p = fed(robust(), 12, |n| jittered(n, 0.0));
    let a = p.settled(&SettledRequest::new(1, 8, 0));
    a.reply.validate().unwrap();
    assert_eq!(a.outcome, SettledOutcome::Ready { frames_used: 8 });
    assert_eq!(
        (a.reply.frames_used, a.reply.frames_seen),
        (8, 12),
        "{:?}",
        a.outcome
    );
    // The same pipeline by hand on frames 5..=12: per-marker median, then the metrics, stamped
    // with the newest frame.
    let mut agg = TemporalAggregator::new(AggregationConfig {
        frames: 8,
        ..robust().robust.aggregation
    })
    .unwrap();
    for n in 5..=12u64 {
        agg.push((n - 5) as f64 * 0.008, &jittered(n, 0.0)).unwrap();
    }
    let cloud = agg.aggregate().unwrap();
    let expected = to_wire(
        &compute_metrics(&cloud.points, &bag(), &robust()).unwrap(),
        12,
        96 * MS,
    );
    assert_eq!(a.reply.metrics, expected);
    // Not the newest single frame's metrics: the aggregate differs.
    let single = to_wire(
        &compute_metrics(&jittered(12, 0.0), &bag(), &robust()).unwrap(),
        12,
        96 * MS,
    );
    assert_ne!(a.reply.metrics, single);
}

#[test]
fn robust_mode_waits_until_the_bag_stopped_moving() {
    // The bag jumps 2 cm at frame 9 (beyond the 5 mm settle tolerance), then rests.
    let moved = |n: u64| jittered(n, if n >= 9 { 0.02 } else { 0.0 });
    let p = fed(robust(), 12, moved);
    // The newest 6 frames (7..=12) straddle the jump: not settled yet, ask again later.
    let a = p.settled(&SettledRequest::new(1, 6, 0));
    a.reply.validate().unwrap();
    assert_eq!(a.reply.status().unwrap(), SettledStatus::NotEnoughFrames);
    assert_eq!(a.reply.frames_seen, 12);
    match a.outcome {
        SettledOutcome::NotSettled { consistent, .. } => assert_eq!(consistent, 4),
        other => panic!("{other:?}"),
    }
    // The 4 frames since the jump are consistent.
    let b = p.settled(&SettledRequest::new(2, 4, 0));
    assert_eq!(b.reply.status().unwrap(), SettledStatus::Ready);
    // Two more resting frames: the newest 6 are settled now.
    let p = fed(robust(), 14, moved);
    let c = p.settled(&SettledRequest::new(3, 6, 0));
    assert_eq!(c.outcome, SettledOutcome::Ready { frames_used: 6 });
}

#[test]
fn robust_mode_refuses_frames_spanning_more_than_the_aggregation_allows() {
    // Frames 200 ms apart; 10 of them span 1.8 s > max_span_s = 1 s: can never succeed.
    let mut p = Perception::new(bag(), robust()).unwrap();
    for n in 1..=10u64 {
        p.process(&frame(n, 200 * MS * n, &jittered(n, 0.0)))
            .unwrap();
    }
    let a = p.settled(&SettledRequest::new(1, 10, 0));
    a.reply.validate().unwrap();
    assert_eq!(a.reply.status().unwrap(), SettledStatus::Failed);
    match a.outcome {
        SettledOutcome::SpanTooLong { span_s, max_span_s } => {
            assert!((span_s - 1.8).abs() < 1e-9);
            assert_eq!(max_span_s, 1.0);
        }
        other => panic!("{other:?}"),
    }
    // 5 of them (0.8 s) fit.
    let b = p.settled(&SettledRequest::new(2, 5, 0));
    assert_eq!(b.reply.status().unwrap(), SettledStatus::Ready);
}
