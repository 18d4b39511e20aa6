//! Survey of the path IK on random smooth paths: how many it solves, how many it rejects.
//!
//! The path IK resolves the redundancy locally, sample by sample, so on some paths it drifts
//! into a singularity or a limit that the source path (another redundancy resolution) avoided,
//! and then reports a `BranchJump` for that sample. This measures how often, on the same kind
//! of paths the property tests draw: FK of `q0 + a·(sin(2πft + φ) − sin φ)` per joint,
//! amplitudes up to 0.3 rad, 0.1–1 Hz, 2 s at 120 Hz, the source kept `margin` inside the
//! limits and its smallest Jacobian singular value at least 0.05.
//!
//! Run: `cargo run --release -p bilbo-kinematics --example path_ik_survey -- [seed] [margin] [paths]`

use bilbo_kinematics::forward::tcp_pose;
use bilbo_kinematics::jacobian::jacobian;
use bilbo_kinematics::path_ik::{PathIkConfig, solve_path};
use bilbo_kinematics::{DOF, JointLimits, Tool};
use std::f64::consts::TAU;

fn main() {
    let mut args = std::env::args().skip(1);
    let mut state: u64 = args.next().and_then(|s| s.parse().ok()).unwrap_or(1);
    let margin: f64 = args.next().and_then(|s| s.parse().ok()).unwrap_or(0.5);
    let paths: usize = args.next().and_then(|s| s.parse().ok()).unwrap_or(1000);
    let mut uniform = move || {
        state = state
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    let tool = Tool::franka_hand();
    let (mut solved, mut rejected, mut skipped, mut samples) = (0, 0, 0, 0usize);
    let started = std::time::Instant::now();
    for case in 0..paths {
        let limits = if case % 2 == 0 {
            JointLimits::FER
        } else {
            JointLimits::FR3
        };
        let a: [f64; DOF] = std::array::from_fn(|_| 0.3 * uniform());
        let f: [f64; DOF] = std::array::from_fn(|_| 0.1 + 0.9 * uniform());
        let ph: [f64; DOF] = std::array::from_fn(|_| TAU * uniform());
        let c: [f64; DOF] = std::array::from_fn(|j| {
            let lo = limits.q_min[j] + margin + 2.0 * a[j];
            let hi = limits.q_max[j] - margin - 2.0 * a[j];
            lo + uniform() * (hi - lo).max(0.0)
        });
        let source: Vec<[f64; DOF]> = (0..=240)
            .map(|k| {
                let t = k as f64 / 120.0;
                std::array::from_fn(|j| {
                    c[j] + a[j] * ((TAU * f[j] * t + ph[j]).sin() - ph[j].sin())
                })
            })
            .collect();
        let sigma = source
            .iter()
            .map(|q| jacobian(q, &tool).singular_values().min())
            .fold(f64::INFINITY, f64::min);
        if sigma < 0.05 {
            skipped += 1;
            continue;
        }
        let poses: Vec<_> = source[1..].iter().map(|q| tcp_pose(q, &tool)).collect();
        samples += poses.len();
        let config = PathIkConfig::new(0.03, source[0]);
        match solve_path(&poses, &source[0], &tool, &limits, &config) {
            Ok(_) => solved += 1,
            Err(e) => {
                rejected += 1;
                println!("path {case}: {e}");
            }
        }
    }
    let elapsed = started.elapsed();
    println!(
        "margin {margin} rad: solved {solved}, rejected {rejected}, skipped (source near a singularity) {skipped}; {:.1} µs per sample",
        elapsed.as_secs_f64() * 1e6 / samples.max(1) as f64
    );
}
