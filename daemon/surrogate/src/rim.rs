//! The rim as an ellipse of fixed perimeter, held at two points `d` apart.
//!
//! The grippers hold the rim at the two ends of one axis, so its semi-axis along the robots'
//! x-axis is `a = d/2`. The rim's material does not stretch: its perimeter stays `P` (twice the
//! flat bag's width), so the other semi-axis `b` follows from `a` and `P`. We use Ramanujan's
//! first approximation of an ellipse's perimeter,
//!
//! `P(a, b) = π [3(a + b) − √((3a + b)(a + 3b))]`,
//!
//! which is exact for a circle and within 0.4 % for a flat ellipse (it gives `(3 − √3) π a ≈
//! 3.98 a` instead of `4a`), and solve it for `b` in closed form: squaring `√(3s² + 4ab) = 3s − p`
//! with `s = a + b`, `p = P/π` gives the quadratic `6b² + (8a − 6p) b + (6a² − 6ap + p²) = 0`,
//! whose larger root is the ellipse (for a circle, `a = b = r`, `p = 2r`: roots `r` and `−r/3`).
//!
//! Openness squashes the rim across: the markers lie on the ellipse `(a, o·b)`, never thinner
//! than the gap a shut rim keeps between its two layers. Narrowing `d` therefore rounds the
//! opening (raises the directed elongation `≈ b_eff / a`), widening flattens it, and the same `d`
//! gives the same rim: refinement is reversible by construction.

use std::f64::consts::PI;

/// Ramanujan's perimeter of the ellipse with semi-axes `a`, `b` (m).
pub fn ramanujan_perimeter(a: f64, b: f64) -> f64 {
    PI * (3.0 * (a + b) - ((3.0 * a + b) * (a + 3.0 * b)).sqrt())
}

/// The largest semi-axis `a` an ellipse of perimeter `perimeter` can have (the flat one, `b = 0`,
/// under Ramanujan's formula).
pub fn max_semi_axis(perimeter: f64) -> f64 {
    perimeter / (PI * (3.0 - 3f64.sqrt()))
}

/// The semi-axis `b ≥ 0` that gives the ellipse with semi-axis `a` the perimeter `perimeter`.
/// For `a` beyond [`max_semi_axis`] the rim is flat (`b = 0`); callers keep `a` in range.
pub fn semi_axis_for_perimeter(a: f64, perimeter: f64) -> f64 {
    let p = perimeter / PI;
    let lin = 8.0 * a - 6.0 * p;
    let constant = 6.0 * a * a - 6.0 * a * p + p * p;
    let disc = (lin * lin - 24.0 * constant).max(0.0);
    ((-lin + disc.sqrt()) / 12.0).max(0.0)
}

/// The rim's ellipse for one gripper distance and openness.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RimEllipse {
    /// Semi-axis along the robots' x-axis (m): half the gripper distance.
    pub a: f64,
    /// Semi-axis across (m) of the unsquashed rim: the one that keeps the perimeter.
    pub b: f64,
    /// Semi-axis across (m) the markers lie on: `max(o · b, shut_gap / 2)`.
    pub b_eff: f64,
}

impl RimEllipse {
    /// The rim held at `distance_m` (already within the bag's range) with openness `openness`.
    pub fn new(distance_m: f64, perimeter_m: f64, openness: f64, shut_gap_m: f64) -> Self {
        let a = 0.5 * distance_m;
        let b = semi_axis_for_perimeter(a, perimeter_m);
        RimEllipse {
            a,
            b,
            b_eff: (openness * b).max(0.5 * shut_gap_m),
        }
    }

    /// The directed elongation of the marker ellipse, `b_eff / a` (< 1: longer along x), the
    /// quantity the metrics' PCA measures on evenly spread rim markers.
    pub fn elongation(&self) -> f64 {
        self.b_eff / self.a
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_circle_is_its_own_solution() {
        let r = 0.121;
        let b = semi_axis_for_perimeter(r, 2.0 * PI * r);
        assert!((b - r).abs() < 1e-12, "{b}");
        assert!((ramanujan_perimeter(r, r) - 2.0 * PI * r).abs() < 1e-12);
    }

    #[test]
    fn the_flat_rim_is_the_end_of_the_range() {
        let p = 0.76;
        let a = max_semi_axis(p);
        assert!(semi_axis_for_perimeter(a, p) < 1e-6);
        assert!((ramanujan_perimeter(a, 0.0) - p).abs() < 1e-12);
        // Past it: flat, not NaN.
        assert_eq!(semi_axis_for_perimeter(1.2 * a, p), 0.0);
    }
}
