//! Each rule of the episode logic on hand-made observation sequences.

use bilbo_episode::{
    Action, ElongationCheck, Episode, EpisodeError, EpisodeSettings, Mode, Observation,
    ObservationError, Outcome, RangeEnd, Reason, Stage, Step, TargetCheck,
};

const RANGE: (f64, f64) = (0.30, 0.45);

fn obs(area: f64, volume: f64, e: f64, d: f64) -> Observation {
    Observation {
        area_ratio: Some(area),
        volume_ratio: Some(volume),
        elongation: Some(e),
        gripper_distance_m: d,
    }
}

/// Closed bag (area and volume far below target).
fn closed(d: f64) -> Observation {
    obs(0.2, 0.3, 0.5, d)
}

fn episode(mode: Mode) -> Episode {
    Episode::new(mode, &EpisodeSettings::default(), RANGE).expect("valid set-up")
}

fn refine(delta_m: f64, reason: Reason) -> Step {
    Step::Act {
        action: Action::Refine { delta_m },
        reason,
    }
}

fn fling() -> Step {
    Step::Act {
        action: Action::Fling,
        reason: Reason::NotOpen,
    }
}

fn delta_of(step: &Step) -> f64 {
    match step {
        Step::Act {
            action: Action::Refine { delta_m },
            ..
        } => *delta_m,
        other => panic!("not a refinement: {other:?}"),
    }
}

// ---------------------------------------------------------------- dynamic-only

#[test]
fn dynamic_only_flings_until_open() {
    let mut ep = episode(Mode::DynamicOnly);
    assert_eq!(ep.stage(), Stage::Dynamic);
    assert_eq!(ep.decide(&closed(0.38)), fling());
    assert_eq!(ep.decide(&obs(0.65, 0.5, 0.5, 0.38)), fling()); // volume short
    assert_eq!(ep.decide(&obs(0.5, 0.9, 0.5, 0.38)), fling()); // area short
    assert_eq!(
        ep.decide(&obs(0.6, 0.7, 0.5, 0.38)), // exactly on both targets counts as open
        Step::Done(Outcome::Succeeded)
    );
    assert_eq!(ep.actions_done(), 3);
    assert_eq!(ep.decisions().len(), 4);
    let v = ep.decisions()[1].verdicts.unwrap();
    assert_eq!(
        (v.area, v.volume, v.open),
        (TargetCheck::Met, TargetCheck::Below, false)
    );
    // Dynamic-only never refines, even though E is far from round.
    assert!(ep.decisions().iter().all(|d| d.stage == Stage::Dynamic));
}

#[test]
fn dynamic_only_stops_after_ten_flings() {
    let mut ep = episode(Mode::DynamicOnly);
    for i in 0..10 {
        assert_eq!(ep.decide(&closed(0.38)), fling(), "fling {i}");
    }
    assert_eq!(ep.decide(&closed(0.38)), Step::Done(Outcome::BudgetSpent));
    assert_eq!(ep.actions_done(), 10);
    assert_eq!(ep.decisions().len(), 11);
}

#[test]
fn the_tenth_fling_may_still_succeed() {
    let mut ep = episode(Mode::DynamicOnly);
    for _ in 0..10 {
        ep.decide(&closed(0.38));
    }
    assert_eq!(
        ep.decide(&obs(0.8, 0.8, 1.0, 0.38)),
        Step::Done(Outcome::Succeeded)
    );
}

#[test]
fn an_open_bag_needs_no_fling() {
    let mut ep = episode(Mode::DynamicOnly);
    assert_eq!(
        ep.decide(&obs(0.9, 0.9, 0.5, 0.38)),
        Step::Done(Outcome::Succeeded)
    );
    assert_eq!(ep.actions_done(), 0);
}

