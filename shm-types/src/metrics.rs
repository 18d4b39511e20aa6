//! The bag metrics of one marker frame, as bilbo-perception publishes them.
//!
//! Mirrors `bilbo_metrics::BagMetrics` (`docs/metrics.md`). Every metric there is an
//! `Option<f64>`; on the wire it is an `f64` that is NaN when undefined **and** a bit in
//! [`BagMetricsMsg::validity`], so "undefined" is never confused with a NaN that crept in by
//! mistake: a set bit requires a finite, in-range value, a clear bit requires NaN. The two
//! booleans `open`/`refine` are 0/1 bytes with their own validity bits.

use iceoryx2::prelude::ZeroCopySend;

use crate::bounds::{MAX_BAG_AREA_CM2, MAX_BAG_VOLUME_L, MAX_METRIC_RATIO};
use crate::codes::{wire_code, wire_flags};
use crate::error::{Field, WireError};
use crate::{WIRE_VERSION, validate};

wire_code! {
    /// Which pipeline computed the metrics (`bilbo_metrics::MetricsMode`).
    pub enum MetricsModeCode: "metrics mode" {
        /// Exactly the authors' pipeline; the paper's thresholds apply.
        BilboCompatible = 1, "bilbo_compatible";
        /// Calibrated transform, duplicate merge, outlier filter, quantile height split.
        Robust = 2, "robust";
    }
}

wire_flags! {
    /// What happened to the frame on its way to the metrics: the same bits and names as
    /// `bilbo_metrics::StatusFlags` (bilbo-perception's `to_wire` tests tie the two lists).
    pub struct MetricsStatus(u32) {
        /// Points with a NaN or infinite coordinate were dropped.
        NON_FINITE_DROPPED = 0, "non_finite_dropped";
        /// Points beyond the coordinate bound were dropped.
        OUT_OF_RANGE_DROPPED = 1, "out_of_range_dropped";
        /// Fewer than 4 usable points: nothing was computed.
        TOO_FEW_POINTS = 2, "too_few_points";
        /// The median box filter dropped points.
        BOX_OUTLIERS_DROPPED = 3, "box_outliers_dropped";
        /// The 1 mm rule dropped near-duplicates.
        DUPLICATES_DROPPED = 4, "duplicates_dropped";
        /// Robust mode: near-duplicate groups were merged.
        DUPLICATES_MERGED = 5, "duplicates_merged";
        /// Robust mode: the outlier filter removed points.
        OUTLIERS_REMOVED = 6, "outliers_removed";
        /// Flat cloud: every point counts as rim.
        FLAT_ALL_RIM = 7, "flat_all_rim";
        /// The 3-D hull is flat or could not be built: volume 0.
        DEGENERATE_VOLUME = 8, "degenerate_volume";
        /// Fewer than 3 non-collinear rim points.
        DEGENERATE_RIM = 9, "degenerate_rim";
        /// Fewer than 4 rim points: alpha area is the convex-hull area.
        FEW_RIM_POINTS_CONVEX_FALLBACK = 10, "few_rim_points_convex_fallback";
        /// alpha ≤ 0: alpha area is the convex-hull area.
        ALPHA_NON_POSITIVE_CONVEX_FALLBACK = 11, "alpha_non_positive_convex_fallback";
        /// No Delaunay triangle passed the circumradius test.
        EMPTY_ALPHA_SHAPE = 12, "empty_alpha_shape";
        /// The elongation is undefined.
        ELONGATION_UNDEFINED = 13, "elongation_undefined";
        /// The Delaunay triangulation failed.
        TRIANGULATION_FAILED = 14, "triangulation_failed";
        /// The 3-D hull algorithm failed internally: volume 0.
        HULL_ALGORITHM_ERROR = 15, "hull_algorithm_error";
    }
}

wire_flags! {
    /// Which metrics of a [`BagMetricsMsg`] are defined.
    pub struct MetricValidity(u32) {
        /// `volume_l`.
        VOLUME_L = 0, "volume_l";
        /// `area_ch_cm2`.
        AREA_CH_CM2 = 1, "area_ch_cm2";
        /// `alpha`.
        ALPHA = 2, "alpha";
        /// `area_alpha_cm2`.
        AREA_ALPHA_CM2 = 3, "area_alpha_cm2";
        /// `elongation`.
        ELONGATION = 4, "elongation";
        /// `delta_elongation`.
        DELTA_ELONGATION = 5, "delta_elongation";
        /// `area_ratio`.
        AREA_RATIO = 6, "area_ratio";
        /// `volume_ratio`.
        VOLUME_RATIO = 7, "volume_ratio";
        /// `autobag_area_cm2`.
        AUTOBAG_AREA_CM2 = 8, "autobag_area_cm2";
        /// `autobag_elongation`.
        AUTOBAG_ELONGATION = 9, "autobag_elongation";
        /// `open`.
        OPEN = 10, "open";
        /// `refine`.
        REFINE = 11, "refine";
    }
}

