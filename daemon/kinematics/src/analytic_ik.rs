//! Closed-form inverse kinematics with q7 as the free parameter, after He & Liu (ICCMA 2021).
//!
//! The Franka arm has seven joints, so a TCP pose leaves one degree of freedom; fixing q7 (the
//! flange roll) leaves a 6-DOF problem that splits, as He & Liu show, into plane geometry. This
//! is a re-derivation from that geometry (`docs/fci.md`, "Kinematics"), not a port of the
//! reference code:
//!
//! 1. **Wrist frame.** The tool pose is turned into the flange pose. With q7 fixed, frame 6 is
//!    known completely: `y6 = −z7` (the last twist is +π/2), `x6 = R_F·(cos q7, −sin q7, 0)`,
//!    and its origin `O6 = O7 − a7·x6`, `O7 = p_F − d_F·z_F`.
//! 2. **Elbow (q4).** `O2` (the shoulder, on axes 1–3) and `O6` (on axes 5–6) are joined by two
//!    rigid sides, `|O2O4| = √(a4² + d3²)` and `|O4O6| = √(a5² + d5²)`, so the angle at `O4`,
//!    and with it q4, follows from `|O2O6|` alone. Both signs of that angle are solutions: the
//!    bent elbow (q4 ≤ the elbow-flip angle −0.46700 rad, He & Liu's case A2, the only one the
//!    reference code solves) and its mirror `2·flip − q4` (case A1). On the FER/FR3 the mirror
//!    is inside the limits for q4 in (flip, q4_max); returning it closes the reference's gap.
//! 3. **Wrist (q5, q6).** Seen from frame 6, the vector `O6→O2` depends only on q4, q5, q6: with
//!    `w = (w_x, 0, w_z)` its value in the frame "5 before q5" (fixed by q4), its frame-6 value
//!    is `v = (RotZ(−q6)·(w_x cos q5, w_z), w_x sin q5)`. So `sin q5 = v_z / w_x` and
//!    `w_x cos q5 = ±√(w_x² − v_z²)` (the two wrist branches), and q6 is the angle that turns
//!    `(v_x, v_y)` onto `(w_x cos q5, w_z)`. On this arm `w_x > 0` and `w_z < 0` for every
//!    q4 in (−π, 0), so neither step degenerates inside the limits.
//! 4. **Shoulder (q1, q2, q3).** `R_3 = R_6 · R_56ᵀ · R_45ᵀ · R_34ᵀ` is now known, and
//!    `R_3 = RotZ(q1)·RotY(q2)·RotZ(q3)`: its z axis gives q1 and q2 (and the twin `q1 ± π,
//!    −q2`), then q3 follows from `R_23 = (R_01 R_12)ᵀ R_3`.
//!
//! **Differences from the reference code** (`tests/golden.rs` compares the two):
//! - all eight combinations (2 elbows × 2 wrists × 2 shoulders), not four;
//! - constants are full-precision `f64` (the reference's 12-digit decimals make poses within
//!   1.2e-6 rad of the flip unreachable), and the elbow angle uses Kahan's needle-triangle
//!   formula, which stays accurate next to the stretched arm where `acos` of the cosine law loses
//!   half the digits;
//! - the J1 singularity: the reference sets `q2 := 0, q1 := q_actual[0]` whenever
//!   `|cos q2| > 0.999` (|q2| < 0.0447 rad), which misses the pose by up to 4 cm. Here q1 and q2
//!   are computed by `atan2` down to `|sin q2| = 1e-9`; only below that, where q1 is truly
//!   undetermined, is q1 taken from the reference configuration, q2 from the projection of z3
//!   into that q1's plane, and q3 from the remaining rotation, so the pose is still reproduced
//!   (to ~1e-9 m / 1e-9 rad at worst, the size of the neglected `sin q2`);
//! - joint limits are a parameter and inclusive (see [`crate::JointLimits`]); angles from
//!   `atan2` are moved by 2π into the limits where that helps (the FR3's q6 range is
//!   [0.54, 4.52]).
//!
//! Cost: no allocation, about a dozen `atan2`/`sin_cos` per solution; see `benches/`.

use std::f64::consts::{PI, TAU};

use nalgebra::{Isometry3, IsometryMatrix3, Matrix3, Vector3};

