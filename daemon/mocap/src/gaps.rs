//! The gap rule: what a reader does with frames in which a rigid body was not tracked
//! (Motive writes empty cells for them).
//!
//! 1. **Ends.** Frames at the start or end in which *any* requested body is missing are trimmed
//!    by default ([`EdgeRule::Trim`]): a take usually starts before and ends after the hands are
//!    in view, and nothing can be interpolated there. [`EdgeRule::Reject`] makes them an error.
//!    The trimmed counts are kept in [`crate::Provenance`].
//! 2. **Interior gaps** of at most [`GapRule::max_gap_frames`] frames (default 12, i.e. 0.1 s at
//!    120 Hz: shorter than the 35-sample smoothing window the demonstration pipeline applies, so
//!    a filled gap cannot shape the motion) are filled by linear interpolation of the position and
//!    slerp of the rotation between the neighbouring tracked frames. Each filled gap is listed in
//!    [`crate::Provenance::filled_gaps`].
//! 3. **Longer interior gaps** are an error naming the body, the first missing frame and the gap
//!    length: a hand lost for longer than that during a fling cannot be reconstructed honestly.

use crate::recording::{FilledGap, Pose, RigidBodyRecording};
use nalgebra::Translation3;

/// Default longest interpolated gap: 12 frames (0.1 s at 120 Hz).
pub const DEFAULT_MAX_GAP_FRAMES: usize = 12;

/// What to do with frames missing at the start or end of the recording.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EdgeRule {
    /// Drop them (counted in the provenance).
    Trim,
    /// Fail with [`crate::ErrorKind::MissingAtEdge`].
    Reject,
}

/// How missing frames are handled; see the module documentation.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct GapRule {
    pub max_gap_frames: usize,
    pub edges: EdgeRule,
}

impl Default for GapRule {
    fn default() -> Self {
        GapRule {
            max_gap_frames: DEFAULT_MAX_GAP_FRAMES,
            edges: EdgeRule::Trim,
        }
    }
}

/// Why the rule failed. Indices are into the frames *as read* (before trimming), so a reader can
/// turn them into file lines.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) enum GapFailure {
    NeverTracked {
        body: usize,
    },
    MissingAtEdge {
        body: usize,
        first_index: usize,
        frames: usize,
    },
    GapTooLong {
        body: usize,
        first_index: usize,
        frames: usize,
    },
}

/// Applies the rule in place: trims the ends, fills the short gaps, records both in the
/// provenance. On success every frame of every body is `Some`.
pub(crate) fn apply_gap_rule(
    recording: &mut RigidBodyRecording,
    rule: &GapRule,
) -> Result<(), GapFailure> {
    let n = recording.frame_count();
    if recording.bodies.is_empty() || n == 0 {
        return Ok(());
    }
    for (b, body) in recording.bodies.iter().enumerate() {
        if body.frames.iter().all(Option::is_none) {
            return Err(GapFailure::NeverTracked { body: b });
        }
        if rule.edges == EdgeRule::Reject {
            let leading = body.frames.iter().take_while(|p| p.is_none()).count();
            if leading > 0 {
                return Err(GapFailure::MissingAtEdge {
                    body: b,
                    first_index: 0,
                    frames: leading,
                });
            }
            let trailing = body.frames.iter().rev().take_while(|p| p.is_none()).count();
            if trailing > 0 {
                return Err(GapFailure::MissingAtEdge {
                    body: b,
                    first_index: n - trailing,
                    frames: trailing,
                });
            }
        }
    }
    // The kept range runs from the first to the last frame in which every body is tracked.
    let all_tracked = |i: usize| recording.bodies.iter().all(|b| b.frames[i].is_some());
    let first = (0..n).find(|&i| all_tracked(i));
    let last = (0..n).rev().find(|&i| all_tracked(i));
    let (Some(first), Some(last)) = (first, last) else {
        // No frame has all bodies: nothing is kept (the reader reports too few frames).
        for body in &mut recording.bodies {
            body.frames.clear();
        }
        recording.provenance.trimmed_leading = n;
        return Ok(());
    };
    // Interior gaps, found on the untrimmed indices so errors point at the file's lines. Inside
    // [first, last] both neighbours of a gap are tracked, since frames first and last are.
    let mut filled = Vec::new();
    for (b, body) in recording.bodies.iter_mut().enumerate() {
        let mut i = first;
        while i <= last {
            if body.frames[i].is_some() {
                i += 1;
                continue;
            }
            let start = i;
            while body.frames[i].is_none() {
                i += 1;
            }
            let len = i - start;
            if len > rule.max_gap_frames {
                return Err(GapFailure::GapTooLong {
                    body: b,
                    first_index: start,
                    frames: len,
                });
            }
            if let (Some(before), Some(after)) = (body.frames[start - 1], body.frames[i]) {
                for k in 0..len {
                    let t = (k + 1) as f64 / (len + 1) as f64;
                    body.frames[start + k] = Some(interpolate(&before, &after, t));
                }
            }
            filled.push(FilledGap {
                body: body.name.clone(),
                first_index: start - first,
                frames: len,
            });
        }
    }
    for body in &mut recording.bodies {
        body.frames = body.frames[first..=last].to_vec();
    }
    recording.first_frame_number += first as u64;
    recording.provenance.trimmed_leading = first;
    recording.provenance.trimmed_trailing = n - 1 - last;
    recording.provenance.filled_gaps = filled;
    Ok(())
}