/// The metrics of one frame (or one temporally aggregated cloud ending at `frame_number`).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("bilbo::v1::BagMetricsMsg")]
pub struct BagMetricsMsg {
    /// [`WIRE_VERSION`].
    pub version: u32,
    /// [`MetricsStatus`] bits.
    pub status: u32,
    /// The mocap frame the metrics are of (the last one, if aggregated).
    pub frame_number: u64,
    /// That frame's timestamp (CLOCK_MONOTONIC, ns), copied from the [`crate::MarkerFrame`].
    pub t_ns: u64,
    /// [`MetricValidity`] bits.
    pub validity: u32,
    /// [`MetricsModeCode`] code.
    pub mode: u8,
    /// Bag open (area and volume ratios at or above their thresholds): 0/1.
    pub open: u8,
    /// Open but elongation outside tolerance (needs a refinement move): 0/1.
    pub refine: u8,
    /// Zero.
    pub reserved: u8,
    /// Points handed in.
    pub n_in: u32,
    /// Points with finite, in-range coordinates.
    pub n_valid: u32,
    /// Dropped by the median box filter.
    pub n_box_outliers: u32,
    /// Dropped or merged away as near-duplicates.
    pub n_duplicates: u32,
    /// Removed by the robust outlier filter.
    pub n_outliers: u32,
    /// Points after filtering.
    pub n_filtered: u32,
    /// Rim points.
    pub n_rim: u32,
    /// Vertices of the rim's 2-D convex hull.
    pub hull2d_nverts: u32,
    /// Volume of the 3-D hull (L).
    pub volume_l: f64,
    /// Convex-hull area of the projected rim (cm²).
    pub area_ch_cm2: f64,
    /// `alpha = k·A_CH + b` (1/m).
    pub alpha: f64,
    /// Alpha-shape area (cm²).
    pub area_alpha_cm2: f64,
    /// Directed elongation E.
    pub elongation: f64,
    /// |1 − E|.
    pub delta_elongation: f64,
    /// A_alpha / A_max.
    pub area_ratio: f64,
    /// V / V_max.
    pub volume_ratio: f64,
    /// AutoBag-style area (cm²).
    pub autobag_area_cm2: f64,
    /// AutoBag-style elongation sqrt(λ1/λ2).
    pub autobag_elongation: f64,
}

const _: () = assert!(size_of::<BagMetricsMsg>() == 4 + 4 + 8 + 8 + 4 + 4 + 8 * 4 + 10 * 8);

impl Default for BagMetricsMsg {
    /// Nothing defined: every metric NaN, no validity bit, counts 0, mode unset.
    fn default() -> Self {
        BagMetricsMsg {
            version: WIRE_VERSION,
            status: 0,
            frame_number: 0,
            t_ns: 0,
            validity: 0,
            mode: 0,
            open: 0,
            refine: 0,
            reserved: 0,
            n_in: 0,
            n_valid: 0,
            n_box_outliers: 0,
            n_duplicates: 0,
            n_outliers: 0,
            n_filtered: 0,
            n_rim: 0,
            hull2d_nverts: 0,
            volume_l: f64::NAN,
            area_ch_cm2: f64::NAN,
            alpha: f64::NAN,
            area_alpha_cm2: f64::NAN,
            elongation: f64::NAN,
            delta_elongation: f64::NAN,
            area_ratio: f64::NAN,
            volume_ratio: f64::NAN,
            autobag_area_cm2: f64::NAN,
            autobag_elongation: f64::NAN,
        }
    }
}

/// The ten numeric metrics of a [`BagMetricsMsg`], for [`BagMetricsMsg::set`]/[`BagMetricsMsg::get`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Metric {
    /// `volume_l`.
    VolumeL,
    /// `area_ch_cm2`.
    AreaChCm2,
    /// `alpha`.
    Alpha,
    /// `area_alpha_cm2`.
    AreaAlphaCm2,
    /// `elongation`.
    Elongation,
    /// `delta_elongation`.
    DeltaElongation,
    /// `area_ratio`.
    AreaRatio,
    /// `volume_ratio`.
    VolumeRatio,
    /// `autobag_area_cm2`.
    AutobagAreaCm2,
    /// `autobag_elongation`.
    AutobagElongation,
}

