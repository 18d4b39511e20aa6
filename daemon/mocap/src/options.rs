//! What a reader is asked for: which rigid bodies or markers, the gap rule, and the sanity
//! bounds that catch mislabelled files.

use crate::gaps::GapRule;

/// Default bound on |coordinate| (m): a capture volume is a room, so a larger value means the
/// file's declared unit is wrong (millimetres labelled as metres gives thousands of "metres").
pub const DEFAULT_MAX_ABS_POSITION_M: f64 = 50.0;

/// Default accepted deviation of a quaternion's norm from 1. Motive prints 6 decimals, so a
/// real export is within ~1e-5; anything further off is not a rotation.
pub const DEFAULT_QUATERNION_NORM_TOLERANCE: f64 = 1e-3;

/// Options for reading rigid bodies (Motive CSV or C3D axis points).
#[derive(Debug, Clone, PartialEq)]
pub struct RigidBodyOptions {
    /// The rigid bodies to read, by name, in the order the recording will hold them.
    pub body_names: Vec<String>,
    pub gap_rule: GapRule,
    /// Fewer usable frames than this (after trimming) is an error.
    pub min_frames: usize,
    pub max_abs_position_m: f64,
    pub quaternion_norm_tolerance: f64,
}

impl RigidBodyOptions {
    /// Options for the named bodies, with the default gap rule and bounds, at least 2 frames.
    pub fn bodies<S: Into<String>>(names: impl IntoIterator<Item = S>) -> Self {
        RigidBodyOptions {
            body_names: names.into_iter().map(Into::into).collect(),
            gap_rule: GapRule::default(),
            min_frames: 2,
            max_abs_position_m: DEFAULT_MAX_ABS_POSITION_M,
            quaternion_norm_tolerance: DEFAULT_QUATERNION_NORM_TOLERANCE,
        }
    }

    /// The BILBO demonstration's bodies: `left_hand` and `right_hand`.
    pub fn two_hands() -> Self {
        RigidBodyOptions::bodies(["left_hand", "right_hand"])
    }
}

/// Options for reading marker clouds.
#[derive(Debug, Clone, PartialEq)]
pub struct MarkerOptions {
    /// Keep Motive's unlabelled markers ("Unlabeled `<id>`"): the bag metrics use every marker.
    pub include_unlabeled: bool,
    /// Also keep Motive's "Rigid Body Marker" columns. They are the *expected* marker positions
    /// of a rigid-body asset, not measurements, so they are off by default.
    pub include_rigid_body_markers: bool,
    pub max_abs_position_m: f64,
}

impl Default for MarkerOptions {
    fn default() -> Self {
        MarkerOptions {
            include_unlabeled: true,
            include_rigid_body_markers: false,
            max_abs_position_m: DEFAULT_MAX_ABS_POSITION_M,
        }
    }
}
