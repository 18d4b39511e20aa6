//! Numerical IK by damped least squares, with a null-space pull toward a rest posture and the
//! joint limits enforced.
//!
//! The fallback of the path IK where the closed form has no valid solution in its q7 window
//! (for example when the best q7 lies outside the window, or a joint limit cuts every branch the
//! window reaches). It finds one solution near the seed, so seeded with the previous path sample
//! it stays on that sample's branch.
//!
//! Each iteration solves `J Δq = e` (e = position error and rotation-vector error, base frame)
//! through the SVD of the 6×7 Jacobian:
//! - **damping** `Δq = Σ σ_i/(σ_i² + λ²) v_i u_iᵀ e`, with
//!   `λ² = λ_max² (1 − (σ_min/ε)²) · min(1, |e|/e_full)` only when the smallest singular value
//!   drops below `ε` (Maciejewski & Klein's selective damping, scaled by the error as in
//!   Levenberg–Marquardt): undamped Gauss–Newton away from singularities, bounded steps near
//!   them while the error is large, and still fast final convergence near them once the error
//!   is small (a constant λ there shrinks the error by only `σ²/(σ² + λ²)` per iteration, ~1 %
//!   at σ = 0.005);
//! - **joint weights** optionally, the step minimises `Σ w_j Δq_j²` instead of `|Δq|²`
//!   (the SVD is taken of `J·W^(-1/2)`); the path IK's predictor uses this to make joints near
//!   a limit expensive to move (joint-limit-weighted least norm, after Chan & Dubey 1995);
//! - **null space** `(I − V_r V_rᵀ) k (q_rest − q)` with the exact projector on the rows'
//!   span, so the pull toward the rest posture does not disturb the task to first order;
//! - **limits** a joint sitting on a limit whose step would push it further out is locked
//!   (its Jacobian column zeroed) and the step recomputed, so the other joints take over
//!   instead of the solver stalling against a clamp; every iterate is clamped into the limits.
//!
//! Fixed-size throughout: no allocation per iteration.

use nalgebra::{
    Isometry3, IsometryMatrix3, Matrix3, Rotation3, SVector, UnitQuaternion, Vector3, Vector6,
};

use crate::KinematicsError;
use crate::analytic_ik::validate_pose;
use crate::dh::DOF;
use crate::forward::{link_frames, to_isometry_matrix};
use crate::jacobian::jacobian_at;
use crate::limits::JointLimits;
use crate::tool::Tool;

/// Tuning of [`solve_dls`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DlsConfig {
    /// Iteration budget.
    pub max_iterations: usize,
    /// Converged when the TCP position error is below this (m) ...
    pub position_tolerance: f64,
    /// ... and the orientation error below this (rad).
    pub orientation_tolerance: f64,
    /// `λ_max`, the damping at a singularity (m or rad, the units of `σ`).
    pub max_damping: f64,
    /// `ε`: damping starts when the smallest singular value falls below this.
    pub singular_threshold: f64,
    /// `e_full`: the pose error (m, rad, as one 6-vector norm) at and above which the damping
    /// is at full strength; below it, it falls in proportion.
    pub damping_full_error: f64,
    /// Gain `k` of the null-space pull per iteration (0 disables it).
    pub null_space_gain: f64,
    /// The pull stops once both errors first fall below this (m, rad). A null-space step
    /// still moves the pose at second order, so a pull that never stops turns the final
    /// quadratic convergence into a slow linear one; the last iterations are pure Gauss–Newton.
    pub null_space_cutoff: f64,
    /// The posture the null space is pulled toward (inside the limits, typically their centre
    /// or the demonstration's start).
    pub rest: [f64; DOF],
    /// Largest joint step per iteration (rad, max over joints); keeps far targets from
    /// overshooting into another branch.
    pub max_step: f64,
    /// Weights `w_j >= 1e-6` of the joint-space metric the step is minimal in (all 1: plain
    /// minimum norm).
    pub joint_weights: [f64; DOF],
}

impl DlsConfig {
    /// Defaults with the null-space pull toward `rest`.
    ///
    /// 1e-10 m / 1e-10 rad: far below anything physical, reached in a few undamped iterations.
    pub fn with_rest(rest: [f64; DOF]) -> Self {
        Self {
            max_iterations: 100,
            position_tolerance: 1e-10,
            orientation_tolerance: 1e-10,
            max_damping: 0.05,
            singular_threshold: 0.02,
            damping_full_error: 1e-3,
            null_space_gain: 0.1,
            null_space_cutoff: 1e-6,
            rest,
            max_step: 0.2,
            joint_weights: [1.0; DOF],
        }
    }

