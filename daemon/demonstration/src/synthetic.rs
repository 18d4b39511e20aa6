//! A synthetic two-hand fling, shaped like the BILBO demonstration (`10l_bag_flip.csv`): the
//! embedded default demonstration of `bilboctl demo` and a test input, a deterministic function
//! of a few parameters.
//!
//! It is written as Motive would record it (Y up, metres, 120 Hz, rigid bodies `left_hand` and
//! `right_hand`, the hands near (2.3, 1.18, 2.39) m as in the real take, the person facing −z),
//! so it goes through exactly the reader's output path and the same pipeline.
//!
//! # The motion
//!
//! The key poses are read off the real take after the pipeline (world frame, smoothed): the
//! hands gather, swing forward *while rising*, are back near the start line at the top of the
//! lift, turn the wrists over the top, then come down fast, below and behind the start, and
//! settle there. As fractions of the duration (5 s by default; the real take's seconds):
//!
//! | phase | time | what the hands do |
//! |---|---|---|
//! | rest | 0–41 % (0–2.05 s) | still, `hand_separation_m` apart |
//! | gather | 41–50 % | come to 66 % of their rest distance, wrists cock back a little |
//! | swing up | 50–57 % | forward by 0.69 × `fling_amplitude_m` while rising to 46 % of `lift_height_m`, wrists cocked back 15 % of `wrist_rotation_deg`, then neutral |
//! | top | 57–64 % | up to `lift_height_m` at 61 % (3.05 s) while coming back over the start line; the wrists turn over the top to `wrist_rotation_deg` at 64 % |
//! | fling | 64–72 % | fast down to 15 % of the lift below the start and back by 0.31 × amplitude; wrists back to neutral; hands apart to 97 % |
//! | settle | 72–90 % | slightly low and behind the start, 88 % apart |
//! | rest | 90–100 % | still |
//!
//! Between the key poses each coordinate follows a quintic Hermite segment with Catmull-Rom
//! velocities and zero acceleration at the keys (zero velocity at the rest keys), so the path is
//! C² like a human motion, with no jumps in acceleration. A small rotation about the vertical
//! (`off_axis_wobble_deg`, mirrored between the hands, following the forward swing) rides on the wrist
//! turn, as a real wrist never turns about one axis only; the pipeline's rotation filter
//! removes it.
//!
//! # Why these numbers
//!
//! The defaults give the real take's size after the pipeline's smoothing — its lift, forward and
//! back swing and wrist turn (`docs/planner.md`, "The embedded synthetic fling", compares the
//! two) — so that the embedded demo flings like the paper's demonstration. The hands follow the
//! real take's shape rather than an idealised swing: they are never far forward at the top of the
//! lift with the wrists cocked back, a pose the real take never takes. Both arms' path IK passes
//! at full size, and Opt-DMP plans both arms at the demonstration's
//! duration; a test in `bilbo-surrogate` (`tests/calibration.rs`) plans it with the default
//! configuration. The hands rest 0.36 m apart: bag A's width less the authors' 2 cm
//! finger clearance (`gripper_distance_for_bag`), so the executed gripper distance is bag A's.

use crate::error::DemonstrationError;
use bilbo_mocap::{Pose, Provenance, RigidBodyRecording, RigidBodyTrack};
use nalgebra::{Translation3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

/// The fling's parameters; the defaults approximate the real take.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SyntheticFling {
    pub duration_s: f64,
    pub rate_hz: f64,
    /// Height of the top of the lift above the start, before smoothing (the real take's, after
    /// smoothing: 0.727 m).
    pub lift_height_m: f64,
    /// Forward-back range of the fling, before smoothing (the real take's, after smoothing:
    /// 0.418 m, 0.287 forward and 0.131 back).
    pub fling_amplitude_m: f64,
    /// Distance between the hands at rest (the gripper distance the robots start at).
    pub hand_separation_m: f64,
    /// Peak wrist turn about the lateral axis, before smoothing (the real take's: 130°).
    pub wrist_rotation_deg: f64,
    /// Peak rotation about the vertical riding on the flick (removed by the filter).
    pub off_axis_wobble_deg: f64,
}

