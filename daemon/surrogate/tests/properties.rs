//! Properties 1–5 of the surrogate bag (`docs/surrogate.md`, "Properties"), on gripper paths
//! made here: determinism for a seed, monotonicity in the fling's intensity, exact
//! reversibility of refinement, the rim's perimeter, and being driven by what the arms executed.
//! Property 6 (calibration) is in `calibration.rs`, on real plans.
#![allow(clippy::unwrap_used)]

mod common;

use bilbo_surrogate::rim::{RimEllipse, ramanujan_perimeter};
use bilbo_surrogate::{
    InitialState, Shape, SurrogateBag, SurrogateParams, default_params, gripper_distance_m,
};
use common::{Grippers, feed, hold, min_jerk};
use proptest::prelude::*;

/// Where the grippers hold bag A at rest: 0.34 m apart, 0.4 m above the bases' plane.
fn rest(distance: f64) -> Grippers {
    ([-0.5 * distance, 0.05, 0.4], [0.5 * distance, 0.05, 0.4])
}

/// A fling made here: both grippers up 0.5 m and forward 0.3 m and back, each way a
/// minimum-jerk move of `half_s` seconds (peak rim speed 1.875 · 0.583 m / half_s).
fn fling(from: Grippers, half_s: f64) -> Vec<Grippers> {
    let shift = |g: Grippers, dy: f64, dz: f64| {
        (
            [g.0[0], g.0[1] + dy, g.0[2] + dz],
            [g.1[0], g.1[1] + dy, g.1[2] + dz],
        )
    };
    let top = shift(from, 0.3, 0.5);
    let mut path = min_jerk(from, top, half_s);
    path.extend(min_jerk(top, from, half_s));
    path
}

/// Rests 1 s, flings, settles 1 s; returns the end time.
fn rest_fling_settle(bag: &mut SurrogateBag, t0: f64, path: &[Grippers]) -> f64 {
    let start = path[0];
    let t = hold(bag, t0, start, 1.0);
    let t = feed(bag, t + 1e-3, path, 1e-3);
    hold(bag, t, *path.last().unwrap(), 1.0)
}

fn quiet(mut p: SurrogateParams) -> SurrogateParams {
    p.markers.noise_m = 0.0;
    p.markers.occlusion = 0.0;
    p.markers.inside_occlusion_when_shut = 0.0;
    p.markers.outlier = 0.0;
    p
}

fn frame(bag: &mut SurrogateBag, t: f64) -> Vec<[f64; 3]> {
    let mut out = Vec::new();
    bag.markers(t, &mut out);
    out
}

// 1. Deterministic for a seed.

proptest! {
    #![proptest_config(ProptestConfig::with_cases(16))]

    #[test]
    fn the_same_seed_and_calls_give_the_same_bag_and_frames(seed in any::<u64>(), half in 0.15f64..0.6) {
        let params = default_params("A").unwrap();
        let path = fling(rest(0.34), half);
        let run = |seed: u64| {
            let mut bag = SurrogateBag::new(&params, InitialState::Hard, seed).unwrap();
            let before = frame(&mut bag, 0.0);
            let t = rest_fling_settle(&mut bag, 0.0, &path);
            let after = frame(&mut bag, t);
            (bag.state(), before, after)
        };
        let a = run(seed);
        let b = run(seed);
        prop_assert_eq!(&a, &b);
        // Another seed: another bag (initial variation, marker layout, noise).
        let c = run(seed ^ 0x5eed);
        prop_assert_ne!(&a.2, &c.2);
    }
}

#[test]
fn the_state_does_not_depend_on_how_many_frames_were_asked_for() {
    let params = default_params("A").unwrap();
    let path = fling(rest(0.34), 0.3);
    let mut watched = SurrogateBag::new(&params, InitialState::Hard, 7).unwrap();
    let mut unwatched = SurrogateBag::new(&params, InitialState::Hard, 7).unwrap();
    let mut t = 0.0;
    let mut out = Vec::new();
    for _ in 0..3 {
        // One bag is watched at 120 Hz the whole time, the other only fed.
        for (i, g) in path.iter().enumerate() {
            let ti = t + i as f64 * 1e-3;
            watched.observe_grippers(ti, g.0, g.1);
            unwatched.observe_grippers(ti, g.0, g.1);
            if i % 8 == 0 {
                watched.markers(ti, &mut out);
            }
        }
        let t0 = t + path.len() as f64 * 1e-3;
        t = hold(&mut watched, t0, path[0], 1.0);
        hold(&mut unwatched, t0, path[0], 1.0);
    }
    assert_eq!(watched.state(), unwatched.state());
    assert_eq!(watched.state().flings, 3);
}