#[test]
fn undefined_area_or_volume_counts_as_not_open() {
    let mut ep = episode(Mode::DynamicOnly);
    let mut o = obs(0.9, 0.9, 1.0, 0.38);
    o.area_ratio = None;
    assert_eq!(ep.decide(&o), fling());
    let mut o = obs(0.9, 0.9, 1.0, 0.38);
    o.volume_ratio = None;
    assert_eq!(ep.decide(&o), fling());
    let v = ep.decisions()[1].verdicts.unwrap();
    assert_eq!(v.volume, TargetCheck::Undefined);
    assert!(!v.open);
}

#[test]
fn the_dynamic_stage_ignores_the_gripper_distance() {
    // A fling starts from its own start pose: the distance before it does not matter.
    let mut ep = episode(Mode::DynamicOnly);
    assert_eq!(ep.decide(&closed(0.9)), fling());
}

// ---------------------------------------------------------------- BILBO

#[test]
fn bilbo_flings_until_open_then_refines_until_round() {
    let mut ep = episode(Mode::Bilbo);
    assert_eq!(ep.decide(&closed(0.38)), fling());
    assert_eq!(ep.decide(&closed(0.38)), fling());
    assert_eq!(ep.stage(), Stage::Dynamic);
    // Open, elongated along x (E < 0.8): closer.
    let s = ep.decide(&obs(0.7, 0.8, 0.6, 0.38));
    assert_eq!(s, refine(-0.01, Reason::ElongatedAlongX));
    assert_eq!(ep.stage(), Stage::Refinement);
    assert_eq!(ep.decisions()[2].stage, Stage::Refinement);
    assert!((ep.decisions()[2].target_distance_m.unwrap() - 0.37).abs() < 1e-15);
    // Still along x.
    assert_eq!(
        ep.decide(&obs(0.7, 0.8, 0.75, 0.37)),
        refine(-0.01, Reason::ElongatedAlongX)
    );
    // Round enough: |1 - 0.85| <= 0.2.
    assert_eq!(
        ep.decide(&obs(0.7, 0.8, 0.85, 0.36)),
        Step::Done(Outcome::Succeeded)
    );
    assert_eq!(ep.actions_done(), 4);
    assert_eq!(ep.decisions().len(), 5);
}

#[test]
fn elongated_along_y_moves_the_grippers_apart() {
    let mut ep = episode(Mode::Bilbo);
    assert_eq!(
        ep.decide(&obs(0.7, 0.8, 1.5, 0.38)),
        refine(0.01, Reason::ElongatedAlongY)
    );
}

#[test]
fn an_open_and_round_bag_succeeds_without_action() {
    let mut ep = episode(Mode::Bilbo);
    assert_eq!(
        ep.decide(&obs(0.7, 0.8, 1.1, 0.38)),
        Step::Done(Outcome::Succeeded)
    );
    assert_eq!(ep.actions_done(), 0);
}

#[test]
fn the_tolerance_edges_count_as_round() {
    for e in [0.8, 1.2] {
        let mut ep = episode(Mode::Bilbo);
        let s = ep.decide(&obs(0.7, 0.8, e, 0.38));
        assert_eq!(s, Step::Done(Outcome::Succeeded), "E = {e}");
        assert_eq!(
            ep.decisions()[0].verdicts.unwrap().elongation,
            ElongationCheck::Round
        );
    }
}

#[test]
fn a_step_that_closes_the_bag_is_reversed_and_ends_the_refinement() {
    let mut ep = episode(Mode::Bilbo);
    let first = ep.decide(&obs(0.7, 0.8, 0.6, 0.38));
    assert_eq!(first, refine(-0.01, Reason::ElongatedAlongX));
    // The area fell below its target: undo exactly.
    let back = ep.decide(&obs(0.55, 0.8, 0.7, 0.37));
    assert_eq!(back, refine(0.01, Reason::Reversal));
    assert_eq!(delta_of(&back), -delta_of(&first));
    assert_eq!(ep.actions_done(), 2, "the reversal is an action and counts");
    // Whatever comes next, the refinement is over.
    assert_eq!(
        ep.decide(&obs(0.7, 0.8, 0.6, 0.38)),
        Step::Done(Outcome::RefinementEndedByReversal)
    );
}

