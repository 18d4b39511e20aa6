//! The surrogate's marker frames through the real metric pipeline (`bilbo_metrics`, its default
//! BILBO-compatible mode): area and volume ratios rise with openness, the elongation follows the
//! gripper distance as the rim's ellipse says, frames are always finite, and bad parameters are
//! clear errors.
#![allow(clippy::unwrap_used)]

mod common;

use bilbo_metrics::{BagProfile, MetricsConfig, StatusFlags, compute_metrics};
use bilbo_surrogate::rim::RimEllipse;
use bilbo_surrogate::{
    InitialState, Shape, SurrogateBag, SurrogateError, SurrogateParams, default_params,
};
use common::median;
use proptest::prelude::*;

fn grippers(d: f64) -> ([f64; 3], [f64; 3]) {
    ([-0.5 * d, 0.05, 0.4], [0.5 * d, 0.05, 0.4])
}

/// Median area ratio, volume ratio and elongation over `n` frames of a bag in `shape` held at
/// gripper distance `d`.
fn metrics_of(params: &SurrogateParams, shape: Shape, d: f64, seed: u64, n: usize) -> [f64; 3] {
    let profile = BagProfile::builtin(&params.bag).unwrap();
    let mut bag = SurrogateBag::with_shape(params, shape, seed).unwrap();
    let (l, r) = grippers(d);
    bag.observe_grippers(0.0, l, r);
    let mut out = Vec::new();
    let mut cols = [Vec::new(), Vec::new(), Vec::new()];
    for i in 0..n {
        bag.markers(i as f64 / 120.0, &mut out);
        let m = compute_metrics(&out, profile, &MetricsConfig::default()).unwrap();
        cols[0].push(m.area_ratio.unwrap_or(0.0));
        cols[1].push(m.volume_ratio.unwrap_or(0.0));
        cols[2].push(m.elongation.unwrap_or(f64::NAN));
    }
    cols.map(|mut c| median(&mut c))
}

fn shape(openness: f64) -> Shape {
    Shape {
        crumple: 0.0,
        openness,
        extension: 1.0,
    }
}

#[test]
fn area_and_volume_ratios_rise_with_openness() {
    for bag in ["A", "B", "C", "D", "E"] {
        let params = default_params(bag).unwrap();
        let d = 0.85 * params.gripper_distance_range_m[1];
        let rows: Vec<[f64; 3]> = (0..=10)
            .map(|i| metrics_of(&params, shape(0.1 * i as f64), d, 4, 9))
            .collect();
        eprintln!(
            "bag {bag} at d = {d:.3} m, openness 0..1: area {:?}, volume {:?}",
            rows.iter()
                .map(|r| (r[0] * 100.0).round() / 100.0)
                .collect::<Vec<_>>(),
            rows.iter()
                .map(|r| (r[1] * 100.0).round() / 100.0)
                .collect::<Vec<_>>()
        );
        for w in rows.windows(2) {
            assert!(w[1][0] > w[0][0], "bag {bag}: area {:?}", rows);
            assert!(w[1][1] > w[0][1], "bag {bag}: volume {:?}", rows);
        }
        // A shut rim is far from open; a fully open, extended bag passes both targets.
        assert!(
            rows[0][0] < 0.3 && rows[0][1] < 0.3,
            "bag {bag}: {:?}",
            rows[0]
        );
        assert!(
            rows[10][0] > 0.6 && rows[10][1] > 0.7,
            "bag {bag}: {:?}",
            rows[10]
        );
    }
}

#[test]
fn a_crumpled_or_short_bag_has_less_volume() {
    let params = default_params("A").unwrap();
    let d = 0.3;
    let hanging = metrics_of(&params, shape(0.8), d, 1, 9)[1];
    let crumpled = metrics_of(
        &params,
        Shape {
            crumple: 0.9,
            ..shape(0.8)
        },
        d,
        1,
        9,
    )[1];
    let short = metrics_of(
        &params,
        Shape {
            extension: 0.3,
            ..shape(0.8)
        },
        d,
        1,
        9,
    )[1];
    assert!(
        crumpled < 0.8 * hanging && short < 0.6 * hanging,
        "{hanging} {crumpled} {short}"
    );
}

