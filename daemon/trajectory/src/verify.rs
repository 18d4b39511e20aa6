//! Verifies a trajectory exactly the way the Franka controller checks a joint-position command
//! stream (`docs/fci.md`): positions inside the limits, and velocity, acceleration and jerk from
//! backward differences at 1 ms, with the FR3's position-dependent velocity curves.
//!
//! The robot is at rest before the first sample and holds the last sample afterwards, so the
//! differences are taken over the motion padded with three copies of its first sample before it
//! and three of its last after it: a trajectory that does not start or end at rest shows up as
//! the acceleration and jerk of that sudden start or stop. FCI additionally requires zero velocity
//! and acceleration at the end of the motion; that is checked against [`RestTolerance`].
//!
//! Comparisons are strict, as FCI's: a value equal to its limit passes, anything above fails.

use bilbo_config::{JOINTS, JointLimits};
use serde::Serialize;

use crate::trajectory::{DT, Joints};

/// What was out of bounds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Quantity {
    /// A position that is not a finite number.
    NotFinite,
    /// Position outside [q_min, q_max].
    Position,
    /// Backward-difference velocity outside the box or the FR3 curve.
    Velocity,
    /// Backward-difference acceleration.
    Acceleration,
    /// Backward-difference jerk.
    Jerk,
    /// The first sample is not the position the arm is commanded to hold.
    StartPose,
    /// Velocity at the last sample not at rest.
    EndVelocity,
    /// Acceleration at the last sample not at rest.
    EndAcceleration,
}

impl Quantity {
    /// A stable name for messages and JSON.
    pub fn name(self) -> &'static str {
        match self {
            Quantity::NotFinite => "not_finite",
            Quantity::Position => "position",
            Quantity::Velocity => "velocity",
            Quantity::Acceleration => "acceleration",
            Quantity::Jerk => "jerk",
            Quantity::StartPose => "start_pose",
            Quantity::EndVelocity => "end_velocity",
            Quantity::EndAcceleration => "end_acceleration",
        }
    }

    /// The error flag the Franka controller raises for it (`docs/fci.md`), so a simulated arm
    /// reports what a real one would.
    pub fn franka_error(self) -> &'static str {
        match self {
            Quantity::NotFinite | Quantity::Position => {
                "joint_motion_generator_position_limits_violation"
            }
            Quantity::Velocity | Quantity::EndVelocity => {
                "joint_motion_generator_velocity_limits_violation"
            }
            Quantity::Acceleration | Quantity::EndAcceleration => {
                "joint_motion_generator_velocity_discontinuity"
            }
            Quantity::Jerk => "joint_motion_generator_acceleration_discontinuity",
            Quantity::StartPose => "joint_position_motion_generator_start_pose_invalid",
        }
    }

    /// The unit of the value.
    pub fn unit(self) -> &'static str {
        match self {
            Quantity::NotFinite | Quantity::Position | Quantity::StartPose => "rad",
            Quantity::Velocity | Quantity::EndVelocity => "rad/s",
            Quantity::Acceleration | Quantity::EndAcceleration => "rad/s^2",
            Quantity::Jerk => "rad/s^3",
        }
    }
}

/// The first out-of-bounds value of a trajectory.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Violation {
    /// 1-based joint number.
    pub joint: usize,
    /// 0-based sample index of the trajectory (a sample past the end means the stop after it).
    pub sample: usize,
    /// What was violated.
    pub quantity: Quantity,
    /// The value (signed).
    pub value: f64,
    /// The limit it broke (signed: the bound on the side it crossed).
    pub limit: f64,
}

impl std::fmt::Display for Violation {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        // Six decimals read well; where they would print value and limit alike (an excess of a
        // few ulps), both are printed in full so the message never says "x exceeds x".
        let (value, limit) = (format!("{:.6}", self.value), format!("{:.6}", self.limit));
        let (value, limit) = if value == limit {
            (format!("{:?}", self.value), format!("{:?}", self.limit))
        } else {
            (value, limit)
        };
        write!(
            f,
            "joint {} sample {} (t = {:.3} s): {} {value} {} exceeds the limit {limit}",
            self.joint,
            self.sample,
            self.sample as f64 * DT,
            self.quantity.name(),
            self.quantity.unit(),
        )
    }
}

