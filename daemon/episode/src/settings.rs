//! The `[episode]` configuration section: budgets, targets, the refinement step and settling.
//!
//! The defaults are the paper's (§V-A "Bag Opening Evaluation", §VI): open ⇔ area ratio ≥ 0.6
//! and volume ratio ≥ 0.7; round ⇔ |1 − E| ≤ 0.2; 10 flings in dynamic-only, 20 actions in
//! refine-only and in BILBO; a 1 cm refinement step (the authors' `full_bag_pipeline.py`).

use serde::{Deserialize, Serialize};

use crate::error::EpisodeError;

/// The most frames one settled-metrics request may aggregate (perception keeps a ring this long;
/// the same number as `bilbo_shm_types::MAX_SETTLED_FRAMES`, repeated here so this pure crate
/// does not depend on the wire crate).
pub const MAX_SETTLED_FRAMES: u32 = 240;

/// The largest action budget accepted (a guard against a typo such as `200000`).
pub const MAX_ACTIONS: u32 = 1000;

/// The largest refinement step accepted (m): the moves are quasi-static and small; a larger
/// value is almost certainly centimetres written as metres.
pub const MAX_STEP_M: f64 = 0.1;

/// The largest target ratio accepted: the targets are fractions of the demonstration (0.6 =
/// 60 %); a larger value is almost certainly a percentage.
pub const MAX_TARGET_RATIO: f64 = 10.0;

/// The longest settle time accepted (s).
pub const MAX_SETTLE_TIME_S: f64 = 60.0;

/// The longest settled-metrics timeout and marker-frame age accepted (s): longer is a typo
/// (milliseconds written as seconds), and an episode would hang that long on a dead peer.
pub const MAX_WAIT_S: f64 = 600.0;

/// Budgets, targets and the refinement step of an episode.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EpisodeSettings {
    /// Flings allowed in dynamic-only mode (paper: 10).
    pub max_actions_dynamic_only: u32,
    /// Refinement steps allowed in refine-only mode (paper: 20).
    pub max_actions_refine_only: u32,
    /// Actions (flings and refinement steps, reversals included) allowed in BILBO mode
    /// (paper: 20 in all).
    pub max_actions_bilbo: u32,
    /// The bag is open when the area ratio reaches this (paper: 0.6) ...
    pub open_area_ratio: f64,
    /// ... and the volume ratio reaches this (paper: 0.7).
    pub open_volume_ratio: f64,
    /// The opening is round enough when |1 − E| ≤ this (paper: 0.2).
    pub elongation_tolerance: f64,
    /// The refinement step of the gripper distance (m; paper: 0.01).
    pub step_m: f64,
    /// How far (m) the observed gripper distance may lie outside the range and still count as
    /// on its edge, and how much a step may be shortened to end exactly on the edge instead of
    /// being refused. The observed distance comes from FK of the commanded joints (IK accuracy
    /// ~1e-6 m), so this only absorbs rounding and measurement noise; at most half a step.
    pub distance_tolerance_m: f64,
    /// Wait after a motion has ended before measuring (s): the bag swings on.
    pub settle_time_s: f64,
    /// Frames perception aggregates into one settled observation.
    pub settled_frames: u32,
    /// How long a measurement may wait for perception's settled metrics (s) before the episode
    /// is aborted.
    pub settled_timeout_s: f64,
    /// How long the mocap source may send no marker frame while an episode measures (s,
    /// counted at most from the measurement's start): longer, it has gone quiet and the episode
    /// is aborted, with an event naming the source, instead of waiting out
    /// `settled_timeout_s`. The default, 0.5 s, is 60 frame
    /// periods at 120 Hz (the rate BILBO's recordings have): no jitter of a live stream comes
    /// near it, and it is half the default settle time.
    pub max_marker_age_s: f64,
}

