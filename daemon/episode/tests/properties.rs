//! Properties of the episode logic over random settings, ranges and observation sequences.
//!
//! The "plant" here is exact: after a refinement action the next observed distance is the
//! commanded one, `d + delta` (what FK of the planned refinement move gives to 1e-6 m), and the
//! metrics are random, so every branch of the rules is taken.

use bilbo_episode::{
    Action, Episode, EpisodeSettings, Mode, Observation, Outcome, Reason, Stage, Step,
};
use proptest::prelude::*;

fn mode() -> impl Strategy<Value = Mode> {
    prop_oneof![
        Just(Mode::DynamicOnly),
        Just(Mode::RefineOnly),
        Just(Mode::Bilbo)
    ]
}

/// Settings with small budgets (so budgets run out) and varied steps and tolerances.
fn settings() -> impl Strategy<Value = EpisodeSettings> {
    (
        1u32..15,
        1u32..25,
        1u32..25,
        0.3f64..0.9,
        0.3f64..0.9,
        0.05f64..0.5,
        0.001f64..0.05,
        0.0f64..0.5,
    )
        .prop_map(
            |(dyn_only, refine_only, bilbo, area, volume, tol, step, dtol)| EpisodeSettings {
                max_actions_dynamic_only: dyn_only,
                max_actions_refine_only: refine_only,
                max_actions_bilbo: bilbo,
                open_area_ratio: area,
                open_volume_ratio: volume,
                elongation_tolerance: tol,
                step_m: step,
                distance_tolerance_m: dtol * step,
                ..EpisodeSettings::default()
            },
        )
}

/// A metric value: mostly defined, sometimes undefined.
fn metric(lo: f64, hi: f64) -> impl Strategy<Value = Option<f64>> {
    prop_oneof![8 => (lo..hi).prop_map(Some), 1 => Just(None)]
}

/// The metrics part of an observation (the distance comes from the simulated plant).
fn metrics() -> impl Strategy<Value = (Option<f64>, Option<f64>, Option<f64>)> {
    (metric(0.0, 1.2), metric(0.0, 1.2), metric(0.2, 2.5))
}

