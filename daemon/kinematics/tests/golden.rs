//! Golden tests against the He & Liu reference outputs in `franka-ik-golden` of the data folder
//! beside the checkout (`../shared/data`, or `$BILBO_DATA_DIR`): FK against its modified-DH
//! poses, IK against the reference's solutions where the reference is right, and
//! FK(IK(pose)) = pose where it is known to fail.

mod common;

use bilbo_kinematics::analytic_ik::{self, ELBOW_FLIP};
use bilbo_kinematics::forward::{flange_pose_matrix, tcp_pose_matrix};
use bilbo_kinematics::{Elbow, IkCase, JointLimits, Tool};
use common::{Table, all_finite, max_abs_diff, pose_error, to_iso};

fn table(test: &str, file: &str) -> Option<Table> {
    let path = bilbo_testdata::data_file(test, &format!("franka-ik-golden/{file}"))?;
    Some(Table::read(&path))
}

/// The reference's valid solutions (a solution counts when all seven entries are finite) with
/// their pose errors.
fn reference_solutions(t: &Table, row: &[String]) -> Vec<([f64; 7], f64)> {
    (0..4)
        .map(|s| {
            let q: [f64; 7] = std::array::from_fn(|j| t.num(row, &format!("s{s}_q{}", j + 1)));
            (q, t.num(row, &format!("s{s}_pose_err")))
        })
        .filter(|(q, _)| all_finite(q))
        .collect()
}

/// Joint tolerance for comparing with the reference: its 12-digit constants cost accuracy
/// within ~0.1 rad of the elbow flip.
fn joint_tolerance(q: &[f64; 7]) -> f64 {
    if (q[3] - ELBOW_FLIP).abs() < 0.1 {
        1e-6
    } else {
        1e-9
    }
}

#[test]
fn fk_matches_the_golden_modified_dh_poses() {
    let Some(t) = table("fk_matches_the_golden_modified_dh_poses", "fk_golden.csv") else {
        return;
    };
    let tool = Tool::franka_hand();
    let (mut worst_ee, mut worst_fl) = (0.0_f64, 0.0_f64);
    for row in &t.rows {
        let q = t.q(row, "q");
        worst_ee = worst_ee.max(pose_error(&tcp_pose_matrix(&q, &tool), &t.pose(row, "ee_")));
        worst_fl = worst_fl.max(pose_error(&flange_pose_matrix(&q), &t.pose(row, "fl_")));
    }
    eprintln!(
        "FK vs golden over {} rows: TCP max |dT| = {worst_ee:.3e}, flange max |dT| = {worst_fl:.3e}",
        t.rows.len()
    );
    assert_eq!(t.rows.len(), 200);
    assert!(worst_ee < 1e-12 && worst_fl < 1e-12);
}

/// The reference's known failures, where this solver is *meant* to differ.
#[derive(Debug, Default)]
struct Tally {
    rows: usize,
    reference_solutions: usize,
    matched: usize,
    worst_match: f64,
    worst_match_away_from_flip: f64,
    reference_wrong_pose: usize,
    mine_total: usize,
    mine_above_flip: usize,
    worst_pose_err: f64,
    below_flip_extra: Vec<String>,
}

