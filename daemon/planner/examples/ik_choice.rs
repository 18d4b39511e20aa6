//! The two path-IK choices on the default synthetic fling (`bilboctl demo`'s): the
//! sample-by-sample continuation (`ik.local_first`) against the whole-path choice, at one or
//! more q7 grid sizes. Prints per arm the fastest speed of each joint, the time integral of the
//! squared joint speed (what the whole-path choice minimises) and the time integral of the
//! squared speed beyond the robot's limits, then the peak TCP speed of the Opt-DMP and TC-DMP
//! plans made from it. This is the measurement behind `docs/planner.md`'s reason for the
//! default.
//!
//! ```sh
//! cargo run --release -p bilbo-motion-planning --example ik_choice -- [Q7_GRID ...]
//! ```
#![allow(clippy::unwrap_used)]

use std::time::Instant;

use bilbo_config::{BilboConfig, Method};
use bilbo_demonstration::{SyntheticFling, synthetic_fling};
use bilbo_kinematics::Tool;
use bilbo_kinematics::forward::tcp_pose;
use bilbo_trajectory::{JointDemo, Joints};

/// Fastest speed per joint, `∫|q̇|² dt`, and `∫ Σ_j (|q̇_j|/v_j − 1)₊² dt`.
fn joint_speeds(demo: &JointDemo, limits: &Joints) -> (Joints, f64, f64) {
    let dt = 1.0 / demo.rate_hz;
    let (mut peak, mut motion, mut over) = ([0.0; 7], 0.0, 0.0);
    for w in demo.positions.windows(2) {
        for j in 0..7 {
            let v = (w[1][j] - w[0][j]).abs() / dt;
            peak[j] = f64::max(peak[j], v);
            motion += v * v * dt;
            over += (v / limits[j] - 1.0).max(0.0).powi(2) * dt;
        }
    }
    (peak, motion, over)
}

fn tcp_peak_speed(positions: &[Joints], dt: f64) -> f64 {
    let tool = Tool::franka_hand();
    positions
        .windows(2)
        .map(|w| {
            let a = tcp_pose(&w[0], &tool).translation.vector;
            let b = tcp_pose(&w[1], &tool).translation.vector;
            (b - a).norm() / dt
        })
        .fold(0.0, f64::max)
}

fn report(label: &str, config: &BilboConfig) {
    let recording = synthetic_fling(&SyntheticFling::default()).unwrap();
    let demos = bilbo_motion_planning::from_recording::joint_demos_from_recording(
        &recording,
        config,
        Instant::now(),
    )
    .unwrap();
    let limits = config.planner_envelopes().0.dq_max;
    println!("{label}: DLS samples {:?}", demos.summary.ik_dls_samples);
    for (arm, demo) in [("left", &demos.left), ("right", &demos.right)] {
        let (peak, motion, over) = joint_speeds(demo, &limits);
        let peak: Vec<String> = peak.iter().map(|v| format!("{v:.2}")).collect();
        println!(
            "  {arm}: peak joint speed [{}] rad/s, ∫|q̇|² {motion:.1}, ∫ over-limit² {over:.2}",
            peak.join(", ")
        );
    }
    for method in [Method::Opt, Method::Tc] {
        let (l, r) =
            bilbo_motion_planning::plan_bimanual(&demos.left, &demos.right, method, config)
                .unwrap();
        println!(
            "  {}: {:.2} s, TCP peak speed left {:.2} right {:.2} m/s",
            method.name(),
            l.report.duration_s,
            tcp_peak_speed(&l.trajectory.positions, 1e-3),
            tcp_peak_speed(&r.trajectory.positions, 1e-3)
        );
    }
}

fn main() {
    let grids: Vec<usize> = std::env::args()
        .skip(1)
        .map(|a| a.parse().expect("q7 grid sizes are whole numbers"))
        .collect();
    let mut config = bilbo_config::defaults().unwrap();
    config.ik.local_first = true;
    report("sample by sample (ik.local_first = true)", &config);
    config.ik.local_first = false;
    for grid in if grids.is_empty() { vec![72] } else { grids } {
        config.ik.q7_grid = grid;
        report(&format!("whole path, q7_grid = {grid}"), &config);
    }
}