/// Runs an episode against an exact plant; returns the episode, every step returned and the
/// distance observed before each decision.
fn run(
    mode: Mode,
    settings: &EpisodeSettings,
    range: (f64, f64),
    start: f64,
    seq: &[(Option<f64>, Option<f64>, Option<f64>)],
) -> (Episode, Vec<Step>, Vec<f64>) {
    let mut ep = Episode::new(mode, settings, range).expect("valid set-up");
    let mut d = start;
    let mut steps = Vec::new();
    let mut distances = Vec::new();
    for &(area_ratio, volume_ratio, elongation) in seq {
        let obs = Observation {
            area_ratio,
            volume_ratio,
            elongation,
            gripper_distance_m: d,
        };
        distances.push(d);
        let step = ep.decide(&obs);
        steps.push(step.clone());
        match step {
            Step::Act {
                action: Action::Refine { delta_m },
                ..
            } => d += delta_m,
            Step::Act { .. } => {}
            Step::Done(_) => break,
        }
    }
    (ep, steps, distances)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    #[test]
    fn budget_range_reversal_and_records(
        mode in mode(),
        settings in settings(),
        min in 0.1f64..0.4,
        width_steps in 1.0f64..30.0,
        start_fraction in 0.0f64..=1.0,
        seq in proptest::collection::vec(metrics(), 1..60),
    ) {
        let range = (min, min + width_steps * settings.step_m);
        let start = range.0 + start_fraction * (range.1 - range.0);
        let (ep, steps, distances) = run(mode, &settings, range, start, &seq);
        let budget = mode.budget(&settings);

        // The budget is never exceeded, and every Act counted once.
        let acts = steps.iter().filter(|s| matches!(s, Step::Act { .. })).count() as u32;
        prop_assert!(acts <= budget, "{acts} actions > budget {budget}");
        prop_assert_eq!(ep.actions_done(), acts);

        // Every decision is recorded with the observation it was taken on.
        prop_assert_eq!(ep.decisions().len(), steps.len());
        for (i, (rec, step)) in ep.decisions().iter().zip(&steps).enumerate() {
            prop_assert_eq!(rec.index as usize, i);
            prop_assert_eq!(&rec.step, step);
            prop_assert_eq!(rec.observation.gripper_distance_m, distances[i]);
            prop_assert!(rec.verdicts.is_some());
            let is_refine = matches!(step, Step::Act { action: Action::Refine { .. }, .. });
            prop_assert_eq!(rec.target_distance_m.is_some(), is_refine);
        }

        // Mode and stage: dynamic-only never refines, refine-only never flings, BILBO never
        // flings once it refines.
        let mut refined = false;
        for (rec, step) in ep.decisions().iter().zip(&steps) {
            if let Step::Act { action, .. } = step {
                match action {
                    Action::Fling => {
                        prop_assert!(mode != Mode::RefineOnly);
                        prop_assert!(!refined, "a fling after refinement started");
                        prop_assert_eq!(rec.stage, Stage::Dynamic);
                    }
                    Action::Refine { .. } => {
                        prop_assert!(mode != Mode::DynamicOnly);
                        prop_assert_eq!(rec.stage, Stage::Refinement);
                        refined = true;
                    }
                }
            }
        }

        // A reversal exactly undoes the step before it, which was a (non-reversal) refinement
        // step taken on an open bag, and the decision after it ends the episode.
        for (i, step) in steps.iter().enumerate() {
            if let Step::Act { action: Action::Refine { delta_m }, reason: Reason::Reversal } = step {
                prop_assert!(i > 0);
                let Step::Act { action: Action::Refine { delta_m: previous }, reason } = &steps[i - 1]
                else {
                    return Err(TestCaseError::fail("a reversal not after a refinement step"));
                };
                prop_assert!(*reason != Reason::Reversal);
                prop_assert_eq!(*delta_m, -*previous);
                prop_assert!(ep.decisions()[i - 1].verdicts.is_some_and(|v| v.open));
                prop_assert!(!ep.decisions()[i].verdicts.is_some_and(|v| v.open));
                if let Some(next) = steps.get(i + 1) {
                    prop_assert_eq!(next, &Step::Done(Outcome::RefinementEndedByReversal));
                }
                prop_assert_eq!(mode, Mode::Bilbo);
            }
        }

        // Every commanded distance stays in the range (reversals return to a distance that was
        // observed in it).
        for rec in ep.decisions() {
            if let Some(t) = rec.target_distance_m {
                prop_assert!(
                    t >= range.0 - 1e-12 && t <= range.1 + 1e-12,
                    "target {t} outside {range:?}"
                );
            }
        }

        // The episode ends within budget + 1 decisions when the sequence is long enough.
        if seq.len() > budget as usize {
            prop_assert!(matches!(steps.last(), Some(Step::Done(_))), "no end after {} decisions", steps.len());
        }
        if let Some(Step::Done(outcome)) = steps.last() {
            prop_assert_eq!(ep.outcome(), Some(outcome));
            prop_assert!(!matches!(outcome, Outcome::InvalidObservation(_)));
        }
    }

    /// Any observation at all — NaN, infinities, negative, huge — gives a step, never a panic,
    /// and never an action on a non-finite or negative value.
    #[test]
    fn arbitrary_observations_never_panic(
        mode in mode(),
        seq in proptest::collection::vec(
            (
                proptest::option::of(proptest::num::f64::ANY),
                proptest::option::of(proptest::num::f64::ANY),
                proptest::option::of(proptest::num::f64::ANY),
                proptest::num::f64::ANY,
            ),
            1..40,
        ),
    ) {
        let mut ep = Episode::new(mode, &EpisodeSettings::default(), (0.3, 0.45))
            .expect("valid set-up");
        for (area_ratio, volume_ratio, elongation, gripper_distance_m) in seq {
            let obs = Observation { area_ratio, volume_ratio, elongation, gripper_distance_m };
            let bad = [area_ratio, volume_ratio, elongation]
                .iter()
                .flatten()
                .any(|v| !v.is_finite() || *v < 0.0)
                || !gripper_distance_m.is_finite();
            let step = ep.decide(&obs);
            if bad {
                prop_assert!(matches!(step, Step::Done(_)), "acted on {obs:?}");
            }
            if matches!(step, Step::Done(_)) {
                break;
            }
        }
        prop_assert!(ep.actions_done() <= ep.budget());
    }
}

/// The generator above reaches every outcome and every reason, so the properties are checked
/// on all branches of the rules (fixed seed: deterministic).
#[test]
fn the_generator_reaches_every_branch() {
    use proptest::strategy::ValueTree;
    use proptest::test_runner::{Config, TestRng, TestRunner};
    use std::collections::BTreeSet;

    let mut runner = TestRunner::new_with_rng(
        Config::default(),
        TestRng::deterministic_rng(proptest::test_runner::RngAlgorithm::ChaCha),
    );
    let strategy = (
        mode(),
        settings(),
        0.1f64..0.4,
        1.0f64..30.0,
        0.0f64..=1.0,
        proptest::collection::vec(metrics(), 1..60),
    );
    let mut outcomes = BTreeSet::new();
    let mut reasons = BTreeSet::new();
    for _ in 0..4000 {
        let (mode, settings, min, width, start, seq) =
            strategy.new_tree(&mut runner).expect("a value").current();
        let range = (min, min + width * settings.step_m);
        let start = range.0 + start * (range.1 - range.0);
        let (_, steps, _) = run(mode, &settings, range, start, &seq);
        for s in &steps {
            match s {
                Step::Act { reason, .. } => {
                    reasons.insert(format!("{reason:?}"));
                }
                Step::Done(o) => {
                    outcomes.insert(o.name());
                }
            }
        }
    }
    let expected_outcomes: BTreeSet<&str> = [
        "succeeded",
        "budget_spent",
        "refinement_ended_by_reversal",
        "distance_limit_reached",
        "round_but_not_open",
        "elongation_undefined",
    ]
    .into_iter()
    .collect();
    assert_eq!(outcomes, expected_outcomes);
    let expected_reasons: BTreeSet<String> = [
        "NotOpen",
        "ElongatedAlongX",
        "ElongatedAlongY",
        "SteppedBackFromLimit { end: Min }",
        "SteppedBackFromLimit { end: Max }",
        "Reversal",
    ]
    .into_iter()
    .map(String::from)
    .collect();
    assert_eq!(reasons, expected_reasons);
}