    /// Checks the parameters.
    ///
    /// # Errors
    /// [`KinematicsError::InvalidParameter`] or [`KinematicsError::NonFinite`] naming the field.
    pub fn validate(&self) -> Result<(), KinematicsError> {
        let positive = [
            ("position_tolerance", self.position_tolerance),
            ("orientation_tolerance", self.orientation_tolerance),
            ("singular_threshold", self.singular_threshold),
            ("damping_full_error", self.damping_full_error),
            ("max_step", self.max_step),
            ("null_space_cutoff", self.null_space_cutoff),
        ];
        for (what, value) in positive {
            if !(value.is_finite() && value > 0.0) {
                return Err(KinematicsError::InvalidParameter {
                    what,
                    value,
                    why: "must be finite and > 0",
                });
            }
        }
        let non_negative = [
            ("max_damping", self.max_damping),
            ("null_space_gain", self.null_space_gain),
        ];
        for (what, value) in non_negative {
            if !(value.is_finite() && value >= 0.0) {
                return Err(KinematicsError::InvalidParameter {
                    what,
                    value,
                    why: "must be finite and >= 0",
                });
            }
        }
        if self.null_space_gain > 1.0 {
            return Err(KinematicsError::InvalidParameter {
                what: "null_space_gain",
                value: self.null_space_gain,
                why: "must be <= 1 (a larger gain overshoots the rest posture)",
            });
        }
        if let Some(&w) = self
            .joint_weights
            .iter()
            .find(|w| !(w.is_finite() && **w >= 1e-6))
        {
            return Err(KinematicsError::InvalidParameter {
                what: "joint_weights",
                value: w,
                why: "every weight must be finite and >= 1e-6",
            });
        }
        if !self.rest.iter().all(|v| v.is_finite()) {
            return Err(KinematicsError::NonFinite {
                what: "rest",
                index: None,
            });
        }
        Ok(())
    }
}

/// A converged DLS solution.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DlsSolution {
    /// Joint angles, inside the limits.
    pub q: [f64; DOF],
    /// Iterations used.
    pub iterations: usize,
    /// Final position error (m).
    pub position_error: f64,
    /// Final orientation error (rad).
    pub orientation_error: f64,
}

/// IK of `target` (TCP pose of `tool`) by damped least squares from `seed`.
///
/// The seed is clamped into the limits first.
///
/// # Errors
/// [`KinematicsError::NonFinite`] for a non-finite target or seed, the errors of
/// [`DlsConfig::validate`] and [`JointLimits::validate`], and
/// [`KinematicsError::DlsNotConverged`] when the budget runs out (target out of reach, or
/// only reachable beyond a limit).
pub fn solve_dls(
    target: &Isometry3<f64>,
    seed: &[f64; DOF],
    tool: &Tool,
    limits: &JointLimits,
    config: &DlsConfig,
) -> Result<DlsSolution, KinematicsError> {
    validate_pose(target, None)?;
    if !seed.iter().all(|v| v.is_finite()) {
        return Err(KinematicsError::NonFinite {
            what: "seed",
            index: None,
        });
    }
    config.validate()?;
    limits.validate()?;
    solve_dls_unchecked(&to_isometry_matrix(target), seed, tool, limits, config)
}

/// [`solve_dls`] without input validation (the path IK validates once for the whole path).
pub(crate) fn solve_dls_unchecked(
    target: &IsometryMatrix3<f64>,
    seed: &[f64; DOF],
    tool: &Tool,
    limits: &JointLimits,
    config: &DlsConfig,
) -> Result<DlsSolution, KinematicsError> {
    let mut q = limits.clamp(seed);
    let mut errors = (f64::INFINITY, f64::INFINITY);
    let mut pulling = config.null_space_gain > 0.0;
    for iteration in 0..=config.max_iterations {
        let frames = link_frames(&q);
        let tcp = frames[DOF] * tool.flange_to_tcp();
        let e = pose_error(target, &tcp);
        errors = (e.fixed_rows::<3>(0).norm(), e.fixed_rows::<3>(3).norm());
        if !(errors.0.is_finite() && errors.1.is_finite()) {
            break;
        }
        if errors.0 < config.position_tolerance && errors.1 < config.orientation_tolerance {
            return Ok(DlsSolution {
                q,
                iterations: iteration,
                position_error: errors.0,
                orientation_error: errors.1,
            });
        }
        if iteration == config.max_iterations {
            break;
        }
        if errors.0 < config.null_space_cutoff && errors.1 < config.null_space_cutoff {
            pulling = false;
        }
        let jac = jacobian_at(&frames, &tcp.translation.vector);
        let gain = if pulling { config.null_space_gain } else { 0.0 };
        let step = limited_step(&jac, &e, &q, limits, config, gain);
        q = limits.clamp(&std::array::from_fn(|j| q[j] + step[j]));
    }
    Err(KinematicsError::DlsNotConverged {
        iterations: config.max_iterations,
        position_error: errors.0,
        orientation_error: errors.1,
    })
}

