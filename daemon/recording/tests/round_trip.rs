//! Write → read: every field of every channel comes back, NaN → null → NaN, unknown codes as
//! `unknown(N)` and back, the episode metadata and the configuration intact.

#![allow(clippy::unwrap_used)]

mod common;

use bilbo_recording::{
    Compression, PlanRecord, ReadWarning, Recorder, RecorderOptions, read_recording,
};
use bilbo_shm_types::setpoint::SETPOINT_HISTORY;
use bilbo_shm_types::{
    Arm, ArmErrorFlags, ArmMode, BagMetricsMsg, EpisodeMode, EventKind, InitialState, MethodCode,
    TrajectoryHeader, WIRE_VERSION,
};
use bilbo_trajectory::verify::Peaks;
use common::*;

/// `got` is exactly `want`, or NaN where `want` was not finite (JSON keeps "not finite", not
/// which).
fn same(got: f64, want: f64) -> bool {
    if want.is_finite() {
        got.to_bits() == want.to_bits()
    } else {
        got.is_nan()
    }
}

fn same_all(a: &[f64], b: &[f64]) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| same(*x, *y))
}

fn assert_metrics_eq(g: &BagMetricsMsg, w: &BagMetricsMsg) {
    assert_eq!(
        (
            g.version,
            g.status,
            g.frame_number,
            g.t_ns,
            g.validity,
            g.mode,
            g.open,
            g.refine,
            g.reserved
        ),
        (
            w.version,
            w.status,
            w.frame_number,
            w.t_ns,
            w.validity,
            w.mode,
            w.open,
            w.refine,
            w.reserved
        )
    );
    assert_eq!(
        [
            g.n_in,
            g.n_valid,
            g.n_box_outliers,
            g.n_duplicates,
            g.n_outliers,
            g.n_filtered,
            g.n_rim,
            g.hull2d_nverts
        ],
        [
            w.n_in,
            w.n_valid,
            w.n_box_outliers,
            w.n_duplicates,
            w.n_outliers,
            w.n_filtered,
            w.n_rim,
            w.hull2d_nverts
        ]
    );
    let vals = |m: &BagMetricsMsg| {
        [
            m.volume_l,
            m.area_ch_cm2,
            m.alpha,
            m.area_alpha_cm2,
            m.elongation,
            m.delta_elongation,
            m.area_ratio,
            m.volume_ratio,
            m.autobag_area_cm2,
            m.autobag_elongation,
        ]
    };
    assert!(same_all(&vals(g), &vals(w)), "{g:?} vs {w:?}");
}

