//! Rigid transforms and rotations as they are written in configuration files: a translation in
//! metres and a rotation as an axis and an angle in degrees (unambiguous, unlike Euler angles,
//! and readable, unlike quaternions).

use crate::error::DemonstrationError;
use nalgebra::{Isometry3, Translation3, Unit, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

/// A rotation by `angle_deg` about `axis` (any non-zero length; normalised).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AxisAngle {
    pub axis: [f64; 3],
    pub angle_deg: f64,
}

impl AxisAngle {
    pub const IDENTITY: AxisAngle = AxisAngle {
        axis: [0.0, 0.0, 1.0],
        angle_deg: 0.0,
    };

    pub fn to_rotation(
        &self,
        field: &'static str,
    ) -> Result<UnitQuaternion<f64>, DemonstrationError> {
        let axis = Vector3::from(self.axis);
        if !axis.iter().all(|v| v.is_finite()) || axis.norm() < 1e-12 || !self.angle_deg.is_finite()
        {
            return Err(DemonstrationError::InvalidConfig {
                field,
                reason: format!(
                    "axis {:?} / angle {} deg is not a rotation",
                    self.axis, self.angle_deg
                ),
            });
        }
        Ok(UnitQuaternion::from_axis_angle(
            &Unit::new_normalize(axis),
            self.angle_deg.to_radians(),
        ))
    }

    /// The axis-angle of a rotation (for defaults computed from compositions).
    pub fn from_rotation(rotation: &UnitQuaternion<f64>) -> AxisAngle {
        match rotation.axis_angle() {
            Some((axis, angle)) => AxisAngle {
                axis: [axis.x, axis.y, axis.z],
                angle_deg: angle.to_degrees(),
            },
            None => AxisAngle::IDENTITY,
        }
    }
}

/// A rigid transform `parent_from_child`: rotation then translation.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RigidTransform {
    pub translation_m: [f64; 3],
    pub rotation: AxisAngle,
}

impl RigidTransform {
    pub fn to_isometry(&self, field: &'static str) -> Result<Isometry3<f64>, DemonstrationError> {
        if !self.translation_m.iter().all(|v| v.is_finite()) {
            return Err(DemonstrationError::InvalidConfig {
                field,
                reason: format!("translation {:?} is not finite", self.translation_m),
            });
        }
        Ok(Isometry3::from_parts(
            Translation3::from(Vector3::from(self.translation_m)),
            self.rotation.to_rotation(field)?,
        ))
    }
}