/// When the last sample counts as "at rest". FCI wants zero; a sampled trajectory that is at rest
/// in continuous time still shows a tiny backward-difference velocity and an acceleration of about
/// `jerk · dt` at its last sample. The hold after the end is checked against the acceleration and
/// jerk limits anyway; this band catches a trajectory that was cut off while still moving.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct RestTolerance {
    /// Largest |velocity| (rad/s).
    pub velocity: f64,
    /// Largest |acceleration| (rad/s²).
    pub acceleration: f64,
}

impl Default for RestTolerance {
    fn default() -> Self {
        RestTolerance {
            velocity: 5e-3,
            acceleration: 0.5,
        }
    }
}

/// Peak |value| / limit per joint (position: the largest fraction of the half-range away from the
/// range's centre, so 1 means "at a limit").
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Default)]
pub struct Peaks {
    /// Position.
    pub position: Joints,
    /// Velocity (against the box or curve that applied at that sample).
    pub velocity: Joints,
    /// Acceleration.
    pub acceleration: Joints,
    /// Jerk.
    pub jerk: Joints,
}

impl Peaks {
    /// The largest ratio over all joints and quantities.
    pub fn max(&self) -> f64 {
        [self.position, self.velocity, self.acceleration, self.jerk]
            .iter()
            .flat_map(|r| r.iter().copied())
            .fold(0.0, f64::max)
    }
}

/// The verdict on one trajectory.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Verification {
    /// Name of the limits checked against.
    pub limits: String,
    /// Samples checked.
    pub samples: usize,
    /// The first violation in time (joints in order within a sample), if any.
    pub first_violation: Option<Violation>,
    /// How many (sample, joint, quantity) triples violate.
    pub violations: usize,
    /// Peak ratios per joint.
    pub peaks: Peaks,
}

impl Verification {
    /// No violation at all.
    pub fn passed(&self) -> bool {
        self.first_violation.is_none()
    }
}

const PAD: usize = 3;

/// Verifies `positions` (1 kHz) against `limits`. With `start`, the first sample must equal it
/// to 1e-9 rad (the arm's currently commanded position).
///
/// ```
/// use bilbo_config::RobotModel;
/// use bilbo_trajectory::{Quantity, RestTolerance, verify};
///
/// let fer = RobotModel::Fer.limits();
/// let rest = RestTolerance::default();
/// let start = [0.0, 0.0, 0.0, -1.5, 0.0, 1.5, 0.0];
/// // Joint 1 turns 0.3 rad in 1 s, minimum jerk: from rest to rest.
/// let motion: Vec<[f64; 7]> = (0..=1000)
///     .map(|k| {
///         let s = k as f64 / 1000.0;
///         let mut q = start;
///         q[0] += 0.3 * s * s * s * (10.0 - 15.0 * s + 6.0 * s * s);
///         q
///     })
///     .collect();
/// let whole = verify(&motion, &fer, rest, Some(&start));
/// assert!(whole.passed());
/// assert!(whole.peaks.velocity[0] < 0.3); // 0.56 rad/s of the FER's 2.175
///
/// // Cut off halfway, the motion ends at full speed: the controller would see a sudden stop.
/// let cut = verify(&motion[..500], &fer, rest, Some(&start));
/// let first = cut.first_violation.expect("a violation");
/// assert_eq!((first.joint, first.sample, first.quantity), (1, 499, Quantity::EndVelocity));
///
/// // Started anywhere but where the arm holds, the first command is a jump.
/// let elsewhere = [0.1, 0.0, 0.0, -1.5, 0.0, 1.5, 0.0];
/// let jump = verify(&motion, &fer, rest, Some(&elsewhere));
/// assert_eq!(jump.first_violation.map(|v| v.quantity), Some(Quantity::StartPose));
/// ```
pub fn verify(
    positions: &[Joints],
    limits: &JointLimits,
    rest: RestTolerance,
    start: Option<&Joints>,
) -> Verification {
    let mut out = Verification {
        limits: limits.name.clone(),
        samples: positions.len(),
        first_violation: None,
        violations: 0,
        peaks: Peaks::default(),
    };
    let Some(first) = positions.first() else {
        return out;
    };
    let last = positions[positions.len() - 1];
    let mut record = |v: Violation| {
        out.violations += 1;
        let earlier = match &out.first_violation {
            None => true,
            Some(f) => v.sample < f.sample,
        };
        if earlier {
            out.first_violation = Some(v);
        }
    };

    if let Some(s) = start {
        for j in 0..JOINTS {
            let gap = (first[j] - s[j]).abs();
            if gap.is_nan() || gap > 1e-9 {
                record(Violation {
                    joint: j + 1,
                    sample: 0,
                    quantity: Quantity::StartPose,
                    value: first[j],
                    limit: s[j],
                });
            }
        }
    }

    // The motion, then the hold of the last sample while the stop's differences settle.
    let n = positions.len();
    let mut checker = FciChecker::at_rest(limits, first);
    let mut peaks = Peaks::default();
    for p in 0..n + PAD {
        let in_motion = p < n;
        let q = if in_motion { &positions[p] } else { &last };
        let step = checker.step(q, p, in_motion, &mut record);
        peaks.absorb(&step);
        if p + 1 == n {
            for j in 0..JOINTS {
                if step.velocity[j].abs() > rest.velocity {
                    record(Violation {
                        joint: j + 1,
                        sample: p,
                        quantity: Quantity::EndVelocity,
                        value: step.velocity[j],
                        limit: rest.velocity.copysign(step.velocity[j]),
                    });
                }
                if step.acceleration[j].abs() > rest.acceleration {
                    record(Violation {
                        joint: j + 1,
                        sample: p,
                        quantity: Quantity::EndAcceleration,
                        value: step.acceleration[j],
                        limit: rest.acceleration.copysign(step.acceleration[j]),
                    });
                }
            }
        }
    }
    out.peaks = peaks;
    out
}

