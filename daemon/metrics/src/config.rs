//! How the metrics are computed: the mode, the decision thresholds and the robust-mode parameters.
//!
//! The default is the BILBO-compatible mode with the paper's thresholds (open ⇔ area ratio ≥ 0.6
//! and volume ratio ≥ 0.7; refine outside 0.8 ≤ E ≤ 1.2), because those thresholds were tuned on
//! exactly that pipeline. The robust mode is opt-in: it changes the filtering, and with it the
//! numbers the thresholds are compared against.

use serde::{Deserialize, Serialize};

use crate::MetricsError;
use crate::aggregate::AggregationConfig;
use crate::transform::RigidTransform;

/// Which pipeline computes the metrics.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MetricsMode {
    /// Exactly the authors' pipeline (`docs/metrics.md`): median box filter, 1 mm duplicate drop,
    /// mid-height rim split, fixed axis swap. The paper's thresholds apply.
    #[default]
    BilboCompatible,
    /// Calibrated transform, union-find duplicate merge, outlier filter, quantile height split
    /// ([`RobustParams`]). Use with [`crate::TemporalAggregator`] for multi-frame input.
    Robust,
}

/// Everything [`crate::compute_metrics`] needs besides the points and the bag.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MetricsConfig {
    /// The pipeline.
    pub mode: MetricsMode,
    /// open needs area_ratio ≥ this (paper: 0.6).
    pub open_area_ratio: f64,
    /// open needs volume_ratio ≥ this (paper: 0.7).
    pub open_volume_ratio: f64,
    /// refine ⇔ open and E outside [1 − tol, 1 + tol] (paper: 0.2).
    pub elongation_tolerance: f64,
    /// Points with any |coordinate| above this (m) are dropped as absurd (a mocap volume is a few
    /// metres; this catches unit mix-ups and garbage before it reaches the geometry).
    pub max_abs_coordinate_m: f64,
    /// Parameters of [`MetricsMode::Robust`]; ignored in BILBO-compatible mode.
    pub robust: RobustParams,
}

impl Default for MetricsConfig {
    fn default() -> Self {
        MetricsConfig {
            mode: MetricsMode::BilboCompatible,
            open_area_ratio: 0.6,
            open_volume_ratio: 0.7,
            elongation_tolerance: 0.2,
            max_abs_coordinate_m: 100.0,
            robust: RobustParams::default(),
        }
    }
}

/// Parameters of the robust mode (`docs/metrics.md`): what replaces each fragile step of the
/// authors' pipeline.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RobustParams {
    /// Calibrated mocap → robot transform; height is robot z, the projection is robot (x, y).
    pub mocap_to_robot: RigidTransform,
    /// Points closer than this (m) are grouped with union-find and replaced by their centroid,
    /// instead of BILBO's order-dependent drop.
    pub duplicate_merge_m: f64,
    /// How isolated points are removed after the box filter and the merge.
    pub outliers: OutlierFilter,
    /// Robust rim/bottom split.
    pub height_split: HeightSplit,
    /// Multi-frame aggregation for [`crate::TemporalAggregator`] (the perception process builds
    /// the aggregator from this; `compute_metrics` itself works on one cloud).
    pub aggregation: AggregationConfig,
}

impl Default for RobustParams {
    fn default() -> Self {
        RobustParams {
            mocap_to_robot: RigidTransform::BILBO_AXIS_SWAP,
            duplicate_merge_m: 0.002,
            outliers: OutlierFilter::default(),
            height_split: HeightSplit::default(),
            aggregation: AggregationConfig::default(),
        }
    }
}

/// Outlier removal of the robust mode.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "method", rename_all = "snake_case", deny_unknown_fields)]
pub enum OutlierFilter {
    /// No outlier removal beyond the box filter.
    None,
    /// Drop points whose nearest neighbour is further than this (m). Another revision of the
    /// authors' `ROS_BagMetrics.py` (bilbo_bag 326f39c, not the ebe81d0 the BILBO-compatible
    /// mode follows) does this with 6 cm; it removes a lone gripper marker or reflection without touching the
    /// separate rim and bottom marker groups of a bag.
    Isolated {
        /// Largest allowed nearest-neighbour distance (m).
        max_neighbour_distance_m: f64,
    },
    /// Statistical outlier removal (PCL/PDAL): drop points whose mean distance to their `k`
    /// nearest neighbours exceeds mean + `std_ratio`·σ over the cloud.
    Statistical {
        /// Number of neighbours k (PDAL default 8; 4–6 suits 30–60 markers).
        neighbours: usize,
        /// Multiplier m of the standard deviation (PDAL default 2).
        std_ratio: f64,
    },
    /// DBSCAN, keep the largest cluster. Only suitable when the bag's markers form one connected
    /// body at this `eps` (markers on the sides too), otherwise the bottom is dropped.
    LargestCluster {
        /// Neighbourhood radius (m).
        eps_m: f64,
        /// Points (including itself) within eps for a core point.
        min_points: usize,
    },
}

impl Default for OutlierFilter {
    fn default() -> Self {
        OutlierFilter::Isolated {
            max_neighbour_distance_m: 0.06,
        }
    }
}

/// Rim split on robust height extremes: `hi`/`lo` are height quantiles instead of max/min, so one
/// stray marker above the rim no longer moves the split.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct HeightSplit {
    /// Quantile used as the bottom height (numpy "linear" interpolation).
    pub low_quantile: f64,
    /// Quantile used as the rim height.
    pub high_quantile: f64,
    /// If hi − lo is below this (m), every point is rim (BILBO's 10 cm rule).
    pub flat_spread_m: f64,
}

