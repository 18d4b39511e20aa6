//! The markers stuck on the bag, and one mocap frame of them (`docs/surrogate.md`, "Markers").
//!
//! Where each marker sits on the bag is drawn once per episode ([`MarkerLayout`]): rim markers at
//! jittered, otherwise even parametric angles of the rim ellipse; inside-rim markers a little
//! inwards and below the rim; bottom markers spread over a smaller ellipse below. A frame places
//! them for the current state ([`place`]) and then adds what a mocap system does: Gaussian
//! noise, occlusion (inside-rim markers hide more when the rim is nearly shut) and a rare
//! outlier (a reflection beyond the bag).
//!
//! # Frames
//!
//! The bag lives in the robots' world frame (metres, Z up, x along the line joining the robot
//! bases, the same frame as `bilbo_demonstration::frames`). Markers are reported in the mocap
//! frame (Y up) by [`mocap_from_world`]: mocap `(x, y, z)` = world `(y, z, x)`. That is the
//! inverse of the axis swap the metrics' BILBO-compatible mode projects with (robot `(x, y, z)` =
//! OptiTrack `(z, x, y)`, `bilbo_metrics::RigidTransform::BILBO_AXIS_SWAP`), so the metrics see
//! the rim's x-axis where the grippers hold it and the elongation keeps its direction. The two
//! frames share their origin: the metrics are translation invariant.

use std::f64::consts::TAU;

use chacha20::ChaCha8Rng;
use rand::RngExt;
use rand_distr::{Distribution, Normal};

use crate::fling::Shape;
use crate::params::{MarkerParams, SurrogateParams};
use crate::rim::RimEllipse;

/// World (Z up) → mocap (Y up): `(x, y, z)` ↦ `(y, z, x)`; see the module documentation.
pub fn mocap_from_world(p: [f64; 3]) -> [f64; 3] {
    [p[1], p[2], p[0]]
}

/// Where the markers are stuck on this bag (fixed for an episode).
#[derive(Debug, Clone, PartialEq)]
pub struct MarkerLayout {
    /// Rim markers: parametric angle on the rim ellipse (rad).
    pub rim: Vec<f64>,
    /// Inside-rim markers: (angle, inset m, drop m).
    pub inside: Vec<(f64, f64, f64)>,
    /// Bottom markers: (angle, radius fraction in [0.5, 1] of the bottom ellipse).
    pub bottom: Vec<(f64, f64)>,
}

fn draw_in(rng: &mut ChaCha8Rng, [lo, hi]: [f64; 2]) -> f64 {
    if hi > lo {
        rng.random_range(lo..hi)
    } else {
        lo
    }
}

impl MarkerLayout {
    /// Draws a layout for the marker parameters.
    pub fn draw(m: &MarkerParams, rng: &mut ChaCha8Rng) -> Self {
        let even = |i: usize, n: usize, rng: &mut ChaCha8Rng| {
            let jitter = if m.angle_jitter > 0.0 {
                rng.random_range(-m.angle_jitter..m.angle_jitter)
            } else {
                0.0
            };
            (i as f64 + jitter) * TAU / n as f64
        };
        let rim = (0..m.rim).map(|i| even(i, m.rim, rng)).collect();
        let inside = (0..m.inside_rim)
            .map(|i| {
                // Offset by half a spacing from the rim markers, so none sits right under one.
                let angle = even(i, m.inside_rim, rng) + 0.5 * TAU / m.inside_rim as f64;
                let inset = draw_in(rng, m.inside_inset_m);
                let drop = draw_in(rng, m.inside_drop_m);
                (angle, inset, drop)
            })
            .collect();
        let bottom = (0..m.bottom)
            .map(|i| {
                let angle = even(i, m.bottom, rng);
                (angle, rng.random_range(0.5..1.0))
            })
            .collect();
        MarkerLayout {
            rim,
            inside,
            bottom,
        }
    }
}

/// Which group a placed marker belongs to (occlusion differs by group).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MarkerKind {
    Rim,
    Inside,
    Bottom,
}

/// The bag's geometry for one state: rim centre (world, m), rim ellipse, bottom depth and
/// ellipse.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BagGeometry {
    /// The rim's centre: the midpoint of the two TCPs (world, m).
    pub centre: [f64; 3],
    /// The rim ellipse.
    pub rim: RimEllipse,
    /// How far the bottom hangs below the rim (m): `h · e · (1 − c/2)`.
    pub bottom_depth_m: f64,
    /// The bottom ellipse's scale relative to the rim: `bottom_scale · (1 − c/2)`.
    pub bottom_scale: f64,
}

