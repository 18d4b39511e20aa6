//! Golden tests: our classical DMP and TC law against the outputs of Dahlin & Karayiannidis' own
//! Python code (`tc-dmp-golden` in the data folder beside the checkout, `../shared/data` or
//! `$BILBO_DATA_DIR`; the law-first order of `docs/dmps.md`, "TC-DMP").
#![allow(clippy::unwrap_used)]

mod common;

use bilbo_config::{ClassicalConfig, ForcingScaling};
use bilbo_dmp::classical::{ClassicalDmp, Rollout, StopRule, rollout_constant_tau};
use bilbo_dmp::tc_dmp::{TcLimits, TcParams, rollout_tc};
use common::{read_table, rel};

fn config(kernels: usize) -> ClassicalConfig {
    ClassicalConfig {
        kernels,
        stiffness: 100.0,
        damping: 20.0,
        alpha_s: 1.0,
        scaling: ForcingScaling::GoalOffset,
        min_goal_offset: 1e-5,
        settle_position: 1e-4,
        settle_velocity: 1e-3,
        max_duration: 100.0,
    }
}

fn demo<const N: usize>(case: &str) -> Option<Vec<[f64; N]>> {
    let path = bilbo_testdata::data_file("golden_tc", &format!("tc-dmp-golden/{case}_demo.csv"))?;
    let (_, rows) = read_table(&path);
    Some(
        rows.iter()
            .map(|r| std::array::from_fn(|j| r[1 + j]))
            .collect(),
    )
}

fn check_weights<const N: usize>(dmp: &ClassicalDmp<N>, case: &str, h: usize) {
    let Some(path) = bilbo_testdata::data_file(
        "golden_tc",
        &format!("tc-dmp-golden/{case}_weights_H{h}.csv"),
    ) else {
        return;
    };
    let (_, rows) = read_table(&path);
    assert_eq!(rows.len(), h);
    let mut worst: f64 = 0.0;
    for (i, r) in rows.iter().enumerate() {
        assert!((dmp.kernels.centres[i] - r[1]).abs() < 1e-15, "centre {i}");
        assert!((dmp.kernels.widths[i] - r[2]).abs() < 1e-15, "width {i}");
        for j in 0..N {
            let w = dmp.weights[j][i];
            worst = worst.max((w - r[3 + j]).abs() / r[3 + j].abs().max(1.0));
        }
    }
    eprintln!("{case} H{h}: max relative weight error {worst:.2e}");
    assert!(worst < 1e-9, "{case} H{h}: weights differ by {worst:.2e}");
}

/// Compares every logged quantity of every row; returns the worst relative error.
fn check_rollout<const N: usize>(ours: &Rollout<N>, file: &str) -> f64 {
    let path = bilbo_testdata::data_file("golden_tc", &format!("tc-dmp-golden/{file}"))
        .expect("data checked by caller");
    let (_, rows) = read_table(&path);
    assert_eq!(
        ours.samples.len(),
        rows.len(),
        "{file}: {} rows, the reference has {}",
        ours.samples.len(),
        rows.len()
    );
    let mut worst: f64 = 0.0;
    for (k, (s, r)) in ours.samples.iter().zip(&rows).enumerate() {
        assert!((r[0] - k as f64 * 0.001).abs() < 1e-9);
        let mut cmp = |a: f64, b: f64, what: &str, j: usize| {
            let e = rel(a, b);
            assert!(e < 1e-8, "{file} row {k} {what}{j}: {a} vs {b}");
            worst = worst.max(e);
        };
        cmp(s.s, r[1], "s", 0);
        cmp(s.tau, r[2], "tau", 0);
        cmp(s.tau_dot, r[3], "tau_dot", 0);
        for j in 0..N {
            cmp(s.y[j], r[4 + j], "y", j + 1);
            cmp(s.yd[j], r[4 + N + j], "yd", j + 1);
            cmp(s.ydd[j], r[4 + 2 * N + j], "ydd", j + 1);
        }
    }
    eprintln!(
        "{file}: {} rows, max relative error {worst:.2e}",
        rows.len()
    );
    worst
}

fn run_case<const N: usize>(
    case: &str,
    h: usize,
    v_max: [f64; N],
    a_max: [f64; N],
    gammas: &[&str],
) {
    let Some(positions) = demo::<N>(case) else {
        return;
    };
    let dmp = ClassicalDmp::<N>::fit(120.0, &positions, &config(h)).unwrap();
    check_weights(&dmp, case, h);
    let rule = StopRule::GoalDistance { tolerance: 1e-2 };
    let notc = rollout_constant_tau(&dmp, dmp.tau0, rule, 100.0).unwrap();
    check_rollout(&notc, &format!("{case}_H{h}_notc.csv"));
    let velocity = move |j: usize, _q: f64| (-v_max[j], v_max[j]);
    let limits = TcLimits {
        velocity: &velocity,
        acceleration: a_max,
        jerk: None,
    };
    for g in gammas {
        let params = TcParams {
            gamma_nominal: 1.0,
            gamma_a: g.parse().unwrap(),
            eps: 1e-3,
        };
        let tc = rollout_tc(&dmp, &limits, params, rule, 100.0).unwrap();
        check_rollout(&tc, &format!("{case}_H{h}_ga{g}_tc_lawfirst.csv"));
    }
}

#[test]
fn case1_one_dof_both_bounds_active() {
    run_case::<1>("case1", 100, [0.5], [0.8], &["0.50"]);
}

const V98: [f64; 7] = [
    0.98 * 2.175,
    0.98 * 2.175,
    0.98 * 2.175,
    0.98 * 2.175,
    0.98 * 2.61,
    0.98 * 2.61,
    0.98 * 2.61,
];
const A98: [f64; 7] = [9.8, 7.35, 9.8, 9.8, 9.8, 9.8, 9.8];

#[test]
fn case2_bilbo_demo_100_kernels() {
    run_case::<7>("case2", 100, V98, A98, &["0.50", "0.65"]);
}

#[test]
fn case2_bilbo_demo_800_kernels() {
    run_case::<7>("case2", 800, V98, A98, &["0.50", "0.65"]);
}
