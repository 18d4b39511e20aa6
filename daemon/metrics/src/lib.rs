//! Bag metrics of the BILBO paper from motion-capture marker clouds.
//!
//! Given one frame of marker positions (OptiTrack metres, Y up) and a [`BagProfile`], computes
//! the bag's volume (3-D convex hull of the filtered markers), the rim's convex-hull area, the
//! alpha-shape area with the exact semantics of the Python `alphashape` 1.3.1 the authors used
//! (enclosed holes filled: the opening of a round rim is such a hole), the directed elongation,
//! the ratios to the demonstration maxima and the "open"/"refine" decisions; plus AutoBag-style
//! comparison fields. `docs/metrics.md` describes the pipeline step by step.
//!
//! Two modes ([`MetricsMode`]): the default, BILBO-compatible, reproduces the authors' pipeline
//! (golden-tested against it to 1e-9), so the paper's thresholds keep their meaning; the robust
//! mode adds a calibrated transform, union-find duplicate merge, outlier removal and a quantile
//! height split, and pairs with [`TemporalAggregator`] for multi-frame input.
//!
//! Pure library: no IPC, no threads, no clock (frame times are parameters).
//!
//! ```
//! use bilbo_metrics::{compute_metrics, BagProfile, MetricsConfig};
//!
//! // A 10 cm rim ring of 16 markers (inside-rim markers 1.5 cm lower) above 6 bottom markers.
//! let mut cloud = Vec::new();
//! for i in 0..16 {
//!     let t = i as f64 * std::f64::consts::TAU / 16.0;
//!     cloud.push([0.1 * t.sin(), 1.0, 0.1 * t.cos()]);
//!     cloud.push([0.09 * (t + 0.2).sin(), 0.985, 0.09 * (t + 0.2).cos()]);
//! }
//! for i in 0..6 {
//!     let t = i as f64 * std::f64::consts::TAU / 6.0;
//!     cloud.push([0.04 * t.sin(), 0.75, 0.04 * t.cos()]);
//! }
//! let bag = BagProfile::builtin("B").expect("built-in bag");
//! let m = compute_metrics(&cloud, bag, &MetricsConfig::default()).expect("valid config");
//! assert!(m.status.is_empty(), "{}", m.status);
//! assert!(m.area_alpha_cm2.unwrap() > 300.0); // the opening counts: ~ the whole 10 cm disc
//! println!("{}", m.volume_l.unwrap());
//! ```

mod aggregate;
mod alpha_shape;
mod bag;
mod box_filter;
mod config;
mod duplicates;
mod elongation;
mod error;
mod hull2d;
mod input;
mod metrics;
mod outliers;
mod rim;
mod status;
mod transform;
mod volume;

#[cfg(test)]
mod golden_negative_control;

pub use aggregate::{
    AggregatedCloud, AggregationConfig, PushOutcome, RestartReason, TemporalAggregator,
};
pub use bag::{BAG_A, BAG_B, BAG_C, BAG_D, BAG_E, BUILTIN_BAGS, BagProfile};
pub use config::{HeightSplit, MetricsConfig, MetricsMode, OutlierFilter, RobustParams};
pub use error::MetricsError;
pub use metrics::{BagMetrics, compute_metrics};
pub use status::StatusFlags;
pub use transform::RigidTransform;
