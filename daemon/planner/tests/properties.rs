//! Property: for random demonstrations — smooth or fast, near the joint limits, returning to
//! their start (g ≈ y0) — every method either produces a trajectory that passes the verifier
//! against the envelope and both arms' own limits, or fails with an error. Never a silent
//! violation.
#![allow(clippy::unwrap_used)]

use bilbo_config::{BilboConfig, JOINTS, Method, RobotModel};
use bilbo_motion_planning::{PlanError, plan_joint_demo, rest_tolerance};
use bilbo_trajectory::{JointDemo, Joints, verify};
use proptest::prelude::*;

#[derive(Debug, Clone)]
struct DemoSpec {
    seconds: f64,
    /// Per joint: (where in the range the motion sits, 0..1), amplitude (rad), frequency, returns.
    joints: Vec<(f64, f64, f64, bool)>,
}

fn demo_spec() -> impl Strategy<Value = DemoSpec> {
    (
        1.0f64..2.5,
        prop::collection::vec(
            (0.05f64..0.95, 0.0f64..1.2, 0.5f64..3.0, any::<bool>()),
            JOINTS,
        ),
    )
        .prop_map(|(seconds, joints)| DemoSpec { seconds, joints })
}

/// A 120 Hz demonstration inside the envelope's position box (so every method has a chance),
/// starting and ending at rest; `returns` makes a joint end where it started (g = y0).
fn build(spec: &DemoSpec, config: &BilboConfig) -> JointDemo {
    let env = config.planner_envelopes().0;
    let n = (spec.seconds * 120.0).round() as usize;
    let rows = (0..=n)
        .map(|k| {
            let u = k as f64 / n as f64;
            let window = (std::f64::consts::PI * u).sin().powi(4);
            let ramp = 10.0 * u.powi(3) - 15.0 * u.powi(4) + 6.0 * u.powi(5);
            std::array::from_fn(|j| {
                let (place, amp, freq, returns) = spec.joints[j];
                let lo = env.q_min[j];
                let hi = env.q_max[j];
                let range = hi - lo;
                let amp = amp.min(0.4 * range);
                let centre = lo + 0.5 * amp + place * (range - amp);
                let motion = if returns {
                    0.5 * amp * window * (std::f64::consts::TAU * freq * u).sin()
                } else {
                    amp * (ramp - 0.5)
                        + 0.2 * amp * window * (std::f64::consts::TAU * freq * u).sin()
                };
                (centre + motion).clamp(lo + 1e-3, hi - 1e-3)
            })
        })
        .collect::<Vec<Joints>>();
    JointDemo::new(120.0, rows).expect("valid demo")
}

fn check(method: Method, spec: &DemoSpec) -> Result<(), TestCaseError> {
    let config = bilbo_config::defaults().expect("defaults");
    let demo = build(spec, &config);
    match plan_joint_demo(&demo, method, &config) {
        Ok(plan) => {
            let rest = rest_tolerance(&config);
            let env = config.planner_envelopes().0;
            let v = verify(&plan.trajectory.positions, &env, rest, None);
            prop_assert!(v.passed(), "{method:?} envelope: {:?}", v.first_violation);
            for robot in [RobotModel::Fer, RobotModel::Fr3] {
                let v = verify(&plan.trajectory.positions, &robot.limits(), rest, None);
                prop_assert!(v.passed(), "{method:?} {robot}: {:?}", v.first_violation);
            }
            // Starts where the demonstration starts.
            let d0 = demo.positions[0];
            let t0 = plan.trajectory.positions[0];
            for j in 0..JOINTS {
                prop_assert!(
                    (d0[j] - t0[j]).abs() < 0.05,
                    "{method:?} start joint {}",
                    j + 1
                );
            }
            prop_assert!(plan.report.envelope.passed);
        }
        Err(e) => {
            // A failure must say why, in words a user can act on.
            let msg = e.to_string();
            prop_assert!(!msg.is_empty());
            prop_assert!(
                matches!(e, PlanError::Dmp(_) | PlanError::NotExecutable { .. }),
                "{msg}"
            );
        }
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 10, ..ProptestConfig::default() })]

    #[test]
    fn tau_dmp_never_returns_a_violating_trajectory(spec in demo_spec()) {
        check(Method::Tau, &spec)?;
    }

    #[test]
    fn tc_dmp_never_returns_a_violating_trajectory(spec in demo_spec()) {
        check(Method::Tc, &spec)?;
    }

    #[test]
    fn opt_dmp_never_returns_a_violating_trajectory(spec in demo_spec()) {
        check(Method::Opt, &spec)?;
    }
}

/// Opt-DMP on a plain, fast demonstration succeeds (the property above must not pass by
/// failing everything).
#[test]
fn opt_dmp_succeeds_on_a_fast_swing() {
    let spec = DemoSpec {
        seconds: 1.5,
        joints: vec![(0.5, 0.9, 1.0, true); JOINTS],
    };
    let config = bilbo_config::defaults().unwrap();
    let demo = build(&spec, &config);
    let plan = plan_joint_demo(&demo, Method::Opt, &config).unwrap();
    assert!(plan.report.envelope.passed);
    let none = plan_joint_demo(&demo, Method::None, &config).unwrap();
    assert!(
        !none.report.envelope.passed,
        "the demo should need constraints"
    );
    let tau = plan_joint_demo(&demo, Method::Tau, &config).unwrap();
    assert!(tau.report.duration_s > plan.report.duration_s);
}

/// Both arms planned together share one timeline (same number of samples) for every method, and
/// each passes its own robot's limits.
#[test]
fn bimanual_plans_are_synchronised_and_executable() {
    let spec = DemoSpec {
        seconds: 1.5,
        joints: vec![(0.5, 0.7, 1.0, false); JOINTS],
    };
    let config = bilbo_config::defaults().unwrap();
    let left = build(&spec, &config);
    let right_rows: Vec<Joints> = left
        .positions
        .iter()
        .map(|r| {
            let mut r = *r;
            for j in [0, 2, 4, 6] {
                r[j] = -r[j];
            }
            r
        })
        .collect();
    let right = JointDemo::new(120.0, right_rows).unwrap();
    for method in [Method::Tau, Method::Tc, Method::Opt] {
        let (l, r) = bilbo_motion_planning::plan_bimanual(&left, &right, method, &config)
            .unwrap_or_else(|e| panic!("{method:?}: {e}"));
        assert_eq!(l.trajectory.len(), r.trajectory.len(), "{method:?}");
        let rest = rest_tolerance(&config);
        for (plan, robot) in [(&l, RobotModel::Fer), (&r, RobotModel::Fr3)] {
            let v = verify(&plan.trajectory.positions, &robot.limits(), rest, None);
            assert!(v.passed(), "{method:?} {robot}: {:?}", v.first_violation);
        }
    }
}
