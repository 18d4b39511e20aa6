//! Frames: from the motion-capture frame to a shared robot world, and from the world to each
//! arm's base frame.
//!
//! * **Mocap → world** is one configured rigid transform, `world_from_mocap`. Motive's frame is
//!   Y-up; the robots' world is Z-up. The default is a +90° rotation about X (mocap Y → world Z,
//!   mocap Z → world −Y), the same axis change as the authors' `preprocess.m` (robot x = mocap x,
//!   y = −mocap z, z = mocap y), done as one rotation rather than column swaps.
//! * **Placement.** A human demonstrates wherever they stand in the capture volume; unless the
//!   mocap system is calibrated into the robots' world ([`Placement::AsCalibrated`]), the
//!   demonstration is translated so that the midpoint of the two hands at the first sample lands
//!   on a configured world point ([`Placement::StartMidpointAt`]). Still a rigid motion.
//! * **Orientation.** The orientation of a hand's rigid body says how the markers were stuck to
//!   the glove, nothing about a gripper. What carries over is the hand's *rotation since the
//!   first sample*, in the world frame. [`to_world`] therefore returns, for each sample, the
//!   world position and that rotation Δ(t) (identity at t = 0); [`to_robot_frames`] applies it
//!   to a configured start orientation of each gripper: `R_base_from_world Δ(t)
//!   R_base_from_world⁻¹ · start`, so each gripper turns about the same world axis as the hand.
//! * **World → base**: `base_in_world` per arm (the two bases are known in the world frame).
//!
//! Defaults follow the authors' set-up: bases 1.5 m apart on the world x axis, facing each other
//! (left at x = −0.75 m, right at x = +0.75 m turned 180° about z), the demonstration's start
//! midpoint at (0, 0.05, 0) m (their `preprocess.m` offsets dy = 0.05, dz = 0), grippers pointing
//! down and turned −45° about their axis (their `'ori1'` grip): Rx(180°)·Rz(−45°).

use crate::error::DemonstrationError;
use crate::transform::{AxisAngle, RigidTransform};
use bilbo_mocap::Pose;
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

/// How the demonstration is placed in the world. (`AsCalibrated {}` is a struct variant because
/// serde ignores `deny_unknown_fields` on unit variants of internally tagged enums.)
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "mode", rename_all = "snake_case", deny_unknown_fields)]
pub enum Placement {
    /// The mocap frame is calibrated into the world: `world_from_mocap` alone places it.
    AsCalibrated {},
    /// Translate so that the hands' midpoint at the first sample is at `world_m`.
    StartMidpointAt { world_m: [f64; 3] },
}

/// The frames of the set-up; see the module documentation.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FrameConfig {
    pub world_from_mocap: RigidTransform,
    pub placement: Placement,
    pub left_base_in_world: RigidTransform,
    pub right_base_in_world: RigidTransform,
    /// Each gripper's orientation at the first sample, in its own base frame.
    pub left_gripper_start: AxisAngle,
    pub right_gripper_start: AxisAngle,
}

/// The default gripper start orientation: pointing down, turned −45° about its axis.
pub fn default_gripper_start() -> AxisAngle {
    let down = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI);
    let turn = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), -std::f64::consts::FRAC_PI_4);
    AxisAngle::from_rotation(&(down * turn))
}

impl Default for FrameConfig {
    fn default() -> Self {
        FrameConfig {
            world_from_mocap: RigidTransform {
                translation_m: [0.0; 3],
                rotation: AxisAngle {
                    axis: [1.0, 0.0, 0.0],
                    angle_deg: 90.0,
                },
            },
            placement: Placement::StartMidpointAt {
                world_m: [0.0, 0.05, 0.0],
            },
            left_base_in_world: RigidTransform {
                translation_m: [-0.75, 0.0, 0.0],
                rotation: AxisAngle::IDENTITY,
            },
            right_base_in_world: RigidTransform {
                translation_m: [0.75, 0.0, 0.0],
                rotation: AxisAngle {
                    axis: [0.0, 0.0, 1.0],
                    angle_deg: 180.0,
                },
            },
            left_gripper_start: default_gripper_start(),
            right_gripper_start: default_gripper_start(),
        }
    }
}

