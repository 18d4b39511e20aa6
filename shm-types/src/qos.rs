//! The quality-of-service settings of every bilbo service, in one place so all processes agree.
//!
//! iceoryx2 fixes a service's limits when it is created and, on `open`, checks only the values
//! the opener sets explicitly (`docs/shared-memory.md`). Every bilbo process opens through
//! [`crate::open`], which sets all of these, so whichever process comes first creates the
//! service with exactly these limits and the others verify them. (A Python tool that opens with
//! the defaults still can; it just is not checked.)
//!
//! Why these numbers:
//!
//! - **Memory is preallocated per publisher**: `max_subscribers · (subscriber_max_buffer_size +
//!   subscriber_max_borrowed_samples) + history_size + max_loaned_samples` chunks
//!   ([`PubSubQos::preallocated_chunks`]). It matters for the trajectory (6.72 MB per chunk at
//!   [`crate::MAX_TRAJECTORY_SAMPLES`]); the iceoryx2 defaults (34 chunks) would reserve ~230 MB
//!   for it. Pages are touched lazily, but `/dev/shm` must still be large enough (Docker's 64 MB
//!   is not). Measured segment sizes: `docs/shared-memory.md`.
//! - **Nothing on a publishing side may block**: `RetryUntilDelivered` (iceoryx2's default
//!   backpressure) spins inside `send()`. Every pub/sub service here uses safe overflow (the
//!   newest sample replaces the oldest unread one), so a slow or stopped subscriber only loses
//!   its own old samples and never stalls the publisher.
//! - **Per-tick data goes through blackboards** (setpoints, arm states): one writer,
//!   latest-value, no allocation or syscall per update.
//! - **Real-time readers see few ports**: a port joining or leaving makes the next
//!   `send`/`receive` remap shared memory, so `max_subscribers`/`max_readers` are capped near
//!   the number of processes that need them, plus room for one observer (bilboctl or a Python
//!   tool).
//!
//! | service | pattern | writers | readers | history | buffer | borrowed | loans | overflow |
//! |---|---|---|---|---|---|---|---|---|
//! | trajectory | pub/sub slice | 1 planner | 2 (control + observer) | 1 | 1 | 2 | 1 | safe |
//! | `arm/<arm>/setpoint` | blackboard | 1 control | 4 | – | – | – | – | latest value |
//! | `arm/<arm>/state` | blackboard | 1 arm | 4 | – | – | – | – | latest value |
//! | plan | req/resp | 1 planner | 2 clients | – | 2 responses | 1 | 1 | responses safe |
//! | episode | req/resp | 1 control | 4 clients | – | 2 responses | 1 | 1 | responses safe |
//! | bag_metrics | pub/sub | 1 perception | 4 | 1 | 8 | 2 | 2 | safe |
//! | markers | pub/sub | 1 mocap | 5 (perception, control, 3 observers) | 0 | 8 | 2 | 2 | safe |
//! | events | pub/sub | 1 control | 4 | 32 | 64 | 2 | 2 | safe |
//! | `heartbeat/<process>` | pub/sub | 1 | 4 | 1 | 2 | 1 | 1 | safe |
//! | settled | req/resp | 1 perception | 4 clients | – | 2 responses | 1 | 1 | responses safe |
//! | status | blackboard | 1 control | 4 | – | – | – | – | latest value |
//!
//! - trajectory: history 1 so a restarted control gets the last plan; borrowed 2 so the
//!   control can hold the running plan while it receives the next; buffer 1 because only the
//!   newest plan matters (the control matches `plan_id` against the planner's reply).
//! - bag_metrics: buffer 8 ≈ 65 ms at 120 Hz, so the supervisor can poll at 10 Hz and still see
//!   the frames since its last look.
//! - markers: buffer 8 frames for perception's aggregation; no history (old frames are stale);
//!   three observer slots, because the marker cloud is what a lab watches and records beside
//!   the stack (the live view plus a recorder or a script), and a subscriber costs only its
//!   own 10 chunks (123 kB).
//! - events: history 32 so a late `bilboctl watch` sees the recent steps; buffer 64 so a
//!   watcher that is descheduled for a moment loses nothing.
//! - history is delivered by the *publisher*: a late subscriber gets it when the publisher
//!   next sends or calls `UpdateConnections::update_connections()`. A publisher that sends
//!   rarely (events, a trajectory) should call it on a slow timer, e.g. with its heartbeat.
//! - request-response: the server holds at most `max_active_requests_per_client` requests per
//!   client, so requests cannot overflow and are never overwritten; responses overwrite the
//!   oldest unread one so a client that stopped reading cannot block the server.

