//! Every shared-memory port the supervisor uses, with the services that keep them alive: what
//! `bilbo-control` opens at start and holds until it exits. (The arm threads make their own
//! ports on their own threads: iceoryx2 ports cannot move between threads.)

use bilbo_process::{HeartbeatSender, PeerWatch, create_node};
use bilbo_shm_types::open::{self, EpisodeService, TrajectoryService};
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

fn port<T, E: std::fmt::Debug>(what: &'static str, r: Result<T, E>) -> Result<T, ControlError> {
    r.map_err(|e| ControlError::Port {
        what,
        reason: format!("{e:?}"),
    })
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
        let trajectories = port(
            "trajectory subscriber",
            trajectory_service.subscriber_builder().create(),
        )?;
        let episode_service = open::episode(&node, names)?;
        let episode_server = port(
            "episode server (is another bilbo-control running on this prefix?)",
            episode_service.server_builder().create(),
        )?;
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
        )
        .map_err(ControlError::Heartbeat)?;
        let (plan_service, planner) = match open::plan(&node, names) {
            Ok(svc) => {
                let client = svc.client_builder().create();
                let client = client
                    .map_err(|e| tracing::warn!("plan client: {e:?}"))
                    .ok();
                (Some(svc), client)
            }
            Err(e) => {
                tracing::warn!("{e}");
                (None, None)
            }
        };
        let (settled_service, settled) = match open::settled(&node, names) {
            Ok(svc) => {
                let client = svc.client_builder().create();
                let client = client
                    .map_err(|e| tracing::warn!("settled client: {e:?}"))
                    .ok();
                (Some(svc), client)
            }
            Err(e) => {
                tracing::warn!("{e}");
                (None, None)
            }
        };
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
