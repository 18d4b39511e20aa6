//! The pure part: frame checks, rejection counting and the wire conversion.

mod common;

use bilbo_metrics::{BagProfile, MetricsConfig, MetricsMode, compute_metrics};
use bilbo_perception::{Perception, Rejection, to_wire};
use bilbo_shm_types::{MAX_MARKERS, MarkerFrame, MarkerSource, Metric, MetricsModeCode};
use common::round_rim;

fn bag_b() -> BagProfile {
    BagProfile::builtin("B").expect("built-in bag B").clone()
}

fn perception() -> Perception {
    Perception::new(bag_b(), MetricsConfig::default()).expect("valid bag and config")
}

fn frame(n: u64, points: &[[f64; 3]]) -> MarkerFrame {
    MarkerFrame::from_points(n, 1_000 * n, MarkerSource::Sim, points).expect("fits")
}

#[test]
fn accepted_frame_carries_exactly_the_metrics_of_its_points() {
    let mut p = perception();
    for (n, scale) in [(10, 1.0), (11, 1.1), (15, 0.9)] {
        let points = round_rim(scale);
        let msg = p.process(&frame(n, &points)).expect("a good frame");
        let m = compute_metrics(&points, &bag_b(), &MetricsConfig::default()).unwrap();
        assert_eq!(msg, to_wire(&m, n, 1_000 * n));
        assert_eq!((msg.frame_number, msg.t_ns), (n, 1_000 * n));
        msg.validate().unwrap();
        // Field by field, so a conversion slip shows here and not only in the round trip.
        let expect = [
            (Metric::VolumeL, m.volume_l),
            (Metric::AreaChCm2, m.area_ch_cm2),
            (Metric::Alpha, m.alpha),
            (Metric::AreaAlphaCm2, m.area_alpha_cm2),
            (Metric::Elongation, m.elongation),
            (Metric::DeltaElongation, m.delta_elongation),
            (Metric::AreaRatio, m.area_ratio),
            (Metric::VolumeRatio, m.volume_ratio),
            (Metric::AutobagAreaCm2, m.autobag_area_cm2),
            (Metric::AutobagElongation, m.autobag_elongation),
        ];
        for (metric, value) in expect {
            assert_eq!(msg.get(metric), value, "{}", metric.name());
            assert!(value.is_some(), "{} defined for a round rim", metric.name());
        }
        assert_eq!((msg.open(), msg.refine()), (m.open, m.refine));
        assert_eq!(msg.status, m.status.bits());
        assert_eq!(msg.mode, MetricsModeCode::BilboCompatible.code());
        assert_eq!(
            [msg.n_in, msg.n_valid, msg.n_filtered, msg.n_rim],
            [m.n_in, m.n_valid, m.n_filtered, m.n_rim].map(|n| n as u32)
        );
        assert_eq!(msg.n_in, points.len() as u32);
    }
    assert_eq!(p.accepted(), 3);
    assert_eq!(p.rejected().total(), 0);
}

#[test]
fn undefined_metrics_are_nan_with_clear_bits() {
    let mut p = perception();
    let msg = p
        .process(&frame(1, &[[0.0, 1.0, 0.0], [0.1, 1.0, 0.0]]))
        .expect("too few points is a result, not a rejection");
    assert_eq!(msg.validity, 0);
    assert!(Metric::ALL.iter().all(|&m| msg.raw(m).is_nan()));
    assert_ne!(
        msg.status & bilbo_shm_types::MetricsStatus::TOO_FEW_POINTS.bits(),
        0
    );
    msg.validate().unwrap();
}

#[test]
fn robust_mode_is_reported_as_robust() {
    let cfg = MetricsConfig {
        mode: MetricsMode::Robust,
        ..MetricsConfig::default()
    };
    let mut p = Perception::new(bag_b(), cfg.clone()).unwrap();
    let points = round_rim(1.0);
    let msg = p.process(&frame(1, &points)).unwrap();
    assert_eq!(msg.mode, MetricsModeCode::Robust.code());
    let m = compute_metrics(&points, &bag_b(), &cfg).unwrap();
    assert_eq!(msg, to_wire(&m, 1, 1_000));
}

