//! The benchmark workloads, shared by the criterion bench (`benches/dmp.rs`) and the table
//! command (`examples/bench_table.rs`), so both measure exactly the same thing.
#![allow(dead_code, clippy::unwrap_used, clippy::expect_used)]

use bilbo_config::{
    BilboConfig, ConstraintGrid, ConstraintStrategy, JOINTS, JointLimits, OptConfig, RobotModel,
    strictest,
};
use bilbo_dmp::OptDmp;
use bilbo_dmp::classical::{ClassicalDmp, StopRule, rollout_constant_tau};
use bilbo_trajectory::{JointDemo, JointTrajectory, Joints, RestTolerance, Verification, verify};

/// BILBO's second arm runs the first arm's motion with joints 1, 3, 5, 7 mirrored.
pub const MIRRORED: [usize; 4] = [0, 2, 4, 6];

/// Everything the workloads need, loaded once.
#[derive(Debug)]
pub struct Inputs {
    /// The BILBO joint demo at 120 Hz (601 samples, 5 s): the left arm.
    pub left: JointDemo,
    /// The mirrored demo: the right arm.
    pub right: JointDemo,
    /// The 98 % strictest envelope.
    pub envelope: JointLimits,
    /// Defaults.
    pub config: BilboConfig,
}

fn mirror(d: &JointDemo) -> JointDemo {
    let rows = d
        .positions
        .iter()
        .map(|r| {
            let mut r = *r;
            for j in MIRRORED {
                r[j] = -r[j];
            }
            r
        })
        .collect();
    JointDemo::new(d.rate_hz, rows).unwrap()
}

/// Loads the BILBO demo from the data folder (None, with a message, when it is absent).
pub fn inputs() -> Option<Inputs> {
    let path = bilbo_testdata::data_file("dmp benchmarks", "tc-dmp-golden/case2_demo.csv")?;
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
    let left = JointDemo::new(120.0, rows).unwrap();
    let right = mirror(&left);
    let envelope = strictest(
        &[&RobotModel::Fer.limits(), &RobotModel::Fr3.limits()],
        0.98,
    );
    Some(Inputs {
        left,
        right,
        envelope,
        config: bilbo_config::defaults().unwrap(),
    })
}

/// The default Opt-DMP settings (execution grid, lazy, with jerk).
pub fn opt_execution(i: &Inputs) -> OptConfig {
    i.config.planner.opt.clone()
}

/// The stated target configuration: 400 constraint points with jerk (lazy).
pub fn opt_points400(i: &Inputs, strategy: ConstraintStrategy) -> OptConfig {
    let mut c = i.config.planner.opt.clone();
    c.constraint_grid = ConstraintGrid::Points;
    c.constraint_points = 400;
    c.jerk = true;
    c.strategy = strategy;
    c
}

/// Fit + solve for one arm.
pub fn opt_one_arm(i: &Inputs, cfg: &OptConfig) -> JointTrajectory {
    let dmp = OptDmp::fit(&i.left, cfg).unwrap();
    dmp.plan(&i.envelope, RestTolerance::default(), cfg, None, None)
        .unwrap()
        .trajectory
}

/// Fit + solve for both arms (the arms in parallel, and each arm's joints in parallel).
pub fn opt_both_arms(i: &Inputs, cfg: &OptConfig) -> (JointTrajectory, JointTrajectory) {
    // As the planner does it: both fits, then every joint of both arms in one parallel pass.
    let (l, r) = rayon::join(
        || OptDmp::fit(&i.left, cfg).unwrap(),
        || OptDmp::fit(&i.right, cfg).unwrap(),
    );
    let mut plans = bilbo_dmp::plan_together(
        &[(&l, &i.envelope), (&r, &i.envelope)],
        RestTolerance::default(),
        cfg,
        None,
        None,
    )
    .unwrap();
    let right = plans.remove(1).trajectory;
    (plans.remove(0).trajectory, right)
}

/// A 14-DoF classical DMP (both arms in one system), fitted once.
pub fn classical_14(i: &Inputs) -> ClassicalDmp<14> {
    let rows: Vec<[f64; 14]> = i
        .left
        .positions
        .iter()
        .zip(&i.right.positions)
        .map(|(l, r)| std::array::from_fn(|k| if k < JOINTS { l[k] } else { r[k - JOINTS] }))
        .collect();
    let mut cfg = i.config.planner.classical.clone();
    cfg.scaling = bilbo_config::ForcingScaling::Amplitude;
    ClassicalDmp::<14>::fit(120.0, &rows, &cfg).unwrap()
}

/// Unconstrained rollout of 14 DoF × 5000 steps (5 s at 1 kHz).
pub fn rollout_14x5000(dmp: &ClassicalDmp<14>) -> usize {
    let r = rollout_constant_tau(dmp, dmp.tau0, StopRule::AtTime { seconds: 4.999 }, 10.0).unwrap();
    r.samples.len()
}

/// Two arms' 5000-sample trajectories to verify.
pub fn verification_input(i: &Inputs) -> (JointTrajectory, JointTrajectory) {
    let dmp = OptDmp::fit(&i.left, &i.config.planner.opt).unwrap();
    let mut t = dmp.unconstrained(4.999, None);
    t.positions.truncate(5000);
    let r = t.mirrored(&MIRRORED);
    (t, r)
}

/// Verifies both arms (2 × 7 × 5000).
pub fn verify_both(
    i: &Inputs,
    l: &JointTrajectory,
    r: &JointTrajectory,
) -> (Verification, Verification) {
    let rest = RestTolerance::default();
    (
        verify(&l.positions, &i.envelope, rest, None),
        verify(&r.positions, &i.envelope, rest, None),
    )
}