#[test]
fn the_elongation_follows_the_gripper_distance() {
    let params = default_params("A").unwrap();
    let [lo, hi] = params.gripper_distance_range_m;
    let circle = params.perimeter_m() / std::f64::consts::PI;
    let mut last = f64::INFINITY;
    for i in 0..=10 {
        let d = lo + (hi - lo) * i as f64 / 10.0;
        let e = metrics_of(&params, shape(1.0), d, 9, 9)[2];
        let model = RimEllipse::new(d, params.perimeter_m(), 1.0, params.shut_gap_m).elongation();
        eprintln!("d {d:.3} m: E measured {e:.3}, b_eff/a {model:.3}");
        // Narrowing raises E, widening lowers it.
        assert!(e < last, "d {d}: {e} !< {last}");
        last = e;
        // What the metrics measure is the ellipse's axis ratio (PCA of the hull vertices).
        assert!(
            (e - model).abs() < 0.08 * model.max(1.0),
            "d {d}: {e} vs {model}"
        );
        // E < 1 (long along the robots' x-axis) wider than the circle, E > 1 narrower.
        if d > circle + 0.02 {
            assert!(e < 1.0, "d {d}: {e}");
        }
        if d < circle - 0.02 {
            assert!(e > 1.0, "d {d}: {e}");
        }
    }
    // Openness squashes the rim across: E scales with it.
    let half = metrics_of(&params, shape(0.5), 0.3, 9, 9)[2];
    let full = metrics_of(&params, shape(1.0), 0.3, 9, 9)[2];
    assert!((half / full - 0.5).abs() < 0.05, "{half} vs {full}");
}

#[test]
fn the_initial_states_are_not_open_and_the_easy_one_hangs_deeper() {
    let params = default_params("A").unwrap();
    let profile = BagProfile::builtin("A").unwrap();
    let mut volumes = Vec::new();
    for initial in [InitialState::Easy, InitialState::Hard] {
        for seed in 0..10 {
            let mut bag = SurrogateBag::new(&params, initial, seed).unwrap();
            let (l, r) = grippers(0.34);
            bag.observe_grippers(0.0, l, r);
            let mut out = Vec::new();
            bag.markers(0.0, &mut out);
            let m = compute_metrics(&out, profile, &MetricsConfig::default()).unwrap();
            assert_eq!(m.open, Some(false), "{initial:?} seed {seed}: {m:?}");
            volumes.push((initial, m.volume_l.unwrap()));
        }
    }
    let mean = |s: InitialState| {
        let v: Vec<f64> = volumes.iter().filter(|x| x.0 == s).map(|x| x.1).collect();
        v.iter().sum::<f64>() / v.len() as f64
    };
    assert!(mean(InitialState::Easy) > mean(InitialState::Hard));
}

#[test]
fn frames_go_through_the_pipeline_like_mocap_frames() {
    // Rim split, box filter and duplicates behave: the outlier (when drawn) is removed by the
    // box filter, and the rim points are the rim and inside-rim markers.
    let params = default_params("C").unwrap();
    let profile = BagProfile::builtin("C").unwrap();
    let mut bag = SurrogateBag::with_shape(&params, shape(0.9), 21).unwrap();
    let (l, r) = grippers(0.35);
    bag.observe_grippers(0.0, l, r);
    let mut out = Vec::new();
    let mut outliers = 0;
    for i in 0..600 {
        let n = bag.markers(i as f64 / 120.0, &mut out);
        let m = compute_metrics(&out, profile, &MetricsConfig::default()).unwrap();
        assert_eq!(m.n_in, n);
        outliers += m.n_box_outliers;
        assert!(m.n_rim <= params.markers.rim + params.markers.inside_rim);
        assert!(m.n_rim + params.markers.bottom >= m.n_filtered);
        assert!(!m.status.contains(StatusFlags::NON_FINITE_DROPPED));
    }
    // 2 % of 600 frames carry an outlier; every one is caught by the box filter.
    assert!((3..=30).contains(&outliers), "{outliers}");
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn frames_never_contain_nan(
        seed in any::<u64>(),
        bag in prop::sample::select(vec!["A", "B", "C", "D", "E"]),
        c in 0.0f64..=1.0, o in 0.0f64..=1.0, e in 0.0f64..=1.0,
        left in prop::array::uniform3(-2.0f64..2.0),
        right in prop::array::uniform3(-2.0f64..2.0),
        coincide in any::<bool>(),
    ) {
        let params = default_params(bag).unwrap();
        let mut b = SurrogateBag::with_shape(
            &params,
            Shape { crumple: c, openness: o, extension: e },
            seed,
        ).unwrap();
        let right = if coincide { left } else { right };
        b.observe_grippers(0.0, left, right);
        let mut out = Vec::new();
        for i in 0..5 {
            let n = b.markers(i as f64 * 0.01, &mut out);
            prop_assert_eq!(n, out.len());
            prop_assert!(n >= 1);
            prop_assert!(out.iter().flatten().all(|v| v.is_finite()), "{:?}", out);
        }
    }
}