/// The configuration as transforms, checked once.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Frames {
    pub world_from_mocap: Isometry3<f64>,
    pub placement: Option<Point3<f64>>,
    pub world_from_left_base: Isometry3<f64>,
    pub world_from_right_base: Isometry3<f64>,
    pub left_gripper_start: UnitQuaternion<f64>,
    pub right_gripper_start: UnitQuaternion<f64>,
}

impl FrameConfig {
    pub fn resolve(&self) -> Result<Frames, DemonstrationError> {
        let placement = match self.placement {
            Placement::AsCalibrated {} => None,
            Placement::StartMidpointAt { world_m } => {
                if !world_m.iter().all(|v| v.is_finite()) {
                    return Err(DemonstrationError::InvalidConfig {
                        field: "frames.placement.world_m",
                        reason: format!("{world_m:?} is not finite"),
                    });
                }
                Some(Point3::from(world_m))
            }
        };
        Ok(Frames {
            world_from_mocap: self
                .world_from_mocap
                .to_isometry("frames.world_from_mocap")?,
            placement,
            world_from_left_base: self
                .left_base_in_world
                .to_isometry("frames.left_base_in_world")?,
            world_from_right_base: self
                .right_base_in_world
                .to_isometry("frames.right_base_in_world")?,
            left_gripper_start: self
                .left_gripper_start
                .to_rotation("frames.left_gripper_start")?,
            right_gripper_start: self
                .right_gripper_start
                .to_rotation("frames.right_gripper_start")?,
        })
    }
}

/// Mocap poses → world positions and world rotations since the first sample (see the module
/// documentation). Both hands move by the same rigid transform, so their geometry is kept.
pub fn to_world(
    left: &[Pose],
    right: &[Pose],
    frames: &Frames,
) -> Result<(Vec<Pose>, Vec<Pose>), DemonstrationError> {
    if left.len() != right.len() {
        return Err(DemonstrationError::LengthMismatch {
            left: left.len(),
            right: right.len(),
        });
    }
    let (Some(l0), Some(r0)) = (left.first(), right.first()) else {
        return Err(DemonstrationError::TooFewSamples {
            step: "to_world",
            found: 0,
            needed: 1,
        });
    };
    let w = &frames.world_from_mocap;
    let shift = match frames.placement {
        None => Vector3::zeros(),
        Some(target) => {
            let start_mid = nalgebra::center(
                &(w * Point3::from(l0.translation.vector)),
                &(w * Point3::from(r0.translation.vector)),
            );
            target - start_mid
        }
    };
    let convert = |poses: &[Pose]| -> Vec<Pose> {
        let q0_inv = poses[0].rotation.inverse();
        poses
            .iter()
            .map(|p| {
                let position = w * Point3::from(p.translation.vector) + shift;
                let since_start_mocap = p.rotation * q0_inv;
                let since_start_world = w.rotation * since_start_mocap * w.rotation.inverse();
                Pose::from_parts(Translation3::from(position.coords), since_start_world)
            })
            .collect()
    };
    Ok((convert(left), convert(right)))
}

