//! The benchmark table of the planner: medians of repeated runs, in one process, against the
//! issue's targets; with `--peers`, the Python peers (`peers/peers.py`: the identical QPs solved
//! by PyPI clarabel and osqp with numpy matrix building, and unconstrained rollouts with
//! movement-primitives and pydmps) run right after, in the same minute, and their ratios print.
//!
//! `cargo run --release -p bilbo-motion-planning --example bench_table -- [--repeats N] [--peers PYTHON]`
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::time::Instant;

use bilbo_config::ConstraintStrategy;

#[path = "../../dmp/benches/workloads.rs"]
mod workloads;

fn median_ms(repeats: usize, mut f: impl FnMut()) -> f64 {
    f(); // warm-up
    let mut t: Vec<f64> = (0..repeats)
        .map(|_| {
            let s = Instant::now();
            f();
            s.elapsed().as_secs_f64() * 1e3
        })
        .collect();
    t.sort_by(|a, b| a.total_cmp(b));
    t[t.len() / 2]
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let value = |flag: &str| {
        args.iter()
            .position(|a| a == flag)
            .and_then(|i| args.get(i + 1).cloned())
    };
    let repeats: usize = value("--repeats")
        .and_then(|v| v.parse().ok())
        .unwrap_or(11);
    let peers = value("--peers");
    let Some(i) = workloads::inputs() else {
        eprintln!("no data: set BILBO_DATA_DIR");
        std::process::exit(2);
    };
    let exec = workloads::opt_execution(&i);
    let points_lazy = workloads::opt_points400(&i, ConstraintStrategy::Lazy);
    let points_dense = workloads::opt_points400(&i, ConstraintStrategy::Dense);
    let dmp14 = workloads::classical_14(&i);
    let (l, r) = workloads::verification_input(&i);
    let tool = bilbo_kinematics::Tool::franka_hand();
    let fk_q = [0.3, -0.4, 0.2, -2.1, 0.1, 1.9, 0.7];
    let fk_pose = bilbo_kinematics::forward::tcp_pose(&fk_q, &tool);
    let ik_limits = bilbo_kinematics::JointLimits::FER;

    let rows: Vec<(&str, f64, Option<f64>)> = vec![
        (
            "Opt-DMP fit, one arm (601 samples, 80 kernels)",
            median_ms(repeats, || {
                bilbo_dmp::OptDmp::fit(&i.left, &exec).unwrap();
            }),
            None,
        ),
        (
            "Opt-DMP fit+solve, one arm, 1 kHz execution grid + jerk (default)",
            median_ms(repeats, || {
                workloads::opt_one_arm(&i, &exec);
            }),
            None,
        ),
        (
            "Opt-DMP fit+solve, both arms, 1 kHz execution grid + jerk (default)",
            median_ms(repeats, || {
                workloads::opt_both_arms(&i, &exec);
            }),
            Some(150.0),
        ),
        (
            "Opt-DMP fit+solve, both arms, 400 points + jerk, lazy",
            median_ms(repeats, || {
                workloads::opt_both_arms(&i, &points_lazy);
            }),
            Some(150.0),
        ),
        (
            "Opt-DMP fit+solve, one arm, 400 points + jerk, dense (the paper's literal QP)",
            median_ms(repeats.min(3), || {
                workloads::opt_one_arm(&i, &points_dense);
            }),
            None,
        ),
        (
            "classical rollout, 14 DoF x 5000 steps",
            median_ms(repeats, || {
                workloads::rollout_14x5000(&dmp14);
            }),
            Some(2.0),
        ),
        (
            "verification, 2 x 7 x 5000",
            median_ms(repeats, || {
                workloads::verify_both(&i, &l, &r);
            }),
            Some(1.0),
        ),
        (
            "FK (TCP pose), per call, x1000",
            median_ms(repeats, || {
                for k in 0..1000 {
                    let mut q = fk_q;
                    q[0] += k as f64 * 1e-6;
                    std::hint::black_box(bilbo_kinematics::forward::tcp_pose(&q, &tool));
                }
            }),
            Some(1.0),
        ),
        (
            "IK (analytic, all solutions), per call, x1000",
            median_ms(repeats, || {
                for _ in 0..1000 {
                    let _ = std::hint::black_box(bilbo_kinematics::analytic_ik::solve(
                        &fk_pose, fk_q[6], &tool, &ik_limits, &fk_q,
                    ));
                }
            }),
            Some(10.0),
        ),
    ];
    let mut rows = rows;
    if let Some(rec) = bilbo_testdata::data_file("bench_table", "bilbo-demo/10l_bag_flip.csv") {
        let config = bilbo_config::defaults().expect("defaults");
        rows.push((
            "recording -> both arms' joint demos (read, process, path IK)",
            median_ms(repeats, || {
                bilbo_motion_planning::joint_demos_from_motive(&rec, &config)
                    .expect("real recording");
            }),
            Some(100.0),
        ));
    }
    println!("| workload | median ms | target ms | median / target |");
    println!("|---|---|---|---|");
    for (name, ms, target) in &rows {
        match target {
            Some(t) => println!("| {name} | {ms:.2} | {t} | {:.2} |", ms / t),
            None => println!("| {name} | {ms:.2} | | |"),
        }
    }

    let Some(python) = peers else { return };
    let script = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../dmp/peers/peers.py");
    let data = bilbo_testdata::data_dir_candidate();
    let out = std::process::Command::new(&python)
        .arg(&script)
        .arg("--data-dir")
        .arg(&data)
        .arg("--repeats")
        .arg(repeats.min(5).to_string())
        .output()
        .expect("run the Python peers");
    if !out.status.success() {
        eprintln!("{}", String::from_utf8_lossy(&out.stderr));
        std::process::exit(1);
    }
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("peers print JSON");
    let get = |k: &str| v.get(k).and_then(|x| x.as_f64());
    let rust = |name: &str| rows.iter().find(|r| r.0 == name).map(|r| r.1);
    println!();
    println!("| comparison (same inputs, same minute) | Rust ms | Python ms | Python / Rust |");
    println!("|---|---|---|---|");
    let compare = |label: &str, ours: Option<f64>, theirs: Option<f64>| {
        if let (Some(a), Some(b)) = (ours, theirs) {
            println!("| {label} | {a:.2} | {b:.2} | {:.2} |", b / a);
        }
    };
    let dense =
        rust("Opt-DMP fit+solve, one arm, 400 points + jerk, dense (the paper's literal QP)");
    let sum = |keys: &[&str]| -> Option<f64> { keys.iter().map(|k| get(k)).sum() };
    compare(
        "400-point dense QP, one arm: ours vs numpy + PyPI clarabel",
        dense,
        sum(&["fit_ms", "qp_build_ms", "clarabel_ms"]),
    );
    compare(
        "400-point dense QP, one arm: ours vs numpy + PyPI osqp",
        dense,
        sum(&["fit_ms", "qp_build_ms", "osqp_ms"]),
    );
    compare(
        "both arms: our default (execution grid) vs PyPI clarabel 400-point dense",
        rust("Opt-DMP fit+solve, both arms, 1 kHz execution grid + jerk (default)"),
        sum(&["fit_ms", "qp_build_both_arms_ms", "clarabel_both_arms_ms"]),
    );
    let rollout = rust("classical rollout, 14 DoF x 5000 steps").map(|v| v / 2.0);
    compare(
        "unconstrained rollout 7 DoF x 5 s: ours (half of 14 DoF) vs movement-primitives",
        rollout,
        get("mp_open_loop_ms"),
    );
    compare(
        "unconstrained rollout 7 DoF x 5 s: ours (half of 14 DoF) vs pydmps",
        rollout,
        get("pydmps_rollout_only_ms"),
    );
    println!();
    println!("peers: {}", String::from_utf8_lossy(&out.stdout).trim());
}
