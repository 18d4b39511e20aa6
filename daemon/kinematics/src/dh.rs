//! The Franka arm's modified Denavit–Hartenberg table (Craig's convention).
//!
//! The FER (Panda) and the FR3 share this chain exactly (Franka's "Robot and interface
//! specifications"; `docs/fci.md`, "Kinematics"), so one table serves both arms; only their
//! joint limits differ (see [`crate::JointLimits`]).
//!
//! Each row gives the transform from frame `i-1` to frame `i` as
//! `RotX(alpha) · TransX(a) · RotZ(theta) · TransZ(d)`, with `theta = q_i`. Joint `i` turns about
//! the z axis of frame `i`, and the origin of frame `i` lies on that axis, which is what makes the
//! geometric Jacobian a simple cross product (see [`crate::jacobian`]).
//!
//! The twist angles are only ever 0 or ±π/2. Their cosine and sine are stored as the exact values
//! (0, ±1) rather than computed from the rounded `f64` π/2, whose cosine is 6e-17 rather than 0:
//! that keeps the table the exact mathematical chain, so the analytical IK's closed forms (which
//! assume those exact right angles) and the FK agree to rounding.

use nalgebra::{IsometryMatrix3, Matrix3, Rotation3, Translation3, Vector3};

/// One row of a modified-DH table.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DhRow {
    /// Link length `a_{i-1}` along the previous x axis (m).
    pub a: f64,
    /// Link offset `d_i` along the new z axis (m).
    pub d: f64,
    /// Twist `alpha_{i-1}` about the previous x axis (rad), for documentation; the transform
    /// uses [`DhRow::cos_alpha`] and [`DhRow::sin_alpha`].
    pub alpha: f64,
    /// `cos(alpha)`, exact.
    pub cos_alpha: f64,
    /// `sin(alpha)`, exact.
    pub sin_alpha: f64,
}

impl DhRow {
    /// The transform from frame `i-1` to frame `i` for joint angle `theta`.
    ///
    /// Written out rather than composed from four elementary transforms: it is the hot path of
    /// FK and costs one `sin_cos` and a few multiplications.
    #[inline]
    pub fn transform(&self, theta: f64) -> IsometryMatrix3<f64> {
        let (st, ct) = theta.sin_cos();
        self.transform_sin_cos(st, ct)
    }

    /// [`DhRow::transform`] with the joint angle given as its sine and cosine.
    #[inline]
    pub fn transform_sin_cos(&self, st: f64, ct: f64) -> IsometryMatrix3<f64> {
        let (ca, sa) = (self.cos_alpha, self.sin_alpha);
        // RotX(alpha) · RotZ(theta)
        let r = Matrix3::new(ct, -st, 0.0, ca * st, ca * ct, -sa, sa * st, sa * ct, ca);
        // RotX(alpha) · (a, 0, 0) + RotX(alpha) · RotZ(theta) · (0, 0, d)
        let p = Vector3::new(self.a, -sa * self.d, ca * self.d);
        IsometryMatrix3::from_parts(Translation3::from(p), Rotation3::from_matrix_unchecked(r))
    }
}

const HALF_PI: f64 = std::f64::consts::FRAC_PI_2;

/// Frames 1..7 of the FER and the FR3 (Franka's documentation; `docs/fci.md`, "Kinematics").
pub const FRANKA_DH: [DhRow; 7] = [
    DhRow {
        a: 0.0,
        d: 0.333,
        alpha: 0.0,
        cos_alpha: 1.0,
        sin_alpha: 0.0,
    },
    DhRow {
        a: 0.0,
        d: 0.0,
        alpha: -HALF_PI,
        cos_alpha: 0.0,
        sin_alpha: -1.0,
    },
    DhRow {
        a: 0.0,
        d: 0.316,
        alpha: HALF_PI,
        cos_alpha: 0.0,
        sin_alpha: 1.0,
    },
    DhRow {
        a: 0.0825,
        d: 0.0,
        alpha: HALF_PI,
        cos_alpha: 0.0,
        sin_alpha: 1.0,
    },
    DhRow {
        a: -0.0825,
        d: 0.384,
        alpha: -HALF_PI,
        cos_alpha: 0.0,
        sin_alpha: -1.0,
    },
    DhRow {
        a: 0.0,
        d: 0.0,
        alpha: HALF_PI,
        cos_alpha: 0.0,
        sin_alpha: 1.0,
    },
    DhRow {
        a: 0.088,
        d: 0.0,
        alpha: HALF_PI,
        cos_alpha: 0.0,
        sin_alpha: 1.0,
    },
];

/// Frame 7 → flange: a pure translation of 0.107 m along z7 (the "F" row of the table).
pub const FLANGE_OFFSET: f64 = 0.107;

/// Number of joints.
pub const DOF: usize = 7;