fn round_trip(compression: Compression) {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("rt.mcap");
    let info = info(
        3,
        EpisodeMode::Bilbo,
        "C",
        InitialState::Hard,
        MethodCode::Opt,
    );
    let options = RecorderOptions {
        compression,
        flush_messages: 7, // many chunks
        ..RecorderOptions::default()
    };
    let mut r = Recorder::create(&path, &info, &config(), options, T0).unwrap();

    let mut sps = Vec::new();
    let mut states = Vec::new();
    for k in 0..50 {
        for arm in Arm::BOTH {
            let mut sp = setpoint(arm, k);
            let mut st = state(arm, k);
            if k == 49 {
                // The last one, so no later setpoint's history repeats it.
                sp.q[2] = f64::NAN;
                sp.dq[0] = f64::INFINITY;
            }
            if k == 13 {
                st.dq[6] = f64::NAN;
                st.mode = 99; // a rogue code: recorded as unknown(99)
                st.error_flags = ArmErrorFlags::JOINT_REFLEX.bits() | (1 << 45);
            }
            if k == 20 {
                st.mode = ArmMode::Error.code();
                st.error_flags = ArmErrorFlags::COMMUNICATION_CONSTRAINTS_VIOLATION.bits();
            }
            r.setpoint(arm, &sp).unwrap();
            r.arm_state(arm, &st).unwrap();
            sps.push((arm, sp));
            states.push((arm, st));
        }
    }
    let frames: Vec<_> = (0..5).map(markers).collect();
    let mut bad_frame = markers(9);
    bad_frame.markers[3][1] = f64::NAN;
    for f in frames.iter().chain([&bad_frame]) {
        r.markers(f).unwrap();
    }
    let ms: Vec<_> = (0..5).map(metrics).collect();
    for m in &ms {
        r.bag_metrics(m).unwrap();
    }
    let events = [
        event(1, EventKind::EpisodeStarted, false),
        event(2, EventKind::MetricsMeasured, true),
    ];
    for e in &events {
        r.episode_event(e).unwrap();
    }
    let d = decision(2, "refinement", "refine", observation(0.7, 0.8, 1.3));
    let mut d_nan = decision(3, "refinement", "refine", observation(0.7, 0.8, 1.3));
    d_nan.observation.elongation = None;
    r.decision(&d).unwrap();
    r.decision(&d_nan).unwrap();
    let header = TrajectoryHeader {
        version: WIRE_VERSION,
        samples: 2501,
        plan_id: 7,
        dt_ns: 1_000_000,
        request_id: 4,
        flags: 1,
        kind: 1,
        method: MethodCode::Opt.code(),
        robot_left: 1,
        robot_right: 2,
        ..TrajectoryHeader::default()
    };
    let peaks = Peaks {
        position: [0.5; 7],
        velocity: [0.97; 7],
        acceleration: [0.3; 7],
        jerk: [0.1, 0.2, 0.3, 0.99, 0.5, 0.6, 0.7],
    };
    let plan = PlanRecord::new(T0 + 5 * MS, &header, Some([&peaks, &peaks]));
    r.plan(&plan).unwrap();
    let fault = bilbo_recording::Fault {
        t_ns: T0 + 6 * MS,
        episode_id: None,
        source: "arm_left".into(),
        code: "joint_reflex".into(),
        message: "reflex".into(),
        action: "stop".into(),
    };
    r.fault(&fault).unwrap();
    let outcome = bilbo_recording::Outcome {
        t_ns: T0 + 60 * MS,
        episode_id: 3,
        result: bilbo_recording::OutcomeResult::Aborted,
        reason: "operator".into(),
        actions: 3,
        final_observation: None,
    };
    r.outcome(&outcome).unwrap();
    let stats = r.finish().unwrap();
    assert_eq!(stats.messages[0], 50);
    assert!(stats.flushes > 30, "{stats:?}");

    let rec = read_recording(&path).unwrap();
    assert!(rec.complete);
    assert!(rec.warnings.is_empty(), "{:?}", rec.warnings);
    assert_eq!(rec.profile, "bilbo");
    assert_eq!(rec.info.as_ref(), Some(&info));
    let stored: bilbo_config::BilboConfig =
        toml::from_str(rec.config_toml.as_ref().unwrap()).unwrap();
    assert_eq!(stored, config());

    // Setpoints and states: per arm, in order, every field.
    for arm in Arm::BOTH {
        let want: Vec<_> = sps
            .iter()
            .filter(|(a, _)| *a == arm)
            .map(|(_, s)| s)
            .collect();
        let got = &rec.setpoints[arm.index()];
        assert_eq!(got.len(), want.len());
        for (k, (g, w)) in got.iter().zip(want).enumerate() {
            let g = g.to_wire(&got[..k]);
            assert_eq!(
                (g.version, g.sample, g.seq, g.t_ns, g.plan_id),
                (w.version, w.sample, w.seq, w.t_ns, w.plan_id)
            );
            assert!(
                same_all(&g.q, &w.q) && same_all(&g.dq, &w.dq) && same_all(&g.ddq, &w.ddq),
                "{g:?} vs {w:?}"
            );
            assert_eq!(
                (g.plan_history, g.sample_history),
                (w.plan_history, w.sample_history)
            );
            let flat = |h: &[[f64; 7]; SETPOINT_HISTORY]| {
                h.iter().flatten().copied().collect::<Vec<f64>>()
            };
            assert!(same_all(&flat(&g.q_history), &flat(&w.q_history)));
        }
        let want: Vec<_> = states
            .iter()
            .filter(|(a, _)| *a == arm)
            .map(|(_, s)| s)
            .collect();
        let got = &rec.states[arm.index()];
        assert_eq!(got.len(), want.len());
        for (g, w) in got.iter().zip(want) {
            let g = g.to_wire().unwrap();
            assert_eq!(
                (
                    g.version,
                    g.arm,
                    g.mode,
                    g.robot_model,
                    g.backend,
                    g.seq,
                    g.t_ns,
                    g.last_setpoint_seq,
                    g.error_flags
                ),
                (
                    w.version,
                    w.arm,
                    w.mode,
                    w.robot_model,
                    w.backend,
                    w.seq,
                    w.t_ns,
                    w.last_setpoint_seq,
                    w.error_flags
                )
            );
            assert!(
                same_all(&g.q, &w.q)
                    && same_all(&g.dq, &w.dq)
                    && same_all(&g.q_commanded, &w.q_commanded)
            );
        }
    }
    let rogue = &rec.states[0][13];
    assert_eq!(rogue.mode, "unknown(99)");
    assert_eq!(rogue.errors, ["joint_reflex", "bit_45"]);
    assert!(rogue.dq[6].is_nan());
    assert!(rec.setpoints[1][49].q[2].is_nan() && rec.setpoints[1][49].dq[0].is_nan());
    assert_eq!(rec.states[1][20].mode, "error");

    // Markers: only the used points, NaN kept as NaN.
    assert_eq!(rec.markers.len(), 6);
    for (g, w) in rec.markers.iter().zip(frames.iter().chain([&bad_frame])) {
        let g = g.to_wire().unwrap();
        assert_eq!(
            (g.count, g.frame_number, g.t_ns, g.source),
            (w.count, w.frame_number, w.t_ns, w.source)
        );
        let gp: Vec<f64> = g.points().iter().flatten().copied().collect();
        let wp: Vec<f64> = w.points().iter().flatten().copied().collect();
        assert!(same_all(&gp, &wp));
        assert!(g.markers[g.count as usize..].iter().all(|p| *p == [0.0; 3]));
    }
    assert!(rec.markers[5].markers[3][1].is_nan());

    // Metrics: every count and value; NaN metric → null → None → NaN.
    assert_eq!(rec.bag_metrics.len(), 5);
    for (g, w) in rec.bag_metrics.iter().zip(&ms) {
        assert_eq!(g.delta_elongation, None);
        assert_eq!(g.autobag_area_cm2, None);
        let g = g.to_wire().unwrap();
        g.validate().unwrap();
        assert_metrics_eq(&g, w);
    }
    assert_eq!(
        rec.bag_metrics[0].status_flags,
        ["non_finite_dropped", "box_outliers_dropped"]
    );

    // Events: the wire ones, then the decisions, then the outcome, in order.
    assert_eq!(rec.events.len(), 5);
    for (g, w) in rec.events.iter().zip(&events) {
        let g = g.to_wire().unwrap();
        g.validate().unwrap();
        assert_eq!(
            (
                g.version,
                g.kind,
                g.stage,
                g.has_metrics,
                g.seq,
                g.t_ns,
                g.episode_id,
                g.action_index,
                g.text
            ),
            (
                w.version,
                w.kind,
                w.stage,
                w.has_metrics,
                w.seq,
                w.t_ns,
                w.episode_id,
                w.action_index,
                w.text
            )
        );
        assert_metrics_eq(&g.metrics, &w.metrics);
    }
    assert_eq!(rec.events[0].text, "event 1: ünïcode ok");
    let ds: Vec<_> = rec.decisions().cloned().collect();
    assert_eq!(ds, vec![d, d_nan]);
    assert_eq!(rec.events[2].kind, "decision");
    assert_eq!(rec.outcome(), Some(&outcome));
    assert_eq!(rec.events[4].kind, "episode_aborted");
    assert_eq!(rec.plans, vec![plan.clone()]);
    assert_eq!(plan.method, "opt");
    assert_eq!(plan.robot_right, "fr3");
    assert!((plan.duration_s - 2.5).abs() < 1e-12);
    assert!(plan.planner_verified);
    assert_eq!(plan.peaks.unwrap().left.max(), 0.99);
    assert_eq!(rec.faults, vec![fault]);
    assert!(
        !rec.warnings
            .iter()
            .any(|w| matches!(w, ReadWarning::Truncated { .. }))
    );
}

