//! One episode of the protocol in simulated time: the episode engine
//! ([`bilbo_episode::EpisodeEngine`], the sequence the control daemon runs too) adapted to the
//! [`OfflineStack`].
//!
//! The adapter answers the engine's commands the way the daemon's processes do: a settled
//! measurement is perception's answer for frames since the settle ended; a plan is the
//! planner's verified motion ([`PlannerService::plan`], what `bilbo-planner` publishes), held
//! `control.start_delay_ms` and then streamed at 1 kHz. Between commands the simulated clock
//! jumps to the engine's next wake-up. The gripper distance is FK of the commanded joints.

use std::collections::VecDeque;
use std::sync::Mutex;

use bilbo_config::BilboConfig;
use bilbo_episode::{
    DecisionRecord, EndKind, EngineCommand, EngineEvent, EngineTiming, EpisodeEngine, Notice,
};
use bilbo_motion_planning::GripperFrames;
use bilbo_planner_service::codes::method_code;
use bilbo_planner_service::episode_orders::{plan_request, settled_metrics};
use bilbo_planner_service::{PlannerService, check_request};
use bilbo_shm_types::{Name, SettledStatus};
use serde::Serialize;

use crate::error::ExperimentError;
use crate::offline_stack::{FrameCounts, OfflineStack};
use crate::protocol::Cell;

/// The arms rest this long before the episode starts, so the bag has been seen at rest.
const REST_BEFORE_S: f64 = 1.0;

/// What the bag looked like at one decision: the settled metrics the episode decided on, and
/// the surrogate's hidden state then (simulated, for the report only: never used to decide).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ObservationPoint {
    /// Actions executed before it (0: the observation before the first action).
    pub actions_before: u32,
    /// Area ratio (None: undefined).
    pub area_ratio: Option<f64>,
    /// Volume ratio.
    pub volume_ratio: Option<f64>,
    /// Elongation E.
    pub elongation: Option<f64>,
    /// Gripper distance the decision used (m).
    pub gripper_distance_m: f64,
    /// The surrogate's openness then.
    pub surrogate_openness: f64,
    /// The surrogate's crumple then.
    pub surrogate_crumple: f64,
    /// Simulated time (s) since the episode began.
    pub t_s: f64,
}

/// One finished episode.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EpisodeResult {
    /// The condition.
    pub cell: Cell,
    /// Which repeat of it (0-based).
    pub repeat: u32,
    /// The surrogate bag's seed.
    pub seed: u64,
    /// How it ended: the episode's outcome name, or `aborted` when a component failed.
    pub outcome: String,
    /// The mode's goal was reached.
    pub succeeded: bool,
    /// The failure that aborted it, if any.
    pub error: Option<String>,
    /// Actions executed (flings and refinement steps, reversals included).
    pub actions: u32,
    /// Of which flings.
    pub flings: u32,
    /// The number of actions after which the bag was first observed open (area and volume at
    /// their targets); None if it never was. 0: open before any action.
    pub opened_after_actions: Option<u32>,
    /// |1 − E| at the last observation (None: E undefined or no observation).
    pub final_delta_elongation: Option<f64>,
    /// Every observation, in order (index = decision).
    pub observations: Vec<ObservationPoint>,
    /// Every decision, with the metrics and verdicts that caused it.
    pub decisions: Vec<DecisionRecord>,
    /// Simulated time the episode took (s).
    pub simulated_s: f64,
    /// Frames through perception.
    pub frames: FrameCounts,
}

