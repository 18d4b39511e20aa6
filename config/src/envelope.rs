//! The planner's limit envelope: the strictest of several arms' limits, shrunk by a margin.
//!
//! The paper plans one trajectory for both arms with "98 % of the strictest position, velocity and
//! acceleration limits". Two traps (`docs/fci.md`, "The planner's envelope"): position ranges
//! must shrink about their centre (joints 4 and 6 are not symmetric about zero, so `0.98*q`
//! would *widen* them), and the FR3's position-dependent velocity curve must stay part of the
//! envelope.

use crate::robot::{JOINTS, JointLimits, VelocityCurve};

/// The element-wise strictest of `arms`, with every quantity scaled by `margin` (position ranges
/// about their centre). `margin` is in (0, 1].
pub fn strictest(arms: &[&JointLimits], margin: f64) -> JointLimits {
    let mut q_min = [f64::NEG_INFINITY; JOINTS];
    let mut q_max = [f64::INFINITY; JOINTS];
    let mut dq_max = [f64::INFINITY; JOINTS];
    let mut ddq_max = [f64::INFINITY; JOINTS];
    let mut dddq_max = [f64::INFINITY; JOINTS];
    let mut curve: Option<VelocityCurve> = None;
    for arm in arms {
        for j in 0..JOINTS {
            q_min[j] = q_min[j].max(arm.q_min[j]);
            q_max[j] = q_max[j].min(arm.q_max[j]);
            dq_max[j] = dq_max[j].min(arm.dq_max[j]);
            ddq_max[j] = ddq_max[j].min(arm.ddq_max[j]);
            dddq_max[j] = dddq_max[j].min(arm.dddq_max[j]);
        }
        // Two different curves cannot be merged into one of this form; keep the one that is
        // stricter at every position of the common range by taking the tighter parameters.
        if let Some(c) = arm.velocity_curve {
            curve = Some(match curve {
                None => c,
                Some(prev) => merge_curves(&prev, &c),
            });
        }
    }
    for j in 0..JOINTS {
        let centre = 0.5 * (q_min[j] + q_max[j]);
        let half = 0.5 * (q_max[j] - q_min[j]) * margin;
        q_min[j] = centre - half;
        q_max[j] = centre + half;
        dq_max[j] *= margin;
        ddq_max[j] *= margin;
        dddq_max[j] *= margin;
    }
    if let Some(c) = curve.as_mut() {
        c.scale *= margin;
    }
    let names: Vec<&str> = arms.iter().map(|a| a.name.as_str()).collect();
    JointLimits {
        name: format!("strictest({})@{:.0}%", names.join(","), margin * 100.0),
        q_min,
        q_max,
        dq_max,
        ddq_max,
        dddq_max,
        velocity_curve: curve,
    }
}

/// One arm's own limits scaled by `margin` (the "per-arm" envelope).
pub fn scaled(arm: &JointLimits, margin: f64) -> JointLimits {
    let mut out = strictest(&[arm], margin);
    out.name = format!("{}@{:.0}%", arm.name, margin * 100.0);
    out
}

/// `limits` with its velocity curve moved `allowance` (rad) towards each joint limit: the upper
/// limit at `q` becomes the old one at `q + allowance`, the lower one the old one at
/// `q - allowance`. A velocity within it is within the original curve at every position up to
/// `allowance` from `q`, because the upper curve falls and the lower one rises towards the
/// limit. The box limits and a curve-less (FER) table are unchanged.
pub fn with_curve_tracking(limits: &JointLimits, allowance: f64) -> JointLimits {
    let mut out = limits.clone();
    if let Some(c) = out.velocity_curve.as_mut() {
        for j in 0..JOINTS {
            c.q_max[j] -= allowance;
            c.q_min[j] += allowance;
        }
    }
    out
}

