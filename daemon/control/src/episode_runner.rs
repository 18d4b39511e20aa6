//! The episode runner: the episode engine ([`bilbo_episode::EpisodeEngine`], the same sequence
//! the experiment runner drives in simulated time) adapted to shared memory and real time, with
//! the episode's recording.
//!
//! Each supervisor cycle it polls the planner's and perception's pending answers, watches the
//! marker stream while measuring and the arms while moving, feeds what happened to the engine,
//! and carries out the engine's commands: settled requests, plan requests, events, recording
//! entries. Starting an accepted motion on both arms is the daemon's (it owns the acceptance
//! gate): the runner asks for it with [`RunnerRequest::StartMotion`] and is told the result.
//! Nothing blocks: every wait has the engine's deadline.

use std::sync::atomic::Ordering;

use bilbo_config::BilboConfig;
use bilbo_control_core::StopReason;
use bilbo_episode::{
    Action, DecisionRecord, EndKind, Ending, EngineCommand, EngineEvent, EnginePhase, EngineTiming,
    EpisodeEngine, MarkerWatch, Mode, Notice, PlanOrder, Reason,
};
use bilbo_motion_planning::GripperFrames;
use bilbo_planner_service::episode_orders::{plan_request, settled_metrics};
use bilbo_shm_types::{
    Arm, BagMetricsMsg, EpisodeCommand, EpisodeMode, EpisodePhase, EpisodeStage, EventKind, Field,
    InitialState, Joints, LoopMode, MarkerFrame, MarkerSource, MethodCode, Name, PlanReply,
    PlanRequest, PlanStatus, SettledReply, SettledRequest, SettledStatus,
};
use iceoryx2::pending_response::PendingResponse;
use iceoryx2::port::client::Client;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::ipc;

use crate::episode_recording::{Recording, observation_record, unused_path};
use crate::error::StartRefusal;
use crate::events::{EventContext, EventSink};
use crate::handoff::{Shared, TickRecord};

/// The planner's request-response client.
pub type PlanClient = Client<ipc::Service, PlanRequest, (), PlanReply, ()>;
/// Perception's settled-metrics client.
pub type SettledClient = Client<ipc::Service, SettledRequest, (), SettledReply, ()>;
type PlanPending = PendingResponse<ipc::Service, PlanRequest, (), PlanReply, ()>;
type SettledPending = PendingResponse<ipc::Service, SettledRequest, (), SettledReply, ()>;

/// What the runner uses of the rest of the daemon during one call.
#[allow(missing_debug_implementations)]
pub struct EpisodeIo<'a> {
    /// The configuration.
    pub config: &'a BilboConfig,
    /// The arm threads' hand-off.
    pub shared: &'a Shared,
    /// The events publisher.
    pub events: &'a mut EventSink,
    /// The planner (None: its service could not be opened).
    pub planner: Option<&'a PlanClient>,
    /// Perception (None: its service could not be opened).
    pub settled: Option<&'a SettledClient>,
}

/// What the runner asks of the daemon.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum RunnerRequest {
    /// Accept plan `plan_id` (the planner's answer to `request_id`, `samples` long) from the
    /// trajectory service and start it on both arms; answer with
    /// [`EpisodeRunner::motion_started`] or [`EpisodeRunner::abort`].
    StartMotion {
        /// The plan request.
        request_id: u64,
        /// The plan.
        plan_id: u64,
        /// Its samples.
        samples: u32,
    },
    /// A peer sent something unusable: a fault, then the episode's abort with it
    /// ([`EpisodeRunner::abort`]).
    FaultAndAbort(String),
    /// An episode started (`true`) or ended: the supervisor watches the planner and
    /// perception while one runs.
    Watching(bool),
}

/// What an episode start is checked against besides the command.
#[derive(Debug, Clone, Copy)]
pub struct StartChecks<'a> {
    /// The latched fault, if any.
    pub latched: Option<StopReason>,
    /// The bag this stack's perception measures (None: not checked).
    pub stack_bag: Option<&'a str>,
    /// The simulated bag's state (None: a real bag).
    pub sim_state: Option<InitialState>,
}

/// The episode being run.
struct Run {
    id: u64,
    engine: EpisodeEngine,
    bag: Name,
    fling_method: MethodCode,
    last_metrics: Option<BagMetricsMsg>,
}

