//! The median box filter of BILBO (`docs/metrics.md`, step 3).
//!
//! A point is dropped if it lies further than W from the median in either horizontal axis. The
//! median is robust to a few far-away reflections, and W is the bag width, so every marker of a
//! bag survives however the bag is deformed. Height is not filtered (a known weakness: a stray
//! marker above the rim survives and moves the rim split; the robust mode handles that).

/// The median as numpy computes it: the middle value, or the mean of the two middle values for an
/// even count. `values` is reordered. `None` for an empty slice.
pub(crate) fn median(values: &mut [f64]) -> Option<f64> {
    let n = values.len();
    if n == 0 {
        return None;
    }
    // Partial selection (as numpy's partition-based median): O(n) instead of a full sort.
    let (below, mid, _) = values.select_nth_unstable_by(n / 2, f64::total_cmp);
    let mid = *mid;
    if n % 2 == 1 {
        Some(mid)
    } else {
        let lower = below.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        Some((lower + mid) / 2.0)
    }
}

/// Keeps the points (robot frame) within `width` of the median robot x and robot y, in order.
/// Returns the kept points and the number dropped.
pub(crate) fn box_filter(points: &[[f64; 3]], width: f64) -> (Vec<[f64; 3]>, usize) {
    let mut xs: Vec<f64> = points.iter().map(|p| p[0]).collect();
    let mut ys: Vec<f64> = points.iter().map(|p| p[1]).collect();
    let (Some(mx), Some(my)) = (median(&mut xs), median(&mut ys)) else {
        return (Vec::new(), 0);
    };
    let kept: Vec<[f64; 3]> = points
        .iter()
        .filter(|p| (p[0] - mx).abs() <= width && (p[1] - my).abs() <= width)
        .copied()
        .collect();
    let dropped = points.len() - kept.len();
    (kept, dropped)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn median_like_numpy() {
        assert_eq!(median(&mut []), None);
        assert_eq!(median(&mut [3.0, 1.0, 2.0]), Some(2.0));
        assert_eq!(median(&mut [4.0, 1.0, 3.0, 2.0]), Some(2.5));
    }

    #[test]
    fn drops_beyond_width_in_either_axis_only() {
        let pts = [
            [0.0, 0.0, 0.0],
            [0.1, 0.1, 5.0], // far in height: kept
            [0.0, 0.0, 0.0],
            [0.5, 0.0, 0.0],  // beyond W in x
            [0.0, -0.5, 0.0], // beyond W in y
        ];
        let (kept, dropped) = box_filter(&pts, 0.38);
        assert_eq!(dropped, 2);
        assert_eq!(kept, vec![pts[0], pts[1], pts[2]]);
    }
}
