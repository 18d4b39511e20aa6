//! A single arm's joint trajectory sampled every millisecond.

use bilbo_config::JOINTS;

/// The control period of the Franka controller (s).
pub const DT: f64 = 0.001;
/// The control rate (Hz).
pub const RATE_HZ: f64 = 1000.0;

/// One value per joint.
pub type Joints = [f64; JOINTS];

/// Positions (what is commanded) with the generator's own velocities and accelerations (kept for
/// plots and reports; the verifier ignores them and differentiates the positions as FCI does).
/// Sample `k` is at `t = k · DT`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct JointTrajectory {
    /// Commanded positions (rad).
    pub positions: Vec<Joints>,
    /// Velocities (rad/s) as the generator computed them.
    pub velocities: Vec<Joints>,
    /// Accelerations (rad/s²) as the generator computed them.
    pub accelerations: Vec<Joints>,
}

impl JointTrajectory {
    /// A trajectory whose velocities and accelerations are the backward differences of
    /// `positions` (from rest before the first sample).
    pub fn from_positions(positions: Vec<Joints>) -> Self {
        let (velocities, accelerations) = backward_differences(&positions);
        JointTrajectory {
            positions,
            velocities,
            accelerations,
        }
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.positions.len()
    }

    /// No samples at all.
    pub fn is_empty(&self) -> bool {
        self.positions.is_empty()
    }

    /// Duration from the first to the last sample (s).
    pub fn duration(&self) -> f64 {
        self.positions.len().saturating_sub(1) as f64 * DT
    }

    /// The same motion with joints whose index is in `joints` (0-based) negated: BILBO's second
    /// arm runs the first arm's trajectory with joints 1, 3, 5, 7 mirrored.
    pub fn mirrored(&self, joints: &[usize]) -> Self {
        let flip = |rows: &[Joints]| -> Vec<Joints> {
            rows.iter()
                .map(|r| {
                    let mut r = *r;
                    for &j in joints {
                        if j < JOINTS {
                            r[j] = -r[j];
                        }
                    }
                    r
                })
                .collect()
        };
        JointTrajectory {
            positions: flip(&self.positions),
            velocities: flip(&self.velocities),
            accelerations: flip(&self.accelerations),
        }
    }
}

/// Backward-difference velocity and acceleration, from rest at the first sample.
pub fn backward_differences(positions: &[Joints]) -> (Vec<Joints>, Vec<Joints>) {
    let mut v = vec![[0.0; JOINTS]; positions.len()];
    let mut a = vec![[0.0; JOINTS]; positions.len()];
    for k in 1..positions.len() {
        for j in 0..JOINTS {
            v[k][j] = (positions[k][j] - positions[k - 1][j]) / DT;
            a[k][j] = (v[k][j] - v[k - 1][j]) / DT;
        }
    }
    (v, a)
}
