//! Rim elongation from a PCA of the 2-D hull vertices (paper eq. E; `ROS_BagMetrics.py`).
//!
//! BILBO's elongation is *directed*: E = sqrt(λ2/λ1) < 1 when the major axis lies mostly along the
//! robot's x axis, sqrt(λ1/λ2) > 1 when it lies along y, so the refinement knows which way to pull.
//! AutoBag's elongation (as BILBO describes it) is the undirected ratio of the axes, ≥ 1.

use nalgebra::Matrix2;

/// Both elongations of one rim.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Elongation {
    /// BILBO's directed E.
    pub directed: f64,
    /// AutoBag-style sqrt(λ1/λ2) ≥ 1.
    pub undirected: f64,
}

/// PCA of `vertices` (sample covariance, n − 1; the normalisation cancels in the ratios, so this
/// equals sklearn's `explained_variance_`). `None` if the minor variance is not positive — or is
/// within rounding of zero relative to the major one (collinear vertices), where the ratio would
/// be floating-point noise rather than a shape.
pub(crate) fn pca_elongation(vertices: &[[f64; 2]]) -> Option<Elongation> {
    let n = vertices.len();
    if n < 3 {
        return None;
    }
    let nf = n as f64;
    let mean = vertices.iter().fold([0.0, 0.0], |acc, v| {
        [acc[0] + v[0] / nf, acc[1] + v[1] / nf]
    });
    let (mut sxx, mut sxy, mut syy) = (0.0, 0.0, 0.0);
    for v in vertices {
        let (dx, dy) = (v[0] - mean[0], v[1] - mean[1]);
        sxx += dx * dx;
        sxy += dx * dy;
        syy += dy * dy;
    }
    let d = (n - 1) as f64;
    let cov = Matrix2::new(sxx / d, sxy / d, sxy / d, syy / d);
    let eig = cov.symmetric_eigen();
    let (major, minor) = if eig.eigenvalues[0] >= eig.eigenvalues[1] {
        (0, 1)
    } else {
        (1, 0)
    };
    let (l1, l2) = (eig.eigenvalues[major], eig.eigenvalues[minor]);
    if l2.is_nan() || l2 <= l1 * f64::EPSILON {
        return None;
    }
    let v1x = eig.eigenvectors[(0, major)];
    let v2x = eig.eigenvectors[(0, minor)];
    // Tie (|v1.x| = |v2.x|, 45°) goes to the second branch, as in the Python `if/else`.
    let directed = if v1x.abs() > v2x.abs() {
        l2.sqrt() / l1.sqrt()
    } else {
        l1.sqrt() / l2.sqrt()
    };
    Some(Elongation {
        directed,
        undirected: l1.sqrt() / l2.sqrt(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ellipse(ax: f64, ay: f64, phi: f64) -> Vec<[f64; 2]> {
        (0..64)
            .map(|i| {
                let t = i as f64 * core::f64::consts::TAU / 64.0;
                let (x, y) = (ax * t.cos(), ay * t.sin());
                [
                    x * phi.cos() - y * phi.sin() + 0.6,
                    x * phi.sin() + y * phi.cos() - 0.1,
                ]
            })
            .collect()
    }

    #[test]
    fn directed_elongation_follows_the_major_axis() {
        let along_x = pca_elongation(&ellipse(0.2, 0.1, 0.0)).unwrap();
        assert!((along_x.directed - 0.5).abs() < 1e-12, "{along_x:?}");
        assert!((along_x.undirected - 2.0).abs() < 1e-12);
        let along_y = pca_elongation(&ellipse(0.1, 0.2, 0.0)).unwrap();
        assert!((along_y.directed - 2.0).abs() < 1e-12);
        // 30° off x is still "mostly along x".
        let diagonal = pca_elongation(&ellipse(0.2, 0.1, 0.5)).unwrap();
        assert!((diagonal.directed - 0.5).abs() < 1e-12);
    }

    #[test]
    fn collinear_is_undefined() {
        let line: Vec<[f64; 2]> = (0..5).map(|i| [i as f64, 2.0 * i as f64]).collect();
        assert!(pca_elongation(&line).is_none());
        assert!(pca_elongation(&line[..2]).is_none());
    }
}
