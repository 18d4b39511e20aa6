//! Franka joint-limit profiles (`docs/fci.md`, "Which robots, which tables").
//!
//! The numbers are facts from Franka's documentation (and, for the FR3 velocity curves, from the
//! constants libfranka and the robot's own URDF use); they are kept in code rather than in the TOML
//! so a typo in a config file can never loosen a limit. A config file only *chooses* a profile.

use serde::{Deserialize, Serialize};

/// Number of joints of a Franka arm.
pub const JOINTS: usize = 7;

/// Which robot (and which edition of Franka's limit table) an arm is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum RobotModel {
    /// Franka Emika Robot (Panda); its table is unchanged since 2018.
    #[serde(rename = "fer")]
    Fer,
    /// Franka Research 3 with the 2022-08 to 2025-10 table (the one the paper used) and the
    /// position-dependent velocity curves libfranka 0.11-0.15 and the robot's URDF report.
    #[serde(rename = "fr3")]
    Fr3,
    /// Franka Research 3 with the table published on 2025-10-14 and its curve constants.
    #[serde(rename = "fr3-2025")]
    Fr3_2025,
}

impl RobotModel {
    /// All models, for listings and error messages.
    pub const ALL: [RobotModel; 3] = [RobotModel::Fer, RobotModel::Fr3, RobotModel::Fr3_2025];

    /// The name used in config files and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            RobotModel::Fer => "fer",
            RobotModel::Fr3 => "fr3",
            RobotModel::Fr3_2025 => "fr3-2025",
        }
    }

    /// Parses the config/CLI name.
    pub fn from_name(name: &str) -> Option<RobotModel> {
        RobotModel::ALL.into_iter().find(|m| m.name() == name)
    }

    /// The full (100 %) limits the robot's controller enforces.
    pub fn limits(self) -> JointLimits {
        match self {
            RobotModel::Fer => fer_limits(),
            RobotModel::Fr3 => fr3_2024_limits(),
            RobotModel::Fr3_2025 => fr3_2025_limits(),
        }
    }
}

impl std::fmt::Display for RobotModel {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// The FR3's position-dependent velocity limit (`docs/fci.md`, "The FR3's velocity curves"):
/// `dq_max_i(q) = min(dq_max_i, max(0, -offset_i + sqrt(max(0, 2 ddq_dec_i (q_max_i - q_i)))))`
/// and the mirrored lower curve. A fixed box is not safe near the joint limits of an FR3.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct VelocityCurve {
    /// Upper position at which the upper velocity limit reaches zero-plus-offset (rad).
    pub q_max: [f64; JOINTS],
    /// Lower position of the mirrored curve (rad).
    pub q_min: [f64; JOINTS],
    /// Velocity offset subtracted from the braking curve (rad/s).
    pub dq_offset: [f64; JOINTS],
    /// Braking deceleration of the curve (rad/s²).
    pub ddq_dec: [f64; JOINTS],
    /// Factor applied to the curve's velocities (1 for the robot, the margin for a planner
    /// envelope).
    pub scale: f64,
}

impl VelocityCurve {
    /// Upper velocity limit of joint `j` at position `q` (not yet capped by the box `dq_max`).
    pub fn upper(&self, j: usize, q: f64) -> f64 {
        let braking = (2.0 * self.ddq_dec[j] * (self.q_max[j] - q))
            .max(0.0)
            .sqrt();
        self.scale * (braking - self.dq_offset[j]).max(0.0)
    }

    /// Lower velocity limit of joint `j` at position `q` (a non-positive number).
    pub fn lower(&self, j: usize, q: f64) -> f64 {
        let braking = (2.0 * self.ddq_dec[j] * (q - self.q_min[j]))
            .max(0.0)
            .sqrt();
        self.scale * (self.dq_offset[j] - braking).min(0.0)
    }

    /// Derivative d(upper)/dq where the curve is active (used to linearise it in the planner).
    pub fn upper_slope(&self, j: usize, q: f64) -> f64 {
        let arg = 2.0 * self.ddq_dec[j] * (self.q_max[j] - q);
        if arg <= 0.0 || arg.sqrt() <= self.dq_offset[j] {
            return 0.0;
        }
        -self.scale * self.ddq_dec[j] / arg.sqrt()
    }

    /// Derivative d(lower)/dq where the curve is active.
    pub fn lower_slope(&self, j: usize, q: f64) -> f64 {
        let arg = 2.0 * self.ddq_dec[j] * (q - self.q_min[j]);
        if arg <= 0.0 || arg.sqrt() <= self.dq_offset[j] {
            return 0.0;
        }
        -self.scale * self.ddq_dec[j] / arg.sqrt()
    }
}

/// Joint limits as the Franka controller checks them on a joint-position command: position box,
/// and velocity / acceleration / jerk from backward differences at 1 ms (`docs/fci.md`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct JointLimits {
    /// A name for messages ("fer", "fr3", "strictest(fer,fr3)@98%").
    pub name: String,
    /// Lower position limits (rad).
    pub q_min: [f64; JOINTS],
    /// Upper position limits (rad).
    pub q_max: [f64; JOINTS],
    /// Velocity limits (rad/s), symmetric.
    pub dq_max: [f64; JOINTS],
    /// Acceleration limits (rad/s²), symmetric.
    pub ddq_max: [f64; JOINTS],
    /// Jerk limits (rad/s³), symmetric.
    pub dddq_max: [f64; JOINTS],
    /// Position-dependent velocity curves (FR3 only).
    pub velocity_curve: Option<VelocityCurve>,
}

