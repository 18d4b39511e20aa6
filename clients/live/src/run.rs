//! The live view's loop: join the stack's domain, read, validate, translate, hand to a
//! [`Sink`], until asked to stop.
//!
//! One thread does it all (iceoryx2 ports are `!Send`). It wakes at most every
//! [`MAX_SLEEP`], so the metrics and events queues (8 and 64 samples deep; metrics come at the
//! mocap rate, 120 Hz or so) are drained long before they overflow, whatever `--rate` is;
//! arm states and the marker cloud are shown once per `--rate` tick.

use std::time::{Duration, Instant};

use bilbo_process::{NodeError, Termination};
use bilbo_shm_types::{Arm, ServiceNames};

use crate::metrics::Targets;
use crate::pace::Pace;
use crate::shm::Readers;
use crate::sink::Sink;
use crate::stats::{Source, StatsView};

/// The longest sleep between two looks at the queues.
pub const MAX_SLEEP: Duration = Duration::from_millis(10);
/// How often missing ports are looked for again.
pub const CONNECT_EVERY: Duration = Duration::from_secs(1);
/// How often the control's status is read.
pub const STATUS_EVERY: Duration = Duration::from_millis(200);
/// How often the live view's counts are sent.
pub const STATS_EVERY: Duration = Duration::from_secs(1);
/// How long without any sign of a stack before the log says so.
pub const NO_STACK_WARNING: Duration = Duration::from_secs(10);
/// How often it says so again while there is still none.
pub const NO_STACK_REPEAT: Duration = Duration::from_secs(60);

/// The iceoryx2 node name of the live view.
pub const NODE_NAME: &str = "bilbo-live";

/// What the loop needs.
#[derive(Debug, Clone)]
pub struct Options {
    /// The stack's iceoryx2 domain (`None`: iceoryx2's default, as `bilboctl up` uses).
    pub domain: Option<String>,
    /// The stack's service names.
    pub names: ServiceNames,
    /// How often arm states and the marker cloud are shown (the period of `--rate`).
    pub period: Duration,
    /// The episode's targets, shown with every metrics sample.
    pub targets: Targets,
}

/// Joins the stack's domain with a node of the live view's own, through the access checks of
/// every bilbo process (another user's stack, an unsafe iceoryx2 directory are refused). No
/// port is opened yet.
pub fn join(options: &Options) -> Result<Readers, NodeError> {
    let node = bilbo_process::create_node(options.domain.as_deref(), NODE_NAME)?;
    Ok(Readers::new(node, options.names.clone()))
}

/// [`join`], then [`run_with`] until `stop`.
pub fn run(options: &Options, sink: &mut impl Sink, stop: &Termination) -> Result<(), NodeError> {
    let mut readers = join(options)?;
    run_with(&mut readers, options, sink, stop);
    Ok(())
}

/// The loop, on ports made by the caller.
pub fn run_with(
    readers: &mut Readers,
    options: &Options,
    sink: &mut impl Sink,
    stop: &Termination,
) {
    let start = Instant::now();
    let mut tick = Pace::new(options.period, start);
    let mut connect = Pace::new(CONNECT_EVERY, start);
    let mut status = Pace::new(STATUS_EVERY, start);
    let mut stats_pace = Pace::new(STATS_EVERY, start + STATS_EVERY);
    let mut no_stack = Pace::new(NO_STACK_REPEAT, start + NO_STACK_WARNING);
    let mut stack_seen = false;
    let mut stats = StatsView::default();
    let targets = options.targets;
    while stop.requested().is_none() {
        let now = Instant::now();
        if connect.due(now) {
            readers.connect(&mut stats);
            if !stack_seen && readers.stack_seen() {
                stack_seen = true;
                tracing::info!("found the stack on prefix {:?}", options.names.prefix());
            }
        }
        if !stack_seen && no_stack.due(now) {
            tracing::warn!(
                "no bilbo stack on prefix {:?} in iceoryx2 domain {} yet (start one with \
                 `bilboctl up`; `bilboctl demo` runs in its own domain, bilbo_demo<its pid>_)",
                options.names.prefix(),
                options.domain.as_deref().unwrap_or("(default)")
            );
        }
        forward_streams(readers, sink, &mut stats, &targets, now);
        if tick.due(now) {
            forward_sampled(readers, sink, &mut stats, now);
        }
        if status.due(now) {
            forward_status(readers, sink, &mut stats, now);
        }
        if stats_pace.due(now) {
            sink.stats(&stats);
        }
        let next = [
            tick.next(),
            connect.next(),
            status.next(),
            stats_pace.next(),
        ]
        .into_iter()
        .min()
        .unwrap_or(now);
        let wait = next
            .saturating_duration_since(Instant::now())
            .clamp(Duration::from_millis(1), MAX_SLEEP);
        std::thread::sleep(wait);
    }
}

/// Every metrics message and event waiting, forwarded as it comes.
fn forward_streams(
    readers: &mut Readers,
    sink: &mut impl Sink,
    stats: &mut StatsView,
    targets: &crate::metrics::Targets,
    now: Instant,
) {
    readers.metrics(|m| match crate::metrics::metrics(m, targets) {
        Ok(v) => {
            stats.forwarded(Source::Metrics);
            sink.metrics(&v);
        }
        Err(e) => invalid(stats, Source::Metrics, &e, now),
    });
    readers.events(|e| match crate::events::event(e, targets) {
        Ok((v, line)) => {
            stats.forwarded(Source::Events);
            sink.event(&v, &line);
        }
        Err(err) => invalid(stats, Source::Events, &err, now),
    });
}

/// Both arms' newest states and the newest marker cloud, at the display's rate.
fn forward_sampled(
    readers: &mut Readers,
    sink: &mut impl Sink,
    stats: &mut StatsView,
    now: Instant,
) {
    for (arm, source) in [(Arm::Left, Source::ArmLeft), (Arm::Right, Source::ArmRight)] {
        if let Some(state) = readers.arm(arm, now, stats) {
            match crate::joints::joint_state(arm, &state) {
                Ok(Some(v)) => {
                    stats.forwarded(source);
                    sink.joint_state(&v);
                }
                Ok(None) => {}
                Err(e) => invalid(stats, source, &e, now),
            }
        }
    }
    let mut newest = None;
    readers.markers(|f| match crate::markers::marker_cloud(f) {
        Ok(c) => newest = Some(c),
        Err(e) => invalid(stats, Source::Markers, &e, now),
    });
    if let Some(c) = newest {
        stats.forwarded(Source::Markers);
        sink.markers(&c);
    }
}

/// The control's status, when it reports.
fn forward_status(
    readers: &mut Readers,
    sink: &mut impl Sink,
    stats: &mut StatsView,
    now: Instant,
) {
    let report = readers.status();
    stats.set_connected(Source::Status, report.is_some());
    if let Some(s) = report {
        match crate::status::status(&s) {
            Ok(Some(v)) => {
                stats.forwarded(Source::Status);
                sink.status(&v);
            }
            Ok(None) => {}
            Err(e) => invalid(stats, Source::Status, &e, now),
        }
    }
}

/// Counts an invalid sample and warns about it when due.
fn invalid(stats: &mut StatsView, source: Source, why: &impl std::fmt::Display, now: Instant) {
    let why = why.to_string();
    if let Some(n) = stats.invalid(source, &why, now) {
        tracing::warn!(
            "skipped {n} invalid sample(s) from {}: {why}",
            source.service()
        );
    }
}