impl Default for EpisodeSettings {
    fn default() -> Self {
        EpisodeSettings {
            max_actions_dynamic_only: 10,
            max_actions_refine_only: 20,
            max_actions_bilbo: 20,
            open_area_ratio: 0.6,
            open_volume_ratio: 0.7,
            elongation_tolerance: 0.2,
            step_m: 0.01,
            distance_tolerance_m: 0.001,
            settle_time_s: 1.0,
            settled_frames: 12,
            settled_timeout_s: 10.0,
            max_marker_age_s: 0.5,
        }
    }
}

fn invalid(key: &'static str, value: impl ToString, reason: &'static str) -> EpisodeError {
    EpisodeError::InvalidSetting {
        key,
        value: value.to_string(),
        reason,
    }
}

impl EpisodeSettings {
    /// Checks every key's domain; the error names the key, the value and what is accepted.
    pub fn validate(&self) -> Result<(), EpisodeError> {
        for (key, value) in [
            ("max_actions_dynamic_only", self.max_actions_dynamic_only),
            ("max_actions_refine_only", self.max_actions_refine_only),
            ("max_actions_bilbo", self.max_actions_bilbo),
        ] {
            if !(1..=MAX_ACTIONS).contains(&value) {
                return Err(invalid(key, value, "must be between 1 and 1000 actions"));
            }
        }
        for (key, value) in [
            ("open_area_ratio", self.open_area_ratio),
            ("open_volume_ratio", self.open_volume_ratio),
        ] {
            if !(value.is_finite() && value > 0.0 && value <= MAX_TARGET_RATIO) {
                return Err(invalid(
                    key,
                    value,
                    "must be a ratio to the demonstration in (0, 10] (0.6 means 60 %)",
                ));
            }
        }
        let tol = self.elongation_tolerance;
        if !(tol.is_finite() && tol > 0.0 && tol < 1.0) {
            return Err(invalid(
                "elongation_tolerance",
                tol,
                "must be in (0, 1): E is a positive ratio and 1 is round",
            ));
        }
        if !(self.step_m.is_finite() && self.step_m > 0.0 && self.step_m <= MAX_STEP_M) {
            return Err(invalid(
                "step_m",
                self.step_m,
                "must be in (0, 0.1] metres (a small quasi-static step; 0.01 is 1 cm)",
            ));
        }
        let dt = self.distance_tolerance_m;
        if !(dt.is_finite() && dt >= 0.0 && dt <= 0.5 * self.step_m) {
            return Err(invalid(
                "distance_tolerance_m",
                dt,
                "must be in [0, step_m / 2] metres",
            ));
        }
        let st = self.settle_time_s;
        if !(st.is_finite() && (0.0..=MAX_SETTLE_TIME_S).contains(&st)) {
            return Err(invalid("settle_time_s", st, "must be in [0, 60] seconds"));
        }
        if !(1..=MAX_SETTLED_FRAMES).contains(&self.settled_frames) {
            return Err(invalid(
                "settled_frames",
                self.settled_frames,
                "must be between 1 and 240 frames (perception's ring)",
            ));
        }
        for (key, value) in [
            ("settled_timeout_s", self.settled_timeout_s),
            ("max_marker_age_s", self.max_marker_age_s),
        ] {
            if !(value.is_finite() && value > 0.0 && value <= MAX_WAIT_S) {
                return Err(invalid(key, value, "must be in (0, 600] seconds"));
            }
        }
        Ok(())
    }

    /// [`Self::settled_timeout_s`] in ns.
    pub fn settled_timeout_ns(&self) -> u64 {
        seconds_to_ns(self.settled_timeout_s)
    }

    /// [`Self::max_marker_age_s`] in ns.
    pub fn max_marker_age_ns(&self) -> u64 {
        seconds_to_ns(self.max_marker_age_s)
    }
}

/// A validated duration (finite, ≥ 0, ≤ [`MAX_WAIT_S`]) in ns; anything else saturates.
fn seconds_to_ns(s: f64) -> u64 {
    (s * 1e9) as u64
}
