//! The episode engine on a simulated clock: the sequence, its waits and deadlines, the action
//! count it reports, and (property) that it decides exactly as the bare decision logic on the
//! same observations, never asks for more actions than the budget and always ends.
#![allow(clippy::unwrap_used)]

use bilbo_episode::{
    Action, EndKind, EngineCommand, EngineEvent, EnginePhase, EngineTiming, Episode, EpisodeEngine,
    EpisodeSettings, Mode, Notice, Observation, SettledMetrics,
};
use proptest::prelude::*;

const MS: u64 = 1_000_000;

fn timing() -> EngineTiming {
    EngineTiming {
        settle_ns: 1000 * MS,
        settled_retry_ns: 50 * MS,
        settled_timeout_ns: 10_000 * MS,
        plan_timeout_ns: 60_000 * MS,
        motion_grace_ns: 10_000 * MS,
    }
}

const RANGE: (f64, f64) = (0.2, 0.5);

fn engine(mode: Mode) -> EpisodeEngine {
    EpisodeEngine::new(mode, &EpisodeSettings::default(), RANGE, timing(), 0).unwrap()
}

fn metrics(area: f64, volume: f64, e: f64, d: f64) -> SettledMetrics {
    SettledMetrics {
        area_ratio: Some(area),
        volume_ratio: Some(volume),
        elongation: Some(e),
        gripper_distance_m: d,
    }
}

const TICK: EngineEvent = EngineEvent::Tick {
    arms_streaming: false,
};

fn plan_of(cmds: &[EngineCommand]) -> Option<bilbo_episode::PlanOrder> {
    cmds.iter().find_map(|c| match c {
        EngineCommand::Plan(p) => Some(*p),
        _ => None,
    })
}

fn end_of(cmds: &[EngineCommand]) -> Option<bilbo_episode::Ending> {
    cmds.iter().find_map(|c| match c {
        EngineCommand::End(e) => Some(e.clone()),
        _ => None,
    })
}

#[test]
fn a_dynamic_episode_measures_flings_settles_measures_and_succeeds() {
    let mut e = engine(Mode::DynamicOnly);
    // The first measurement needs no settle time.
    assert_eq!(
        e.handle(0, TICK),
        vec![EngineCommand::MeasureSettled { since_ns: 0 }]
    );
    let cmds = e.handle(5 * MS, EngineEvent::Settled(metrics(0.2, 0.2, 1.0, 0.3)));
    let order = plan_of(&cmds).unwrap();
    assert_eq!(order.action, Action::Fling);
    assert!(matches!(
        cmds[0],
        EngineCommand::Notify(Notice::Measured { .. })
    ));
    assert!(matches!(cmds[1], EngineCommand::Notify(Notice::Decided(_))));
    assert_eq!(e.phase().name(), "planning");
    assert!(
        e.handle(
            10 * MS,
            EngineEvent::MotionStarted {
                request_id: order.request_id,
                plan_id: 7,
                duration_ns: 3000 * MS,
            },
        )
        .is_empty()
    );
    let finished = e.handle(3010 * MS, EngineEvent::MotionFinished);
    assert_eq!(
        finished,
        vec![EngineCommand::Notify(Notice::ActionFinished {
            action: 1,
            plan_id: 7
        })],
        "the first action is action 1"
    );
    // Settling: nothing until the settle time has passed, then frames since its end.
    assert!(e.handle(4009 * MS, TICK).is_empty());
    assert_eq!(
        e.handle(4010 * MS, TICK),
        vec![EngineCommand::MeasureSettled {
            since_ns: 4010 * MS
        }]
    );
    let cmds = e.handle(4020 * MS, EngineEvent::Settled(metrics(0.9, 0.9, 1.0, 0.3)));
    let end = end_of(&cmds).unwrap();
    assert_eq!(end.kind, EndKind::Succeeded);
    assert_eq!(e.phase(), EnginePhase::Ended);
    assert!(
        e.handle(5000 * MS, TICK).is_empty(),
        "nothing after the end"
    );
}

#[test]
fn a_measurement_is_asked_again_after_the_retry_and_aborts_at_its_timeout() {
    let mut e = engine(Mode::Bilbo);
    e.handle(0, TICK);
    assert!(e.handle(MS, EngineEvent::SettledNotReady).is_empty());
    assert!(e.handle(50 * MS, TICK).is_empty(), "not before the retry");
    assert_eq!(
        e.handle(51 * MS, TICK),
        vec![EngineCommand::MeasureSettled { since_ns: 0 }]
    );
    assert_eq!(e.next_wakeup_ns(), Some(10_000 * MS + 1));
    assert!(
        e.handle(10_000 * MS, TICK).is_empty(),
        "the deadline itself is in time"
    );
    let end = end_of(&e.handle(10_000 * MS + 1, TICK)).unwrap();
    assert_eq!(end.kind, EndKind::Aborted);
    assert_eq!(end.reason, "perception gave no settled metrics in time");
}

