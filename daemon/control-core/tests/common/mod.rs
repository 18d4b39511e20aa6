//! Helpers shared by the integration tests: jerk-limited motions generated with rsruckig (an
//! independent generator, not the code under test's stop) and replayed through an FciChecker,
//! so the states the stop starts from are states a checked command stream really reaches.
#![allow(dead_code, clippy::unwrap_used)]

use bilbo_config::{JOINTS, JointLimits};
use bilbo_trajectory::{DT, FciChecker, Joints, Violation};
use rsruckig::prelude::{
    DataArrayOrVec, DurationDiscretization, InputParameter, Ruckig, ThrowErrorHandler, Trajectory,
};

/// A comfortable home pose inside both the FER and FR3 ranges.
pub const HOME: Joints = [0.0, -0.3, 0.0, -2.0, 0.0, 1.8, 0.8];

/// The centre of `limits`' position range.
pub fn centre(limits: &JointLimits) -> Joints {
    let mut c = [0.0; JOINTS];
    for j in 0..JOINTS {
        c[j] = 0.5 * (limits.q_min[j] + limits.q_max[j]);
    }
    c
}

/// A target state for [`approach`].
#[derive(Debug, Clone, Copy)]
pub struct Target {
    pub q: Joints,
    pub v: Joints,
    pub a: Joints,
}

/// The 1 kHz samples of a time-optimal jerk-limited motion from rest at `from` to `target` at
/// `fraction` of `limits` (velocity, acceleration, jerk), with the arm's position limits, on
/// whole ticks (`DurationDiscretization::Discrete`). `None` if rsruckig finds no such motion.
pub fn approach(
    limits: &JointLimits,
    from: &Joints,
    target: &Target,
    fraction: f64,
) -> Option<Vec<Joints>> {
    let rest = Target {
        q: *from,
        v: [0.0; JOINTS],
        a: [0.0; JOINTS],
    };
    segment(limits, &rest, target, fraction)
}

/// Replays `samples` through a checker starting at rest on `samples[0]`; the checker and the
/// first violation, if any.
pub fn replay<'a>(
    limits: &'a JointLimits,
    samples: &[Joints],
) -> (FciChecker<'a>, Option<Violation>) {
    let mut checker = FciChecker::at_rest(limits, &samples[0]);
    let mut first = None;
    for (k, q) in samples.iter().enumerate() {
        checker.step(q, k, true, &mut |v| {
            if first.is_none() {
                first = Some(v);
            }
        });
    }
    (checker, first)
}

/// Steps `checker` through `samples` and then `hold` copies of the last; the first violation.
pub fn check_continuation(
    checker: &FciChecker<'_>,
    samples: &[Joints],
    hold: usize,
) -> Option<Violation> {
    let mut c = checker.clone();
    let mut first = None;
    let last = samples.last().copied().unwrap_or(*c.last_position());
    for k in 0..samples.len() + hold {
        let q = if k < samples.len() { samples[k] } else { last };
        c.step(&q, k, true, &mut |v| {
            if first.is_none() {
                first = Some(v);
            }
        });
    }
    first
}

/// Appends `n` samples that continue `target`'s state at constant acceleration (so the backward
/// differences settle on the target's acceleration instead of lagging behind a jerk ramp).
pub fn coast(samples: &mut Vec<Joints>, target: &Target, n: usize) {
    for m in 1..=n {
        let t = m as f64 * DT;
        let mut q = [0.0; JOINTS];
        for j in 0..JOINTS {
            q[j] = target.q[j] + target.v[j] * t + 0.5 * target.a[j] * t * t;
        }
        samples.push(q);
    }
}

/// A motion from rest at `from` through the states `via` (each reached exactly on a tick) to
/// rest at `rest_at`: a plan an arm can be given. `None` if rsruckig finds no segment.
pub fn plan_through(
    limits: &JointLimits,
    from: &Joints,
    via: &[Target],
    rest_at: &Joints,
    fraction: f64,
) -> Option<Vec<Joints>> {
    let mut out: Vec<Joints> = vec![*from];
    let mut state = Target {
        q: *from,
        v: [0.0; JOINTS],
        a: [0.0; JOINTS],
    };
    let last = Target {
        q: *rest_at,
        v: [0.0; JOINTS],
        a: [0.0; JOINTS],
    };
    for t in via.iter().chain(std::iter::once(&last)) {
        let seg = segment(limits, &state, t, fraction)?;
        out.extend_from_slice(&seg[1..]);
        state = *t;
    }
    // Hold the end for three ticks: the backward differences of the sampled brake settle to
    // exact zeros, so the plan's last sample is at rest as FCI wants it.
    out.extend_from_slice(&[*rest_at; 3]);
    Some(out)
}

