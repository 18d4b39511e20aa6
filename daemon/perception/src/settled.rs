//! "The bag has stopped moving: what does it look like now?" — the settled metrics an episode
//! decides on (shm-types `settled`).
//!
//! [`SettledFrames`] is a ring of the most recent accepted frames (at most
//! [`MAX_SETTLED_FRAMES`]): their time stamps, their points and the metrics already published
//! for them. It is allocated once, at start-up (240 slots × room for [`MAX_MARKERS`] points,
//! 2.9 MB), so keeping a frame never allocates.
//!
//! A [`SettledRequest`] for N frames at or after `since_t_ns` is answered at once from the
//! ring ([`SettledFrames::answer`]):
//!
//! - fewer than N frames since `since_t_ns` → [`SettledStatus::NotEnoughFrames`] with the
//!   number seen (ask again later);
//! - BILBO-compatible mode → the metrics of the **newest** of those frames, exactly the single
//!   frame the authors' pipeline decides on (`frames_used` = 1);
//! - robust mode → the newest N of those frames go through bilbo-metrics' temporal aggregation
//!   (a [`TemporalAggregator`] with the configured matching and settle tolerances and a window
//!   of N): if they are mutually consistent, the metrics of their per-marker median cloud
//!   (`frames_used` = N); if the bag still moved within them (the window restarted),
//!   NotEnoughFrames as well — more settled frames will come. The N frames must fit the
//!   configured `max_span_s`, otherwise the request can never succeed and is answered
//!   [`SettledStatus::Failed`].
//!
//! `frames_seen` counts the frames in the ring; once the ring has wrapped and all of it is
//! newer than `since_t_ns` it is a lower bound (≥ 240, more than any request may need).

use bilbo_metrics::{
    AggregationConfig, BagProfile, MetricsConfig, MetricsError, MetricsMode, PushOutcome,
    RestartReason, TemporalAggregator, compute_metrics,
};
use bilbo_shm_types::{
    BagMetricsMsg, MAX_MARKERS, MAX_SETTLED_FRAMES, MarkerFrame, SettledReply, SettledRequest,
    SettledStatus, WireError,
};

use crate::to_wire::to_wire;

/// Ring length.
const CAPACITY: usize = MAX_SETTLED_FRAMES as usize;

#[derive(Debug, Clone)]
struct Slot {
    frame_number: u64,
    t_ns: u64,
    points: Vec<[f64; 3]>,
    metrics: BagMetricsMsg,
}

/// The ring of recent accepted frames (see the module docs).
#[derive(Debug, Clone)]
pub struct SettledFrames {
    slots: Vec<Slot>,
    /// Index of the slot the next frame goes to.
    next: usize,
    len: usize,
}

/// How a request was answered, with the reason where it was not [`SettledStatus::Ready`]
/// (the wire reply carries only the status; this is for the log).
#[derive(Debug, Clone, PartialEq)]
pub enum SettledOutcome {
    /// Metrics from `frames_used` frames.
    Ready {
        /// Frames that went into the metrics.
        frames_used: u32,
    },
    /// Fewer frames since `since_t_ns` than requested.
    NotEnoughFrames {
        /// Frames since `since_t_ns`.
        seen: u32,
        /// Frames requested.
        needed: u32,
    },
    /// Robust mode: the newest N frames are not mutually consistent (the bag moved).
    NotSettled {
        /// Why the aggregation window restarted (the last restart).
        reason: RestartReason,
        /// Consistent frames at the end of the N.
        consistent: usize,
    },
    /// The request failed its validation.
    InvalidRequest(WireError),
    /// Robust mode: the N frames span more than the aggregation's `max_span_s`.
    SpanTooLong {
        /// Their span (s).
        span_s: f64,
        /// The configured limit (s).
        max_span_s: f64,
    },
    /// The metrics of the aggregate could not be computed or are not a valid message.
    Failed(String),
}

impl std::fmt::Display for SettledOutcome {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            SettledOutcome::Ready { frames_used } => write!(f, "ready ({frames_used} frames)"),
            SettledOutcome::NotEnoughFrames { seen, needed } => {
                write!(
                    f,
                    "not enough frames: {seen} of {needed} since the requested time"
                )
            }
            SettledOutcome::NotSettled { reason, consistent } => write!(
                f,
                "not settled: only the last {consistent} frames agree ({reason:?})"
            ),
            SettledOutcome::InvalidRequest(e) => write!(f, "invalid request: {e}"),
            SettledOutcome::SpanTooLong { span_s, max_span_s } => write!(
                f,
                "the frames span {span_s:.3} s, more than robust.aggregation.max_span_s = {max_span_s} s: ask for fewer frames"
            ),
            SettledOutcome::Failed(why) => write!(f, "failed: {why}"),
        }
    }
}

/// A reply and how it came about.
#[derive(Debug, Clone, PartialEq)]
pub struct SettledAnswer {
    /// What goes back on the wire.
    pub reply: SettledReply,
    /// Why (for the log).
    pub outcome: SettledOutcome,
}

impl Default for SettledFrames {
    fn default() -> Self {
        Self::new()
    }
}

impl SettledFrames {
    /// An empty ring with all its memory allocated.
    pub fn new() -> Self {
        let slot = Slot {
            frame_number: 0,
            t_ns: 0,
            points: Vec::with_capacity(MAX_MARKERS),
            metrics: BagMetricsMsg::default(),
        };
        SettledFrames {
            slots: vec![slot; CAPACITY],
            next: 0,
            len: 0,
        }
    }

