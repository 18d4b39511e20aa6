//! The synchronised stop: from states a checked command stream really reaches (random moments of
//! random rsruckig motions, replayed through an FciChecker), the planned stop and the hold after
//! it pass an *independent* FciChecker against the arm's own limits; the worst-case duration
//! bounds the time-optimal one; the fallback ladder is used (and reported) when the configured
//! dynamics cannot stop in time; an impossible stop is an error, never a silent violation.
#![allow(clippy::unwrap_used)]

mod common;

use std::cell::RefCell;
use std::collections::BTreeMap;

use bilbo_config::{JOINTS, JointLimits, RobotModel};
use bilbo_control_core::CommandedState;
use bilbo_control_core::stop::{
    StopDynamics, StopError, StopPlanner, StopRung, common_stop_duration, ticks,
    worst_case_stop_duration,
};
use bilbo_trajectory::{DT, FciChecker, Joints};
use bilbo_trajectory::{RestTolerance, verify};
use common::{
    Target, approach, centre, check_continuation, checker_in_state, coast, hardest_brake_violates,
    plan_through, replay,
};
use proptest::prelude::*;
use proptest::test_runner::{Config, TestRunner};

fn both() -> (JointLimits, JointLimits) {
    (RobotModel::Fer.limits(), RobotModel::Fr3.limits())
}

fn sync_duration() -> f64 {
    let (l, r) = both();
    worst_case_stop_duration(&[&l, &r], StopDynamics::DEFAULT)
}

/// The checker after the longest prefix of `samples` (up to `cut`) that passes it: where a
/// streamer would be when it stops (at a random moment, or just before the first violation).
fn state_at<'a>(limits: &'a JointLimits, samples: &[Joints], cut: usize) -> FciChecker<'a> {
    let mut checker = FciChecker::at_rest(limits, &samples[0]);
    for (k, q) in samples.iter().enumerate().take(cut + 1) {
        let mut trial = checker.clone();
        let mut bad = false;
        trial.step(q, k, true, &mut |_| bad = true);
        if bad {
            break;
        }
        checker = trial;
    }
    checker
}

fn is_moving(c: &FciChecker<'_>) -> bool {
    !CommandedState::of(c).is_at_rest()
}

#[derive(Debug, Clone)]
struct Case {
    model: usize,
    start: [f64; JOINTS],
    target_q: [f64; JOINTS],
    target_v: [f64; JOINTS],
    target_a: [f64; JOINTS],
    fraction: f64,
    cut: f64,
}

fn cases() -> impl Strategy<Value = Case> {
    (
        0usize..3,
        prop::array::uniform7(-0.95f64..0.95),
        prop::array::uniform7(-0.98f64..0.98),
        prop::array::uniform7(-1.0f64..1.0),
        prop::array::uniform7(-1.0f64..1.0),
        0.3f64..0.98,
        0.0f64..1.0,
    )
        .prop_map(
            |(model, start, target_q, target_v, target_a, fraction, cut)| Case {
                model,
                start,
                target_q,
                target_v,
                target_a,
                fraction,
                cut,
            },
        )
}

/// The via state of a case, as fractions of the range and of the limits.
fn via(limits: &JointLimits, c: &Case) -> (Joints, Target) {
    let mid = centre(limits);
    let mut from = [0.0; JOINTS];
    let mut t = Target {
        q: [0.0; JOINTS],
        v: [0.0; JOINTS],
        a: [0.0; JOINTS],
    };
    for j in 0..JOINTS {
        let half = 0.5 * (limits.q_max[j] - limits.q_min[j]);
        from[j] = mid[j] + c.start[j] * half;
        t.q[j] = mid[j] + c.target_q[j] * half;
        t.v[j] = c.target_v[j] * c.fraction * limits.dq_max[j];
        // An acceleration the target velocity can still absorb within the jerk limit.
        let jerk = c.fraction * limits.dddq_max[j];
        let room = (c.fraction * limits.dq_max[j] - t.v[j].abs()).max(0.0);
        let a_cap = (2.0 * jerk * room)
            .sqrt()
            .min(c.fraction * limits.ddq_max[j]);
        t.a[j] = c.target_a[j] * a_cap;
    }
    (from, t)
}

