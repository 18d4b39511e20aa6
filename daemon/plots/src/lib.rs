//! SVG figures, rendered without fonts or system libraries (plotters' SVG backend writes text as
//! SVG text elements), so they can be produced on a headless robot PC.

pub mod decimate;
pub mod joint_limits;

pub use joint_limits::{Series, joint_limits_svg};