use crate::KinematicsError;
use crate::dh::{DOF, FLANGE_OFFSET, FRANKA_DH};
use crate::forward::to_isometry_matrix;
use crate::limits::JointLimits;
use crate::tool::Tool;

const D1: f64 = 0.333;
const D3: f64 = 0.316;
const D5: f64 = 0.384;
const A4: f64 = 0.0825;
const A5: f64 = -0.0825;
const A7: f64 = 0.088;

/// `|O2O4| = √(a4² + d3²)`, correctly rounded (checked against the `f64` formula in a test).
pub const L24: f64 = 0.326_591_870_688_784_9;
/// `|O4O6| = √(a5² + d5²)`, correctly rounded.
pub const L46: f64 = 0.392_762_332_715_345_83;
/// `atan2(−d3, −a4) − atan2(d5, a5)`: q4 = ±(angle at O4) + this, modulo 2π.
const Q4_OFFSET: f64 = -3.608_595_077_242_805;
/// The elbow-flip angle of J4 (rad): the stretched arm, where the two elbow solutions meet.
/// Franka's docs print −0.467002423653011 for both robots.
pub const ELBOW_FLIP: f64 = -0.467_002_423_653_011_64;

/// Poses within this distance (m) beyond the stretched arm, or beyond the wrist's reach for the
/// given q7, are treated as on the boundary rather than unreachable, so that a pose computed by
/// FK from a boundary configuration (and rounded) still solves. 1e-12 m is far below any
/// physical meaning and far above `f64` rounding of these lengths (~1e-16 m).
pub const REACH_TOLERANCE: f64 = 1e-12;

/// Below this `|sin q2|`, q1 is numerically undetermined (the J1 singularity: axes 1 and 3
/// align) and is taken from the reference configuration.
pub const SHOULDER_SINGULAR_SIN: f64 = 1e-9;

/// Which side of the elbow-flip angle q4 is on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Elbow {
    /// `q4 <= ELBOW_FLIP`: the normally bent elbow (He & Liu case A2).
    BelowFlip,
    /// `q4 > ELBOW_FLIP`: bent the other way past the stretched arm (case A1; on the FER the
    /// band (−0.467, −0.0698)).
    AboveFlip,
}

/// The sign of cos q5, which separates the two wrist solutions for a given q7.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Wrist {
    /// `cos q5 >= 0`.
    CosQ5NonNegative,
    /// `cos q5 < 0`.
    CosQ5Negative,
}

/// The sign of q2, which separates the two shoulder solutions (`q1` and `q1 ± π`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Shoulder {
    /// `q2 >= 0`.
    Q2NonNegative,
    /// `q2 < 0`.
    Q2Negative,
}

/// The IK branch of a configuration: elbow, wrist and shoulder case.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct IkCase {
    /// Elbow case.
    pub elbow: Elbow,
    /// Wrist case.
    pub wrist: Wrist,
    /// Shoulder case.
    pub shoulder: Shoulder,
}

impl IkCase {
    /// All eight cases, in [`IkCase::index`] order.
    pub const ALL: [IkCase; 8] = {
        let mut all = [IkCase {
            elbow: Elbow::BelowFlip,
            wrist: Wrist::CosQ5NonNegative,
            shoulder: Shoulder::Q2NonNegative,
        }; 8];
        let mut i = 0;
        while i < 8 {
            all[i] = IkCase::from_index(i);
            i += 1;
        }
        all
    };

    /// The case a configuration is in.
    pub fn of(q: &[f64; DOF]) -> Self {
        IkCase {
            elbow: if q[3] <= ELBOW_FLIP {
                Elbow::BelowFlip
            } else {
                Elbow::AboveFlip
            },
            wrist: if q[4].cos() >= 0.0 {
                Wrist::CosQ5NonNegative
            } else {
                Wrist::CosQ5Negative
            },
            shoulder: if q[1] >= 0.0 {
                Shoulder::Q2NonNegative
            } else {
                Shoulder::Q2Negative
            },
        }
    }

