//! `bilbo_metrics::BagMetrics` → [`BagMetricsMsg`].

use bilbo_metrics::{BagMetrics, MetricsMode};
use bilbo_shm_types::{BagMetricsMsg, Metric, MetricsModeCode};

/// A pipeline count as a wire count. Counts are bounded by the frame's marker capacity, so the
/// saturation never happens; it only keeps the conversion total.
fn count(n: usize) -> u32 {
    u32::try_from(n).unwrap_or(u32::MAX)
}

/// The wire message of `m`, computed from the frame `frame_number` captured at `t_ns`.
///
/// Every `Option` becomes a value plus its validity bit ([`BagMetricsMsg::set`]); the status
/// flags share their bit numbers with [`bilbo_shm_types::MetricsStatus`].
pub fn to_wire(m: &BagMetrics, frame_number: u64, t_ns: u64) -> BagMetricsMsg {
    let mut msg = BagMetricsMsg {
        frame_number,
        t_ns,
        status: m.status.bits(),
        mode: match m.mode {
            MetricsMode::BilboCompatible => MetricsModeCode::BilboCompatible,
            MetricsMode::Robust => MetricsModeCode::Robust,
        }
        .code(),
        n_in: count(m.n_in),
        n_valid: count(m.n_valid),
        n_box_outliers: count(m.n_box_outliers),
        n_duplicates: count(m.n_duplicates),
        n_outliers: count(m.n_outliers),
        n_filtered: count(m.n_filtered),
        n_rim: count(m.n_rim),
        hull2d_nverts: count(m.hull2d_nverts),
        ..BagMetricsMsg::default()
    };
    for (metric, value) in [
        (Metric::VolumeL, m.volume_l),
        (Metric::AreaChCm2, m.area_ch_cm2),
        (Metric::Alpha, m.alpha),
        (Metric::AreaAlphaCm2, m.area_alpha_cm2),
        (Metric::Elongation, m.elongation),
        (Metric::DeltaElongation, m.delta_elongation),
        (Metric::AreaRatio, m.area_ratio),
        (Metric::VolumeRatio, m.volume_ratio),
        (Metric::AutobagAreaCm2, m.autobag_area_cm2),
        (Metric::AutobagElongation, m.autobag_elongation),
    ] {
        msg.set(metric, value);
    }
    msg.set_open(m.open);
    msg.set_refine(m.refine);
    msg
}

#[cfg(test)]
mod tests {
    use bilbo_metrics::StatusFlags;
    use bilbo_shm_types::MetricsStatus;

    /// The pipeline's flags (`bilbo_metrics`, pure, knows no wire) and the wire's
    /// ([`MetricsStatus`], the contract, does not pull in the pipeline) are two lists; this
    /// crate is the one that sees both, so this test ties them: a flag added, renamed or moved
    /// in one list alone fails it.
    #[test]
    fn every_pipeline_status_flag_is_the_wire_flag_of_the_same_name_and_bit() {
        let pipeline: Vec<(u32, &str)> = StatusFlags::ALL
            .iter()
            .map(|(flag, name)| (flag.bits(), *name))
            .collect();
        let wire: Vec<(u32, &str)> = MetricsStatus::ALL
            .iter()
            .map(|(flag, name)| (flag.bits(), *name))
            .collect();
        assert_eq!(
            pipeline, wire,
            "bilbo_metrics::StatusFlags and bilbo_shm_types::MetricsStatus differ"
        );
        assert_eq!(pipeline.len(), 16);
    }
}