    /// Frames held.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether no frame is held.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Forgets every frame (memory kept).
    pub fn clear(&mut self) {
        self.len = 0;
        self.next = 0;
    }

    /// Keeps an accepted frame and its published metrics, replacing the oldest when full.
    /// Frames must come in increasing time order (perception rejects others). No allocation.
    pub fn push(&mut self, frame: &MarkerFrame, metrics: &BagMetricsMsg) {
        let slot = &mut self.slots[self.next];
        slot.frame_number = frame.frame_number;
        slot.t_ns = frame.t_ns;
        slot.points.clear();
        slot.points.extend_from_slice(frame.points());
        slot.metrics = *metrics;
        self.next = (self.next + 1) % CAPACITY;
        self.len = (self.len + 1).min(CAPACITY);
    }

    /// The held frames from the newest back.
    fn newest_first(&self) -> impl Iterator<Item = &Slot> {
        (1..=self.len).map(move |k| &self.slots[(self.next + CAPACITY - k) % CAPACITY])
    }

    /// Answers `request` for `bag` computed with `cfg` (see the module docs).
    pub fn answer(
        &self,
        request: &SettledRequest,
        bag: &BagProfile,
        cfg: &MetricsConfig,
    ) -> SettledAnswer {
        // The reply must carry a valid id even when the request's is not (0): a reply that
        // fails its own validation would be dropped by the client as garbage, not read as a
        // refusal.
        let id = request.request_id.max(1);
        let without = |status, seen, outcome| SettledAnswer {
            reply: SettledReply::without_metrics(id, status, seen),
            outcome,
        };
        if let Err(e) = request.validate() {
            return without(SettledStatus::Failed, 0, SettledOutcome::InvalidRequest(e));
        }
        let since: Vec<&Slot> = self
            .newest_first()
            .take_while(|s| s.t_ns >= request.since_t_ns)
            .collect();
        let seen = u32::try_from(since.len()).unwrap_or(u32::MAX);
        let needed = request.frames;
        if seen < needed {
            return without(
                SettledStatus::NotEnoughFrames,
                seen,
                SettledOutcome::NotEnoughFrames { seen, needed },
            );
        }
        // Newest N, oldest first.
        let mut chosen: Vec<&Slot> = since[..needed as usize].to_vec();
        chosen.reverse();
        let newest = chosen[chosen.len() - 1];
        match cfg.mode {
            MetricsMode::BilboCompatible => SettledAnswer {
                reply: SettledReply::ready(id, 1, seen, newest.metrics),
                outcome: SettledOutcome::Ready { frames_used: 1 },
            },
            MetricsMode::Robust => match aggregate(&chosen, bag, cfg) {
                Ok(metrics) => SettledAnswer {
                    reply: SettledReply::ready(id, needed, seen, metrics),
                    outcome: SettledOutcome::Ready {
                        frames_used: needed,
                    },
                },
                Err(outcome @ SettledOutcome::NotSettled { .. }) => {
                    without(SettledStatus::NotEnoughFrames, seen, outcome)
                }
                Err(outcome) => without(SettledStatus::Failed, seen, outcome),
            },
        }
    }
}

/// The robust-mode metrics of `frames` (oldest first), or why there are none.
fn aggregate(
    frames: &[&Slot],
    bag: &BagProfile,
    cfg: &MetricsConfig,
) -> Result<BagMetricsMsg, SettledOutcome> {
    let failed = |e: MetricsError| SettledOutcome::Failed(e.to_string());
    let config = AggregationConfig {
        frames: frames.len(),
        ..cfg.robust.aggregation
    };
    let (Some(oldest), Some(newest)) = (frames.first(), frames.last()) else {
        return Err(SettledOutcome::Failed("no frames".into()));
    };
    // Seconds since the oldest chosen frame: small numbers, no precision lost on an uptime
    // of months.
    let t_s = |slot: &Slot| (slot.t_ns - oldest.t_ns) as f64 * 1e-9;
    let span_s = t_s(newest);
    if span_s > config.max_span_s {
        return Err(SettledOutcome::SpanTooLong {
            span_s,
            max_span_s: config.max_span_s,
        });
    }
    let mut aggregator = TemporalAggregator::new(config).map_err(failed)?;
    let mut last_restart = None;
    for slot in frames {
        if let PushOutcome::Restarted(reason) =
            aggregator.push(t_s(slot), &slot.points).map_err(failed)?
        {
            last_restart = Some(reason);
        }
    }
    let Some(cloud) = aggregator.aggregate() else {
        return Err(match last_restart {
            Some(reason) => SettledOutcome::NotSettled {
                reason,
                consistent: aggregator.len(),
            },
            None => SettledOutcome::Failed(format!(
                "{} frames did not fill a window of {}",
                frames.len(),
                frames.len()
            )),
        });
    };
    let m = compute_metrics(&cloud.points, bag, cfg).map_err(failed)?;
    let msg = to_wire(&m, newest.frame_number, newest.t_ns);
    msg.validate()
        .map_err(|e| SettledOutcome::Failed(format!("aggregated metrics: {e}")))?;
    Ok(msg)
}
