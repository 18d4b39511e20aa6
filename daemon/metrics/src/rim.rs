//! Rim vs bottom: which markers outline the bag's opening.
//!
//! The bag has a marker ring at the rim (plus inside-rim markers 1–3 cm lower) and markers near
//! the bottom. The rim is whatever is closer to the top than to the bottom; when the height spread
//! is small the bag lies flat (the initial state) and every marker is rim.

use crate::config::HeightSplit;

/// BILBO's flat threshold (m): a height spread below it means "all rim".
pub(crate) const BILBO_FLAT_SPREAD_M: f64 = 0.10;

/// The rim mask over `heights`, and whether the cloud counted as flat.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct RimSplit {
    pub is_rim: Vec<bool>,
    pub flat: bool,
}

fn split_between(heights: &[f64], lo: f64, hi: f64, flat_spread: f64) -> RimSplit {
    if hi - lo < flat_spread {
        return RimSplit {
            is_rim: vec![true; heights.len()],
            flat: true,
        };
    }
    RimSplit {
        is_rim: heights
            .iter()
            .map(|h| (h - hi).abs() < (h - lo).abs())
            .collect(),
        flat: false,
    }
}

/// BILBO (`docs/metrics.md`, step 6): all rim if max − min < 10 cm, else rim iff strictly closer to
/// the maximum than to the minimum. An empty input gives an empty, non-flat split.
pub(crate) fn split_mid_height(heights: &[f64]) -> RimSplit {
    if heights.is_empty() {
        return RimSplit {
            is_rim: Vec::new(),
            flat: false,
        };
    }
    let hi = heights.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let lo = heights.iter().copied().fold(f64::INFINITY, f64::min);
    split_between(heights, lo, hi, BILBO_FLAT_SPREAD_M)
}

/// The q-quantile with numpy's default "linear" interpolation; `sorted` ascending, non-empty.
fn quantile_sorted(sorted: &[f64], q: f64) -> f64 {
    let pos = q * (sorted.len() - 1) as f64;
    let i = pos.floor() as usize;
    let frac = pos - i as f64;
    match sorted.get(i + 1) {
        Some(next) => sorted[i] + frac * (next - sorted[i]),
        None => sorted[i],
    }
}

/// Robust split: the same rule with height quantiles as the extremes, so one stray marker above
/// the rim (or a dropped one below the bottom) does not move the split.
pub(crate) fn split_quantile(heights: &[f64], params: &HeightSplit) -> RimSplit {
    if heights.is_empty() {
        return RimSplit {
            is_rim: Vec::new(),
            flat: false,
        };
    }
    let mut sorted = heights.to_vec();
    sorted.sort_unstable_by(f64::total_cmp);
    let lo = quantile_sorted(&sorted, params.low_quantile);
    let hi = quantile_sorted(&sorted, params.high_quantile);
    split_between(heights, lo, hi, params.flat_spread_m)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mid_height_rule_and_flat_rule() {
        let s = split_mid_height(&[0.0, 0.25, 0.24, 0.02, 0.125]);
        assert!(!s.flat);
        // 0.125 is exactly mid-height: not strictly closer to the top, so bottom.
        assert_eq!(s.is_rim, vec![false, true, true, false, false]);
        let flat = split_mid_height(&[0.0, 0.05, 0.099]);
        assert!(flat.flat && flat.is_rim.iter().all(|r| *r));
        assert!(split_mid_height(&[]).is_rim.is_empty());
    }

    #[test]
    fn quantiles_like_numpy() {
        let v = [1.0, 2.0, 3.0, 4.0, 10.0];
        assert_eq!(quantile_sorted(&v, 0.0), 1.0);
        assert_eq!(quantile_sorted(&v, 1.0), 10.0);
        assert!((quantile_sorted(&v, 0.95) - 8.8).abs() < 1e-12);
        assert!((quantile_sorted(&v, 0.5) - 3.0).abs() < 1e-12);
    }

    #[test]
    fn a_stray_high_marker_does_not_move_the_robust_split() {
        // 20 rim markers at 0.25 m, 20 bottom markers at 0.0, one stray at 0.60 m. With max/min
        // the mid-height is 0.30 and the whole rim becomes "bottom"; quantiles keep it.
        let mut h: Vec<f64> = vec![0.25; 20];
        h.extend(vec![0.0; 20]);
        h.push(0.60);
        let bilbo = split_mid_height(&h);
        assert_eq!(bilbo.is_rim.iter().filter(|r| **r).count(), 1);
        let robust = split_quantile(&h, &HeightSplit::default());
        assert_eq!(robust.is_rim.iter().filter(|r| **r).count(), 21);
    }
}