impl Metric {
    /// All ten, in field order.
    pub const ALL: [Metric; 10] = [
        Metric::VolumeL,
        Metric::AreaChCm2,
        Metric::Alpha,
        Metric::AreaAlphaCm2,
        Metric::Elongation,
        Metric::DeltaElongation,
        Metric::AreaRatio,
        Metric::VolumeRatio,
        Metric::AutobagAreaCm2,
        Metric::AutobagElongation,
    ];

    /// The field name.
    pub const fn name(self) -> &'static str {
        match self {
            Metric::VolumeL => "volume_l",
            Metric::AreaChCm2 => "area_ch_cm2",
            Metric::Alpha => "alpha",
            Metric::AreaAlphaCm2 => "area_alpha_cm2",
            Metric::Elongation => "elongation",
            Metric::DeltaElongation => "delta_elongation",
            Metric::AreaRatio => "area_ratio",
            Metric::VolumeRatio => "volume_ratio",
            Metric::AutobagAreaCm2 => "autobag_area_cm2",
            Metric::AutobagElongation => "autobag_elongation",
        }
    }

    /// Its bit in [`BagMetricsMsg::validity`].
    pub const fn validity_bit(self) -> MetricValidity {
        match self {
            Metric::VolumeL => MetricValidity::VOLUME_L,
            Metric::AreaChCm2 => MetricValidity::AREA_CH_CM2,
            Metric::Alpha => MetricValidity::ALPHA,
            Metric::AreaAlphaCm2 => MetricValidity::AREA_ALPHA_CM2,
            Metric::Elongation => MetricValidity::ELONGATION,
            Metric::DeltaElongation => MetricValidity::DELTA_ELONGATION,
            Metric::AreaRatio => MetricValidity::AREA_RATIO,
            Metric::VolumeRatio => MetricValidity::VOLUME_RATIO,
            Metric::AutobagAreaCm2 => MetricValidity::AUTOBAG_AREA_CM2,
            Metric::AutobagElongation => MetricValidity::AUTOBAG_ELONGATION,
        }
    }

    /// The accepted range of a defined value.
    pub const fn range(self) -> (f64, f64) {
        match self {
            Metric::VolumeL => (0.0, MAX_BAG_VOLUME_L),
            Metric::AreaChCm2 | Metric::AreaAlphaCm2 | Metric::AutobagAreaCm2 => {
                (0.0, MAX_BAG_AREA_CM2)
            }
            Metric::Alpha => (-MAX_METRIC_RATIO, MAX_METRIC_RATIO),
            Metric::Elongation
            | Metric::DeltaElongation
            | Metric::AreaRatio
            | Metric::VolumeRatio
            | Metric::AutobagElongation => (0.0, MAX_METRIC_RATIO),
        }
    }
}

impl BagMetricsMsg {
    fn slot(&mut self, metric: Metric) -> &mut f64 {
        match metric {
            Metric::VolumeL => &mut self.volume_l,
            Metric::AreaChCm2 => &mut self.area_ch_cm2,
            Metric::Alpha => &mut self.alpha,
            Metric::AreaAlphaCm2 => &mut self.area_alpha_cm2,
            Metric::Elongation => &mut self.elongation,
            Metric::DeltaElongation => &mut self.delta_elongation,
            Metric::AreaRatio => &mut self.area_ratio,
            Metric::VolumeRatio => &mut self.volume_ratio,
            Metric::AutobagAreaCm2 => &mut self.autobag_area_cm2,
            Metric::AutobagElongation => &mut self.autobag_elongation,
        }
    }

    /// The raw stored value of a metric (NaN when undefined).
    pub fn raw(&self, metric: Metric) -> f64 {
        match metric {
            Metric::VolumeL => self.volume_l,
            Metric::AreaChCm2 => self.area_ch_cm2,
            Metric::Alpha => self.alpha,
            Metric::AreaAlphaCm2 => self.area_alpha_cm2,
            Metric::Elongation => self.elongation,
            Metric::DeltaElongation => self.delta_elongation,
            Metric::AreaRatio => self.area_ratio,
            Metric::VolumeRatio => self.volume_ratio,
            Metric::AutobagAreaCm2 => self.autobag_area_cm2,
            Metric::AutobagElongation => self.autobag_elongation,
        }
    }

    /// Sets a metric from an `Option`: `Some` stores the value and sets its validity bit,
    /// `None` stores NaN and clears it.
    pub fn set(&mut self, metric: Metric, value: Option<f64>) {
        *self.slot(metric) = value.unwrap_or(f64::NAN);
        self.set_bit(metric.validity_bit(), value.is_some());
    }