    /// `4·elbow + 2·wrist + shoulder`, each 0 for the first variant.
    pub const fn index(&self) -> usize {
        let e = match self.elbow {
            Elbow::BelowFlip => 0,
            Elbow::AboveFlip => 1,
        };
        let w = match self.wrist {
            Wrist::CosQ5NonNegative => 0,
            Wrist::CosQ5Negative => 1,
        };
        let s = match self.shoulder {
            Shoulder::Q2NonNegative => 0,
            Shoulder::Q2Negative => 1,
        };
        4 * e + 2 * w + s
    }

    const fn from_index(i: usize) -> Self {
        IkCase {
            elbow: if i & 4 == 0 {
                Elbow::BelowFlip
            } else {
                Elbow::AboveFlip
            },
            wrist: if i & 2 == 0 {
                Wrist::CosQ5NonNegative
            } else {
                Wrist::CosQ5Negative
            },
            shoulder: if i & 1 == 0 {
                Shoulder::Q2NonNegative
            } else {
                Shoulder::Q2Negative
            },
        }
    }
}

impl std::fmt::Display for IkCase {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let e = match self.elbow {
            Elbow::BelowFlip => "q4<=flip",
            Elbow::AboveFlip => "q4>flip",
        };
        let w = match self.wrist {
            Wrist::CosQ5NonNegative => "cos(q5)>=0",
            Wrist::CosQ5Negative => "cos(q5)<0",
        };
        let s = match self.shoulder {
            Shoulder::Q2NonNegative => "q2>=0",
            Shoulder::Q2Negative => "q2<0",
        };
        write!(f, "[{e}, {w}, {s}]")
    }
}

/// One solution and its case.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IkSolution {
    /// Joint angles (rad), inside the limits.
    pub q: [f64; DOF],
    /// Its branch.
    pub case: IkCase,
}

/// All solutions for one pose and one q7: at most one per [`IkCase`], stored by case index.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IkSolutions {
    slots: [Option<[f64; DOF]>; 8],
    /// Bit `i` set: case `i` exists geometrically (before the joint-limit check).
    geometric: u8,
    /// Bit `i` set: case `i` was solved at the J1 singularity (q1 from the reference).
    singular: u8,
}

impl IkSolutions {
    const EMPTY: IkSolutions = IkSolutions {
        slots: [None; 8],
        geometric: 0,
        singular: 0,
    };

    /// The solution of one case, if it exists and is inside the limits.
    pub fn get(&self, case: IkCase) -> Option<&[f64; DOF]> {
        self.slots[case.index()].as_ref()
    }

    /// The valid solutions, in case-index order.
    pub fn iter(&self) -> impl Iterator<Item = IkSolution> + '_ {
        self.slots.iter().enumerate().filter_map(|(i, s)| {
            s.map(|q| IkSolution {
                q,
                case: IkCase::from_index(i),
            })
        })
    }

    /// Number of valid solutions (0..=8).
    pub fn len(&self) -> usize {
        self.slots.iter().filter(|s| s.is_some()).count()
    }

    /// No valid solution.
    pub fn is_empty(&self) -> bool {
        self.slots.iter().all(Option::is_none)
    }

    /// Whether the pose is reachable with this q7 at all, ignoring joint limits.
    pub fn reachable_ignoring_limits(&self) -> bool {
        self.geometric != 0
    }

    /// Whether a case exists geometrically (before the joint-limit check).
    pub fn exists_ignoring_limits(&self, case: IkCase) -> bool {
        self.geometric & (1 << case.index()) != 0
    }

    /// Whether any (elbow, wrist) branch is at the J1 singularity
    /// (`|sin q2| < SHOULDER_SINGULAR_SIN`).
    pub fn any_shoulder_singular(&self) -> bool {
        self.singular != 0
    }

    /// Whether this case's solution sits at the J1 singularity: q1 was taken from the reference
    /// configuration, and it stands for both shoulder cases of its elbow and wrist.
    pub fn is_shoulder_singular(&self, case: IkCase) -> bool {
        self.singular & (1 << case.index()) != 0
    }

    /// The valid solution nearest to `q` (Euclidean distance in joint space).
    pub fn nearest(&self, q: &[f64; DOF]) -> Option<IkSolution> {
        self.iter()
            .min_by(|a, b| distance_squared(&a.q, q).total_cmp(&distance_squared(&b.q, q)))
    }
}

fn distance_squared(a: &[f64; DOF], b: &[f64; DOF]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum()
}

