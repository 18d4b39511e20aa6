//! The live view's ports on the stack's shared memory — readers and subscribers only.
//!
//! - Arm states: one blackboard reader per arm, held while the arm ticks and let go as soon as
//!   its writer closes, or once its `seq` stands still ([`crate::pace::Freshness`]: a killed
//!   arm's writer port lingers), so a restarted `bilbo-arm` can create its blackboard anew. A
//!   blackboard reader costs the writer nothing.
//! - Metrics, markers, events: one subscriber each, with the stack's QoS (`bilbo_shm_types::qos`;
//!   safe overflow: a live view that lags loses its own oldest samples and never holds a
//!   publisher back). Unlike `bilboctl watch`, the live view never creates a service: it joins
//!   one that has a publisher and lets go once the publisher is gone, so it neither keeps a
//!   stopped stack's services alive nor leaves files in its domain (`bilboctl demo` removes what
//!   is left in its domain when it ends).
//! - The control's status: opened, read and let go each time, as `bilboctl status` does, so the
//!   live view never keeps a dead daemon's status blackboard alive (a restarted daemon creates
//!   it anew and would fail while a reader holds the old one).
//!
//! Every port is optional: a missing one is retried by [`Readers::connect`], and what could not
//! be opened is only a debug message (a live view started before the stack is normal).
//!
//! iceoryx2 ports are `!Send`: a [`Readers`] lives and dies on the thread that made it.

use core::fmt::Debug;
use std::time::Instant;

use bilbo_shm_types::open::{self, Blackboard, PubSubService};
use bilbo_shm_types::qos::{self, PubSubQos};
use bilbo_shm_types::setpoint::BLACKBOARD_KEY;
use bilbo_shm_types::{
    Arm, ArmState, BagMetricsMsg, ControlStatus, EpisodeEvent, MarkerFrame, ServiceNames,
};
use iceoryx2::node::Node;
use iceoryx2::port::reader::{EntryHandle, Reader};
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::{PortFactory, ServiceName, ZeroCopySend, ipc};

use crate::pace::{Freshness, Reading, STALE_AFTER};
use crate::stats::{Source, StatsView};

/// An arm-state blackboard's reader end (fields drop in order: entry, reader, service).
struct ArmPort {
    entry: EntryHandle<ipc::Service, u32, ArmState>,
    _reader: Reader<ipc::Service, u32>,
    board: Blackboard<ipc::Service>,
}

/// One arm's state source.
struct ArmReader {
    arm: Arm,
    source: Source,
    port: Option<ArmPort>,
    freshness: Freshness,
    /// The writer was found gone: reopening (once a connect round) and letting go again are
    /// not news until it ticks again.
    gone: bool,
}

/// The name of one pub/sub service among the stack's names.
type NameOf = fn(&ServiceNames) -> &ServiceName;

/// A subscriber and its service (fields drop in order: subscriber first).
struct FeedPort<T: Debug + ZeroCopySend + 'static> {
    subscriber: Subscriber<ipc::Service, T, ()>,
    service: PubSubService<ipc::Service, T>,
}

/// One pub/sub source.
struct Feed<T: Debug + ZeroCopySend + 'static> {
    name: NameOf,
    qos: &'static PubSubQos,
    port: Option<FeedPort<T>>,
    /// The last attempt failed or found no publisher: retries are not news.
    quiet: bool,
}

