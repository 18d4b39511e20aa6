//! The whole processing, in order, each step switchable in the configuration:
//!
//! 1. [`to_world`]: mocap → world, placement, rotations since the start (always).
//! 2. Rotation filter ([`main_rotation_axis`], [`keep_rotation_about_axis`]), per hand.
//! 3. Gaussian smoothing ([`gaussian_smooth`], the authors' 35-sample window at 120 Hz; the same
//!    duration at other rates).
//! 4. Resampling to the controller's rate ([`resample`], 1 kHz).
//! 5. Hand distance fraction ([`hand_distance_fraction`]) from the resampled world positions:
//!    the human's hand distance, before any robot-specific scaling.
//! 6. Reach scaling ([`scale_to_reach`]) on the 1 kHz samples, so the check sees every sample
//!    that will be commanded. Scaling about each start commutes with steps 3 and 4 (both are
//!    linear, keep constants, and keep the first sample), so doing it last changes nothing else.
//! 7. [`to_robot_frames`]: each gripper's pose in its own base frame (always).

use crate::error::{DemonstrationError, Hand};
use crate::frames::{FrameConfig, Frames, to_robot_frames, to_world};
use crate::hand_distance::{DistanceMeasure, gripper_distance_for_bag, hand_distance_fraction};
use crate::reach::{FRANKA_MAX_REACH_M, FRANKA_SHOULDER_HEIGHT_M, ReachSphere, scale_to_reach};
use crate::resample::resample;
use crate::rotation_filter::{
    MainAxis, keep_rotation_about_axis, main_rotation_axis, removed_rotation_peak,
};
use crate::smoothing::{AUTHORS_WINDOW_SAMPLES, gaussian_smooth};
use bilbo_mocap::{Pose, RigidBodyRecording};
use nalgebra::{Isometry3, Point3};
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RotationFilterConfig {
    pub enabled: bool,
}

