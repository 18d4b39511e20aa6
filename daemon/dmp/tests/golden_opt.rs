//! Golden test: Opt-DMP on the authors' own data. Fit our GMP (80 kernels, width 4) to their
//! unconstrained reproduction `A_UC_Opt_joint_10l_bag_flip.csv`, solve with their settings, and
//! compare with their OSQP output `A_Opt_DMP_joint*` (joints 1, 3, 5, 7 sign-flipped there).
//! Then the default (execution-grid) formulation must pass the FCI-exact verifier where theirs
//! fails at the 98 % margin.
#![allow(clippy::unwrap_used)]

mod common;

use bilbo_config::{ConstraintGrid, ConstraintStrategy, JOINTS, RobotModel, strictest};
use bilbo_dmp::OptDmp;
use bilbo_trajectory::{JointDemo, Joints, Quantity, RestTolerance, verify};
use common::read_matrix;

const FLIPPED: [usize; 4] = [0, 2, 4, 6];

fn load(name: &str) -> Option<Vec<Joints>> {
    let path = bilbo_testdata::data_file("golden_opt", &format!("bilbo-demo/{name}"))?;
    Some(
        read_matrix(&path)
            .into_iter()
            .map(|r| std::array::from_fn(|j| r[j]))
            .collect(),
    )
}

fn unflip(rows: Vec<Joints>) -> Vec<Joints> {
    rows.into_iter()
        .map(|mut r| {
            for j in FLIPPED {
                r[j] = -r[j];
            }
            r
        })
        .collect()
}

#[test]
fn opt_dmp_reproduces_the_authors_and_passes_where_theirs_fails() {
    let (Some(uc), Some(theirs)) = (
        load("A_UC_Opt_joint_10l_bag_flip.csv"),
        load("A_Opt_DMP_joint_10l_bag_flip.csv"),
    ) else {
        return;
    };
    let theirs = unflip(theirs);
    let demo = JointDemo::new(1000.0, uc.clone()).unwrap();
    let defaults = bilbo_config::defaults().unwrap();
    let envelope = strictest(
        &[&RobotModel::Fer.limits(), &RobotModel::Fr3.limits()],
        0.98,
    );

    // The paper's formulation: analytic pos/vel/acc bounds at 400 points, no jerk.
    let mut paper = defaults.planner.opt.clone();
    paper.constraint_grid = ConstraintGrid::Points;
    paper.constraint_points = 400;
    paper.jerk = false;
    paper.strategy = ConstraintStrategy::Lazy;
    let dmp = OptDmp::fit(&demo, &paper).unwrap();

    // The fit reproduces the UC file (which carries ~1e-6 rad of evaluation noise itself).
    let uc_fit = dmp.unconstrained(5.0, None);
    let fit_err = (0..JOINTS)
        .map(|j| {
            uc.iter()
                .zip(&uc_fit.positions)
                .map(|(a, b)| (a[j] - b[j]).abs())
                .fold(0.0, f64::max)
        })
        .fold(0.0, f64::max);
    eprintln!("GMP least-squares fit of the UC file: max error {fit_err:.2e} rad");
    assert!(fit_err < 5e-5, "fit error {fit_err}");

    let plan = dmp
        .plan(&envelope, RestTolerance::default(), &paper, None, None)
        .unwrap();
    assert_eq!(plan.tau, 5.0);
    assert_eq!(plan.trajectory.len(), theirs.len());
    for j in 0..JOINTS {
        let diff = plan
            .trajectory
            .positions
            .iter()
            .zip(&theirs)
            .map(|(a, b)| (a[j] - b[j]).abs())
            .fold(0.0, f64::max);
        let s = &plan.joints[j];
        eprintln!(
            "paper formulation, joint {}: max |ours - authors'| = {diff:.2e} rad, {} rounds, {} rows, {}",
            j + 1,
            s.rounds,
            s.rows,
            s.status
        );
        // The exact optimum is within about 5.4e-4 rad of the authors' OSQP iterate
        // (daemon/dmp/peers/README.md); 1e-3 leaves room.
        assert!(diff < 1e-3, "joint {}: {diff}", j + 1);
        assert_eq!(s.status, "Solved");
        // Endpoint equalities: start and goal of the unconstrained fit, at rest.
        let first = plan.trajectory.positions[0][j];
        let last = plan.trajectory.positions[theirs.len() - 1][j];
        assert!((first - dmp.start[j]).abs() < 1e-8);
        assert!((last - dmp.goal[j]).abs() < 1e-8);
        assert!(plan.trajectory.velocities[0][j].abs() < 1e-7);
        assert!(plan.trajectory.accelerations[theirs.len() - 1][j].abs() < 1e-6);
    }

    let rest = RestTolerance::default();
    let theirs_v = verify(&theirs, &envelope, rest, None);
    let paper_v = verify(&plan.trajectory.positions, &envelope, rest, None);
    let max = |p: &Joints| p.iter().copied().fold(0.0, f64::max);
    eprintln!(
        "authors' output vs 98% envelope: peaks v {:.5} a {:.5} jerk {:.5}; first violation: {}",
        max(&theirs_v.peaks.velocity),
        max(&theirs_v.peaks.acceleration),
        max(&theirs_v.peaks.jerk),
        theirs_v
            .first_violation
            .as_ref()
            .map(|v| v.to_string())
            .unwrap_or_else(|| "none".into())
    );
    eprintln!(
        "our paper-formulation output vs 98% envelope: peaks v {:.5} a {:.5}; violations {}",
        max(&paper_v.peaks.velocity),
        max(&paper_v.peaks.acceleration),
        paper_v.violations
    );
    // The authors' trajectory overshoots the 98 % acceleration target between constraint points
    // (1.00693 of it, daemon/dmp/peers/README.md) — the verifier must see that.
    let f = theirs_v
        .first_violation
        .expect("the authors' output exceeds 98 %");
    assert!(matches!(
        f.quantity,
        Quantity::Velocity | Quantity::Acceleration
    ));
    assert!(max(&theirs_v.peaks.acceleration) > 1.005);

    // Our default: constraints on the execution grid (what FCI checks), with jerk.
    let exact = defaults.planner.opt.clone();
    let plan = dmp
        .plan(&envelope, RestTolerance::default(), &exact, None, None)
        .unwrap();
    let v = verify(&plan.trajectory.positions, &envelope, rest, None);
    eprintln!(
        "execution-grid output vs 98% envelope: passed {}, peaks v {:.6} a {:.6} jerk {:.6}; \
         rounds {:?}; max deviation from unconstrained {:?}",
        v.passed(),
        max(&v.peaks.velocity),
        max(&v.peaks.acceleration),
        max(&v.peaks.jerk),
        plan.joints.iter().map(|s| s.rounds).collect::<Vec<_>>(),
        plan.max_deviation.map(|d| (d * 1e3).round() / 1e3)
    );
    assert!(v.passed(), "{:?}", v.first_violation);
    for robot in [RobotModel::Fer, RobotModel::Fr3] {
        let v = verify(&plan.trajectory.positions, &robot.limits(), rest, None);
        assert!(v.passed(), "{robot}: {:?}", v.first_violation);
    }
    // The velocity bounds are active, so the optimum touches the 98 % envelope.
    assert!(max(&v.peaks.velocity) > 0.999);
}