#[test]
fn a_volume_drop_or_an_undefined_area_after_a_step_is_reversed_too() {
    let mut ep = episode(Mode::Bilbo);
    ep.decide(&obs(0.7, 0.8, 1.4, 0.38));
    assert_eq!(
        ep.decide(&obs(0.7, 0.6, 1.3, 0.39)),
        refine(-0.01, Reason::Reversal)
    );

    let mut ep = episode(Mode::Bilbo);
    ep.decide(&obs(0.7, 0.8, 1.4, 0.38));
    let mut o = obs(0.7, 0.8, 1.3, 0.39);
    o.area_ratio = None;
    assert_eq!(ep.decide(&o), refine(-0.01, Reason::Reversal));
}

#[test]
fn a_reversal_undoes_a_shortened_step_exactly() {
    let mut ep = episode(Mode::Bilbo);
    // 0.4405 + 0.01 passes 0.45 by 0.5 mm (within the 1 mm tolerance): shortened to 0.0095.
    let first = ep.decide(&obs(0.7, 0.8, 1.5, 0.4405));
    let delta = delta_of(&first);
    assert_eq!(delta, 0.45 - 0.4405);
    assert_eq!(ep.decisions()[0].target_distance_m, Some(0.45));
    let back = ep.decide(&obs(0.3, 0.8, 1.3, 0.45));
    assert_eq!(delta_of(&back), -delta);
}

#[test]
fn bilbo_counts_flings_and_steps_in_one_budget() {
    let mut ep = episode(Mode::Bilbo);
    for _ in 0..18 {
        assert_eq!(ep.decide(&closed(0.38)), fling());
    }
    assert_eq!(
        ep.decide(&obs(0.7, 0.8, 0.5, 0.38)),
        refine(-0.01, Reason::ElongatedAlongX)
    );
    assert_eq!(
        ep.decide(&obs(0.7, 0.8, 0.6, 0.37)),
        refine(-0.01, Reason::ElongatedAlongX)
    );
    assert_eq!(ep.actions_done(), 20);
    assert_eq!(
        ep.decide(&obs(0.7, 0.8, 0.7, 0.36)),
        Step::Done(Outcome::BudgetSpent)
    );
}

#[test]
fn bilbo_spends_its_budget_on_flings_when_the_bag_never_opens() {
    let mut ep = episode(Mode::Bilbo);
    for _ in 0..20 {
        assert_eq!(ep.decide(&closed(0.38)), fling());
    }
    assert_eq!(ep.decide(&closed(0.38)), Step::Done(Outcome::BudgetSpent));
}

#[test]
fn no_reversal_without_budget() {
    let mut ep = episode(Mode::Bilbo);
    for _ in 0..19 {
        ep.decide(&closed(0.38));
    }
    ep.decide(&obs(0.7, 0.8, 0.5, 0.38)); // the 20th action, a step
    assert_eq!(
        ep.decide(&obs(0.4, 0.8, 0.6, 0.37)),
        Step::Done(Outcome::BudgetSpent)
    );
    assert_eq!(ep.actions_done(), 20);
}

#[test]
fn bilbo_stops_at_the_distance_limit() {
    let mut ep = episode(Mode::Bilbo);
    // 0.305 - 0.01 passes 0.30 by 5 mm (> 1 mm tolerance).
    assert_eq!(
        ep.decide(&obs(0.7, 0.8, 0.5, 0.305)),
        Step::Done(Outcome::DistanceLimitReached)
    );
    let mut ep = episode(Mode::Bilbo);
    assert_eq!(
        ep.decide(&obs(0.7, 0.8, 1.5, 0.45)),
        Step::Done(Outcome::DistanceLimitReached)
    );
}

#[test]
fn a_step_within_the_tolerance_of_the_edge_is_shortened_onto_it() {
    let mut ep = episode(Mode::Bilbo);
    let s = ep.decide(&obs(0.7, 0.8, 0.5, 0.3095));
    assert_eq!(delta_of(&s), 0.30 - 0.3095);
    assert_eq!(ep.decisions()[0].target_distance_m, Some(0.30));
}

