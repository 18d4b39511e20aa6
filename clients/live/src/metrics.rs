//! The bag metrics as the live view shows them (`/bilbo/metrics`), with the episode's targets
//! in every message.
//!
//! The targets travel with each sample (rather than once) so a Plot panel can draw
//! `/bilbo/metrics.area_ratio` and `/bilbo/metrics.targets.area_ratio` as two series on one
//! axis, and a client that connects late still has them. An undefined metric is JSON `null`
//! (the wire's NaN + clear validity bit), never a number: Plot leaves a gap there.

use bilbo_shm_types::{BagMetricsMsg, Metric, MetricsModeCode, MetricsStatus, WireError};
use serde::Serialize;

/// Why targets cannot be used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("episode target {name} = {value}: expected a finite number >= 0")]
pub struct TargetError {
    /// The configuration key.
    pub name: &'static str,
    /// Its value.
    pub value: f64,
}

/// What the episode logic decides against (`[episode]` in the configuration): the bag counts
/// as open at `area_ratio` and `volume_ratio`, and as round within `elongation_tolerance` of 1.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Targets {
    /// `episode.open_area_ratio`.
    pub area_ratio: f64,
    /// `episode.open_volume_ratio`.
    pub volume_ratio: f64,
    /// `episode.elongation_tolerance`.
    pub elongation_tolerance: f64,
    /// 1 − tolerance: the lower edge of the round band, for plotting.
    pub elongation_min: f64,
    /// 1 + tolerance: the upper edge.
    pub elongation_max: f64,
}

impl Targets {
    /// The targets from the three configuration values, checked.
    pub fn new(
        area_ratio: f64,
        volume_ratio: f64,
        elongation_tolerance: f64,
    ) -> Result<Self, TargetError> {
        for (name, value) in [
            ("episode.open_area_ratio", area_ratio),
            ("episode.open_volume_ratio", volume_ratio),
            ("episode.elongation_tolerance", elongation_tolerance),
        ] {
            if !value.is_finite() || value < 0.0 {
                return Err(TargetError { name, value });
            }
        }
        Ok(Targets {
            area_ratio,
            volume_ratio,
            elongation_tolerance,
            elongation_min: 1.0 - elongation_tolerance,
            elongation_max: 1.0 + elongation_tolerance,
        })
    }
}

/// The JSON message of one metrics sample.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MetricsView {
    /// The mocap frame the metrics are of.
    pub frame_number: u64,
    /// That frame's timestamp (CLOCK_MONOTONIC, ns).
    pub t_ns: u64,
    /// `bilbo_compatible` or `robust`.
    pub mode: &'static str,
    /// The names of the pipeline's status flags (empty when all went well).
    pub status: Vec<&'static str>,
    /// A_alpha / A_max.
    pub area_ratio: Option<f64>,
    /// V / V_max.
    pub volume_ratio: Option<f64>,
    /// Directed elongation E.
    pub elongation: Option<f64>,
    /// |1 − E|.
    pub delta_elongation: Option<f64>,
    /// Volume of the 3-D hull (L).
    pub volume_l: Option<f64>,
    /// Alpha-shape area (cm²).
    pub area_alpha_cm2: Option<f64>,
    /// Convex-hull area of the projected rim (cm²).
    pub area_ch_cm2: Option<f64>,
    /// Perception's own "open" decision.
    pub open: Option<bool>,
    /// Perception's own "needs refinement" decision.
    pub refine: Option<bool>,
    /// `area_ratio` at or above its target (null when undefined).
    pub area_met: Option<bool>,
    /// `volume_ratio` at or above its target.
    pub volume_met: Option<bool>,
    /// `delta_elongation` within the tolerance.
    pub round: Option<bool>,
    /// Points handed in.
    pub n_in: u32,
    /// Points after filtering.
    pub n_filtered: u32,
    /// Rim points.
    pub n_rim: u32,
    /// The targets the episode decides against.
    pub targets: Targets,
}