impl Default for SyntheticFling {
    fn default() -> Self {
        SyntheticFling {
            duration_s: 5.0,
            rate_hz: 120.0,
            lift_height_m: 0.75,
            fling_amplitude_m: 0.44,
            hand_separation_m: 0.36,
            wrist_rotation_deg: 135.0,
            off_axis_wobble_deg: 6.0,
        }
    }
}

/// Key poses: (time fraction, up × lift, forward × amplitude, separation factor, wrist ×
/// rotation, rest key).
const KEYS: [(f64, f64, f64, f64, f64, bool); 12] = [
    (0.00, 0.00, 0.00, 1.00, 0.00, true),
    (0.41, 0.00, 0.00, 1.00, 0.00, true),
    (0.50, -0.023, -0.01, 0.66, -0.07, false),
    (0.54, 0.05, 0.34, 0.68, -0.15, false),
    (0.57, 0.46, 0.69, 0.77, 0.00, false),
    (0.61, 1.00, 0.18, 0.81, 0.67, false),
    (0.64, 0.80, -0.055, 0.84, 1.00, false),
    (0.68, 0.23, -0.105, 0.93, 0.59, false),
    (0.72, -0.15, -0.31, 0.97, -0.05, false),
    (0.79, -0.11, -0.20, 0.89, 0.00, false),
    (0.90, -0.10, -0.18, 0.88, 0.00, true),
    (1.00, -0.10, -0.18, 0.88, 0.00, true),
];

/// The largest forward key (the wobble peaks there).
const FORWARD_PEAK: f64 = 0.69;

/// Where the real take's hands start (midpoint, Motive frame, m).
const START_MIDPOINT: [f64; 3] = [2.289, 1.178, 2.389];

/// Value of key channel `c` at time fraction `u`: quintic Hermite, zero acceleration at keys.
fn channel(c: usize, u: f64) -> f64 {
    let value = |k: usize| match c {
        0 => KEYS[k].1,
        1 => KEYS[k].2,
        2 => KEYS[k].3,
        _ => KEYS[k].4,
    };
    let velocity = |k: usize| {
        if KEYS[k].5 {
            0.0
        } else {
            (value(k + 1) - value(k - 1)) / (KEYS[k + 1].0 - KEYS[k - 1].0)
        }
    };
    let u = u.clamp(0.0, 1.0);
    let k = (0..KEYS.len() - 1).rfind(|&k| KEYS[k].0 <= u).unwrap_or(0);
    let span = KEYS[k + 1].0 - KEYS[k].0;
    let s = (u - KEYS[k].0) / span;
    let (s3, s4, s5) = (s.powi(3), s.powi(4), s.powi(5));
    let h0 = 1.0 - 10.0 * s3 + 15.0 * s4 - 6.0 * s5;
    let h1 = s - 6.0 * s3 + 8.0 * s4 - 3.0 * s5;
    let h4 = -4.0 * s3 + 7.0 * s4 - 3.0 * s5;
    let h5 = 10.0 * s3 - 15.0 * s4 + 6.0 * s5;
    h0 * value(k) + h5 * value(k + 1) + span * (h1 * velocity(k) + h4 * velocity(k + 1))
}

