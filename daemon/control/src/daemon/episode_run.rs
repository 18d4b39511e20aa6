//! Running one episode from the supervisor thread: the [`bilbo_episode::Episode`] decides, this
//! code asks the planner for each action's motion, streams it through the same acceptance as
//! every trajectory, waits for the arms to come to rest and the bag to settle, asks perception
//! for the settled metrics, and feeds them back — publishing an event at every step.
//!
//! Nothing here blocks: every stage polls its request or its condition once per supervisor
//! cycle, with a deadline, so a dead planner or perception ends the episode with a clear reason
//! (and the supervisor's heartbeat bounds stop the arms if they were moving).

use std::sync::atomic::Ordering;

use bilbo_episode::{Action, Episode, Mode, Observation, Outcome, Step};
use bilbo_shm_types::{
    BagMetricsMsg, EpisodeCommand, EpisodeMode, EpisodePhase, EpisodeStage, EventKind,
    InitialState, LoopMode, MethodCode, Metric, Name, PlanKind, PlanReply, PlanRequest, PlanStatus,
    SettledReply, SettledRequest, SettledStatus,
};
use iceoryx2::pending_response::PendingResponse;
use iceoryx2::prelude::ipc;

use super::Daemon;
use crate::wire;

/// How long the planner may take for one motion (the first Opt-DMP plan of a method is the
/// longest: a few seconds in a debug build).
const PLAN_TIMEOUT_NS: u64 = 60_000_000_000;
/// Between two settled requests while perception has not enough frames yet.
const SETTLED_RETRY_NS: u64 = 50_000_000;
/// A motion may run this much longer than its duration before the episode gives up on it,
/// unless an arm still streams it: each arm's plan advances at its robot's clock, which is not
/// the PC's (a simulator on a loaded host was seen at 0.2 of real time), and a robot that stops
/// consuming is the supervisor's to stop (state age, errors, divergence of the arms).
const MOTION_GRACE_NS: u64 = 10_000_000_000;

/// The episode's MCAP recording (bilbo-recording): everything both arms received and reported,
/// perception's frames and metrics, every event, decision, fault and plan, the config. Written
/// from this (non-real-time) thread, flushed at least every 100 ms so a killed daemon leaves a
/// readable file. A write error is logged once and ends the recording, never the episode.
pub(super) struct Recording {
    recorder: Option<bilbo_recording::Recorder<std::io::BufWriter<std::fs::File>>>,
    pub(super) path: std::path::PathBuf,
    episode_id: u64,
    /// When the outcome was written: from then on the file is finished as soon as both arms
    /// hold (see [`Daemon::finish_recording`]).
    ended_ns: Option<u64>,
}

/// The longest a recording stays open after its outcome, waiting for the arms to hold.
const RECORD_AFTER_END_NS: u64 = 60_000_000_000;

impl Recording {
    fn write(
        &mut self,
        f: impl FnOnce(
            &mut bilbo_recording::Recorder<std::io::BufWriter<std::fs::File>>,
        ) -> Result<(), bilbo_recording::RecordError>,
    ) {
        if let Some(r) = &mut self.recorder
            && let Err(e) = f(r)
        {
            tracing::error!("recording {} stopped: {e}", self.path.display());
            self.recorder = None;
        }
    }

    /// One arm tick.
    pub(super) fn tick(&mut self, arm: bilbo_shm_types::Arm, r: &crate::handoff::TickRecord) {
        if let Some(sp) = &r.setpoint {
            self.write(|rec| rec.setpoint(arm, sp));
        }
        if let Some(st) = &r.arm_state {
            self.write(|rec| rec.arm_state(arm, st));
        }
    }

    /// A fault.
    pub(super) fn fault(&mut self, t_ns: u64, msg: &str) {
        let f = bilbo_recording::Fault {
            t_ns,
            episode_id: Some(self.episode_id),
            source: "bilbo-control".into(),
            code: "fault".into(),
            message: msg.to_owned(),
            action: "both arms stopped".into(),
        };
        self.write(|rec| rec.fault(&f));
    }

