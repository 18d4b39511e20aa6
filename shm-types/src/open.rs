//! Opening (or creating) each bilbo service with the contract's types and [`crate::qos`].
//!
//! Every process goes through these functions, so the payload types, the type names and the
//! limits of a service cannot differ between the process that creates it and the ones that open
//! it. They run at start-up, never inside a real-time loop: opening a service does file I/O and
//! may retry for up to iceoryx2's creation timeout.
//!
//! Blackboards have no `open_or_create` in iceoryx2 0.10: the single writer creates one (with
//! the `UNSET` placeholder as the initial value), readers open it and retry while it does not
//! exist yet.

use iceoryx2::node::Node;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::prelude::{AllocationStrategy, PortFactory, ServiceName};
use iceoryx2::service::Service;
use iceoryx2::service::port_factory::{blackboard, event, publish_subscribe, request_response};

use crate::arm_request::ArmRequest;
use crate::arm_state::ArmState;
use crate::episode::{EpisodeCommand, EpisodeEvent, EpisodeReply};
use crate::heartbeat::{Heartbeat, ProcessKind};
use crate::markers::MarkerFrame;
use crate::metrics::BagMetricsMsg;
use crate::plan::{PlanReply, PlanRequest};
use crate::qos::{self, BlackboardQos, EventQos, PubSubQos, RequestResponseQos};
use crate::robot::Arm;
use crate::services::ServiceNames;
use crate::setpoint::{BLACKBOARD_KEY, JointSetpoint};
use crate::settled::{SettledReply, SettledRequest};
use crate::status::ControlStatus;
use crate::trajectory::{BimanualSample, TrajectoryHeader};

/// A service or port could not be opened or created.
///
/// iceoryx2's own error is kept as the source (its `Display` names the cause, e.g. "the
/// service exists with an incompatible type"), so a caller can still tell which it was.
#[derive(Debug, thiserror::Error)]
#[error("{what} {service:?}: {source}")]
pub struct OpenError {
    /// What was being opened ("publish-subscribe service", "publisher", ...).
    pub what: &'static str,
    /// The service name.
    pub service: String,
    /// iceoryx2's error.
    #[source]
    pub source: Box<dyn core::error::Error + Send + Sync>,
}

fn open_error(
    what: &'static str,
    name: &ServiceName,
    e: impl core::error::Error + Send + Sync + 'static,
) -> OpenError {
    OpenError {
        what,
        service: name.as_str().to_owned(),
        source: Box::new(e),
    }
}

/// The blackboard of a setpoint or arm state (one entry, key [`BLACKBOARD_KEY`]).
pub type Blackboard<S> = blackboard::PortFactory<S, u32>;
/// The trajectory service.
pub type TrajectoryService<S> =
    publish_subscribe::PortFactory<S, [BimanualSample], TrajectoryHeader>;
/// The plan service.
pub type PlanService<S> = request_response::PortFactory<S, PlanRequest, (), PlanReply, ()>;
/// The episode service.
pub type EpisodeService<S> = request_response::PortFactory<S, EpisodeCommand, (), EpisodeReply, ()>;
/// `<prefix>/v1/settled`.
pub type SettledService<S> = request_response::PortFactory<S, SettledRequest, (), SettledReply, ()>;
/// A publish-subscribe service of `T`.
pub type PubSubService<S, T> = publish_subscribe::PortFactory<S, T, ()>;

/// A fixed-size pub/sub service with `qos`.
pub fn pub_sub<S: Service, T: core::fmt::Debug + iceoryx2::prelude::ZeroCopySend + 'static>(
    node: &Node<S>,
    name: &ServiceName,
    qos: &PubSubQos,
) -> Result<PubSubService<S, T>, OpenError> {
    node.service_builder(name)
        .publish_subscribe::<T>()
        .max_publishers(qos.max_publishers)
        .max_subscribers(qos.max_subscribers)
        .max_nodes(qos.max_nodes)
        .history_size(qos.history_size)
        .subscriber_max_buffer_size(qos.subscriber_max_buffer_size)
        .subscriber_max_borrowed_samples(qos.subscriber_max_borrowed_samples)
        .enable_safe_overflow(qos.enable_safe_overflow)
        .open_or_create()
        .map_err(|e| open_error("publish-subscribe service", name, e))
}

/// `<prefix>/v1/trajectory`: slice of [`BimanualSample`] with a [`TrajectoryHeader`].
pub fn trajectory<S: Service>(
    node: &Node<S>,
    names: &ServiceNames,
) -> Result<TrajectoryService<S>, OpenError> {
    let q = &qos::TRAJECTORY;
    let name = names.trajectory();
    node.service_builder(name)
        .publish_subscribe::<[BimanualSample]>()
        .user_header::<TrajectoryHeader>()
        .max_publishers(q.max_publishers)
        .max_subscribers(q.max_subscribers)
        .max_nodes(q.max_nodes)
        .history_size(q.history_size)
        .subscriber_max_buffer_size(q.subscriber_max_buffer_size)
        .subscriber_max_borrowed_samples(q.subscriber_max_borrowed_samples)
        .enable_safe_overflow(q.enable_safe_overflow)
        .open_or_create()
        .map_err(|e| open_error("trajectory service", name, e))
}