/// What one commanded sample looks like to the controller.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SampleDerivatives {
    /// Backward-difference velocity.
    pub velocity: Joints,
    /// Backward-difference acceleration.
    pub acceleration: Joints,
    /// Backward-difference jerk.
    pub jerk: Joints,
    /// Ratios to the limits that applied (position: fraction of the half-range from the centre).
    pub ratios: Peaks,
}

impl Peaks {
    fn absorb(&mut self, s: &SampleDerivatives) {
        for j in 0..JOINTS {
            self.position[j] = self.position[j].max(s.ratios.position[j]);
            self.velocity[j] = self.velocity[j].max(s.ratios.velocity[j]);
            self.acceleration[j] = self.acceleration[j].max(s.ratios.acceleration[j]);
            self.jerk[j] = self.jerk[j].max(s.ratios.jerk[j]);
        }
    }
}

/// The Franka controller's check of a joint-position command stream, one sample at a time:
/// the state is the last commanded position and its backward-difference velocity and
/// acceleration. It allocates nothing, so the simulated arm and the control daemon run it in
/// their 1 kHz loops; [`verify`] runs it over a whole trajectory.
#[derive(Debug, Clone)]
pub struct FciChecker<'a> {
    limits: &'a JointLimits,
    q_prev: Joints,
    v_prev: Joints,
    a_prev: Joints,
}

impl<'a> FciChecker<'a> {
    /// A checker for an arm standing still at `q`.
    pub fn at_rest(limits: &'a JointLimits, q: &Joints) -> Self {
        FciChecker {
            limits,
            q_prev: *q,
            v_prev: [0.0; JOINTS],
            a_prev: [0.0; JOINTS],
        }
    }

    /// The last accepted command.
    pub fn last_position(&self) -> &Joints {
        &self.q_prev
    }

    /// The backward-difference velocity and acceleration of the last command.
    pub fn last_derivatives(&self) -> (&Joints, &Joints) {
        (&self.v_prev, &self.a_prev)
    }