impl Run {
    fn context(&self) -> EventContext {
        EventContext {
            episode_id: self.id,
            stage: stage_code(&self.engine),
            actions: self.engine.actions_done(),
        }
    }
}

/// How the last episode ended (for `status`).
#[derive(Debug, Clone)]
struct Ended {
    id: u64,
    phase: EpisodePhase,
    actions: u32,
    text: String,
}

/// The episode's phase, stage, id, actions and a line, for replies and the status.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct EpisodeReport {
    /// Running or how the last one ended.
    pub phase: EpisodePhase,
    /// The stage of the running one.
    pub stage: EpisodeStage,
    /// Its id (0: none yet).
    pub id: u64,
    /// Actions decided.
    pub actions: u32,
    /// One line.
    pub text: String,
}

/// The episode runner (see the module docs).
pub struct EpisodeRunner {
    run: Option<Run>,
    ended: Option<Ended>,
    episode_seq: u64,
    request_seq: u64,
    settled_pending: Option<SettledPending>,
    plan_pending: Option<(u64, PlanPending)>,
    recording: Option<Recording>,
    gripper_frames: Option<GripperFrames>,
    marker_watch: MarkerWatch,
}

impl std::fmt::Debug for EpisodeRunner {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("EpisodeRunner")
            .field("running", &self.run.as_ref().map(|r| r.id))
            .finish()
    }
}

fn mode_of(m: EpisodeMode) -> Mode {
    match m {
        EpisodeMode::DynamicOnly => Mode::DynamicOnly,
        EpisodeMode::RefinementOnly => Mode::RefineOnly,
        EpisodeMode::Bilbo => Mode::Bilbo,
    }
}

fn stage_code(engine: &EpisodeEngine) -> EpisodeStage {
    wire_stage(engine.stage())
}

fn wire_stage(stage: bilbo_episode::Stage) -> EpisodeStage {
    match stage {
        bilbo_episode::Stage::Dynamic => EpisodeStage::Dynamic,
        bilbo_episode::Stage::Refinement => EpisodeStage::Refinement,
    }
}

/// A decision's step as the recording names it (`fling`, `refine`, `reverse`, `stop`), with
/// a refinement's signed change of the gripper distance.
pub fn recorded_action(step: &bilbo_episode::Step) -> (&'static str, Option<f64>) {
    match step {
        bilbo_episode::Step::Act {
            action: Action::Fling,
            ..
        } => ("fling", None),
        bilbo_episode::Step::Act {
            action: Action::Refine { delta_m },
            reason,
        } => (
            if *reason == Reason::Reversal {
                "reverse"
            } else {
                "refine"
            },
            Some(*delta_m),
        ),
        bilbo_episode::Step::Done(_) => ("stop", None),
    }
}

/// Both arms' commanded positions.
fn commanded_q(shared: &Shared) -> Option<[Joints; 2]> {
    let l = shared.arms[0].commanded.load()?;
    let r = shared.arms[1].commanded.load()?;
    Some([l.q, r.q])
}

/// An episode start command, checked against the arms, the configuration and the stack.
struct StartSpec {
    bag_name: String,
    range: (f64, f64),
    wire_mode: EpisodeMode,
    mode: Mode,
    method: MethodCode,
    state: InitialState,
}

impl StartSpec {
    fn check(
        cmd: &EpisodeCommand,
        checks: StartChecks<'_>,
        io: &EpisodeIo<'_>,
    ) -> Result<StartSpec, StartRefusal> {
        if let Some(reason) = checks.latched {
            return Err(StartRefusal::Latched(reason));
        }
        for arm in Arm::BOTH {
            let mode = io.shared.arms[arm.index()].mode();
            if mode != LoopMode::Holding {
                return Err(StartRefusal::NotHolding {
                    arm: arm.name(),
                    mode: mode.name(),
                });
            }
        }
        let bag_name = cmd.bag.as_str().unwrap_or_default().to_owned();
        let bag = io
            .config
            .bag(&bag_name)
            .ok_or_else(|| StartRefusal::UnknownBag {
                bag: bag_name.clone(),
                known: io.config.bag_names().join(", "),
            })?;
        let wire_mode = EpisodeMode::decode(cmd.mode, Field::new("EpisodeCommand", "mode"))?;
        let method = MethodCode::decode(cmd.method, Field::new("EpisodeCommand", "method"))?;
        let state = InitialState::decode(cmd.state, Field::new("EpisodeCommand", "state"))?;
        if let Some(measured) = checks.stack_bag
            && !measured.eq_ignore_ascii_case(&bag_name)
        {
            return Err(StartRefusal::OtherBag {
                measured: measured.to_owned(),
                bag: bag_name,
            });
        }
        if let Some(simulated) = checks.sim_state
            && simulated != state
        {
            return Err(StartRefusal::OtherState {
                simulated: simulated.name(),
                state: state.name(),
            });
        }
        Ok(StartSpec {
            range: bag.gripper_distance_range_m(),
            bag_name,
            wire_mode,
            mode: mode_of(wire_mode),
            method,
            state,
        })
    }

