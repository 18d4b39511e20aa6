//! Bag volume: the volume of the 3-D convex hull of all filtered markers (rim, inside-rim and
//! bottom), as BILBO computes it with `scipy.spatial.ConvexHull(points3d).volume`.

use parry3d_f64::math::Vector;
use parry3d_f64::transformation::{ConvexHullError, try_convex_hull};

/// A hull whose volume is below this fraction of its bounding-box diagonal cubed is flat. parry
/// returns a two-sided zero-thickness hull for coplanar input (where Qhull raises), whose signed
/// volume is rounding noise; a real bag is 1e-2 of its diagonal cubed or more.
const FLAT_RELATIVE_VOLUME: f64 = 1e-9;

/// Why there is no volume.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum NoVolume {
    /// Fewer than 4 points, or all of them (nearly) coplanar.
    Flat,
    /// parry reported an internal failure on a cloud that is not flat.
    AlgorithmError,
}

/// The hull volume in m³.
pub(crate) fn hull_volume_m3(points: &[[f64; 3]]) -> Result<f64, NoVolume> {
    if points.len() < 4 {
        return Err(NoVolume::Flat);
    }
    // Centre the cloud: the hull is translation invariant, and the triple products below lose
    // less to cancellation near the origin.
    let n = points.len() as f64;
    let c = points.iter().fold([0.0; 3], |acc, p| {
        [acc[0] + p[0] / n, acc[1] + p[1] / n, acc[2] + p[2] / n]
    });
    let centred: Vec<Vector> = points
        .iter()
        .map(|p| Vector::new(p[0] - c[0], p[1] - c[1], p[2] - c[2]))
        .collect();
    // parry's quickhull still contains internal `assert!`s on its topology bookkeeping (e.g.
    // "not overwriting a valid link") that float rounding could in principle reach on a
    // pathological cloud. No test or fuzz run has hit one, but the perception process must keep
    // publishing, so a panic in there is caught and reported like any other hull failure (the
    // panic hook still prints it to stderr, which is what we want to see in the logs).
    let (vertices, triangles) = match std::panic::catch_unwind(|| try_convex_hull(&centred)) {
        Ok(Ok(hull)) => hull,
        Ok(Err(ConvexHullError::MissingSupportPoint | ConvexHullError::IncompleteInput)) => {
            return Err(NoVolume::Flat);
        }
        Ok(Err(_)) | Err(_) => return Err(NoVolume::AlgorithmError),
    };
    let mut six_v = 0.0;
    for t in &triangles {
        let [a, b, c] = t.map(|i| vertices[i as usize]);
        six_v += a.dot(b.cross(c));
    }
    let volume = six_v.abs() / 6.0;
    let (lo, hi) = centred.iter().fold(
        (
            Vector::splat(f64::INFINITY),
            Vector::splat(f64::NEG_INFINITY),
        ),
        |(lo, hi), p| (lo.min(*p), hi.max(*p)),
    );
    let diagonal = (hi - lo).length();
    if volume.is_nan() || volume <= FLAT_RELATIVE_VOLUME * diagonal * diagonal * diagonal {
        return Err(NoVolume::Flat);
    }
    Ok(volume)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unit_cube_and_tetrahedron() {
        let mut cube = Vec::new();
        for i in 0..8 {
            cube.push([(i & 1) as f64, ((i >> 1) & 1) as f64, ((i >> 2) & 1) as f64]);
        }
        cube.push([0.5, 0.5, 0.5]); // interior point
        assert!((hull_volume_m3(&cube).unwrap() - 1.0).abs() < 1e-14);
        let tet = [[0.0; 3], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
        assert!((hull_volume_m3(&tet).unwrap() - 1.0 / 6.0).abs() < 1e-15);
    }

    #[test]
    fn flat_and_tiny_inputs_are_flat_not_errors() {
        let coplanar = [
            [0.0, 0.5, 0.0],
            [1.0, 0.5, 0.0],
            [0.0, 0.5, 1.0],
            [1.0, 0.5, 1.0],
            [0.3, 0.5, 0.6],
        ];
        assert_eq!(hull_volume_m3(&coplanar), Err(NoVolume::Flat));
        assert_eq!(hull_volume_m3(&coplanar[..3]), Err(NoVolume::Flat));
        let same = [[0.2, 0.3, 0.4]; 6];
        assert_eq!(hull_volume_m3(&same), Err(NoVolume::Flat));
        let collinear: Vec<[f64; 3]> = (0..6).map(|i| [i as f64 * 0.1, 0.0, 0.0]).collect();
        assert_eq!(hull_volume_m3(&collinear), Err(NoVolume::Flat));
    }
}