    /// Checks the next command `q` (sample index `sample`, for messages), reporting every
    /// violated (joint, quantity) through `report`; positions are checked when `check_position`.
    /// The state advances whatever the verdict.
    pub fn step(
        &mut self,
        q: &Joints,
        sample: usize,
        check_position: bool,
        report: &mut impl FnMut(Violation),
    ) -> SampleDerivatives {
        let limits = self.limits;
        let inv_dt = 1.0 / DT;
        let mut out = SampleDerivatives::default();
        for j in 0..JOINTS {
            let qj = q[j];
            let q_prev = self.q_prev[j];
            if !qj.is_finite() {
                report(Violation {
                    joint: j + 1,
                    sample,
                    quantity: Quantity::NotFinite,
                    value: qj,
                    limit: 0.0,
                });
                // Keep the state finite: a non-finite command is never "executed".
                continue;
            }
            if check_position {
                let centre = 0.5 * (limits.q_max[j] + limits.q_min[j]);
                let half = 0.5 * (limits.q_max[j] - limits.q_min[j]);
                out.ratios.position[j] = (qj - centre).abs() / half;
                if qj > limits.q_max[j] || qj < limits.q_min[j] {
                    let limit = if qj > limits.q_max[j] {
                        limits.q_max[j]
                    } else {
                        limits.q_min[j]
                    };
                    report(Violation {
                        joint: j + 1,
                        sample,
                        quantity: Quantity::Position,
                        value: qj,
                        limit,
                    });
                }
            }
            let v = (qj - q_prev) * inv_dt;
            let a = (v - self.v_prev[j]) * inv_dt;
            let jerk = (a - self.a_prev[j]) * inv_dt;
            self.q_prev[j] = qj;
            self.v_prev[j] = v;
            self.a_prev[j] = a;
            out.velocity[j] = v;
            out.acceleration[j] = a;
            out.jerk[j] = jerk;
            // The FR3 curve is evaluated at both the previous and the new commanded position and
            // the stricter value applies (libfranka evaluates it at the last commanded position).
            let upper = limits
                .velocity_upper(j, q_prev)
                .min(limits.velocity_upper(j, qj));
            let lower = limits
                .velocity_lower(j, q_prev)
                .max(limits.velocity_lower(j, qj));
            let bound = if v >= 0.0 { upper } else { lower };
            out.ratios.velocity[j] = if bound != 0.0 {
                v / bound
            } else if v != 0.0 {
                f64::INFINITY
            } else {
                0.0
            };
            if v > upper || v < lower {
                report(Violation {
                    joint: j + 1,
                    sample,
                    quantity: Quantity::Velocity,
                    value: v,
                    limit: bound,
                });
            }
            out.ratios.acceleration[j] = a.abs() / limits.ddq_max[j];
            if a.abs() > limits.ddq_max[j] {
                report(Violation {
                    joint: j + 1,
                    sample,
                    quantity: Quantity::Acceleration,
                    value: a,
                    limit: limits.ddq_max[j].copysign(a),
                });
            }
            out.ratios.jerk[j] = jerk.abs() / limits.dddq_max[j];
            if jerk.abs() > limits.dddq_max[j] {
                report(Violation {
                    joint: j + 1,
                    sample,
                    quantity: Quantity::Jerk,
                    value: jerk,
                    limit: limits.dddq_max[j].copysign(jerk),
                });
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use bilbo_config::RobotModel;

    /// A smooth rest-to-rest move of joint `j` by `amp` rad over `secs` seconds
    /// (minimum-jerk, so velocity, acceleration are zero at both ends).
    fn min_jerk(j: usize, amp: f64, secs: f64, base: Joints) -> Vec<Joints> {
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

    const HOME: Joints = [0.0, -0.3, 0.0, -2.0, 0.0, 1.8, 0.8];

    #[test]
    fn smooth_move_passes_and_reports_peaks() {
        let fer = RobotModel::Fer.limits();
        let traj = min_jerk(0, 0.5, 2.0, HOME);
        let v = verify(&traj, &fer, RestTolerance::default(), Some(&HOME));
        assert!(v.passed(), "{:?}", v.first_violation);
        // Peak velocity of a minimum-jerk move is 1.875 amp / T.
        let expected = 1.875 * 0.5 / 2.0 / fer.dq_max[0];
        assert!(
            (v.peaks.velocity[0] - expected).abs() < 1e-4,
            "{}",
            v.peaks.velocity[0]
        );
        assert_eq!(v.peaks.velocity[1], 0.0);
    }

    #[test]
    fn too_fast_move_names_joint_sample_quantity_value_and_limit() {
        let fer = RobotModel::Fer.limits();
        // 2 rad in 0.5 s: peak 7.5 rad/s (velocity), but acceleration breaks first.
        let traj = min_jerk(1, 2.0, 0.5, HOME);
        let v = verify(&traj, &fer, RestTolerance::default(), None);
        let f = v.first_violation.clone().unwrap();
        assert_eq!(f.joint, 2);
        assert_eq!(f.quantity, Quantity::Acceleration);
        assert!(f.value.abs() > fer.ddq_max[1]);
        assert_eq!(f.limit, fer.ddq_max[1]);
        assert!(v.violations > 10);
        assert!(f.to_string().contains("joint 2"), "{f}");
    }

    #[test]
    fn a_step_at_the_start_is_a_jerk_violation() {
        let fer = RobotModel::Fer.limits();
        let mut traj = min_jerk(0, 0.2, 1.0, HOME);
        // Start 1e-4 rad away from rest: a 0.1 rad/s velocity step in one tick.
        for q in traj.iter_mut() {
            q[0] += 1e-4;
        }
        traj.insert(0, HOME);
        let v = verify(&traj, &fer, RestTolerance::default(), Some(&HOME));
        let f = v.first_violation.unwrap();
        assert_eq!((f.joint, f.sample), (1, 1));
        assert_eq!(f.quantity, Quantity::Acceleration);
    }

    #[test]
    fn wrong_start_pose_is_reported() {
        let fer = RobotModel::Fer.limits();
        let traj = min_jerk(0, 0.2, 1.0, HOME);
        let mut other = HOME;
        other[3] += 0.01;
        let v = verify(&traj, &fer, RestTolerance::default(), Some(&other));
        let f = v.first_violation.unwrap();
        assert_eq!((f.joint, f.quantity), (4, Quantity::StartPose));
    }

    #[test]
    fn stopping_while_moving_is_caught_at_the_end() {
        let fer = RobotModel::Fer.limits();
        let mut traj = min_jerk(0, 0.2, 1.0, HOME);
        traj.truncate(traj.len() / 2);
        let v = verify(&traj, &fer, RestTolerance::default(), None);
        let f = v.first_violation.unwrap();
        assert_eq!(f.sample, traj.len() - 1);
        assert!(matches!(
            f.quantity,
            Quantity::EndVelocity | Quantity::Acceleration
        ));
    }

    #[test]
    fn position_limit_and_nan_are_violations() {
        let fer = RobotModel::Fer.limits();
        let mut base = HOME;
        base[3] = -0.05; // above joint 4's q_max = -0.0698
        let traj = vec![base; 10];
        let v = verify(&traj, &fer, RestTolerance::default(), None);
        let f = v.first_violation.unwrap();
        assert_eq!((f.joint, f.sample, f.quantity), (4, 0, Quantity::Position));
        assert_eq!(f.limit, -0.0698);

        let mut traj = vec![HOME; 10];
        traj[5][2] = f64::NAN;
        let v = verify(&traj, &fer, RestTolerance::default(), None);
        let f = v.first_violation.unwrap();
        assert_eq!((f.joint, f.sample, f.quantity), (3, 5, Quantity::NotFinite));
    }

    #[test]
    fn fr3_curve_rejects_fast_motion_near_the_limit_that_the_box_allows() {
        let fr3 = RobotModel::Fr3.limits();
        // Joint 2 at 0.94 rad/s, 0.17 rad from the curve's end: inside the box (2.62) but above
        // the curve (0.73 rad/s there).
        let mut base = HOME;
        base[1] = 1.5;
        let traj = min_jerk(1, 0.25, 0.5, base);
        let v = verify(&traj, &fr3, RestTolerance::default(), None);
        let f = v.first_violation.expect("curve violation");
        assert_eq!((f.joint, f.quantity), (2, Quantity::Velocity));
        assert!(f.value < fr3.dq_max[1]);
        // The FER's box alone accepts the same motion.
        let fer = RobotModel::Fer.limits();
        let v = verify(&traj, &fer, RestTolerance::default(), None);
        assert!(v.passed(), "{:?}", v.first_violation);
    }

    #[test]
    fn a_message_never_prints_a_value_equal_to_its_limit() {
        let v = Violation {
            joint: 3,
            sample: 7,
            quantity: Quantity::Velocity,
            value: -2.1315000000000004,
            limit: -2.1315,
        };
        let text = v.to_string();
        assert!(text.contains("-2.1315000000000004"), "{text}");
        assert!(text.contains("limit -2.1315"), "{text}");
    }

    #[test]
    fn the_fci_checker_accepts_every_quantity_exactly_at_its_limit() {
        // One joint, values built so each quantity hits its limit exactly at some step.
        let mut lim = RobotModel::Fer.limits();
        lim.dq_max = [1.0; JOINTS];
        lim.ddq_max = [1000.0; JOINTS];
        lim.dddq_max = [1e6; JOINTS];
        let mut checker = FciChecker::at_rest(&lim, &HOME);
        let mut q = HOME;
        let mut violations = Vec::new();
        // Step 1: velocity 1e-3/1e-3 = 1 rad/s (= dq_max), acceleration 1000 (= ddq_max),
        // jerk 1e6 (= dddq_max): all three exactly at their limits in one step.
        q[0] += 1e-3;
        let step = checker.step(&q, 1, true, &mut |v| violations.push(v));
        assert_eq!(step.velocity[0], 1.0);
        assert_eq!(step.acceleration[0], 1000.0);
        assert_eq!(step.jerk[0], 1e6);
        assert!(violations.is_empty(), "{violations:?}");
        // A position exactly at q_max.
        let mut at_max = HOME;
        at_max[3] = lim.q_max[3];
        let mut checker = FciChecker::at_rest(&lim, &at_max);
        checker.step(&at_max, 1, true, &mut |v| violations.push(v));
        assert!(violations.is_empty(), "{violations:?}");
        // One ulp above each fails.
        let mut lim_tight = lim.clone();
        lim_tight.dq_max[0] = f64::from_bits(1.0f64.to_bits() - 1);
        let mut checker = FciChecker::at_rest(&lim_tight, &HOME);
        let mut q = HOME;
        q[0] += 1e-3;
        checker.step(&q, 1, true, &mut |v| violations.push(v));
        assert_eq!(violations.len(), 1);
        assert_eq!(violations[0].quantity, Quantity::Velocity);
    }

    #[test]
    fn the_rest_band_is_inclusive() {
        let fer = RobotModel::Fer.limits();
        // A last step of exactly the band's velocity.
        let mut traj = vec![HOME; 5];
        traj[4][0] += 1e-6;
        let band = (traj[4][0] - traj[3][0]) / DT;
        let accel = (traj[4][0] - 2.0 * traj[3][0] + traj[2][0]) / (DT * DT);
        let rest = RestTolerance {
            velocity: band,
            acceleration: accel,
        };
        let v = verify(&traj, &fer, rest, None);
        assert!(
            !v.first_violation.as_ref().is_some_and(|f| matches!(
                f.quantity,
                Quantity::EndVelocity | Quantity::EndAcceleration
            )),
            "{:?}",
            v.first_violation
        );
    }

    #[test]
    fn exactly_at_the_limit_passes_just_above_fails() {
        let mut lim = RobotModel::Fer.limits();
        lim.dq_max = [1.0; JOINTS];
        lim.ddq_max = [1e9; JOINTS];
        lim.dddq_max = [1e15; JOINTS];
        // Constant 1 rad/s after a step: velocity exactly at the limit.
        let mut traj: Vec<Joints> = (0..20)
            .map(|k| {
                let mut q = HOME;
                q[0] = k as f64 * 1e-3;
                q
            })
            .collect();
        let n = traj.len();
        let last = traj[n - 1];
        traj.extend(std::iter::repeat_n(last, 3));
        let rest = RestTolerance {
            velocity: 10.0,
            acceleration: 1e9,
        };
        let v_max = traj
            .windows(2)
            .map(|w| (w[1][0] - w[0][0]) / DT)
            .fold(0.0, f64::max);
        lim.dq_max = [v_max; JOINTS];
        let v = verify(&traj, &lim, rest, None);
        assert!(v.passed(), "{:?}", v.first_violation);
        lim.dq_max = [v_max * (1.0 - 1e-12); JOINTS];
        let v = verify(&traj, &lim, rest, None);
        assert_eq!(v.first_violation.unwrap().quantity, Quantity::Velocity);
    }
}