/// The planner's trajectory publisher: room for [`qos::TRAJECTORY_INITIAL_MAX_SLICE_LEN`]
/// samples, `AllocationStrategy::Static` (never reallocates), one loan at a time.
pub fn trajectory_publisher<S: Service>(
    service: &TrajectoryService<S>,
) -> Result<Publisher<S, [BimanualSample], TrajectoryHeader>, OpenError> {
    service
        .publisher_builder()
        .initial_max_slice_len(qos::TRAJECTORY_INITIAL_MAX_SLICE_LEN)
        .allocation_strategy(AllocationStrategy::Static)
        .max_loaned_samples(qos::TRAJECTORY.publisher_max_loaned_samples)
        .create()
        .map_err(|e| open_error("trajectory publisher", service.name(), e))
}

/// A fixed-size publisher with the loan limit of `qos`.
pub fn publisher<S: Service, T: core::fmt::Debug + iceoryx2::prelude::ZeroCopySend + 'static>(
    service: &PubSubService<S, T>,
    qos: &PubSubQos,
) -> Result<Publisher<S, T, ()>, OpenError> {
    service
        .publisher_builder()
        .max_loaned_samples(qos.publisher_max_loaned_samples)
        .create()
        .map_err(|e| open_error("publisher", service.name(), e))
}

fn create_blackboard<S: Service, V: Copy + iceoryx2::prelude::ZeroCopySend + 'static>(
    node: &Node<S>,
    name: &ServiceName,
    qos: &BlackboardQos,
    initial: V,
) -> Result<Blackboard<S>, OpenError> {
    node.service_builder(name)
        .blackboard_creator::<u32>()
        .max_readers(qos.max_readers)
        .max_nodes(qos.max_nodes)
        .add::<V>(BLACKBOARD_KEY, initial)
        .create()
        .map_err(|e| open_error("blackboard (create)", name, e))
}

fn open_blackboard<S: Service>(
    node: &Node<S>,
    name: &ServiceName,
    qos: &BlackboardQos,
) -> Result<Blackboard<S>, OpenError> {
    node.service_builder(name)
        .blackboard_opener::<u32>()
        .max_readers(qos.max_readers)
        .max_nodes(qos.max_nodes)
        .open()
        .map_err(|e| open_error("blackboard (open)", name, e))
}

/// The control's side of `<prefix>/v1/arm/<arm>/setpoint`: creates it holding
/// [`JointSetpoint::UNSET`], and the daemon's requests to the arm
/// ([`crate::arm_request::ARM_REQUEST_KEY`]) holding [`ArmRequest::NONE`].
pub fn create_setpoint_blackboard<S: Service>(
    node: &Node<S>,
    names: &ServiceNames,
    arm: Arm,
) -> Result<Blackboard<S>, OpenError> {
    let name = names.setpoint(arm);
    let qos = &qos::SETPOINT;
    node.service_builder(name)
        .blackboard_creator::<u32>()
        .max_readers(qos.max_readers)
        .max_nodes(qos.max_nodes)
        .add::<JointSetpoint>(BLACKBOARD_KEY, JointSetpoint::UNSET)
        .add::<ArmRequest>(crate::arm_request::ARM_REQUEST_KEY, ArmRequest::NONE)
        .create()
        .map_err(|e| open_error("blackboard (create)", name, e))
}

/// A reader's side of `<prefix>/v1/arm/<arm>/setpoint` (fails while it does not exist yet).
pub fn open_setpoint_blackboard<S: Service>(
    node: &Node<S>,
    names: &ServiceNames,
    arm: Arm,
) -> Result<Blackboard<S>, OpenError> {
    open_blackboard(node, names.setpoint(arm), &qos::SETPOINT)
}

/// The arm's side of `<prefix>/v1/arm/<arm>/state`: creates it holding [`ArmState::unset`].
pub fn create_arm_state_blackboard<S: Service>(
    node: &Node<S>,
    names: &ServiceNames,
    arm: Arm,
) -> Result<Blackboard<S>, OpenError> {
    create_blackboard(
        node,
        names.arm_state(arm),
        &qos::ARM_STATE,
        ArmState::unset(arm),
    )
}