    /// The episode's recording, under a name no earlier recording has.
    fn recording(
        &self,
        id: u64,
        config: &BilboConfig,
        now: u64,
    ) -> Result<Recording, StartRefusal> {
        let dir = std::path::PathBuf::from(&config.control.recording_dir);
        let path = unused_path(
            &dir,
            &format!(
                "episode-{id}-{}-{}-{}-{}",
                self.bag_name,
                self.state.name(),
                self.wire_mode.name(),
                self.method.name()
            ),
        );
        let e = &config.episode;
        let info = bilbo_recording::EpisodeInfo::new(
            id,
            self.wire_mode,
            &self.bag_name,
            self.state,
            self.method,
            self.mode.budget(e),
            bilbo_recording::Targets {
                open_area_ratio: e.open_area_ratio,
                open_volume_ratio: e.open_volume_ratio,
                elongation_tolerance: e.elongation_tolerance,
            },
            now,
        );
        Recording::create(path, &info, config, now)
    }
}

impl EpisodeRunner {
    /// A runner with no episode yet; `config` gives the gripper frames and the marker age
    /// bound.
    pub fn new(config: &BilboConfig) -> EpisodeRunner {
        let gripper_frames = match GripperFrames::from_config(config) {
            Ok(f) => Some(f),
            Err(e) => {
                tracing::warn!(
                    "gripper frames: {e} (episodes cannot measure the gripper distance)"
                );
                None
            }
        };
        EpisodeRunner {
            run: None,
            ended: None,
            episode_seq: 0,
            request_seq: 0,
            settled_pending: None,
            plan_pending: None,
            recording: None,
            gripper_frames,
            marker_watch: MarkerWatch::new(config.episode.max_marker_age_ns()),
        }
    }

    /// An episode runs.
    pub fn running(&self) -> bool {
        self.run.is_some()
    }

    /// `episode start`: the checks, the recording, then the first observation.
    ///
    /// # Errors
    /// Why it is refused; nothing has changed then.
    pub fn start(
        &mut self,
        cmd: &EpisodeCommand,
        checks: StartChecks<'_>,
        now: u64,
        io: &mut EpisodeIo<'_>,
    ) -> Result<String, StartRefusal> {
        if self.run.is_some() {
            return Err(StartRefusal::AlreadyRunning);
        }
        let spec = StartSpec::check(cmd, checks, io)?;
        let settings = &io.config.episode;
        // Request ids run on across episodes (settled and plan requests alike): a planner
        // that answers late must not have its answer taken for a later episode's request.
        let engine = EpisodeEngine::new(
            spec.mode,
            settings,
            spec.range,
            EngineTiming::from_settings(settings),
            now,
        )?
        .with_request_ids_after(self.request_seq);
        if io.planner.is_none() || io.settled.is_none() {
            return Err(StartRefusal::NoServices);
        }
        let id = self.episode_seq + 1;
        // The recording starts with the episode (the last one's is finished: the arms hold).
        self.finish_recording(now, true, io.shared);
        self.recording = Some(spec.recording(id, io.config, now)?);
        self.episode_seq = id;
        self.settled_pending = None;
        self.plan_pending = None;
        let msg = format!(
            "episode {id} started: bag {}, {} state, {} mode, {} method",
            spec.bag_name,
            spec.state.name(),
            spec.wire_mode.name(),
            spec.method.name()
        );
        let run = Run {
            id,
            engine,
            bag: cmd.bag,
            // A fling is a DMP's: an episode asked to run "linear" flings with Opt-DMP.
            fling_method: if spec.method == MethodCode::Linear {
                MethodCode::Opt
            } else {
                spec.method
            },
            last_metrics: None,
        };
        let context = run.context();
        self.run = Some(run);
        self.publish(io, EventKind::EpisodeStarted, context, None, &msg, now);
        tracing::info!("{msg}");
        Ok(msg)
    }

