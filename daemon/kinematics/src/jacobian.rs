//! The 6×7 geometric Jacobian of the TCP, in the base frame.
//!
//! Rows 0..3 map joint velocities to the TCP's linear velocity, rows 3..6 to the angular
//! velocity (the convention of libfranka's `zeroJacobian`). Column `i` is
//! `[z_i × (p_tcp − o_i); z_i]`: in the modified-DH convention joint `i` turns about the z axis
//! of frame `i`, whose origin `o_i` lies on that axis (see [`crate::dh`]).
//!
//! Needed for the damped-least-squares fallback of the path IK and for Cartesian refinement
//! moves; computed from one pass of forward kinematics, no allocation.

use nalgebra::{SMatrix, Vector3};

use crate::dh::DOF;
use crate::forward::link_frames;
use crate::tool::Tool;

/// A 6×7 Jacobian: rows (v_x, v_y, v_z, ω_x, ω_y, ω_z), one column per joint.
pub type Jacobian = SMatrix<f64, 6, DOF>;

/// The geometric Jacobian of `tool`'s TCP at `q`.
pub fn jacobian(q: &[f64; DOF], tool: &Tool) -> Jacobian {
    let frames = link_frames(q);
    let tcp = frames[DOF] * tool.flange_to_tcp();
    jacobian_at(&frames, &tcp.translation.vector)
}

/// The geometric Jacobian of the point `p` (base frame) rigidly attached to the last link,
/// given the link frames of the configuration (to share one FK pass with the caller).
pub fn jacobian_at(frames: &crate::forward::LinkFrames, p: &Vector3<f64>) -> Jacobian {
    let mut j = Jacobian::zeros();
    for (i, frame) in frames.iter().take(DOF).enumerate() {
        let z = frame.rotation.matrix().column(2).into_owned();
        let o = frame.translation.vector;
        let v = z.cross(&(p - o));
        j.fixed_view_mut::<3, 1>(0, i).copy_from(&v);
        j.fixed_view_mut::<3, 1>(3, i).copy_from(&z);
    }
    j
}
