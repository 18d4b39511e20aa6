//! [`Perception`]: check a marker frame, compute its metrics, make the wire message.

use bilbo_metrics::{BagProfile, MetricsConfig, MetricsError, compute_metrics};
use bilbo_shm_types::bounds::MAX_ABS_MARKER_M;
use bilbo_shm_types::{BagMetricsMsg, MAX_MARKERS, MarkerFrame, SettledRequest};

use crate::rejection::Rejection;
use crate::settled::{SettledAnswer, SettledFrames};
use crate::to_wire::to_wire;

/// How many frames were rejected, per reason.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct RejectionCounts {
    /// [`Rejection::TooManyMarkers`].
    pub too_many_markers: u64,
    /// [`Rejection::NonFinite`].
    pub non_finite: u64,
    /// [`Rejection::AbsurdCoordinate`].
    pub absurd_coordinate: u64,
    /// [`Rejection::OutOfOrder`].
    pub out_of_order: u64,
    /// [`Rejection::TimeNotIncreasing`].
    pub time_not_increasing: u64,
    /// [`Rejection::Malformed`].
    pub malformed: u64,
    /// [`Rejection::Metrics`].
    pub metrics: u64,
    /// [`Rejection::InvalidMetrics`].
    pub invalid_metrics: u64,
}

impl RejectionCounts {
    /// All rejected frames.
    pub fn total(&self) -> u64 {
        self.too_many_markers
            + self.non_finite
            + self.absurd_coordinate
            + self.out_of_order
            + self.time_not_increasing
            + self.malformed
            + self.metrics
            + self.invalid_metrics
    }

    fn count(&mut self, r: &Rejection) {
        let slot = match r {
            Rejection::TooManyMarkers { .. } => &mut self.too_many_markers,
            Rejection::NonFinite { .. } => &mut self.non_finite,
            Rejection::AbsurdCoordinate { .. } => &mut self.absurd_coordinate,
            Rejection::OutOfOrder { .. } => &mut self.out_of_order,
            Rejection::TimeNotIncreasing { .. } => &mut self.time_not_increasing,
            Rejection::Malformed { .. } => &mut self.malformed,
            Rejection::Metrics { .. } => &mut self.metrics,
            Rejection::InvalidMetrics { .. } => &mut self.invalid_metrics,
        };
        *slot += 1;
    }
}

/// The perception of one bag: marker frames in, [`BagMetricsMsg`] out.
///
/// Frames must arrive with strictly increasing frame numbers and time stamps; the first
/// accepted frame may have any, and so may the first frame of a restarted source (a lower
/// frame number with a later time stamp). Accepted frames are also kept in a ring
/// ([`crate::SettledFrames`]) from which [`Perception::settled`] answers settled requests.
#[derive(Debug, Clone)]
pub struct Perception {
    bag: BagProfile,
    cfg: MetricsConfig,
    /// Frame number and time stamp of the last accepted frame.
    last_accepted: Option<(u64, u64)>,
    accepted: u64,
    rejected: RejectionCounts,
    recent: SettledFrames,
}

impl Perception {
    /// A perception for `bag` with `cfg`; both are checked here, so that a bad configuration
    /// fails at start-up rather than on every frame.
    pub fn new(bag: BagProfile, cfg: MetricsConfig) -> Result<Self, MetricsError> {
        bag.validate()?;
        cfg.validate()?;
        Ok(Perception {
            bag,
            cfg,
            last_accepted: None,
            accepted: 0,
            rejected: RejectionCounts::default(),
            recent: SettledFrames::new(),
        })
    }

    /// The bag.
    pub fn bag(&self) -> &BagProfile {
        &self.bag
    }

    /// The metrics configuration.
    pub fn config(&self) -> &MetricsConfig {
        &self.cfg
    }

    /// Frames turned into messages so far.
    pub fn accepted(&self) -> u64 {
        self.accepted
    }

    /// Frames rejected so far, per reason.
    pub fn rejected(&self) -> &RejectionCounts {
        &self.rejected
    }

    /// The metrics message of `frame`, or why the frame was rejected (and counted).
    pub fn process(&mut self, frame: &MarkerFrame) -> Result<BagMetricsMsg, Rejection> {
        let result = self.try_process(frame);
        match &result {
            Ok(msg) => {
                self.accepted += 1;
                self.last_accepted = Some((frame.frame_number, frame.t_ns));
                self.recent.push(frame, msg);
            }
            Err(r) => self.rejected.count(r),
        }
        result
    }

    /// The answer to a settled request, from the recent accepted frames (see
    /// [`crate::SettledFrames::answer`]).
    pub fn settled(&self, request: &SettledRequest) -> SettledAnswer {
        self.recent.answer(request, &self.bag, &self.cfg)
    }

    /// Accepted frames held for settled requests.
    pub fn recent_frames(&self) -> &SettledFrames {
        &self.recent
    }

    fn try_process(&self, frame: &MarkerFrame) -> Result<BagMetricsMsg, Rejection> {
        let frame_number = frame.frame_number;
        check_frame(frame)?;
        if let Some((last_accepted, last_t_ns)) = self.last_accepted {
            // A frame number that went back while the time stamp went on is a restarted source
            // numbering from its start again (a killed and restarted mocap process, Motive
            // restarted): its frames are new, not replayed, and are taken from here on. A
            // replayed or reordered frame also goes back in time and is still rejected.
            let restarted = frame_number < last_accepted && frame.t_ns > last_t_ns;
            if frame_number <= last_accepted && !restarted {
                return Err(Rejection::OutOfOrder {
                    frame_number,
                    last_accepted,
                });
            }
            if frame.t_ns <= last_t_ns {
                return Err(Rejection::TimeNotIncreasing {
                    frame_number,
                    t_ns: frame.t_ns,
                    last_t_ns,
                });
            }
        }
        let metrics = compute_metrics(frame.points(), &self.bag, &self.cfg).map_err(|error| {
            Rejection::Metrics {
                frame_number,
                error,
            }
        })?;
        let msg = to_wire(&metrics, frame_number, frame.t_ns);
        msg.validate().map_err(|error| Rejection::InvalidMetrics {
            frame_number,
            error,
        })?;
        Ok(msg)
    }
}

/// The frame checks, with a specific reason for the defects a mocap source can produce; the
/// wire validation catches the rest (version, source, reserved bytes).
fn check_frame(frame: &MarkerFrame) -> Result<(), Rejection> {
    let frame_number = frame.frame_number;
    if frame.count as usize > MAX_MARKERS {
        return Err(Rejection::TooManyMarkers {
            frame_number,
            count: frame.count,
            capacity: MAX_MARKERS,
        });
    }
    for (marker, p) in frame.points().iter().enumerate() {
        for &value in p {
            if !value.is_finite() {
                return Err(Rejection::NonFinite {
                    frame_number,
                    marker,
                    value,
                });
            }
            if value.abs() > MAX_ABS_MARKER_M {
                return Err(Rejection::AbsurdCoordinate {
                    frame_number,
                    marker,
                    value,
                    limit_m: MAX_ABS_MARKER_M,
                });
            }
        }
    }
    frame.validate().map_err(|error| Rejection::Malformed {
        frame_number,
        error,
    })
}