#[test]
fn round_trip_zstd() {
    round_trip(Compression::Zstd { level: 1 });
}

#[test]
fn round_trip_uncompressed() {
    round_trip(Compression::None);
}

#[test]
fn count_flush_bounds_unflushed_messages() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("f.mcap");
    let info = info(
        1,
        EpisodeMode::DynamicOnly,
        "A",
        InitialState::Easy,
        MethodCode::Tau,
    );
    let options = RecorderOptions {
        flush_messages: 10,
        flush_interval_ns: 50 * MS,
        ..RecorderOptions::default()
    };
    let mut r = Recorder::create(&path, &info, &config(), options, T0).unwrap();
    for k in 0..95 {
        r.setpoint(Arm::Left, &setpoint(Arm::Left, k)).unwrap();
        assert!(r.stats().unflushed < 10);
    }
    assert_eq!(r.stats().unflushed, 5);
    // Time-based: not due before 50 ms after the last time flush, due after.
    assert!(!r.flush_if_due(T0 + 49 * MS).unwrap());
    assert!(r.flush_if_due(T0 + 50 * MS).unwrap());
    assert_eq!(r.stats().unflushed, 0);
    // Nothing pending: no flush even when due.
    assert!(!r.flush_if_due(T0 + 500 * MS).unwrap());
}

proptest::proptest! {
    /// Any f64 (subnormals, extremes, NaN, ±inf) survives record → JSON → record exactly, or
    /// as NaN where it was not finite.
    #[test]
    fn any_float_round_trips_through_json(
        q in proptest::array::uniform7(proptest::num::f64::ANY),
        dq in proptest::array::uniform7(proptest::num::f64::ANY),
        seq in 1u64..u64::MAX,
    ) {
        let mut sp = setpoint(Arm::Left, 3);
        sp.q = q;
        sp.dq = dq;
        sp.seq = seq;
        let rec = bilbo_recording::SetpointRecord::from(&sp);
        let json = serde_json::to_string(&rec).unwrap();
        let back: bilbo_recording::SetpointRecord = serde_json::from_str(&json).unwrap();
        let w = back.to_wire(&[]);
        proptest::prop_assert_eq!(w.seq, seq);
        proptest::prop_assert!(same_all(&w.q, &q) && same_all(&w.dq, &dq), "{} -> {:?}", json, w);
    }
}