#[test]
fn an_undefined_elongation_ends_the_refinement() {
    let mut ep = episode(Mode::Bilbo);
    let mut o = obs(0.7, 0.8, 1.0, 0.38);
    o.elongation = None;
    assert_eq!(ep.decide(&o), Step::Done(Outcome::ElongationUndefined));
    // ... but does not stop a fling: the dynamic stage does not need E.
    let mut ep = episode(Mode::Bilbo);
    let mut o = closed(0.38);
    o.elongation = None;
    assert_eq!(ep.decide(&o), fling());
}

#[test]
fn grippers_outside_the_range_stop_the_refinement() {
    let mut ep = episode(Mode::Bilbo);
    let s = ep.decide(&obs(0.7, 0.8, 0.5, 0.47));
    assert!(matches!(
        s,
        Step::Done(Outcome::InvalidObservation(
            ObservationError::DistanceOutsideRange { .. }
        ))
    ));
    // Within the tolerance of an edge is fine (and the step goes back inside).
    let mut ep = episode(Mode::Bilbo);
    assert_eq!(
        ep.decide(&obs(0.7, 0.8, 0.5, 0.4505)),
        refine(-0.01, Reason::ElongatedAlongX)
    );
}

// ---------------------------------------------------------------- refine-only

#[test]
fn refine_only_refines_from_the_start() {
    let mut ep = episode(Mode::RefineOnly);
    assert_eq!(ep.stage(), Stage::Refinement);
    assert_eq!(
        ep.decide(&closed(0.38)),
        refine(-0.01, Reason::ElongatedAlongX)
    );
    assert_eq!(
        ep.decide(&obs(0.2, 0.3, 1.6, 0.37)),
        refine(0.01, Reason::ElongatedAlongY)
    );
}

#[test]
fn refine_only_steps_back_instead_of_passing_a_limit() {
    let mut ep = episode(Mode::RefineOnly);
    // Wants +1 cm from 0.445: past 0.45 by 5 mm -> -1 cm instead.
    assert_eq!(
        ep.decide(&obs(0.2, 0.3, 1.6, 0.445)),
        refine(-0.01, Reason::SteppedBackFromLimit { end: RangeEnd::Max })
    );
    // Wants -1 cm from 0.302: past 0.30 -> +1 cm.
    assert_eq!(
        ep.decide(&obs(0.2, 0.3, 0.5, 0.302)),
        refine(0.01, Reason::SteppedBackFromLimit { end: RangeEnd::Min })
    );
}

#[test]
fn refine_only_ends_when_the_bag_opens() {
    let mut ep = episode(Mode::RefineOnly);
    ep.decide(&closed(0.38));
    assert_eq!(
        ep.decide(&obs(0.65, 0.75, 0.5, 0.37)),
        Step::Done(Outcome::Succeeded)
    );
}

#[test]
fn refine_only_never_reverses() {
    // Only a step that closes an *open* bag is reversed; refine-only never has an open bag
    // before a step. A metric that was met alone and drops is not reversed.
    let mut ep = episode(Mode::RefineOnly);
    ep.decide(&obs(0.2, 0.9, 0.5, 0.38)); // volume met, area not
    assert_eq!(
        ep.decide(&obs(0.2, 0.3, 0.5, 0.37)),
        refine(-0.01, Reason::ElongatedAlongX)
    );
}

#[test]
fn refine_only_ends_when_round_but_closed() {
    let mut ep = episode(Mode::RefineOnly);
    assert_eq!(
        ep.decide(&obs(0.2, 0.3, 1.0, 0.38)),
        Step::Done(Outcome::RoundButNotOpen)
    );
}

#[test]
fn refine_only_has_twenty_actions() {
    let mut ep = episode(Mode::RefineOnly);
    let mut d = 0.38;
    for i in 0..20 {
        let s = ep.decide(&obs(0.2, 0.3, 0.5, d));
        d += delta_of(&s);
        assert!((RANGE.0..=RANGE.1).contains(&d), "step {i}: {d}");
    }
    assert_eq!(
        ep.decide(&obs(0.2, 0.3, 0.5, d)),
        Step::Done(Outcome::BudgetSpent)
    );
}