/// World positions and rotations since the start → each gripper's pose in its own base frame.
pub fn to_robot_frames(
    left_world: &[Pose],
    right_world: &[Pose],
    frames: &Frames,
) -> (Vec<Pose>, Vec<Pose>) {
    let convert = |poses: &[Pose],
                   world_from_base: &Isometry3<f64>,
                   start: &UnitQuaternion<f64>|
     -> Vec<Pose> {
        let base_from_world = world_from_base.inverse();
        poses
            .iter()
            .map(|p| {
                let position = base_from_world * Point3::from(p.translation.vector);
                let delta_base = base_from_world.rotation * p.rotation * world_from_base.rotation;
                Pose::from_parts(Translation3::from(position.coords), delta_base * start)
            })
            .collect()
    };
    (
        convert(
            left_world,
            &frames.world_from_left_base,
            &frames.left_gripper_start,
        ),
        convert(
            right_world,
            &frames.world_from_right_base,
            &frames.right_gripper_start,
        ),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Unit;

    fn mocap_pose(p: [f64; 3], axis: Vector3<f64>, angle: f64) -> Pose {
        Pose::from_parts(
            Translation3::from(Vector3::from(p)),
            UnitQuaternion::from_axis_angle(&Unit::new_normalize(axis), angle),
        )
    }

    #[test]
    fn y_up_becomes_z_up_and_the_start_midpoint_lands_on_the_placement() {
        let frames = FrameConfig::default().resolve().unwrap();
        // Two hands 0.4 m apart along mocap x, then both 0.5 m higher (mocap +y).
        let left = [
            mocap_pose([2.0, 1.2, 2.4], Vector3::x(), 0.1),
            mocap_pose([2.0, 1.7, 2.4], Vector3::x(), 0.1),
        ];
        let right = [
            mocap_pose([2.4, 1.2, 2.4], Vector3::x(), 0.0),
            mocap_pose([2.4, 1.7, 2.4], Vector3::x(), 0.0),
        ];
        let (lw, rw) = to_world(&left, &right, &frames).unwrap();
        let mid = (lw[0].translation.vector + rw[0].translation.vector) / 2.0;
        assert!((mid - Vector3::new(0.0, 0.05, 0.0)).norm() < 1e-12);
        // Up in the mocap frame is +z in the world.
        let up = lw[1].translation.vector - lw[0].translation.vector;
        assert!((up - Vector3::new(0.0, 0.0, 0.5)).norm() < 1e-12);
        // Left is at -x, right at +x (Motive's x is kept).
        assert!(
            (lw[0].translation.x + 0.2).abs() < 1e-12 && (rw[0].translation.x - 0.2).abs() < 1e-12
        );
        // Rotation since start is the identity at t = 0.
        assert!(lw[0].rotation.angle() < 1e-12);
    }

    #[test]
    fn a_rotation_about_mocap_x_stays_about_world_x_and_reaches_each_base() {
        let frames = FrameConfig::default().resolve().unwrap();
        let start = UnitQuaternion::from_axis_angle(
            &Unit::new_normalize(Vector3::new(0.3, -0.2, 0.9)),
            0.7,
        );
        let turn = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), 0.5);
        let p = |q: UnitQuaternion<f64>| Pose::from_parts(Translation3::new(2.0, 1.2, 2.4), q);
        let left = [p(start), p(turn * start)];
        let (lw, rw) = to_world(&left, &left, &frames).unwrap();
        let (axis, angle) = lw[1].rotation.axis_angle().unwrap();
        assert!((axis.into_inner() - Vector3::x()).norm() < 1e-12 && (angle - 0.5).abs() < 1e-12);
        let (lb, rb) = to_robot_frames(&lw, &rw, &frames);
        // Start: the configured gripper orientation.
        assert!(lb[0].rotation.angle_to(&frames.left_gripper_start) < 1e-12);
        // Left base is not rotated: the gripper turns about base x. The right base is turned 180°
        // about z: the same world rotation is about its -x.
        let dl = lb[1].rotation * lb[0].rotation.inverse();
        let dr = rb[1].rotation * rb[0].rotation.inverse();
        assert!((dl.axis().unwrap().into_inner() - Vector3::x()).norm() < 1e-12);
        assert!((dr.axis().unwrap().into_inner() + Vector3::x()).norm() < 1e-12);
        // Positions: world (-0.0, 0.05, 0) start midpoint; the left base is at x = -0.75.
        assert!((lb[0].translation.vector - Vector3::new(0.75, 0.05, 0.0)).norm() < 1e-12);
        assert!((rb[0].translation.vector - Vector3::new(0.75, -0.05, 0.0)).norm() < 1e-12);
    }

    #[test]
    fn default_gripper_points_down() {
        let q = default_gripper_start().to_rotation("test").unwrap();
        let z = q * Vector3::z();
        assert!((z + Vector3::z()).norm() < 1e-12);
    }
}
