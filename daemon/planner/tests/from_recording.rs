//! The real BILBO recording → both arms' joint demos → constrained bimanual trajectories, and the
//! comparison of our joint-space demonstration with the authors' (their IK of the same take).
#![allow(clippy::unwrap_used)]

use std::time::Instant;

use bilbo_config::{JOINTS, Method, RobotModel};
use bilbo_motion_planning::{joint_demos_from_motive, plan_bimanual, rest_tolerance};
use bilbo_trajectory::{Joints, verify};

fn authors_uc() -> Option<Vec<Joints>> {
    let p = bilbo_testdata::data_file(
        "from_recording",
        "bilbo-demo/A_UC_Opt_joint_10l_bag_flip.csv",
    )?;
    let text = std::fs::read_to_string(p).unwrap();
    Some(
        text.lines()
            .filter(|l| !l.is_empty())
            .map(|l| {
                let v: Vec<f64> = l.split(',').map(|c| c.parse().unwrap()).collect();
                std::array::from_fn(|j| v[j])
            })
            .collect(),
    )
}

#[test]
fn real_recording_to_both_arms_and_side_by_side_with_the_authors() {
    let Some(path) = bilbo_testdata::data_file("from_recording", "bilbo-demo/10l_bag_flip.csv")
    else {
        return;
    };
    let Some(theirs) = authors_uc() else { return };
    let config = bilbo_config::defaults().unwrap();
    let t = Instant::now();
    let demos = joint_demos_from_motive(&path, &config).unwrap();
    eprintln!(
        "recording -> both arms' joint demos: {:.1} ms; {:?}",
        t.elapsed().as_secs_f64() * 1e3,
        demos.summary
    );
    assert_eq!(demos.left.positions.len(), 601);
    assert_eq!(demos.right.positions.len(), 601);

    // Side by side with the authors' joint demo (their IK, one arm; sampled at our 120 Hz times).
    eprintln!(
        "joint | RMSE ours-left vs authors (rad) | max |diff| (rad) | our range | their range"
    );
    for j in 0..JOINTS {
        let mut sq = 0.0;
        let mut max: f64 = 0.0;
        for (k, ours) in demos.left.positions.iter().enumerate() {
            let idx = ((k as f64 / 120.0) * 1000.0).round() as usize;
            let d = ours[j] - theirs[idx.min(theirs.len() - 1)][j];
            sq += d * d;
            max = max.max(d.abs());
        }
        let range = |rows: &[Joints]| {
            let lo = rows.iter().map(|r| r[j]).fold(f64::MAX, f64::min);
            let hi = rows.iter().map(|r| r[j]).fold(f64::MIN, f64::max);
            hi - lo
        };
        eprintln!(
            "{} | {:.3} | {:.3} | {:.3} | {:.3}",
            j + 1,
            (sq / demos.left.positions.len() as f64).sqrt(),
            max,
            range(&demos.left.positions),
            range(&theirs)
        );
    }

    // Both arms' constrained trajectories pass their own robot's limits (FER left, FR3 right).
    let rest = rest_tolerance(&config);
    for method in [Method::Opt, Method::Tau, Method::Tc] {
        let (l, r) = plan_bimanual(&demos.left, &demos.right, method, &config)
            .unwrap_or_else(|e| panic!("{method:?}: {e}"));
        assert_eq!(l.trajectory.len(), r.trajectory.len());
        for (plan, robot) in [(&l, RobotModel::Fer), (&r, RobotModel::Fr3)] {
            let v = verify(&plan.trajectory.positions, &robot.limits(), rest, None);
            assert!(v.passed(), "{method:?} {robot}: {:?}", v.first_violation);
        }
        eprintln!(
            "{method:?}: {:.3} s, left peaks v {:.3} a {:.3}",
            l.report.duration_s,
            l.report
                .envelope
                .velocity
                .iter()
                .copied()
                .fold(0.0, f64::max),
            l.report
                .envelope
                .acceleration
                .iter()
                .copied()
                .fold(0.0, f64::max)
        );
    }
}
