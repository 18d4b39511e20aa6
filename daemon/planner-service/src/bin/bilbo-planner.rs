//! bilbo-planner: answers `<prefix>/v1/plan`, publishes `<prefix>/v1/trajectory` and
//! `<prefix>/v1/heartbeat/planner`. See the crate's README for flags, logs and exit codes.
//!
//! A thin shell around [`bilbo_planner_service`], in two threads:
//!
//! - the **main thread** owns every iceoryx2 port (ipc ports are `!Send`,
//!   `docs/shared-memory.md`):
//!   it checks each request as it arrives (an invalid one is answered at once, even while a plan
//!   is being computed), queues the valid ones, hands them one at a time to the planning thread,
//!   publishes each verified trajectory as one zero-copy sample *before* it replies (so the
//!   client has the trajectory when the reply comes), sends the heartbeat every
//!   [`bilbo_shm_types::qos::HEARTBEAT_PERIOD_NS`] and lets late trajectory subscribers get the history;
//! - the **planning thread** loads the demonstration (IK of both hands) and plans, which takes
//!   seconds: done here, it never stalls the heartbeat, so the control never mistakes a long
//!   plan for a dead planner.
//!
//! SIGTERM/SIGINT: a last `stopping` heartbeat and exit 0 (a plan in progress is abandoned; its
//! client gets no reply, as from any process that ends).

use std::collections::VecDeque;
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::mpsc::{self, Receiver, RecvTimeoutError, Sender};
use std::time::{Duration, Instant};

use bilbo_config::BilboConfig;
use bilbo_motion_planning::from_recording::DemonstrationSummary;
use bilbo_planner_service::codes::model_code;
use bilbo_planner_service::service::Settings;
use bilbo_planner_service::{
    CheckedRequest, DemoSource, PlannerService, ServeError, Task, VerifiedMotion, check_request,
    load_demonstration,
};
use bilbo_process::{
    HeartbeatError, HeartbeatSender, NodeError, PortError, PortResult, SignalError, StackArgs,
    StackArgsError, Termination, create_node, monotonic_ns, notify,
};
use bilbo_shm_types::open::OpenError;
use bilbo_shm_types::{
    BimanualSample, HealthStatus, PlanReply, PlanRequest, PlanStatus, ProcessKind, RobotModelCode,
    TrajectoryHeader, open,
};
use clap::Parser;
use iceoryx2::active_request::ActiveRequest;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::update_connections::UpdateConnections;
use iceoryx2::prelude::ipc;

/// How long the main loop waits for the planning thread before it looks at requests again.
const POLL: Duration = Duration::from_millis(1);

/// The planner process: plans the demonstration's fling and the refinement moves on request.
#[derive(Debug, Parser)]
#[command(version)]
struct Args {
    #[command(flatten)]
    stack: StackArgs,
    /// The demonstration: a Motive CSV recording with the rigid bodies
    /// `demonstration.left_body` and `demonstration.right_body` of the configuration. Without
    /// it, the embedded synthetic fling (shaped like the BILBO take).
    #[arg(long, value_name = "FILE.csv")]
    demo: Option<PathBuf>,
}

fn main() -> ExitCode {
    bilbo_process::log::init("bilbo-planner");
    let args = Args::parse();
    match run(&args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            tracing::error!("{e}");
            notify::stopping(&format!("failed: {e}"));
            ExitCode::FAILURE
        }
    }
}

type Server = iceoryx2::port::server::Server<ipc::Service, PlanRequest, (), PlanReply, ()>;
type Active = ActiveRequest<ipc::Service, PlanRequest, (), PlanReply, ()>;
type TrajectoryPublisher = Publisher<ipc::Service, [BimanualSample], TrajectoryHeader>;

/// What the planning thread reports.
enum Report {
    /// The demonstration is loaded; requests can be planned.
    Loaded(Box<DemonstrationSummary>),
    /// The demonstration could not be loaded: the planner cannot work.
    LoadFailed(String),
    /// One request done.
    Planned(Box<Done>),
}

/// A request the planning thread is done with.
struct Done {
    request: CheckedRequest,
    result: Result<(VerifiedMotion, Vec<BimanualSample>), ServeError>,
    elapsed_ms: f64,
}