#[test]
fn a_range_too_narrow_for_either_direction_ends_refine_only() {
    let settings = EpisodeSettings::default();
    let mut ep = Episode::new(Mode::RefineOnly, &settings, (0.30, 0.315)).unwrap();
    // From the middle, both 1 cm steps leave the 1.5 cm range by more than 1 mm.
    assert_eq!(
        ep.decide(&obs(0.2, 0.3, 0.5, 0.3075)),
        Step::Done(Outcome::DistanceLimitReached)
    );
}

// ---------------------------------------------------------------- bad input and the end

#[test]
fn invalid_observations_end_the_episode_with_the_reason() {
    let cases: [(Observation, &str); 5] = [
        (obs(f64::NAN, 0.8, 1.0, 0.38), "area_ratio"),
        (obs(0.7, f64::INFINITY, 1.0, 0.38), "volume_ratio"),
        (obs(0.7, 0.8, -0.1, 0.38), "elongation"),
        (obs(-0.7, 0.8, 1.0, 0.38), "area_ratio"),
        (obs(0.7, 0.8, 1.0, f64::NAN), "gripper_distance_m"),
    ];
    for (o, field) in cases {
        for mode in Mode::ALL {
            let mut ep = episode(mode);
            let Step::Done(Outcome::InvalidObservation(e)) = ep.decide(&o) else {
                panic!("{mode}: {o:?} was accepted");
            };
            assert!(e.to_string().contains(field), "{e}");
            assert_eq!(ep.decisions().len(), 1);
            assert!(ep.decisions()[0].verdicts.is_none());
            assert_eq!(ep.actions_done(), 0);
        }
    }
}

#[test]
fn after_the_end_the_outcome_repeats_and_nothing_is_recorded() {
    let mut ep = episode(Mode::DynamicOnly);
    ep.decide(&obs(0.9, 0.9, 1.0, 0.38));
    for _ in 0..3 {
        assert_eq!(ep.decide(&closed(0.38)), Step::Done(Outcome::Succeeded));
    }
    assert_eq!(ep.decisions().len(), 1);
    assert_eq!(ep.actions_done(), 0);
    assert_eq!(ep.outcome(), Some(&Outcome::Succeeded));
}

#[test]
fn the_record_line_names_the_decision_and_its_metrics() {
    let mut ep = episode(Mode::Bilbo);
    let mut o = obs(0.71, 0.8, 0.62, 0.38);
    o.volume_ratio = Some(0.804);
    ep.decide(&o);
    let line = ep.decisions()[0].to_string();
    assert_eq!(
        line,
        "#0 refinement: refine -0.0100 m (elongated along x); area 0.710, volume 0.804, \
         E 0.620, d 0.3800 m"
    );
    let json = serde_json::to_value(&ep.decisions()[0]).unwrap();
    assert_eq!(json["step"]["kind"], "act");
    assert_eq!(json["step"]["action"]["delta_m"], -0.01);
    assert_eq!(json["verdicts"]["elongation"], "along_x");
}

// ---------------------------------------------------------------- settings and set-up

#[test]
fn the_defaults_are_the_papers() {
    let s = EpisodeSettings::default();
    assert_eq!(
        (
            s.max_actions_dynamic_only,
            s.max_actions_refine_only,
            s.max_actions_bilbo
        ),
        (10, 20, 20)
    );
    assert_eq!(
        (
            s.open_area_ratio,
            s.open_volume_ratio,
            s.elongation_tolerance
        ),
        (0.6, 0.7, 0.2)
    );
    assert_eq!(s.step_m, 0.01);
    assert_eq!((s.settle_time_s, s.settled_frames), (1.0, 12));
    assert_eq!((s.settled_timeout_s, s.max_marker_age_s), (10.0, 0.5));
    assert_eq!(
        (s.settled_timeout_ns(), s.max_marker_age_ns()),
        (10_000_000_000, 500_000_000)
    );
    s.validate().unwrap();
    assert_eq!(Mode::Bilbo.budget(&s), 20);
}