#[test]
fn a_motion_overdue_aborts_only_once_no_arm_streams_it() {
    let mut e = engine(Mode::DynamicOnly);
    e.handle(0, TICK);
    let order = plan_of(&e.handle(0, EngineEvent::Settled(metrics(0.1, 0.1, 1.0, 0.3)))).unwrap();
    e.handle(
        0,
        EngineEvent::MotionStarted {
            request_id: order.request_id,
            plan_id: 3,
            duration_ns: 1000 * MS,
        },
    );
    let late = 11_001 * MS;
    assert!(
        e.handle(
            late,
            EngineEvent::Tick {
                arms_streaming: true
            }
        )
        .is_empty(),
        "a robot whose clock is slow still streams it"
    );
    let end = end_of(&e.handle(late, TICK)).unwrap();
    assert_eq!(end.reason, "plan 3 did not finish");
}

#[test]
fn a_planner_that_does_not_answer_or_refuses_aborts_naming_the_action() {
    let mut e = engine(Mode::DynamicOnly);
    e.handle(0, TICK);
    let order = plan_of(&e.handle(0, EngineEvent::Settled(metrics(0.1, 0.1, 1.0, 0.3)))).unwrap();
    // An answer to another request is not this one's.
    assert!(
        e.handle(
            MS,
            EngineEvent::PlanFailed {
                request_id: order.request_id + 1,
                reason: "x".into()
            }
        )
        .is_empty()
    );
    let end = end_of(&e.handle(
        2 * MS,
        EngineEvent::PlanFailed {
            request_id: order.request_id,
            reason: "joint 4 beyond its limit".into(),
        },
    ))
    .unwrap();
    assert_eq!(
        end.reason,
        "the fling could not be planned: joint 4 beyond its limit"
    );

    let mut e = engine(Mode::DynamicOnly);
    e.handle(0, TICK);
    e.handle(0, EngineEvent::Settled(metrics(0.1, 0.1, 1.0, 0.3)));
    assert!(e.handle(60_000 * MS, TICK).is_empty());
    let end = end_of(&e.handle(60_000 * MS + 1, TICK)).unwrap();
    assert_eq!(end.reason, "the planner did not answer in time");
}

#[test]
fn the_gripper_distance_is_held_to_the_range_and_an_abort_ends_at_once() {
    let mut e = engine(Mode::RefineOnly);
    e.handle(0, TICK);
    e.handle(0, EngineEvent::Settled(metrics(0.1, 0.1, 0.5, 0.9)));
    assert_eq!(e.last_observation().unwrap().gripper_distance_m, RANGE.1);
    let end = end_of(&e.handle(
        1,
        EngineEvent::Abort {
            reason: "aborted by the operator".into(),
        },
    ))
    .unwrap();
    assert_eq!(end.kind, EndKind::Aborted);
    assert!(e.ending().is_some());
}

/// Drives `engine` with a simulated adapter: observations from `observations` in turn (the
/// last repeated), perception not ready on the attempts `not_ready` says, motions of
/// `duration_ns` that always finish. Returns the engine's plan orders and how it ended.
fn drive(
    engine: &mut EpisodeEngine,
    observations: &[SettledMetrics],
    not_ready: &[bool],
) -> (u32, bilbo_episode::Ending) {
    let mut now = 0;
    let mut next = 0usize;
    let mut attempt = 0usize;
    let mut plans = 0;
    let mut pending = vec![TICK];
    for _ in 0..100_000 {
        let event = pending.pop().unwrap_or(TICK);
        for cmd in engine.handle(now, event) {
            match cmd {
                EngineCommand::MeasureSettled { .. } => {
                    attempt += 1;
                    if not_ready.get(attempt % not_ready.len().max(1)) == Some(&true) {
                        pending.push(EngineEvent::SettledNotReady);
                    } else {
                        let o = observations[next.min(observations.len() - 1)];
                        next += 1;
                        pending.push(EngineEvent::Settled(o));
                    }
                }
                EngineCommand::Plan(order) => {
                    plans += 1;
                    pending.push(EngineEvent::MotionFinished);
                    pending.push(EngineEvent::MotionStarted {
                        request_id: order.request_id,
                        plan_id: order.request_id,
                        duration_ns: 100 * MS,
                    });
                }
                EngineCommand::Notify(_) => {}
                EngineCommand::End(end) => return (plans, end),
            }
        }
        if pending.is_empty() {
            now = engine.next_wakeup_ns().unwrap_or(now + MS);
        }
    }
    panic!("the engine never ended");
}