// 2. Monotone in the fling's intensity.

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]

    /// Pathwise: with one seed (the same initial state, layout and log-normal factor), a faster
    /// execution of the same fling leaves the bag at least as open, extended and uncrumpled.
    #[test]
    fn a_faster_fling_never_leaves_the_bag_less_open(
        seed in any::<u64>(),
        slow in 0.2f64..1.2,
        speedup in 1.0f64..3.0,
        easy in any::<bool>(),
    ) {
        let params = default_params("B").unwrap();
        let initial = if easy { InitialState::Easy } else { InitialState::Hard };
        let after = |half: f64| {
            let mut bag = SurrogateBag::new(&params, initial, seed).unwrap();
            rest_fling_settle(&mut bag, 0.0, &fling(rest(0.34), half));
            bag.state()
        };
        let s = after(slow);
        let f = after(slow / speedup);
        prop_assert_eq!(s.flings, 1);
        prop_assert_eq!(f.flings, 1);
        let (si, fi) = (s.last_fling.unwrap().intensity, f.last_fling.unwrap().intensity);
        prop_assert!(fi >= si);
        prop_assert!(f.openness >= s.openness, "{} < {}", f.openness, s.openness);
        prop_assert!(f.extension >= s.extension);
        prop_assert!(f.crumple <= s.crumple);
    }
}

#[test]
fn in_expectation_more_intensity_opens_more() {
    let params = default_params("A").unwrap();
    let mean_openness = |half: f64| {
        let path = fling(rest(0.34), half);
        let total: f64 = (0..40)
            .map(|seed| {
                let mut bag = SurrogateBag::new(&params, InitialState::Hard, seed).unwrap();
                let t = rest_fling_settle(&mut bag, 0.0, &path);
                rest_fling_settle(&mut bag, t, &path);
                bag.state().openness
            })
            .sum();
        total / 40.0
    };
    let means: Vec<f64> = [1.2, 0.8, 0.5, 0.35, 0.25]
        .into_iter()
        .map(mean_openness)
        .collect();
    eprintln!("mean openness after two flings, slower to faster: {means:?}");
    assert!(means.windows(2).all(|w| w[1] > w[0]), "{means:?}");
    assert!(means[4] > 2.0 * means[0], "{means:?}");
}

// 3. Reversible refinement.

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]

    #[test]
    fn a_refinement_step_and_its_reverse_restore_the_bag_exactly(
        seed in any::<u64>(),
        d0 in 0.17f64..0.34,
        delta in prop_oneof![-0.05f64..-0.005, 0.005f64..0.05],
        fling_first in any::<bool>(),
    ) {
        let params = quiet(default_params("A").unwrap());
        let [lo, hi] = params.gripper_distance_range_m;
        let d1 = d0 + delta;
        prop_assume!(d1 > lo && d1 < hi);
        let mut bag = SurrogateBag::new(&params, InitialState::Hard, seed).unwrap();
        let mut t = 0.0;
        if fling_first {
            t = rest_fling_settle(&mut bag, t, &fling(rest(d0), 0.3));
        } else {
            t = hold(&mut bag, t, rest(d0), 1.0);
        }
        let before = bag.state();
        let frame_before = frame(&mut bag, t);
        // The paper's refinement: each gripper moves delta/2 along x, slowly, and back.
        t = feed(&mut bag, t + 1e-3, &min_jerk(rest(d0), rest(d1), 2.0), 1e-3);
        t = hold(&mut bag, t, rest(d1), 1.0);
        let moved = bag.state();
        prop_assert!((moved.gripper_distance_m.unwrap() - d1).abs() < 1e-12);
        t = feed(&mut bag, t + 1e-3, &min_jerk(rest(d1), rest(d0), 2.0), 1e-3);
        t = hold(&mut bag, t, rest(d0), 1.0);
        let after = bag.state();
        prop_assert_eq!(after.crumple, before.crumple);
        prop_assert_eq!(after.openness, before.openness);
        prop_assert_eq!(after.extension, before.extension);
        // A symmetric refinement move leaves the rim's centre still: not even a motion.
        prop_assert_eq!(after.flings, before.flings);
        prop_assert!((after.gripper_distance_m.unwrap() - d0).abs() < 1e-12);
        // The noise-free markers are where they were (to rounding of the gripper positions).
        let frame_after = frame(&mut bag, t);
        prop_assert_eq!(frame_before.len(), frame_after.len());
        for (p, q) in frame_before.iter().zip(&frame_after) {
            for k in 0..3 {
                prop_assert!((p[k] - q[k]).abs() < 1e-12, "{:?} vs {:?}", p, q);
            }
        }
    }
}