/// A curve below both inputs everywhere: the braking curve reaches zero earlier with the smaller
/// `q_max`, larger `q_min` and larger offset, and rises slower with the smaller deceleration.
fn merge_curves(a: &VelocityCurve, b: &VelocityCurve) -> VelocityCurve {
    let mut out = *a;
    for j in 0..JOINTS {
        out.q_max[j] = a.q_max[j].min(b.q_max[j]);
        out.q_min[j] = a.q_min[j].max(b.q_min[j]);
        out.dq_offset[j] = a.dq_offset[j].max(b.dq_offset[j]);
        out.ddq_dec[j] = a.ddq_dec[j].min(b.ddq_dec[j]);
    }
    out.scale = a.scale.min(b.scale);
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::RobotModel;

    #[test]
    fn a_tracked_curve_holds_the_robots_curve_at_every_position_within_the_allowance() {
        let fr3 = RobotModel::Fr3.limits();
        let allowance = 0.05;
        let tracked = with_curve_tracking(&fr3, allowance);
        let mut tighter = 0;
        for j in 0..JOINTS {
            assert_eq!(tracked.q_min[j], fr3.q_min[j], "the box is unchanged");
            assert_eq!(tracked.q_max[j], fr3.q_max[j], "the box is unchanged");
            for k in 0..=400 {
                let q = fr3.q_min[j] + (fr3.q_max[j] - fr3.q_min[j]) * k as f64 / 400.0;
                let (up, down) = (tracked.velocity_upper(j, q), tracked.velocity_lower(j, q));
                // At e = ±allowance the two are the same curve point, computed in another
                // order: equal to rounding.
                for e in [
                    -allowance,
                    -0.5 * allowance,
                    0.0,
                    0.5 * allowance,
                    allowance,
                ] {
                    let at = format!("joint {} q {q} e {e}", j + 1);
                    assert!(up <= fr3.velocity_upper(j, q + e) + 1e-12, "{at}: {up}");
                    assert!(down >= fr3.velocity_lower(j, q + e) - 1e-12, "{at}: {down}");
                }
                tighter += usize::from(up < fr3.velocity_upper(j, q));
            }
        }
        assert!(tighter > 0, "the allowance changes the curve somewhere");
        let fer = RobotModel::Fer.limits();
        assert_eq!(
            with_curve_tracking(&fer, allowance),
            fer,
            "no curve, nothing to move"
        );
    }

    #[test]
    fn strictest_of_fer_and_fr3_at_98_percent_matches_franka_md_table() {
        let fer = RobotModel::Fer.limits();
        let fr3 = RobotModel::Fr3.limits();
        let env = strictest(&[&fer, &fr3], 0.98);
        // The strictest(fer, fr3) @ 98 % table of docs/fci.md (4 decimals there).
        let max = [2.6888, 1.7275, 2.8394, -0.1807, 2.7504, 3.7204, 2.8394];
        let min = [-2.6888, -1.7275, -2.8394, -3.0132, -2.7504, 0.5766, -2.8394];
        for j in 0..JOINTS {
            assert!(
                (env.q_max[j] - max[j]).abs() < 6e-5,
                "q_max joint {}",
                j + 1
            );
            assert!(
                (env.q_min[j] - min[j]).abs() < 6e-5,
                "q_min joint {}",
                j + 1
            );
        }
        let dq = [2.1315, 2.1315, 2.1315, 2.1315, 2.5578, 2.5578, 2.5578];
        let ddq = [9.8, 7.35, 9.8, 9.8, 9.8, 9.8, 9.8];
        let dddq = [4900.0, 3675.0, 4900.0, 4900.0, 4900.0, 4900.0, 4900.0];
        for j in 0..JOINTS {
            assert!((env.dq_max[j] - dq[j]).abs() < 1e-4);
            assert!((env.ddq_max[j] - ddq[j]).abs() < 1e-12);
            assert!((env.dddq_max[j] - dddq[j]).abs() < 1e-9);
        }
        // The naive 0.98*q would put joint 4's max outside the FR3's limit; ours stays inside.
        assert!(env.q_max[3] < fr3.q_max[3]);
        assert!(env.q_min[5] > fr3.q_min[5]);
        assert!(env.velocity_curve.is_some());
    }

    #[test]
    fn fr3_curve_at_the_edge_of_the_98_percent_box_matches_franka_md() {
        // docs/fci.md: the FR3's upper dq limit at the q_max edge of the 98 % box.
        let fr3 = RobotModel::Fr3.limits();
        let edge = [2.6888, 1.7275, 2.8394, -0.1807, 2.7504, 3.7204, 2.8394];
        let expected = [0.557, 0.376, 0.486, 0.228, 1.075, 2.617, 2.126];
        for j in 0..JOINTS {
            let v = fr3
                .velocity_curve
                .as_ref()
                .map(|c| c.upper(j, edge[j]))
                .unwrap();
            assert!((v - expected[j]).abs() < 2e-3, "joint {}: {v}", j + 1);
        }
        // Lower curve mirrors it.
        let c = fr3.velocity_curve.unwrap();
        assert!((c.lower(0, -2.6888) + 0.557).abs() < 2e-3);
    }

    #[test]
    fn curve_slope_matches_finite_difference() {
        let c = RobotModel::Fr3.limits().velocity_curve.unwrap();
        for j in 0..JOINTS {
            let q = c.q_max[j] - 0.3;
            let h = 1e-7;
            let fd = (c.upper(j, q + h) - c.upper(j, q - h)) / (2.0 * h);
            assert!((fd - c.upper_slope(j, q)).abs() < 1e-5);
            let q = c.q_min[j] + 0.3;
            let fd = (c.lower(j, q + h) - c.lower(j, q - h)) / (2.0 * h);
            assert!((fd - c.lower_slope(j, q)).abs() < 1e-5);
        }
    }
}
