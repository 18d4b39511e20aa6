//! One episode of the protocol, run the way the control daemon runs it (its `episode_run`), in
//! simulated time on the [`OfflineStack`].
//!
//! The sequence per decision is the daemon's: measure the settled bag (perception's answer for
//! `episode.settled_frames` frames since the motion settled), decide ([`Episode::decide`]), ask
//! the planner for the action's motion from where the arms are ([`PlannerService::plan`], the
//! same verified motion `bilbo-planner` publishes), hold `control.start_delay_ms`, stream it at
//! 1 kHz, hold `episode.settle_time_s`, measure again. The gripper distance the decision uses is
//! FK of the commanded joints clamped to the bag's range, as in the daemon.

use std::sync::Mutex;

use bilbo_config::BilboConfig;
use bilbo_episode::{Action, DecisionRecord, Episode, Observation, Outcome, Reason, Step};
use bilbo_motion_planning::GripperFrames;
use bilbo_planner_service::codes::method_code;
use bilbo_planner_service::{PlannerService, check_request};
use bilbo_shm_types::{BagMetricsMsg, MethodCode, Metric, Name, PlanKind, PlanRequest};
use serde::Serialize;

use crate::error::ExperimentError;
use crate::offline_stack::{FrameCounts, OfflineStack};
use crate::protocol::Cell;

/// Between two settled requests while perception has too few frames (the daemon's).
const SETTLED_RETRY_S: f64 = 0.05;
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
    let mut episode = Episode::new(cell.experiment.mode(), &config.episode, range)
        .map_err(|e| ExperimentError::Episode(e.to_string()))?;
    let start = [config.arms.left.start_q, config.arms.right.start_q];
    let mut stack = OfflineStack::new(config, profile, cell.state, seed, start)?;
    stack.hold(REST_BEFORE_S);
    let began_s = stack.elapsed_s();

    let settings = &config.episode;
    let mut observations = Vec::new();
    let mut opened_after = None;
    let mut since_ns = stack.now_ns();
    let mut request_id = 0;
    let mut aborted: Option<String> = None;
    loop {
        let metrics = match stack.wait_settled(
            settings.settled_frames,
            since_ns,
            SETTLED_RETRY_S,
            settings.settled_timeout_s,
        ) {
            Ok(m) => m,
            Err(e) => {
                aborted = Some(e.to_string());
                break;
            }
        };
        let q = stack.q();
        let distance = frames.distance_m(&q[0], &q[1]).clamp(range.0, range.1);
        let obs = observation(&metrics, distance);
        let bag = stack.bag_state();
        observations.push(ObservationPoint {
            actions_before: episode.actions_done(),
            area_ratio: obs.area_ratio,
            volume_ratio: obs.volume_ratio,
            elongation: obs.elongation,
            gripper_distance_m: distance,
            surrogate_openness: bag.openness,
            surrogate_crumple: bag.crumple,
            t_s: stack.elapsed_s() - began_s,
        });
        let open = obs
            .area_ratio
            .is_some_and(|a| a >= settings.open_area_ratio)
            && obs
                .volume_ratio
                .is_some_and(|v| v >= settings.open_volume_ratio);
        if open && opened_after.is_none() {
            opened_after = Some(episode.actions_done());
        }
        let (action, reason) = match episode.decide(&obs) {
            Step::Done(_) => break,
            Step::Act { action, reason } => (action, reason),
        };
        request_id += 1;
        let (kind, method, step_m) = match action {
            Action::Fling => (PlanKind::DynamicPrimitive, method_code(cell.method), 0.0),
            Action::Refine { delta_m } => (PlanKind::RefinementStep, MethodCode::Linear, delta_m),
        };
        let request = PlanRequest::new(request_id, kind, method, step_m, q, name);
        let motion = check_request(&request, config).and_then(|checked| {
            // A poisoned lock only means another episode's thread panicked mid-plan; the
            // service's state (the kept flings) is still consistent, so go on with it.
            let mut service = planner.lock().unwrap_or_else(|p| p.into_inner());
            service.plan(&checked)
        });
        let motion = match motion {
            Ok(m) => m,
            Err(e) => {
                let what = if matches!(reason, Reason::Reversal) {
                    "the reversal"
                } else {
                    "the action"
                };
                aborted = Some(format!("{what} {action:?} could not be planned: {e}"));
                break;
            }
        };
        let m = motion.motion();
        stack.hold(config.control.start_delay_ms as f64 * 1e-3);
        for (l, r) in m.left.iter().zip(&m.right).skip(1) {
            stack.tick([*l, *r]);
        }
        stack.hold(settings.settle_time_s);
        since_ns = stack.now_ns();
    }

    let decisions = episode.decisions().to_vec();
    let (outcome, succeeded) = match (&aborted, episode.outcome()) {
        (Some(_), _) | (None, None) => ("aborted".to_owned(), false),
        (None, Some(o)) => (o.name().to_owned(), Outcome::succeeded(o)),
    };
    let final_delta_elongation = observations
        .last()
        .and_then(|o| o.elongation)
        .map(|e| (1.0 - e).abs());
    let flings = decisions
        .iter()
        .filter(|d| {
            matches!(
                d.step,
                Step::Act {
                    action: Action::Fling,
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
        error: aborted,
        actions: episode.actions_done(),
        flings,
        opened_after_actions: opened_after,
        final_delta_elongation,
        observations,
        decisions,
        simulated_s: stack.elapsed_s() - began_s,
        frames: stack.frame_counts(),
    })
}

/// The settled metrics as the episode sees them (the daemon's mapping).
fn observation(metrics: &BagMetricsMsg, gripper_distance_m: f64) -> Observation {
    Observation {
        area_ratio: metrics.get(Metric::AreaRatio),
        volume_ratio: metrics.get(Metric::VolumeRatio),
        elongation: metrics.get(Metric::Elongation),
        gripper_distance_m,
    }
}
