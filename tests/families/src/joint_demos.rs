//! Ordinary one-arm joint demonstrations: what a lab member records when they move an arm by
//! hand or script a move. Each case is a minimum-jerk motion between random poses inside the
//! planner envelope (from the centre of each joint's range out to 1 % inside its edge), at a
//! random duration and sample rate, optionally returning to its start (g ≈ y0) and optionally
//! with a smooth bump in the middle.

use bilbo_config::JointLimits;
use bilbo_trajectory::{JointDemo, Joints};
use chacha20::ChaCha8Rng;
use rand::{RngExt, SeedableRng};

/// The rates a case is sampled at (Hz): motion capture, teleoperation logs, the robot itself.
pub const RATES_HZ: [f64; 6] = [60.0, 100.0, 120.0, 240.0, 500.0, 1000.0];

/// One generated demonstration and how it was made.
#[derive(Debug, Clone)]
pub struct JointDemoCase {
    /// `"joint-<seed>-<index>"`: enough to regenerate it.
    pub name: String,
    /// What it is, for failure messages.
    pub description: String,
    /// The demonstration.
    pub demo: JointDemo,
}

/// `count` cases from `seed`, inside `envelope` (the planner envelope of the arm they are
/// planned for). The same seed always gives the same cases.
pub fn joint_demo_family(seed: u64, count: usize, envelope: &JointLimits) -> Vec<JointDemoCase> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..count)
        .map(|index| one_case(&mut rng, seed, index, envelope))
        .collect()
}

fn one_case(
    rng: &mut ChaCha8Rng,
    seed: u64,
    index: usize,
    envelope: &JointLimits,
) -> JointDemoCase {
    let duration = rng.random_range(0.8..5.0);
    let rate = RATES_HZ[rng.random_range(0..RATES_HZ.len())];
    let returns = rng.random_bool(0.3);
    let bump = rng.random_bool(0.5);
    // How far out the poses may go: half the cases reach the band next to the limits.
    let reach = if rng.random_bool(0.5) { 0.99 } else { 0.6 };
    let pose = |rng: &mut ChaCha8Rng| -> Joints {
        std::array::from_fn(|j| {
            let centre = 0.5 * (envelope.q_min[j] + envelope.q_max[j]);
            let half = 0.5 * (envelope.q_max[j] - envelope.q_min[j]);
            centre + reach * half * rng.random_range(-1.0..1.0)
        })
    };
    let start = pose(rng);
    let goal = if returns { start } else { pose(rng) };
    let via = pose(rng);
    // The bump: a smooth excursion toward a third pose, at most the room left inside the band.
    let bump_size: Joints = std::array::from_fn(|j| {
        if bump {
            0.3 * rng.random_range(0.0..1.0) * (via[j] - 0.5 * (start[j] + goal[j]))
        } else {
            0.0
        }
    });
    let bump_at = rng.random_range(0.3..0.7);
    let bump_width = rng.random_range(0.08..0.2);
    let n = ((duration * rate).round() as usize).max(8);
    let lo: Joints = std::array::from_fn(|j| {
        let half = 0.5 * (envelope.q_max[j] - envelope.q_min[j]);
        0.5 * (envelope.q_min[j] + envelope.q_max[j]) - 0.99 * half
    });
    let hi: Joints = std::array::from_fn(|j| {
        let half = 0.5 * (envelope.q_max[j] - envelope.q_min[j]);
        0.5 * (envelope.q_min[j] + envelope.q_max[j]) + 0.99 * half
    });
    let positions: Vec<Joints> = (0..=n)
        .map(|k| {
            let u = k as f64 / n as f64;
            let window = bump_window(u, bump_at, bump_width);
            std::array::from_fn(|j| {
                let path = if returns {
                    // Out to `via` and back: two minimum-jerk halves.
                    let (a, b, s) = if u < 0.5 {
                        (start[j], via[j], min_jerk(2.0 * u))
                    } else {
                        (via[j], goal[j], min_jerk(2.0 * u - 1.0))
                    };
                    a + (b - a) * s
                } else {
                    start[j] + (goal[j] - start[j]) * min_jerk(u)
                };
                (path + bump_size[j] * window).clamp(lo[j], hi[j])
            })
        })
        .collect();
    let description = format!(
        "{duration:.2} s at {rate} Hz, {}{}, poses out to {:.0} % of the half-range",
        if returns {
            "out and back (g = y0)"
        } else {
            "point to point"
        },
        if bump { ", with a bump" } else { "" },
        reach * 100.0
    );
    let demo = JointDemo::new(rate, positions)
        .unwrap_or_else(|e| unreachable!("the generator makes valid demonstrations: {e}"));
    JointDemoCase {
        name: format!("joint-{seed}-{index}"),
        description,
        demo,
    }
}

/// The minimum-jerk profile 10u³ − 15u⁴ + 6u⁵: at rest at both ends.
fn min_jerk(u: f64) -> f64 {
    let u = u.clamp(0.0, 1.0);
    u * u * u * (10.0 - 15.0 * u + 6.0 * u * u)
}

/// A smooth bump (C² and zero outside `centre ± width`) peaking at 1.
fn bump_window(u: f64, centre: f64, width: f64) -> f64 {
    let x = (u - centre) / width;
    if x.abs() >= 1.0 {
        0.0
    } else {
        let c = (0.5 * std::f64::consts::PI * x).cos();
        c * c * c * c
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use bilbo_config::{JOINTS, RobotModel};

    #[test]
    fn cases_are_reproducible_and_inside_the_envelope() {
        let env = RobotModel::Fer.limits();
        let a = joint_demo_family(7, 20, &env);
        let b = joint_demo_family(7, 20, &env);
        for (x, y) in a.iter().zip(&b) {
            assert_eq!(x.demo, y.demo);
        }
        for case in &a {
            let d = &case.demo;
            assert!(
                d.duration() >= 0.79 && d.duration() <= 5.01,
                "{}",
                case.name
            );
            for q in &d.positions {
                for j in 0..JOINTS {
                    assert!(
                        q[j] >= env.q_min[j] && q[j] <= env.q_max[j],
                        "{}",
                        case.name
                    );
                }
            }
            // Starts and ends at rest: the first and last steps are tiny.
            let n = d.positions.len();
            for j in 0..JOINTS {
                let v0 = (d.positions[1][j] - d.positions[0][j]) * d.rate_hz;
                let v1 = (d.positions[n - 1][j] - d.positions[n - 2][j]) * d.rate_hz;
                assert!(
                    v0.abs() < 0.05 && v1.abs() < 0.05,
                    "{}: {v0} {v1}",
                    case.name
                );
            }
        }
        assert!(a.iter().any(|c| c.description.contains("bump")));
        assert!(a.iter().any(|c| c.description.contains("g = y0")));
    }
}