/// An accepted plan of a case: rest at the start, through the via state, rest at the start
/// again; `None` when rsruckig finds no such motion or the verifier rejects it (the FR3 curve).
fn plan(limits: &JointLimits, c: &Case) -> Option<Vec<Joints>> {
    let (from, t) = via(limits, c);
    let p = plan_through(limits, &from, &[t], &from, c.fraction)?;
    verify(&p, limits, RestTolerance::default(), Some(&from))
        .passed()
        .then_some(p)
}

/// The unverified motion of a case: from rest straight to the via state (it may break the FR3
/// curve, which rsruckig does not know, or end in a state no stop can recover).
fn motion(limits: &JointLimits, c: &Case) -> Option<Vec<Joints>> {
    let (from, t) = via(limits, c);
    approach(limits, &from, &t, c.fraction)
}

#[test]
fn stops_from_random_reachable_states_pass_the_fci_check() {
    let models = [RobotModel::Fer, RobotModel::Fr3, RobotModel::Fr3_2025];
    let limits: Vec<JointLimits> = models.iter().map(|m| m.limits()).collect();
    let sync = sync_duration();
    let rungs: RefCell<BTreeMap<String, usize>> = RefCell::new(BTreeMap::new());
    let rejected = RefCell::new(0usize);
    let mut runner = TestRunner::new(Config {
        cases: 400,
        failure_persistence: None,
        ..Config::default()
    });
    runner
        .run(&cases(), |c| {
            let lim = &limits[c.model];
            let Some(samples) = plan(lim, &c) else {
                *rejected.borrow_mut() += 1;
                return Ok(());
            };
            let cut = (c.cut * (samples.len() - 1) as f64) as usize;
            let (checker, violation) = replay(lim, &samples[..=cut]);
            prop_assert!(violation.is_none());
            if !is_moving(&checker) {
                return Ok(());
            }
            let mut planner = StopPlanner::new(lim, StopDynamics::DEFAULT, sync).unwrap();
            let plan = planner.plan(lim, &checker, sync);
            let plan = match plan {
                Ok(p) => p,
                Err(e) => {
                    return Err(TestCaseError::fail(format!(
                        "{}: no stop from {:?}: {e}",
                        lim.name,
                        CommandedState::of(&checker)
                    )));
                }
            };
            // Independent re-check of the stop and the hold after it.
            let recheck = check_continuation(&checker, planner.samples(), 5);
            prop_assert!(recheck.is_none(), "{}: {:?}", lim.name, recheck);
            // It ends at rest.
            let mut end = checker.clone();
            let last = *planner.samples().last().unwrap();
            for q in planner.samples().iter().chain([last; 3].iter()) {
                end.step(q, 0, true, &mut |_| {});
            }
            prop_assert!(CommandedState::of(&end).is_at_rest());
            if plan.rung.is_synchronised() {
                prop_assert_eq!(plan.samples, ticks(sync));
            }
            *rungs
                .borrow_mut()
                .entry(format!("{} {:?}", lim.name, plan.rung))
                .or_default() += 1;
            Ok(())
        })
        .unwrap();
    let rungs = rungs.into_inner();
    println!("stops by arm and rung: {rungs:?}");
    println!(
        "generated plans the verifier rejected (not used): {}",
        rejected.into_inner()
    );
    let total: usize = rungs.values().sum();
    assert!(total > 200, "too few moving cases: {total}");
}

