//! Every shared-memory port the supervisor uses, with the services that keep them alive: what
//! `bilbo-control` opens at start and holds until it exits. (The arm threads make their own
//! ports on their own threads: iceoryx2 ports cannot move between threads.)

use bilbo_process::{HeartbeatSender, PeerWatch, PortResult, create_node};
use bilbo_shm_types::open::{self, EpisodeService, OpenError, TrajectoryService};
use bilbo_shm_types::{
    BagMetricsMsg, EpisodeCommand, EpisodeReply, MarkerFrame, ProcessKind, ServiceNames, qos,
};
use iceoryx2::node::Node;
use iceoryx2::port::server::Server;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::ipc;

use crate::episode_runner::{PlanClient, SettledClient};
use crate::error::ControlError;
use crate::events::EventSink;
use crate::plan_gate::TrajectorySubscriber;
use crate::status_board::StatusBoard;

/// The episode service's server.
pub type EpisodeServer = Server<ipc::Service, EpisodeCommand, (), EpisodeReply, ()>;

/// The supervisor's ports (see the module docs).
pub struct Ports {
    /// Kept for the lifetime of every port made from it.
    _node: Node<ipc::Service>,
    _trajectory_service: TrajectoryService<ipc::Service>,
    /// Plans from the planner.
    pub trajectories: TrajectorySubscriber,
    _episode_service: EpisodeService<ipc::Service>,
    /// Operators' commands.
    pub episode_server: EpisodeServer,
    /// Events.
    pub events: EventSink,
    /// The status.
    pub status: StatusBoard,
    /// Our heartbeat.
    pub heartbeat: HeartbeatSender,
    /// The peers' heartbeats.
    pub peers: PeerWatch,
    _plan_service: Option<open::PlanService<ipc::Service>>,
    /// The planner (None: not opened; episodes are then refused).
    pub planner: Option<PlanClient>,
    _settled_service: Option<open::SettledService<ipc::Service>>,
    /// Perception's settled metrics (None: not opened; episodes are then refused).
    pub settled: Option<SettledClient>,
    /// Perception's metrics, for the recording.
    pub metrics: Option<Subscriber<ipc::Service, BagMetricsMsg, ()>>,
    /// The marker frames, for the recording and their age.
    pub markers: Option<Subscriber<ipc::Service, MarkerFrame, ()>>,
}

impl std::fmt::Debug for Ports {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Ports").finish_non_exhaustive()
    }
}

/// A service the daemon runs without (the planner's, perception's) and its client: each
/// missing one is logged, and the episode runner refuses episodes with the reason.
fn optional_client<S, C, E: std::fmt::Display>(
    what: &str,
    service: Result<S, OpenError>,
    client: impl FnOnce(&S) -> Result<C, E>,
) -> (Option<S>, Option<C>) {
    match service {
        Ok(svc) => {
            let client = client(&svc)
                .map_err(|e| tracing::warn!("{what} client: {e}"))
                .ok();
            (Some(svc), client)
        }
        Err(e) => {
            tracing::warn!("{e}");
            (None, None)
        }
    }
}

impl Ports {
    /// Opens every service and port; `status_wait_ms` bounds the wait for a previous daemon's
    /// status blackboard to go.
    ///
    /// # Errors
    /// A service or port the daemon cannot run without. The planner's and perception's are
    /// not among them: without them the daemon runs and refuses episodes with the reason.
    pub fn open(
        domain: Option<&str>,
        names: &ServiceNames,
        status_wait_ms: u64,
    ) -> Result<Ports, ControlError> {
        let node = create_node(domain, "bilbo-control")?;
        let trajectory_service = open::trajectory(&node, names)?;
        let trajectories = trajectory_service
            .subscriber_builder()
            .create()
            .port("trajectory subscriber")?;
        let episode_service = open::episode(&node, names)?;
        let episode_server = episode_service
            .server_builder()
            .create()
            .port("episode server (is another bilbo-control running on this prefix?)")?;
        let events_service = open::events(&node, names)?;
        let events = EventSink::new(open::publisher(&events_service, &qos::EVENTS)?);
        let status = StatusBoard::create(&node, names, status_wait_ms)?;
        let heartbeat = HeartbeatSender::new(&node, names, ProcessKind::Control)?;
        let peers = PeerWatch::new(
            &node,
            names,
            &[
                ProcessKind::Planner,
                ProcessKind::Perception,
                ProcessKind::ArmLeft,
                ProcessKind::ArmRight,
                ProcessKind::Mocap,
            ],
        )?;
        let (plan_service, planner) = optional_client("plan", open::plan(&node, names), |svc| {
            svc.client_builder().create()
        });
        let (settled_service, settled) =
            optional_client("settled", open::settled(&node, names), |svc| {
                svc.client_builder().create()
            });
        let metrics = open::bag_metrics(&node, names)
            .ok()
            .and_then(|svc| svc.subscriber_builder().create().ok());
        let markers = open::markers(&node, names)
            .ok()
            .and_then(|svc| svc.subscriber_builder().create().ok());
        Ok(Ports {
            _node: node,
            _trajectory_service: trajectory_service,
            trajectories,
            _episode_service: episode_service,
            episode_server,
            events,
            status,
            heartbeat,
            peers,
            _plan_service: plan_service,
            planner,
            _settled_service: settled_service,
            settled,
            metrics,
            markers,
        })
    }
}