/// All solutions for a TCP pose and a fixed q7.
///
/// `q_ref` is the configuration the arm is in or near (libfranka's `q_actual`): it decides q1 at
/// the J1 singularity and, for limits wider than 2π, which 2π-representative is returned. It
/// does not filter solutions.
///
/// A q7 outside the limits, or a pose out of reach for this q7, gives an empty result (check
/// [`IkSolutions::reachable_ignoring_limits`] to tell them apart from limit violations).
///
/// # Errors
/// [`KinematicsError::NonFinite`] for a NaN/infinite pose, q7 or `q_ref`;
/// [`KinematicsError::InvalidJointLimits`] for an invalid limit table.
pub fn solve(
    pose: &Isometry3<f64>,
    q7: f64,
    tool: &Tool,
    limits: &JointLimits,
    q_ref: &[f64; DOF],
) -> Result<IkSolutions, KinematicsError> {
    validate_pose(pose, None)?;
    validate_inputs(q7, limits, q_ref)?;
    let flange = to_isometry_matrix(pose) * tool.tcp_to_flange();
    Ok(solve_flange_unchecked(&flange, q7, limits, q_ref))
}

/// The case-consistent solution: the one in the same elbow/wrist/shoulder case as `q_prev`
/// (libfranka's `q_actual`). This keeps a continuous motion on one branch, as the reference's
/// `franka_IK_EE_CC` does. At the J1 singularity the shoulder case is not meaningful and the
/// single shoulder solution is returned. Note that a branch ends where it meets its twin (e.g.
/// cos q5 = 0, the stretched elbow): a path through such a point changes case continuously,
/// which [`crate::path_ik`] handles and this function, by design, does not.
///
/// It costs the same as [`solve`] (all branches are computed, then one is picked).
///
/// # Errors
/// The errors of [`solve`], and [`KinematicsError::NoCaseConsistentSolution`] when that case
/// has no solution (out of reach for this q7, or outside the limits).
pub fn solve_case_consistent(
    pose: &Isometry3<f64>,
    q7: f64,
    tool: &Tool,
    limits: &JointLimits,
    q_prev: &[f64; DOF],
) -> Result<IkSolution, KinematicsError> {
    let solutions = solve(pose, q7, tool, limits, q_prev)?;
    let case = IkCase::of(q_prev);
    pick_case(&solutions, case).ok_or(KinematicsError::NoCaseConsistentSolution {
        case,
        q7,
        reason: if !solutions.reachable_ignoring_limits() {
            "the pose is out of reach with this q7 (or q7 is outside its limits)"
        } else if solutions.exists_ignoring_limits(case) {
            "that case's solution violates a joint limit"
        } else {
            "that case does not exist for this pose"
        },
    })
}

fn pick_case(solutions: &IkSolutions, case: IkCase) -> Option<IkSolution> {
    if let Some(q) = solutions.get(case) {
        return Some(IkSolution { q: *q, case });
    }
    let twin = IkCase {
        shoulder: match case.shoulder {
            Shoulder::Q2NonNegative => Shoulder::Q2Negative,
            Shoulder::Q2Negative => Shoulder::Q2NonNegative,
        },
        ..case
    };
    if solutions.is_shoulder_singular(twin) {
        return solutions
            .get(twin)
            .map(|q| IkSolution { q: *q, case: twin });
    }
    None
}

pub(crate) fn validate_pose(
    pose: &Isometry3<f64>,
    index: Option<usize>,
) -> Result<(), KinematicsError> {
    let finite = pose.translation.vector.iter().all(|v| v.is_finite())
        && pose.rotation.coords.iter().all(|v| v.is_finite());
    if finite {
        Ok(())
    } else {
        Err(KinematicsError::NonFinite {
            what: "pose",
            index,
        })
    }
}

fn validate_inputs(
    q7: f64,
    limits: &JointLimits,
    q_ref: &[f64; DOF],
) -> Result<(), KinematicsError> {
    if !q7.is_finite() {
        return Err(KinematicsError::NonFinite {
            what: "q7",
            index: None,
        });
    }
    if !q_ref.iter().all(|v| v.is_finite()) {
        return Err(KinematicsError::NonFinite {
            what: "q_ref",
            index: None,
        });
    }
    limits.validate()
}

