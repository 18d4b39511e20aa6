//! Outlier removal of the robust mode (`docs/metrics.md`, step 5).
//!
//! BILBO's box filter ignores height, so a gripper marker or a reflection above the bag survives
//! and moves the rim split. These filters remove such points. A frame has at most a few hundred
//! markers, so brute-force O(n²) neighbour search is faster than building a k-d tree.

use crate::config::OutlierFilter;

fn dist(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    let d = [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
    (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt()
}

/// Applies `filter`; returns the kept points (in order) and the number removed.
pub(crate) fn remove_outliers(
    points: &[[f64; 3]],
    filter: &OutlierFilter,
) -> (Vec<[f64; 3]>, usize) {
    let keep = match *filter {
        OutlierFilter::None => vec![true; points.len()],
        OutlierFilter::Isolated {
            max_neighbour_distance_m,
        } => not_isolated(points, max_neighbour_distance_m),
        OutlierFilter::Statistical {
            neighbours,
            std_ratio,
        } => statistical_inliers(points, neighbours, std_ratio),
        OutlierFilter::LargestCluster { eps_m, min_points } => {
            largest_dbscan_cluster(points, eps_m, min_points)
        }
    };
    let kept: Vec<[f64; 3]> = points
        .iter()
        .zip(&keep)
        .filter(|(_, k)| **k)
        .map(|(p, _)| *p)
        .collect();
    let removed = points.len() - kept.len();
    (kept, removed)
}

/// Keeps points with a neighbour within `max_d`. A cloud of one point has no neighbour: it is
/// kept (there is nothing to compare it against, and later stages flag it as degenerate).
fn not_isolated(points: &[[f64; 3]], max_d: f64) -> Vec<bool> {
    if points.len() < 2 {
        return vec![true; points.len()];
    }
    points
        .iter()
        .enumerate()
        .map(|(i, p)| {
            points
                .iter()
                .enumerate()
                .any(|(j, q)| i != j && dist(p, q) <= max_d)
        })
        .collect()
}

/// Statistical outlier removal as PCL's `StatisticalOutlierRemoval`: d̄ᵢ = mean distance to the
/// k nearest neighbours; keep i iff d̄ᵢ ≤ mean(d̄) + m·std(d̄) (sample standard deviation).
/// With k ≥ n every point is kept: the statistic needs more points than neighbours.
fn statistical_inliers(points: &[[f64; 3]], k: usize, m: f64) -> Vec<bool> {
    let n = points.len();
    if n <= k || n < 3 {
        return vec![true; n];
    }
    let mut row = Vec::with_capacity(n);
    let mean_knn: Vec<f64> = points
        .iter()
        .enumerate()
        .map(|(i, p)| {
            row.clear();
            row.extend(
                points
                    .iter()
                    .enumerate()
                    .filter(|(j, _)| *j != i)
                    .map(|(_, q)| dist(p, q)),
            );
            row.select_nth_unstable_by(k - 1, f64::total_cmp);
            row[..k].iter().sum::<f64>() / k as f64
        })
        .collect();
    let mean = mean_knn.iter().sum::<f64>() / n as f64;
    let var = mean_knn
        .iter()
        .map(|d| (d - mean) * (d - mean))
        .sum::<f64>()
        / (n - 1) as f64;
    let limit = mean + m * var.sqrt();
    mean_knn.iter().map(|d| *d <= limit).collect()
}

/// DBSCAN (core point: at least `min_points` points, itself included, within `eps`), then keep
/// the largest cluster (the first found on a tie). If there is no cluster at all, nothing is
/// kept: such a cloud is not one marker body, and the later stages flag it.
fn largest_dbscan_cluster(points: &[[f64; 3]], eps: f64, min_points: usize) -> Vec<bool> {
    let n = points.len();
    let neighbours: Vec<Vec<usize>> = (0..n)
        .map(|i| {
            (0..n)
                .filter(|&j| dist(&points[i], &points[j]) <= eps)
                .collect()
        })
        .collect();
    let core: Vec<bool> = neighbours.iter().map(|nb| nb.len() >= min_points).collect();
    let mut label = vec![usize::MAX; n];
    let mut sizes: Vec<usize> = Vec::new();
    let mut stack = Vec::new();
    for seed in 0..n {
        if !core[seed] || label[seed] != usize::MAX {
            continue;
        }
        let id = sizes.len();
        sizes.push(0);
        label[seed] = id;
        stack.push(seed);
        while let Some(i) = stack.pop() {
            sizes[id] += 1;
            if !core[i] {
                continue; // border point: part of the cluster, does not expand it
            }
            for &j in &neighbours[i] {
                if label[j] == usize::MAX {
                    label[j] = id;
                    stack.push(j);
                }
            }
        }
    }
    let Some(best) = (0..sizes.len()).max_by_key(|&c| (sizes[c], usize::MAX - c)) else {
        return vec![false; n];
    };
    label.iter().map(|&l| l == best).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A ring of 20 markers (radius 10 cm) and a bottom group 25 cm below, plus one stray marker
    /// 15 cm above the rim.
    fn bag_with_stray() -> Vec<[f64; 3]> {
        let mut pts: Vec<[f64; 3]> = (0..20)
            .map(|i| {
                let t = i as f64 * core::f64::consts::TAU / 20.0;
                [0.1 * t.cos(), 0.1 * t.sin(), 0.0]
            })
            .collect();
        pts.extend((0..6).map(|i| {
            let t = i as f64 * core::f64::consts::TAU / 6.0;
            [0.04 * t.cos(), 0.04 * t.sin(), -0.25]
        }));
        pts.push([0.0, 0.0, 0.15]);
        pts
    }

    #[test]
    fn isolated_filter_removes_only_the_stray_marker() {
        let pts = bag_with_stray();
        let (kept, removed) = remove_outliers(
            &pts,
            &OutlierFilter::Isolated {
                max_neighbour_distance_m: 0.06,
            },
        );
        assert_eq!(removed, 1);
        assert!(!kept.contains(&[0.0, 0.0, 0.15]));
    }

    #[test]
    fn statistical_filter_removes_the_stray_marker() {
        let pts = bag_with_stray();
        let (kept, _) = remove_outliers(
            &pts,
            &OutlierFilter::Statistical {
                neighbours: 4,
                std_ratio: 2.0,
            },
        );
        assert!(!kept.contains(&[0.0, 0.0, 0.15]));
        assert!(kept.len() >= 20);
    }

    #[test]
    fn largest_cluster_drops_separate_groups() {
        let pts = bag_with_stray();
        let (kept, removed) = remove_outliers(
            &pts,
            &OutlierFilter::LargestCluster {
                eps_m: 0.06,
                min_points: 3,
            },
        );
        // The rim ring is the largest body; the bottom group and the stray marker go (this is
        // why it is not the default for bags without side markers).
        assert_eq!(kept.len(), 20);
        assert_eq!(removed, 7);
        let none = largest_dbscan_cluster(&[[0.0; 3], [1.0, 0.0, 0.0]], 0.1, 2);
        assert_eq!(none, vec![false, false]);
    }
}
