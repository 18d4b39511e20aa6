//! Temporal aggregation for the robust mode: one steadier cloud from N settled frames.
//!
//! BILBO takes its metrics from a single frame after a fixed settle time, so marker jitter,
//! flicker (a marker missing for a frame) and the bag still swinging all go straight into the
//! numbers. The aggregator keeps a window of recent frames; a frame that does not match the
//! window's oldest frame (the bag moved, or markers appeared/vanished) restarts the window, so a
//! full window means "settled for N frames". The aggregate is the per-marker median over the
//! window, with markers matched by nearest neighbour (unlabelled markers have no identity).
//!
//! Time is a parameter (the frame's mocap time stamp): there is no clock in here.

use std::collections::VecDeque;

use serde::{Deserialize, Serialize};

use crate::MetricsError;

/// Parameters of [`TemporalAggregator`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct AggregationConfig {
    /// Window length N in frames (10–30 at 120 Hz is a third of a second or less of settling).
    pub frames: usize,
    /// Frames older than this (s) relative to the newest leave the window, so a stall in the
    /// stream never mixes old and new states.
    pub max_span_s: f64,
    /// Markers of two frames are matched one-to-one, closest pairs first, within this (m).
    pub match_radius_m: f64,
    /// A marker must be matched in at least this fraction of the window's frames to be kept;
    /// a new frame must match at least this fraction of the oldest frame's markers to continue
    /// the window.
    pub min_presence: f64,
    /// A new frame continues the window only if the median displacement of its matched markers
    /// from the window's oldest frame is at most this (m).
    pub settle_tolerance_m: f64,
}

impl Default for AggregationConfig {
    fn default() -> Self {
        AggregationConfig {
            frames: 15,
            max_span_s: 1.0,
            match_radius_m: 0.01,
            min_presence: 0.6,
            settle_tolerance_m: 0.005,
        }
    }
}

impl AggregationConfig {
    /// Checks every field's domain.
    pub fn validate(&self) -> Result<(), MetricsError> {
        let invalid = |field: &'static str, value: String, reason: &'static str| {
            MetricsError::InvalidConfig {
                field,
                value,
                reason,
            }
        };
        if self.frames == 0 {
            return Err(invalid(
                "robust.aggregation.frames",
                "0".into(),
                "must be ≥ 1",
            ));
        }
        for (field, v) in [
            ("robust.aggregation.max_span_s", self.max_span_s),
            ("robust.aggregation.match_radius_m", self.match_radius_m),
            (
                "robust.aggregation.settle_tolerance_m",
                self.settle_tolerance_m,
            ),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(invalid(field, v.to_string(), "must be finite and > 0"));
            }
        }
        if !(self.min_presence > 0.0 && self.min_presence <= 1.0) {
            return Err(invalid(
                "robust.aggregation.min_presence",
                self.min_presence.to_string(),
                "must be in (0, 1]",
            ));
        }
        Ok(())
    }
}

/// What a pushed frame did to the window.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum PushOutcome {
    /// The window grows; not yet N frames.
    Accumulating {
        /// Frames in the window now.
        frames: usize,
    },
    /// The window holds N mutually consistent frames: [`TemporalAggregator::aggregate`] is ready.
    Ready,
    /// The frame did not match the window, which now holds only this frame.
    Restarted(RestartReason),
}

/// Why the window restarted.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum RestartReason {
    /// Matched markers moved further than `settle_tolerance_m` (median).
    Moved {
        /// Median displacement from the window's oldest frame (m).
        median_displacement_m: f64,
    },
    /// Too few markers matched the window's oldest frame.
    MarkersChanged {
        /// Matched fraction of the larger of the two frames.
        matched_fraction: f64,
    },
}

/// The aggregate of a full window.
#[derive(Debug, Clone, PartialEq)]
pub struct AggregatedCloud {
    /// Per-marker median positions, in the order of the newest frame's markers.
    pub points: Vec<[f64; 3]>,
    /// Frames aggregated.
    pub frames: usize,
    /// Time from the oldest to the newest frame (s).
    pub span_s: f64,
    /// Markers of the newest frame dropped because they were matched in too few frames.
    pub n_unstable_dropped: usize,
}

#[derive(Debug, Clone)]
struct TimedFrame {
    t_s: f64,
    points: Vec<[f64; 3]>,
}

/// Collects settled frames and aggregates them (see the module docs).
#[derive(Debug, Clone)]
pub struct TemporalAggregator {
    config: AggregationConfig,
    window: VecDeque<TimedFrame>,
    last_t_s: Option<f64>,
}