/// One rsruckig segment between two states, on whole ticks.
pub fn segment(
    limits: &JointLimits,
    from: &Target,
    to: &Target,
    fraction: f64,
) -> Option<Vec<Joints>> {
    let mut otg = Ruckig::<JOINTS, ThrowErrorHandler>::new(None, DT);
    let mut input = InputParameter::<JOINTS>::new(None);
    input.duration_discretization = DurationDiscretization::Discrete;
    input.current_position = DataArrayOrVec::Stack(from.q);
    input.current_velocity = DataArrayOrVec::Stack(from.v);
    input.current_acceleration = DataArrayOrVec::Stack(from.a);
    input.target_position = DataArrayOrVec::Stack(to.q);
    input.target_velocity = DataArrayOrVec::Stack(to.v);
    input.target_acceleration = DataArrayOrVec::Stack(to.a);
    let mut v = [0.0; JOINTS];
    let mut a = [0.0; JOINTS];
    let mut j = [0.0; JOINTS];
    for k in 0..JOINTS {
        v[k] = fraction * limits.dq_max[k];
        a[k] = fraction * limits.ddq_max[k];
        j[k] = fraction * limits.dddq_max[k];
    }
    input.max_velocity = DataArrayOrVec::Stack(v);
    input.max_acceleration = DataArrayOrVec::Stack(a);
    input.max_jerk = DataArrayOrVec::Stack(j);
    input.min_position = Some(DataArrayOrVec::Stack(limits.q_min));
    input.max_position = Some(DataArrayOrVec::Stack(limits.q_max));
    let mut traj = Trajectory::<JOINTS>::new(None);
    otg.calculate(&input, &mut traj).ok()?;
    let n = (traj.get_duration() / DT).round() as usize;
    let mut out = Vec::with_capacity(n + 1);
    let mut p = DataArrayOrVec::Stack([0.0; JOINTS]);
    for m in 0..=n {
        traj.at_time(
            m as f64 * DT,
            &mut Some(&mut p),
            &mut None,
            &mut None,
            &mut None,
            &mut None,
        );
        let mut q = [0.0; JOINTS];
        q.copy_from_slice(&p);
        out.push(q);
    }
    Some(out)
}

/// The hardest discrete brake from `checker`'s state: every tick, each joint's backward-difference
/// jerk is `dddq_max` (×0.9999) against its motion, its acceleration kept within `ddq_max`
/// (×0.9999), until every joint's velocity has reversed or reached zero. Braking harder both
/// lowers the velocity and shortens the travel, so if this continuation violates a limit (the
/// FR3 curve or a position limit) before the arm has stopped, every continuation does: the
/// violation is inevitable. Returns the first violation, if any.
pub fn hardest_brake_violates(checker: &FciChecker<'_>, limits: &JointLimits) -> Option<Violation> {
    let mut c = checker.clone();
    let (v0, a0) = c.last_derivatives();
    let (mut v, mut a) = (*v0, *a0);
    let dir: Vec<f64> = (0..JOINTS)
        .map(|j| {
            if v[j] != 0.0 {
                v[j].signum()
            } else {
                a[j].signum()
            }
        })
        .collect();
    let mut first = None;
    for k in 0..5000 {
        if (0..JOINTS).all(|j| v[j] * dir[j] <= 0.0) {
            break;
        }
        let mut q = *c.last_position();
        for j in 0..JOINTS {
            if v[j] * dir[j] <= 0.0 {
                // Stopped: hold the velocity at zero from here (not checked further).
                a[j] = 0.0;
                v[j] = 0.0;
                continue;
            }
            let a_lim = 0.9999 * limits.ddq_max[j];
            let a_new = (a[j] - dir[j] * 0.9999 * limits.dddq_max[j] * DT).clamp(-a_lim, a_lim);
            a[j] = a_new;
            v[j] += a_new * DT;
            q[j] += v[j] * DT;
        }
        c.step(&q, k, true, &mut |x| {
            if first.is_none() {
                first = Some(x);
            }
        });
        if first.is_some() {
            return first;
        }
        let (vv, aa) = c.last_derivatives();
        v = *vv;
        a = *aa;
    }
    None
}

/// A checker whose last command is `q` with backward-difference velocity `v` and acceleration
/// `a` exactly (reached through two steps from rest, whatever they violate on the way).
pub fn checker_in_state<'a>(
    limits: &'a JointLimits,
    q: &Joints,
    v: &Joints,
    a: &Joints,
) -> FciChecker<'a> {
    let mut q1 = [0.0; JOINTS];
    let mut q2 = [0.0; JOINTS];
    for j in 0..JOINTS {
        q1[j] = q[j] - v[j] * DT;
        q2[j] = q1[j] - (v[j] - a[j] * DT) * DT;
    }
    let mut c = FciChecker::at_rest(limits, &q2);
    c.step(&q1, 0, false, &mut |_| {});
    c.step(q, 1, false, &mut |_| {});
    c
}