/// A reader's side of `<prefix>/v1/arm/<arm>/state` (fails while it does not exist yet).
pub fn open_arm_state_blackboard<S: Service>(
    node: &Node<S>,
    names: &ServiceNames,
    arm: Arm,
) -> Result<Blackboard<S>, OpenError> {
    open_blackboard(node, names.arm_state(arm), &qos::ARM_STATE)
}

fn request_response<S: Service, Req, Resp>(
    node: &Node<S>,
    name: &ServiceName,
    q: &RequestResponseQos,
) -> Result<request_response::PortFactory<S, Req, (), Resp, ()>, OpenError>
where
    Req: core::fmt::Debug + iceoryx2::prelude::ZeroCopySend + 'static,
    Resp: core::fmt::Debug + iceoryx2::prelude::ZeroCopySend + 'static,
{
    node.service_builder(name)
        .request_response::<Req, Resp>()
        .max_servers(q.max_servers)
        .max_clients(q.max_clients)
        .max_nodes(q.max_nodes)
        .max_active_requests_per_client(q.max_active_requests_per_client)
        .max_response_buffer_size(q.max_response_buffer_size)
        .max_loaned_requests(q.max_loaned_requests)
        .max_borrowed_responses_per_pending_response(q.max_borrowed_responses_per_pending_response)
        .enable_safe_overflow_for_requests(q.enable_safe_overflow_for_requests)
        .enable_safe_overflow_for_responses(q.enable_safe_overflow_for_responses)
        .enable_fire_and_forget_requests(q.enable_fire_and_forget_requests)
        .open_or_create()
        .map_err(|e| open_error("request-response service", name, e))
}

/// `<prefix>/v1/plan`: [`PlanRequest`] → [`PlanReply`].
pub fn plan<S: Service>(node: &Node<S>, names: &ServiceNames) -> Result<PlanService<S>, OpenError> {
    request_response(node, names.plan(), &qos::PLAN)
}

/// `<prefix>/v1/episode`: [`EpisodeCommand`] → [`EpisodeReply`].
pub fn episode<S: Service>(
    node: &Node<S>,
    names: &ServiceNames,
) -> Result<EpisodeService<S>, OpenError> {
    request_response(node, names.episode(), &qos::EPISODE)
}

/// `<prefix>/v1/settled`: [`SettledRequest`] → [`SettledReply`].
pub fn settled<S: Service>(
    node: &Node<S>,
    names: &ServiceNames,
) -> Result<SettledService<S>, OpenError> {
    request_response(node, names.settled(), &qos::SETTLED)
}

/// The control's side of `<prefix>/v1/status`: creates it holding [`ControlStatus::unset`].
pub fn create_status_blackboard<S: Service>(
    node: &Node<S>,
    names: &ServiceNames,
) -> Result<Blackboard<S>, OpenError> {
    create_blackboard(node, names.status(), &qos::STATUS, ControlStatus::unset())
}

/// A reader's side of `<prefix>/v1/status` (fails while no control runs).
pub fn open_status_blackboard<S: Service>(
    node: &Node<S>,
    names: &ServiceNames,
) -> Result<Blackboard<S>, OpenError> {
    open_blackboard(node, names.status(), &qos::STATUS)
}

/// `<prefix>/v1/bag_metrics`.
pub fn bag_metrics<S: Service>(
    node: &Node<S>,
    names: &ServiceNames,
) -> Result<PubSubService<S, BagMetricsMsg>, OpenError> {
    pub_sub(node, names.bag_metrics(), &qos::BAG_METRICS)
}

/// `<prefix>/v1/markers`.
pub fn markers<S: Service>(
    node: &Node<S>,
    names: &ServiceNames,
) -> Result<PubSubService<S, MarkerFrame>, OpenError> {
    pub_sub(node, names.markers(), &qos::MARKERS)
}

/// `<prefix>/v1/events`.
pub fn events<S: Service>(
    node: &Node<S>,
    names: &ServiceNames,
) -> Result<PubSubService<S, EpisodeEvent>, OpenError> {
    pub_sub(node, names.events(), &qos::EVENTS)
}

/// `<prefix>/v1/heartbeat/<process>`.
pub fn heartbeat<S: Service>(
    node: &Node<S>,
    names: &ServiceNames,
    process: ProcessKind,
) -> Result<PubSubService<S, Heartbeat>, OpenError> {
    pub_sub(node, names.heartbeat(process), &qos::HEARTBEAT)
}

/// The companion event service of the data service `name` (same name, event pattern).
pub fn wake_up<S: Service>(
    node: &Node<S>,
    name: &ServiceName,
    q: &EventQos,
) -> Result<event::PortFactory<S>, OpenError> {
    node.service_builder(name)
        .event()
        .max_notifiers(q.max_notifiers)
        .max_listeners(q.max_listeners)
        .max_nodes(q.max_nodes)
        .open_or_create()
        .map_err(|e| open_error("event service", name, e))
}
