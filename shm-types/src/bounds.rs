//! Plausibility ranges for numbers on the wire.
//!
//! These are *not* the robots' limits: the safety gate is the FCI-exact verifier in
//! `bilbo-trajectory`, run with the configured envelope. These ranges only separate "a number a
//! correct peer could have sent" from garbage (uninitialised memory, a unit mix-up, 1e300), so that
//! nothing downstream ever computes with such a value. Each bound is a few times the largest
//! value any supported arm (FER, FR3) can reach (`docs/fci.md`), so no legitimate message is
//! ever rejected by them.

use core::f64::consts::PI;

/// |q| bound (rad). Every Franka joint range lies inside ±2.9 rad (J4 reaches −3.07); 2π is
/// one full turn, which no revolute joint of either arm can exceed.
pub const MAX_ABS_Q: f64 = 2.0 * PI;
/// |dq| bound (rad/s): about 4× the fastest Franka joint (2.61 rad/s).
pub const MAX_ABS_DQ: f64 = 10.0;
/// |ddq| bound (rad/s²): 5× the largest Franka acceleration limit (20 rad/s²).
pub const MAX_ABS_DDQ: f64 = 100.0;
/// |coordinate| bound for a motion-capture marker (m): no capture volume is larger.
pub const MAX_ABS_MARKER_M: f64 = 100.0;
/// |step| bound for one quasi-static refinement step (m of gripper distance). The paper's steps
/// are centimetres; a tenth of a metre is already far outside "quasi-static refinement".
pub const MAX_ABS_REFINEMENT_STEP_M: f64 = 0.1;
/// Bound for a bag volume (L) and rim areas (cm², 10 m²): no bag a Franka pair can hold comes near.
pub const MAX_BAG_VOLUME_L: f64 = 1.0e4;
/// Bound for rim areas (cm²).
pub const MAX_BAG_AREA_CM2: f64 = 1.0e5;
/// Bound for dimensionless metric values (elongation, ratios) and |alpha| (1/m).
pub const MAX_METRIC_RATIO: f64 = 1.0e6;