#[test]
fn the_worst_case_duration_bounds_every_time_optimal_stop() {
    let models = [RobotModel::Fer, RobotModel::Fr3, RobotModel::Fr3_2025];
    let limits: Vec<JointLimits> = models.iter().map(|m| m.limits()).collect();
    let mut runner = TestRunner::new(Config {
        cases: 300,
        failure_persistence: None,
        ..Config::default()
    });
    let dyns = [
        StopDynamics::DEFAULT,
        StopDynamics {
            acceleration_fraction: 0.3,
            jerk_fraction: 0.5,
        },
    ];
    let longest = RefCell::new(0.0f64);
    runner
        .run(&(cases(), 0usize..2), |(c, d)| {
            let lim = &limits[c.model];
            let Some(samples) = plan(lim, &c) else {
                return Ok(());
            };
            let cut = (c.cut * (samples.len() - 1) as f64) as usize;
            let checker = state_at(lim, &samples, cut);
            let bound = worst_case_stop_duration(&[lim], dyns[d]);
            let mut planner = StopPlanner::new(lim, dyns[d], bound).unwrap();
            let t = planner
                .time_optimal_duration(lim, &CommandedState::of(&checker))
                .unwrap();
            prop_assert!(t <= bound, "{}: {t} > {bound}", lim.name);
            let mut l = longest.borrow_mut();
            *l = l.max(t / bound);
            Ok(())
        })
        .unwrap();
    println!("largest time-optimal / bound: {:.3}", longest.into_inner());
}

/// A state at (98 % of) the velocity limit of one joint, reached by a jerk-limited motion.
fn at_velocity_limit(lim: &JointLimits, j: usize, sign: f64) -> Vec<Joints> {
    let c = centre(lim);
    let mut t = Target {
        q: c,
        v: [0.0; JOINTS],
        a: [0.0; JOINTS],
    };
    t.v[j] = sign * 0.98 * lim.dq_max[j];
    let mut from = c;
    from[j] -= sign * 1.2;
    approach(lim, &from, &t, 0.98).unwrap()
}

#[test]
fn stop_durations_from_max_velocity() {
    let (fer, fr3) = both();
    let sync = sync_duration();
    // The bound is the FR3's joints 5 and 7 (5.26 rad/s at 9 rad/s²): 0.591 s.
    assert!((sync - 0.591).abs() < 1e-9, "{sync}");
    println!("common (worst-case) stop duration: {sync:.3} s");
    println!("arm joint | v0 (rad/s) | time-optimal (s) | rung | samples");
    for lim in [&fer, &fr3] {
        for j in 0..JOINTS {
            let samples = at_velocity_limit(lim, j, 1.0);
            let (checker, v) = replay(lim, &samples);
            assert!(v.is_none(), "{v:?}");
            let state = CommandedState::of(&checker);
            let mut planner = StopPlanner::new(lim, StopDynamics::DEFAULT, sync).unwrap();
            let t_opt = planner.time_optimal_duration(lim, &state).unwrap();
            let plan = planner.plan(lim, &checker, sync).unwrap();
            println!(
                "{} J{} | {:.3} | {:.4} | {:?} | {}",
                lim.name,
                j + 1,
                state.dq[j],
                t_opt,
                plan.rung,
                plan.samples
            );
            assert_eq!(plan.rung, StopRung::Synchronised);
            assert!(plan.is_synchronised());
            assert_eq!(plan.samples, 591);
            assert!(check_continuation(&checker, planner.samples(), 5).is_none());
            // Time-optimal ≈ v/a + a/j at 90 % (the junction adds under a tick).
            let a = 0.9 * lim.ddq_max[j];
            let jerk = 0.9 * lim.dddq_max[j];
            let expected = state.dq[j] / a + a / jerk;
            assert!((t_opt - expected).abs() < 2e-3, "{t_opt} vs {expected}");
        }
    }
}