use crate::trajectory::MAX_TRAJECTORY_SAMPLES;

/// Limits of a publish-subscribe service and of its publishers.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PubSubQos {
    /// `max_publishers`.
    pub max_publishers: usize,
    /// `max_subscribers`.
    pub max_subscribers: usize,
    /// `max_nodes`.
    pub max_nodes: usize,
    /// `history_size`.
    pub history_size: usize,
    /// `subscriber_max_buffer_size`.
    pub subscriber_max_buffer_size: usize,
    /// `subscriber_max_borrowed_samples`.
    pub subscriber_max_borrowed_samples: usize,
    /// The publisher's `max_loaned_samples`.
    pub publisher_max_loaned_samples: usize,
    /// `enable_safe_overflow`.
    pub enable_safe_overflow: bool,
}

impl PubSubQos {
    /// Chunks each publisher preallocates (iceoryx2 0.10 `static_config/publish_subscribe.rs`).
    pub const fn preallocated_chunks(&self) -> usize {
        self.max_subscribers
            * (self.subscriber_max_buffer_size + self.subscriber_max_borrowed_samples)
            + self.history_size
            + self.publisher_max_loaned_samples
    }
}

/// Limits of a request-response service.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RequestResponseQos {
    /// `max_servers`.
    pub max_servers: usize,
    /// `max_clients`.
    pub max_clients: usize,
    /// `max_nodes`.
    pub max_nodes: usize,
    /// `max_active_requests_per_client`.
    pub max_active_requests_per_client: usize,
    /// `max_response_buffer_size`.
    pub max_response_buffer_size: usize,
    /// `max_loaned_requests`.
    pub max_loaned_requests: usize,
    /// `max_borrowed_responses_per_pending_response`.
    pub max_borrowed_responses_per_pending_response: usize,
    /// `enable_safe_overflow_for_requests`.
    pub enable_safe_overflow_for_requests: bool,
    /// `enable_safe_overflow_for_responses`.
    pub enable_safe_overflow_for_responses: bool,
    /// `enable_fire_and_forget_requests`.
    pub enable_fire_and_forget_requests: bool,
}

/// Limits of a blackboard service (it always has exactly one writer).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct BlackboardQos {
    /// `max_readers`.
    pub max_readers: usize,
    /// `max_nodes`.
    pub max_nodes: usize,
}

/// Limits of an event service (the companion wake-up of a data service with the same name).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct EventQos {
    /// `max_notifiers`.
    pub max_notifiers: usize,
    /// `max_listeners`.
    pub max_listeners: usize,
    /// `max_nodes`.
    pub max_nodes: usize,
}

/// `initial_max_slice_len` of every trajectory publisher (with `AllocationStrategy::Static`).
pub const TRAJECTORY_INITIAL_MAX_SLICE_LEN: usize = MAX_TRAJECTORY_SAMPLES;

/// How often every process sends its heartbeat (100 ms).
pub const HEARTBEAT_PERIOD_NS: u64 = 100_000_000;

/// `<prefix>/v1/trajectory`.
pub const TRAJECTORY: PubSubQos = PubSubQos {
    max_publishers: 1,
    max_subscribers: 2,
    max_nodes: 8,
    history_size: 1,
    subscriber_max_buffer_size: 1,
    subscriber_max_borrowed_samples: 2,
    publisher_max_loaned_samples: 1,
    enable_safe_overflow: true,
};

/// `<prefix>/v1/arm/<arm>/setpoint`.
pub const SETPOINT: BlackboardQos = BlackboardQos {
    max_readers: 4,
    max_nodes: 8,
};

