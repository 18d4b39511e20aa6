//! SVG figures, rendered without fonts or system libraries (plotters' SVG backend writes text as
//! SVG text elements), so they can be produced on a headless robot PC.

pub mod action_metrics;
pub mod decimate;
pub mod joint_limits;

pub use action_metrics::{ActionSeries, MetricPanel, TargetSide, action_metrics_svg};
pub use joint_limits::{Quantity, Series, joint_limits_svg, joint_quantities_svg};