    /// One supervisor cycle of the running episode (or the finishing of the last one's
    /// recording).
    pub fn step(&mut self, now: u64, io: &mut EpisodeIo<'_>) -> Vec<RunnerRequest> {
        let mut out = Vec::new();
        let Some(run) = &self.run else {
            self.finish_recording(now, false, io.shared);
            return out;
        };
        if let Some(since) = run.engine.measuring_since_ns()
            && let Err(quiet) = self.marker_watch.check(now, since)
        {
            // Without new frames there is nothing to measure: end now, naming the source.
            let msg = quiet.to_string();
            tracing::error!("{msg}");
            let context = run.context();
            self.publish(io, EventKind::Fault, context, None, &msg, now);
            if let Some(rec) = &mut self.recording {
                rec.fault(now, &msg);
            }
            let reason = format!("perception cannot measure: {msg}");
            self.feed(now, EngineEvent::Abort { reason }, io, &mut out);
            return out;
        }
        self.poll_settled(now, io, &mut out);
        self.poll_plan(now, io, &mut out);
        let Some(run) = &self.run else {
            return out;
        };
        let mut streaming = false;
        if let EnginePhase::Moving { plan_id, .. } = run.engine.phase() {
            let arms = &io.shared.arms;
            let done = arms.iter().all(|a| {
                a.finished_plan_id.load(Ordering::Relaxed) == plan_id
                    && a.mode() == LoopMode::Holding
            });
            if done {
                self.feed(now, EngineEvent::MotionFinished, io, &mut out);
            } else if io.shared.stop_requested.load(Ordering::Relaxed) {
                self.feed(now, EngineEvent::MotionStopped, io, &mut out);
            }
            streaming = arms
                .iter()
                .any(|a| a.plan_id.load(Ordering::Relaxed) == plan_id);
        }
        if self.run.is_some() {
            let tick = EngineEvent::Tick {
                arms_streaming: streaming,
            };
            self.feed(now, tick, io, &mut out);
        }
        out
    }

    /// The motion asked for by [`RunnerRequest::StartMotion`] streams on both arms; `msg`
    /// says what was accepted.
    pub fn motion_started(
        &mut self,
        now: u64,
        request_id: u64,
        plan_id: u64,
        samples: u32,
        msg: &str,
        io: &mut EpisodeIo<'_>,
    ) -> Vec<RunnerRequest> {
        let mut out = Vec::new();
        if let Some(run) = &self.run {
            let context = run.context();
            self.publish(io, EventKind::ActionStarted, context, None, msg, now);
        }
        let event = EngineEvent::MotionStarted {
            request_id,
            plan_id,
            duration_ns: u64::from(samples) * 1_000_000,
        };
        self.feed(now, event, io, &mut out);
        out
    }

    /// Aborts the running episode: the operator, a fault, or a motion asked for by
    /// [`RunnerRequest::StartMotion`] that could not be started (`why`, already published as
    /// a fault). The caller stops the arms.
    pub fn abort(&mut self, why: &str, now: u64, io: &mut EpisodeIo<'_>) -> Vec<RunnerRequest> {
        let mut out = Vec::new();
        let reason = why.to_owned();
        self.feed(now, EngineEvent::Abort { reason }, io, &mut out);
        out
    }

    fn poll_settled(&mut self, now: u64, io: &mut EpisodeIo<'_>, out: &mut Vec<RunnerRequest>) {
        let Some(pending) = &self.settled_pending else {
            return;
        };
        let event = match pending.receive() {
            Ok(None) => return,
            Ok(Some(r)) => {
                let reply = *r.payload();
                match reply.validate().and_then(|()| reply.status()) {
                    Ok(SettledStatus::Ready) => self.measured(&reply.metrics, io),
                    Ok(SettledStatus::NotEnoughFrames | SettledStatus::Failed) => {
                        EngineEvent::SettledNotReady
                    }
                    Err(e) => {
                        tracing::warn!("invalid settled reply: {e}");
                        EngineEvent::SettledNotReady
                    }
                }
            }
            Err(e) => {
                tracing::warn!("settled receive: {e}");
                EngineEvent::SettledNotReady
            }
        };
        self.settled_pending = None;
        self.feed(now, event, io, out);
    }

