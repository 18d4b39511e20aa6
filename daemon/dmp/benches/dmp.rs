//! Criterion benchmarks of trajectory generation (run: `cargo bench -p bilbo-dmp`).
#![allow(clippy::unwrap_used)]

use std::hint::black_box;

use bilbo_config::ConstraintStrategy;
use criterion::{Criterion, criterion_group, criterion_main};

#[path = "workloads.rs"]
mod workloads;

fn benches(c: &mut Criterion) {
    let Some(i) = workloads::inputs() else {
        return;
    };
    let exec = workloads::opt_execution(&i);
    let points = workloads::opt_points400(&i, ConstraintStrategy::Lazy);
    let mut g = c.benchmark_group("opt_dmp");
    g.sample_size(10);
    g.bench_function("fit_one_arm", |b| {
        b.iter(|| bilbo_dmp::OptDmp::fit(black_box(&i.left), &exec).unwrap())
    });
    g.bench_function("fit_solve_one_arm_execution_grid", |b| {
        b.iter(|| workloads::opt_one_arm(&i, &exec))
    });
    g.bench_function("fit_solve_both_arms_execution_grid", |b| {
        b.iter(|| workloads::opt_both_arms(&i, &exec))
    });
    g.bench_function("fit_solve_both_arms_400_points_jerk", |b| {
        b.iter(|| workloads::opt_both_arms(&i, &points))
    });
    g.finish();

    let dmp14 = workloads::classical_14(&i);
    c.bench_function("classical_rollout_14dof_5000", |b| {
        b.iter(|| workloads::rollout_14x5000(black_box(&dmp14)))
    });
    let (l, r) = workloads::verification_input(&i);
    c.bench_function("verify_2x7x5000", |b| {
        b.iter(|| workloads::verify_both(&i, black_box(&l), black_box(&r)))
    });
}

criterion_group!(group, benches);
criterion_main!(group);