fn compare_ik_file(test: &str, file: &str) -> Option<Tally> {
    let t = table(test, file)?;
    let tool = Tool::franka_hand();
    let limits = JointLimits::FER;
    let mut tally = Tally::default();
    for row in &t.rows {
        tally.rows += 1;
        let id = t.text(row, "id").to_string();
        let pose = t.pose(row, "ee_");
        let q7 = t.num(row, "q7_in");
        let qa = t.q(row, "qa_");
        let sols = analytic_ik::solve(&to_iso(&pose), q7, &tool, &limits, &qa)
            .expect("finite golden input");

        // Every solution of ours reaches the pose.
        for s in sols.iter() {
            tally.mine_total += 1;
            if s.case.elbow == Elbow::AboveFlip {
                tally.mine_above_flip += 1;
            }
            let err = pose_error(&tcp_pose_matrix(&s.q, &tool), &pose);
            tally.worst_pose_err = tally.worst_pose_err.max(err);
            assert!(
                err < 1e-9,
                "{id}: our solution {:?} misses the pose by {err:e}",
                s.q
            );
            assert!(limits.contains(&s.q), "{id}: {:?} outside the limits", s.q);
        }

        // Every reference solution that is right is one of ours.
        let reference = reference_solutions(&t, row);
        for (q_ref, ref_pose_err) in &reference {
            tally.reference_solutions += 1;
            if *ref_pose_err > 1e-9 {
                // The J1-band clamp (q2 := 0): the reference misses the pose; not a target.
                tally.reference_wrong_pose += 1;
                continue;
            }
            let best = sols
                .iter()
                .map(|s| max_abs_diff(&s.q, q_ref))
                .fold(f64::INFINITY, f64::min);
            assert!(
                best <= joint_tolerance(q_ref),
                "{id}: reference solution {q_ref:?} not reproduced (nearest {best:e})"
            );
            tally.matched += 1;
            tally.worst_match = tally.worst_match.max(best);
            if (q_ref[3] - ELBOW_FLIP).abs() >= 0.1 {
                tally.worst_match_away_from_flip = tally.worst_match_away_from_flip.max(best);
            }
        }

        // Our below-flip solutions that the reference lacks: only where the reference is known
        // to fail (listed for the report, checked below).
        for s in sols.iter().filter(|s| s.case.elbow == Elbow::BelowFlip) {
            let in_reference = reference
                .iter()
                .any(|(q, e)| *e <= 1e-9 && max_abs_diff(q, &s.q) <= joint_tolerance(q));
            if !in_reference {
                tally.below_flip_extra.push(format!(
                    "{id} ({}) case {} q2 {:.4} q4-flip {:.2e} q7 {q7}",
                    t.text(row, "case"),
                    s.case,
                    s.q[1],
                    s.q[3] - ELBOW_FLIP
                ));
            }
        }
    }
    Some(tally)
}

#[test]
fn ik_reproduces_the_reference_where_it_is_right() {
    let test = "ik_reproduces_the_reference_where_it_is_right";
    let Some(tally) = compare_ik_file(test, "ik_golden.csv") else {
        return;
    };
    eprintln!("ik_golden: {tally:#?}");
    assert_eq!(tally.rows, 600);
    assert!(tally.matched > 500);
    for extra in &tally.below_flip_extra {
        // The reference clamps q2 to 0 in the J1 band and so drops or breaks those solutions.
        let q2: f64 = extra
            .split("q2 ")
            .nth(1)
            .and_then(|s| s.split(' ').next())
            .and_then(|s| s.parse().ok())
            .expect("q2 in the message");
        assert!(q2.abs() < 0.0448, "unexplained extra solution: {extra}");
    }
}

#[test]
fn ik_edge_cases() {
    let test = "ik_edge_cases";
    let Some(tally) = compare_ik_file(test, "edge_cases.csv") else {
        return;
    };
    eprintln!("edge_cases: {tally:#?}");
    assert_eq!(tally.rows, 54);
    // Where we return a below-flip solution the reference lacks, the reference's reason is:
    // E2-E6 its 12-digit reach constant (|q4 - flip| <= 1e-6 gives all NaN), E12 its pose error
    // of 9e-9 at 1e-9 m inside the boundary, E26/E29 its strict limit test at q7 = +-2.8973
    // exactly (ours is inclusive), E34-E41 its q2 := 0 clamp in the J1 band.
    let explained = [
        "E2", "E3", "E4", "E5", "E6", "E12", "E26", "E29", "E34", "E35", "E36", "E37", "E38",
        "E39", "E40", "E41",
    ];
    for extra in &tally.below_flip_extra {
        let id = extra.split(' ').next().unwrap_or_default();
        assert!(
            explained.contains(&id),
            "unexplained extra solution: {extra}"
        );
    }

    let Some(t) = table(test, "edge_cases.csv") else {
        return;
    };
    let tool = Tool::franka_hand();
    let limits = JointLimits::FER;
    let unreachable = [
        "E13", "E14", "E15", "E16", "E17", "E18", "E19", "E21", "E27", "E28", "E30", "E31", "E53",
    ];
    for row in &t.rows {
        let id = t.text(row, "id");
        let qsrc = t.q(row, "qsrc_");
        let q7 = t.num(row, "q7_in");
        let qa = t.q(row, "qa_");
        let sols = analytic_ik::solve(&to_iso(&t.pose(row, "ee_")), q7, &tool, &limits, &qa)
            .expect("finite input");
        if unreachable.contains(&id) {
            assert!(
                sols.is_empty(),
                "{id}: expected no solution, got {}",
                sols.len()
            );
            continue;
        }
        // The source configuration comes back wherever it is a solution for this q7. At E33
        // (q2 = 0 exactly, q_actual[0] = source + 0.5) q1 is free and is taken from q_actual.
        if all_finite(&qsrc) && limits.contains(&qsrc) && qsrc[6] == q7 && id != "E33" {
            let err = sols
                .nearest(&qsrc)
                .map(|s| max_abs_diff(&s.q, &qsrc))
                .unwrap_or(f64::INFINITY);
            // Within 1e-6 rad of the flip, q4 is determined only to ~1e-9 by a pose in f64.
            let tol = if (qsrc[3] - ELBOW_FLIP).abs() <= 1e-6 {
                2e-9
            } else {
                1e-9
            };
            assert!(err <= tol, "{id}: source not recovered ({err:e})");
        }
        if id == "E33" {
            assert!(sols.any_shoulder_singular());
            for s in sols.iter().filter(|s| sols.is_shoulder_singular(s.case)) {
                assert_eq!(s.q[0], qa[0], "{id}: q1 not taken from q_actual");
            }
        }
    }
}