impl<T: Debug + ZeroCopySend + Copy + 'static> Feed<T> {
    fn new(name: NameOf, qos: &'static PubSubQos) -> Self {
        Feed {
            name,
            qos,
            port: None,
            quiet: false,
        }
    }

    fn connect(&mut self, node: &Node<ipc::Service>, names: &ServiceNames) {
        if self.port.is_some() {
            return;
        }
        let name = (self.name)(names);
        let service = match open_existing::<T>(node, name, self.qos) {
            Ok(s) => s,
            Err(e) => {
                tracing::debug!("{}: {e}", name.as_str());
                return;
            }
        };
        if service.dynamic_config().number_of_publishers() == 0 {
            // Left over from a stack that is gone (or held by another observer): nothing
            // will come, and holding it would keep it alive.
            return;
        }
        match service.subscriber_builder().create() {
            Ok(subscriber) => {
                tracing::info!("subscribed to {}", name.as_str());
                self.quiet = false;
                self.port = Some(FeedPort {
                    subscriber,
                    service,
                });
            }
            Err(e) => {
                if !std::mem::replace(&mut self.quiet, true) {
                    tracing::warn!(
                        "{}: no subscriber ({e:?}); every observer slot may be taken; \
                         retrying every second",
                        name.as_str()
                    );
                }
            }
        }
    }

    fn publishers(&self) -> usize {
        self.port
            .as_ref()
            .map_or(0, |p| p.service.dynamic_config().number_of_publishers())
    }

    /// Hands every sample waiting to `each` (copied out of shared memory first, so a writer
    /// cannot change it between validation and use). Then lets go of the service if its
    /// publisher is gone, so a stopped stack's services are not kept alive; a receive error
    /// drops the port too. Either is reopened on a later [`Readers::connect`].
    fn drain(&mut self, mut each: impl FnMut(&T)) {
        let Some(port) = &self.port else { return };
        loop {
            match port.subscriber.receive() {
                Ok(Some(sample)) => {
                    let value: T = *sample.payload();
                    drop(sample);
                    each(&value);
                }
                Ok(None) => break,
                Err(e) => {
                    tracing::warn!(
                        "{}: receive failed ({e:?}); reconnecting",
                        port.service.name().as_str()
                    );
                    self.port = None;
                    return;
                }
            }
        }
        if port.service.dynamic_config().number_of_publishers() == 0 {
            tracing::info!(
                "{}: its publisher is gone; letting go",
                port.service.name().as_str()
            );
            self.port = None;
        }
    }
}

/// Opens an existing pub/sub service with the stack's QoS (checked against the service), never
/// creating one: an observer that created services would leave them behind in a domain whose
/// stack is gone. (`bilbo_shm_types::open` opens or creates, as the stack's own processes
/// must.)
fn open_existing<T: Debug + ZeroCopySend + 'static>(
    node: &Node<ipc::Service>,
    name: &ServiceName,
    q: &PubSubQos,
) -> Result<PubSubService<ipc::Service, T>, String> {
    node.service_builder(name)
        .publish_subscribe::<T>()
        .max_publishers(q.max_publishers)
        .max_subscribers(q.max_subscribers)
        .max_nodes(q.max_nodes)
        .history_size(q.history_size)
        .subscriber_max_buffer_size(q.subscriber_max_buffer_size)
        .subscriber_max_borrowed_samples(q.subscriber_max_borrowed_samples)
        .enable_safe_overflow(q.enable_safe_overflow)
        .open()
        .map_err(|e| format!("{e:?}"))
}

/// Every port the live view holds on one stack.
pub struct Readers {
    node: Node<ipc::Service>,
    names: ServiceNames,
    arms: [ArmReader; 2],
    metrics: Feed<BagMetricsMsg>,
    markers: Feed<MarkerFrame>,
    events: Feed<EpisodeEvent>,
}

impl Debug for Readers {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("Readers")
            .field("prefix", &self.names.prefix())
            .finish_non_exhaustive()
    }
}

impl Readers {
    /// No ports yet: call [`Readers::connect`].
    pub fn new(node: Node<ipc::Service>, names: ServiceNames) -> Self {
        let arm = |arm: Arm, source| ArmReader {
            arm,
            source,
            port: None,
            freshness: Freshness::new(STALE_AFTER),
            gone: false,
        };
        Readers {
            node,
            names,
            arms: [
                arm(Arm::Left, Source::ArmLeft),
                arm(Arm::Right, Source::ArmRight),
            ],
            metrics: Feed::new(ServiceNames::bag_metrics, &qos::BAG_METRICS),
            markers: Feed::new(ServiceNames::markers, &qos::MARKERS),
            events: Feed::new(ServiceNames::events, &qos::EVENTS),
        }
    }