/// `[target.p − current.p; log(target.R · current.Rᵀ)]`, both in the base frame.
fn pose_error(target: &IsometryMatrix3<f64>, current: &IsometryMatrix3<f64>) -> Vector6<f64> {
    let dp: Vector3<f64> = target.translation.vector - current.translation.vector;
    let dr = rotation_vector(&(target.rotation.matrix() * current.rotation.matrix().transpose()));
    Vector6::new(dp.x, dp.y, dp.z, dr.x, dr.y, dr.z)
}

/// The rotation vector (axis · angle) of a rotation matrix, accurate for small angles.
///
/// Not nalgebra's `Rotation3::scaled_axis`: it takes `acos((trace − 1)/2)`, which is NaN when
/// rounding puts the trace a hair above 3 and has only ~1e-8 resolution near the identity, where
/// this solver converges. Here the angle is `atan2(|a|, cos θ)` with `a` the skew part
/// (`a = sin θ · axis`), exact to relative precision for small angles; beyond π/2, where `|a|`
/// loses accuracy, the quaternion route is used.
fn rotation_vector(m: &Matrix3<f64>) -> Vector3<f64> {
    let a = 0.5
        * Vector3::new(
            m[(2, 1)] - m[(1, 2)],
            m[(0, 2)] - m[(2, 0)],
            m[(1, 0)] - m[(0, 1)],
        );
    let cos = 0.5 * (m.trace() - 1.0);
    let sin = a.norm();
    if cos > 0.0 {
        if sin == 0.0 {
            return Vector3::zeros();
        }
        return a * (sin.atan2(cos) / sin);
    }
    UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(*m)).scaled_axis()
}

/// One damped step with the null-space pull, locking joints that sit on a limit and would be
/// pushed past it, scaled to `max_step`.
fn limited_step(
    jac: &crate::jacobian::Jacobian,
    e: &Vector6<f64>,
    q: &[f64; DOF],
    limits: &JointLimits,
    config: &DlsConfig,
    null_space_gain: f64,
) -> SVector<f64, DOF> {
    let mut locked = [false; DOF];
    let mut step = SVector::<f64, DOF>::zeros();
    // Each round locks at least one more joint, so DOF + 1 rounds always suffice.
    for _ in 0..=DOF {
        let mut j_masked = *jac;
        for (col, &is_locked) in locked.iter().enumerate() {
            if is_locked {
                j_masked.column_mut(col).fill(0.0);
            }
        }
        step = damped_step(&j_masked, e, q, config, null_space_gain);
        for (col, &is_locked) in locked.iter().enumerate() {
            if is_locked {
                step[col] = 0.0;
            }
        }
        let mut newly_locked = false;
        for j in 0..DOF {
            let pushes_out = (q[j] <= limits.q_min[j] && step[j] < 0.0)
                || (q[j] >= limits.q_max[j] && step[j] > 0.0);
            if pushes_out && !locked[j] {
                locked[j] = true;
                newly_locked = true;
            }
        }
        if !newly_locked {
            break;
        }
    }
    let largest = step.amax();
    if largest > config.max_step {
        step *= config.max_step / largest;
    }
    step
}