impl JointLimits {
    /// The upper velocity limit of joint `j` at position `q`: the box, and the curve when present.
    pub fn velocity_upper(&self, j: usize, q: f64) -> f64 {
        match &self.velocity_curve {
            Some(c) => c.upper(j, q).min(self.dq_max[j]),
            None => self.dq_max[j],
        }
    }

    /// The lower velocity limit of joint `j` at position `q` (non-positive).
    pub fn velocity_lower(&self, j: usize, q: f64) -> f64 {
        match &self.velocity_curve {
            Some(c) => c.lower(j, q).max(-self.dq_max[j]),
            None => -self.dq_max[j],
        }
    }

    /// Checks the numbers are usable (finite, positive, ordered): protects against a corrupted
    /// profile rather than against Franka's tables.
    pub fn check(&self) -> Result<(), String> {
        for j in 0..JOINTS {
            let finite = [
                self.q_min[j],
                self.q_max[j],
                self.dq_max[j],
                self.ddq_max[j],
                self.dddq_max[j],
            ]
            .iter()
            .all(|v| v.is_finite());
            if !finite {
                return Err(format!("joint {}: a limit is not finite", j + 1));
            }
            if self.q_min[j] >= self.q_max[j] {
                return Err(format!(
                    "joint {}: q_min {} is not below q_max {}",
                    j + 1,
                    self.q_min[j],
                    self.q_max[j]
                ));
            }
            if self.dq_max[j] <= 0.0 || self.ddq_max[j] <= 0.0 || self.dddq_max[j] <= 0.0 {
                return Err(format!(
                    "joint {}: velocity, acceleration and jerk limits must be positive",
                    j + 1
                ));
            }
        }
        Ok(())
    }
}

fn fer_limits() -> JointLimits {
    JointLimits {
        name: "fer".into(),
        q_min: [
            -2.8973, -1.7628, -2.8973, -3.0718, -2.8973, -0.0175, -2.8973,
        ],
        q_max: [2.8973, 1.7628, 2.8973, -0.0698, 2.8973, 3.7525, 2.8973],
        dq_max: [2.1750, 2.1750, 2.1750, 2.1750, 2.6100, 2.6100, 2.6100],
        ddq_max: [15.0, 7.5, 10.0, 12.5, 15.0, 20.0, 20.0],
        dddq_max: [7500.0, 3750.0, 5000.0, 6250.0, 7500.0, 10000.0, 10000.0],
        velocity_curve: None,
    }
}

fn fr3_2024_limits() -> JointLimits {
    JointLimits {
        name: "fr3".into(),
        q_min: [-2.7437, -1.7837, -2.9007, -3.0421, -2.8065, 0.5445, -3.0159],
        q_max: [2.7437, 1.7837, 2.9007, -0.1518, 2.8065, 4.5169, 3.0159],
        dq_max: [2.62, 2.62, 2.62, 2.62, 5.26, 4.18, 5.26],
        ddq_max: [10.0; JOINTS],
        dddq_max: [5000.0; JOINTS],
        // libfranka 0.11-0.15 `rate_limiting.h` constants, identical to the <limit> and
        // <position_based_velocity_limits> of the FR3 URDF the robot reports.
        velocity_curve: Some(VelocityCurve {
            q_max: [2.7501, 1.7918, 2.9065, -0.1458, 2.8101, 4.5205, 3.0196],
            q_min: [
                -2.7501, -1.7918, -2.9065, -3.0481, -2.8101, 0.54092, -3.0196,
            ],
            dq_offset: [0.30, 0.20, 0.20, 0.30, 0.35, 0.35, 0.35],
            ddq_dec: [6.0, 2.585, 3.5, 4.0, 17.0, 5.5, 17.0],
            scale: 1.0,
        }),
    }
}

fn fr3_2025_limits() -> JointLimits {
    let q_min = [-2.9007, -1.8361, -2.9007, -3.0770, -2.8763, 0.4398, -3.0508];
    let q_max = [2.9007, 1.8361, 2.9007, -0.1169, 2.8763, 4.6216, 3.0508];
    JointLimits {
        name: "fr3-2025".into(),
        q_min,
        q_max,
        dq_max: [2.62, 2.62, 2.62, 2.62, 5.26, 4.18, 5.26],
        ddq_max: [10.0; JOINTS],
        dddq_max: [5000.0; JOINTS],
        velocity_curve: Some(VelocityCurve {
            q_max,
            q_min,
            dq_offset: [0.6599, 0.2517, 0.2000, 0.3533, 0.5757, 0.4878, 0.4628],
            ddq_dec: [6.0, 2.585, 3.5, 4.0, 17.0, 5.5, 17.0],
            scale: 1.0,
        }),
    }
}
