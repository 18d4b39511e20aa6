//! Where the demonstration comes from, and its conversion into both arms' joint-space
//! demonstrations (the planner's input).
//!
//! Two sources: a Motive CSV recording of the two hands (`--demo FILE.csv`, the paper's kind of
//! demonstration), or — by default, so a stack runs on a fresh machine — the embedded synthetic
//! fling of `bilbo-demonstration`, shaped like the BILBO take. Both go through the same
//! pipeline (clean the hand path, path IK per arm inside its planner envelope), which is
//! `bilbo-planner`'s.

use std::path::PathBuf;
use std::time::Instant;

use bilbo_config::BilboConfig;
use bilbo_demonstration::synthetic::{SyntheticFling, synthetic_fling};
use bilbo_motion_planning::PlanError;
use bilbo_motion_planning::from_recording::{
    JointDemos, joint_demos_from_motive, joint_demos_from_recording,
};

/// The demonstration the planner learns from.
#[derive(Debug, Clone, PartialEq)]
pub enum DemoSource {
    /// The embedded synthetic fling with its default parameters.
    Synthetic,
    /// A Motive CSV recording with the configured rigid-body names
    /// (`demonstration.left_body`, `demonstration.right_body`).
    Motive(PathBuf),
}

impl std::fmt::Display for DemoSource {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            DemoSource::Synthetic => f.write_str("the embedded synthetic fling"),
            DemoSource::Motive(path) => write!(f, "the Motive recording {}", path.display()),
        }
    }
}

/// Reads (or generates) the demonstration and converts it into both arms' joint demos.
/// `started` is when the caller began (the summary's `elapsed_ms` is measured from it; the
/// library has no clock of its own).
///
/// # Errors
/// The recording cannot be read or processed, or an arm's path IK fails ([`PlanError`] names
/// the file, the sample and the arm).
pub fn load_demonstration(
    source: &DemoSource,
    config: &BilboConfig,
    started: Instant,
) -> Result<JointDemos, PlanError> {
    match source {
        DemoSource::Synthetic => {
            let recording = synthetic_fling(&SyntheticFling::default())?;
            joint_demos_from_recording(&recording, config, started)
        }
        DemoSource::Motive(path) => joint_demos_from_motive(path, config).map(|mut demos| {
            demos.summary.elapsed_ms = started.elapsed().as_secs_f64() * 1e3;
            demos
        }),
    }
}
