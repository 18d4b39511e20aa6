//! bilbo-perception: subscribes to `<prefix>/v1/markers`, publishes `<prefix>/v1/bag_metrics`,
//! answers `<prefix>/v1/settled` and publishes `<prefix>/v1/heartbeat/perception`.
//!
//! A thin shell around [`bilbo_perception::Perception`]: poll the marker subscriber, process
//! every frame, publish the accepted ones; answer every pending settled request from the ring of
//! recent frames; send the heartbeat when due; sleep 1 ms. Once SIGTERM or SIGINT has arrived
//! the process sends a last `stopping` heartbeat, ends cleanly and exits 0.
//! Rejected frames are counted and logged (at most one line a second).

mod shell;

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

use bilbo_perception::{Health, Perception, SettledOutcome};
use bilbo_process::{LogThrottle, PortResult, Termination};
use bilbo_shm_types::{
    BagMetricsMsg, Heartbeat, MarkerFrame, ProcessKind, ServiceNames, SettledReply, SettledRequest,
    open, qos,
};
use clap::Parser;
use iceoryx2::node::Node;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::server::Server;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::ipc;
use shell::{ShellError, create_node, heartbeat_publisher, keep_running, monotonic_ns};

/// The perception process: marker frames in, bag metrics and settled metrics out.
#[derive(Debug, Parser)]
#[command(version)]
struct Args {
    /// iceoryx2 domain prefix (`global.prefix`); iceoryx2's default domain when absent.
    #[arg(long)]
    domain: Option<String>,
    /// Service-name prefix (`<prefix>/v1/markers`, `<prefix>/v1/bag_metrics`, ...).
    #[arg(long, default_value = bilbo_shm_types::services::DEFAULT_PREFIX)]
    prefix: String,
    /// The bag (built-in A–E or a `[[bags]]` entry of the configuration).
    #[arg(long)]
    bag: String,
    /// Configuration file layered over the embedded defaults.
    #[arg(long)]
    config: Option<PathBuf>,
}

fn main() -> ExitCode {
    match run(&Args::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("bilbo-perception: {e}");
            ExitCode::FAILURE
        }
    }
}

fn run(args: &Args) -> Result<(), ShellError> {
    let mut perception = load_perception(args)?;
    let names = ServiceNames::new(&args.prefix)?;
    let stop = Termination::register()?;
    let node = create_node(args.domain.as_deref(), "bilbo-perception")?;
    let ports = Ports::open(&node, &names)?;
    eprintln!(
        "bilbo-perception: bag {} ({:?}), {} → {}; settled requests on {}",
        perception.bag().name,
        perception.config().mode,
        names.markers().as_str(),
        names.bag_metrics().as_str(),
        names.settled().as_str()
    );
    let mut health = Health::new(ProcessKind::Perception, std::process::id(), monotonic_ns());
    let mut rejections = LogThrottle::new(1_000_000_000);
    let mut settled_answered = 0u64;
    loop {
        ports.take_frames(&mut perception, &mut health, &mut rejections)?;
        settled_answered += ports.answer_settled(&perception)?;
        if let Some(beat) = health.poll(monotonic_ns()) {
            ports.heartbeat.send_copy(beat).port("publish heartbeat")?;
        }
        if !keep_running(&stop, Duration::from_millis(1)) {
            break;
        }
    }
    // Best effort: the process is leaving either way.
    let _ = ports.heartbeat.send_copy(health.stopping(monotonic_ns()));
    let r = perception.rejected();
    eprintln!(
        "bilbo-perception: terminating; {} frames published, {} rejected ({r:?}), {} settled requests answered",
        perception.accepted(),
        r.total(),
        settled_answered
    );
    Ok(())
}

/// Perception for the configured bag `--bag`.
fn load_perception(args: &Args) -> Result<Perception, ShellError> {
    let loaded = bilbo_config::load(args.config.as_deref(), &[])?;
    let config = loaded.config;
    bilbo_process::access::check_configured_user(&config.access.user)?;
    let bag = config
        .bag(&args.bag)
        .ok_or_else(|| ShellError::UnknownBag {
            bag: args.bag.clone(),
            known: config.bag_names().join(", "),
        })?;
    Ok(Perception::new(bag, config.perception.metrics.clone())?)
}

/// Perception's ports, with the services that keep them alive.
struct Ports {
    _metrics_service: open::PubSubService<ipc::Service, BagMetricsMsg>,
    publisher: Publisher<ipc::Service, BagMetricsMsg, ()>,
    heartbeat: Publisher<ipc::Service, Heartbeat, ()>,
    _settled_service: open::SettledService<ipc::Service>,
    server: Server<ipc::Service, SettledRequest, (), SettledReply, ()>,
    _marker_service: open::PubSubService<ipc::Service, MarkerFrame>,
    subscriber: Subscriber<ipc::Service, MarkerFrame, ()>,
}

impl Ports {
    /// Publishers and the server first: once a marker source sees our subscriber, the services
    /// we offer exist.
    fn open(node: &Node<ipc::Service>, names: &ServiceNames) -> Result<Ports, ShellError> {
        let metrics_service = open::bag_metrics(node, names)?;
        let publisher = open::publisher(&metrics_service, &qos::BAG_METRICS)?;
        let heartbeat = heartbeat_publisher(node, names, ProcessKind::Perception)?;
        let settled_service = open::settled(node, names)?;
        let server = settled_service
            .server_builder()
            .create()
            .port("settled server (is another bilbo-perception running on this prefix?)")?;
        let marker_service = open::markers(node, names)?;
        let subscriber = marker_service
            .subscriber_builder()
            .create()
            .port("marker subscriber")?;
        Ok(Ports {
            _metrics_service: metrics_service,
            publisher,
            heartbeat,
            _settled_service: settled_service,
            server,
            _marker_service: marker_service,
            subscriber,
        })
    }

    /// Every marker frame waiting: its metrics published, a rejection logged (throttled).
    fn take_frames(
        &self,
        perception: &mut Perception,
        health: &mut Health,
        rejections: &mut LogThrottle,
    ) -> Result<(), ShellError> {
        while let Some(sample) = self.subscriber.receive().port("receive marker frame")? {
            match perception.process(&sample) {
                Ok(msg) => {
                    self.publisher.send_copy(msg).port("publish bag metrics")?;
                    health.input(monotonic_ns());
                }
                Err(rejection) => {
                    if let Some(more) = rejections.allow(monotonic_ns()) {
                        eprintln!(
                            "bilbo-perception: rejected: {rejection} ({more} more rejections since the last report)"
                        );
                    }
                }
            }
        }
        Ok(())
    }

    /// Every settled request waiting, answered; how many.
    fn answer_settled(&self, perception: &Perception) -> Result<u64, ShellError> {
        let mut answered = 0;
        while let Some(request) = self.server.receive().port("receive settled request")? {
            let answer = perception.settled(request.payload());
            if !matches!(answer.outcome, SettledOutcome::Ready { .. }) {
                eprintln!(
                    "bilbo-perception: settled request {}: {}",
                    request.payload().request_id,
                    answer.outcome
                );
            }
            // A client that gave up before the answer only loses its own reply.
            if let Err(e) = request.send_copy(answer.reply) {
                eprintln!("bilbo-perception: settled reply not delivered: {e}");
            }
            answered += 1;
        }
        Ok(answered)
    }
}
