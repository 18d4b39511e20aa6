//! The supervisor thread of bilbo-control: everything that is not the 1 kHz tick. It wires the
//! role objects and runs their cycle, as a controller manager does:
//!
//! - [`Ports`]: every service and port, and their keep-alives;
//! - [`ArmThreads`]: the two real-time arm threads and what they share with this one;
//! - [`PlanGate`]: trajectories in, acceptance, the start on both arms;
//! - [`EpisodeRunner`]: the episode engine with the planner, perception and the recording;
//! - the [`Supervisor`] (`bilbo-control-core`): whether both arms must stop, and when a stop
//!   may be released;
//! - [`StatusReporter`]: the status blackboard, heartbeat, systemd's watchdog and STATUS=.
//!
//! Each cycle (every [`CYCLE`]): termination signals, peers' heartbeats, the arm threads'
//! events, records and statistics, new trajectories, operators' commands, the supervisor, the
//! episode, the recording of perception, the status. A stop is one flag both arm threads read
//! every tick, so both start their synchronised stop on the same tick (or the next).

use std::sync::atomic::Ordering;
use std::time::Duration;

use bilbo_config::BilboConfig;
use bilbo_control_core::{
    Freshness, Release, StopReason, Supervisor, SupervisorBounds, SupervisorInputs,
    TerminationSignal,
};
use bilbo_process::rt::{self, CpuDmaLatency};
use bilbo_process::{Termination, monotonic_ns};
use bilbo_shm_types::{
    Arm, CommandCode, EpisodeCommand, EpisodeReply, EventKind, HealthStatus, LoopMode,
    MAX_TRAJECTORY_SAMPLES, ProcessKind, ReplyStatus, ServiceNames,
};

use crate::arm_threads::{ArmThreads, ThreadEnd};
use crate::episode_runner::{EpisodeIo, EpisodeRunner, RunnerRequest, StartChecks};
use crate::error::{CommandRefusal, ControlError, ExecuteRefusal};
use crate::events::EventContext;
use crate::handoff::{ArmShared, PlanProgress, RtEvent};
use crate::messages;
use crate::plan_gate::{ArmSetup, PlanGate, Started};
use crate::ports::Ports;
use crate::status_board::StatusReporter;

/// The supervisor's cycle.
pub const CYCLE: Duration = Duration::from_millis(2);
/// How long a stop may take to reach rest when the daemon exits.
const EXIT_STOP_NS: u64 = 10_000_000_000;
/// Plan buffers per arm: one streaming, one receiving the next plan.
const PLAN_BUFFERS_PER_ARM: usize = 2;

/// What the daemon is started with.
#[derive(Debug, Clone)]
pub struct DaemonOptions {
    /// iceoryx2 domain.
    pub domain: Option<String>,
    /// Service names.
    pub names: ServiceNames,
    /// The configuration.
    pub config: BilboConfig,
    /// The bag the stack's perception measures: episodes for another bag are refused (None:
    /// not checked).
    pub stack_bag: Option<String>,
    /// The simulated bag's initial state: episodes asking for the other are refused (None: a
    /// real bag, not checked).
    pub sim_state: Option<bilbo_shm_types::InitialState>,
}

/// The running daemon.
pub struct Daemon {
    options: DaemonOptions,
    ports: Ports,
    arms: ArmThreads,
    gate: PlanGate,
    runner: EpisodeRunner,
    supervisor: Supervisor,
    bounds: SupervisorBounds,
    status: StatusReporter,
    termination: Termination,
    ready: bool,
    _dma: Option<CpuDmaLatency>,
}

impl std::fmt::Debug for Daemon {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Daemon")
            .field("prefix", &self.options.names.prefix())
            .finish()
    }
}

/// Memory locked and the CPU's DMA latency held, as configured (a warning when refused: the
/// daemon runs, less well).
fn real_time_setup(config: &BilboConfig) -> Option<CpuDmaLatency> {
    let k = &config.control;
    if k.lock_memory
        && let Err(w) = rt::lock_memory()
    {
        tracing::warn!("{w}");
    }
    if !k.cpu_dma_latency {
        return None;
    }
    CpuDmaLatency::hold_zero()
        .map_err(|w| tracing::warn!("{w}"))
        .ok()
}

/// What the episode runner uses of the daemon, borrowed field by field (the runner itself is
/// another field).
fn episode_io<'a>(
    options: &'a DaemonOptions,
    arms: &'a ArmThreads,
    ports: &'a mut Ports,
) -> EpisodeIo<'a> {
    EpisodeIo {
        config: &options.config,
        shared: &arms.shared,
        events: &mut ports.events,
        planner: ports.planner.as_ref(),
        settled: ports.settled.as_ref(),
    }
}