fn dist(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    let d = [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
    (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt()
}

/// One-to-one matching of `a` to `b`: pairs within `radius`, closest first. Returns, per point
/// of `a`, the matched index in `b` and the distance.
fn match_greedy(a: &[[f64; 3]], b: &[[f64; 3]], radius: f64) -> Vec<Option<(usize, f64)>> {
    let mut pairs: Vec<(f64, usize, usize)> = Vec::new();
    for (i, p) in a.iter().enumerate() {
        for (j, q) in b.iter().enumerate() {
            let d = dist(p, q);
            if d <= radius {
                pairs.push((d, i, j));
            }
        }
    }
    pairs.sort_unstable_by(|x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)).then(x.2.cmp(&y.2)));
    let mut of_a = vec![None; a.len()];
    let mut b_used = vec![false; b.len()];
    for (d, i, j) in pairs {
        if of_a[i].is_none() && !b_used[j] {
            of_a[i] = Some((j, d));
            b_used[j] = true;
        }
    }
    of_a
}

fn median_in_place(values: &mut [f64]) -> f64 {
    values.sort_unstable_by(f64::total_cmp);
    let n = values.len();
    if n % 2 == 1 {
        values[n / 2]
    } else {
        (values[n / 2 - 1] + values[n / 2]) / 2.0
    }
}