/// The solver proper, on a flange pose, without input validation (the caller guarantees finite
/// inputs and valid limits). Used by [`solve`] and, per q7 candidate, by the path IK.
pub(crate) fn solve_flange_unchecked(
    flange: &IsometryMatrix3<f64>,
    q7: f64,
    limits: &JointLimits,
    q_ref: &[f64; DOF],
) -> IkSolutions {
    let mut out = IkSolutions::EMPTY;
    if !limits.joint_contains(6, q7) {
        return out;
    }
    let r_f = flange.rotation.matrix();
    let p_f = flange.translation.vector;
    let x_f = r_f.column(0).into_owned();
    let y_f = r_f.column(1).into_owned();
    let z_f = r_f.column(2).into_owned();

    // Step 1: frame 6 from the flange pose and q7.
    let (s7, c7) = q7.sin_cos();
    let x6 = x_f * c7 - y_f * s7;
    let y6 = -z_f;
    let z6 = x6.cross(&y6);
    let r6 = Matrix3::from_columns(&[x6, y6, z6]);
    let o6 = p_f - z_f * FLANGE_OFFSET - x6 * A7;
    let o2 = Vector3::new(0.0, 0.0, D1);
    let o6_to_o2 = o2 - o6;
    let dist = o6_to_o2.norm();

    // Step 2: the elbow.
    let Some(gamma) = triangle_angle(L24, L46, dist) else {
        return out;
    };
    let q4_below = gamma + Q4_OFFSET;
    let q4_above = -gamma + Q4_OFFSET + TAU;
    let elbows = [
        (Elbow::BelowFlip, q4_below),
        // At the stretched arm (gamma = π) both elbows are the same configuration.
        (Elbow::AboveFlip, q4_above),
    ];
    let n_elbows = if gamma < PI { 2 } else { 1 };

    // Step 3: O6→O2 in frame 6.
    let v = r6.transpose() * o6_to_o2;

    for &(elbow, q4_raw) in elbows.iter().take(n_elbows) {
        let (s4, c4) = q4_raw.sin_cos();
        let w_x = -A5 - A4 * c4 - D3 * s4;
        let w_z = A4 * s4 - D3 * c4 - D5;
        // |v_z| <= w_x: the wrist can turn O2 into place.
        let excess = v.z.abs() - w_x;
        if w_x <= 0.0 || excess > REACH_TOLERANCE {
            continue;
        }
        let vz = v.z.clamp(-w_x, w_x);
        let u = ((w_x - vz.abs()) * (w_x + vz.abs())).max(0.0).sqrt();
        let wrists = [(Wrist::CosQ5NonNegative, u), (Wrist::CosQ5Negative, -u)];
        let n_wrists = if u > 0.0 { 2 } else { 1 };
        let r34 = FRANKA_DH[3].transform_sin_cos(s4, c4).rotation;
        for &(wrist, u_x) in wrists.iter().take(n_wrists) {
            let q5_raw = vz.atan2(u_x);
            // q6 turns (v_x, v_y) onto (u_x, w_z).
            let q6_raw = (v.x * w_z - v.y * u_x).atan2(v.x * u_x + v.y * w_z);
            let r45 = FRANKA_DH[4].transform(q5_raw).rotation;
            let r56 = FRANKA_DH[5].transform(q6_raw).rotation;
            let r3 = r6 * (r34 * r45 * r56).transpose();
            solve_shoulder(
                &mut out,
                &r3,
                [q4_raw, q5_raw, q6_raw, q7],
                elbow,
                wrist,
                limits,
                q_ref,
            );
        }
    }
    out
}