    /// Perception's output.
    pub(super) fn metrics(&mut self, m: &BagMetricsMsg) {
        self.write(|rec| rec.bag_metrics(m));
    }

    /// A marker frame.
    pub(super) fn markers(&mut self, f: &bilbo_shm_types::MarkerFrame) {
        self.write(|rec| rec.markers(f));
    }

    fn event(&mut self, e: &bilbo_shm_types::EpisodeEvent) {
        self.write(|rec| rec.episode_event(e));
    }

    fn flush_if_due(&mut self, now: u64) {
        self.write(|rec| rec.flush_if_due(now).map(|_| ()));
    }

    fn finish(mut self) -> Option<std::path::PathBuf> {
        let r = self.recorder.take()?;
        match r.finish() {
            Ok(_) => Some(self.path),
            Err(e) => {
                tracing::error!("recording {}: {e}", self.path.display());
                None
            }
        }
    }
}

/// `dir/<stem>.mcap`, or the first of `dir/<stem>-2.mcap`, `-3`, ... that does not exist yet:
/// a restarted daemon numbers its episodes from 1 again, and its recordings must not overwrite
/// those of the daemon before it (the recorder truncates) — least of all the one a killed
/// daemon left behind, which is all there is of that episode.
fn unused_path(dir: &std::path::Path, stem: &str) -> std::path::PathBuf {
    let first = dir.join(format!("{stem}.mcap"));
    if !first.exists() {
        return first;
    }
    (2u32..)
        .map(|n| dir.join(format!("{stem}-{n}.mcap")))
        .find(|p| !p.exists())
        .unwrap_or(first)
}

fn observation_record(o: &Observation) -> bilbo_recording::Observation {
    bilbo_recording::Observation {
        area_ratio: o.area_ratio,
        volume_ratio: o.volume_ratio,
        elongation: o.elongation,
        gripper_distance_m: Some(o.gripper_distance_m),
    }
}

type PlanPending = PendingResponse<ipc::Service, PlanRequest, (), PlanReply, ()>;
type SettledPending = PendingResponse<ipc::Service, SettledRequest, (), SettledReply, ()>;

/// Where an episode is.
enum Stage {
    /// Measure the bag before deciding (the first observation, and after every motion).
    Settling { until_ns: u64 },
    /// Waiting for perception's settled metrics.
    Measuring {
        pending: Option<SettledPending>,
        since_ns: u64,
        next_try_ns: u64,
        deadline_ns: u64,
    },
    /// Waiting for the planner.
    Planning {
        pending: PlanPending,
        request_id: u64,
        deadline_ns: u64,
    },
    /// The plan's trajectory is streaming.
    Moving { plan_id: u64, deadline_ns: u64 },
}

/// The episode being run.
pub(super) struct EpisodeRun {
    pub(super) id: u64,
    pub(super) episode: Episode,
    bag: Name,
    method: MethodCode,
    stage: Stage,
    action: Option<Action>,
    range: (f64, f64),
    last_metrics: Option<BagMetricsMsg>,
    last_observation: Option<Observation>,
}

/// How the last episode ended (for `status`).
#[derive(Debug, Clone)]
pub(super) struct Ended {
    pub(super) id: u64,
    pub(super) phase: EpisodePhase,
    pub(super) actions: u32,
    pub(super) text: String,
}

fn mode_of(m: EpisodeMode) -> Mode {
    match m {
        EpisodeMode::DynamicOnly => Mode::DynamicOnly,
        EpisodeMode::RefinementOnly => Mode::RefineOnly,
        EpisodeMode::Bilbo => Mode::Bilbo,
    }
}

fn stage_code(run: &EpisodeRun) -> EpisodeStage {
    match run.episode.stage() {
        bilbo_episode::Stage::Dynamic => EpisodeStage::Dynamic,
        bilbo_episode::Stage::Refinement => EpisodeStage::Refinement,
    }
}