impl BagGeometry {
    /// The geometry for a state (`distance_m` already within the bag's range).
    pub fn new(params: &SurrogateParams, shape: Shape, centre: [f64; 3], distance_m: f64) -> Self {
        let pulled_in = 1.0 - 0.5 * shape.crumple;
        BagGeometry {
            centre,
            rim: RimEllipse::new(
                distance_m,
                params.perimeter_m(),
                shape.openness,
                params.shut_gap_m,
            ),
            bottom_depth_m: params.depth_m * shape.extension * pulled_in,
            bottom_scale: params.markers.bottom_scale * pulled_in,
        }
    }
}

/// Every marker of `layout` at its noise-free world position for `geometry`, in layout order
/// (rim, inside-rim, bottom), calling `emit` for each.
pub fn place(layout: &MarkerLayout, g: &BagGeometry, mut emit: impl FnMut(MarkerKind, [f64; 3])) {
    let [cx, cy, cz] = g.centre;
    let (a, b) = (g.rim.a, g.rim.b_eff);
    for &t in &layout.rim {
        emit(MarkerKind::Rim, [cx + a * t.cos(), cy + b * t.sin(), cz]);
    }
    for &(t, inset, drop) in &layout.inside {
        // A scaled copy of the rim, `inset` inwards along its long axis: always inside it.
        let k = 1.0 - inset / a;
        emit(
            MarkerKind::Inside,
            [cx + k * a * t.cos(), cy + k * b * t.sin(), cz - drop],
        );
    }
    for &(t, r) in &layout.bottom {
        let k = g.bottom_scale * r;
        emit(
            MarkerKind::Bottom,
            [
                cx + k * a * t.cos(),
                cy + k * b * t.sin(),
                cz - g.bottom_depth_m,
            ],
        );
    }
}

/// One frame: the markers of `layout` for `geometry`, with noise, occlusion and outliers from
/// `rng`, in the mocap frame, appended to `out`. The number of draws does not depend on the
/// state, so two bags with the same seed stay in step whatever their states.
pub fn render_frame(
    params: &SurrogateParams,
    layout: &MarkerLayout,
    g: &BagGeometry,
    openness: f64,
    rng: &mut ChaCha8Rng,
    out: &mut Vec<[f64; 3]>,
) {
    let m = &params.markers;
    // validate() keeps noise_m finite and >= 0, for which Normal::new cannot fail.
    let noise = Normal::new(0.0, m.noise_m).ok();
    let inside_hidden = m.occlusion + m.inside_occlusion_when_shut * (1.0 - openness);
    place(layout, g, |kind, p| {
        let hide = match kind {
            MarkerKind::Inside => inside_hidden,
            MarkerKind::Rim | MarkerKind::Bottom => m.occlusion,
        };
        let hidden = rng.random::<f64>() < hide;
        let mut q = p;
        for v in &mut q {
            *v += noise.map_or(0.0, |n| n.sample(rng));
        }
        if !hidden {
            out.push(mocap_from_world(q));
        }
    });
    // One uniform for "is there an outlier", and always three more for where it would be.
    let has_outlier = rng.random::<f64>() < m.outlier;
    let direction = rng.random_range(0.0..TAU);
    let distance = params.width_m * rng.random_range(1.5..2.5);
    let height = rng.random::<f64>();
    if has_outlier {
        let [cx, cy, cz] = g.centre;
        let top = cz + 0.05;
        let bottom = cz - g.bottom_depth_m - 0.05;
        out.push(mocap_from_world([
            cx + distance * direction.cos(),
            cy + distance * direction.sin(),
            bottom + height * (top - bottom),
        ]));
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn the_mocap_frame_is_the_inverse_of_the_metrics_axis_swap() {
        let swap = bilbo_metrics::RigidTransform::BILBO_AXIS_SWAP;
        for p in [[1.0, 2.0, 3.0], [-0.3, 0.7, 1.1]] {
            assert_eq!(swap.apply(mocap_from_world(p)), p);
        }
        // Up in the world is +y in the mocap frame.
        assert_eq!(mocap_from_world([0.0, 0.0, 1.0]), [0.0, 1.0, 0.0]);
    }

    #[test]
    fn inside_markers_are_inside_and_below_the_rim() {
        let params = crate::params::default_params("A").unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let layout = MarkerLayout::draw(&params.markers, &mut rng);
        let shape = Shape {
            crumple: 0.0,
            openness: 0.8,
            extension: 1.0,
        };
        let g = BagGeometry::new(&params, shape, [0.0, 0.0, 0.5], 0.3);
        place(&layout, &g, |kind, p| {
            let r = (p[0] / g.rim.a).powi(2) + (p[1] / g.rim.b_eff).powi(2);
            match kind {
                MarkerKind::Rim => assert!((r - 1.0).abs() < 1e-12 && p[2] == 0.5),
                MarkerKind::Inside => assert!(r < 1.0 && p[2] <= 0.49 && p[2] >= 0.48),
                MarkerKind::Bottom => assert!(r < 1.0 && p[2] < 0.5 - 0.3),
            }
        });
    }
}