/// Step 4: q1, q2, q3 from the frame-3 orientation; both shoulder twins.
fn solve_shoulder(
    out: &mut IkSolutions,
    r3: &Matrix3<f64>,
    q4_to_q7: [f64; 4],
    elbow: Elbow,
    wrist: Wrist,
    limits: &JointLimits,
    q_ref: &[f64; DOF],
) {
    let z3 = r3.column(2);
    let h = z3.x.hypot(z3.y);
    let mut shoulders: [(Shoulder, f64, f64); 2] = [(Shoulder::Q2NonNegative, 0.0, 0.0); 2];
    let n_shoulders;
    let mut singular = false;
    if h >= SHOULDER_SINGULAR_SIN {
        let q2 = h.atan2(z3.z);
        shoulders[0] = (Shoulder::Q2NonNegative, z3.y.atan2(z3.x), q2);
        shoulders[1] = (Shoulder::Q2Negative, (-z3.y).atan2(-z3.x), -q2);
        n_shoulders = 2;
    } else {
        // J1 singularity: q1 is free; keep the reference's and fit q2 in that plane.
        singular = true;
        let q1 = q_ref[0];
        let (s1, c1) = q1.sin_cos();
        let q2 = (c1 * z3.x + s1 * z3.y).atan2(z3.z);
        let shoulder = if q2 >= 0.0 {
            Shoulder::Q2NonNegative
        } else {
            Shoulder::Q2Negative
        };
        shoulders[0] = (shoulder, q1, q2);
        n_shoulders = 1;
    }
    for &(shoulder, q1_raw, q2_raw) in shoulders.iter().take(n_shoulders) {
        let r01 = FRANKA_DH[0].transform(q1_raw).rotation;
        let r12 = FRANKA_DH[1].transform(q2_raw).rotation;
        // R_23 = RotX(π/2)·RotZ(q3) has first column (cos q3, 0, sin q3).
        let m = (r01 * r12).transpose() * r3;
        let q3_raw = m[(2, 0)].atan2(m[(0, 0)]);
        let case = IkCase {
            elbow,
            wrist,
            shoulder,
        };
        out.geometric |= 1 << case.index();
        if singular {
            out.singular |= 1 << case.index();
        }
        let raw = [
            q1_raw,
            q2_raw,
            q3_raw,
            q4_to_q7[0],
            q4_to_q7[1],
            q4_to_q7[2],
            q4_to_q7[3],
        ];
        // q7 is the caller's, already checked against its limits: keep it as given.
        let mut q = [0.0; DOF];
        q[6] = raw[6];
        let mut inside = true;
        for j in 0..DOF - 1 {
            match limits.wrap_into(j, raw[j], q_ref[j]) {
                Some(v) => q[j] = v,
                None => {
                    inside = false;
                    break;
                }
            }
        }
        if inside {
            out.slots[case.index()] = Some(q);
        }
    }
}