    /// The settled metrics with the gripper distance of the commanded joints.
    fn measured(&mut self, metrics: &BagMetricsMsg, io: &EpisodeIo<'_>) -> EngineEvent {
        if let Some(run) = &mut self.run {
            run.last_metrics = Some(*metrics);
        }
        match (commanded_q(io.shared), &self.gripper_frames) {
            (Some([l, r]), Some(frames)) => {
                EngineEvent::Settled(settled_metrics(metrics, frames.distance_m(&l, &r)))
            }
            _ => EngineEvent::Abort {
                reason: "no commanded state or frames to measure the gripper distance".into(),
            },
        }
    }

    fn poll_plan(&mut self, now: u64, io: &mut EpisodeIo<'_>, out: &mut Vec<RunnerRequest>) {
        let Some((request_id, pending)) = &self.plan_pending else {
            return;
        };
        let request_id = *request_id;
        let reply = match pending.receive() {
            Ok(None) => return,
            Ok(Some(r)) => *r.payload(),
            Err(e) => {
                self.plan_pending = None;
                return self.peer_fault(format!("planner reply: {e}"), out);
            }
        };
        if let Err(e) = reply.validate() {
            self.plan_pending = None;
            return self.peer_fault(format!("invalid planner reply: {e}"), out);
        }
        if reply.request_id != request_id {
            return;
        }
        self.plan_pending = None;
        if reply.status() == Ok(PlanStatus::Planned) {
            out.push(RunnerRequest::StartMotion {
                request_id,
                plan_id: reply.plan_id,
                samples: reply.samples,
            });
        } else {
            let reason = reply.error.as_str().unwrap_or("no reason given").to_owned();
            self.feed(now, EngineEvent::PlanFailed { request_id, reason }, io, out);
        }
    }

    /// A peer's answer cannot be used: a fault, and the episode is aborted with it — by the
    /// daemon, after it has published and recorded the fault, so the fault is in the episode's
    /// recording before its outcome.
    fn peer_fault(&mut self, msg: String, out: &mut Vec<RunnerRequest>) {
        out.push(RunnerRequest::FaultAndAbort(msg));
    }

    /// Feeds the engine and carries out what it answers.
    fn feed(
        &mut self,
        now: u64,
        event: EngineEvent,
        io: &mut EpisodeIo<'_>,
        out: &mut Vec<RunnerRequest>,
    ) {
        let Some(run) = &mut self.run else {
            return;
        };
        for command in run.engine.handle(now, event) {
            self.carry_out(now, command, io, out);
        }
    }

    fn carry_out(
        &mut self,
        now: u64,
        command: EngineCommand,
        io: &mut EpisodeIo<'_>,
        out: &mut Vec<RunnerRequest>,
    ) {
        let Some(run) = &self.run else {
            return;
        };
        let context = run.context();
        match command {
            EngineCommand::MeasureSettled { since_ns } => {
                self.request_seq += 1;
                let frames = io.config.episode.settled_frames;
                let req = SettledRequest::new(self.request_seq, frames, since_ns);
                let sent = io.settled.map(|c| c.send_copy(req));
                match sent {
                    Some(Ok(p)) => self.settled_pending = Some(p),
                    Some(Err(e)) => {
                        tracing::warn!("settled request: {e}");
                        self.feed(now, EngineEvent::SettledNotReady, io, out);
                    }
                    None => {
                        let reason = "no perception client".to_owned();
                        self.feed(now, EngineEvent::Abort { reason }, io, out);
                    }
                }
            }
            EngineCommand::Plan(order) => self.request_plan(now, order, io, out),
            EngineCommand::Notify(Notice::Measured { metrics }) => {
                let msg = format!(
                    "settled metrics, gripper distance {:.3} m",
                    metrics.gripper_distance_m
                );
                let m = run.last_metrics;
                self.publish(
                    io,
                    EventKind::MetricsMeasured,
                    context,
                    m.as_ref(),
                    &msg,
                    now,
                );
            }
            EngineCommand::Notify(Notice::Decided(record)) => {
                let m = run.last_metrics;
                let text = record.to_string();
                self.publish(io, EventKind::Decision, context, m.as_ref(), &text, now);
                self.record_decision(&record, context, now);
            }
            EngineCommand::Notify(Notice::Reversed(record)) => {
                let m = run.last_metrics;
                let text = record.to_string();
                self.publish(
                    io,
                    EventKind::ActionReversed,
                    context,
                    m.as_ref(),
                    &text,
                    now,
                );
            }
            EngineCommand::Notify(Notice::ActionFinished { action, plan_id }) => {
                let msg = format!("action {action} done (plan {plan_id})");
                self.publish(io, EventKind::ActionFinished, context, None, &msg, now);
            }
            EngineCommand::End(ending) => self.end(&ending, now, io, out),
        }
    }

