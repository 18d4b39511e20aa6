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
    DecisionRecord, EndKind, Ending, EngineCommand, EngineEvent, EngineTiming, EpisodeEngine,
    Notice, PlanOrder,
};
use bilbo_motion_planning::GripperFrames;
use bilbo_planner_service::codes::method_code;
use bilbo_planner_service::episode_orders::{plan_request, settled_metrics};
use bilbo_planner_service::{PlannerService, check_request};
use bilbo_shm_types::{MethodCode, Name, SettledStatus};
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
    let bag = Name::new(&profile.name)
        .map_err(|e| ExperimentError::Setup(format!("bag name {:?}: {e}", profile.name)))?;
    let frames = GripperFrames::from_config(config)
        .map_err(|e| ExperimentError::Setup(format!("gripper frames: {e}")))?;
    let settings = &config.episode;
    let start = [config.arms.left.start_q, config.arms.right.start_q];
    let mut stack = OfflineStack::new(config, profile, cell.state, seed, start)?;
    stack.hold(REST_BEFORE_S);
    let mut engine = EpisodeEngine::new(
        cell.experiment.mode(),
        settings,
        range,
        EngineTiming::from_settings(settings),
        stack.now_ns(),
    )
    .map_err(|e| ExperimentError::Episode(e.to_string()))?;
    let mut adapter = Adapter {
        planner,
        config,
        frames,
        bag,
        fling_method: method_code(cell.method),
        began_s: stack.elapsed_s(),
        stack,
        events: VecDeque::new(),
        observations: Vec::new(),
    };
    let ending = adapter.run(&mut engine);
    Ok(adapter.result(cell, repeat, seed, &engine, ending))
}

/// The experiment's side of the engine: the simulated stack, answering each command at once.
struct Adapter<'a> {
    planner: &'a Mutex<PlannerService>,
    config: &'a BilboConfig,
    frames: GripperFrames,
    bag: Name,
    fling_method: MethodCode,
    began_s: f64,
    stack: OfflineStack,
    /// Each event with the simulated time it happened at, handled in order.
    events: VecDeque<(u64, EngineEvent)>,
    observations: Vec<ObservationPoint>,
}

impl Adapter<'_> {
    /// Feeds the engine until it ends the episode; between commands the clock jumps to the
    /// engine's next wake-up.
    fn run(&mut self, engine: &mut EpisodeEngine) -> Ending {
        loop {
            let (at, event) = self.events.pop_front().unwrap_or((
                self.stack.now_ns(),
                EngineEvent::Tick {
                    arms_streaming: false,
                },
            ));
            let mut ended = None;
            for command in engine.handle(at, event) {
                match command {
                    EngineCommand::MeasureSettled { since_ns } => self.measure(since_ns),
                    EngineCommand::Plan(order) => self.plan_and_move(&order),
                    EngineCommand::Notify(Notice::Decided(record)) => {
                        let point = observation_point(&record, &self.stack, self.began_s);
                        self.observations.push(point);
                    }
                    EngineCommand::Notify(_) => {}
                    EngineCommand::End(ending) => ended = Some(ending),
                }
            }
            if let Some(ending) = ended {
                return ending;
            }
            if self.events.is_empty()
                && let Some(wake) = engine.next_wakeup_ns()
            {
                self.stack.hold_until(wake);
            }
        }
    }

    /// Perception's answer for the frames since `since_ns`, with the gripper distance of the
    /// commanded joints.
    fn measure(&mut self, since_ns: u64) {
        let reply = self
            .stack
            .settled(self.config.episode.settled_frames, since_ns);
        let event = match reply.validate().and_then(|()| reply.status()) {
            Ok(SettledStatus::Ready) => {
                let q = self.stack.q();
                let distance = self.frames.distance_m(&q[0], &q[1]);
                EngineEvent::Settled(settled_metrics(&reply.metrics, distance))
            }
            _ => EngineEvent::SettledNotReady,
        };
        self.events.push_back((self.stack.now_ns(), event));
    }

    /// The planner's verified motion for `order`, held `control.start_delay_ms`, then
    /// streamed at 1 kHz.
    fn plan_and_move(&mut self, order: &PlanOrder) {
        let request = plan_request(order, self.fling_method, self.stack.q(), self.bag);
        let motion = check_request(&request, self.config).and_then(|checked| {
            // A poisoned lock only means another episode's thread panicked mid-plan; the
            // service's state (the kept flings) is still consistent.
            let mut service = self.planner.lock().unwrap_or_else(|p| p.into_inner());
            service.plan(&checked)
        });
        let motion = match motion {
            Ok(motion) => motion,
            Err(e) => {
                let event = EngineEvent::PlanFailed {
                    request_id: order.request_id,
                    reason: e.to_string(),
                };
                self.events.push_back((self.stack.now_ns(), event));
                return;
            }
        };
        let m = motion.motion();
        self.stack
            .hold(self.config.control.start_delay_ms as f64 * 1e-3);
        let started = self.stack.now_ns();
        for (l, r) in m.left.iter().zip(&m.right).skip(1) {
            self.stack.tick([*l, *r]);
        }
        let event = EngineEvent::MotionStarted {
            request_id: order.request_id,
            plan_id: order.request_id,
            duration_ns: self.stack.now_ns() - started,
        };
        self.events.push_back((started, event));
        self.events
            .push_back((self.stack.now_ns(), EngineEvent::MotionFinished));
    }

    /// The finished episode's record.
    fn result(
        self,
        cell: &Cell,
        repeat: u32,
        seed: u64,
        engine: &EpisodeEngine,
        ending: Ending,
    ) -> EpisodeResult {
        let settings = &self.config.episode;
        let decisions = engine.decisions().to_vec();
        let (outcome, succeeded, error) = match ending.kind {
            EndKind::Aborted => ("aborted".to_owned(), false, Some(ending.reason)),
            EndKind::Succeeded | EndKind::Failed => {
                (ending.reason, ending.kind == EndKind::Succeeded, None)
            }
        };
        let opened_after = self
            .observations
            .iter()
            .find(|o| {
                o.area_ratio.is_some_and(|a| a >= settings.open_area_ratio)
                    && o.volume_ratio
                        .is_some_and(|v| v >= settings.open_volume_ratio)
            })
            .map(|o| o.actions_before);
        let final_delta_elongation = self
            .observations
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
        EpisodeResult {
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
            observations: self.observations,
            decisions,
            simulated_s: self.stack.elapsed_s() - self.began_s,
            frames: self.stack.frame_counts(),
        }
    }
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
