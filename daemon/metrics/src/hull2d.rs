//! The rim's 2-D convex hull in the robot's x/y plane: its area (A_CH, also AutoBag's area) and
//! its vertices (the input of the elongation PCA).

use parry2d_f64::math::Vector;
use parry2d_f64::transformation::convex_hull_idx;

/// A 2-D convex hull with at least 3 vertices.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Hull2d {
    /// Hull vertices, counter-clockwise, without points on hull edges (as Qhull, so the PCA sees
    /// the same vertex set as BILBO's `hull2d.vertices`).
    pub vertices: Vec<[f64; 2]>,
    /// Area (m²).
    pub area_m2: f64,
}

/// The convex hull of `points`, or `None` if it has fewer than 3 vertices (fewer than 3 distinct
/// points, or all collinear).
pub(crate) fn convex_hull_2d(points: &[[f64; 2]]) -> Option<Hull2d> {
    // parry asserts (panics) on fewer than 2 points or when every point coincides: rule those
    // out first. Fewer than 3 distinct points cannot have a 3-vertex hull anyway.
    let first = points.first()?;
    let second_distinct = points.iter().position(|p| p != first)?;
    let second = points[second_distinct];
    points.iter().find(|p| *p != first && **p != second)?;

    let pts: Vec<Vector> = points.iter().map(|p| Vector::new(p[0], p[1])).collect();
    let idx = convex_hull_idx(&pts);
    if idx.len() < 3 {
        return None;
    }
    let vertices: Vec<[f64; 2]> = idx.iter().map(|&i| points[i]).collect();
    let area_m2 = shoelace_area(&vertices);
    (area_m2 > 0.0).then_some(Hull2d { vertices, area_m2 })
}

/// Area of a simple polygon, computed relative to its first vertex (less cancellation than with
/// raw mocap coordinates a metre from the origin).
fn shoelace_area(vertices: &[[f64; 2]]) -> f64 {
    let o = vertices[0];
    let mut twice = 0.0;
    for w in vertices[1..].windows(2) {
        let (a, b) = (
            [w[0][0] - o[0], w[0][1] - o[1]],
            [w[1][0] - o[0], w[1][1] - o[1]],
        );
        twice += a[0] * b[1] - a[1] * b[0];
    }
    twice.abs() / 2.0
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn square_with_edge_and_inner_points() {
        let pts = [
            [0.0, 0.0],
            [1.0, 0.0],
            [0.5, 0.0], // on an edge: not a vertex
            [1.0, 1.0],
            [0.0, 1.0],
            [0.5, 0.5],
        ];
        let h = convex_hull_2d(&pts).unwrap();
        assert_eq!(h.vertices.len(), 4);
        assert!((h.area_m2 - 1.0).abs() < 1e-15);
    }

    #[test]
    fn degenerate_inputs_give_none_without_panicking() {
        assert!(convex_hull_2d(&[]).is_none());
        assert!(convex_hull_2d(&[[1.0, 2.0]]).is_none());
        assert!(convex_hull_2d(&[[1.0, 2.0]; 5]).is_none());
        assert!(convex_hull_2d(&[[1.0, 2.0], [3.0, 4.0], [1.0, 2.0]]).is_none());
        let line: Vec<[f64; 2]> = (0..7).map(|i| [0.1 * i as f64, 0.2 * i as f64]).collect();
        assert!(convex_hull_2d(&line).is_none());
    }
}