/// The view of a metrics sample, or why it is invalid.
pub fn metrics(m: &BagMetricsMsg, targets: &Targets) -> Result<MetricsView, WireError> {
    m.validate()?;
    let area_ratio = m.get(Metric::AreaRatio);
    let volume_ratio = m.get(Metric::VolumeRatio);
    let delta_elongation = m.get(Metric::DeltaElongation);
    Ok(MetricsView {
        frame_number: m.frame_number,
        t_ns: m.t_ns,
        mode: MetricsModeCode::from_code(m.mode).map_or("unknown", MetricsModeCode::name),
        status: MetricsStatus::from_bits(m.status)
            .map(|s| s.names().collect())
            .unwrap_or_default(),
        area_ratio,
        volume_ratio,
        elongation: m.get(Metric::Elongation),
        delta_elongation,
        volume_l: m.get(Metric::VolumeL),
        area_alpha_cm2: m.get(Metric::AreaAlphaCm2),
        area_ch_cm2: m.get(Metric::AreaChCm2),
        open: m.open(),
        refine: m.refine(),
        area_met: area_ratio.map(|a| a >= targets.area_ratio),
        volume_met: volume_ratio.map(|v| v >= targets.volume_ratio),
        round: delta_elongation.map(|d| d <= targets.elongation_tolerance),
        n_in: m.n_in,
        n_filtered: m.n_filtered,
        n_rim: m.n_rim,
        targets: *targets,
    })
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]

    use super::*;

    fn targets() -> Targets {
        Targets::new(0.6, 0.7, 0.2).unwrap()
    }

    fn sample(area: f64, volume: f64, elongation: Option<f64>) -> BagMetricsMsg {
        let mut m = BagMetricsMsg {
            frame_number: 900,
            t_ns: 123_456,
            mode: MetricsModeCode::BilboCompatible.code(),
            n_in: 60,
            n_valid: 60,
            n_filtered: 58,
            n_rim: 20,
            hull2d_nverts: 9,
            ..BagMetricsMsg::default()
        };
        m.set(Metric::AreaRatio, Some(area));
        m.set(Metric::VolumeRatio, Some(volume));
        m.set(Metric::Elongation, elongation);
        m.set(Metric::DeltaElongation, elongation.map(|e| (1.0 - e).abs()));
        m.set(Metric::VolumeL, Some(volume * 10.0));
        m.set_open(Some(area >= 0.6 && volume >= 0.7));
        m
    }

    #[test]
    fn values_and_targets_arrive_together() {
        let v = metrics(&sample(0.65, 0.5, Some(1.3)), &targets()).unwrap();
        assert_eq!(v.area_ratio, Some(0.65));
        assert_eq!(v.volume_ratio, Some(0.5));
        assert_eq!(v.elongation, Some(1.3));
        assert_eq!(
            (v.area_met, v.volume_met, v.round),
            (Some(true), Some(false), Some(false))
        );
        assert_eq!(v.open, Some(false));
        assert_eq!(v.refine, None);
        assert_eq!((v.frame_number, v.n_rim), (900, 20));
        assert_eq!(v.mode, "bilbo_compatible");
        let json = serde_json::to_value(&v).unwrap();
        assert_eq!(json["targets"]["area_ratio"], 0.6);
        assert_eq!(json["targets"]["elongation_min"], 0.8);
        assert_eq!(json["targets"]["elongation_max"], 1.2);
        assert_eq!(json["area_ratio"], 0.65);
    }

    #[test]
    fn an_undefined_metric_is_null_not_a_number() {
        let v = metrics(&sample(0.9, 0.9, None), &targets()).unwrap();
        assert_eq!(v.elongation, None);
        assert_eq!(v.round, None);
        let json = serde_json::to_value(&v).unwrap();
        assert!(json["elongation"].is_null(), "{json}");
        assert!(json["round"].is_null());
        assert_eq!(json["area_met"], true);
    }

    #[test]
    fn an_invalid_sample_is_rejected() {
        let mut m = sample(0.9, 0.9, Some(1.0));
        // A defined metric must be finite: the kind of corruption a torn write leaves.
        m.area_ratio = f64::INFINITY;
        let e = metrics(&m, &targets()).unwrap_err();
        assert!(e.to_string().contains("area_ratio"), "{e}");
        let mut m = sample(0.9, 0.9, Some(1.0));
        m.version = 7;
        assert!(metrics(&m, &targets()).is_err());
    }

    #[test]
    fn bad_targets_name_the_key() {
        let e = Targets::new(0.6, f64::NAN, 0.2).unwrap_err();
        assert!(e.to_string().contains("episode.open_volume_ratio"), "{e}");
        assert!(Targets::new(-0.1, 0.7, 0.2).is_err());
        assert!(Targets::new(0.6, 0.7, f64::INFINITY).is_err());
    }
}
