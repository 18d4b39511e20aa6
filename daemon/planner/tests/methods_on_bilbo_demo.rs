//! The paper's comparison on the real BILBO demonstration (120 Hz joint demo of bag A): tau-DMP,
//! TC-DMP and Opt-DMP — duration, slow-down and peaks — and, for fairness, each method's
//! unconstrained reproduction against the demonstration.
#![allow(clippy::unwrap_used)]

use bilbo_config::Method;
use bilbo_motion_planning::plan_joint_demo;
use bilbo_trajectory::{JointDemo, Joints};

fn demo() -> Option<JointDemo> {
    let path = bilbo_testdata::data_file("methods_on_bilbo_demo", "tc-dmp-golden/case2_demo.csv")?;
    let text = std::fs::read_to_string(path).ok()?;
    let rows: Vec<Joints> = text
        .lines()
        .skip(1)
        .filter(|l| !l.is_empty())
        .map(|l| {
            let v: Vec<f64> = l.split(',').map(|c| c.parse().unwrap()).collect();
            std::array::from_fn(|j| v[1 + j])
        })
        .collect();
    Some(JointDemo::new(120.0, rows).unwrap())
}

#[test]
fn tau_tc_and_opt_on_the_bilbo_demo() {
    let Some(demo) = demo() else { return };
    let config = bilbo_config::defaults().unwrap();
    let max = |v: &Joints| v.iter().copied().fold(0.0, f64::max);
    let mut durations = Vec::new();
    eprintln!(
        "method | duration s | slowdown % | peak v | peak a | peak jerk | unconstrained RMSE vs demo (max joint, rad)"
    );
    for method in [Method::Tau, Method::Tc, Method::Opt] {
        let plan = plan_joint_demo(&demo, method, &config).unwrap();
        let r = &plan.report;
        eprintln!(
            "{} | {:.3} | {:.1} | {:.4} | {:.4} | {:.4} | {:.2e} | {}",
            r.method,
            r.duration_s,
            r.slowdown_percent,
            max(&r.envelope.velocity),
            max(&r.envelope.acceleration),
            max(&r.envelope.jerk),
            max(&r.unconstrained_rmse_vs_demo),
            r.details
        );
        assert!(r.envelope.passed && r.robots.iter().all(|p| p.passed));
        // The unconstrained reproductions the methods start from are all close to the demo,
        // so comparing their constrained results is fair.
        assert!(max(&r.unconstrained_rmse_vs_demo) < 0.05, "{}", r.method);
        durations.push(r.duration_s);
    }
    // As in the paper: Opt-DMP keeps the demonstration's duration; the re-timing methods must
    // slow down a lot (the demo exceeds the acceleration limits up to 13x).
    assert!((durations[2] - demo.duration()).abs() < 1e-9);
    assert!(durations[0] > 2.0 * demo.duration());
    assert!(durations[1] > 1.2 * demo.duration());
}