impl Daemon {
    /// `episode start`: checks, then the first observation.
    pub(super) fn start_episode(
        &mut self,
        cmd: &EpisodeCommand,
        now: u64,
    ) -> Result<String, String> {
        if self.run.is_some() {
            return Err("refused: an episode is already running".into());
        }
        if let Some(reason) = self.supervisor.latched() {
            return Err(format!("refused: a fault is latched ({reason})"));
        }
        for arm in bilbo_shm_types::Arm::BOTH {
            let mode = self.shared.arms[arm.index()].mode();
            if mode != LoopMode::Holding {
                return Err(format!(
                    "refused: the {} arm is {}",
                    arm.name(),
                    mode.name()
                ));
            }
        }
        let bag_name = cmd.bag.as_str().unwrap_or_default().to_owned();
        let bag = self.options.config.bag(&bag_name).ok_or_else(|| {
            format!(
                "refused: unknown bag {bag_name:?}; known: {}",
                self.options.config.bag_names().join(", ")
            )
        })?;
        let mode = EpisodeMode::decode(
            cmd.mode,
            bilbo_shm_types::Field::new("EpisodeCommand", "mode"),
        )
        .map_err(|e| e.to_string())?;
        let method = MethodCode::decode(
            cmd.method,
            bilbo_shm_types::Field::new("EpisodeCommand", "method"),
        )
        .map_err(|e| e.to_string())?;
        let state = InitialState::decode(
            cmd.state,
            bilbo_shm_types::Field::new("EpisodeCommand", "state"),
        )
        .map_err(|e| e.to_string())?;
        if let Some(measured) = &self.options.stack_bag
            && !measured.eq_ignore_ascii_case(&bag_name)
        {
            return Err(format!(
                "refused: this stack's perception measures bag {measured}, not {bag_name}; \
                 restart it for bag {bag_name} (`bilboctl down`, `bilboctl up --bag {bag_name}`)"
            ));
        }
        if let Some(simulated) = self.options.sim_state
            && simulated != state
        {
            return Err(format!(
                "refused: the simulated bag starts every episode in the {} state, not {}; \
                 restart the stack with `--state {}`",
                simulated.name(),
                state.name(),
                state.name()
            ));
        }
        let range = bag.gripper_distance_range_m();
        let episode = Episode::new(mode_of(mode), &self.options.config.episode, range)
            .map_err(|e| format!("refused: {e}"))?;
        if self.planner_client.is_none() || self.settled_client.is_none() {
            return Err("refused: the planner or perception services could not be opened".into());
        }
        self.episode_seq += 1;
        let id = self.episode_seq;
        let mut run = EpisodeRun {
            id,
            episode,
            bag: cmd.bag,
            method: if method == MethodCode::Linear {
                MethodCode::Opt
            } else {
                method
            },
            stage: Stage::Settling { until_ns: now },
            action: None,
            range,
            last_metrics: None,
            last_observation: None,
        };
        // The recording starts with the episode (the last one's is finished: the arms hold).
        self.finish_recording(now, true);
        let dir = std::path::PathBuf::from(&self.options.config.control.recording_dir);
        let path = unused_path(
            &dir,
            &format!(
                "episode-{id}-{bag_name}-{}-{}-{}",
                state.name(),
                mode.name(),
                method.name()
            ),
        );
        let e = &self.options.config.episode;
        let info = bilbo_recording::EpisodeInfo::new(
            id,
            mode,
            &bag_name,
            state,
            method,
            mode_of(mode).budget(e),
            bilbo_recording::Targets {
                open_area_ratio: e.open_area_ratio,
                open_volume_ratio: e.open_volume_ratio,
                elongation_tolerance: e.elongation_tolerance,
            },
            now,
        );
        let recorder = std::fs::create_dir_all(&dir)
            .map_err(|e| e.to_string())
            .and_then(|()| {
                bilbo_recording::Recorder::create(
                    &path,
                    &info,
                    &self.options.config,
                    bilbo_recording::RecorderOptions::default(),
                    now,
                )
                .map_err(|e| e.to_string())
            });
        match recorder {
            Ok(r) => {
                self.recorder = Some(Recording {
                    recorder: Some(r),
                    path: path.clone(),
                    episode_id: id,
                    ended_ns: None,
                });
            }
            Err(e) => {
                return Err(format!(
                    "refused: the recording {} cannot be written: {e} (nothing is lost: no \
                     episode runs unrecorded)",
                    path.display()
                ));
            }
        }
        let msg = format!(
            "episode {id} started: bag {bag_name}, {} state, {} mode, {} method",
            state.name(),
            mode.name(),
            method.name()
        );
        self.bounds.max_planner_age_ns =
            Some(self.options.config.control.max_planner_age_ms * 1_000_000);
        self.bounds.max_perception_age_ns =
            Some(self.options.config.control.max_perception_age_ms * 1_000_000);
        self.supervisor.set_bounds(self.bounds);
        run.stage = Stage::Settling { until_ns: now };
        self.run = Some(run);
        self.episode_event(EventKind::EpisodeStarted, None, &msg, now);
        tracing::info!("{msg}");
        Ok(msg)
    }