#[test]
fn common_duration_from_both_states_is_the_longer_one_on_the_tick_grid() {
    let (fer, fr3) = both();
    let left = at_velocity_limit(&fer, 0, 1.0);
    let right = at_velocity_limit(&fr3, 4, -1.0);
    let (lc, _) = replay(&fer, &left);
    let (rc, _) = replay(&fr3, &right);
    let sync = sync_duration();
    let mut lp = StopPlanner::new(&fer, StopDynamics::DEFAULT, sync).unwrap();
    let mut rp = StopPlanner::new(&fr3, StopDynamics::DEFAULT, sync).unwrap();
    let tl = lp
        .time_optimal_duration(&fer, &CommandedState::of(&lc))
        .unwrap();
    let tr = rp
        .time_optimal_duration(&fr3, &CommandedState::of(&rc))
        .unwrap();
    let common = common_stop_duration(&[tl, tr]);
    assert!(common >= tl.max(tr) && common < tl.max(tr) + DT + 1e-12);
    assert!(common < sync);
    let pl = lp.plan(&fer, &lc, common).unwrap();
    let pr = rp.plan(&fr3, &rc, common).unwrap();
    assert!(pl.is_synchronised() && pr.is_synchronised());
    assert_eq!(pl.samples, pr.samples, "both arms at rest on the same tick");
    assert_eq!(pl.samples, ticks(common));
    println!(
        "from-states common duration {common:.3} s (FER J1 {tl:.4} s, FR3 J5 {tr:.4} s) vs worst case {sync:.3} s"
    );
}

#[test]
fn stops_at_the_acceleration_limit() {
    let (fer, fr3) = both();
    let sync = sync_duration();
    for lim in [&fer, &fr3] {
        for j in 0..JOINTS {
            for sign in [1.0, -1.0] {
                // Accelerating at 98 % of ddq_max through half the velocity limit.
                let c = centre(lim);
                let mut t = Target {
                    q: c,
                    v: [0.0; JOINTS],
                    a: [0.0; JOINTS],
                };
                t.v[j] = sign * 0.4 * lim.dq_max[j];
                t.a[j] = sign * 0.98 * lim.ddq_max[j];
                let mut from = c;
                from[j] -= sign * 0.3;
                let mut samples = approach(lim, &from, &t, 0.98).unwrap();
                coast(&mut samples, &t, 3);
                let (checker, v) = replay(lim, &samples);
                assert!(v.is_none(), "{v:?}");
                let a = CommandedState::of(&checker).ddq[j];
                assert!(
                    a.abs() > 0.95 * lim.ddq_max[j],
                    "{} J{} {sign}: {a}",
                    lim.name,
                    j + 1
                );
                let mut planner = StopPlanner::new(lim, StopDynamics::DEFAULT, sync).unwrap();
                let plan = planner.plan(lim, &checker, sync).unwrap();
                assert!(
                    check_continuation(&checker, planner.samples(), 5).is_none(),
                    "{} J{}",
                    lim.name,
                    j + 1
                );
                assert_eq!(plan.rung, StopRung::Synchronised, "{} J{}", lim.name, j + 1);
            }
        }
    }
}

/// A stream moving joint `j` of `lim` at constant velocity `v` (positive: towards q_max) that
/// ends `gap` rad before q_max, reached from rest by a jerk-limited motion.
fn towards_upper_limit(lim: &JointLimits, j: usize, v: f64, gap: f64) -> Vec<Joints> {
    let mut t = Target {
        q: centre(lim),
        v: [0.0; JOINTS],
        a: [0.0; JOINTS],
    };
    t.q[j] = lim.q_max[j] - gap;
    t.v[j] = v;
    let mut from = t.q;
    from[j] -= 1.0;
    approach(lim, &from, &t, 0.98).expect("approach")
}

