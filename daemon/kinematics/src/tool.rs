//! The tool: the fixed transform from the flange to the tool centre point (TCP).
//!
//! Kept separate from the arm chain because the same arm carries different tools, and because
//! the analytical IK only needs the flange: a TCP pose is turned into a flange pose by
//! `T_flange = T_tcp · T_tcp→flange`, so any rigid tool works with the closed-form solver, not
//! just the Franka Hand the reference implementation hard-codes.

use nalgebra::{Isometry3, IsometryMatrix3, Rotation3, Translation3, Vector3};

use crate::KinematicsError;

/// Flange → Franka Hand TCP: `rpy = (0, 0, -π/4)` then `z = 0.1034 m`
/// (franka_description `franka_hand_arguments.xacro`; libfranka's default `F_T_EE`).
pub const FRANKA_HAND_TCP_Z: f64 = 0.1034;
/// The hand's rotation about the flange z axis (rad).
pub const FRANKA_HAND_YAW: f64 = -std::f64::consts::FRAC_PI_4;

/// A rigid tool mounted on the flange.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tool {
    flange_to_tcp: IsometryMatrix3<f64>,
    tcp_to_flange: IsometryMatrix3<f64>,
}

impl Tool {
    /// The Franka Hand's TCP (between the fingertips), the frame libfranka calls `EE` by default.
    pub fn franka_hand() -> Self {
        let flange_to_tcp = IsometryMatrix3::from_parts(
            Translation3::new(0.0, 0.0, FRANKA_HAND_TCP_Z),
            Rotation3::from_axis_angle(&Vector3::z_axis(), FRANKA_HAND_YAW),
        );
        Self::from_matrix(flange_to_tcp)
    }

    /// No tool: the TCP is the flange itself.
    pub fn flange() -> Self {
        Self::from_matrix(IsometryMatrix3::identity())
    }

    /// A tool given as the flange → TCP transform.
    ///
    /// # Errors
    /// [`KinematicsError::NonFinite`] when the transform has a NaN or infinite entry.
    pub fn new(flange_to_tcp: &Isometry3<f64>) -> Result<Self, KinematicsError> {
        let finite = flange_to_tcp
            .translation
            .vector
            .iter()
            .all(|v| v.is_finite())
            && flange_to_tcp.rotation.coords.iter().all(|v| v.is_finite());
        if !finite {
            return Err(KinematicsError::NonFinite {
                what: "tool transform",
                index: None,
            });
        }
        Ok(Self::from_matrix(IsometryMatrix3::from_parts(
            flange_to_tcp.translation,
            flange_to_tcp.rotation.to_rotation_matrix(),
        )))
    }

    fn from_matrix(flange_to_tcp: IsometryMatrix3<f64>) -> Self {
        Self {
            flange_to_tcp,
            tcp_to_flange: flange_to_tcp.inverse(),
        }
    }

    /// Flange → TCP.
    #[inline]
    pub fn flange_to_tcp(&self) -> &IsometryMatrix3<f64> {
        &self.flange_to_tcp
    }

    /// TCP → flange (the inverse, precomputed).
    #[inline]
    pub fn tcp_to_flange(&self) -> &IsometryMatrix3<f64> {
        &self.tcp_to_flange
    }
}
