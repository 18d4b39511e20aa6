//! Test motions: smooth rest-to-rest moves whose limits are easy to reason about.

use bilbo_shm_types::{BimanualSample, JOINTS, Joints};

/// A quintic (minimum-jerk) rest-to-rest move from `from` to `to` in `duration_s`, sampled at
/// 1 kHz, then held for 3 samples (so the backward differences settle at rest). Peaks per
/// joint: velocity 1.875·A/T, acceleration 5.77·A/T², jerk 60·A/T³ for an amplitude A.
pub fn quintic_move(from: &Joints, to: &Joints, duration_s: f64) -> Vec<Joints> {
    let n = (duration_s * 1000.0).round() as usize;
    let mut out = Vec::with_capacity(n + 4);
    for k in 0..=n {
        let s = k as f64 / n as f64;
        let b = s * s * s * (10.0 - 15.0 * s + 6.0 * s * s);
        let mut q = [0.0; JOINTS];
        for j in 0..JOINTS {
            q[j] = from[j] + (to[j] - from[j]) * b;
        }
        out.push(q);
    }
    let last = *out.last().unwrap();
    out.extend([last; 3]);
    out
}

/// Both arms' halves as wire samples (velocities by backward difference, 0 at the start).
pub fn to_samples(left: &[Joints], right: &[Joints]) -> Vec<BimanualSample> {
    assert_eq!(left.len(), right.len());
    (0..left.len())
        .map(|k| {
            let mut s = BimanualSample {
                q_left: left[k],
                q_right: right[k],
                ..BimanualSample::default()
            };
            if k > 0 {
                for j in 0..JOINTS {
                    s.dq_left[j] = (left[k][j] - left[k - 1][j]) * 1000.0;
                    s.dq_right[j] = (right[k][j] - right[k - 1][j]) * 1000.0;
                }
            }
            s
        })
        .collect()
}