#[test]
fn narrowing_the_grippers_rounds_the_opening_and_widening_flattens_it() {
    let params = default_params("A").unwrap();
    let p = params.perimeter_m();
    let mut last = f64::INFINITY;
    for i in 0..=20 {
        let d = 0.16 + 0.01 * i as f64;
        let e = RimEllipse::new(d, p, 0.9, params.shut_gap_m).elongation();
        assert!(e < last, "d {d}: {e} !< {last}");
        last = e;
    }
}

// 4. Rim perimeter conserved for every d.

proptest! {
    #[test]
    fn the_rim_keeps_its_perimeter_for_every_gripper_distance(
        bag in prop::sample::select(vec!["A", "B", "C", "D", "E"]),
        fraction in 0.0f64..=1.0,
    ) {
        let params = default_params(bag).unwrap();
        let [lo, hi] = params.gripper_distance_range_m;
        let d = lo + fraction * (hi - lo);
        let rim = RimEllipse::new(d, params.perimeter_m(), 1.0, params.shut_gap_m);
        let perimeter = ramanujan_perimeter(rim.a, rim.b);
        prop_assert!((perimeter - params.perimeter_m()).abs() < 1e-12 * params.perimeter_m());
        prop_assert!((rim.a - 0.5 * d).abs() < 1e-15);
    }
}

/// Independent of Ramanujan's formula: a dense ring of rim markers of a fully open rim is a
/// polygon whose length is the rim's perimeter (within the formula's and the polygon's error).
#[test]
fn dense_rim_markers_of_an_open_rim_measure_the_perimeter() {
    for name in ["A", "E"] {
        let mut params = quiet(default_params(name).unwrap());
        params.markers.rim = 720;
        params.markers.angle_jitter = 0.0;
        let open = Shape {
            crumple: 0.0,
            openness: 1.0,
            extension: 1.0,
        };
        let [lo, hi] = params.gripper_distance_range_m;
        for d in [lo, 0.5 * (lo + hi), hi] {
            let mut bag = SurrogateBag::with_shape(&params, open, 1).unwrap();
            let (l, r) = rest(d);
            bag.observe_grippers(0.0, l, r);
            let markers = frame(&mut bag, 0.0);
            let ring = &markers[..720];
            let length: f64 = (0..720)
                .map(|i| {
                    let (p, q) = (ring[i], ring[(i + 1) % 720]);
                    ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2)).sqrt()
                })
                .sum();
            let rel = (length - params.perimeter_m()).abs() / params.perimeter_m();
            assert!(
                rel < 5e-3,
                "bag {name} d {d}: ring {length} vs P {}",
                params.perimeter_m()
            );
        }
    }
}

// 5. Driven by what the arms executed.

#[test]
fn an_arm_that_stops_or_a_slower_execution_shows_in_the_outcome() {
    let params = default_params("A").unwrap();
    let path = fling(rest(0.34), 0.3);
    let outcome = |path: &[Grippers]| {
        let mut bag = SurrogateBag::new(&params, InitialState::Hard, 11).unwrap();
        rest_fling_settle(&mut bag, 0.0, path);
        bag.state()
    };
    let full = outcome(&path);
    // The right arm stopped (faulted) at the start: it holds its position, the left one flings.
    let right_stopped: Vec<Grippers> = path.iter().map(|g| (g.0, path[0].1)).collect();
    let one_arm = outcome(&right_stopped);
    // Both arms stopped an eighth of the way into the fling (a fault), then held.
    let cut = path.len() / 8;
    let mut stopped: Vec<Grippers> = path[..cut].to_vec();
    stopped.extend(std::iter::repeat_n(path[cut - 1], 2000));
    let truncated = outcome(&stopped);
    // The same path 2x slower (as a tau-scaled plan would run it).
    let slow_path: Vec<Grippers> = fling(rest(0.34), 0.6);
    let slowed = outcome(&slow_path);
    let s = |st: &bilbo_surrogate::BagState| st.last_fling.map_or(0.0, |f| f.intensity);
    eprintln!(
        "intensity: full {:.3}, one arm stopped {:.3}, stopped at 1/8 {:.3}, 2x slower {:.3}",
        s(&full),
        s(&one_arm),
        s(&truncated),
        s(&slowed)
    );
    for (name, st) in [
        ("one arm stopped", one_arm),
        ("stopped early", truncated),
        ("2x slower", slowed),
    ] {
        assert!(
            s(&st) < 0.5 * s(&full),
            "{name}: {} vs {}",
            s(&st),
            s(&full)
        );
        assert!(st.openness < full.openness, "{name}");
    }
    // Half the rim's speed with one arm still: a quarter of the intensity (same factor).
    let ratio = one_arm.last_fling.unwrap().raw_intensity / full.last_fling.unwrap().raw_intensity;
    assert!((ratio - 0.25).abs() < 0.01, "{ratio}");
    // The gripper distance is the executed one: with one arm still, the rim is where it is.
    assert!((one_arm.gripper_distance_m.unwrap() - 0.34).abs() < 1e-12);
}