impl Daemon {
    /// Opens every service, allocates every buffer and starts both arm threads.
    ///
    /// # Errors
    /// A service, a configuration value or an arm thread the daemon cannot run without.
    pub fn start(options: DaemonOptions, termination: Termination) -> Result<Daemon, ControlError> {
        let c = &options.config;
        let (left_limits, right_limits) = c.arm_limits();
        let setup = [
            ArmSetup {
                limits: left_limits,
                model: bilbo_process::robot_model_code(c.arms.left.robot),
            },
            ArmSetup {
                limits: right_limits,
                model: bilbo_process::robot_model_code(c.arms.right.robot),
            },
        ];
        let dma = real_time_setup(c);
        let ports = Ports::open(
            options.domain.as_deref(),
            &options.names,
            c.control.arm_wait_ms,
        )?;
        let bounds = SupervisorBounds {
            max_arm_state_age_ns: c.control.max_arm_state_age_ms * 1_000_000,
            max_planner_age_ns: None,
            max_perception_age_ns: None,
            max_index_divergence: Some(c.control.max_index_divergence),
        };
        let rest = bilbo_trajectory::RestTolerance {
            velocity: c.limits.rest_velocity,
            acceleration: c.limits.rest_acceleration,
        };
        let gate = PlanGate::new(
            setup.clone(),
            rest,
            PLAN_BUFFERS_PER_ARM,
            MAX_TRAJECTORY_SAMPLES,
        );
        let arms = ArmThreads::spawn(options.domain.as_deref(), &options.names, c, &setup)?;
        Ok(Daemon {
            runner: EpisodeRunner::new(c),
            ports,
            arms,
            gate,
            supervisor: Supervisor::new(bounds),
            bounds,
            status: StatusReporter::new(monotonic_ns()),
            termination,
            ready: false,
            _dma: dma,
            options,
        })
    }

    /// Runs until SIGTERM/SIGINT (both arms stopped and at rest, then exit) or an arm thread
    /// that cannot run.
    ///
    /// # Errors
    /// An arm thread that ended.
    pub fn run(mut self) -> Result<(), ControlError> {
        let result = self.cycle_until_done();
        self.arms
            .shared
            .stop_requested
            .store(true, Ordering::Relaxed);
        // Give a running stop time to reach rest before the threads end; its records go on into
        // the last episode's recording, finished at rest.
        let deadline = monotonic_ns() + EXIT_STOP_NS;
        while !self.arms.quiet() && monotonic_ns() < deadline {
            self.drain_arm_threads(monotonic_ns());
            std::thread::sleep(CYCLE);
        }
        self.arms.shared.exit.store(true, Ordering::Relaxed);
        self.drain_arm_threads(monotonic_ns());
        self.runner
            .finish_recording(monotonic_ns(), true, &self.arms.shared);
        bilbo_process::notify::stopping("stopping: arms at rest");
        let _ = self
            .ports
            .heartbeat
            .send(HealthStatus::Stopping, monotonic_ns());
        self.arms.join();
        self.publish_status(monotonic_ns());
        result
    }

    fn cycle_until_done(&mut self) -> Result<(), ControlError> {
        loop {
            let now = monotonic_ns();
            if let Some(signal) = self.termination.requested() {
                tracing::info!("{signal:?}: stopping both arms");
                self.latch(StopReason::Signal { signal }, now);
                return Ok(());
            }
            if let Some(ThreadEnd { arm, end }) = self.arms.ended() {
                return Err(ControlError::ArmThread {
                    arm: arm.name(),
                    end,
                });
            }
            self.ports.peers.poll(now);
            self.drain_arm_threads(now);
            self.receive_trajectories(now);
            self.serve_commands(now);
            self.supervise(now);
            self.step_episode(now);
            self.runner.record_perception(
                now,
                self.ports.metrics.as_ref(),
                self.ports.markers.as_ref(),
            );
            if !self.ready && self.arms.all_started() {
                self.ready = true;
                tracing::info!("both arm loops running");
                bilbo_process::notify::ready("ready: both arms holding");
            }
            self.housekeeping(now);
            std::thread::sleep(CYCLE);
        }
    }