    /// Ends the running episode.
    pub(super) fn end_episode(&mut self, phase: EpisodePhase, why: &str, now: u64) {
        let Some(run) = self.run.take() else {
            return;
        };
        let kind = match phase {
            EpisodePhase::Succeeded => EventKind::EpisodeSucceeded,
            EpisodePhase::Failed => EventKind::EpisodeFailed,
            _ => EventKind::EpisodeAborted,
        };
        let text = format!(
            "episode {} {}: {why} ({} actions)",
            run.id,
            phase.name(),
            run.episode.actions_done()
        );
        self.ended = Some(Ended {
            id: run.id,
            phase,
            actions: run.episode.actions_done(),
            text: text.clone(),
        });
        self.bounds.max_planner_age_ns = None;
        self.bounds.max_perception_age_ns = None;
        self.supervisor.set_bounds(self.bounds);
        self.event_for(&run, kind, run.last_metrics.as_ref(), &text, now);
        tracing::info!("{text}");
        if let Some(rec) = &mut self.recorder {
            let outcome = bilbo_recording::Outcome {
                t_ns: now,
                episode_id: run.id,
                result: match phase {
                    EpisodePhase::Succeeded => bilbo_recording::OutcomeResult::Succeeded,
                    EpisodePhase::Failed => bilbo_recording::OutcomeResult::Failed,
                    _ => bilbo_recording::OutcomeResult::Aborted,
                },
                reason: why.to_owned(),
                actions: run.episode.actions_done(),
                final_observation: run.last_observation.as_ref().map(observation_record),
            };
            rec.write(|r| r.outcome(&outcome));
            rec.ended_ns = Some(now);
        }
        self.finish_recording(now, false);
    }

    /// Finishes the recording of the episode that ended once both arms hold (`force`: now).
    /// An episode aborted by a fault or the operator ends while both arms begin their
    /// synchronised stop; the stop's setpoints, the arms' states and any fault until they hold
    /// belong to the episode's record, so the file stays open until then (at most
    /// [`RECORD_AFTER_END_NS`]). Called every supervisor cycle, before a new episode starts,
    /// and when the daemon exits.
    pub(super) fn finish_recording(&mut self, now: u64, force: bool) {
        let Some(ended) = self.recorder.as_ref().and_then(|r| r.ended_ns) else {
            return;
        };
        let at_rest = self.shared.arms.iter().all(|a| {
            matches!(
                a.mode(),
                LoopMode::Holding | LoopMode::Faulted | LoopMode::Ended
            )
        });
        if !(force || at_rest || now.saturating_sub(ended) > RECORD_AFTER_END_NS) {
            return;
        }
        if let Some(rec) = self.recorder.take() {
            let id = rec.episode_id;
            if let Some(path) = rec.finish() {
                tracing::info!("episode {id} recorded in {}", path.display());
            }
        }
    }