#[test]
fn settings_read_from_toml_with_defaults_and_reject_unknown_keys() {
    let s: EpisodeSettings = toml::from_str("step_m = 0.005\nmax_actions_bilbo = 30\n").unwrap();
    assert_eq!(s.step_m, 0.005);
    assert_eq!(s.max_actions_bilbo, 30);
    assert_eq!(s.max_actions_dynamic_only, 10);
    let e = toml::from_str::<EpisodeSettings>("step_cm = 1\n").unwrap_err();
    assert!(e.to_string().contains("step_cm"), "{e}");
    let back: EpisodeSettings =
        toml::from_str(&toml::to_string(&EpisodeSettings::default()).unwrap()).unwrap();
    assert_eq!(back, EpisodeSettings::default());
}

#[test]
fn every_bad_setting_is_named() {
    type Edit = fn(&mut EpisodeSettings);
    let cases: [(Edit, &str); 17] = [
        (
            |s| s.max_actions_dynamic_only = 0,
            "max_actions_dynamic_only",
        ),
        (
            |s| s.max_actions_refine_only = 5000,
            "max_actions_refine_only",
        ),
        (|s| s.max_actions_bilbo = 0, "max_actions_bilbo"),
        (|s| s.open_area_ratio = 60.0, "open_area_ratio"),
        (|s| s.open_volume_ratio = f64::NAN, "open_volume_ratio"),
        (|s| s.open_volume_ratio = 0.0, "open_volume_ratio"),
        (|s| s.elongation_tolerance = 1.0, "elongation_tolerance"),
        (|s| s.step_m = 1.0, "step_m"),
        (|s| s.step_m = -0.01, "step_m"),
        (|s| s.distance_tolerance_m = 0.006, "distance_tolerance_m"),
        (|s| s.settle_time_s = -1.0, "settle_time_s"),
        (|s| s.settled_frames = 0, "settled_frames"),
        (|s| s.settled_frames = 241, "settled_frames"),
        (|s| s.settled_timeout_s = 0.0, "settled_timeout_s"),
        (|s| s.settled_timeout_s = 10_000.0, "settled_timeout_s"),
        (|s| s.max_marker_age_s = f64::NAN, "max_marker_age_s"),
        (|s| s.max_marker_age_s = -0.5, "max_marker_age_s"),
    ];
    for (edit, key) in cases {
        let mut s = EpisodeSettings::default();
        edit(&mut s);
        let e = s.validate().unwrap_err();
        let EpisodeError::InvalidSetting { key: k, .. } = &e else {
            panic!("{e:?}");
        };
        assert_eq!(*k, key);
        assert!(
            e.to_string().starts_with(&format!("episode.{key} = ")),
            "{e}"
        );
        assert!(Episode::new(Mode::Bilbo, &s, RANGE).is_err());
    }
}

#[test]
fn bad_distance_ranges_are_refused() {
    let s = EpisodeSettings::default();
    for range in [
        (0.45, 0.30),
        (0.3, 0.3),
        (f64::NAN, 0.4),
        (0.3, f64::INFINITY),
        (-0.1, 0.4),
        (0.30, 0.305),
    ] {
        let e = Episode::new(Mode::Bilbo, &s, range).unwrap_err();
        assert!(
            matches!(e, EpisodeError::InvalidDistanceRange { .. }),
            "{range:?}: {e}"
        );
    }
}

#[test]
fn mode_names() {
    for m in Mode::ALL {
        assert_eq!(Mode::from_name(m.name()), Some(m));
        let json = serde_json::to_string(&m).unwrap();
        assert_eq!(json, format!("\"{}\"", m.name()));
    }
    assert_eq!(Mode::from_name("dynamic-only"), Some(Mode::DynamicOnly));
    assert_eq!(Mode::from_name("refine-only"), Some(Mode::RefineOnly));
    assert_eq!(Mode::from_name("fling"), None);
}