    fn drain_arm_threads(&mut self, now: u64) {
        for arm in Arm::BOTH {
            let a = &self.arms.shared.arms[arm.index()];
            while let Some(b) = a.returned.pop() {
                self.gate.give_back(arm, b);
            }
            while let Some(s) = a.stats.pop() {
                self.status.stats(arm, s);
            }
            while let Some(r) = a.records.pop() {
                self.runner.record_tick(arm, &r);
            }
            // At most the queue's capacity per cycle: the queue is bounded.
            while let Some(e) = self.arms.shared.arms[arm.index()].events.pop() {
                self.on_rt_event(arm, e, now);
            }
        }
    }

    fn on_rt_event(&mut self, arm: Arm, e: RtEvent, now: u64) {
        match e {
            RtEvent::Began { plan_id } => {
                tracing::info!("{} arm: streaming plan {plan_id}", arm.name())
            }
            RtEvent::Finished { plan_id } => {
                tracing::info!("{} arm: plan {plan_id} done", arm.name())
            }
            RtEvent::BeginRefused { plan_id, error } => {
                let msg = format!(
                    "{} arm refused plan {plan_id} at its start: {error}",
                    arm.name()
                );
                self.fault(&msg, now);
                // The other arm may have begun: stop both.
                self.request_stop();
            }
            RtEvent::StopStarted { cause } => {
                tracing::warn!("{} arm: synchronised stop ({cause:?})", arm.name());
            }
            RtEvent::Prevented { violation } => {
                let msg = format!("{} arm: a setpoint was held back: {violation}", arm.name());
                self.fault(&msg, now);
            }
            RtEvent::AtRest => tracing::info!("{} arm: at rest after the stop", arm.name()),
            RtEvent::Reheld { from, to } => tracing::warn!(
                "{} arm: idle at a commanded position of its own (a restarted or reconnected \
                 controller), not at the hold: holding there now ({to:?}; the hold was {from:?})",
                arm.name()
            ),
            RtEvent::ReholdRefused { at, error } => {
                let msg = format!(
                    "{} arm is idle at {at:?}, where the daemon cannot hold it: {error}; it takes \
                     no motion until it is moved inside the limits by hand (guiding mode)",
                    arm.name()
                );
                self.fault(&msg, now);
            }
        }
    }

    /// Asks both arm processes for Franka's error recovery (through their threads: see
    /// [`crate::handoff::ArmShared::recover_requests`]) and says what each reported.
    fn ask_recovery(&mut self) -> String {
        let flags = self
            .arms
            .shared
            .arms
            .each_ref()
            .map(|a| a.error_flags.load(Ordering::Relaxed));
        for a in &self.arms.shared.arms {
            a.recover_requests.fetch_add(1, Ordering::Relaxed);
        }
        let text = crate::events::recover_text(flags);
        tracing::warn!("{text}");
        text
    }

    fn request_stop(&mut self) {
        self.arms
            .shared
            .stop_requested
            .store(true, Ordering::Relaxed);
        self.supervisor.stop_requested();
    }

    /// A fault: logged, published (outside any episode's numbering), recorded, and shown in
    /// the status until the next.
    fn fault(&mut self, msg: &str, now: u64) {
        tracing::error!("{msg}");
        self.status.fault(msg);
        self.runner.record_fault(now, msg);
        self.ports
            .events
            .publish(EventKind::Fault, EventContext::NONE, None, msg, now);
    }

    fn receive_trajectories(&mut self, now: u64) {
        for msg in self.gate.receive(&self.ports.trajectories) {
            self.fault(&msg, now);
        }
    }

    fn serve_commands(&mut self, now: u64) {
        loop {
            let active = match self.ports.episode_server.receive() {
                Ok(Some(a)) => a,
                Ok(None) => return,
                Err(e) => {
                    tracing::warn!("episode receive: {e}");
                    return;
                }
            };
            let cmd = *active.payload();
            let reply = self.command(&cmd, now);
            if let Err(e) = active.send_copy(reply) {
                tracing::warn!("episode reply not sent: {e}");
            }
        }
    }

    /// One operator's command, answered.
    fn command(&mut self, cmd: &EpisodeCommand, now: u64) -> EpisodeReply {
        let request_id = cmd.request_id.max(1);
        let code = match cmd.validate().and_then(|()| cmd.command()) {
            Ok(code) => code,
            Err(e) => return self.reply(request_id, Err(CommandRefusal::Invalid(e))),
        };
        let result = match code {
            CommandCode::Execute if self.runner.running() => Err(CommandRefusal::EpisodeRunning),
            CommandCode::Execute => {
                self.receive_trajectories(now);
                self.execute(now).map_err(|refusal| {
                    self.gate.count_rejected();
                    self.fault(&refusal.to_string(), now);
                    CommandRefusal::Execute(refusal)
                })
            }
            CommandCode::Abort => {
                self.request_stop();
                self.abort_episode("aborted by the operator", now);
                Ok("aborting: both arms stop together".to_owned())
            }
            CommandCode::Status => Ok(self.status_line()),
            CommandCode::Recover if self.runner.running() => Err(CommandRefusal::EpisodeRunning),
            CommandCode::Recover => Ok(self.ask_recovery()),
            CommandCode::Start => self.start_episode(cmd, now),
        };
        self.reply(request_id, result)
    }

