//! The checks every live or replayed marker frame passes before a mocap source publishes it.
//!
//! A source knows why a frame is bad (a NaN in a datagram, a file with more markers than a
//! frame holds), so it rejects the frame there, counts it and says why, instead of putting
//! garbage on the wire for perception to trip over. Perception checks again (it trusts no
//! shared-memory sample); the limits are parameters so that this crate does not depend on the
//! wire crate, and the binaries pass the wire's own bounds.

/// The limits a frame must respect.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrameLimits {
    /// Most markers one published frame may hold (the wire frame's capacity).
    pub max_markers: usize,
    /// Largest plausible |coordinate| (m). A bigger one is a unit mix-up (Motive streaming in
    /// millimetres) or garbage, never a marker.
    pub max_abs_coordinate_m: f64,
}

/// Why a frame's points cannot be published.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum FrameDefect {
    /// More markers than a frame holds.
    #[error("{count} markers, at most {max} fit a frame")]
    TooManyMarkers {
        /// Markers in the frame.
        count: usize,
        /// [`FrameLimits::max_markers`].
        max: usize,
    },
    /// A NaN or infinite coordinate.
    #[error("marker {marker} has a non-finite {axis} coordinate ({value})")]
    NonFinite {
        /// Index of the marker in the frame.
        marker: usize,
        /// "x", "y" or "z".
        axis: &'static str,
        /// The value.
        value: f64,
    },
    /// A coordinate beyond [`FrameLimits::max_abs_coordinate_m`].
    #[error("marker {marker} {axis} = {value} m is beyond ±{limit_m} m (wrong unit or garbage)")]
    AbsurdCoordinate {
        /// Index of the marker in the frame.
        marker: usize,
        /// "x", "y" or "z".
        axis: &'static str,
        /// The value (m).
        value: f64,
        /// The limit (m).
        limit_m: f64,
    },
}

const AXES: [&str; 3] = ["x", "y", "z"];

/// Checks the marker count and every coordinate; the first defect found is returned.
pub fn check_points(points: &[[f64; 3]], limits: &FrameLimits) -> Result<(), FrameDefect> {
    if points.len() > limits.max_markers {
        return Err(FrameDefect::TooManyMarkers {
            count: points.len(),
            max: limits.max_markers,
        });
    }
    for (marker, p) in points.iter().enumerate() {
        for (axis, &value) in AXES.iter().zip(p) {
            if !value.is_finite() {
                return Err(FrameDefect::NonFinite {
                    marker,
                    axis,
                    value,
                });
            }
            if value.abs() > limits.max_abs_coordinate_m {
                return Err(FrameDefect::AbsurdCoordinate {
                    marker,
                    axis,
                    value,
                    limit_m: limits.max_abs_coordinate_m,
                });
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    const LIMITS: FrameLimits = FrameLimits {
        max_markers: 3,
        max_abs_coordinate_m: 10.0,
    };

    #[test]
    fn good_points_pass_and_each_defect_is_named() {
        assert_eq!(check_points(&[], &LIMITS), Ok(()));
        assert_eq!(
            check_points(&[[1.0, -10.0, 10.0], [0.0; 3]], &LIMITS),
            Ok(())
        );
        assert_eq!(
            check_points(&[[0.0; 3]; 4], &LIMITS),
            Err(FrameDefect::TooManyMarkers { count: 4, max: 3 })
        );
        match check_points(&[[0.0; 3], [0.0, f64::NAN, 0.0]], &LIMITS) {
            Err(FrameDefect::NonFinite {
                marker: 1,
                axis: "y",
                value,
            }) => assert!(value.is_nan()),
            other => panic!("{other:?}"),
        }
        assert!(matches!(
            check_points(&[[0.0, 0.0, f64::INFINITY]], &LIMITS),
            Err(FrameDefect::NonFinite { axis: "z", .. })
        ));
        assert_eq!(
            check_points(&[[0.0; 3], [0.0; 3], [-1500.0, 0.0, 0.0]], &LIMITS),
            Err(FrameDefect::AbsurdCoordinate {
                marker: 2,
                axis: "x",
                value: -1500.0,
                limit_m: 10.0
            })
        );
    }
}
