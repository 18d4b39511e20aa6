//! Gaussian smoothing exactly as MATLAB's `smoothdata(x, "gaussian", window)`, which the authors
//! applied to the Cartesian demonstration with a window of 35 samples (`generateJointDemo.m`).
//!
//! MATLAB's definition (MathWorks staff answer 406563): the Gaussian's standard deviation is
//! **window / 5**, the weights are normalised to sum to 1, and near the ends the window is
//! truncated and the remaining weights renormalised. At 120 Hz a 35-sample window is σ = 7
//! samples = 58 ms. Odd windows are centred; MATLAB centres an even window between two samples,
//! which this port does not reproduce, so even windows are rejected.
//!
//! Poses: positions are smoothed per coordinate. Rotations are smoothed as the authors did,
//! per quaternion component and renormalised, after making consecutive quaternions lie in the
//! same hemisphere (q and −q are the same rotation; a sign flip would otherwise average to
//! zero). The normalised weighted mean is the standard approximation of a rotation average for
//! nearby rotations, and it keeps a rotation about one fixed axis about that axis.

use crate::error::DemonstrationError;
use bilbo_mocap::Pose;
use nalgebra::{Quaternion, Translation3, UnitQuaternion, Vector3, Vector4};

/// The authors' window: 35 samples at 120 Hz.
pub const AUTHORS_WINDOW_SAMPLES: usize = 35;

/// The normalised Gaussian weights for offsets −h..=h (h = window / 2), σ = window / 5.
fn kernel(window: usize) -> Vec<f64> {
    let half = (window / 2) as i64;
    let sigma = window as f64 / 5.0;
    (-half..=half)
        .map(|j| (-0.5 * (j as f64 / sigma).powi(2)).exp())
        .collect()
}

fn check_window(window: usize) -> Result<(), DemonstrationError> {
    if window == 0 || window.is_multiple_of(2) {
        return Err(DemonstrationError::InvalidConfig {
            field: "smoothing.window_samples",
            reason: format!(
                "{window} must be odd and positive (MATLAB centres even windows between samples)"
            ),
        });
    }
    Ok(())
}

/// `smoothdata(values, "gaussian", window)` for one signal.
pub fn gaussian_smooth_scalar(
    values: &[f64],
    window: usize,
) -> Result<Vec<f64>, DemonstrationError> {
    check_window(window)?;
    let weights = kernel(window);
    let half = window / 2;
    let n = values.len();
    Ok((0..n)
        .map(|i| {
            let lo = i.saturating_sub(half);
            let hi = (i + half).min(n.saturating_sub(1));
            let (mut sum, mut total) = (0.0, 0.0);
            for (k, value) in values.iter().enumerate().take(hi + 1).skip(lo) {
                let w = weights[k + half - i];
                sum += w * value;
                total += w;
            }
            sum / total
        })
        .collect())
}

/// Quaternions with each one's sign chosen to agree with its predecessor's.
pub fn hemisphere_aligned(
    rotations: impl IntoIterator<Item = UnitQuaternion<f64>>,
) -> Vec<Vector4<f64>> {
    let mut out: Vec<Vector4<f64>> = Vec::new();
    for q in rotations {
        let mut c = q.into_inner().coords;
        if let Some(prev) = out.last()
            && prev.dot(&c) < 0.0
        {
            c = -c;
        }
        out.push(c);
    }
    out
}

/// Gaussian smoothing of positions and rotations (see the module documentation).
pub fn gaussian_smooth(poses: &[Pose], window: usize) -> Result<Vec<Pose>, DemonstrationError> {
    check_window(window)?;
    let quats = hemisphere_aligned(poses.iter().map(|p| p.rotation));
    let mut positions: [Vec<f64>; 3] = Default::default();
    let mut components: [Vec<f64>; 4] = Default::default();
    for k in 0..3 {
        let column: Vec<f64> = poses.iter().map(|p| p.translation.vector[k]).collect();
        positions[k] = gaussian_smooth_scalar(&column, window)?;
    }
    for k in 0..4 {
        let column: Vec<f64> = quats.iter().map(|q| q[k]).collect();
        components[k] = gaussian_smooth_scalar(&column, window)?;
    }
    (0..poses.len())
        .map(|i| {
            let q = Quaternion::from(Vector4::new(
                components[0][i],
                components[1][i],
                components[2][i],
                components[3][i],
            ));
            let norm = q.norm();
            if norm.is_nan() || norm <= 1e-9 {
                return Err(DemonstrationError::NonFinite {
                    what: format!("smoothed quaternion at sample {i} (norm {norm})"),
                });
            }
            Ok(Pose::from_parts(
                Translation3::from(Vector3::new(
                    positions[0][i],
                    positions[1][i],
                    positions[2][i],
                )),
                UnitQuaternion::new_unchecked(q / norm),
            ))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn matches_matlab_smoothdata_gaussian() {
        // MATLAB R2017a, from the MathWorks answer that states the definition:
        // smoothdata(g, 'gaussian', 5), printed to 4 decimals.
        let g = [
            0.27, -0.13, 0.3, -0.1, -0.12, -0.01, -0.21, -0.13, -0.11, -0.05, -0.26, 0.04,
        ];
        let want = [
            0.1330, 0.0861, 0.0728, -0.0039, -0.0703, -0.0971, -0.1313, -0.1338, -0.1139, -0.1154,
            -0.1196, -0.0715,
        ];
        let got = gaussian_smooth_scalar(&g, 5).unwrap();
        for (a, b) in got.iter().zip(want) {
            assert!((a - b).abs() < 5e-5, "{got:?}");
        }
    }

    #[test]
    fn even_or_zero_windows_are_rejected() {
        assert!(gaussian_smooth_scalar(&[1.0, 2.0], 4).is_err());
        assert!(gaussian_smooth_scalar(&[1.0, 2.0], 0).is_err());
    }

    #[test]
    fn a_sign_flipped_quaternion_does_not_disturb_the_smoothing() {
        let q = UnitQuaternion::from_axis_angle(&Vector3::y_axis(), 0.4);
        let flipped = UnitQuaternion::new_unchecked(-q.into_inner());
        let poses: Vec<Pose> = (0..20)
            .map(|i| {
                Pose::from_parts(
                    Translation3::identity(),
                    if i % 3 == 0 { flipped } else { q },
                )
            })
            .collect();
        let s = gaussian_smooth(&poses, 35).unwrap();
        for p in s {
            assert!(p.rotation.angle_to(&q) < 1e-12);
        }
    }

    proptest! {
        /// Smoothing a constant gives the constant; smoothing keeps values within their range.
        #[test]
        fn constants_stay_and_values_stay_in_range(c in -10.0..10.0f64, n in 1usize..80, half in 0usize..20,
                                                  noise in proptest::collection::vec(-1.0..1.0f64, 80)) {
            let window = 2 * half + 1;
            let constant = vec![c; n];
            for v in gaussian_smooth_scalar(&constant, window).unwrap() {
                prop_assert!((v - c).abs() < 1e-12);
            }
            let noisy = &noise[..n];
            let (lo, hi) = noisy.iter().fold((f64::MAX, f64::MIN), |(a, b), &v| (a.min(v), b.max(v)));
            for v in gaussian_smooth_scalar(noisy, window).unwrap() {
                prop_assert!(v >= lo - 1e-12 && v <= hi + 1e-12);
            }
        }
    }
}
