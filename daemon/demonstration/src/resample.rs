//! Resampling a pose path to another rate (the controller's 1 kHz).
//!
//! Output times are t_j = j / rate_out for j = 0..=⌊T·rate_out⌋, T = (n − 1) / rate_in: the
//! first sample is kept, and the last one too whenever T·rate_out is a whole number (5 s of
//! 120 Hz demonstration → 5001 samples at 1 kHz, as the authors' trajectories).
//!
//! Positions: natural cubic spline (C², so the joint-space path after IK has continuous
//! accelerations; linear interpolation would put acceleration impulses at every 120 Hz knot).
//! Rotations: the same spline through the hemisphere-aligned quaternion components, then
//! normalised. This is chosen over slerp for the same reason: slerp between samples has a
//! piecewise-constant angular velocity, with steps at each knot. The normalised spline passes
//! through every sample, is smooth, and keeps a rotation about one fixed axis about that axis
//! (its components stay in the span of (1, 0) and (0, axis)).

use crate::error::DemonstrationError;
use crate::smoothing::hemisphere_aligned;
use crate::spline::NaturalCubicSpline;
use bilbo_mocap::Pose;
use nalgebra::{Quaternion, Translation3, UnitQuaternion, Vector3, Vector4};

/// The output sample count for `n` input samples (see the module documentation).
pub fn resampled_len(n: usize, rate_in: f64, rate_out: f64) -> usize {
    if n == 0 {
        return 0;
    }
    let duration = (n - 1) as f64 / rate_in;
    // A relative tolerance so that 5.0 s · 1000 Hz is 5000, not 4999.999.
    (duration * rate_out * (1.0 + 1e-12)).floor() as usize + 1
}

fn check_rates(n: usize, rate_in: f64, rate_out: f64) -> Result<(), DemonstrationError> {
    for (field, rate) in [("rate_in", rate_in), ("resampling.rate_hz", rate_out)] {
        if !(rate.is_finite() && rate > 0.0) {
            return Err(DemonstrationError::InvalidConfig {
                field,
                reason: format!("{rate} Hz is not a positive rate"),
            });
        }
    }
    if n < 2 {
        return Err(DemonstrationError::TooFewSamples {
            step: "resample",
            found: n,
            needed: 2,
        });
    }
    Ok(())
}

/// One signal at `rate_in` → `rate_out` by natural cubic spline.
pub fn resample_scalar(
    values: &[f64],
    rate_in: f64,
    rate_out: f64,
) -> Result<Vec<f64>, DemonstrationError> {
    check_rates(values.len(), rate_in, rate_out)?;
    let spline = NaturalCubicSpline::new(values, 1.0 / rate_in);
    Ok((0..resampled_len(values.len(), rate_in, rate_out))
        .map(|j| spline.eval(j as f64 / rate_out))
        .collect())
}

/// A pose path at `rate_in` → `rate_out` (see the module documentation).
pub fn resample(
    poses: &[Pose],
    rate_in: f64,
    rate_out: f64,
) -> Result<Vec<Pose>, DemonstrationError> {
    check_rates(poses.len(), rate_in, rate_out)?;
    let quats = hemisphere_aligned(poses.iter().map(|p| p.rotation));
    let position: Vec<Vec<f64>> = (0..3)
        .map(|k| {
            let column: Vec<f64> = poses.iter().map(|p| p.translation.vector[k]).collect();
            resample_scalar(&column, rate_in, rate_out)
        })
        .collect::<Result<_, _>>()?;
    let component: Vec<Vec<f64>> = (0..4)
        .map(|k| {
            let column: Vec<f64> = quats.iter().map(|q| q[k]).collect();
            resample_scalar(&column, rate_in, rate_out)
        })
        .collect::<Result<_, _>>()?;
    (0..position[0].len())
        .map(|j| {
            let q = Quaternion::from(Vector4::new(
                component[0][j],
                component[1][j],
                component[2][j],
                component[3][j],
            ));
            let norm = q.norm();
            if norm.is_nan() || norm <= 1e-9 {
                return Err(DemonstrationError::NonFinite {
                    what: format!("resampled quaternion at sample {j} (norm {norm})"),
                });
            }
            Ok(Pose::from_parts(
                Translation3::from(Vector3::new(position[0][j], position[1][j], position[2][j])),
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
    fn five_seconds_at_120_hz_give_5001_samples_at_1_khz() {
        assert_eq!(resampled_len(601, 120.0, 1000.0), 5001);
        assert_eq!(resampled_len(2, 120.0, 1000.0), 9); // 8.33 ms: 0..=8 ms
    }

    #[test]
    fn a_rotation_about_one_axis_stays_about_it_and_the_samples_are_kept() {
        let axis = Vector3::x_axis();
        let poses: Vec<Pose> = (0..121)
            .map(|i| {
                let t = i as f64 / 120.0;
                Pose::from_parts(
                    Translation3::new(t, t * t, 0.0),
                    UnitQuaternion::from_axis_angle(&axis, 2.5 * (3.0 * t).sin()),
                )
            })
            .collect();
        let out = resample(&poses, 120.0, 1000.0).unwrap();
        assert_eq!(out.len(), 1001);
        for p in &out {
            if let Some(a) = p.rotation.axis() {
                assert!(a.dot(&axis).abs() > 1.0 - 1e-12);
            }
        }
        // Every 120 Hz sample that falls on the 1 kHz grid (every 25 ms = 3 samples) is kept.
        for i in (0..121).step_by(3) {
            let j = i * 25 / 3;
            assert!((out[j].translation.vector - poses[i].translation.vector).norm() < 1e-12);
            assert!(out[j].rotation.angle_to(&poses[i].rotation) < 1e-12);
        }
    }

    proptest! {
        /// Endpoints are preserved, whatever the data, when the duration fits the output grid.
        #[test]
        fn endpoints_are_preserved(values in proptest::collection::vec(-5.0..5.0f64, 2..200)) {
            let out = resample_scalar(&values, 100.0, 1000.0).unwrap();
            prop_assert_eq!(out.len(), (values.len() - 1) * 10 + 1);
            prop_assert!((out[0] - values[0]).abs() < 1e-12);
            prop_assert!((out[out.len() - 1] - values[values.len() - 1]).abs() < 1e-9);
        }
    }
}