    fn request_plan(
        &mut self,
        now: u64,
        order: PlanOrder,
        io: &mut EpisodeIo<'_>,
        out: &mut Vec<RunnerRequest>,
    ) {
        let Some(run) = &self.run else {
            return;
        };
        let Some(start) = commanded_q(io.shared) else {
            let reason = "no commanded state".to_owned();
            return self.feed(now, EngineEvent::Abort { reason }, io, out);
        };
        self.request_seq = self.request_seq.max(order.request_id);
        let req = plan_request(&order, run.fling_method, start, run.bag);
        let context = run.context();
        let sent = io.planner.map(|c| c.send_copy(req));
        match sent {
            Some(Ok(pending)) => {
                self.plan_pending = Some((order.request_id, pending));
                let msg = format!(
                    "{:?} requested (request {})",
                    order.action, order.request_id
                );
                self.publish(io, EventKind::ActionPlanned, context, None, &msg, now);
            }
            Some(Err(e)) => {
                let reason = format!("plan request not sent: {e}");
                self.feed(now, EngineEvent::Abort { reason }, io, out);
            }
            None => {
                let reason = "no planner client".to_owned();
                self.feed(now, EngineEvent::Abort { reason }, io, out);
            }
        }
    }

    fn record_decision(&mut self, record: &DecisionRecord, context: EventContext, now: u64) {
        let Some(rec) = &mut self.recording else {
            return;
        };
        let (action, delta_m) = recorded_action(&record.step);
        // The decision's own count and stage: the engine has already counted the action it
        // decided (and may have moved on to refinement) when the decision is carried out.
        let d = bilbo_recording::Decision {
            t_ns: now,
            episode_id: context.episode_id,
            actions_done: record.actions_before,
            stage: wire_stage(record.stage).name().to_owned(),
            action: action.to_owned(),
            delta_m,
            reason: record.to_string(),
            observation: observation_record(&record.observation),
        };
        rec.write(|r| r.decision(&d));
    }

    fn end(
        &mut self,
        ending: &Ending,
        now: u64,
        io: &mut EpisodeIo<'_>,
        out: &mut Vec<RunnerRequest>,
    ) {
        let Some(run) = self.run.take() else {
            return;
        };
        self.settled_pending = None;
        self.plan_pending = None;
        let (phase, kind, result) = match ending.kind {
            EndKind::Succeeded => (
                EpisodePhase::Succeeded,
                EventKind::EpisodeSucceeded,
                bilbo_recording::OutcomeResult::Succeeded,
            ),
            EndKind::Failed => (
                EpisodePhase::Failed,
                EventKind::EpisodeFailed,
                bilbo_recording::OutcomeResult::Failed,
            ),
            EndKind::Aborted => (
                EpisodePhase::Aborted,
                EventKind::EpisodeAborted,
                bilbo_recording::OutcomeResult::Aborted,
            ),
        };
        let actions = run.engine.actions_done();
        let text = format!(
            "episode {} {}: {} ({actions} {})",
            run.id,
            phase.name(),
            ending.reason,
            if actions == 1 { "action" } else { "actions" }
        );
        self.ended = Some(Ended {
            id: run.id,
            phase,
            actions,
            text: text.clone(),
        });
        out.push(RunnerRequest::Watching(false));
        let context = run.context();
        self.publish(io, kind, context, run.last_metrics.as_ref(), &text, now);
        tracing::info!("{text}");
        if let Some(rec) = &mut self.recording {
            let outcome = bilbo_recording::Outcome {
                t_ns: now,
                episode_id: run.id,
                result,
                reason: ending.reason.clone(),
                actions,
                final_observation: run.engine.last_observation().map(observation_record),
            };
            rec.write(|r| r.outcome(&outcome));
            rec.ended_ns = Some(now);
        }
        self.finish_recording(now, false, io.shared);
    }

    /// Publishes an event, and puts it into the recording.
    fn publish(
        &mut self,
        io: &mut EpisodeIo<'_>,
        kind: EventKind,
        context: EventContext,
        metrics: Option<&BagMetricsMsg>,
        msg: &str,
        now: u64,
    ) {
        let ev = io.events.publish(kind, context, metrics, msg, now);
        if let Some(rec) = &mut self.recording {
            rec.event(&ev);
        }
    }

