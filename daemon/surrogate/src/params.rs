//! The parameters of one surrogate bag, their defaults for the paper's bags A–E, and their checks.
//!
//! None of these numbers is measured on a real bag. The widths are the paper's (the metrics'
//! bag profiles); the rest are chosen so that the surrogate's responses have the right direction
//! and the paper's qualitative outcome (see [`default_params`] and the crate documentation,
//! "Calibration").

use serde::{Deserialize, Serialize};

use crate::error::SurrogateError;
use crate::rim::max_semi_axis;

/// How hard a bag's state is to change: the intensity `S` at which a fling takes a state about
/// 63 % of the way (`1 − e⁻¹`) to its target. Stiffer bags have larger scales.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Stiffness {
    /// `s_c`: un-crumpling the bottom (`c ← c·exp(−S/s_c)`).
    pub crumple: f64,
    /// `s_o`: opening the rim (`o ← o + (1 − o)(1 − exp(−S(1 − c)/s_o))`).
    pub open: f64,
    /// `s_e`: extending the body (`e ← e + (1 − e)(1 − exp(−S/s_e))`).
    pub extend: f64,
}

/// From a motion's peaks to its intensity `S = (v_pk/v_ref)² · min(1, a_pk/a_ref) · LN(σ)`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct IntensityParams {
    /// `v_ref` (m/s): the rim's peak speed that gives `S = 1` (drag grows with speed²).
    pub reference_speed_m_s: f64,
    /// `a_ref` (m/s²): below this peak acceleration the fling loses intensity in proportion.
    pub reference_acceleration_m_s2: f64,
    /// σ of the seeded log-normal factor (median 1) on each fling's intensity.
    pub log_sigma: f64,
}

/// How the bag tells motions apart from rest, and flings from quasi-static moves, in the
/// grippers' executed positions.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MotionDetection {
    /// A motion starts when the rim's speed (the grippers' midpoint) reaches this (m/s).
    pub start_speed_m_s: f64,
    /// ... and ends when it has stayed below this (m/s) ...
    pub stop_speed_m_s: f64,
    /// ... for this long (s); the fling's effect is applied then ("after the motion settles").
    pub settle_s: f64,
    /// A motion whose peak rim speed stays below this (m/s) is quasi-static: only the gripper
    /// distance changes (refinement moves, slow approaches). Faster ones are flings.
    pub fling_min_speed_m_s: f64,
    /// Samples closer in time than this (s) are not differentiated (no 0/0 speeds); the
    /// reference sample is kept until the gap is reached.
    pub min_sample_gap_s: f64,
    /// Samples further apart than this (s) are not differentiated either (a gap in the arm
    /// state is not a motion); differentiation restarts after it.
    pub max_sample_gap_s: f64,
}

/// The markers on the bag and what the mocap system makes of them.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MarkerParams {
    /// Markers on the rim.
    pub rim: usize,
    /// Markers just inside the rim (they break the rim's co-circularity for the alpha shape).
    pub inside_rim: usize,
    /// Markers on the bottom (they give the volume its depth).
    pub bottom: usize,
    /// Inside-rim markers sit this far (m) inwards of the rim, each at a fixed draw in the range.
    pub inside_inset_m: [f64; 2],
    /// ... and this far (m) below it.
    pub inside_drop_m: [f64; 2],
    /// Each rim marker's angle is jittered by up to this fraction of the even spacing.
    pub angle_jitter: f64,
    /// The bottom's ellipse as a fraction of the rim's (before crumpling pulls it in).
    pub bottom_scale: f64,
    /// Standard deviation of the Gaussian noise on each coordinate (m).
    pub noise_m: f64,
    /// Probability that a marker is missing from a frame.
    pub occlusion: f64,
    /// Extra probability that an inside-rim marker is missing, times (1 − openness): a shut rim
    /// hides them.
    pub inside_occlusion_when_shut: f64,
    /// Probability that a frame carries one outlier: a reflection 1.5–2.5 bag widths beyond the
    /// bag (horizontally), which the median box filter removes.
    pub outlier: f64,
}