impl Default for HeightSplit {
    fn default() -> Self {
        HeightSplit {
            low_quantile: 0.05,
            high_quantile: 0.95,
            flat_spread_m: 0.10,
        }
    }
}

fn invalid(field: &'static str, value: impl ToString, reason: &'static str) -> MetricsError {
    MetricsError::InvalidConfig {
        field,
        value: value.to_string(),
        reason,
    }
}

fn positive(field: &'static str, value: f64) -> Result<(), MetricsError> {
    if !value.is_finite() {
        Err(invalid(field, value, "must be finite"))
    } else if value <= 0.0 {
        Err(invalid(field, value, "must be > 0"))
    } else {
        Ok(())
    }
}

impl MetricsConfig {
    /// Checks every field's domain (the robust parameters too, so a bad config fails at load time
    /// whichever mode is selected).
    pub fn validate(&self) -> Result<(), MetricsError> {
        positive("open_area_ratio", self.open_area_ratio)?;
        positive("open_volume_ratio", self.open_volume_ratio)?;
        positive("elongation_tolerance", self.elongation_tolerance)?;
        if self.elongation_tolerance >= 1.0 {
            return Err(invalid(
                "elongation_tolerance",
                self.elongation_tolerance,
                "must be < 1 (E is a positive ratio)",
            ));
        }
        positive("max_abs_coordinate_m", self.max_abs_coordinate_m)?;
        self.robust.validate()
    }
}

impl RobustParams {
    /// Checks every field's domain.
    pub fn validate(&self) -> Result<(), MetricsError> {
        self.mocap_to_robot.validate()?;
        positive("robust.duplicate_merge_m", self.duplicate_merge_m)?;
        match self.outliers {
            OutlierFilter::None => {}
            OutlierFilter::Isolated {
                max_neighbour_distance_m,
            } => positive(
                "robust.outliers.max_neighbour_distance_m",
                max_neighbour_distance_m,
            )?,
            OutlierFilter::Statistical {
                neighbours,
                std_ratio,
            } => {
                if neighbours == 0 {
                    return Err(invalid("robust.outliers.neighbours", 0, "must be ≥ 1"));
                }
                positive("robust.outliers.std_ratio", std_ratio)?;
            }
            OutlierFilter::LargestCluster { eps_m, min_points } => {
                positive("robust.outliers.eps_m", eps_m)?;
                if min_points == 0 {
                    return Err(invalid("robust.outliers.min_points", 0, "must be ≥ 1"));
                }
            }
        }
        let h = &self.height_split;
        for (field, q) in [
            ("robust.height_split.low_quantile", h.low_quantile),
            ("robust.height_split.high_quantile", h.high_quantile),
        ] {
            if !(0.0..=1.0).contains(&q) {
                return Err(invalid(field, q, "must be in [0, 1]"));
            }
        }
        if h.low_quantile >= h.high_quantile {
            return Err(invalid(
                "robust.height_split.low_quantile",
                h.low_quantile,
                "must be below high_quantile",
            ));
        }
        positive("robust.height_split.flat_spread_m", h.flat_spread_m)?;
        self.aggregation.validate()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_the_papers_and_valid() {
        let c = MetricsConfig::default();
        c.validate().unwrap();
        assert_eq!(c.mode, MetricsMode::BilboCompatible);
        assert_eq!(
            (
                c.open_area_ratio,
                c.open_volume_ratio,
                c.elongation_tolerance
            ),
            (0.6, 0.7, 0.2)
        );
    }

    #[test]
    fn toml_round_trip_and_partial_files() {
        let c: MetricsConfig = toml::from_str(
            "mode = \"robust\"\n[robust.outliers]\nmethod = \"statistical\"\nneighbours = 5\nstd_ratio = 2.0\n",
        )
        .unwrap();
        assert_eq!(c.mode, MetricsMode::Robust);
        assert_eq!(
            c.robust.outliers,
            OutlierFilter::Statistical {
                neighbours: 5,
                std_ratio: 2.0
            }
        );
        assert_eq!(c.open_area_ratio, 0.6);
        c.validate().unwrap();
        let text = toml::to_string(&c).unwrap();
        let back: MetricsConfig = toml::from_str(&text).unwrap();
        assert_eq!(back, c);
        assert!(toml::from_str::<MetricsConfig>("open_area = 0.5\n").is_err());
    }

    #[test]
    fn validation_names_the_field() {
        let message = |c: MetricsConfig| c.validate().unwrap_err().to_string();
        let c = MetricsConfig {
            open_volume_ratio: f64::NAN,
            ..MetricsConfig::default()
        };
        assert!(message(c).contains("open_volume_ratio"));
        let mut c = MetricsConfig::default();
        c.robust.height_split.low_quantile = 0.97;
        assert!(message(c).contains("low_quantile"));
        let mut c = MetricsConfig::default();
        c.robust.outliers = OutlierFilter::Statistical {
            neighbours: 0,
            std_ratio: 2.0,
        };
        assert!(message(c).contains("neighbours"));
        let c = MetricsConfig {
            elongation_tolerance: 1.5,
            ..MetricsConfig::default()
        };
        assert!(c.validate().is_err());
    }
}
