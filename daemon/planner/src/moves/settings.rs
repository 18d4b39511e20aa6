//! How the small moves are timed: fractions of each arm's own limits for a joint move,
//! Cartesian speed, acceleration and jerk for a refinement; every key checked before use.

use serde::{Deserialize, Serialize};

use super::MoveError;

/// How the small moves are timed (a `[planner.moves]`-style section; every key has a default).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MoveSettings {
    /// Joint move: fraction of each arm's own velocity limit (box and FR3 curve), in (0, 1).
    pub joint_velocity_fraction: f64,
    /// Joint move: fraction of each arm's own acceleration limit, in (0, 1).
    pub joint_acceleration_fraction: f64,
    /// Joint move: fraction of each arm's own jerk limit, in (0, 1).
    pub joint_jerk_fraction: f64,
    /// Refinement: top speed of each TCP along its line (m/s).
    pub refinement_speed_m_s: f64,
    /// Refinement: top acceleration along the line (m/s²).
    pub refinement_acceleration_m_s2: f64,
    /// Refinement: top jerk along the line (m/s³).
    pub refinement_jerk_m_s3: f64,
    /// Refinement: the largest |change of the gripper distance| one move may make (m).
    pub max_refinement_delta_m: f64,
}

impl Default for MoveSettings {
    fn default() -> Self {
        MoveSettings {
            // A calm repositioning move, well inside the limits the fling uses.
            joint_velocity_fraction: 0.3,
            joint_acceleration_fraction: 0.2,
            joint_jerk_fraction: 0.05,
            // Quasi-static: a 1 cm distance step (5 mm per gripper) takes about half a second.
            refinement_speed_m_s: 0.02,
            refinement_acceleration_m_s2: 0.1,
            refinement_jerk_m_s3: 1.0,
            max_refinement_delta_m: 0.1,
        }
    }
}

impl MoveSettings {
    /// Checks every key's domain.
    pub fn validate(&self) -> Result<(), MoveError> {
        for (key, value) in [
            ("joint_velocity_fraction", self.joint_velocity_fraction),
            (
                "joint_acceleration_fraction",
                self.joint_acceleration_fraction,
            ),
            ("joint_jerk_fraction", self.joint_jerk_fraction),
        ] {
            if !(value.is_finite() && value > 0.0 && value < 1.0) {
                return Err(MoveError::InvalidSetting {
                    key,
                    value,
                    reason: "must be a fraction in (0, 1): the verifier needs the margin",
                });
            }
        }
        for (key, value, max) in [
            ("refinement_speed_m_s", self.refinement_speed_m_s, 0.5),
            (
                "refinement_acceleration_m_s2",
                self.refinement_acceleration_m_s2,
                5.0,
            ),
            ("refinement_jerk_m_s3", self.refinement_jerk_m_s3, 100.0),
            ("max_refinement_delta_m", self.max_refinement_delta_m, 0.5),
        ] {
            if !(value.is_finite() && value > 0.0 && value <= max) {
                return Err(MoveError::InvalidSetting {
                    key,
                    value,
                    reason: "must be positive and small (refinement moves are quasi-static: \
                             speed <= 0.5 m/s, acceleration <= 5 m/s^2, jerk <= 100 m/s^3, \
                             delta <= 0.5 m)",
                });
            }
        }
        Ok(())
    }
}