    /// The metric if its validity bit is set.
    pub fn get(&self, metric: Metric) -> Option<f64> {
        (self.validity & metric.validity_bit().bits() != 0).then_some(self.raw(metric))
    }

    /// True for the empty snapshot [`BagMetricsMsg::default`]: nothing measured, every metric
    /// NaN, every other field zero.
    pub fn is_empty(&self) -> bool {
        let zero = [
            self.status,
            self.validity,
            self.n_in,
            self.n_valid,
            self.n_box_outliers,
            self.n_duplicates,
            self.n_outliers,
            self.n_filtered,
            self.n_rim,
            self.hull2d_nverts,
        ];
        self.version == WIRE_VERSION
            && self.frame_number == 0
            && self.t_ns == 0
            && [self.mode, self.open, self.refine, self.reserved] == [0; 4]
            && zero.iter().all(|&v| v == 0)
            && Metric::ALL.iter().all(|&m| self.raw(m).is_nan())
    }

    /// Sets the `open` decision.
    pub fn set_open(&mut self, open: Option<bool>) {
        self.open = u8::from(open == Some(true));
        self.set_bit(MetricValidity::OPEN, open.is_some());
    }

    /// Sets the `refine` decision.
    pub fn set_refine(&mut self, refine: Option<bool>) {
        self.refine = u8::from(refine == Some(true));
        self.set_bit(MetricValidity::REFINE, refine.is_some());
    }

    /// The `open` decision if defined (0/1 checked by [`BagMetricsMsg::validate`]).
    pub fn open(&self) -> Option<bool> {
        (self.validity & MetricValidity::OPEN.bits() != 0).then_some(self.open == 1)
    }

    /// The `refine` decision if defined.
    pub fn refine(&self) -> Option<bool> {
        (self.validity & MetricValidity::REFINE.bits() != 0).then_some(self.refine == 1)
    }

    fn set_bit(&mut self, metric: MetricValidity, on: bool) {
        if on {
            self.validity |= metric.bits();
        } else {
            self.validity &= !metric.bits();
        }
    }

    /// Checks version, codes, flags, every metric against its validity bit and range, the
    /// booleans, and that the point counts only ever shrink along the pipeline.
    pub fn validate(&self) -> Result<(), WireError> {
        const TY: &str = "BagMetricsMsg";
        validate::version(TY, self.version)?;
        MetricsModeCode::decode(self.mode, Field::new(TY, "mode"))?;
        MetricsStatus::decode(self.status, Field::new(TY, "status"))?;
        let validity = MetricValidity::decode(self.validity, Field::new(TY, "validity"))?;
        validate::reserved(Field::new(TY, "reserved"), &[self.reserved])?;
        for metric in Metric::ALL {
            let at = Field::new(TY, metric.name());
            let value = self.raw(metric);
            if validity.contains(metric.validity_bit()) {
                let (min, max) = metric.range();
                validate::number(at, value, min, max)?;
            } else if !value.is_nan() {
                return Err(WireError::Inconsistent {
                    at,
                    reason: "an undefined metric (validity bit clear) must be NaN",
                });
            }
        }
        for (bit, name, value) in [
            (MetricValidity::OPEN, "open", self.open),
            (MetricValidity::REFINE, "refine", self.refine),
        ] {
            let at = Field::new(TY, name);
            validate::boolean(at, value)?;
            if !validity.contains(bit) && value != 0 {
                return Err(WireError::Inconsistent {
                    at,
                    reason: "an undefined decision (validity bit clear) must be 0",
                });
            }
        }
        if self.refine == 1 && self.open != 1 {
            return Err(WireError::Inconsistent {
                at: Field::new(TY, "refine"),
                reason: "refine implies open",
            });
        }
        let counts = [
            ("n_valid", self.n_valid, self.n_in, "n_valid > n_in"),
            (
                "n_filtered",
                self.n_filtered,
                self.n_valid,
                "n_filtered > n_valid",
            ),
            ("n_rim", self.n_rim, self.n_filtered, "n_rim > n_filtered"),
            (
                "hull2d_nverts",
                self.hull2d_nverts,
                self.n_rim,
                "hull2d_nverts > n_rim",
            ),
        ];
        for (name, count, bound, reason) in counts {
            if count > bound {
                return Err(WireError::Inconsistent {
                    at: Field::new(TY, name),
                    reason,
                });
            }
        }
        Ok(())
    }
}
