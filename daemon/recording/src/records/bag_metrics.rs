//! `/bag_metrics`: the bag metrics perception published for one frame.

use bilbo_shm_types::{BagMetricsMsg, MetricsModeCode, MetricsStatus, WIRE_VERSION};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use crate::codes::{code_of, flag_names, name_of};
use crate::records::ToWireError;

/// A [`BagMetricsMsg`] as recorded (log time = `t_ns`). An undefined metric (NaN on the wire) is
/// `null`; `validity` keeps the wire's bits, so "undefined" and "a NaN crept in" stay apart.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct BagMetricsRecord {
    /// That frame's timestamp (CLOCK_MONOTONIC, ns).
    pub t_ns: u64,
    /// The mocap frame the metrics are of.
    pub frame_number: u64,
    /// `bilbo_compatible`, `robust`.
    pub mode: String,
    /// Raw `MetricsStatus` bits.
    pub status: u32,
    /// Names of the set status bits (derived, for viewers; ignored on reading).
    #[serde(default)]
    pub status_flags: Vec<String>,
    /// Raw `MetricValidity` bits.
    pub validity: u32,
    /// Bag open: 0/1.
    pub open: u8,
    /// Open but needs refinement: 0/1.
    pub refine: u8,
    /// Points handed in.
    pub n_in: u32,
    /// Finite, in-range points.
    pub n_valid: u32,
    /// Dropped by the median box filter.
    pub n_box_outliers: u32,
    /// Dropped or merged near-duplicates.
    pub n_duplicates: u32,
    /// Removed by the robust outlier filter.
    pub n_outliers: u32,
    /// Points after filtering.
    pub n_filtered: u32,
    /// Rim points.
    pub n_rim: u32,
    /// Vertices of the rim's 2-D hull.
    pub hull2d_nverts: u32,
    /// Volume (L).
    pub volume_l: Option<f64>,
    /// Convex-hull rim area (cm²).
    pub area_ch_cm2: Option<f64>,
    /// Alpha (1/m).
    pub alpha: Option<f64>,
    /// Alpha-shape area (cm²).
    pub area_alpha_cm2: Option<f64>,
    /// Directed elongation E.
    pub elongation: Option<f64>,
    /// |1 − E|.
    pub delta_elongation: Option<f64>,
    /// A_alpha / A_max.
    pub area_ratio: Option<f64>,
    /// V / V_max.
    pub volume_ratio: Option<f64>,
    /// AutoBag-style area (cm²).
    pub autobag_area_cm2: Option<f64>,
    /// AutoBag-style elongation.
    pub autobag_elongation: Option<f64>,
}

fn opt(v: f64) -> Option<f64> {
    v.is_finite().then_some(v)
}

fn nan(v: Option<f64>) -> f64 {
    v.unwrap_or(f64::NAN)
}

impl From<&BagMetricsMsg> for BagMetricsRecord {
    fn from(m: &BagMetricsMsg) -> Self {
        let table: Vec<(u64, &str)> = MetricsStatus::ALL
            .iter()
            .map(|(f, n)| (u64::from(f.bits()), *n))
            .collect();
        BagMetricsRecord {
            t_ns: m.t_ns,
            frame_number: m.frame_number,
            mode: name_of::<MetricsModeCode>(m.mode),
            status: m.status,
            status_flags: flag_names(u64::from(m.status), &table),
            validity: m.validity,
            open: m.open,
            refine: m.refine,
            n_in: m.n_in,
            n_valid: m.n_valid,
            n_box_outliers: m.n_box_outliers,
            n_duplicates: m.n_duplicates,
            n_outliers: m.n_outliers,
            n_filtered: m.n_filtered,
            n_rim: m.n_rim,
            hull2d_nverts: m.hull2d_nverts,
            volume_l: opt(m.volume_l),
            area_ch_cm2: opt(m.area_ch_cm2),
            alpha: opt(m.alpha),
            area_alpha_cm2: opt(m.area_alpha_cm2),
            elongation: opt(m.elongation),
            delta_elongation: opt(m.delta_elongation),
            area_ratio: opt(m.area_ratio),
            volume_ratio: opt(m.volume_ratio),
            autobag_area_cm2: opt(m.autobag_area_cm2),
            autobag_elongation: opt(m.autobag_elongation),
        }
    }
}

impl BagMetricsRecord {
    /// The wire message again (`null` metrics come back as NaN).
    pub fn to_wire(&self) -> Result<BagMetricsMsg, ToWireError> {
        Ok(BagMetricsMsg {
            version: WIRE_VERSION,
            status: self.status,
            frame_number: self.frame_number,
            t_ns: self.t_ns,
            validity: self.validity,
            mode: code_of::<MetricsModeCode>(&self.mode)
                .map_err(|r| ToWireError::new("BagMetricsRecord", "mode", r))?,
            open: self.open,
            refine: self.refine,
            reserved: 0,
            n_in: self.n_in,
            n_valid: self.n_valid,
            n_box_outliers: self.n_box_outliers,
            n_duplicates: self.n_duplicates,
            n_outliers: self.n_outliers,
            n_filtered: self.n_filtered,
            n_rim: self.n_rim,
            hull2d_nverts: self.hull2d_nverts,
            volume_l: nan(self.volume_l),
            area_ch_cm2: nan(self.area_ch_cm2),
            alpha: nan(self.alpha),
            area_alpha_cm2: nan(self.area_alpha_cm2),
            elongation: nan(self.elongation),
            delta_elongation: nan(self.delta_elongation),
            area_ratio: nan(self.area_ratio),
            volume_ratio: nan(self.volume_ratio),
            autobag_area_cm2: nan(self.autobag_area_cm2),
            autobag_elongation: nan(self.autobag_elongation),
        })
    }
}