    /// Aborts the running episode (operator or fault): the arms are being stopped by the caller.
    pub(super) fn abort_episode(&mut self, why: &str, now: u64) {
        if self.run.is_some() {
            self.end_episode(EpisodePhase::Aborted, why, now);
        }
    }

    fn episode_event(
        &mut self,
        kind: EventKind,
        metrics: Option<&BagMetricsMsg>,
        msg: &str,
        now: u64,
    ) {
        if let Some(run) = self.run.take() {
            self.event_for(&run, kind, metrics, msg, now);
            self.run = Some(run);
        }
    }

    fn event_for(
        &mut self,
        run: &EpisodeRun,
        kind: EventKind,
        metrics: Option<&BagMetricsMsg>,
        msg: &str,
        now: u64,
    ) {
        self.event_seq += 1;
        let ev = wire::event(
            self.event_seq,
            now,
            kind,
            stage_code(run),
            run.id,
            run.episode.actions_done(),
            metrics,
            msg,
        );
        if let Err(e) = self.events.send_copy(ev) {
            tracing::warn!("event not published: {e:?}");
        }
        if let Some(rec) = &mut self.recorder {
            rec.event(&ev);
        }
    }

    /// Perception's frames and metrics into the recording, and its periodic flush; each valid
    /// marker frame's arrival to the [`bilbo_episode::MarkerWatch`].
    pub(super) fn record_perception(&mut self, now: u64) {
        if let Some(sub) = &self.metrics_sub {
            while let Ok(Some(m)) = sub.receive() {
                let m = *m.payload();
                if m.validate().is_ok()
                    && let Some(rec) = &mut self.recorder
                {
                    rec.metrics(&m);
                }
            }
        }
        if let Some(sub) = &self.markers_sub {
            while let Ok(Some(f)) = sub.receive() {
                let f = *f.payload();
                if f.validate().is_ok()
                    && let Some(source) = bilbo_shm_types::MarkerSource::from_code(f.source)
                {
                    self.marker_watch.frame(now, source.name());
                }
                if let Some(rec) = &mut self.recorder {
                    rec.markers(&f);
                }
            }
        }
        if let Some(rec) = &mut self.recorder {
            rec.flush_if_due(now);
        }
    }

    /// One supervisor cycle of the running episode.
    pub(super) fn step_episode(&mut self, now: u64) {
        let Some(mut run) = self.run.take() else {
            self.finish_recording(now, false);
            return;
        };
        let next = self.advance(&mut run, now);
        self.run = Some(run);
        if let Some((phase, why)) = next {
            self.end_episode(phase, &why, now);
        }
    }