    /// Opens every port that is missing, and records which are held.
    pub fn connect(&mut self, stats: &mut StatsView) {
        for a in &mut self.arms {
            if a.port.is_none() {
                a.port = open_arm(&self.node, &self.names, a.arm, a.gone);
            }
            stats.set_connected(a.source, a.port.is_some());
        }
        self.metrics.connect(&self.node, &self.names);
        self.markers.connect(&self.node, &self.names);
        self.events.connect(&self.node, &self.names);
        for (source, held) in [
            (Source::Metrics, self.metrics.port.is_some()),
            (Source::Markers, self.markers.port.is_some()),
            (Source::Events, self.events.port.is_some()),
        ] {
            stats.set_connected(source, held);
        }
    }

    /// True when anything of a stack is there: an arm's blackboard or a feed with a publisher.
    pub fn stack_seen(&self) -> bool {
        self.arms.iter().any(|a| a.port.is_some())
            || self.metrics.publishers() + self.markers.publishers() + self.events.publishers() > 0
    }

    /// One look at `arm`'s blackboard at `now`: a state not seen before (not validated yet),
    /// or `None` when there is no port, the state is the one seen last time, or the writer
    /// stopped ticking (then the port is let go here).
    pub fn arm(&mut self, arm: Arm, now: Instant, stats: &mut StatsView) -> Option<ArmState> {
        let a = &mut self.arms[arm.index()];
        let port = a.port.as_ref()?;
        // An arm that exited closed its writer: let go at once. One that was killed keeps its
        // writer port until iceoryx2's dead-node cleanup; its seq stands still instead.
        let why = if port.board.dynamic_config().number_of_writers() == 0 {
            "its writer is gone".to_owned()
        } else {
            let state = *port.entry.get();
            match a.freshness.observe(state.seq, now) {
                Reading::New => {
                    if std::mem::take(&mut a.gone) {
                        tracing::info!("{} arm state is ticking again", arm.name());
                    }
                    return Some(state);
                }
                Reading::Same => return None,
                Reading::Stale => format!("it has not changed for {STALE_AFTER:?}"),
            }
        };
        if !a.gone {
            tracing::info!(
                "{} arm state: {why}; letting its blackboard go (looking again every second)",
                arm.name()
            );
        }
        a.gone = true;
        a.port = None;
        stats.set_connected(a.source, false);
        None
    }

    /// Every waiting metrics sample.
    pub fn metrics(&mut self, each: impl FnMut(&BagMetricsMsg)) {
        self.metrics.drain(each);
    }

    /// Every waiting marker frame.
    pub fn markers(&mut self, each: impl FnMut(&MarkerFrame)) {
        self.markers.drain(each);
    }

    /// Every waiting episode event (on the first look, also the recent history the control
    /// keeps).
    pub fn events(&mut self, each: impl FnMut(&EpisodeEvent)) {
        self.events.drain(each);
    }

    /// The control's status blackboard as it is now (not validated yet), or `None` when no
    /// daemon runs. Opens, reads and lets go.
    pub fn status(&self) -> Option<ControlStatus> {
        let board = open::open_status_blackboard(&self.node, &self.names).ok()?;
        let reader = board.reader_builder().create().ok()?;
        let entry = reader.entry::<ControlStatus>(&BLACKBOARD_KEY).ok()?;
        let s = *entry.get();
        Some(s)
    }
}

fn open_arm(
    node: &Node<ipc::Service>,
    names: &ServiceNames,
    arm: Arm,
    quietly: bool,
) -> Option<ArmPort> {
    let board = match open::open_arm_state_blackboard(node, names, arm) {
        Ok(b) => b,
        Err(e) => {
            tracing::debug!("{e}");
            return None;
        }
    };
    let reader = board
        .reader_builder()
        .create()
        .map_err(|e| tracing::warn!("{} arm state reader: {e:?}", arm.name()))
        .ok()?;
    let entry = reader
        .entry::<ArmState>(&BLACKBOARD_KEY)
        .map_err(|e| tracing::warn!("{} arm state entry: {e:?}", arm.name()))
        .ok()?;
    if quietly {
        tracing::debug!("reading {} again", names.arm_state(arm).as_str());
    } else {
        tracing::info!("reading {}", names.arm_state(arm).as_str());
    }
    Some(ArmPort {
        entry,
        _reader: reader,
        board,
    })
}