/// `<prefix>/v1/arm/<arm>/state`.
pub const ARM_STATE: BlackboardQos = BlackboardQos {
    max_readers: 4,
    max_nodes: 8,
};

/// `<prefix>/v1/plan`.
pub const PLAN: RequestResponseQos = RequestResponseQos {
    max_servers: 1,
    max_clients: 2,
    max_nodes: 8,
    max_active_requests_per_client: 2,
    max_response_buffer_size: 2,
    max_loaned_requests: 1,
    max_borrowed_responses_per_pending_response: 1,
    enable_safe_overflow_for_requests: false,
    enable_safe_overflow_for_responses: true,
    enable_fire_and_forget_requests: false,
};

/// `<prefix>/v1/episode`.
pub const EPISODE: RequestResponseQos = RequestResponseQos {
    max_servers: 1,
    max_clients: 4,
    max_nodes: 8,
    max_active_requests_per_client: 1,
    max_response_buffer_size: 2,
    max_loaned_requests: 1,
    max_borrowed_responses_per_pending_response: 1,
    enable_safe_overflow_for_requests: false,
    enable_safe_overflow_for_responses: true,
    enable_fire_and_forget_requests: false,
};

/// `<prefix>/v1/settled`: a request is answered at once (ready or not), so one active request
/// per client is enough; the control and one observer may ask.
pub const SETTLED: RequestResponseQos = RequestResponseQos {
    max_servers: 1,
    max_clients: 4,
    max_nodes: 8,
    max_active_requests_per_client: 1,
    max_response_buffer_size: 2,
    max_loaned_requests: 1,
    max_borrowed_responses_per_pending_response: 1,
    enable_safe_overflow_for_requests: false,
    enable_safe_overflow_for_responses: true,
    enable_fire_and_forget_requests: false,
};

/// `<prefix>/v1/status`: the control writes, bilboctl and observers read.
pub const STATUS: BlackboardQos = BlackboardQos {
    max_readers: 4,
    max_nodes: 8,
};

/// `<prefix>/v1/bag_metrics`.
pub const BAG_METRICS: PubSubQos = PubSubQos {
    max_publishers: 1,
    max_subscribers: 4,
    max_nodes: 8,
    history_size: 1,
    subscriber_max_buffer_size: 8,
    subscriber_max_borrowed_samples: 2,
    publisher_max_loaned_samples: 2,
    enable_safe_overflow: true,
};

/// `<prefix>/v1/markers`: read by perception and the control's recorder, and by up to three
/// observers at once (the live view, a recorder, a lab's own script through the Python client).
pub const MARKERS: PubSubQos = PubSubQos {
    max_publishers: 1,
    max_subscribers: 5,
    max_nodes: 8,
    history_size: 0,
    subscriber_max_buffer_size: 8,
    subscriber_max_borrowed_samples: 2,
    publisher_max_loaned_samples: 2,
    enable_safe_overflow: true,
};

/// `<prefix>/v1/events`.
pub const EVENTS: PubSubQos = PubSubQos {
    max_publishers: 1,
    max_subscribers: 4,
    max_nodes: 8,
    history_size: 32,
    subscriber_max_buffer_size: 64,
    subscriber_max_borrowed_samples: 2,
    publisher_max_loaned_samples: 2,
    enable_safe_overflow: true,
};

/// `<prefix>/v1/heartbeat/<process>`.
pub const HEARTBEAT: PubSubQos = PubSubQos {
    max_publishers: 1,
    max_subscribers: 4,
    max_nodes: 8,
    history_size: 1,
    subscriber_max_buffer_size: 2,
    subscriber_max_borrowed_samples: 1,
    publisher_max_loaned_samples: 1,
    enable_safe_overflow: true,
};

/// The companion event service of any data service (same name, event pattern), which a
/// writer notifies after it published so readers can sleep in a WaitSet instead of polling.
pub const WAKE_UP: EventQos = EventQos {
    max_notifiers: 2,
    max_listeners: 4,
    max_nodes: 8,
};