    fn reply(&self, request_id: u64, result: Result<String, CommandRefusal>) -> EpisodeReply {
        let r = self.runner.report();
        let (status, msg) = match result {
            Ok(m) => (ReplyStatus::Accepted, m),
            Err(refusal) => (ReplyStatus::Rejected, refusal.to_string()),
        };
        messages::reply(request_id, status, r.phase, r.stage, r.id, r.actions, &msg)
    }

    fn start_episode(&mut self, cmd: &EpisodeCommand, now: u64) -> Result<String, CommandRefusal> {
        let checks = StartChecks {
            latched: self.supervisor.latched(),
            stack_bag: self.options.stack_bag.as_deref(),
            sim_state: self.options.sim_state,
        };
        let mut io = episode_io(&self.options, &self.arms, &mut self.ports);
        let msg = self.runner.start(cmd, checks, now, &mut io)?;
        self.watch_episode_peers(true);
        Ok(msg)
    }

    /// While an episode runs, the supervisor also watches the planner's and perception's
    /// heartbeats.
    fn watch_episode_peers(&mut self, on: bool) {
        let k = &self.options.config.control;
        self.bounds.max_planner_age_ns = on.then_some(k.max_planner_age_ms * 1_000_000);
        self.bounds.max_perception_age_ns = on.then_some(k.max_perception_age_ms * 1_000_000);
        self.supervisor.set_bounds(self.bounds);
    }

    fn abort_episode(&mut self, why: &str, now: u64) {
        let mut io = episode_io(&self.options, &self.arms, &mut self.ports);
        let requests = self.runner.abort(why, now, &mut io);
        self.handle_runner(requests, now);
    }

    fn step_episode(&mut self, now: u64) {
        let mut io = episode_io(&self.options, &self.arms, &mut self.ports);
        let requests = self.runner.step(now, &mut io);
        self.handle_runner(requests, now);
    }

    /// Carries out what the runner asked; the answers may ask for more.
    fn handle_runner(&mut self, mut requests: Vec<RunnerRequest>, now: u64) {
        while !requests.is_empty() {
            let mut more = Vec::new();
            for request in requests {
                match request {
                    RunnerRequest::FaultAndAbort(msg) => {
                        self.fault(&msg, now);
                        let mut io = episode_io(&self.options, &self.arms, &mut self.ports);
                        more.extend(self.runner.abort(&msg, now, &mut io));
                    }
                    RunnerRequest::Watching(on) => self.watch_episode_peers(on),
                    RunnerRequest::StartMotion {
                        request_id,
                        plan_id,
                        samples,
                    } => more.extend(self.start_motion(request_id, plan_id, samples, now)),
                }
            }
            requests = more;
        }
    }

    /// The planner answered an episode's plan request: its trajectory is on the service
    /// (published before the reply); accept it and start it.
    fn start_motion(
        &mut self,
        request_id: u64,
        plan_id: u64,
        samples: u32,
        now: u64,
    ) -> Vec<RunnerRequest> {
        self.receive_trajectories(now);
        let arrived = self
            .gate
            .newest()
            .is_some_and(|h| h.plan_id == plan_id && h.request_id == request_id);
        let result = if arrived {
            self.execute(now)
                .inspect_err(|_| self.gate.count_rejected())
        } else {
            Err(ExecuteRefusal::NotArrived { plan_id })
        };
        match result {
            Ok(msg) => {
                let mut io = episode_io(&self.options, &self.arms, &mut self.ports);
                self.runner
                    .motion_started(now, request_id, plan_id, samples, &msg, &mut io)
            }
            Err(refusal) => {
                let msg = refusal.to_string();
                self.fault(&msg, now);
                let mut io = episode_io(&self.options, &self.arms, &mut self.ports);
                self.runner.abort(&msg, now, &mut io)
            }
        }
    }

