//! Per-call cost of the kinematics: FK, Jacobian, analytical IK (all solutions and
//! case-consistent), damped least squares, and path IK per sample.
//!
//! Targets (the issue): FK < 1 µs, IK < 10 µs.
//! Run: `CARGO_TARGET_DIR=/work/target-kinematics cargo bench -p bilbo-kinematics -- --quick`

use std::hint::black_box;

use bilbo_kinematics::analytic_ik::{solve, solve_case_consistent};
use bilbo_kinematics::dls_ik::{DlsConfig, solve_dls};
use bilbo_kinematics::forward::{flange_pose_matrix, link_frames, tcp_pose};
use bilbo_kinematics::jacobian::jacobian;
use bilbo_kinematics::path_ik::{PathIkConfig, solve_path};
use bilbo_kinematics::{DOF, JointLimits, Tool};
use criterion::{Criterion, criterion_group, criterion_main};

/// A spread of configurations inside the FER limits (fixed, so runs compare).
fn configurations() -> Vec<[f64; DOF]> {
    let limits = JointLimits::FER;
    let mut state: u64 = 7;
    let mut uniform = move || {
        state = state
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    (0..64)
        .map(|_| {
            std::array::from_fn(|j| {
                limits.q_min[j] + (0.05 + 0.9 * uniform()) * (limits.q_max[j] - limits.q_min[j])
            })
        })
        .collect()
}

fn forward(c: &mut Criterion) {
    let tool = Tool::franka_hand();
    let qs = configurations();
    let mut i = 0;
    c.bench_function("fk_tcp_pose (Isometry3)", |b| {
        b.iter(|| {
            i = (i + 1) % qs.len();
            black_box(tcp_pose(black_box(&qs[i]), &tool))
        })
    });
    c.bench_function("fk_flange_pose_matrix", |b| {
        b.iter(|| {
            i = (i + 1) % qs.len();
            black_box(flange_pose_matrix(black_box(&qs[i])))
        })
    });
    c.bench_function("fk_link_frames", |b| {
        b.iter(|| {
            i = (i + 1) % qs.len();
            black_box(link_frames(black_box(&qs[i])))
        })
    });
    c.bench_function("jacobian", |b| {
        b.iter(|| {
            i = (i + 1) % qs.len();
            black_box(jacobian(black_box(&qs[i]), &tool))
        })
    });
}

fn inverse(c: &mut Criterion) {
    let tool = Tool::franka_hand();
    let limits = JointLimits::FER;
    let qs = configurations();
    let poses: Vec<_> = qs.iter().map(|q| tcp_pose(q, &tool)).collect();
    let mut i = 0;
    c.bench_function("ik_all_solutions", |b| {
        b.iter(|| {
            i = (i + 1) % qs.len();
            black_box(solve(
                black_box(&poses[i]),
                qs[i][6],
                &tool,
                &limits,
                &qs[i],
            ))
        })
    });
    c.bench_function("ik_case_consistent", |b| {
        b.iter(|| {
            i = (i + 1) % qs.len();
            black_box(solve_case_consistent(
                black_box(&poses[i]),
                qs[i][6],
                &tool,
                &limits,
                &qs[i],
            ))
        })
    });
    // DLS from a seed 0.05 rad away on every joint (a path-sample-sized problem).
    let seeds: Vec<[f64; DOF]> = qs
        .iter()
        .map(|q| limits.clamp(&std::array::from_fn(|j| q[j] + 0.05)))
        .collect();
    c.bench_function("dls_from_0.05rad_seed", |b| {
        b.iter(|| {
            i = (i + 1) % qs.len();
            let config = DlsConfig::with_rest(seeds[i]);
            black_box(solve_dls(
                black_box(&poses[i]),
                &seeds[i],
                &tool,
                &limits,
                &config,
            ))
        })
    });
}

fn path(c: &mut Criterion) {
    // A 1 s straight-line TCP move at 120 Hz (20 cm), the per-sample cost is this / 120.
    let tool = Tool::franka_hand();
    let q0 = [0.0, -0.3, 0.0, -2.2, 0.0, 2.0, 0.8];
    let start = tcp_pose(&q0, &tool);
    let poses: Vec<_> = (1..=120)
        .map(|k| {
            let mut p = start;
            p.translation.x += 0.2 * k as f64 / 120.0;
            p
        })
        .collect();
    let config = PathIkConfig::new(0.03, q0);
    c.bench_function("path_ik_120_samples", |b| {
        b.iter(|| {
            black_box(solve_path(
                black_box(&poses),
                &q0,
                &tool,
                &JointLimits::FER,
                &config,
            ))
        })
    });
}

criterion_group!(benches, forward, inverse, path);
criterion_main!(benches);
