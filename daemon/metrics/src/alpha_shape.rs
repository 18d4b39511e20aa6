//! The alpha-shape area with the semantics of the Python `alphashape` 1.3.1 package BILBO used.
//!
//! alphashape keeps a Delaunay triangle iff its circumradius is strictly below 1/alpha, then
//! builds the result with `polygonize(perimeter edges)` + `unary_union`, which returns every
//! bounded face of the kept edges: **enclosed holes are filled**. For a round rim that matters
//! most — the opening in the middle of the marker ring *is* such a hole, so summing only the kept
//! triangles would give only part of the opening (`docs/metrics.md`, step 10).
//!
//! Equivalent rule used here (golden-tested against alphashape, `tests/golden.rs`):
//! flood-fill the rejected triangles from those on the convex hull, crossing only edges between
//! two rejected triangles; the area is the sum of every triangle the fill does not reach
//! (accepted triangles plus enclosed holes). It does not depend on how co-circular points are
//! triangulated, since all triangles of a co-circular group share one circumradius.

use spade::{DelaunayTriangulation, InsertionError, Point2, Triangulation};

/// Areas of one alpha shape (m²).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct AlphaArea {
    /// alphashape's area: accepted triangles plus enclosed holes.
    pub area_m2: f64,
    /// Accepted triangles only (the naive union; kept as a diagnostic / negative control).
    pub accepted_m2: f64,
    /// Number of accepted triangles (0 = empty alpha shape).
    pub n_accepted: usize,
}

/// The alpha-shape area of `points` for `alpha` > 0 (1/m). Callers handle alphashape's
/// convex-hull fallbacks (fewer than 4 points, alpha ≤ 0) before calling.
pub(crate) fn alpha_shape_area(
    points: &[[f64; 2]],
    alpha: f64,
) -> Result<AlphaArea, InsertionError> {
    let vertices: Vec<Point2<f64>> = points.iter().map(|p| Point2::new(p[0], p[1])).collect();
    let tri = DelaunayTriangulation::<Point2<f64>>::bulk_load(vertices)?;
    let r2_max = (1.0 / alpha) * (1.0 / alpha);

    let n_faces = tri.all_faces().len();
    let mut accepted = vec![false; n_faces];
    let mut n_accepted = 0;
    for face in tri.inner_faces() {
        // Strict, as alphashape; a NaN radius (a zero-area sliver) is rejected.
        if face.circumcircle().1 < r2_max {
            accepted[face.fix().index()] = true;
            n_accepted += 1;
        }
    }

    // Flood-fill the rejected triangles reachable from the outside.
    let mut reached = vec![false; n_faces];
    let mut stack = Vec::new();
    for edge in tri.convex_hull() {
        for face in [edge.face(), edge.rev().face()] {
            if let Some(inner) = face.as_inner() {
                let i = inner.fix().index();
                if !accepted[i] && !reached[i] {
                    reached[i] = true;
                    stack.push(inner.fix());
                }
            }
        }
    }
    while let Some(fixed) = stack.pop() {
        for edge in tri.face(fixed).adjacent_edges() {
            if let Some(next) = edge.rev().face().as_inner() {
                let i = next.fix().index();
                if !accepted[i] && !reached[i] {
                    reached[i] = true;
                    stack.push(next.fix());
                }
            }
        }
    }

    let mut area_m2 = 0.0;
    let mut accepted_m2 = 0.0;
    for face in tri.inner_faces() {
        let i = face.fix().index();
        if !reached[i] {
            area_m2 += face.area();
        }
        if accepted[i] {
            accepted_m2 += face.area();
        }
    }
    Ok(AlphaArea {
        area_m2,
        accepted_m2,
        n_accepted,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ring(n: usize, r: f64, phase: f64) -> Vec<[f64; 2]> {
        (0..n)
            .map(|i| {
                let t = phase + i as f64 * core::f64::consts::TAU / n as f64;
                [r * t.cos(), r * t.sin()]
            })
            .collect()
    }

    #[test]
    fn annulus_hole_is_filled() {
        // Two rings (1.0 and 0.9): the band triangles are small, the ones across the middle have
        // circumradius ~0.9. With 1/alpha = 0.5 the band is kept and the middle is a hole.
        let mut pts = ring(40, 1.0, 0.0);
        pts.extend(ring(40, 0.9, 0.05));
        let a = alpha_shape_area(&pts, 2.0).unwrap();
        let polygon_area = 0.5 * 40.0 * (core::f64::consts::TAU / 40.0).sin();
        assert!((a.area_m2 - polygon_area).abs() < 1e-12, "{a:?}");
        assert!(a.accepted_m2 < 0.3 * a.area_m2, "{a:?}");
    }

    #[test]
    fn large_alpha_rejects_everything() {
        let pts = ring(6, 1.0, 0.1);
        let a = alpha_shape_area(&pts, 2.0).unwrap();
        assert_eq!(a.n_accepted, 0);
        assert_eq!(a.area_m2, 0.0);
    }

    #[test]
    fn small_alpha_keeps_the_convex_hull() {
        let pts = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0], [0.4, 0.6]];
        let a = alpha_shape_area(&pts, 1e-3).unwrap();
        assert!((a.area_m2 - 1.0).abs() < 1e-15);
        assert_eq!(a.area_m2, a.accepted_m2);
    }
}