/// Linear position, slerp rotation (shortest arc; nalgebra flips the sign of `b` if needed).
pub(crate) fn interpolate(a: &Pose, b: &Pose, t: f64) -> Pose {
    let p = a.translation.vector.lerp(&b.translation.vector, t);
    // After the sign flip the two quaternions are at most 90° apart in 4-D, where
    // try_slerp always succeeds; the fallback is unreachable.
    let r = a
        .rotation
        .try_slerp(&b.rotation, t, 1e-12)
        .unwrap_or(a.rotation);
    Pose::from_parts(Translation3::from(p), r)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::recording::{Provenance, RigidBodyTrack};
    use nalgebra::{UnitQuaternion, Vector3};

    fn pose(x: f64, angle: f64) -> Pose {
        Pose::from_parts(
            Translation3::new(x, 0.0, 0.0),
            UnitQuaternion::from_axis_angle(&Vector3::z_axis(), angle),
        )
    }

    fn recording(frames: Vec<Option<Pose>>) -> RigidBodyRecording {
        RigidBodyRecording {
            rate_hz: 120.0,
            first_frame_number: 0,
            bodies: vec![RigidBodyTrack {
                name: "hand".into(),
                frames,
            }],
            provenance: Provenance::default(),
        }
    }

    #[test]
    fn a_short_gap_is_interpolated_linearly_and_by_slerp() {
        let mut r = recording(vec![
            Some(pose(0.0, 0.0)),
            None,
            None,
            None,
            Some(pose(4.0, 0.8)),
        ]);
        apply_gap_rule(&mut r, &GapRule::default()).unwrap();
        let poses = r.bodies[0].complete_poses().unwrap();
        for (k, p) in poses.iter().enumerate() {
            assert!((p.translation.x - k as f64).abs() < 1e-12);
            assert!((p.rotation.angle() - 0.2 * k as f64).abs() < 1e-12);
        }
        assert_eq!(
            r.provenance.filled_gaps,
            vec![FilledGap {
                body: "hand".into(),
                first_index: 1,
                frames: 3
            }]
        );
    }

    #[test]
    fn a_gap_one_frame_longer_than_the_rule_is_rejected() {
        let mut frames = vec![Some(pose(0.0, 0.0))];
        frames.extend(std::iter::repeat_n(None, 13));
        frames.push(Some(pose(1.0, 0.0)));
        let mut r = recording(frames.clone());
        let err = apply_gap_rule(&mut r, &GapRule::default()).unwrap_err();
        assert_eq!(
            err,
            GapFailure::GapTooLong {
                body: 0,
                first_index: 1,
                frames: 13
            }
        );
        // Twelve is still filled.
        frames.remove(1);
        let mut r = recording(frames);
        apply_gap_rule(&mut r, &GapRule::default()).unwrap();
    }

    #[test]
    fn missing_ends_are_trimmed_or_rejected() {
        let frames = vec![None, Some(pose(1.0, 0.0)), Some(pose(2.0, 0.0)), None, None];
        let mut r = recording(frames.clone());
        apply_gap_rule(&mut r, &GapRule::default()).unwrap();
        assert_eq!(r.frame_count(), 2);
        assert_eq!(r.first_frame_number, 1);
        assert_eq!(r.provenance.trimmed_leading, 1);
        assert_eq!(r.provenance.trimmed_trailing, 2);
        let mut r = recording(frames);
        let rule = GapRule {
            edges: EdgeRule::Reject,
            ..GapRule::default()
        };
        assert_eq!(
            apply_gap_rule(&mut r, &rule).unwrap_err(),
            GapFailure::MissingAtEdge {
                body: 0,
                first_index: 0,
                frames: 1
            }
        );
    }

    #[test]
    fn a_body_never_tracked_is_an_error() {
        let mut r = recording(vec![None, None]);
        assert_eq!(
            apply_gap_rule(&mut r, &GapRule::default()).unwrap_err(),
            GapFailure::NeverTracked { body: 0 }
        );
    }
}
