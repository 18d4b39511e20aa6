//! Bag profiles: the per-bag constants the BILBO metrics need.
//!
//! The metric thresholds only mean something relative to a particular bag: the box filter width,
//! the alpha-parameter line `alpha = k * A_CH[cm²] + b` the authors fitted per bag, and the
//! demonstration maxima the ratios are taken against. The five bags of the paper are built in;
//! user-defined bags are loaded from the configuration (`serde::Deserialize`) and checked with
//! [`BagProfile::validate`].

use std::borrow::Cow;

use serde::{Deserialize, Serialize};

use crate::MetricsError;

/// Constants of one bag.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BagProfile {
    /// Name used to select the bag ("A".."E" for the built-ins).
    pub name: Cow<'static, str>,
    /// Box-filter half-width W (m): a point further than W from the median (in either horizontal
    /// axis) is dropped. BILBO uses the bag width itself, not half of it.
    pub width_m: f64,
    /// Slope k of `alpha = k * A_CH[cm²] + b` (alpha in 1/m).
    pub alpha_k: f64,
    /// Intercept b of `alpha = k * A_CH[cm²] + b` (1/m).
    pub alpha_b: f64,
    /// Demonstration maximum of the alpha-shape rim area A_max (cm²).
    pub area_max_cm2: f64,
    /// Demonstration maximum of the volume V_max (litres).
    pub volume_max_l: f64,
}

const fn builtin(
    name: &'static str,
    width_m: f64,
    alpha_k: f64,
    alpha_b: f64,
    area_max_cm2: f64,
    volume_max_l: f64,
) -> BagProfile {
    BagProfile {
        name: Cow::Borrowed(name),
        width_m,
        alpha_k,
        alpha_b,
        area_max_cm2,
        volume_max_l,
    }
}

// Sources: bilbo_bag `SupportScripts/ROS_BagMetrics.py` (W, k, b) and
// `franka_david/scripts/full_bag_pipeline.py` (A_max, V_max) of the authors' code; the table is
// in docs/metrics.md.
/// Bag A of the paper (the demonstration bag).
pub const BAG_A: BagProfile = builtin("A", 0.38, -0.0443, 24.281, 220.0, 6.0);
/// Bag B of the paper.
pub const BAG_B: BagProfile = builtin("B", 0.41, -0.0263, 20.083, 360.0, 7.5);
/// Bag C of the paper.
pub const BAG_C: BagProfile = builtin("C", 0.42, -0.0226, 18.917, 370.0, 12.5);
/// Bag D of the paper.
pub const BAG_D: BagProfile = builtin("D", 0.49, -0.0290, 24.371, 530.0, 14.0);
/// Bag E of the paper.
pub const BAG_E: BagProfile = builtin("E", 0.53, -0.0131, 15.092, 550.0, 22.0);

/// The five bags of the paper, A to E.
pub static BUILTIN_BAGS: [BagProfile; 5] = [BAG_A, BAG_B, BAG_C, BAG_D, BAG_E];

impl BagProfile {
    /// The gripper distances (m) the episode logic and the surrogate bag allow for this bag:
    /// from 40 % of its width (closer, the grippers crush the rim) to the width less the
    /// authors' 2 cm finger clearance (`gripper_distance_for_bag` in their scripts). One
    /// definition, so the daemon's refinement range and the simulated bag's agree.
    pub fn gripper_distance_range_m(&self) -> (f64, f64) {
        (0.4 * self.width_m, self.width_m - 0.02)
    }

    /// The built-in bag with this name ("A".."E", case-insensitive).
    pub fn builtin(name: &str) -> Option<&'static BagProfile> {
        BUILTIN_BAGS
            .iter()
            .find(|b| b.name.eq_ignore_ascii_case(name))
    }

    /// The alpha parameter (1/m) for a rim convex-hull area in cm²: `k * A_CH + b`.
    pub fn alpha(&self, area_ch_cm2: f64) -> f64 {
        self.alpha_k * area_ch_cm2 + self.alpha_b
    }

    /// Checks every field's domain, so a typo in a user bag fails at load time, not as odd
    /// metrics during an episode.
    pub fn validate(&self) -> Result<(), MetricsError> {
        let bad =
            |field: &'static str, value: f64, reason: &'static str| MetricsError::InvalidBag {
                bag: self.name.to_string(),
                field,
                value: value.to_string(),
                reason,
            };
        if self.name.trim().is_empty() {
            return Err(MetricsError::InvalidBag {
                bag: self.name.to_string(),
                field: "name",
                value: format!("{:?}", self.name),
                reason: "must not be empty",
            });
        }
        for (field, value) in [
            ("width_m", self.width_m),
            ("area_max_cm2", self.area_max_cm2),
            ("volume_max_l", self.volume_max_l),
        ] {
            if !value.is_finite() {
                return Err(bad(field, value, "must be finite"));
            }
            if value <= 0.0 {
                return Err(bad(field, value, "must be > 0"));
            }
        }
        for (field, value) in [("alpha_k", self.alpha_k), ("alpha_b", self.alpha_b)] {
            if !value.is_finite() {
                return Err(bad(field, value, "must be finite"));
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn builtins_match_the_paper_constants() {
        let a = BagProfile::builtin("a").unwrap();
        assert_eq!(a, &BAG_A);
        assert_eq!(
            (
                a.width_m,
                a.alpha_k,
                a.alpha_b,
                a.area_max_cm2,
                a.volume_max_l
            ),
            (0.38, -0.0443, 24.281, 220.0, 6.0)
        );
        let e = BagProfile::builtin("E").unwrap();
        assert_eq!(
            (
                e.width_m,
                e.alpha_k,
                e.alpha_b,
                e.area_max_cm2,
                e.volume_max_l
            ),
            (0.53, -0.0131, 15.092, 550.0, 22.0)
        );
        assert!(BagProfile::builtin("F").is_none());
        for b in &BUILTIN_BAGS {
            b.validate().unwrap();
        }
        // alpha reaches 0 at A_CH = b/|k|: 548 cm² for bag A (docs/metrics.md, step 9).
        assert!((BAG_A.alpha_b / -BAG_A.alpha_k - 548.1).abs() < 0.1);
    }

    #[test]
    fn user_bag_from_toml_and_validation() {
        let bag: BagProfile = toml::from_str(
            "name = \"tote\"\nwidth_m = 0.45\nalpha_k = -0.02\nalpha_b = 19.0\narea_max_cm2 = 400.0\nvolume_max_l = 10.0\n",
        )
        .unwrap();
        bag.validate().unwrap();
        assert_eq!(bag.name, "tote");

        let unknown = toml::from_str::<BagProfile>(
            "name = \"x\"\nwidth = 0.45\nalpha_k = -0.02\nalpha_b = 19.0\narea_max_cm2 = 400.0\nvolume_max_l = 10.0\n",
        );
        assert!(unknown.is_err());

        let mut bad = bag.clone();
        bad.width_m = -0.1;
        let err = bad.validate().unwrap_err();
        assert!(err.to_string().contains("width_m"), "{err}");
        bad = bag.clone();
        bad.alpha_b = f64::NAN;
        assert!(bad.validate().unwrap_err().to_string().contains("alpha_b"));
        bad = bag;
        bad.name = Cow::Borrowed(" ");
        assert!(bad.validate().is_err());
    }
}
