//! From a human two-hand demonstration to a cleaned bimanual hand path (the paper's "Learning a
//! Dynamic Motion from Human Demonstration"): each step a pure function in its own module, and a
//! [`Pipeline`] that runs them in order from a [`PipelineConfig`].
//!
//! * [`frames`]: mocap → world (Y-up → Z-up by one rigid transform, placement) → each arm's base.
//! * [`hand_distance`]: hand distance as a fraction of its maximum; gripper distance for a bag.
//! * [`rotation_filter`]: main rotation axis by PCA of the angular velocity; keep the twist.
//! * [`smoothing`]: MATLAB `smoothdata` Gaussian (σ = window/5), the authors' 35 samples.
//! * [`mod@resample`]: natural cubic spline to 1 kHz (quaternion components, renormalised).
//! * [`reach`]: amplitude scaling about each start into the Franka reach sphere.
//! * [`synthetic`]: a deterministic synthetic two-hand fling shaped like the real take.
//!
//! Pure library: no threads, no clocks, no IPC; time enters only as sample rates.

mod error;
pub mod frames;
pub mod hand_distance;
mod pipeline;
pub mod reach;
pub mod resample;
pub mod rotation_filter;
pub mod smoothing;
pub mod spline;
pub mod synthetic;
mod transform;

pub use error::{DemonstrationError, Hand};
pub use frames::{FrameConfig, Frames, Placement, to_robot_frames, to_world};
pub use hand_distance::{
    DEFAULT_GRIPPER_CLEARANCE_M, DistanceMeasure, gripper_distance_for_bag, hand_distance_fraction,
};
pub use pipeline::{
    BimanualHandPath, Pipeline, PipelineConfig, ProcessingReport, ReachConfig, ResamplingConfig,
    RotationFilterConfig, SmoothingConfig,
};
pub use reach::{
    FRANKA_MAX_REACH_M, FRANKA_SHOULDER_HEIGHT_M, ReachSphere, Scaled, scale_to_reach,
};
pub use resample::{resample, resample_scalar, resampled_len};
pub use rotation_filter::{MainAxis, keep_rotation_about_axis, main_rotation_axis};
pub use smoothing::{AUTHORS_WINDOW_SAMPLES, gaussian_smooth, gaussian_smooth_scalar};
pub use spline::NaturalCubicSpline;
pub use synthetic::{SyntheticFling, synthetic_fling};
pub use transform::{AxisAngle, RigidTransform};