    /// Moves `run` on; `Some` ends the episode.
    fn advance(&mut self, run: &mut EpisodeRun, now: u64) -> Option<(EpisodePhase, String)> {
        match &mut run.stage {
            Stage::Settling { until_ns } => {
                if now >= *until_ns {
                    run.stage = Stage::Measuring {
                        pending: None,
                        since_ns: *until_ns,
                        next_try_ns: now,
                        deadline_ns: now + self.options.config.episode.settled_timeout_ns(),
                    };
                }
                None
            }
            Stage::Measuring {
                pending,
                since_ns,
                next_try_ns,
                deadline_ns,
            } => {
                if now > *deadline_ns {
                    return Some((
                        EpisodePhase::Aborted,
                        "perception gave no settled metrics in time".into(),
                    ));
                }
                // Without new frames there is nothing to measure: end now, naming the source.
                if let Err(quiet) = self.marker_watch.check(now, *since_ns) {
                    let msg = quiet.to_string();
                    tracing::error!("{msg}");
                    self.publish_event(EventKind::Fault, run.id, &msg, now);
                    return Some((
                        EpisodePhase::Aborted,
                        format!("perception cannot measure: {msg}"),
                    ));
                }
                if let Some(p) = pending.as_ref() {
                    match p.receive() {
                        Ok(Some(r)) => {
                            let reply = *r.payload();
                            *pending = None;
                            match reply.validate().and_then(|()| reply.status()) {
                                Ok(SettledStatus::Ready) => {
                                    let metrics = reply.metrics;
                                    return self.decide(run, metrics, now);
                                }
                                Ok(SettledStatus::NotEnoughFrames) => {
                                    *next_try_ns = now + SETTLED_RETRY_NS;
                                }
                                Ok(SettledStatus::Failed) => {
                                    *next_try_ns = now + SETTLED_RETRY_NS;
                                }
                                Err(e) => {
                                    tracing::warn!("invalid settled reply: {e}");
                                    *next_try_ns = now + SETTLED_RETRY_NS;
                                }
                            }
                        }
                        Ok(None) => {}
                        Err(e) => {
                            tracing::warn!("settled receive: {e:?}");
                            *pending = None;
                        }
                    }
                    return None;
                }
                if now >= *next_try_ns
                    && let Some(client) = &self.settled_client
                {
                    self.request_seq += 1;
                    let frames = self.options.config.episode.settled_frames;
                    let req = SettledRequest::new(self.request_seq, frames, *since_ns);
                    match client.send_copy(req) {
                        Ok(p) => *pending = Some(p),
                        Err(e) => {
                            tracing::warn!("settled request: {e:?}");
                            *next_try_ns = now + SETTLED_RETRY_NS;
                        }
                    }
                }
                None
            }
            Stage::Planning {
                pending,
                request_id,
                deadline_ns,
            } => {
                if now > *deadline_ns {
                    return Some((
                        EpisodePhase::Aborted,
                        "the planner did not answer in time".into(),
                    ));
                }
                let reply = match pending.receive() {
                    Ok(Some(r)) => *r.payload(),
                    Ok(None) => return None,
                    Err(e) => {
                        return self.peer_fault(format!("planner reply: {e:?}"), now);
                    }
                };
                if let Err(e) = reply.validate() {
                    return self.peer_fault(format!("invalid planner reply: {e}"), now);
                }
                if reply.request_id != *request_id {
                    return None;
                }
                if reply.status() != Ok(PlanStatus::Planned) {
                    let why = reply.error.as_str().unwrap_or("no reason given").to_owned();
                    return Some((
                        EpisodePhase::Aborted,
                        format!("the planner could not plan: {why}"),
                    ));
                }
                // The planner publishes before it replies: the trajectory is there.
                self.receive_trajectories(now);
                let matches = self.newest.as_ref().is_some_and(|rx| {
                    rx.header.plan_id == reply.plan_id && rx.header.request_id == *request_id
                });
                if !matches {
                    return self.peer_fault(
                        format!(
                            "plan {} was announced but its trajectory did not arrive",
                            reply.plan_id
                        ),
                        now,
                    );
                }
                let header = self.newest.as_ref().map(|rx| rx.header);
                match self.execute() {
                    Ok(msg) => {
                        if let (Some(h), Some(rec)) = (header, &mut self.recorder) {
                            let p = bilbo_recording::PlanRecord::new(now, &h, None);
                            rec.write(|r| r.plan(&p));
                        }
                        let duration_ns = u64::from(reply.samples) * 1_000_000;
                        let plan_id = reply.plan_id;
                        self.event_for(run, EventKind::ActionStarted, None, &msg, now);
                        run.stage = Stage::Moving {
                            plan_id,
                            deadline_ns: now + duration_ns + MOTION_GRACE_NS,
                        };
                        None
                    }
                    Err(msg) => {
                        self.rejected += 1;
                        self.peer_fault(msg, now)
                    }
                }
            }
            Stage::Moving {
                plan_id,
                deadline_ns,
            } => {
                let done = self.shared.arms.iter().all(|a| {
                    a.finished_plan_id.load(Ordering::Relaxed) == *plan_id
                        && a.mode() == LoopMode::Holding
                });
                if done {
                    let msg = format!(
                        "action {} done (plan {plan_id})",
                        run.episode.actions_done() + 1
                    );
                    self.event_for(run, EventKind::ActionFinished, None, &msg, now);
                    let settle = (self.options.config.episode.settle_time_s * 1e9) as u64;
                    run.stage = Stage::Settling {
                        until_ns: now + settle,
                    };
                    return None;
                }
                let stopped = self.shared.stop_requested.load(Ordering::Relaxed);
                if stopped {
                    return Some((
                        EpisodePhase::Aborted,
                        "the arms were stopped during the motion".into(),
                    ));
                }
                let streaming = self
                    .shared
                    .arms
                    .iter()
                    .any(|a| a.plan_id.load(Ordering::Relaxed) == *plan_id);
                if now > *deadline_ns && !streaming {
                    return Some((
                        EpisodePhase::Aborted,
                        format!("plan {plan_id} did not finish"),
                    ));
                }
                None
            }
        }
    }