fn damped_step(
    jac: &crate::jacobian::Jacobian,
    e: &Vector6<f64>,
    q: &[f64; DOF],
    config: &DlsConfig,
    null_space_gain: f64,
) -> SVector<f64, DOF> {
    // Weighted coordinates Δq_w = W^(1/2) Δq, in which the step is an ordinary least-norm one.
    let scale: SVector<f64, DOF> = SVector::from_fn(|j, _| 1.0 / config.joint_weights[j].sqrt());
    let mut jac_w = *jac;
    for (j, mut col) in jac_w.column_iter_mut().enumerate() {
        col *= scale[j];
    }
    // nalgebra's `svd()` iterates without a bound; cap it (a 6×7 Jacobian needs a few dozen).
    let Some(svd) = jac_w.try_svd(true, true, f64::EPSILON, 1000) else {
        return SVector::zeros();
    };
    let (Some(u), Some(v_t)) = (svd.u, svd.v_t) else {
        return SVector::zeros();
    };
    let sigma = svd.singular_values;
    let sigma_min = sigma.min();
    let eps = config.singular_threshold;
    let lambda2 = if sigma_min < eps {
        let error_scale = (e.norm() / config.damping_full_error).min(1.0);
        config.max_damping * config.max_damping * (1.0 - (sigma_min / eps).powi(2)) * error_scale
    } else {
        0.0
    };
    // Singular values this small carry no direction worth following (rank loss).
    let rank_floor = 1e-12;
    let mut step = SVector::<f64, DOF>::zeros();
    let pull: SVector<f64, DOF> =
        SVector::from_fn(|j, _| (config.rest[j] - q[j]) * null_space_gain / scale[j]);
    let mut null = pull;
    for i in 0..6 {
        let s = sigma[i];
        let v_i = v_t.row(i).transpose();
        if s > rank_floor {
            let gain = s / (s * s + lambda2);
            step += v_i * (gain * u.column(i).dot(e));
            null -= v_i * v_i.dot(&pull);
        }
    }
    (step + null).component_mul(&scale)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::forward::tcp_pose;

    #[test]
    fn converges_to_a_nearby_pose_from_a_seed() {
        let tool = Tool::franka_hand();
        let q_true = [0.3, 0.2, -0.4, -1.5, 0.6, 2.0, -0.7];
        let target = tcp_pose(&q_true, &tool);
        let seed = [0.4, 0.1, -0.3, -1.6, 0.5, 2.1, -0.6];
        let limits = JointLimits::FER;
        let config = DlsConfig::with_rest(seed);
        let sol = solve_dls(&target, &seed, &tool, &limits, &config).unwrap();
        assert!(sol.position_error < 1e-10 && sol.orientation_error < 1e-10);
        assert!(sol.iterations < 10, "{}", sol.iterations);
        assert!(limits.contains(&sol.q));
    }

    #[test]
    fn an_unreachable_pose_is_a_clear_error() {
        let tool = Tool::franka_hand();
        let q = [0.0, 0.0, 0.0, -1.5, 0.0, 1.5, 0.0];
        let mut target = tcp_pose(&q, &tool);
        target.translation.x = 1.5;
        let config = DlsConfig::with_rest(q);
        let err = solve_dls(&target, &q, &tool, &JointLimits::FER, &config).unwrap_err();
        assert!(
            matches!(err, KinematicsError::DlsNotConverged { .. }),
            "{err}"
        );
    }

    #[test]
    fn limits_are_respected_when_the_pose_needs_a_joint_at_its_limit() {
        // The target was made with q1 0.05 rad past its upper limit, and the seed sits on that
        // limit, so the unconstrained steps push q1 out: the solver must lock it and reach the
        // pose through the redundancy with the other six joints.
        let tool = Tool::franka_hand();
        let limits = JointLimits::FER;
        let q_true = [limits.q_max[0] + 0.05, 0.3, -0.1, -1.8, 0.4, 1.6, 0.3];
        let target = tcp_pose(&q_true, &tool);
        let seed = [limits.q_max[0], 0.25, -0.05, -1.7, 0.45, 1.65, 0.35];
        let config = DlsConfig::with_rest(seed);
        let sol = solve_dls(&target, &seed, &tool, &limits, &config).unwrap();
        assert!(limits.contains(&sol.q));
        assert!(sol.position_error < 1e-10);
    }

    #[test]
    fn bad_config_is_rejected() {
        let q = [0.0, 0.0, 0.0, -1.5, 0.0, 1.5, 0.0];
        let target = tcp_pose(&q, &Tool::franka_hand());
        let mut config = DlsConfig::with_rest(q);
        config.max_step = 0.0;
        assert!(matches!(
            solve_dls(
                &target,
                &q,
                &Tool::franka_hand(),
                &JointLimits::FER,
                &config
            ),
            Err(KinematicsError::InvalidParameter {
                what: "max_step",
                ..
            })
        ));
    }
}