#[test]
fn no_frame_before_the_grippers_were_seen() {
    let params = default_params("A").unwrap();
    let mut bag = SurrogateBag::new(&params, InitialState::Hard, 0).unwrap();
    let mut out = vec![[1.0; 3]];
    assert_eq!(bag.markers(0.0, &mut out), 0);
    assert!(out.is_empty());
    assert_eq!(bag.state().gripper_distance_m, None);
}

// Bad parameters.

fn field_of(e: SurrogateError) -> &'static str {
    match e {
        SurrogateError::InvalidParam { field, .. } => field,
    }
}

#[test]
fn bad_params_are_clear_errors_naming_the_field() {
    let good = default_params("A").unwrap();
    type Spoil = Box<dyn Fn(&mut SurrogateParams)>;
    let cases: Vec<(&str, Spoil)> = vec![
        ("width_m", Box::new(|p| p.width_m = f64::NAN)),
        ("depth_m", Box::new(|p| p.depth_m = -0.1)),
        ("stiffness.open", Box::new(|p| p.stiffness.open = 0.0)),
        ("rim_rigidity", Box::new(|p| p.rim_rigidity = 1.5)),
        ("collapse", Box::new(|p| p.collapse = -0.1)),
        (
            "intensity.log_sigma",
            Box::new(|p| p.intensity.log_sigma = f64::INFINITY),
        ),
        (
            "intensity.reference_speed_m_s",
            Box::new(|p| p.intensity.reference_speed_m_s = 0.0),
        ),
        (
            "motion.stop_speed_m_s",
            Box::new(|p| p.motion.stop_speed_m_s = 1.0),
        ),
        (
            "motion.fling_min_speed_m_s",
            Box::new(|p| p.motion.fling_min_speed_m_s = 0.001),
        ),
        (
            "gripper_distance_range_m",
            Box::new(|p| p.gripper_distance_range_m = [0.3, 0.2]),
        ),
        // Wider than a rim of perimeter 2w can be held: it would be torn.
        (
            "gripper_distance_range_m",
            Box::new(|p| p.gripper_distance_range_m = [0.1, 0.5]),
        ),
        ("markers.rim", Box::new(|p| p.markers.rim = 2)),
        ("markers.occlusion", Box::new(|p| p.markers.occlusion = 2.0)),
        (
            "markers.inside_inset_m",
            Box::new(|p| p.markers.inside_inset_m = [0.03, 0.01]),
        ),
        ("shut_gap_m", Box::new(|p| p.shut_gap_m = 0.2)),
        ("bag", Box::new(|p| p.bag = " ".into())),
    ];
    for (field, spoil) in cases {
        let mut p = good.clone();
        spoil(&mut p);
        let err = SurrogateBag::new(&p, InitialState::Hard, 0).unwrap_err();
        let text = err.to_string();
        assert!(
            text.contains(field) && text.contains("\"A\"") || field == "bag",
            "{text}"
        );
        assert_eq!(field_of(err), field);
    }
    let bad_state = Shape {
        crumple: 0.5,
        openness: f64::NAN,
        extension: 0.5,
    };
    let err = SurrogateBag::with_shape(&good, bad_state, 0).unwrap_err();
    assert_eq!(field_of(err), "openness");
}

#[test]
fn params_are_a_config_table_that_rejects_unknown_keys() {
    let p = default_params("D").unwrap();
    let text = toml::to_string(&p).unwrap();
    let back: SurrogateParams = toml::from_str(&text).unwrap();
    assert_eq!(back, p);
    let typo = text.replace("depth_m", "deepth_m");
    let err = toml::from_str::<SurrogateParams>(&typo).unwrap_err();
    assert!(err.to_string().contains("deepth_m"), "{err}");
}