    /// What the planner sent cannot be used: a fault (published, and in the episode's
    /// recording, as a trajectory refused outside an episode is), and the episode is aborted
    /// with it as the reason.
    fn peer_fault(&mut self, msg: String, now: u64) -> Option<(EpisodePhase, String)> {
        self.fault(&msg, now);
        Some((EpisodePhase::Aborted, msg))
    }

    /// The settled metrics are in: decide the next step.
    fn decide(
        &mut self,
        run: &mut EpisodeRun,
        metrics: BagMetricsMsg,
        now: u64,
    ) -> Option<(EpisodePhase, String)> {
        run.last_metrics = Some(metrics);
        let distance = match (
            self.commanded(bilbo_shm_types::Arm::Left),
            self.commanded(bilbo_shm_types::Arm::Right),
            &self.gripper_frames,
        ) {
            (Ok(l), Ok(r), Some(frames)) => frames.distance_m(&l.q, &r.q),
            _ => {
                return Some((
                    EpisodePhase::Aborted,
                    "no commanded state or frames to measure the gripper distance".into(),
                ));
            }
        };
        // The rim is held at the range's end when the arms are beyond it (the fling's end pose
        // can be); the decision is taken on the distance the bag sees, and the event says so.
        let seen = distance.clamp(run.range.0, run.range.1);
        let obs = Observation {
            area_ratio: metrics.get(Metric::AreaRatio),
            volume_ratio: metrics.get(Metric::VolumeRatio),
            elongation: metrics.get(Metric::Elongation),
            gripper_distance_m: seen,
        };
        self.event_for(
            run,
            EventKind::MetricsMeasured,
            Some(&metrics),
            &format!("settled metrics, gripper distance {distance:.3} m"),
            now,
        );
        run.last_observation = Some(obs);
        let step = run.episode.decide(&obs);
        let text = run
            .episode
            .decisions()
            .last()
            .map_or_else(|| format!("{step:?}"), ToString::to_string);
        self.event_for(run, EventKind::Decision, Some(&metrics), &text, now);
        if let Some(rec) = &mut self.recorder {
            let (action, delta_m) = match &step {
                Step::Act {
                    action: Action::Fling,
                    ..
                } => ("fling", None),
                Step::Act {
                    action: Action::Refine { delta_m },
                    reason,
                } => (
                    if matches!(reason, bilbo_episode::Reason::Reversal) {
                        "reverse"
                    } else {
                        "refine"
                    },
                    Some(*delta_m),
                ),
                Step::Done(_) => ("stop", None),
            };
            let d = bilbo_recording::Decision {
                t_ns: now,
                episode_id: run.id,
                actions_done: run.episode.actions_done(),
                stage: stage_code(run).name().to_owned(),
                action: action.to_owned(),
                delta_m,
                reason: text.clone(),
                observation: observation_record(&obs),
            };
            rec.write(|r| r.decision(&d));
        }
        match step {
            Step::Done(outcome) => {
                let phase = match outcome {
                    Outcome::Succeeded => EpisodePhase::Succeeded,
                    _ => EpisodePhase::Failed,
                };
                Some((phase, outcome.name().to_owned()))
            }
            Step::Act { action, reason } => {
                if matches!(reason, bilbo_episode::Reason::Reversal) {
                    self.event_for(run, EventKind::ActionReversed, Some(&metrics), &text, now);
                }
                run.action = Some(action);
                let (kind, method, step_m) = match action {
                    Action::Fling => (PlanKind::DynamicPrimitive, run.method, 0.0),
                    Action::Refine { delta_m } => {
                        (PlanKind::RefinementStep, MethodCode::Linear, delta_m)
                    }
                };
                let start = match (
                    self.commanded(bilbo_shm_types::Arm::Left),
                    self.commanded(bilbo_shm_types::Arm::Right),
                ) {
                    (Ok(l), Ok(r)) => [l.q, r.q],
                    _ => return Some((EpisodePhase::Aborted, "no commanded state".into())),
                };
                self.request_seq += 1;
                let request_id = self.request_seq;
                let req = PlanRequest::new(request_id, kind, method, step_m, start, run.bag);
                let Some(client) = &self.planner_client else {
                    return Some((EpisodePhase::Aborted, "no planner client".into()));
                };
                match client.send_copy(req) {
                    Ok(pending) => {
                        self.event_for(
                            run,
                            EventKind::ActionPlanned,
                            None,
                            &format!("{action:?} requested (request {request_id})"),
                            now,
                        );
                        run.stage = Stage::Planning {
                            pending,
                            request_id,
                            deadline_ns: now + PLAN_TIMEOUT_NS,
                        };
                        None
                    }
                    Err(e) => Some((
                        EpisodePhase::Aborted,
                        format!("plan request not sent: {e:?}"),
                    )),
                }
            }
        }
    }

