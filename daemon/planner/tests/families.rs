//! The planner on seeded families of ordinary inputs (`bilbo-families`): every case must give
//! every method a plan that passes its arm's own robot limits. The larger sweep with printed
//! rates is `examples/family_sweep.rs`; these are fixed seeds, so a failure names a case that
//! reproduces.
#![allow(clippy::unwrap_used)]

mod common;

use bilbo_families::{
    TakeCase, joint_demo_family, one_change_variants, take_family, write_variant,
};
use bilbo_mocap::{DEFAULT_MAX_GAP_FRAMES, RigidBodyOptions, read_motive_csv};
use bilbo_motion_planning::{PlanError, joint_demos_from_motive};
use common::families::{METHODS, Outcome, run_joint_case, run_take_case, summarise};
use rayon::prelude::*;

fn assert_all_pass(family: &str, outcomes: &[Outcome]) {
    let text = summarise(family, outcomes);
    eprint!("{text}");
    assert!(outcomes.iter().all(|o| o.failure.is_none()), "{text}");
}

#[test]
fn ordinary_joint_demonstrations_plan_with_every_method() {
    let config = bilbo_config::defaults().unwrap();
    let envelope = config.planner_envelopes().0;
    let cases = joint_demo_family(20261223, 10, &envelope);
    let outcomes: Vec<_> = cases
        .par_iter()
        .flat_map_iter(|c| METHODS.iter().map(|&m| run_joint_case(c, m, &config)))
        .collect();
    assert_all_pass("joint demos", &outcomes);
}

/// A TC-DMP plan near the position limits, where the FR3's velocity curve binds: the law used
/// to bound each velocity by the curve at the position it starts from only, and the verifier,
/// which checks both positions a backward difference spans, found it 4e-4 rad/s over.
#[test]
fn tc_dmp_keeps_the_velocity_curve_at_both_ends_of_each_step() {
    let config = bilbo_config::defaults().unwrap();
    let envelope = config.planner_envelopes().0;
    let cases = joint_demo_family(2026, 60, &envelope);
    let case = cases.iter().find(|c| c.name == "joint-2026-54").unwrap();
    let outcome = run_joint_case(case, bilbo_config::Method::Tc, &config);
    assert!(outcome.failure.is_none(), "{:?}", outcome.failure);
}

/// A joint demonstration for which no γ_a keeps TC-DMP's acceleration within the limits at the
/// demonstration's own time scale (acceleration −10.76 against 9.8 rad/s² at 2.046 s, at every
/// γ_a up to 20): the search is run again with a longer nominal τ0, and the plan says so.
#[test]
fn tc_dmp_slows_the_nominal_time_scale_where_no_gamma_a_keeps_the_acceleration() {
    let config = bilbo_config::defaults().unwrap();
    let envelope = config.planner_envelopes().0;
    let cases = joint_demo_family(2026, 60, &envelope);
    let case = cases.iter().find(|c| c.name == "joint-2026-11").unwrap();
    let outcome = run_joint_case(case, bilbo_config::Method::Tc, &config);
    eprintln!("{}: {:?}", case.name, outcome.warnings);
    assert!(outcome.failure.is_none(), "{:?}", outcome.failure);
    assert!(
        outcome
            .warnings
            .iter()
            .any(|w| w.contains("nominal duration was made")),
        "{:?}",
        outcome.warnings
    );
}

/// The FR3 curve kept at positions ahead of the plan (`limits.curve_tracking_rad`): with an
/// allowance of 0.1 rad every method's plan of a case that rides the curve near the limits is
/// within the robot's curve 0.1 rad ahead of every planned position; planned without the
/// allowance, some method's plan of it is not, so the allowance is what keeps it.
#[test]
fn plans_keep_the_velocity_curve_up_to_the_tracking_allowance_ahead_of_the_plan() {
    let defaults = bilbo_config::defaults().unwrap();
    let cases = joint_demo_family(2026, 60, &defaults.planner_envelopes().0);
    let case = cases.iter().find(|c| c.name == "joint-2026-54").unwrap();
    let mut ahead = defaults.clone();
    ahead.limits.curve_tracking_rad = 0.1;
    let mut unaware = defaults.clone();
    unaware.limits.curve_tracking_rad = 0.0;
    let tracked = ahead.tracked_arm_limits().1;
    let mut refused_unaware = Vec::new();
    for method in METHODS {
        let outcome = run_joint_case(case, method, &ahead);
        assert!(
            outcome.failure.is_none(),
            "{method:?}: {:?}",
            outcome.failure
        );
        let plan = bilbo_motion_planning::plan_joint_demo(&case.demo, method, &unaware).unwrap();
        let rest = bilbo_motion_planning::rest_tolerance(&unaware);
        if let Some(v) = bilbo_trajectory::verify(&plan.trajectory.positions, &tracked, rest, None)
            .first_violation
        {
            refused_unaware.push(format!("{method:?}: {v}"));
        }
    }
    eprintln!("planned without the allowance, refused 0.1 rad ahead: {refused_unaware:?}");
    assert!(
        !refused_unaware.is_empty(),
        "the case does not ride the curve"
    );
}

