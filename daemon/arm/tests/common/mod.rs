//! Trajectories and a streaming harness shared by the integration tests.
#![allow(dead_code)]

use bilbo_arm::{ArmState, DriverSetpoint, JitterBuffer, SimulatedArm};
use bilbo_trajectory::{DT, Joints};

/// A rest pose well inside both the FER's and the FR3's limits.
pub const HOME: Joints = [0.0, -0.3, 0.0, -2.0, 0.0, 1.8, 0.8];

/// A minimum-jerk rest-to-rest move of joint `j` by `amp` rad over `secs` s, from `base`.
pub fn min_jerk(j: usize, amp: f64, secs: f64, base: Joints) -> Vec<Joints> {
    let n = (secs / DT).round() as usize;
    (0..=n)
        .map(|k| {
            let u = k as f64 / n as f64;
            let s = 10.0 * u.powi(3) - 15.0 * u.powi(4) + 6.0 * u.powi(5);
            let mut q = base;
            q[j] += amp * s;
            q
        })
        .collect()
}

/// `traj` followed by `n` copies of its last sample.
pub fn with_hold(mut traj: Vec<Joints>, n: usize) -> Vec<Joints> {
    let last = *traj.last().expect("non-empty trajectory");
    traj.extend(std::iter::repeat_n(last, n));
    traj
}

/// Setpoint `seq` for sample `q`.
pub fn sp(seq: u64, q: Joints) -> DriverSetpoint {
    DriverSetpoint {
        seq,
        t_ns: seq * 1_000_000,
        q,
        dq: [0.0; 7],
    }
}

/// A deterministic arrival delay of 0, 1 or 2 ticks for setpoint `k`.
pub fn jitter(k: u64) -> u64 {
    (k.wrapping_mul(2_654_435_761) >> 7) % 3
}

/// Streams `traj` (seq = index) to `arm` through `buf` as two unsynchronised loops would:
/// setpoint k reaches the arm during arm tick `t0 + k + jitter(k)` (in order) and the control loop's
/// blackboard is re-read every tick (duplicates). Returns every state, indexed by arm tick
/// from `t0`, for `traj.len() + depth` ticks (the last consumes the last setpoint).
pub fn stream(
    arm: &mut SimulatedArm<'_>,
    buf: &mut JitterBuffer,
    traj: &[Joints],
    t0: u64,
) -> Vec<ArmState> {
    let n = traj.len() as u64;
    let mut arrivals: Vec<Vec<u64>> = vec![Vec::new(); (n + 8) as usize];
    let mut last_arrival = 0;
    for k in 0..n {
        // The first setpoint arrives on time so that the stream is pinned to it; the transport
        // keeps order, so a late setpoint delays the ones behind it.
        let d = if k == 0 { 0 } else { jitter(k) };
        last_arrival = (k + d).max(last_arrival);
        arrivals[last_arrival as usize].push(k);
    }
    let mut states = Vec::new();
    let mut newest: Option<u64> = None;
    for i in 0..(n + buf.depth()) {
        let t = t0 + i;
        if let Some(list) = arrivals.get(i as usize) {
            for &k in list {
                buf.push(sp(k, traj[k as usize]));
                newest = Some(newest.map_or(k, |m: u64| m.max(k)));
            }
        }
        // A re-read of the newest sample: a duplicate.
        if let Some(m) = newest {
            buf.push(sp(m, traj[m as usize]));
        }
        let due = buf.pop_for_tick(t);
        states.push(arm.step(t, due.as_ref()));
    }
    states
}