/// Seeded variation of the initial state: each of crumple, openness and extension moves by a
/// uniform draw in ±this, then is clamped to [0, 1].
pub const DEFAULT_INITIAL_JITTER: f64 = 0.05;

/// One bag's surrogate parameters (config: one table per bag profile).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SurrogateParams {
    /// The bag profile's name ("A".."E" or a user bag).
    pub bag: String,
    /// Flat width `w` (m); the rim's perimeter is `P = 2w`.
    pub width_m: f64,
    /// Depth `h` (m): how far the bottom hangs below the rim when extended and uncrumpled.
    pub depth_m: f64,
    /// `s_c`, `s_o`, `s_e`.
    pub stiffness: Stiffness,
    /// `r ∈ [0, 1]`: how well the rim keeps its shape (drawstring bags high).
    pub rim_rigidity: f64,
    /// `k ∈ [0, 1]`: how much a soft rim collapses after a fling, `o ← o(1 − k(1 − r))`.
    pub collapse: f64,
    /// From motion peaks to intensity.
    pub intensity: IntensityParams,
    /// Motion and fling detection.
    pub motion: MotionDetection,
    /// The gripper distances the bag allows, `[min, max]` (m): closer, the grippers would
    /// collide in the rim; wider, the rim would tear. The rim's geometry saturates at the ends.
    pub gripper_distance_range_m: [f64; 2],
    /// The gap (m) between the two layers of a shut rim: the thinnest the opening gets.
    pub shut_gap_m: f64,
    /// Seeded variation of the initial state (± this on each of c, o, e).
    pub initial_jitter: f64,
    /// The markers.
    pub markers: MarkerParams,
}

/// The paper's bag widths (m), the same as the metrics' bag profiles (`bilbo_metrics::BAG_A`..).
fn paper_bag(name: &str) -> Option<&'static bilbo_metrics::BagProfile> {
    bilbo_metrics::BagProfile::builtin(name)
}

/// Default surrogate parameters for the paper's bags "A".."E" (case-insensitive); `None` for
/// any other name.
///
/// What the numbers encode, qualitatively, from the paper's account of its experiments (not
/// measured on bags): A is the soft demonstration bag whose rim "would easily collapse" (rim
/// rigidity 0.1, collapse 0.35); B is stiff and "needed relatively many repetitions … to
/// uncrumple" (crumple stiffness 2.0); C has a drawstring and medium stiffness and was "the
/// easiest bag to open … despite its significant depth" (rigid rim, low stiffnesses, 0.5 m
/// deep); D is larger and stiffer; E is the largest, with a drawstring. Depths are set so that
/// a fully open, extended bag measures about 1–1.3 times the demonstration's volume maximum.
///
/// The intensity references, `v_ref = 2.0 m/s` and `a_ref = 2.5 m/s²`, are calibrated on the
/// default synthetic demonstration planned with the default configuration, so that Opt-DMP's
/// rim (the grippers' midpoint) gives an intensity near 1 and the re-timing methods' and a 4x
/// slower execution's several times less. `docs/surrogate.md`, "Calibration", has the
/// peaks and what they give; `tests/calibration.rs` keeps it.
pub fn default_params(bag: &str) -> Option<SurrogateParams> {
    let profile = paper_bag(bag)?;
    // (depth, s_c, s_o, s_e, rim rigidity, collapse)
    let (depth, s_c, s_o, s_e, rigidity, collapse) = match profile.name.as_ref() {
        "A" => (0.38, 0.45, 0.55, 0.5, 0.1, 0.35),
        "B" => (0.36, 2.0, 0.65, 0.6, 0.2, 0.25),
        "C" => (0.50, 0.5, 0.5, 0.5, 0.8, 0.2),
        "D" => (0.42, 0.75, 0.9, 0.8, 0.3, 0.25),
        "E" => (0.46, 0.8, 0.85, 0.8, 0.8, 0.2),
        _ => return None,
    };
    let w = profile.width_m;
    Some(SurrogateParams {
        bag: profile.name.to_string(),
        width_m: w,
        depth_m: depth,
        stiffness: Stiffness {
            crumple: s_c,
            open: s_o,
            extend: s_e,
        },
        rim_rigidity: rigidity,
        collapse,
        intensity: IntensityParams {
            reference_speed_m_s: 2.0,
            reference_acceleration_m_s2: 2.5,
            log_sigma: 0.2,
        },
        motion: MotionDetection {
            start_speed_m_s: 0.02,
            stop_speed_m_s: 0.01,
            settle_s: 0.3,
            fling_min_speed_m_s: 0.25,
            min_sample_gap_s: 5e-4,
            max_sample_gap_s: 0.1,
        },
        gripper_distance_range_m: {
            let (min, max) = profile.gripper_distance_range_m();
            [min, max]
        },
        shut_gap_m: 0.01,
        initial_jitter: DEFAULT_INITIAL_JITTER,
        markers: MarkerParams {
            rim: 16,
            inside_rim: 8,
            bottom: 6,
            inside_inset_m: [0.01, 0.03],
            inside_drop_m: [0.01, 0.02],
            angle_jitter: 0.25,
            bottom_scale: 0.6,
            noise_m: 0.001,
            occlusion: 0.02,
            inside_occlusion_when_shut: 0.3,
            outlier: 0.02,
        },
    })
}

