//! Where Opt-DMP's time goes on the benchmark input (the authors' BILBO demo, both arms, the
//! default execution grid with jerk): per joint, the constraint-generation rounds, the rows of
//! the last QP, the interior-point iterations and the time inside Clarabel; then the wall time
//! of `--repeats` whole both-arm plans (a single thread with `RAYON_NUM_THREADS=1`).
//!
//! `cargo run --release -p bilbo-dmp --example opt_profile -- [--repeats N]`
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::time::Instant;

use bilbo_dmp::OptDmp;
use bilbo_trajectory::RestTolerance;

#[path = "../benches/workloads.rs"]
mod workloads;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let repeats: usize = args
        .iter()
        .position(|a| a == "--repeats")
        .and_then(|i| args.get(i + 1))
        .and_then(|v| v.parse().ok())
        .unwrap_or(3);
    let Some(i) = workloads::inputs() else {
        eprintln!("no data: set BILBO_DATA_DIR");
        std::process::exit(2);
    };
    let cfg = workloads::opt_execution(&i);
    let l = OptDmp::fit(&i.left, &cfg).unwrap();
    let r = OptDmp::fit(&i.right, &cfg).unwrap();
    let plans = bilbo_dmp::plan_together(
        &[(&l, &i.envelope), (&r, &i.envelope)],
        RestTolerance::default(),
        &cfg,
        None,
        None,
    )
    .unwrap();
    println!("| arm | joint | status | rounds | rows | iterations | solver ms |");
    println!("|---|---|---|---|---|---|---|");
    let (mut rounds, mut iterations, mut solver) = (0, 0, 0.0);
    for (a, plan) in plans.iter().enumerate() {
        for j in &plan.joints {
            println!(
                "| {a} | {} | {} | {} | {} | {} | {:.2} |",
                j.joint,
                j.status,
                j.rounds,
                j.rows,
                j.iterations,
                j.solver_time * 1e3
            );
            rounds += j.rounds;
            iterations += j.iterations;
            solver += j.solver_time;
        }
        for w in &plan.warnings {
            println!("warning: {w}");
        }
    }
    println!(
        "total: {rounds} rounds, {iterations} iterations, {:.1} ms inside Clarabel",
        solver * 1e3
    );
    let mut times: Vec<f64> = (0..repeats)
        .map(|_| {
            let s = Instant::now();
            workloads::opt_both_arms(&i, &cfg);
            s.elapsed().as_secs_f64() * 1e3
        })
        .collect();
    times.sort_by(|a, b| a.total_cmp(b));
    if times.is_empty() {
        return;
    }
    println!(
        "both arms fit+solve: median {:.1} ms of {repeats}",
        times[times.len() / 2]
    );
}