/// The synthetic fling as a two-hand Motive-like recording.
pub fn synthetic_fling(p: &SyntheticFling) -> Result<RigidBodyRecording, DemonstrationError> {
    let checks: [(&'static str, f64, bool); 7] = [
        ("duration_s", p.duration_s, p.duration_s >= 1.0),
        ("rate_hz", p.rate_hz, p.rate_hz > 0.0),
        ("lift_height_m", p.lift_height_m, p.lift_height_m >= 0.0),
        (
            "fling_amplitude_m",
            p.fling_amplitude_m,
            p.fling_amplitude_m >= 0.0,
        ),
        (
            "hand_separation_m",
            p.hand_separation_m,
            p.hand_separation_m > 0.0,
        ),
        (
            "wrist_rotation_deg",
            p.wrist_rotation_deg,
            p.wrist_rotation_deg.abs() < 170.0,
        ),
        (
            "off_axis_wobble_deg",
            p.off_axis_wobble_deg,
            p.off_axis_wobble_deg.abs() < 45.0,
        ),
    ];
    for (field, value, ok) in checks {
        if !(value.is_finite() && ok) {
            return Err(DemonstrationError::InvalidConfig {
                field,
                reason: format!("{value} is out of range"),
            });
        }
    }
    let frames = (p.duration_s * p.rate_hz).round() as usize + 1;
    // Rest orientations a few degrees off the mocap axes, as markers on a glove are.
    let rest = |side: f64| {
        UnitQuaternion::from_axis_angle(&Vector3::x_axis(), (-12.0f64).to_radians())
            * UnitQuaternion::from_axis_angle(&Vector3::z_axis(), (side * 12.0f64).to_radians())
    };
    let mut left = Vec::with_capacity(frames);
    let mut right = Vec::with_capacity(frames);
    for i in 0..frames {
        let u = i as f64 / (frames - 1) as f64;
        let up = p.lift_height_m * channel(0, u);
        // The person faces -z: forward is -z.
        let back = -p.fling_amplitude_m * channel(1, u);
        let half = 0.5 * p.hand_separation_m * channel(2, u);
        let wrist = p.wrist_rotation_deg.to_radians() * channel(3, u);
        // Driven by the forward swing, not by the wrist turn or the lift (the wrist turns over
        // the top of the lift): in phase with the turn it would only tilt the main axis, not add
        // rotation about another one.
        let wobble = p.off_axis_wobble_deg.to_radians() * channel(1, u) / FORWARD_PEAK;
        for (side, track) in [(-1.0, &mut left), (1.0, &mut right)] {
            let position = Vector3::new(
                START_MIDPOINT[0] + side * half,
                START_MIDPOINT[1] + up,
                START_MIDPOINT[2] + back,
            );
            let turn = UnitQuaternion::from_axis_angle(&Vector3::y_axis(), side * wobble)
                * UnitQuaternion::from_axis_angle(&Vector3::x_axis(), wrist);
            track.push(Some(Pose::from_parts(
                Translation3::from(position),
                turn * rest(side),
            )));
        }
    }
    Ok(RigidBodyRecording {
        rate_hz: p.rate_hz,
        first_frame_number: 0,
        bodies: vec![
            RigidBodyTrack {
                name: "left_hand".into(),
                frames: left,
            },
            RigidBodyTrack {
                name: "right_hand".into(),
                frames: right,
            },
        ],
        provenance: Provenance::default(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_keys_are_hit_and_the_rest_is_still() {
        for (k, key) in KEYS.iter().enumerate() {
            assert!((channel(0, key.0) - key.1).abs() < 1e-12, "key {k}");
            assert!((channel(3, key.0) - key.4).abs() < 1e-12, "key {k}");
        }
        for u in [0.0, 0.1, 0.3, 0.41, 0.9, 0.95, 1.0] {
            let d = (channel(0, u + 1e-6) - channel(0, u)).abs();
            assert!(d < 1e-9, "moving at rest u = {u}");
        }
    }

    #[test]
    fn the_wobble_peaks_at_the_largest_forward_key() {
        let largest = KEYS.iter().map(|k| k.2).fold(f64::MIN, f64::max);
        assert_eq!(largest, FORWARD_PEAK);
    }

    #[test]
    fn it_is_deterministic_and_rejects_bad_parameters() {
        let a = synthetic_fling(&SyntheticFling::default()).unwrap();
        let b = synthetic_fling(&SyntheticFling::default()).unwrap();
        assert_eq!(a, b);
        assert_eq!(a.frame_count(), 601);
        a.validate().unwrap();
        let bad = SyntheticFling {
            lift_height_m: f64::NAN,
            ..SyntheticFling::default()
        };
        assert!(synthetic_fling(&bad).is_err());
    }
}