    /// Finishes the recording of the episode that ended once both arms hold (`force`: now).
    /// An episode aborted by a fault or the operator ends while both arms begin their
    /// synchronised stop; the stop's setpoints, the arms' states and any fault until they hold
    /// belong to the episode's record, so the file stays open until then (at most
    /// [`crate::episode_recording::RECORD_AFTER_END_NS`]). Called every supervisor cycle,
    /// before a new episode starts, and when the daemon exits.
    pub fn finish_recording(&mut self, now: u64, force: bool, shared: &Shared) {
        let Some(ended) = self.recording.as_ref().and_then(|r| r.ended_ns) else {
            return;
        };
        let at_rest = shared.arms.iter().all(|a| {
            matches!(
                a.mode(),
                LoopMode::Holding | LoopMode::Faulted | LoopMode::Ended
            )
        });
        let overdue = now.saturating_sub(ended) > crate::episode_recording::RECORD_AFTER_END_NS;
        if !(force || at_rest || overdue) {
            return;
        }
        if let Some(rec) = self.recording.take() {
            let id = rec.episode_id;
            if let Some(path) = rec.finish() {
                tracing::info!("episode {id} recorded in {}", path.display());
            }
        }
    }

    /// One arm tick into the recording (outside an episode nothing is recorded).
    pub fn record_tick(&mut self, arm: Arm, r: &TickRecord) {
        if let Some(rec) = &mut self.recording {
            rec.tick(arm, r);
        }
    }

    /// A fault into the recording.
    pub fn record_fault(&mut self, now: u64, msg: &str) {
        if let Some(rec) = &mut self.recording {
            rec.fault(now, msg);
        }
    }

    /// A trajectory started outside the engine's request (none: plans are recorded here).
    pub fn record_plan(&mut self, now: u64, header: &bilbo_shm_types::TrajectoryHeader) {
        if let Some(rec) = &mut self.recording {
            let p = bilbo_recording::PlanRecord::new(now, header, None);
            rec.write(|r| r.plan(&p));
        }
    }

    /// Perception's frames and metrics into the recording, and its periodic flush; each valid
    /// marker frame's arrival to the [`MarkerWatch`].
    pub fn record_perception(
        &mut self,
        now: u64,
        metrics: Option<&Subscriber<ipc::Service, BagMetricsMsg, ()>>,
        markers: Option<&Subscriber<ipc::Service, MarkerFrame, ()>>,
    ) {
        if let Some(sub) = metrics {
            while let Ok(Some(m)) = sub.receive() {
                let m = *m.payload();
                if m.validate().is_ok()
                    && let Some(rec) = &mut self.recording
                {
                    rec.metrics(&m);
                }
            }
        }
        if let Some(sub) = markers {
            while let Ok(Some(f)) = sub.receive() {
                let f = *f.payload();
                if f.validate().is_ok()
                    && let Some(source) = MarkerSource::from_code(f.source)
                {
                    self.marker_watch.frame(now, source.name());
                }
                if let Some(rec) = &mut self.recording {
                    rec.markers(&f);
                }
            }
        }
        if let Some(rec) = &mut self.recording {
            rec.flush_if_due(now);
        }
    }

    /// The running episode's context for events (none: [`EventContext::NONE`]).
    pub fn event_context(&self) -> EventContext {
        self.run.as_ref().map_or(EventContext::NONE, Run::context)
    }

    /// What `status` and the replies say of the episodes.
    pub fn report(&self) -> EpisodeReport {
        if let Some(run) = &self.run {
            return EpisodeReport {
                phase: EpisodePhase::Running,
                stage: stage_code(&run.engine),
                id: run.id,
                actions: run.engine.actions_done(),
                text: format!("episode {} running: {}", run.id, run.engine.phase().name()),
            };
        }
        match &self.ended {
            Some(e) => EpisodeReport {
                phase: e.phase,
                stage: EpisodeStage::NotRunning,
                id: e.id,
                actions: e.actions,
                text: e.text.clone(),
            },
            None => EpisodeReport {
                phase: EpisodePhase::Idle,
                stage: EpisodeStage::NotRunning,
                id: 0,
                actions: 0,
                text: "no episode yet".into(),
            },
        }
    }
}