/// The angle between sides `a` and `b` of a triangle whose third side is `c`, by Kahan's
/// formula for needle-like triangles (accurate to a few ulps even when the triangle is nearly
/// flat, i.e. the arm nearly stretched or folded). `None` if the sides violate the triangle
/// inequality by more than [`REACH_TOLERANCE`]; within the tolerance the triangle is flattened.
fn triangle_angle(a: f64, b: f64, c: f64) -> Option<f64> {
    let (a, b) = if a >= b { (a, b) } else { (b, a) };
    if !(c <= a + b + REACH_TOLERANCE && c >= a - b - REACH_TOLERANCE) {
        return None;
    }
    if c >= a + b {
        return Some(PI);
    }
    if c <= a - b {
        return Some(0.0);
    }
    let mu = if b >= c { c - (a - b) } else { b - (a - c) };
    let num = ((a - b) + c) * mu;
    let den = (a + (b + c)) * ((a - c) + b);
    Some(2.0 * num.max(0.0).sqrt().atan2(den.max(0.0).sqrt()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::forward::tcp_pose;

    #[test]
    fn constants_are_the_exact_geometry() {
        let ulp = 2.0 * f64::EPSILON;
        assert!((L24 - A4.hypot(D3)).abs() <= ulp);
        assert!((L46 - A5.hypot(D5)).abs() <= ulp);
        let offset = (-D3).atan2(-A4) - D5.atan2(A5);
        assert!((Q4_OFFSET - offset).abs() <= 4.0 * ulp);
        assert!((ELBOW_FLIP - (Q4_OFFSET + PI)).abs() <= 4.0 * ulp);
        // Franka's documented value.
        assert!((ELBOW_FLIP - -0.467002423653011).abs() < 1e-15);
    }

    #[test]
    fn triangle_angle_is_exact_at_the_ends() {
        // The rounded sum may fall 1e-17 short of the exact one, and the angle near π moves like
        // the square root of that deficit: the stretched arm is intrinsically ill-conditioned.
        let stretched = triangle_angle(L24, L46, L24 + L46).unwrap();
        assert!(PI - stretched < 1e-7, "{stretched}");
        assert_eq!(
            triangle_angle(L24, L46, L24 + L46 + 0.5 * REACH_TOLERANCE),
            Some(PI)
        );
        assert_eq!(triangle_angle(L24, L46, L46 - L24), Some(0.0));
        assert_eq!(triangle_angle(L24, L46, L24 + L46 + 1e-9), None);
        assert_eq!(triangle_angle(L24, L46, L46 - L24 - 1e-9), None);
        let right = triangle_angle(3.0, 4.0, 5.0).unwrap();
        assert!((right - PI / 2.0).abs() < 1e-15);
    }

    #[test]
    fn case_index_round_trips() {
        for (i, case) in IkCase::ALL.iter().enumerate() {
            assert_eq!(case.index(), i);
        }
    }

    #[test]
    fn recovers_a_configuration_in_each_elbow_case() {
        let tool = Tool::franka_hand();
        for q in [
            [0.3, 0.2, -0.4, -1.5, 0.6, 2.0, -0.7],
            [0.3, -0.5, 0.4, -0.3, 2.0, 1.0, 0.7], // above the flip, cos q5 < 0, q2 < 0
        ] {
            let pose = tcp_pose(&q, &tool);
            let sols = solve(&pose, q[6], &tool, &JointLimits::FER, &q).unwrap();
            let best = sols.nearest(&q).unwrap();
            let err = best
                .q
                .iter()
                .zip(&q)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            assert!(err < 1e-12, "{q:?}: {err}");
            assert_eq!(best.case, IkCase::of(&q));
            let cc = solve_case_consistent(&pose, q[6], &tool, &JointLimits::FER, &q).unwrap();
            assert_eq!(cc.q, best.q);
        }
    }

    #[test]
    fn q7_is_returned_as_given_and_other_joints_wrap_toward_the_reference() {
        // Limits wider than 2π: several representatives exist; q7 must stay the caller's, and
        // the other joints take the one nearest q_ref.
        let tool = Tool::franka_hand();
        let wide = JointLimits::new([-7.0; DOF], [7.0; DOF]).unwrap();
        let q = [0.3, 0.2, -0.4, -1.5, 0.6, 2.0, -0.7];
        let pose = tcp_pose(&q, &tool);
        let mut q_ref = q;
        q_ref[0] += TAU;
        let sols = solve(&pose, q[6], &tool, &wide, &q_ref).unwrap();
        assert!(sols.iter().all(|s| s.q[6] == q[6]));
        let nearest = sols.nearest(&q_ref).unwrap();
        assert!((nearest.q[0] - q_ref[0]).abs() < 1e-12, "{:?}", nearest.q);
    }

    #[test]
    fn non_finite_input_is_an_error() {
        let tool = Tool::franka_hand();
        let q = [0.0, 0.0, 0.0, -1.5, 0.0, 1.5, 0.0];
        let pose = tcp_pose(&q, &tool);
        assert!(matches!(
            solve(&pose, f64::NAN, &tool, &JointLimits::FER, &q),
            Err(KinematicsError::NonFinite { what: "q7", .. })
        ));
        let mut bad = pose;
        bad.translation.x = f64::INFINITY;
        assert!(matches!(
            solve(&bad, 0.0, &tool, &JointLimits::FER, &q),
            Err(KinematicsError::NonFinite { what: "pose", .. })
        ));
        let mut q_ref = q;
        q_ref[2] = f64::NAN;
        assert!(solve(&pose, 0.0, &tool, &JointLimits::FER, &q_ref).is_err());
    }

    #[test]
    fn far_pose_is_unreachable_not_an_error() {
        let tool = Tool::franka_hand();
        let q = [0.0, 0.0, 0.0, -1.5, 0.0, 1.5, 0.0];
        let mut pose = tcp_pose(&q, &tool);
        pose.translation.x = 2.0;
        let sols = solve(&pose, 0.0, &tool, &JointLimits::FER, &q).unwrap();
        assert!(sols.is_empty());
        assert!(!sols.reachable_ignoring_limits());
        assert!(matches!(
            solve_case_consistent(&pose, 0.0, &tool, &JointLimits::FER, &q),
            Err(KinematicsError::NoCaseConsistentSolution { .. })
        ));
    }
}
