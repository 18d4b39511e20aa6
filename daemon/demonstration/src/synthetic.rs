//! A synthetic two-hand fling, shaped like the BILBO demonstration (`10l_bag_flip.csv`), for the
//! embedded default demo and for tests: a deterministic function of a few parameters.
//!
//! It is written as Motive would record it (Y up, metres, 120 Hz, rigid bodies `left_hand` and
//! `right_hand`, the hands near (2.3, 1.18, 2.39) m as in the real take, the person facing −z),
//! so it goes through exactly the reader's output path and the same pipeline. The motion, as
//! fractions of the duration (the real take: rest 0–2.2 s, fling 2.2–3.6 s, settle):
//!
//! | phase | time | what the hands do |
//! |---|---|---|
//! | rest | 0–44 % | still, `hand_separation_m` apart (the bag's width) |
//! | gather | 44–52 % | come 25 % closer, start to rise, wrists cock back |
//! | lift | 52–60 % | up by `lift_height_m`, forward by 0.6 × `fling_amplitude_m` |
//! | fling | 60–71 % | fast down (below the start) and back by 0.4 × amplitude, wrists flick forward by `wrist_rotation_deg` about the lateral axis |
//! | return | 71–90 % | settle slightly low and behind the start, wrists back near neutral |
//! | rest | 90–100 % | still |
//!
//! Between the key poses each coordinate follows a quintic Hermite segment with Catmull-Rom
//! velocities and zero acceleration at the keys (zero velocity at the rest keys), so the path is
//! C² like a human motion, with no jumps in acceleration. A small rotation about the vertical
//! (`off_axis_wobble_deg`, mirrored between the hands, following the lift) rides on the wrist
//! flick, as a real wrist never turns about one axis only; the pipeline's rotation filter
//! removes it. The real take's wrists turn by up to 130° (after smoothing) about an axis within
//! 10° of the lateral one; the default flick is 120°.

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
    /// Height of the lift above the start (the real take: 0.76 m).
    pub lift_height_m: f64,
    /// Forward-back range of the fling (the real take: 0.33 m).
    pub fling_amplitude_m: f64,
    /// Distance between the hands at rest: the bag's width (bag A, 0.38 m).
    pub hand_separation_m: f64,
    /// Peak wrist flick about the lateral axis (the real take: ~130°).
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
            fling_amplitude_m: 0.35,
            hand_separation_m: 0.38,
            wrist_rotation_deg: 120.0,
            off_axis_wobble_deg: 6.0,
        }
    }
}

/// Key poses: (time fraction, up × lift, forward × amplitude, separation factor, wrist ×
/// rotation, rest key).
const KEYS: [(f64, f64, f64, f64, f64, bool); 9] = [
    (0.00, 0.00, 0.00, 1.00, 0.00, true),
    (0.44, 0.00, 0.00, 1.00, 0.00, true),
    (0.52, 0.10, 0.15, 0.75, -0.15, false),
    (0.60, 1.00, 0.60, 0.85, -0.35, false),
    (0.66, 0.45, 0.10, 0.95, 0.60, false),
    (0.71, -0.08, -0.40, 0.97, 1.00, false),
    (0.80, -0.06, -0.25, 0.90, 0.35, false),
    (0.90, -0.06, -0.25, 0.88, 0.10, true),
    (1.00, -0.06, -0.25, 0.88, 0.10, true),
];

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
        // Driven by the lift, not the flick: in phase with the flick it would only tilt the
        // main axis, not add rotation about another one.
        let wobble = p.off_axis_wobble_deg.to_radians() * channel(0, u);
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
        for u in [0.0, 0.1, 0.3, 0.44, 0.9, 0.95, 1.0] {
            let d = (channel(0, u + 1e-6) - channel(0, u)).abs();
            assert!(d < 1e-9, "moving at rest u = {u}");
        }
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
