//! Building the messages the daemon sends: events, replies, status.

use std::sync::atomic::Ordering;

use bilbo_control_core::{HistogramSummary, LoopStatsSnapshot};
use bilbo_shm_types::{
    ArmLoopStatus, BagMetricsMsg, ControlStatus, EpisodeEvent, EpisodePhase, EpisodeReply,
    EpisodeStage, EventKind, LatencySummary, ReplyStatus, Text, WIRE_VERSION,
};

use crate::handoff::ArmShared;

/// Text for the wire: cut at the capacity (with "…") rather than lost.
pub fn text(s: &str) -> Text {
    Text::new_truncated(s).0
}

/// An event.
#[allow(clippy::too_many_arguments)]
pub fn event(
    seq: u64,
    t_ns: u64,
    kind: EventKind,
    stage: EpisodeStage,
    episode_id: u64,
    action_index: u32,
    metrics: Option<&BagMetricsMsg>,
    message: &str,
) -> EpisodeEvent {
    EpisodeEvent {
        version: WIRE_VERSION,
        kind: kind.code(),
        stage: stage.code(),
        has_metrics: u8::from(metrics.is_some()),
        reserved: 0,
        seq,
        t_ns,
        episode_id,
        action_index,
        reserved2: [0; 4],
        metrics: metrics.copied().unwrap_or_default(),
        text: text(message),
        reserved3: [0; 4],
    }
}

/// A reply.
pub fn reply(
    request_id: u64,
    status: ReplyStatus,
    phase: EpisodePhase,
    stage: EpisodeStage,
    episode_id: u64,
    actions_done: u32,
    message: &str,
) -> EpisodeReply {
    EpisodeReply {
        version: WIRE_VERSION,
        status: status.code(),
        phase: phase.code(),
        stage: stage.code(),
        reserved: 0,
        request_id,
        episode_id,
        actions_done,
        text: text(message),
    }
}

fn latency(h: &HistogramSummary) -> LatencySummary {
    LatencySummary {
        count: h.count,
        p50_ns: h.p50_ns,
        p99_ns: h.p99_ns,
        p99_9_ns: h.p99_9_ns,
        max_ns: h.max_ns,
    }
}

/// One arm's status from its hand-off and its newest statistics.
pub fn arm_status(shared: &ArmShared, stats: Option<&LoopStatsSnapshot>) -> ArmLoopStatus {
    let mut s = ArmLoopStatus {
        mode: shared.mode().code(),
        realtime: u8::from(shared.realtime.load(Ordering::Relaxed)),
        cycles: shared.cycles.load(Ordering::Relaxed),
        prevented: shared.prevented.load(Ordering::Relaxed),
        stops: shared.stops.load(Ordering::Relaxed),
        plan_id: shared.plan_id.load(Ordering::Relaxed),
        finished_plan_id: shared.finished_plan_id.load(Ordering::Relaxed),
        ..ArmLoopStatus::default()
    };
    let samples = shared
        .samples
        .load(Ordering::Relaxed)
        .min(u64::from(u32::MAX)) as u32;
    if s.plan_id != 0 {
        s.samples = samples;
        s.sample = (shared.sample.load(Ordering::Relaxed) as u32).min(samples);
    }
    if let Some(st) = stats {
        s.missed_deadlines = st.missed_deadlines;
        s.overruns = st.overruns;
        s.wakeup_latency = latency(&st.wakeup_latency);
        s.period_error = latency(&st.period_error);
        s.compute_time = latency(&st.compute_time);
    }
    s
}

/// The status report.
#[allow(clippy::too_many_arguments)]
pub fn control_status(
    seq: u64,
    t_ns: u64,
    uptime_ns: u64,
    accepted: u64,
    rejected: u64,
    arms: [ArmLoopStatus; 2],
    last_fault: &str,
) -> ControlStatus {
    ControlStatus {
        version: WIRE_VERSION,
        pid: std::process::id(),
        seq,
        t_ns,
        uptime_ns,
        accepted,
        rejected,
        arms,
        last_fault: text(last_fault),
    }
}