    /// The reply to `status` while or after an episode.
    pub(super) fn episode_report(&self) -> (EpisodePhase, EpisodeStage, u64, u32, String) {
        if let Some(run) = &self.run {
            let stage = match &run.stage {
                Stage::Settling { .. } => "settling",
                Stage::Measuring { .. } => "measuring",
                Stage::Planning { .. } => "planning",
                Stage::Moving { .. } => "moving",
            };
            return (
                EpisodePhase::Running,
                stage_code(run),
                run.id,
                run.episode.actions_done(),
                format!("episode {} running: {stage}", run.id),
            );
        }
        match &self.ended {
            Some(e) => (
                e.phase,
                EpisodeStage::NotRunning,
                e.id,
                e.actions,
                e.text.clone(),
            ),
            None => (
                EpisodePhase::Idle,
                EpisodeStage::NotRunning,
                0,
                0,
                "no episode yet".into(),
            ),
        }
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]

    #[test]
    fn a_taken_recording_name_gets_the_next_free_suffix() {
        struct Dir(std::path::PathBuf);
        impl Drop for Dir {
            fn drop(&mut self) {
                let _ = std::fs::remove_dir_all(&self.0);
            }
        }
        impl Dir {
            fn path(&self) -> &std::path::Path {
                &self.0
            }
        }
        let dir =
            Dir(std::env::temp_dir()
                .join(format!("bilbo-control-unused-path-{}", std::process::id())));
        std::fs::create_dir_all(dir.path()).unwrap();
        let first = super::unused_path(dir.path(), "episode-1-A-hard-bilbo-opt");
        assert_eq!(first, dir.path().join("episode-1-A-hard-bilbo-opt.mcap"));
        std::fs::write(&first, b"a killed daemon's recording").unwrap();
        let second = super::unused_path(dir.path(), "episode-1-A-hard-bilbo-opt");
        assert_eq!(second, dir.path().join("episode-1-A-hard-bilbo-opt-2.mcap"));
        std::fs::write(&second, b"").unwrap();
        assert_eq!(
            super::unused_path(dir.path(), "episode-1-A-hard-bilbo-opt"),
            dir.path().join("episode-1-A-hard-bilbo-opt-3.mcap")
        );
        assert_eq!(
            std::fs::read(&first).unwrap(),
            b"a killed daemon's recording"
        );
    }
}