#[test]
fn grippers_that_do_not_move_do_not_change_the_bag() {
    let params = default_params("A").unwrap();
    let mut bag = SurrogateBag::new(&params, InitialState::Hard, 3).unwrap();
    let before = bag.state();
    let t = hold(&mut bag, 0.0, rest(0.3), 10.0);
    let after = bag.state();
    assert_eq!(after.flings, 0);
    assert_eq!(after.quasi_static_motions, 0);
    assert_eq!(
        (after.crumple, after.openness, after.extension),
        (before.crumple, before.openness, before.extension)
    );
    assert!((after.gripper_distance_m.unwrap() - 0.3).abs() < 1e-12);
    assert!(t > 9.9);
    let (l, r) = rest(0.3);
    assert!((gripper_distance_m(l, r) - 0.3).abs() < 1e-12);
}

#[test]
fn a_quasi_static_move_changes_only_the_gripper_distance() {
    let params = default_params("A").unwrap();
    let mut bag = SurrogateBag::new(&params, InitialState::Easy, 5).unwrap();
    let before = bag.state();
    let t = hold(&mut bag, 0.0, rest(0.3), 0.5);
    // Only the right gripper moves in by 5 cm: the rim's centre moves 2.5 cm, slowly.
    let (l, r) = rest(0.3);
    let to = (l, [r[0] - 0.05, r[1], r[2]]);
    let t = feed(&mut bag, t + 1e-3, &min_jerk((l, r), to, 1.0), 1e-3);
    hold(&mut bag, t, to, 1.0);
    let after = bag.state();
    assert_eq!(after.quasi_static_motions, 1);
    assert_eq!(after.flings, 0);
    assert_eq!(after.openness, before.openness);
    assert!((after.gripper_distance_m.unwrap() - 0.25).abs() < 1e-12);
}

#[test]
fn a_gripper_distance_beyond_the_range_is_flagged_and_the_rim_saturates() {
    let params = quiet(default_params("A").unwrap());
    let [_, hi] = params.gripper_distance_range_m;
    let open = Shape {
        crumple: 0.0,
        openness: 0.7,
        extension: 1.0,
    };
    let mut at_max = SurrogateBag::with_shape(&params, open, 2).unwrap();
    let mut beyond = SurrogateBag::with_shape(&params, open, 2).unwrap();
    let (l, r) = rest(hi);
    at_max.observe_grippers(0.0, l, r);
    let (l, r) = rest(hi + 0.05);
    beyond.observe_grippers(0.0, l, r);
    assert!(!at_max.state().gripper_distance_out_of_range);
    assert!(beyond.state().gripper_distance_out_of_range);
    assert_eq!(
        beyond.geometry().unwrap().rim,
        at_max.geometry().unwrap().rim
    );
    assert!(
        frame(&mut beyond, 0.0)
            .iter()
            .flatten()
            .all(|v| v.is_finite())
    );
}

#[test]
fn non_finite_observations_are_counted_and_ignored() {
    let params = default_params("A").unwrap();
    let mut bag = SurrogateBag::new(&params, InitialState::Hard, 1).unwrap();
    let (l, r) = rest(0.3);
    bag.observe_grippers(0.0, l, r);
    bag.observe_grippers(0.001, [f64::NAN, 0.0, 0.4], r);
    bag.observe_grippers(f64::INFINITY, l, r);
    let st = bag.state();
    assert_eq!(st.ignored_observations, 2);
    assert!((st.gripper_distance_m.unwrap() - 0.3).abs() < 1e-12);
    assert!(!st.moving);
}