#[test]
fn near_the_position_limit_the_fallback_ladder_brakes_harder_and_says_so() {
    let fer = RobotModel::Fer.limits();
    let sync = sync_duration();
    let j = 0;
    let a = fer.ddq_max[j];
    let gap = 0.06;
    // Stoppable within the gap at 98 % but not at the configured 90 % (nor stretched to `sync`).
    let v = (2.0 * 0.955 * a * gap).sqrt();
    let samples = towards_upper_limit(&fer, j, v, gap);
    let (checker, viol) = replay(&fer, &samples);
    assert!(viol.is_none(), "{viol:?}");
    let mut planner = StopPlanner::new(&fer, StopDynamics::DEFAULT, sync).unwrap();
    let plan = planner.plan(&fer, &checker, sync).unwrap();
    println!("rung {:?}, failures {:?}", plan.rung, plan.failures);
    assert_ne!(plan.rung, StopRung::Synchronised);
    assert!(
        plan.failures[0].is_some(),
        "the synchronised rung's reason is reported"
    );
    assert!(check_continuation(&checker, planner.samples(), 5).is_none());
    let peak = planner
        .samples()
        .iter()
        .map(|q| q[j])
        .fold(f64::MIN, f64::max);
    assert!(peak <= fer.q_max[j], "{peak}");
    // A gentle approach well inside the range is the normal synchronised stop.
    let samples = towards_upper_limit(&fer, j, 0.5, 0.3);
    let (checker, _) = replay(&fer, &samples);
    let plan = planner.plan(&fer, &checker, sync).unwrap();
    assert_eq!(plan.rung, StopRung::Synchronised);
}

#[test]
fn an_impossible_stop_is_an_error_naming_every_rung() {
    let fer = RobotModel::Fer.limits();
    let sync = sync_duration();
    // 1 rad/s towards joint 1's limit 2 mm before it: no jerk-limited stop fits (33 mm needed).
    let mut samples = towards_upper_limit(&fer, 0, 1.0, 0.302);
    let mut t = Target {
        q: *samples.last().unwrap(),
        v: [0.0; JOINTS],
        a: [0.0; JOINTS],
    };
    t.v[0] = 1.0;
    coast(&mut samples, &t, 300);
    assert!((samples.last().unwrap()[0] - (fer.q_max[0] - 0.002)).abs() < 1e-9);
    let (checker, viol) = replay(&fer, &samples);
    assert!(viol.is_none(), "{viol:?}");
    let mut planner = StopPlanner::new(&fer, StopDynamics::DEFAULT, sync).unwrap();
    let e = planner.plan(&fer, &checker, sync).unwrap_err();
    let StopError::NoSafeStop { failures } = &e else {
        panic!("{e:?}")
    };
    assert!(failures.iter().all(|f| f.is_some()), "{failures:?}");
    assert!(e.to_string().contains("synchronised"), "{e}");
    assert!(
        planner.samples().is_empty(),
        "no half-verified stop is left behind"
    );
}

/// The ratio of |dq| to the FR3 curve's (or the box's) bound at the state, per joint: 1 = on it.
fn velocity_ratio(lim: &JointLimits, s: &CommandedState, j: usize) -> f64 {
    let bound = if s.dq[j] >= 0.0 {
        lim.velocity_upper(j, s.q[j])
    } else {
        -lim.velocity_lower(j, s.q[j])
    };
    s.dq[j].abs() / bound
}