/// Runs one episode of `cell` on a bag seeded `seed`.
///
/// # Errors
/// Only a set-up failure (no surrogate for the bag, a bad configuration): failures during the
/// episode (a plan refused, perception silent) end it as `aborted` with the reason, like the
/// daemon's episodes.
pub fn run_episode(
    planner: &Mutex<PlannerService>,
    config: &BilboConfig,
    cell: &Cell,
    repeat: u32,
    seed: u64,
) -> Result<EpisodeResult, ExperimentError> {
    let profile = config
        .bag(&cell.bag)
        .ok_or_else(|| ExperimentError::Setup(format!("unknown bag {:?}", cell.bag)))?;
    let range = profile.gripper_distance_range_m();
    let name = Name::new(&profile.name)
        .map_err(|e| ExperimentError::Setup(format!("bag name {:?}: {e}", profile.name)))?;
    let frames = GripperFrames::from_config(config)
        .map_err(|e| ExperimentError::Setup(format!("gripper frames: {e}")))?;
    let settings = &config.episode;
    let timing = EngineTiming::from_settings(settings);
    let start = [config.arms.left.start_q, config.arms.right.start_q];
    let mut stack = OfflineStack::new(config, profile, cell.state, seed, start)?;
    stack.hold(REST_BEFORE_S);
    let began_s = stack.elapsed_s();
    let mut engine = EpisodeEngine::new(
        cell.experiment.mode(),
        settings,
        range,
        timing,
        stack.now_ns(),
    )
    .map_err(|e| ExperimentError::Episode(e.to_string()))?;
    let fling_method = method_code(cell.method);

    let mut observations = Vec::new();
    // Each event with the simulated time it happened at, handled in order.
    let mut events: VecDeque<(u64, EngineEvent)> = VecDeque::new();
    let ending = loop {
        let (at, event) = events.pop_front().unwrap_or((
            stack.now_ns(),
            EngineEvent::Tick {
                arms_streaming: false,
            },
        ));
        let mut ended = None;
        for command in engine.handle(at, event) {
            match command {
                EngineCommand::MeasureSettled { since_ns } => {
                    let reply = stack.settled(settings.settled_frames, since_ns);
                    let event = match reply.validate().and_then(|()| reply.status()) {
                        Ok(SettledStatus::Ready) => {
                            let q = stack.q();
                            let distance = frames.distance_m(&q[0], &q[1]);
                            EngineEvent::Settled(settled_metrics(&reply.metrics, distance))
                        }
                        _ => EngineEvent::SettledNotReady,
                    };
                    events.push_back((stack.now_ns(), event));
                }
                EngineCommand::Plan(order) => {
                    let request = plan_request(&order, fling_method, stack.q(), name);
                    let motion = check_request(&request, config).and_then(|checked| {
                        // A poisoned lock only means another episode's thread panicked
                        // mid-plan; the service's state (the kept flings) is still consistent.
                        let mut service = planner.lock().unwrap_or_else(|p| p.into_inner());
                        service.plan(&checked)
                    });
                    match motion {
                        Ok(motion) => {
                            let m = motion.motion();
                            stack.hold(config.control.start_delay_ms as f64 * 1e-3);
                            let started = stack.now_ns();
                            for (l, r) in m.left.iter().zip(&m.right).skip(1) {
                                stack.tick([*l, *r]);
                            }
                            events.push_back((
                                started,
                                EngineEvent::MotionStarted {
                                    request_id: order.request_id,
                                    plan_id: order.request_id,
                                    duration_ns: stack.now_ns() - started,
                                },
                            ));
                            events.push_back((stack.now_ns(), EngineEvent::MotionFinished));
                        }
                        Err(e) => events.push_back((
                            stack.now_ns(),
                            EngineEvent::PlanFailed {
                                request_id: order.request_id,
                                reason: e.to_string(),
                            },
                        )),
                    }
                }
                EngineCommand::Notify(Notice::Decided(record)) => {
                    observations.push(observation_point(&record, &stack, began_s));
                }
                EngineCommand::Notify(_) => {}
                EngineCommand::End(ending) => ended = Some(ending),
            }
        }
        if let Some(ending) = ended {
            break ending;
        }
        if events.is_empty()
            && let Some(wake) = engine.next_wakeup_ns()
        {
            stack.hold_until(wake);
        }
    };

    let decisions = engine.decisions().to_vec();
    let (outcome, succeeded, error) = match ending.kind {
        EndKind::Aborted => ("aborted".to_owned(), false, Some(ending.reason)),
        EndKind::Succeeded | EndKind::Failed => {
            (ending.reason, ending.kind == EndKind::Succeeded, None)
        }
    };
    let opened_after = observations
        .iter()
        .find(|o| {
            o.area_ratio.is_some_and(|a| a >= settings.open_area_ratio)
                && o.volume_ratio
                    .is_some_and(|v| v >= settings.open_volume_ratio)
        })
        .map(|o| o.actions_before);
    let final_delta_elongation = observations
        .last()
        .and_then(|o| o.elongation)
        .map(|e| (1.0 - e).abs());
    let flings = decisions
        .iter()
        .filter(|d| {
            matches!(
                d.step,
                bilbo_episode::Step::Act {
                    action: bilbo_episode::Action::Fling,
                    ..
                }
            )
        })
        .count() as u32;
    Ok(EpisodeResult {
        cell: cell.clone(),
        repeat,
        seed,
        outcome,
        succeeded,
        error,
        actions: engine.actions_done(),
        flings,
        opened_after_actions: opened_after,
        final_delta_elongation,
        observations,
        decisions,
        simulated_s: stack.elapsed_s() - began_s,
        frames: stack.frame_counts(),
    })
}

/// One observation for the report: what the decision saw and the surrogate's hidden state.
fn observation_point(
    record: &DecisionRecord,
    stack: &OfflineStack,
    began_s: f64,
) -> ObservationPoint {
    let bag = stack.bag_state();
    let o = &record.observation;
    ObservationPoint {
        actions_before: record.actions_before,
        area_ratio: o.area_ratio,
        volume_ratio: o.volume_ratio,
        elongation: o.elongation,
        gripper_distance_m: o.gripper_distance_m,
        surrogate_openness: bag.openness,
        surrogate_crumple: bag.crumple,
        t_s: stack.elapsed_s() - began_s,
    }
}
