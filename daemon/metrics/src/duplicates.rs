//! Near-duplicate markers: the BILBO drop rule and the robust union-find merge.
//!
//! Motive sometimes reports one physical marker twice (two camera groups disagree by a fraction
//! of a millimetre). Duplicates distort nothing in a convex hull, but they create slivers in the
//! Delaunay triangulation and double-count in the PCA, so both modes remove them.

fn dist2(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    let d = [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
    d[0] * d[0] + d[1] * d[1] + d[2] * d[2]
}

/// Every pair (j, i) with j < i closer than `radius`, by sort-and-sweep along x: only points
/// within `radius` in x can be closer than `radius`, so after sorting by x each point is compared
/// with a handful of neighbours instead of all n (n² / 2 distances dominated the frame time at
/// 300 markers). Exactly the pairs a full double loop would find.
fn close_pairs(points: &[[f64; 3]], radius: f64) -> Vec<(usize, usize)> {
    let r2 = radius * radius;
    let mut order: Vec<usize> = (0..points.len()).collect();
    order.sort_unstable_by(|&a, &b| points[a][0].total_cmp(&points[b][0]));
    let mut pairs = Vec::new();
    for (k, &a) in order.iter().enumerate() {
        for &b in &order[k + 1..] {
            if points[b][0] - points[a][0] >= radius {
                break;
            }
            if dist2(&points[a], &points[b]) < r2 {
                pairs.push((a.min(b), a.max(b)));
            }
        }
    }
    pairs
}

/// BILBO's rule (`docs/metrics.md`, step 4): drop point i if any *earlier* point j < i of the
/// input — dropped or not — is closer than `threshold`. A chain a–b–c with 0.7 mm steps therefore
/// loses both b and c, although a and c are 1.4 mm apart. Returns the kept points (in order) and
/// the number dropped.
pub(crate) fn drop_close_to_earlier(points: &[[f64; 3]], threshold: f64) -> (Vec<[f64; 3]>, usize) {
    let mut dropped = vec![false; points.len()];
    for (_, later) in close_pairs(points, threshold) {
        dropped[later] = true;
    }
    let kept: Vec<[f64; 3]> = points
        .iter()
        .zip(&dropped)
        .filter(|(_, d)| !**d)
        .map(|(p, _)| *p)
        .collect();
    let n_dropped = points.len() - kept.len();
    (kept, n_dropped)
}

/// Union-find with path halving and union by size.
struct DisjointSets {
    parent: Vec<usize>,
    size: Vec<usize>,
}

impl DisjointSets {
    fn new(n: usize) -> Self {
        DisjointSets {
            parent: (0..n).collect(),
            size: vec![1; n],
        }
    }

    fn find(&mut self, mut i: usize) -> usize {
        while self.parent[i] != i {
            self.parent[i] = self.parent[self.parent[i]];
            i = self.parent[i];
        }
        i
    }

    fn union(&mut self, a: usize, b: usize) {
        let (mut ra, mut rb) = (self.find(a), self.find(b));
        if ra == rb {
            return;
        }
        if self.size[ra] < self.size[rb] {
            core::mem::swap(&mut ra, &mut rb);
        }
        self.parent[rb] = ra;
        self.size[ra] += self.size[rb];
    }
}

/// Robust rule: points closer than `radius` are joined (transitively, with union-find) and every
/// group is replaced by its centroid, so a chain keeps one marker at its middle instead of its
/// first element, independent of the input order. Groups are emitted in the order of their first
/// member. Returns the merged points and how many points were merged away.
pub(crate) fn merge_union_find(points: &[[f64; 3]], radius: f64) -> (Vec<[f64; 3]>, usize) {
    let n = points.len();
    let mut sets = DisjointSets::new(n);
    for (j, i) in close_pairs(points, radius) {
        sets.union(i, j);
    }
    let mut group_of_root = vec![usize::MAX; n];
    let mut sums: Vec<([f64; 3], usize)> = Vec::new();
    for (i, p) in points.iter().enumerate() {
        let root = sets.find(i);
        if group_of_root[root] == usize::MAX {
            group_of_root[root] = sums.len();
            sums.push(([0.0; 3], 0));
        }
        let (sum, count) = &mut sums[group_of_root[root]];
        for k in 0..3 {
            sum[k] += p[k];
        }
        *count += 1;
    }
    let merged: Vec<[f64; 3]> = sums.iter().map(|(s, c)| s.map(|v| v / *c as f64)).collect();
    let removed = n - merged.len();
    (merged, removed)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn chain() -> Vec<[f64; 3]> {
        vec![
            [0.0, 0.0, 0.0],
            [0.0007, 0.0, 0.0],
            [0.0014, 0.0, 0.0],
            [0.1, 0.0, 0.0],
            [0.1, 0.0013, 0.0],
        ]
    }

    #[test]
    fn bilbo_drop_loses_the_whole_chain_tail() {
        let (kept, dropped) = drop_close_to_earlier(&chain(), 0.001);
        assert_eq!(dropped, 2);
        assert_eq!(
            kept,
            vec![[0.0, 0.0, 0.0], [0.1, 0.0, 0.0], [0.1, 0.0013, 0.0]]
        );
    }

    #[test]
    fn sweep_finds_exactly_the_brute_force_pairs() {
        // A deterministic cloud with many near pairs (1 mm grid with jitter).
        let pts: Vec<[f64; 3]> = (0..400)
            .map(|i| {
                let f = i as f64;
                [
                    (f * 0.37).fract() * 0.01,
                    (f * 0.61).fract() * 0.01,
                    (f * 0.83).fract() * 0.004,
                ]
            })
            .collect();
        let mut brute = Vec::new();
        for i in 0..pts.len() {
            for j in 0..i {
                if dist2(&pts[i], &pts[j]) < 0.001 * 0.001 {
                    brute.push((j, i));
                }
            }
        }
        let mut swept = close_pairs(&pts, 0.001);
        swept.sort_unstable();
        brute.sort_unstable();
        assert!(!brute.is_empty());
        assert_eq!(swept, brute);
    }

    #[test]
    fn union_find_merges_to_centroids_order_independently() {
        let (merged, removed) = merge_union_find(&chain(), 0.001);
        assert_eq!(removed, 2);
        assert_eq!(merged.len(), 3);
        assert!((merged[0][0] - 0.0007).abs() < 1e-15);
        let mut reversed = chain();
        reversed.reverse();
        let (m2, _) = merge_union_find(&reversed, 0.001);
        let chain_centroid = m2.iter().find(|p| p[0] < 0.01).unwrap();
        assert!((chain_centroid[0] - 0.0007).abs() < 1e-15);
    }
}