#[test]
fn fr3_plans_riding_the_velocity_curve_stop_safely_from_every_sample() {
    // For each FR3 joint: a plan that moves fast towards its upper limit and back, as fast as the
    // verifier (with the curve) accepts; a stop is planned from every 10th sample.
    let sync = sync_duration();
    let mut report = Vec::new();
    for model in [RobotModel::Fr3, RobotModel::Fr3_2025] {
        let lim = model.limits();
        let mut planner = StopPlanner::new(&lim, StopDynamics::DEFAULT, sync).unwrap();
        for j in 0..JOINTS {
            let mut from = centre(&lim);
            from[j] = lim.q_min[j] + 0.3 * (lim.q_max[j] - lim.q_min[j]);
            let mut accepted = None;
            for step in 0..40 {
                let frac = 0.98 - 0.02 * step as f64;
                let mut t = Target {
                    q: from,
                    v: [0.0; JOINTS],
                    a: [0.0; JOINTS],
                };
                t.q[j] = lim.q_max[j] - 0.25 * (lim.q_max[j] - lim.q_min[j]);
                t.v[j] = frac * lim.dq_max[j];
                let Some(p) = plan_through(&lim, &from, &[t], &from, frac) else {
                    continue;
                };
                if verify(&p, &lim, RestTolerance::default(), Some(&from)).passed() {
                    accepted = Some((frac, p));
                    break;
                }
            }
            let Some((frac, p)) = accepted else {
                report.push(format!("{} J{}: no accepted plan", lim.name, j + 1));
                continue;
            };
            let mut checker = FciChecker::at_rest(&lim, &p[0]);
            let (mut stops, mut fallbacks, mut peak_ratio) = (0, 0, 0.0f64);
            for (k, q) in p.iter().enumerate() {
                checker.step(q, k, true, &mut |v| panic!("accepted plan violates: {v}"));
                let state = CommandedState::of(&checker);
                if k % 10 != 0 || state.is_at_rest() {
                    continue;
                }
                peak_ratio = peak_ratio.max(velocity_ratio(&lim, &state, j));
                let plan = planner
                    .plan(&lim, &checker, sync)
                    .unwrap_or_else(|e| panic!("{} J{} sample {k}: {e}", lim.name, j + 1));
                let recheck = check_continuation(&checker, planner.samples(), 5);
                assert!(
                    recheck.is_none(),
                    "{} J{} sample {k}: {recheck:?}",
                    lim.name,
                    j + 1
                );
                stops += 1;
                if plan.rung != StopRung::Synchronised {
                    fallbacks += 1;
                }
            }
            report.push(format!(
                "{} J{}: via speed {:.0} % of dq_max, peak |dq|/curve {:.3}, {stops} stops, {fallbacks} needed a fallback rung",
                lim.name,
                j + 1,
                frac * 100.0,
                peak_ratio
            ));
        }
    }
    for line in &report {
        println!("{line}");
    }
    assert!(
        !report.iter().any(|l| l.contains("no accepted plan")),
        "{report:#?}"
    );
}

#[test]
fn stops_from_the_edge_of_a_violation_are_verified_or_refused() {
    // Unverified motions (rsruckig does not know the FR3 curve, and may end in states no stop
    // can recover), cut just before their first violation: the state a streamer stops from when
    // it prevents that violation. A stop is either verified or refused with its reasons.
    let models = [RobotModel::Fer, RobotModel::Fr3, RobotModel::Fr3_2025];
    let limits: Vec<JointLimits> = models.iter().map(|m| m.limits()).collect();
    let sync = sync_duration();
    let tally: RefCell<BTreeMap<String, usize>> = RefCell::new(BTreeMap::new());
    let missed = RefCell::new(0usize);
    let mut runner = TestRunner::new(Config {
        cases: 400,
        failure_persistence: None,
        ..Config::default()
    });
    runner
        .run(&cases(), |c| {
            let lim = &limits[c.model];
            let Some(samples) = motion(lim, &c) else {
                return Ok(());
            };
            let (_, violation) = replay(lim, &samples);
            let Some(violation) = violation else {
                return Ok(());
            };
            let checker = state_at(lim, &samples, samples.len() - 1);
            if !is_moving(&checker) {
                return Ok(());
            }
            let mut planner = StopPlanner::new(lim, StopDynamics::DEFAULT, sync).unwrap();
            let key = match planner.plan(lim, &checker, sync) {
                Ok(plan) => {
                    let recheck = check_continuation(&checker, planner.samples(), 5);
                    prop_assert!(recheck.is_none(), "{recheck:?}");
                    format!("{} {} -> {:?}", lim.name, violation.quantity.name(), plan.rung)
                }
                Err(StopError::NoSafeStop { failures }) => {
                    prop_assert!(planner.samples().is_empty());
                    // Refusing is right only if no continuation can avoid a violation.
                    let inevitable = hardest_brake_violates(&checker, lim);
                    if inevitable.is_none() {
                        let st = CommandedState::of(&checker);
                        let j = violation.joint - 1;
                        println!(
                            "MISSED stop: {} J{} q {:.4} dq {:.4} ddq {:.3} ratio {:.4}; rungs {:?}",
                            lim.name,
                            j + 1,
                            st.q[j],
                            st.dq[j],
                            st.ddq[j],
                            velocity_ratio(lim, &st, j),
                            failures
                        );
                        *missed.borrow_mut() += 1;
                    }
                    format!("{} {} -> no safe stop", lim.name, violation.quantity.name())
                }
                Err(e) => return Err(TestCaseError::fail(e.to_string())),
            };
            *tally.borrow_mut().entry(key).or_default() += 1;
            Ok(())
        })
        .unwrap();
    for (k, n) in tally.into_inner() {
        println!("{k}: {n}");
    }
    let missed = missed.into_inner();
    println!("refused although the hardest brake would have been safe: {missed}");
    assert_eq!(missed, 0);
}