impl Default for RotationFilterConfig {
    fn default() -> Self {
        RotationFilterConfig { enabled: true }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SmoothingConfig {
    pub enabled: bool,
    /// MATLAB `smoothdata` Gaussian window (odd), in samples at `reference_rate_hz`.
    pub window_samples: usize,
    /// The rate the window is given at. A recording at another rate gets the window of the
    /// same duration (rounded to the nearest odd sample count), so that the same motion
    /// exported at 240 Hz is smoothed like the 120 Hz export, not half as much.
    pub reference_rate_hz: f64,
}

impl SmoothingConfig {
    /// The window (odd, in samples) for a recording at `rate_hz`.
    pub fn window_at(&self, rate_hz: f64) -> usize {
        let scaled = (self.window_samples as f64 * rate_hz / self.reference_rate_hz).round();
        let w = (scaled as usize).max(1);
        if w.is_multiple_of(2) { w + 1 } else { w }
    }
}

impl Default for SmoothingConfig {
    fn default() -> Self {
        SmoothingConfig {
            enabled: true,
            window_samples: AUTHORS_WINDOW_SAMPLES,
            reference_rate_hz: 120.0,
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ResamplingConfig {
    pub enabled: bool,
    pub rate_hz: f64,
}

impl Default for ResamplingConfig {
    fn default() -> Self {
        ResamplingConfig {
            enabled: true,
            rate_hz: 1000.0,
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ReachConfig {
    pub enabled: bool,
    pub shoulder_height_m: f64,
    pub max_reach_m: f64,
}

impl Default for ReachConfig {
    fn default() -> Self {
        ReachConfig {
            enabled: true,
            shoulder_height_m: FRANKA_SHOULDER_HEIGHT_M,
            max_reach_m: FRANKA_MAX_REACH_M,
        }
    }
}

/// Everything the pipeline does, as read from the `[demonstration]` part of a config file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PipelineConfig {
    /// Rigid-body names of the hands in the recording.
    pub left_body: String,
    pub right_body: String,
    pub frames: FrameConfig,
    pub hand_distance: DistanceMeasure,
    pub rotation_filter: RotationFilterConfig,
    pub smoothing: SmoothingConfig,
    pub resampling: ResamplingConfig,
    pub reach: ReachConfig,
}

impl Default for PipelineConfig {
    fn default() -> Self {
        PipelineConfig {
            left_body: "left_hand".into(),
            right_body: "right_hand".into(),
            frames: FrameConfig::default(),
            hand_distance: DistanceMeasure::Euclidean {},
            rotation_filter: RotationFilterConfig::default(),
            smoothing: SmoothingConfig::default(),
            resampling: ResamplingConfig::default(),
            reach: ReachConfig::default(),
        }
    }
}

/// What the pipeline found and did, for the operator and the logs.
#[derive(Debug, Clone, PartialEq)]
pub struct ProcessingReport {
    pub input_samples: usize,
    pub input_rate_hz: f64,
    /// Main rotation axes in the world frame (`None` when the filter is off).
    pub left_axis: Option<MainAxis>,
    pub right_axis: Option<MainAxis>,
    /// Largest rotation removed by the filter (rad), per hand.
    pub removed_rotation_peak_rad: [f64; 2],
    /// The amplitude factor applied (1 when in reach or when the step is off).
    pub reach_scale_factor: f64,
    /// Largest hand distance (m) before scaling: what fraction 1 means.
    pub max_hand_distance_m: f64,
    /// Largest distance of each hand from its arm's shoulder after scaling (m).
    pub max_shoulder_distance_m: [f64; 2],
}

/// The cleaned bimanual hand path: each gripper's pose in its own arm's base frame.
#[derive(Debug, Clone, PartialEq)]
pub struct BimanualHandPath {
    pub rate_hz: f64,
    pub left: Vec<Isometry3<f64>>,
    pub right: Vec<Isometry3<f64>>,
    /// Hand distance / its maximum, per sample.
    pub hand_distance_fraction: Vec<f64>,
    pub report: ProcessingReport,
}

impl BimanualHandPath {
    /// The gripper distance per sample for a bag of this width (see [`gripper_distance_for_bag`]).
    pub fn gripper_distance_for_bag(
        &self,
        bag_width_m: f64,
        clearance_m: f64,
    ) -> Result<Vec<f64>, DemonstrationError> {
        gripper_distance_for_bag(&self.hand_distance_fraction, bag_width_m, clearance_m)
    }
}

/// A checked configuration, ready to run on recordings.
#[derive(Debug, Clone)]
pub struct Pipeline {
    config: PipelineConfig,
    frames: Frames,
}

impl Pipeline {
    pub fn new(config: PipelineConfig) -> Result<Pipeline, DemonstrationError> {
        let frames = config.frames.resolve()?;
        let bad = |field: &'static str, reason: String| {
            Err(DemonstrationError::InvalidConfig { field, reason })
        };
        if config.smoothing.enabled && config.smoothing.window_samples.is_multiple_of(2) {
            return bad(
                "smoothing.window_samples",
                format!(
                    "{} must be odd and positive",
                    config.smoothing.window_samples
                ),
            );
        }
        if config.smoothing.enabled
            && !(config.smoothing.reference_rate_hz.is_finite()
                && config.smoothing.reference_rate_hz > 0.0)
        {
            return bad(
                "smoothing.reference_rate_hz",
                format!(
                    "{} is not a positive rate",
                    config.smoothing.reference_rate_hz
                ),
            );
        }
        if config.resampling.enabled
            && !(config.resampling.rate_hz.is_finite() && config.resampling.rate_hz > 0.0)
        {
            return bad(
                "resampling.rate_hz",
                format!("{} is not a positive rate", config.resampling.rate_hz),
            );
        }
        if config.reach.enabled {
            let r = &config.reach;
            if !(r.max_reach_m.is_finite() && r.max_reach_m > 0.0) {
                return bad(
                    "reach.max_reach_m",
                    format!("{} is not a positive length", r.max_reach_m),
                );
            }
            if !r.shoulder_height_m.is_finite() {
                return bad(
                    "reach.shoulder_height_m",
                    format!("{} is not finite", r.shoulder_height_m),
                );
            }
        }
        if config.left_body == config.right_body {
            return bad(
                "left_body",
                format!("both hands are {:?}", config.left_body),
            );
        }
        Ok(Pipeline { config, frames })
    }

    pub fn config(&self) -> &PipelineConfig {
        &self.config
    }

    fn hand_poses(
        &self,
        recording: &RigidBodyRecording,
        name: &str,
    ) -> Result<Vec<Pose>, DemonstrationError> {
        let track = recording
            .body(name)
            .ok_or_else(|| DemonstrationError::MissingBody {
                name: name.to_string(),
                available: recording.bodies.iter().map(|b| b.name.clone()).collect(),
            })?;
        track
            .complete_poses()
            .map_err(|index| DemonstrationError::IncompleteTrack {
                name: name.to_string(),
                index,
            })
    }

    /// Runs every enabled step on a recording.
    pub fn run(
        &self,
        recording: &RigidBodyRecording,
    ) -> Result<BimanualHandPath, DemonstrationError> {
        recording
            .validate()
            .map_err(|reason| DemonstrationError::InvalidRecording { reason })?;
        let cfg = &self.config;
        let left = self.hand_poses(recording, &cfg.left_body)?;
        let right = self.hand_poses(recording, &cfg.right_body)?;
        const MIN_SAMPLES: usize = 3;
        if left.len() < MIN_SAMPLES {
            return Err(DemonstrationError::TooFewSamples {
                step: "pipeline",
                found: left.len(),
                needed: MIN_SAMPLES,
            });
        }
        let rate_in = recording.rate_hz;

        // 1. World frame, rotations since the start.
        let (mut left, mut right) = to_world(&left, &right, &self.frames)?;

        // 2. Rotation filter.
        let mut axes = [None, None];
        let mut removed = [0.0, 0.0];
        if cfg.rotation_filter.enabled {
            for (i, (hand, poses)) in [(Hand::Left, &mut left), (Hand::Right, &mut right)]
                .into_iter()
                .enumerate()
            {
                let axis = main_rotation_axis(poses, rate_in, hand)?;
                let kept = keep_rotation_about_axis(poses, &axis.axis, hand)?;
                removed[i] = removed_rotation_peak(poses, &kept);
                *poses = kept;
                axes[i] = Some(axis);
            }
        }

        // 3. Smoothing.
        if cfg.smoothing.enabled {
            let window = cfg.smoothing.window_at(rate_in);
            left = gaussian_smooth(&left, window)?;
            right = gaussian_smooth(&right, window)?;
        }

        // 4. Resampling.
        let rate_out = if cfg.resampling.enabled {
            left = resample(&left, rate_in, cfg.resampling.rate_hz)?;
            right = resample(&right, rate_in, cfg.resampling.rate_hz)?;
            cfg.resampling.rate_hz
        } else {
            rate_in
        };

        // 5. Hand distance fraction.
        let lp: Vec<_> = left.iter().map(|p| p.translation.vector).collect();
        let rp: Vec<_> = right.iter().map(|p| p.translation.vector).collect();
        let fraction = hand_distance_fraction(&lp, &rp, cfg.hand_distance)?;
        let max_hand_distance_m = lp
            .iter()
            .zip(&rp)
            .map(|(l, r)| (l - r).norm())
            .fold(0.0, f64::max);

        // 6. Reach.
        let shoulder = |world_from_base: &Isometry3<f64>| {
            world_from_base * Point3::new(0.0, 0.0, cfg.reach.shoulder_height_m)
        };
        let left_shoulder = shoulder(&self.frames.world_from_left_base);
        let right_shoulder = shoulder(&self.frames.world_from_right_base);
        let mut factor = 1.0;
        if cfg.reach.enabled {
            let sphere = |center| ReachSphere {
                center,
                radius: cfg.reach.max_reach_m,
            };
            let scaled = scale_to_reach(
                &left,
                &right,
                &sphere(left_shoulder),
                &sphere(right_shoulder),
            )?;
            left = scaled.left;
            right = scaled.right;
            factor = scaled.factor;
        }
        let farthest = |poses: &[Pose], s: &Point3<f64>| {
            poses
                .iter()
                .map(|p| (p.translation.vector - s.coords).norm())
                .fold(0.0, f64::max)
        };
        let max_shoulder_distance_m = [
            farthest(&left, &left_shoulder),
            farthest(&right, &right_shoulder),
        ];

        // 7. Base frames.
        let (left, right) = to_robot_frames(&left, &right, &self.frames);
        Ok(BimanualHandPath {
            rate_hz: rate_out,
            left,
            right,
            hand_distance_fraction: fraction,
            report: ProcessingReport {
                input_samples: recording.frame_count(),
                input_rate_hz: rate_in,
                left_axis: axes[0],
                right_axis: axes[1],
                removed_rotation_peak_rad: removed,
                reach_scale_factor: factor,
                max_hand_distance_m,
                max_shoulder_distance_m,
            },
        })
    }
}