impl SurrogateParams {
    /// The rim's perimeter `P = 2w` (m).
    pub fn perimeter_m(&self) -> f64 {
        2.0 * self.width_m
    }

    /// Checks every field; the first bad one is the error.
    pub fn validate(&self) -> Result<(), SurrogateError> {
        let bag = self.bag.as_str();
        let bad = |field, value: f64, reason: &str| {
            Err(SurrogateError::invalid(bag, field, value, reason))
        };
        if bag.trim().is_empty() {
            return Err(SurrogateError::invalid(
                bag,
                "bag",
                format!("{bag:?}"),
                "must name the bag profile",
            ));
        }
        let positive = [
            ("width_m", self.width_m),
            ("depth_m", self.depth_m),
            ("stiffness.crumple", self.stiffness.crumple),
            ("stiffness.open", self.stiffness.open),
            ("stiffness.extend", self.stiffness.extend),
            (
                "intensity.reference_speed_m_s",
                self.intensity.reference_speed_m_s,
            ),
            (
                "intensity.reference_acceleration_m_s2",
                self.intensity.reference_acceleration_m_s2,
            ),
            ("motion.start_speed_m_s", self.motion.start_speed_m_s),
            ("motion.stop_speed_m_s", self.motion.stop_speed_m_s),
            ("motion.settle_s", self.motion.settle_s),
            (
                "motion.fling_min_speed_m_s",
                self.motion.fling_min_speed_m_s,
            ),
            ("motion.min_sample_gap_s", self.motion.min_sample_gap_s),
            ("motion.max_sample_gap_s", self.motion.max_sample_gap_s),
            ("markers.bottom_scale", self.markers.bottom_scale),
        ];
        for (field, value) in positive {
            if !(value.is_finite() && value > 0.0) {
                return bad(field, value, "must be finite and > 0");
            }
        }
        let non_negative = [
            ("intensity.log_sigma", self.intensity.log_sigma),
            ("shut_gap_m", self.shut_gap_m),
            ("markers.noise_m", self.markers.noise_m),
            ("initial_jitter", self.initial_jitter),
        ];
        for (field, value) in non_negative {
            if !(value.is_finite() && value >= 0.0) {
                return bad(field, value, "must be finite and >= 0");
            }
        }
        let unit = [
            ("rim_rigidity", self.rim_rigidity),
            ("collapse", self.collapse),
            ("markers.angle_jitter", self.markers.angle_jitter),
            ("markers.bottom_scale", self.markers.bottom_scale),
            ("markers.occlusion", self.markers.occlusion),
            (
                "markers.inside_occlusion_when_shut",
                self.markers.inside_occlusion_when_shut,
            ),
            ("markers.outlier", self.markers.outlier),
            ("initial_jitter", self.initial_jitter),
        ];
        for (field, value) in unit {
            if !(0.0..=1.0).contains(&value) {
                return bad(field, value, "must be in [0, 1]");
            }
        }
        if self.markers.occlusion + self.markers.inside_occlusion_when_shut > 1.0 {
            return bad(
                "markers.inside_occlusion_when_shut",
                self.markers.inside_occlusion_when_shut,
                "plus markers.occlusion must not exceed 1 (a probability)",
            );
        }
        if self.motion.stop_speed_m_s > self.motion.start_speed_m_s {
            return bad(
                "motion.stop_speed_m_s",
                self.motion.stop_speed_m_s,
                "must not exceed motion.start_speed_m_s (hysteresis)",
            );
        }
        if self.motion.fling_min_speed_m_s < self.motion.start_speed_m_s {
            return bad(
                "motion.fling_min_speed_m_s",
                self.motion.fling_min_speed_m_s,
                "must not be below motion.start_speed_m_s",
            );
        }
        if self.motion.max_sample_gap_s <= self.motion.min_sample_gap_s {
            return bad(
                "motion.max_sample_gap_s",
                self.motion.max_sample_gap_s,
                "must exceed motion.min_sample_gap_s",
            );
        }
        let [d_min, d_max] = self.gripper_distance_range_m;
        if !(d_min.is_finite() && d_min > 0.0) {
            return bad(
                "gripper_distance_range_m",
                d_min,
                "the minimum must be finite and > 0",
            );
        }
        let d_flat = 2.0 * max_semi_axis(self.perimeter_m());
        if !(d_max.is_finite() && d_max > d_min && d_max <= d_flat) {
            return Err(SurrogateError::invalid(
                bag,
                "gripper_distance_range_m",
                d_max,
                format!(
                    "the maximum must exceed the minimum {d_min} m and not pass {d_flat:.4} m, \
                     where a rim of perimeter 2 x {} m is pulled flat",
                    self.width_m
                ),
            ));
        }
        if self.shut_gap_m >= d_min {
            return bad(
                "shut_gap_m",
                self.shut_gap_m,
                "must be below the minimum gripper distance",
            );
        }
        if self.markers.rim < 3 {
            return Err(SurrogateError::invalid(
                bag,
                "markers.rim",
                self.markers.rim,
                "at least 3 rim markers are needed for a rim area",
            ));
        }
        for (field, [lo, hi]) in [
            ("markers.inside_inset_m", self.markers.inside_inset_m),
            ("markers.inside_drop_m", self.markers.inside_drop_m),
        ] {
            if !(lo.is_finite() && hi.is_finite() && 0.0 <= lo && lo <= hi) {
                return Err(SurrogateError::invalid(
                    bag,
                    field,
                    format!("[{lo}, {hi}]"),
                    "must be a range [lo, hi] with 0 <= lo <= hi",
                ));
            }
        }
        if self.markers.inside_inset_m[1] >= 0.5 * d_min {
            return bad(
                "markers.inside_inset_m",
                self.markers.inside_inset_m[1],
                "must stay below half the minimum gripper distance (inside the rim)",
            );
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_paper_bag_has_valid_defaults_with_its_profile_width() {
        for profile in bilbo_metrics::BUILTIN_BAGS.iter() {
            let p = default_params(&profile.name).unwrap();
            p.validate().unwrap();
            assert_eq!(p.width_m, profile.width_m);
        }
        assert_eq!(default_params("a").unwrap().bag, "A");
        assert!(default_params("F").is_none());
    }
}