#[test]
fn a_degenerate_rsruckig_profile_from_the_cubic_junction_falls_back_to_the_parabola() {
    // Found by the streamer property test: FR3 joint 4 reversing at −7.8 rad/s² with almost no
    // velocity. From the cubic junction rsruckig 3.0.1 returns, for the stretched (synchronised)
    // velocity profile, a first phase of 1e-19 s at 2.5e19 rad/s³ — an acceleration step whose
    // first sample has a backward-difference jerk of 5364 rad/s³ (limit 5000).
    let fr3 = RobotModel::Fr3.limits();
    let q = [0.0, -0.0498, 1.9529, -1.3903, 0.0, 2.4183, 0.1214];
    let v = [
        0.0,
        0.2327,
        1.7610,
        0.0024372689968465977,
        0.0,
        0.5875,
        -0.6472,
    ];
    let a = [
        0.0,
        0.0,
        -7.801168651955237,
        -7.801168651733192,
        0.0,
        0.0,
        0.0,
    ];
    let checker = checker_in_state(&fr3, &q, &v, &a);
    let sync = sync_duration();
    let mut planner = StopPlanner::new(&fr3, StopDynamics::DEFAULT, sync).unwrap();
    let plan = planner.plan(&fr3, &checker, sync).unwrap();
    assert_eq!(plan.rung, StopRung::Synchronised);
    assert!(check_continuation(&checker, planner.samples(), 5).is_none());
}

#[test]
fn the_first_stop_sample_already_brakes_with_the_profiles_jerk() {
    // A brake whose first sample used only a sixth of the jerk (the parabola junction) would
    // have a first backward-difference jerk of J/6; the cubic junction gives J.
    let fer = RobotModel::Fer.limits();
    let samples = at_velocity_limit(&fer, 0, 1.0);
    let (checker, _) = replay(&fer, &samples);
    let sync = sync_duration();
    let mut planner = StopPlanner::new(&fer, StopDynamics::DEFAULT, sync).unwrap();
    planner
        .time_optimal_duration(&fer, &CommandedState::of(&checker))
        .unwrap();
    // Time-optimal (unsynchronised) so the brake starts at full jerk.
    planner.plan(&fer, &checker, 0.0).unwrap();
    let mut c = checker.clone();
    let d = c.step(&planner.samples()[0], 0, true, &mut |_| {});
    let j = 0.9 * fer.dddq_max[0];
    assert!(
        d.jerk[0] < -0.95 * j && d.jerk[0] >= -j * (1.0 + 1e-9),
        "first-sample jerk {} vs -{j}",
        d.jerk[0]
    );
}