    /// Accepts the newest received trajectory and starts it on both arms.
    fn execute(&mut self, now: u64) -> Result<String, ExecuteRefusal> {
        let start_tick = self
            .arms
            .start_tick(now, self.options.config.control.start_delay_ms);
        let Started { header, samples } =
            self.gate
                .execute(&self.arms.shared, self.supervisor.latched(), start_tick)?;
        self.runner.record_plan(now, &header);
        Ok(format!(
            "plan {} accepted: {samples} samples ({:.3} s) on both arms",
            header.plan_id,
            samples.saturating_sub(1) as f64 * 1e-3
        ))
    }

    fn latch(&mut self, reason: StopReason, now: u64) {
        let first = self.supervisor.latched().is_none();
        let inputs = self.inputs(now, None);
        let _ = self.supervisor.update(&inputs);
        self.request_stop();
        if first {
            self.fault(&crate::events::stop_text(&reason), now);
        }
    }

    fn inputs(&self, now: u64, signal: Option<TerminationSignal>) -> SupervisorInputs {
        // The arm threads stamp with their own wake-up time, which can be a moment after the
        // `now` this cycle read: that is fresh, not "from the future".
        let fresh = |ns: u64| Freshness {
            last_seen_ns: (ns != 0).then_some(ns.min(now)),
        };
        let a = &self.arms.shared.arms;
        let beat = |p: ProcessKind| Freshness {
            last_seen_ns: self.ports.peers.last(p).map(|b| b.received_ns.min(now)),
        };
        // One load per arm: plan and sample from the same moment of that arm's thread.
        let progress = |x: &ArmShared| PlanProgress::from_word(x.progress.load(Ordering::Relaxed));
        let both_streaming = a.iter().all(|x| x.mode() == LoopMode::Streaming);
        SupervisorInputs {
            now_ns: now,
            arm_state: [
                fresh(a[0].state_seen_ns.load(Ordering::Relaxed)),
                fresh(a[1].state_seen_ns.load(Ordering::Relaxed)),
            ],
            arm_error_flags: [
                a[0].error_flags.load(Ordering::Relaxed),
                a[1].error_flags.load(Ordering::Relaxed),
            ],
            planner: beat(ProcessKind::Planner),
            perception: beat(ProcessKind::Perception),
            signal,
            plan_indices: if both_streaming {
                PlanProgress::in_step_pair(progress(&a[0]), progress(&a[1]))
            } else {
                None
            },
        }
    }

    fn supervise(&mut self, now: u64) {
        if !self.ready {
            return;
        }
        let inputs = self.inputs(now, self.termination.requested());
        let was = self.supervisor.latched();
        if let Some(reason) = self.supervisor.update(&inputs) {
            self.arms
                .shared
                .stop_requested
                .store(true, Ordering::Relaxed);
            if was.is_none() {
                self.supervisor.stop_requested();
                let msg = crate::events::stop_text(&reason);
                self.fault(&msg, now);
                self.abort_episode(&msg, now);
            }
        }
        if self.arms.shared.stop_requested.load(Ordering::Relaxed) {
            let holding = self.arms.all_holding();
            if let Release::Released { was_latched } =
                self.supervisor.release_stop(&inputs, holding)
            {
                if was_latched {
                    tracing::info!("fault cleared: its cause is gone and both arms hold");
                }
                self.arms
                    .shared
                    .stop_requested
                    .store(false, Ordering::Relaxed);
            }
        }
    }

    fn housekeeping(&mut self, now: u64) {
        let health = if self.supervisor.latched().is_some() {
            HealthStatus::Degraded
        } else if self.ready {
            HealthStatus::Ready
        } else {
            HealthStatus::Starting
        };
        if let Err(e) = self.ports.heartbeat.tick(health, now) {
            tracing::warn!("{e}");
        }
        if self.status.board_due(now) {
            self.publish_status(now);
            // The watchdog: only while both loops advance.
            if self.status.loops_advanced(self.arms.cycles()) && self.ready {
                bilbo_process::notify::watchdog();
            }
            // Late subscribers of the events history get it on the next update.
            self.ports.events.update_connections();
        }
        if self.status.line_due(now) {
            bilbo_process::notify::status(&self.status_line());
        }
    }

    fn publish_status(&mut self, now: u64) {
        let latched = self.supervisor.latched();
        let s = self
            .status
            .control_status(now, &self.arms.shared, self.gate.counts(), latched);
        self.ports.status.write(s);
    }

    fn status_line(&self) -> String {
        self.status.line(
            &self.runner.report().text,
            &self.arms.shared,
            self.gate.counts(),
            self.supervisor.latched(),
        )
    }
}