#[test]
fn bad_frames_are_rejected_with_their_reason_and_counted() {
    let mut p = perception();
    let good = round_rim(1.0);
    p.process(&frame(5, &good)).unwrap();

    let mut nan = good.clone();
    nan[3][1] = f64::NAN;
    match p.process(&frame(6, &nan)) {
        Err(Rejection::NonFinite {
            frame_number: 6,
            marker: 3,
            value,
        }) => assert!(value.is_nan()),
        other => panic!("{other:?}"),
    }
    let mut inf = good.clone();
    inf[0][2] = f64::NEG_INFINITY;
    assert!(matches!(
        p.process(&frame(6, &inf)),
        Err(Rejection::NonFinite { marker: 0, .. })
    ));

    let mut far = good.clone();
    far[7][0] = 1.0e4; // a mm value in a metre field
    assert!(matches!(
        p.process(&frame(6, &far)),
        Err(Rejection::AbsurdCoordinate {
            marker: 7,
            value: 1.0e4,
            ..
        })
    ));

    let mut too_many = frame(6, &good);
    too_many.count = MAX_MARKERS as u32 + 1;
    assert!(matches!(
        p.process(&too_many),
        Err(Rejection::TooManyMarkers { count, .. }) if count == MAX_MARKERS as u32 + 1
    ));

    let mut wrong_version = frame(6, &good);
    wrong_version.version += 1;
    assert!(matches!(
        p.process(&wrong_version),
        Err(Rejection::Malformed {
            frame_number: 6,
            ..
        })
    ));

    for n in [5, 4, 0] {
        assert_eq!(
            p.process(&frame(n, &good)),
            Err(Rejection::OutOfOrder {
                frame_number: n,
                last_accepted: 5
            })
        );
    }
    let counts = *p.rejected();
    assert_eq!(
        [
            counts.non_finite,
            counts.absurd_coordinate,
            counts.too_many_markers,
            counts.malformed,
            counts.out_of_order,
            counts.metrics,
            counts.invalid_metrics
        ],
        [2, 1, 1, 1, 3, 0, 0]
    );
    assert_eq!(counts.total(), 8);
    // Rejections do not advance the frame counter: 6 is still next in order.
    p.process(&frame(6, &good)).unwrap();
    assert_eq!(p.accepted(), 2);
}

#[test]
fn time_stamps_must_increase_like_frame_numbers() {
    let mut p = perception();
    let good = round_rim(1.0);
    let at =
        |n: u64, t_ns: u64| MarkerFrame::from_points(n, t_ns, MarkerSource::Sim, &good).unwrap();
    p.process(&at(1, 5_000)).unwrap();
    for t_ns in [5_000, 4_999, 0] {
        assert_eq!(
            p.process(&at(2, t_ns)),
            Err(Rejection::TimeNotIncreasing {
                frame_number: 2,
                t_ns,
                last_t_ns: 5_000
            })
        );
    }
    assert_eq!(p.rejected().time_not_increasing, 3);
    assert_eq!(p.rejected().total(), 3);
    p.process(&at(2, 5_001)).unwrap();
    assert_eq!(p.accepted(), 2);
}

#[test]
fn a_restarted_source_numbering_from_one_again_is_taken_but_a_replay_is_not() {
    let mut p = perception();
    let good = round_rim(1.0);
    let at =
        |n: u64, t_ns: u64| MarkerFrame::from_points(n, t_ns, MarkerSource::Sim, &good).unwrap();
    p.process(&at(1866, 20_000_000_000)).unwrap();
    // A replay of an older frame: its number and its time went back.
    assert_eq!(
        p.process(&at(725, 10_000_000_000)),
        Err(Rejection::OutOfOrder {
            frame_number: 725,
            last_accepted: 1866
        })
    );
    // The same number again, even later: a repeat, not a new source.
    assert!(matches!(
        p.process(&at(1866, 20_000_000_001)),
        Err(Rejection::OutOfOrder { .. })
    ));
    // The source was killed and restarted: frames from 1 again, time stamps later.
    p.process(&at(1, 21_000_000_000)).unwrap();
    p.process(&at(2, 21_008_333_333)).unwrap();
    assert!(matches!(
        p.process(&at(2, 21_016_666_666)),
        Err(Rejection::OutOfOrder { .. })
    ));
    assert_eq!(p.accepted(), 3);
    assert_eq!(p.rejected().out_of_order, 3);
}

#[test]
fn a_bad_bag_or_config_fails_at_construction() {
    let mut bag = bag_b();
    bag.area_max_cm2 = -1.0;
    assert!(Perception::new(bag, MetricsConfig::default()).is_err());
    let cfg = MetricsConfig {
        open_area_ratio: f64::NAN,
        ..MetricsConfig::default()
    };
    assert!(Perception::new(bag_b(), cfg).is_err());
}
