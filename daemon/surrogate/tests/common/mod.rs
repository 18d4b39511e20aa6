//! Helpers the surrogate's integration tests share: feeding gripper paths to a bag, and
//! measuring it through the real metric pipeline.
#![allow(dead_code, clippy::unwrap_used)]

use bilbo_metrics::{BagProfile, MetricsConfig, compute_metrics};
use bilbo_surrogate::SurrogateBag;

/// Both TCPs (world, m) at one instant.
pub type Grippers = ([f64; 3], [f64; 3]);

/// Feeds `path` (one sample every `dt` s) from time `t0`; returns the time of the last sample.
pub fn feed(bag: &mut SurrogateBag, t0: f64, path: &[Grippers], dt: f64) -> f64 {
    let mut t = t0;
    for (i, (l, r)) in path.iter().enumerate() {
        t = t0 + i as f64 * dt;
        bag.observe_grippers(t, *l, *r);
    }
    t
}

/// Holds the grippers still at `at` for `duration` s at 1 kHz after `t0`; returns the end time.
pub fn hold(bag: &mut SurrogateBag, t0: f64, at: Grippers, duration: f64) -> f64 {
    let n = (duration * 1000.0).round() as usize;
    let path = vec![at; n + 1];
    feed(bag, t0 + 1e-3, &path, 1e-3)
}

/// A rest-to-rest minimum-jerk straight move of both grippers from `from` to `to` in `duration`
/// s, sampled at 1 kHz (the first sample after `from`).
pub fn min_jerk(from: Grippers, to: Grippers, duration: f64) -> Vec<Grippers> {
    let n = (duration * 1000.0).round() as usize;
    let lerp = |a: [f64; 3], b: [f64; 3], s: f64| {
        [
            a[0] + s * (b[0] - a[0]),
            a[1] + s * (b[1] - a[1]),
            a[2] + s * (b[2] - a[2]),
        ]
    };
    (1..=n)
        .map(|i| {
            let u = i as f64 / n as f64;
            let s = 10.0 * u.powi(3) - 15.0 * u.powi(4) + 6.0 * u.powi(5);
            (lerp(from.0, to.0, s), lerp(from.1, to.1, s))
        })
        .collect()
}

/// Area ratio, volume ratio and elongation of the bag now: the median over `frames` frames at
/// 120 Hz from `t0` of the metrics of single frames (the BILBO-compatible pipeline measures one
/// frame); an undefined value counts as 0 (not open). Returns the time after the last frame.
pub fn measure(
    bag: &mut SurrogateBag,
    profile: &BagProfile,
    t0: f64,
    frames: usize,
) -> (f64, f64, f64, f64) {
    let cfg = MetricsConfig::default();
    let mut out = Vec::new();
    let (mut area, mut volume, mut elongation) = (Vec::new(), Vec::new(), Vec::new());
    let mut t = t0;
    for i in 0..frames {
        t = t0 + i as f64 / 120.0;
        bag.markers(t, &mut out);
        let m = compute_metrics(&out, profile, &cfg).unwrap();
        area.push(m.area_ratio.unwrap_or(0.0));
        volume.push(m.volume_ratio.unwrap_or(0.0));
        elongation.push(m.elongation.unwrap_or(0.0));
    }
    (
        median(&mut area),
        median(&mut volume),
        median(&mut elongation),
        t,
    )
}

pub fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}