/// Why the planner process cannot start or has to stop.
#[derive(Debug, thiserror::Error)]
enum PlannerProcessError {
    #[error(transparent)]
    Signals(#[from] SignalError),
    #[error(transparent)]
    Stack(#[from] StackArgsError),
    #[error(transparent)]
    Node(#[from] NodeError),
    #[error(transparent)]
    Service(#[from] OpenError),
    #[error(transparent)]
    Port(#[from] PortError),
    #[error(transparent)]
    Heartbeat(#[from] HeartbeatError),
    #[error("{0} (is another bilbo-planner running on this prefix?)")]
    Publisher(#[source] OpenError),
    #[error("cannot start the planning thread: {0}")]
    Spawn(#[source] std::io::Error),
    #[error("the planning thread ended unexpectedly")]
    PlanningThreadEnded,
    #[error("the demonstration could not be loaded: {0}")]
    Demonstration(String),
    #[error("the planning thread answered request {0} that was not handed to it")]
    UnexpectedAnswer(u64),
}

fn run(args: &Args) -> Result<(), PlannerProcessError> {
    let termination = Termination::register()?;
    let config = args.stack.load_config()?.config;
    let names = args.stack.names()?;
    let source = match &args.demo {
        Some(path) => DemoSource::Motive(path.clone()),
        None => DemoSource::Synthetic,
    };
    let robots = [
        model_code(config.arms.left.robot),
        model_code(config.arms.right.robot),
    ];

    let node = create_node(args.stack.domain.as_deref(), "bilbo-planner")?;
    let plan_service = open::plan(&node, &names)?;
    let server = plan_service
        .server_builder()
        .create()
        .port("plan server (is another bilbo-planner running on this prefix?)")?;
    let trajectory_service = open::trajectory(&node, &names)?;
    let publisher =
        open::trajectory_publisher(&trajectory_service).map_err(PlannerProcessError::Publisher)?;
    let mut heartbeat = HeartbeatSender::new(&node, &names, ProcessKind::Planner)?;
    heartbeat.send(HealthStatus::Starting, monotonic_ns())?;
    tracing::info!(
        "serving {}, publishing {}; loading {source} (left {}, right {})",
        names.plan().as_str(),
        names.trajectory().as_str(),
        robots[0].name(),
        robots[1].name()
    );

    let (jobs, job_queue) = mpsc::channel::<CheckedRequest>();
    let (report, reports) = mpsc::channel::<Report>();
    let worker_config = config.clone();
    std::thread::Builder::new()
        .name("planning".into())
        .spawn(move || planning_thread(source, worker_config, job_queue, report))
        .map_err(PlannerProcessError::Spawn)?;

    let mut shell = Shell {
        config,
        robots,
        server,
        publisher,
        heartbeat,
        jobs,
        reports,
        queue: VecDeque::new(),
        in_flight: None,
        ready: false,
        next_plan_id: 1,
        planned: 0,
        failed: 0,
    };
    // On an error the planner has already said `fault`; main logs the error.
    shell.serve_until(&termination)?;
    // Best effort: the process is leaving either way.
    let _ = shell.heartbeat.send(HealthStatus::Stopping, monotonic_ns());
    notify::stopping("stopping");
    tracing::info!(
        "stopping: {} requests planned, {} failed",
        shell.planned,
        shell.failed
    );
    Ok(())
}

/// The main thread's state.
struct Shell {
    config: BilboConfig,
    robots: [RobotModelCode; 2],
    server: Server,
    publisher: TrajectoryPublisher,
    heartbeat: HeartbeatSender,
    jobs: Sender<CheckedRequest>,
    reports: Receiver<Report>,
    /// Valid requests waiting for the planning thread, oldest first.
    queue: VecDeque<(Active, CheckedRequest)>,
    /// The request the planning thread works on.
    in_flight: Option<Active>,
    ready: bool,
    next_plan_id: u64,
    planned: u64,
    failed: u64,
}

impl Shell {
    /// Serves until a termination signal (Ok) or until the planner cannot work (Err).
    fn serve_until(&mut self, termination: &Termination) -> Result<(), PlannerProcessError> {
        loop {
            if let Some(signal) = termination.requested() {
                tracing::info!("{} received", format!("{signal:?}").to_uppercase());
                return Ok(());
            }
            match self.reports.recv_timeout(POLL) {
                Ok(report) => self.on_report(report)?,
                Err(RecvTimeoutError::Timeout) => {}
                Err(RecvTimeoutError::Disconnected) => {
                    let _ = self.heartbeat.send(HealthStatus::Fault, monotonic_ns());
                    return Err(PlannerProcessError::PlanningThreadEnded);
                }
            }
            self.take_requests()?;
            self.dispatch()?;
            let status = if self.ready {
                HealthStatus::Ready
            } else {
                HealthStatus::Starting
            };
            if self.heartbeat.tick(status, monotonic_ns())? {
                // A late trajectory subscriber gets the last plan (history 1) on this call.
                if let Err(e) = self.publisher.update_connections() {
                    tracing::warn!("trajectory publisher update_connections: {e}");
                }
            }
        }
    }

    fn on_report(&mut self, report: Report) -> Result<(), PlannerProcessError> {
        match report {
            Report::Loaded(s) => {
                tracing::info!(
                    "demonstration ready in {:.0} ms: {} samples at {} Hz per arm; reach scale \
                     {:.3}, largest IK step {:.3}/{:.3} rad, DLS samples {}/{}",
                    s.elapsed_ms,
                    s.samples,
                    s.rate_hz,
                    s.reach_scale_factor,
                    s.ik_largest_step_rad[0],
                    s.ik_largest_step_rad[1],
                    s.ik_dls_samples[0],
                    s.ik_dls_samples[1]
                );
                self.ready = true;
                notify::ready("ready: planning on request");
                Ok(())
            }
            Report::LoadFailed(e) => {
                let _ = self.heartbeat.send(HealthStatus::Fault, monotonic_ns());
                let why = format!("the demonstration could not be loaded: {e}");
                for (active, request) in self.queue.drain(..) {
                    reply(
                        &active,
                        PlanReply::failed(request.request_id, PlanStatus::PlanningFailed, &why),
                    );
                }
                Err(PlannerProcessError::Demonstration(e))
            }
            Report::Planned(done) => {
                let Done {
                    request,
                    result,
                    elapsed_ms,
                } = *done;
                let Some(active) = self.in_flight.take() else {
                    return Err(PlannerProcessError::UnexpectedAnswer(request.request_id));
                };
                let answer = match result {
                    Ok((motion, samples)) => self.publish(&request, &motion, &samples, elapsed_ms),
                    Err(e) => {
                        self.failed += 1;
                        tracing::warn!(
                            "request {} ({}) failed after {elapsed_ms:.0} ms: {}: {e}",
                            request.request_id,
                            describe(&request),
                            e.status().name()
                        );
                        PlanReply::failed(request.request_id, e.status(), &e.to_string())
                    }
                };
                reply(&active, answer);
                Ok(())
            }
        }
    }

    /// Publishes a verified motion as plan `next_plan_id` and returns the reply to send.
    fn publish(
        &mut self,
        request: &CheckedRequest,
        motion: &VerifiedMotion,
        samples: &[BimanualSample],
        elapsed_ms: f64,
    ) -> PlanReply {
        let plan_id = self.next_plan_id;
        self.next_plan_id += 1;
        let header = motion.header(plan_id, self.robots);
        let sent = self
            .publisher
            .loan_slice_uninit(samples.len())
            .map_err(|e| format!("loan of {} samples: {e}", samples.len()))
            .and_then(|mut loan| {
                *loan.user_header_mut() = header;
                loan.write_from_fn(|i| samples[i])
                    .send()
                    .map_err(|e| format!("send: {e}"))
            });
        match sent {
            Ok(subscribers) => {
                self.planned += 1;
                let m = motion.motion();
                let approach = match m.approach_peak_midpoint_speed_m_s {
                    Some(peak) => format!(
                        ", approach {} samples (midpoint peak {peak:.3} m/s)",
                        m.approach_samples
                    ),
                    None => String::new(),
                };
                tracing::info!(
                    "request {} ({}): plan {plan_id} published to {subscribers} subscriber(s): \
                     {} samples ({:.3} s){approach}, in {elapsed_ms:.0} ms",
                    request.request_id,
                    describe(request),
                    m.samples(),
                    m.duration_s()
                );
                PlanReply::planned(request.request_id, plan_id, header.samples)
            }
            Err(e) => {
                self.failed += 1;
                let why = format!("plan {plan_id} could not be published: {e}");
                tracing::error!("request {}: {why}", request.request_id);
                PlanReply::failed(request.request_id, PlanStatus::PlanningFailed, &why)
            }
        }
    }

    /// Takes every request that arrived: invalid ones are answered now, valid ones queued.
    fn take_requests(&mut self) -> Result<(), PlannerProcessError> {
        while let Some(active) = self.server.receive().port("plan request receive")? {
            let request = *active.payload();
            match check_request(&request, &self.config) {
                Ok(checked) => {
                    tracing::info!(
                        "request {} ({}) queued{}",
                        checked.request_id,
                        describe(&checked),
                        if self.ready {
                            ""
                        } else {
                            " until the demonstration is ready"
                        }
                    );
                    self.queue.push_back((active, checked));
                }
                Err(e) => {
                    self.failed += 1;
                    tracing::warn!("request {} refused: {e}", request.request_id);
                    // The reply must carry a valid id even when the request's is not (0).
                    let id = request.request_id.max(1);
                    reply(&active, PlanReply::failed(id, e.status(), &e.to_string()));
                }
            }
        }
        Ok(())
    }

    /// Hands the oldest queued request whose client still waits to the planning thread.
    fn dispatch(&mut self) -> Result<(), PlannerProcessError> {
        if !self.ready || self.in_flight.is_some() {
            return Ok(());
        }
        while let Some((active, request)) = self.queue.pop_front() {
            if !active.is_connected() {
                tracing::warn!(
                    "request {} dropped: its client stopped waiting",
                    request.request_id
                );
                continue;
            }
            self.jobs
                .send(request)
                .map_err(|_| PlannerProcessError::PlanningThreadEnded)?;
            self.in_flight = Some(active);
            break;
        }
        Ok(())
    }
}

fn reply(active: &Active, reply: PlanReply) {
    if let Err(e) = active.send_copy(reply) {
        tracing::warn!("reply to request {} not delivered: {e}", reply.request_id);
    }
}

fn describe(request: &CheckedRequest) -> String {
    match request.task {
        Task::DynamicPrimitive(m) => {
            format!("dynamic primitive, {}, bag {}", m.name(), request.bag)
        }
        Task::Refinement { step_m } => format!("refinement {step_m:+} m, bag {}", request.bag),
    }
}

/// The planning thread: loads the demonstration, then plans each request it is handed until
/// the main thread lets go of its end of the channel.
fn planning_thread(
    source: DemoSource,
    config: BilboConfig,
    jobs: Receiver<CheckedRequest>,
    report: Sender<Report>,
) {
    let started = Instant::now();
    let loaded = load_demonstration(&source, &config, started)
        .map_err(|e| format!("{source}: {e}"))
        .and_then(|demos| {
            let summary = demos.summary.clone();
            PlannerService::new(config, demos, Settings::default())
                .map(|s| (s, summary))
                .map_err(|e| e.to_string())
        });
    let mut service = match loaded {
        Ok((service, summary)) => {
            if report.send(Report::Loaded(Box::new(summary))).is_err() {
                return;
            }
            service
        }
        Err(e) => {
            let _ = report.send(Report::LoadFailed(e));
            return;
        }
    };
    for request in jobs {
        let started = Instant::now();
        let new_fling = match request.task {
            Task::DynamicPrimitive(m) => (!service.has_fling(m)).then_some(m),
            Task::Refinement { .. } => None,
        };
        let result = service.plan(&request);
        if let Some(m) = new_fling {
            match service.fling(m) {
                Ok(f) => tracing::info!(
                    "the {} fling planned in {:.0} ms: {:.3} s, {} samples{}",
                    m.name(),
                    f.planning_ms,
                    f.duration_s,
                    f.left.len(),
                    if f.warnings.is_empty() {
                        String::new()
                    } else {
                        format!("; warnings: {}", f.warnings.join("; "))
                    }
                ),
                Err(e) => tracing::warn!("{e} (kept: later requests get the same answer)"),
            }
        }
        let result = result.map(|motion| {
            let samples = motion.wire_samples();
            (motion, samples)
        });
        let done = Report::Planned(Box::new(Done {
            request,
            result,
            elapsed_ms: started.elapsed().as_secs_f64() * 1e3,
        }));
        if report.send(done).is_err() {
            return;
        }
    }
}
