//! What the daemon's integration tests share.

use bilbo_shm_types::{JOINTS, Joints};

/// A quintic rest-to-rest move from `start` of `n` samples, `amp` rad on every joint, then 3
/// samples at rest (the end a verified plan needs).
pub fn quintic_plan(start: Joints, n: usize, amp: f64) -> Vec<Joints> {
    let mut out = Vec::new();
    for k in 0..=n {
        let s = k as f64 / n as f64;
        let b = s * s * s * (10.0 - 15.0 * s + 6.0 * s * s);
        let mut q = start;
        for j in 0..JOINTS {
            q[j] += amp * b;
        }
        out.push(q);
    }
    let last = out[out.len() - 1];
    out.extend([last; 3]);
    out
}