fn any_metrics() -> impl Strategy<Value = SettledMetrics> {
    (0.0..1.2f64, 0.0..1.2f64, 0.3..2.0f64, 0.15..0.55f64).prop_map(|(a, v, e, d)| SettledMetrics {
        area_ratio: Some(a),
        volume_ratio: Some(v),
        elongation: Some(e),
        gripper_distance_m: d,
    })
}

proptest! {
    #[test]
    fn the_engine_decides_as_the_decision_logic_within_the_budget_and_always_ends(
        mode in prop_oneof![Just(Mode::DynamicOnly), Just(Mode::RefineOnly), Just(Mode::Bilbo)],
        observations in proptest::collection::vec(any_metrics(), 1..30),
        not_ready in proptest::collection::vec(any::<bool>(), 1..5),
    ) {
        let settings = EpisodeSettings::default();
        let mut e = EpisodeEngine::new(mode, &settings, RANGE, timing(), 0).unwrap();
        let (plans, end) = drive(&mut e, &observations, &not_ready);
        prop_assert!(plans <= mode.budget(&settings));
        prop_assert_eq!(plans, e.actions_done());
        // The bare decision logic on the observations the engine decided on: the same records.
        let mut bare = Episode::new(mode, &settings, RANGE).unwrap();
        for record in e.decisions() {
            let o: Observation = record.observation;
            bare.decide(&o);
        }
        prop_assert_eq!(bare.decisions(), e.decisions());
        prop_assert_eq!(end.kind == EndKind::Succeeded, bare.outcome().is_some_and(|o| o.succeeded()));
    }
}

/// The daemon's way of driving the engine: a 2 ms supervisor cycle, every answer arriving some
/// cycles after its request (`delays`, in cycles, used in turn), motions that take their
/// duration. Observations as [`drive`] gives them. Returns the decisions.
fn drive_polling(
    engine: &mut EpisodeEngine,
    observations: &[SettledMetrics],
    not_ready: &[bool],
    delays: &[u64],
) -> Vec<bilbo_episode::DecisionRecord> {
    const CYCLE: u64 = 2 * MS;
    let mut now = 0;
    let mut next = 0usize;
    let mut attempt = 0usize;
    let mut turn = 0usize;
    let mut delay = || {
        turn += 1;
        delays[turn % delays.len()] * CYCLE
    };
    // (due time, event)
    let mut due: Vec<(u64, EngineEvent)> = Vec::new();
    for _ in 0..2_000_000 {
        let mut events: Vec<EngineEvent> = Vec::new();
        due.retain(|(t, e)| {
            if *t <= now {
                events.push(e.clone());
                false
            } else {
                true
            }
        });
        events.push(TICK);
        for event in events {
            for cmd in engine.handle(now, event) {
                match cmd {
                    EngineCommand::MeasureSettled { .. } => {
                        attempt += 1;
                        let answer =
                            if not_ready.get(attempt % not_ready.len().max(1)) == Some(&true) {
                                EngineEvent::SettledNotReady
                            } else {
                                let o = observations[next.min(observations.len() - 1)];
                                next += 1;
                                EngineEvent::Settled(o)
                            };
                        due.push((now + delay(), answer));
                    }
                    EngineCommand::Plan(order) => {
                        let started = now + delay();
                        due.push((
                            started,
                            EngineEvent::MotionStarted {
                                request_id: order.request_id,
                                plan_id: order.request_id,
                                duration_ns: 100 * MS,
                            },
                        ));
                        due.push((started + 100 * MS + delay(), EngineEvent::MotionFinished));
                    }
                    EngineCommand::Notify(_) => {}
                    EngineCommand::End(_) => return engine.decisions().to_vec(),
                }
            }
        }
        now += CYCLE;
    }
    panic!("the engine never ended");
}

proptest! {
    /// Time is a parameter: whether the answers come at once (the experiment runner's
    /// simulated stack) or cycles later on a polling loop (the control daemon's), the same
    /// observations give the same decisions.
    #[test]
    fn the_decisions_do_not_depend_on_when_the_answers_arrive(
        mode in prop_oneof![Just(Mode::DynamicOnly), Just(Mode::RefineOnly), Just(Mode::Bilbo)],
        observations in proptest::collection::vec(any_metrics(), 1..25),
        not_ready in proptest::collection::vec(prop_oneof![4 => Just(false), 1 => Just(true)], 1..5),
        delays in proptest::collection::vec(0u64..20, 1..6),
    ) {
        let settings = EpisodeSettings::default();
        let mut at_once = EpisodeEngine::new(mode, &settings, RANGE, timing(), 0).unwrap();
        drive(&mut at_once, &observations, &not_ready);
        let mut polled = EpisodeEngine::new(mode, &settings, RANGE, timing(), 0).unwrap();
        let decisions = drive_polling(&mut polled, &observations, &not_ready, &delays);
        prop_assert_eq!(at_once.decisions(), &decisions[..]);
    }
}