#[test]
fn ik_round_trips_every_golden_configuration() {
    let test = "ik_round_trips_every_golden_configuration";
    let Some(t) = table(test, "fk_golden.csv") else {
        return;
    };
    let tool = Tool::franka_hand();
    let mut worst = 0.0_f64;
    let mut reference_failures_fixed = 0;
    for row in &t.rows {
        let q = t.q(row, "q");
        let pose = t.pose(row, "ee_");
        let sols = analytic_ik::solve(&to_iso(&pose), q[6], &tool, &JointLimits::FER, &q)
            .expect("finite golden input");
        let nearest = sols
            .nearest(&q)
            .expect("the source configuration is a solution");
        let err = max_abs_diff(&nearest.q, &q);
        assert!(
            err < 1e-9,
            "row {}: round trip error {err:e}",
            t.text(row, "id")
        );
        assert_eq!(nearest.case, IkCase::of(&q));
        worst = worst.max(err);
        if t.num(row, "rt_ok_1e9") == 0.0 {
            reference_failures_fixed += 1;
        }
        let cc =
            analytic_ik::solve_case_consistent(&to_iso(&pose), q[6], &tool, &JointLimits::FER, &q)
                .expect("case-consistent solution exists");
        assert!(max_abs_diff(&cc.q, &q) < 1e-9);
    }
    eprintln!(
        "round trip over {} golden configurations: worst {worst:.3e} rad; {reference_failures_fixed} of them fail in the reference",
        t.rows.len()
    );
    assert_eq!(reference_failures_fixed, 38);
}

#[test]
fn case_consistent_ik_matches_the_reference_cc() {
    let test = "case_consistent_ik_matches_the_reference_cc";
    let Some(t) = table(test, "ik_golden.csv") else {
        return;
    };
    let tool = Tool::franka_hand();
    let limits = JointLimits::FER;
    let (mut same_case, mut cc_compared, mut above_flip_rows) = (0, 0, 0);
    let mut worst = 0.0_f64;
    for row in &t.rows {
        let id = t.text(row, "id");
        let cc_ref = t.q(row, "cc_q");
        let pose = to_iso(&t.pose(row, "ee_"));
        let qa = t.q(row, "qa_");
        let q7 = t.num(row, "q7_in");
        let ours = analytic_ik::solve_case_consistent(&pose, q7, &tool, &limits, &qa);
        if IkCase::of(&qa).elbow == Elbow::AboveFlip {
            // The reference always answers with the bent elbow; we keep q_actual's elbow.
            above_flip_rows += 1;
            if let Ok(s) = ours {
                assert_eq!(s.case.elbow, Elbow::AboveFlip, "{id}");
            }
        }
        if !all_finite(&cc_ref) || t.num(row, "cc_pose_err") > 1e-9 {
            continue;
        }
        // The reference's wrist/shoulder choice is our IkCase::of(q_actual) with the bent elbow.
        let case = IkCase {
            elbow: Elbow::BelowFlip,
            ..IkCase::of(&qa)
        };
        let sols = analytic_ik::solve(&pose, q7, &tool, &limits, &qa).expect("finite input");
        let same = sols.get(case).expect("the reference's case exists");
        let d = max_abs_diff(same, &cc_ref);
        assert!(d <= joint_tolerance(&cc_ref), "{id}: {d:e}");
        worst = worst.max(d);
        same_case += 1;
        if IkCase::of(&qa).elbow == Elbow::BelowFlip {
            let s = ours.expect("case-consistent solution");
            assert_eq!(&s.q, same, "{id}");
            cc_compared += 1;
        }
    }
    eprintln!(
        "CC: case choice equal to the reference in {same_case} rows (worst {worst:.3e} rad), \
         CC output equal in {cc_compared}; {above_flip_rows} rows have q_actual above the flip"
    );
    assert!(same_case > 300 && cc_compared > 250);
}