impl TemporalAggregator {
    /// An empty aggregator.
    pub fn new(config: AggregationConfig) -> Result<Self, MetricsError> {
        config.validate()?;
        Ok(TemporalAggregator {
            config,
            window: VecDeque::with_capacity(config.frames + 1),
            last_t_s: None,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &AggregationConfig {
        &self.config
    }

    /// Frames currently in the window.
    pub fn len(&self) -> usize {
        self.window.len()
    }

    /// Whether the window is empty.
    pub fn is_empty(&self) -> bool {
        self.window.is_empty()
    }

    /// Whether the window holds N consistent frames.
    pub fn is_ready(&self) -> bool {
        self.window.len() == self.config.frames
    }

    /// Empties the window (e.g. when the robot starts moving the bag). Time monotonicity is still
    /// enforced against the last frame seen.
    pub fn clear(&mut self) {
        self.window.clear();
    }

    /// Adds a frame with mocap time stamp `t_s` (seconds, strictly increasing). Points with a
    /// non-finite coordinate are ignored (the metrics pipeline flags them on single frames).
    pub fn push(&mut self, t_s: f64, points: &[[f64; 3]]) -> Result<PushOutcome, MetricsError> {
        if !t_s.is_finite() {
            return Err(MetricsError::InvalidFrameTime {
                t_s,
                previous_s: self.last_t_s,
                reason: "not finite",
            });
        }
        if let Some(prev) = self.last_t_s
            && t_s <= prev
        {
            return Err(MetricsError::InvalidFrameTime {
                t_s,
                previous_s: Some(prev),
                reason: "frame times must strictly increase",
            });
        }
        self.last_t_s = Some(t_s);
        let frame = TimedFrame {
            t_s,
            points: points
                .iter()
                .filter(|p| p.iter().all(|c| c.is_finite()))
                .copied()
                .collect(),
        };

        while self
            .window
            .front()
            .is_some_and(|f| t_s - f.t_s > self.config.max_span_s)
        {
            self.window.pop_front();
        }

        let mut restart = None;
        if let Some(oldest) = self.window.front() {
            restart = self.inconsistency(oldest, &frame);
        }
        if restart.is_some() {
            self.window.clear();
        }
        self.window.push_back(frame);
        while self.window.len() > self.config.frames {
            self.window.pop_front();
        }
        Ok(match restart {
            Some(reason) => PushOutcome::Restarted(reason),
            None if self.is_ready() => PushOutcome::Ready,
            None => PushOutcome::Accumulating {
                frames: self.window.len(),
            },
        })
    }

    fn inconsistency(&self, oldest: &TimedFrame, new: &TimedFrame) -> Option<RestartReason> {
        let larger = oldest.points.len().max(new.points.len());
        if larger == 0 {
            return None;
        }
        let matches = match_greedy(&new.points, &oldest.points, self.config.match_radius_m);
        let mut d: Vec<f64> = matches.iter().flatten().map(|(_, d)| *d).collect();
        let matched_fraction = d.len() as f64 / larger as f64;
        if matched_fraction < self.config.min_presence {
            return Some(RestartReason::MarkersChanged { matched_fraction });
        }
        let median_displacement_m = median_in_place(&mut d);
        (median_displacement_m > self.config.settle_tolerance_m).then_some(RestartReason::Moved {
            median_displacement_m,
        })
    }

    /// The per-marker median over a full window, or `None` before the window is full.
    pub fn aggregate(&self) -> Option<AggregatedCloud> {
        if !self.is_ready() {
            return None;
        }
        let newest = self.window.back()?;
        let oldest = self.window.front()?;
        let n = newest.points.len();
        let mut samples: Vec<Vec<[f64; 3]>> = newest.points.iter().map(|p| vec![*p]).collect();
        for frame in self.window.iter().take(self.window.len() - 1) {
            let m = match_greedy(&newest.points, &frame.points, self.config.match_radius_m);
            for (i, hit) in m.iter().enumerate() {
                if let Some((j, _)) = hit {
                    samples[i].push(frame.points[*j]);
                }
            }
        }
        let needed = (self.config.min_presence * self.window.len() as f64).ceil() as usize;
        let mut points = Vec::with_capacity(n);
        let mut column = Vec::with_capacity(self.window.len());
        for s in samples.iter().filter(|s| s.len() >= needed) {
            let mut p = [0.0; 3];
            for (k, pk) in p.iter_mut().enumerate() {
                column.clear();
                column.extend(s.iter().map(|q| q[k]));
                *pk = median_in_place(&mut column);
            }
            points.push(p);
        }
        Some(AggregatedCloud {
            n_unstable_dropped: n - points.len(),
            points,
            frames: self.window.len(),
            span_s: newest.t_s - oldest.t_s,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ring(offset: f64, jitter: f64, k: usize) -> Vec<[f64; 3]> {
        (0..12)
            .map(|i| {
                let t = i as f64 * core::f64::consts::TAU / 12.0;
                // A deterministic, frame-dependent jitter in [-jitter, jitter].
                let j = jitter * (((i * 7 + k * 13) % 11) as f64 / 5.0 - 1.0);
                [0.1 * t.cos() + offset + j, 0.9 - j, 0.1 * t.sin()]
            })
            .collect()
    }

    fn config(frames: usize) -> AggregationConfig {
        AggregationConfig {
            frames,
            ..AggregationConfig::default()
        }
    }

    #[test]
    fn settled_frames_fill_the_window_and_the_median_removes_jitter() {
        let mut agg = TemporalAggregator::new(config(5)).unwrap();
        for k in 0..4 {
            let out = agg.push(k as f64 / 120.0, &ring(0.0, 0.0005, k)).unwrap();
            assert_eq!(out, PushOutcome::Accumulating { frames: k + 1 });
            assert!(agg.aggregate().is_none());
        }
        assert_eq!(
            agg.push(4.0 / 120.0, &ring(0.0, 0.0005, 4)).unwrap(),
            PushOutcome::Ready
        );
        let cloud = agg.aggregate().unwrap();
        assert_eq!(cloud.points.len(), 12);
        assert_eq!(cloud.frames, 5);
        let truth = ring(0.0, 0.0, 0);
        let worst = cloud
            .points
            .iter()
            .zip(&truth)
            .map(|(a, b)| dist(a, b))
            .fold(0.0, f64::max);
        let single = ring(0.0, 0.0005, 4)
            .iter()
            .zip(&truth)
            .map(|(a, b)| dist(a, b))
            .fold(0.0, f64::max);
        assert!(worst < single, "median {worst} vs single frame {single}");
    }

    #[test]
    fn motion_and_marker_loss_restart_the_window() {
        let mut agg = TemporalAggregator::new(config(3)).unwrap();
        agg.push(0.0, &ring(0.0, 0.0, 0)).unwrap();
        agg.push(0.01, &ring(0.0, 0.0, 0)).unwrap();
        let moved = agg.push(0.02, &ring(0.008, 0.0, 0)).unwrap();
        assert!(
            matches!(moved, PushOutcome::Restarted(RestartReason::Moved { .. })),
            "{moved:?}"
        );
        assert_eq!(agg.len(), 1);
        let lost = agg.push(0.03, &ring(0.008, 0.0, 0)[..4]).unwrap();
        assert!(matches!(
            lost,
            PushOutcome::Restarted(RestartReason::MarkersChanged { .. })
        ));
    }

    #[test]
    fn flickering_markers_need_presence() {
        let mut agg = TemporalAggregator::new(config(5)).unwrap();
        for k in 0..5 {
            let mut f = ring(0.0, 0.0, 0);
            if k < 4 {
                f.pop(); // the last marker appears only in the newest frame
            }
            agg.push(k as f64, &f).unwrap_or_else(|e| panic!("{e}"));
        }
        // max_span 1 s: the frames 1 s apart only stay within the window one at a time.
        assert_eq!(agg.len(), 2);
        let mut agg = TemporalAggregator::new(config(5)).unwrap();
        for k in 0..5 {
            let mut f = ring(0.0, 0.0, 0);
            if k < 4 {
                f.pop();
            }
            agg.push(k as f64 * 0.01, &f).unwrap();
        }
        let cloud = agg.aggregate().unwrap();
        assert_eq!(cloud.points.len(), 11);
        assert_eq!(cloud.n_unstable_dropped, 1);
    }

    #[test]
    fn time_must_be_finite_and_increasing() {
        let mut agg = TemporalAggregator::new(config(3)).unwrap();
        agg.push(1.0, &[]).unwrap();
        assert!(agg.push(1.0, &[]).is_err());
        assert!(agg.push(0.5, &[]).is_err());
        assert!(agg.push(f64::NAN, &[]).is_err());
        assert!(TemporalAggregator::new(config(0)).is_err());
    }
}