fn source_take(test: &str) -> Option<(bilbo_mocap::RigidBodyRecording, [String; 2])> {
    let path = bilbo_testdata::data_file(test, "bilbo-demo/10l_bag_flip.csv")?;
    let config = bilbo_config::defaults().unwrap();
    let names = [
        config.demonstration.left_body.clone(),
        config.demonstration.right_body.clone(),
    ];
    Some((
        read_motive_csv(&path, &RigidBodyOptions::bodies(names.clone())).unwrap(),
        names,
    ))
}

#[test]
fn takes_changed_one_way_plan_with_every_method() {
    let Some((source, names)) = source_take("takes_changed_one_way_plan_with_every_method") else {
        return;
    };
    let names = [names[0].as_str(), names[1].as_str()];
    let config = bilbo_config::defaults().unwrap();
    let dir = tempfile::tempdir().unwrap();
    // The one-change variants that a sample-by-sample IK (and a window in samples) failed on;
    // the sweep example runs all of them.
    let broke_before = [
        "faster-1.3",
        "faster-1.5",
        "slower-0.6",
        "larger-1.15",
        "turned-15-positions-only",
        "turned-20",
        "export-240",
        "export-360",
    ];
    let cases: Vec<TakeCase> = one_change_variants(DEFAULT_MAX_GAP_FRAMES)
        .into_iter()
        .filter(|(name, _)| broke_before.contains(name))
        .map(|(name, variant)| TakeCase {
            name: name.to_string(),
            csv: write_variant(&source, names, &variant, 5).unwrap(),
            variant,
        })
        .collect();
    let outcomes: Vec<_> = cases
        .par_iter()
        .flat_map_iter(|c| {
            METHODS
                .iter()
                .map(|&m| run_take_case(c, m, &config, dir.path()))
        })
        .collect();
    assert_all_pass("takes, one change each", &outcomes);
}

#[test]
fn random_takes_plan_with_every_method() {
    let Some((source, names)) = source_take("random_takes_plan_with_every_method") else {
        return;
    };
    let names = [names[0].as_str(), names[1].as_str()];
    let config = bilbo_config::defaults().unwrap();
    let dir = tempfile::tempdir().unwrap();
    let cases = take_family(&source, names, 77, 4, DEFAULT_MAX_GAP_FRAMES).unwrap();
    let outcomes: Vec<_> = cases
        .par_iter()
        .flat_map_iter(|c| {
            METHODS
                .iter()
                .map(|&m| run_take_case(c, m, &config, dir.path()))
        })
        .collect();
    assert_all_pass("takes, random", &outcomes);
}

#[test]
fn a_take_out_of_reach_is_fitted_and_reported() {
    // The left arm's base 20 cm further along y than the take was placed for: as recorded,
    // the left hand's path leaves that arm's workspace; the fit must bring it back and say how.
    let Some(path) = bilbo_testdata::data_file(
        "a_take_out_of_reach_is_fitted_and_reported",
        "bilbo-demo/10l_bag_flip.csv",
    ) else {
        return;
    };
    // The left arm's base 20 cm further along y than the take was placed for: as recorded,
    // the left hand's path leaves that arm's workspace; the fit must bring it back.
    let mut config = bilbo_config::defaults().unwrap();
    config.demonstration.frames.left_base_in_world.translation_m[1] += 0.2;
    let mut no_fit = config.clone();
    no_fit.ik.workspace_fit = false;
    let refused = joint_demos_from_motive(&path, &no_fit);
    assert!(
        matches!(refused, Err(PlanError::Kinematics { .. })),
        "without the fit the take must fail: {:?}",
        refused.map(|d| d.summary)
    );
    let demos = joint_demos_from_motive(&path, &config).unwrap();
    let fit = demos.summary.fit.as_ref().expect("a fit is reported");
    assert!(fit.reason.contains("cannot follow"), "{fit:?}");
    let moved = fit.translation_m.iter().map(|v| v * v).sum::<f64>().sqrt();
    assert!(
        moved > 0.0 || fit.rotation_deg != 0.0 || fit.scale < 1.0,
        "{fit:?}"
    );
}

#[test]
fn a_take_no_fit_can_bring_within_reach_is_refused_with_the_sample_and_arm() {
    let Some(path) = bilbo_testdata::data_file(
        "a_take_no_fit_can_bring_within_reach_is_refused_with_the_sample_and_arm",
        "bilbo-demo/10l_bag_flip.csv",
    ) else {
        return;
    };
    // The left arm 1.5 m further away: nothing brings the take within its reach. Either the
    // pipeline's reach check or the fit refuses it, naming the arm and the distance.
    let mut config = bilbo_config::defaults().unwrap();
    config.demonstration.frames.left_base_in_world.translation_m[0] -= 1.5;
    match joint_demos_from_motive(&path, &config) {
        Err(PlanError::NoFit(e)) => {
            let text = e.to_string();
            assert_eq!(e.arm, "left", "{text}");
            assert!(text.contains("at sample"), "{text}");
            assert!(e.distance_m > 1.0, "{text}");
        }
        Err(PlanError::Demonstration(
            e @ bilbo_demonstration::DemonstrationError::CentreOutOfReach { .. },
        )) => {
            let text = e.to_string();
            assert!(text.contains("left hand"), "{text}");
            assert!(text.contains("outside the reach"), "{text}");
        }
        other => panic!(
            "expected a refusal naming the arm, got {:?}",
            other.map(|d| d.summary)
        ),
    }
}
