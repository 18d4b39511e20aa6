//! IK of a whole TCP path (a demonstration's hand path at 120 Hz or 1 kHz) into a continuous
//! joint path.
//!
//! Per sample, from the previous configuration `q_prev`:
//!
//! 1. **Predict q7.** Damped least squares without null-space pull, seeded with `q_prev`,
//!    solves the new pose by the minimum-norm joint motion (a few Gauss–Newton iterations, the
//!    pose is close), in a metric where joints inside their limit band are expensive to move
//!    (weight `1 + predictor_limit_weight · φ(m)`): plain minimum norm happily walks a joint
//!    into its limit when others could do the work. Its q7 is where continuation wants q7 to
//!    be. Plain "keep the previous q7" is not enough: near `cos q5 = 0` the pose is reachable
//!    at a fixed q7 only up to a fold, and the other joints can move many times faster than q7,
//!    so a q7 that lags the motion forces big steps or no solution at all.
//! 2. **Search q7 around it** with the closed-form solver: a grid of `2·q7_steps + 1` values
//!    within `±q7_window` of the prediction (and the previous q7 itself), refined by golden
//!    section, each solution scored by
//!
//!    `cost = w_d · Σ_j (q_j − q_prev_j)² + w_l · Σ_j φ(m_j) + w_s · ψ(σ_min(J(q)))`,
//!    `φ(m) = ((band − m) / band)²` for a margin `m < band` to the nearer limit, else 0, and
//!    `ψ(σ) = ((σ_0 − σ) / σ_0)²` for a smallest Jacobian singular value `σ < σ_0`, else 0.
//!
//!    The distance term (rad²) keeps the motion small and the branch unchanged, and away from
//!    limits it alone decides, so the path follows the least joint motion. Inside a limit band
//!    the proximity term, whose slope is of order `1/band` against the distance term's
//!    `2·step`, dominates: q7 then moves by up to the window per sample toward more margin (on
//!    any joint) until the band is left or the gain no longer pays for the motion. The
//!    singularity term does the same for manipulability: minimum-norm motion alone is known to
//!    drift into singular configurations (the property tests found paths where it did, while
//!    the source path stayed clear), after which the Cartesian path needs joint steps beyond
//!    the bound.
//! 3. **Bound the step.** A candidate that moves any joint by more than `max_joint_step` in one
//!    sample is not taken: a bigger step is a jump between IK branches (or a pass through a
//!    singularity) that the arm cannot follow. A candidate further than `null_space_step` from
//!    the predictor's minimum-norm solution is not taken either: the path needs the
//!    minimum-norm motion, and the avoidance terms may add at most this much per sample on top
//!    (otherwise a cost gradient would drive the self-motion up to the step bound, a violent
//!    motion the demonstration never asked for).
//! 4. **Fall back.** Without a valid closed-form candidate, the predictor's solution is used if
//!    it converged within the bound (a pose only reachable with q7 outside the window, or at the
//!    J1 singularity); else full damped least squares with the null-space pull toward the rest
//!    posture ([`crate::dls_ik`]), held to the same bound. When that fails too, the sample is
//!    reported — [`KinematicsError::BranchJump`] if solutions exist but all are too far,
//!    [`KinematicsError::Unreachable`] otherwise — with its index and pose. There is no silent
//!    jump and no silent skip.
//!
//! This runs in the planner, offline: the output is a `Vec` (one allocation per path); the
//! per-sample work allocates nothing.

use nalgebra::{Isometry3, IsometryMatrix3, SymmetricEigen};

use crate::KinematicsError;
use crate::analytic_ik::{solve_flange_unchecked, validate_pose};
use crate::dh::DOF;
use crate::dls_ik::{DlsConfig, solve_dls_unchecked};
use crate::forward::to_isometry_matrix;
use crate::jacobian::jacobian;
use crate::limits::JointLimits;
use crate::tool::Tool;

/// Tuning of [`solve_path`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PathIkConfig {
    /// The largest change of any joint between consecutive samples (rad). Anything larger is a
    /// branch jump and is rejected. Choose it from the sample period: e.g. at 1 kHz a bound of
    /// 0.005 rad allows 5 rad/s, well above the arms' 2.6 rad/s.
    pub max_joint_step: f64,
    /// Half-width (rad) of the q7 search around the predicted q7, per sample. At most
    /// `max_joint_step` (q7 is a joint too).
    pub q7_window: f64,
    /// The largest deviation (rad, any joint) per sample from the predictor's minimum-norm
    /// solution: the budget of self-motion for limit and singularity avoidance.
    pub null_space_step: f64,
    /// Candidates on each side of the predicted q7 (`2·q7_steps + 1` closed-form solves per
    /// sample) for the coarse search.
    pub q7_steps: usize,
    /// Gauss–Newton iterations of the q7 predictor (0 disables it: the search is then centred
    /// on the previous q7).
    pub predictor_iterations: usize,
    /// How much more expensive the predictor makes moving a joint at its limit (the weight
    /// rises as `φ` from 1 at the band's edge to `1 + this` at the limit).
    pub predictor_limit_weight: f64,
    /// Golden-section iterations refining q7 between the best grid point's neighbours (one
    /// closed-form solve each; 0 disables). Needed because the other joints can move several
    /// times as much as q7 (near a singularity of the q7 parametrisation): a q7 quantised to the
    /// grid would then make the joint path jerk at every grid step.
    pub q7_refine_iterations: usize,
    /// `w_d`, weight of the squared per-sample step (1/rad²).
    pub distance_weight: f64,
    /// `w_l`, weight of the limit-proximity cost.
    pub limit_weight: f64,
    /// Width (rad) of the band inside each limit where the proximity cost rises from 0 to 1.
    pub limit_band: f64,
    /// `w_s`, weight of the singularity cost (0 disables it and saves an eigen-decomposition
    /// per candidate).
    pub singularity_weight: f64,
    /// `σ_0` (m/rad, the unit of the Jacobian's singular values): below this smallest singular
    /// value the singularity cost rises from 0 to 1.
    pub singularity_band: f64,
    /// The damped-least-squares fallback (its `rest` is the posture its null space pulls
    /// toward).
    pub dls: DlsConfig,
}

impl PathIkConfig {
    /// Defaults for a given per-sample step bound, with `rest` as the fallback's rest posture.
    pub fn new(max_joint_step: f64, rest: [f64; DOF]) -> Self {
        Self {
            max_joint_step,
            q7_window: 0.5 * max_joint_step,
            null_space_step: 0.4 * max_joint_step,
            q7_steps: 3,
            q7_refine_iterations: 30,
            predictor_iterations: 20,
            predictor_limit_weight: 50.0,
            distance_weight: 1.0,
            limit_weight: 1.0,
            limit_band: 0.3,
            singularity_weight: 1.0,
            singularity_band: 0.06,
            dls: DlsConfig::with_rest(rest),
        }
    }

    /// Checks the parameters.
    ///
    /// # Errors
    /// [`KinematicsError::InvalidParameter`] naming the first bad field, or the errors of
    /// [`DlsConfig::validate`].
    pub fn validate(&self) -> Result<(), KinematicsError> {
        let positive = [
            ("max_joint_step", self.max_joint_step),
            ("limit_band", self.limit_band),
            ("null_space_step", self.null_space_step),
            ("singularity_band", self.singularity_band),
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
            ("q7_window", self.q7_window),
            ("distance_weight", self.distance_weight),
            ("limit_weight", self.limit_weight),
            ("singularity_weight", self.singularity_weight),
            ("predictor_limit_weight", self.predictor_limit_weight),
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
        if self.null_space_step > self.max_joint_step {
            return Err(KinematicsError::InvalidParameter {
                what: "null_space_step",
                value: self.null_space_step,
                why: "must not exceed max_joint_step",
            });
        }
        if self.q7_window > self.max_joint_step {
            return Err(KinematicsError::InvalidParameter {
                what: "q7_window",
                value: self.q7_window,
                why: "must not exceed max_joint_step (q7 moves by at most the window per sample)",
            });
        }
        if self.q7_steps > 1000 {
            return Err(KinematicsError::InvalidParameter {
                what: "q7_steps",
                value: self.q7_steps as f64,
                why: "must be <= 1000",
            });
        }
        if self.predictor_iterations > 1000 {
            return Err(KinematicsError::InvalidParameter {
                what: "predictor_iterations",
                value: self.predictor_iterations as f64,
                why: "must be <= 1000",
            });
        }
        if self.q7_refine_iterations > 200 {
            return Err(KinematicsError::InvalidParameter {
                what: "q7_refine_iterations",
                value: self.q7_refine_iterations as f64,
                why: "must be <= 200",
            });
        }
        self.dls.validate()
    }
}

/// A solved path.
#[derive(Debug, Clone, PartialEq)]
pub struct PathIkSolution {
    /// One configuration per input pose.
    pub joints: Vec<[f64; DOF]>,
    /// Samples whose configuration came from damped least squares: the predictor's
    /// minimum-norm solution won on cost (typical near singularities of the q7 parametrisation,
    /// e.g. the J1 singularity), or the closed form had no valid candidate in its window.
    pub dls_samples: Vec<usize>,
    /// The largest per-sample joint step taken, from `q_start` on (rad).
    pub largest_step: f64,
    /// The smallest joint-limit margin along the path (rad).
    pub smallest_limit_margin: f64,
}

/// Solves `poses` (TCP poses of `tool`, base frame) into a continuous joint path starting from
/// `q_start`, the configuration the arm is in before the first sample (so the first sample
/// must be within one step of it; use [`best_solution`] to choose a start for a pose).
///
/// # Errors
/// - [`KinematicsError::NonFinite`] for a non-finite pose (with its index) or `q_start`;
/// - [`KinematicsError::JointLimitViolation`] when `q_start` is outside the limits;
/// - the errors of [`PathIkConfig::validate`] and [`JointLimits::validate`];
/// - [`KinematicsError::BranchJump`] / [`KinematicsError::Unreachable`] for the first sample that
///   cannot be continued (see the module docs).
pub fn solve_path(
    poses: &[Isometry3<f64>],
    q_start: &[f64; DOF],
    tool: &Tool,
    limits: &JointLimits,
    config: &PathIkConfig,
) -> Result<PathIkSolution, KinematicsError> {
    config.validate()?;
    limits.validate()?;
    limits.check("q_start", q_start)?;
    for (i, pose) in poses.iter().enumerate() {
        validate_pose(pose, Some(i))?;
    }

    let mut out = PathIkSolution {
        joints: Vec::with_capacity(poses.len()),
        dls_samples: Vec::new(),
        largest_step: 0.0,
        smallest_limit_margin: limits.margin(q_start),
    };
    let mut predictor_config = config.dls;
    predictor_config.null_space_gain = 0.0;
    predictor_config.max_iterations = config.predictor_iterations;
    let mut q_prev = *q_start;
    for (index, pose) in poses.iter().enumerate() {
        let target = to_isometry_matrix(pose);
        let flange = target * tool.tcp_to_flange();
        let predicted = if config.predictor_iterations > 0 {
            predictor_config.joint_weights = std::array::from_fn(|j| {
                1.0 + config.predictor_limit_weight * band_cost(limits, j, q_prev[j], config)
            });
            solve_dls_unchecked(&target, &q_prev, tool, limits, &predictor_config)
                .ok()
                .map(|sol| sol.q)
                .filter(|q| largest_step(q, &q_prev).1 <= config.max_joint_step)
        } else {
            None
        };
        let centre = predicted.map_or(q_prev[6], |q| q[6]);
        let q = match (
            best_in_window(&flange, &q_prev, centre, predicted, limits, tool, config),
            predicted,
        ) {
            (WindowResult::Found(q), _) => q,
            (WindowResult::Predicted(q), _) | (_, Some(q)) => {
                out.dls_samples.push(index);
                q
            }
            (WindowResult::OnlyJumps { joint, size }, None) => fallback(
                &target, &q_prev, tool, limits, config, index, pose, &mut out,
            )
            .map_err(|e| prefer_jump(e, index, joint, size, config))?,
            (WindowResult::Nothing, None) => fallback(
                &target, &q_prev, tool, limits, config, index, pose, &mut out,
            )?,
        };
        out.largest_step = out.largest_step.max(largest_step(&q, &q_prev).1);
        out.smallest_limit_margin = out.smallest_limit_margin.min(limits.margin(&q));
        out.joints.push(q);
        q_prev = q;
    }
    Ok(out)
}

/// The best closed-form solution for one pose over the whole q7 range, scored like a path
/// sample relative to `seed` but without the step bound: for choosing where a path starts.
/// `q7_samples` values of q7 are tried, evenly over the q7 limits (at least 2, at most
/// 100 000).
///
/// # Errors
/// [`KinematicsError::NonFinite`] for a non-finite pose or seed, the errors of
/// [`PathIkConfig::validate`] and [`JointLimits::validate`], and
/// [`KinematicsError::Unreachable`] (index 0) when no q7 gives a valid solution.
pub fn best_solution(
    pose: &Isometry3<f64>,
    seed: &[f64; DOF],
    tool: &Tool,
    limits: &JointLimits,
    config: &PathIkConfig,
    q7_samples: usize,
) -> Result<[f64; DOF], KinematicsError> {
    validate_pose(pose, None)?;
    if !seed.iter().all(|v| v.is_finite()) {
        return Err(KinematicsError::NonFinite {
            what: "seed",
            index: None,
        });
    }
    config.validate()?;
    limits.validate()?;
    if q7_samples > 100_000 {
        return Err(KinematicsError::InvalidParameter {
            what: "q7_samples",
            value: q7_samples as f64,
            why: "must be <= 100000",
        });
    }
    let flange = to_isometry_matrix(pose) * tool.tcp_to_flange();
    let n = q7_samples.max(2);
    let (lo, hi) = (limits.q_min[6], limits.q_max[6]);
    let mut best: Option<([f64; DOF], f64)> = None;
    for k in 0..n {
        let q7 = lo + (hi - lo) * (k as f64) / ((n - 1) as f64);
        for s in solve_flange_unchecked(&flange, q7, limits, seed).iter() {
            let c = cost(&s.q, seed, limits, tool, config);
            if best.is_none_or(|(_, bc)| c < bc) {
                best = Some((s.q, c));
            }
        }
    }
    best.map(|(q, _)| q)
        .ok_or_else(|| KinematicsError::Unreachable {
            index: 0,
            pose: *pose,
            detail: format!("no closed-form solution for any of {n} q7 values in [{lo}, {hi}]"),
        })
}

enum WindowResult {
    /// A closed-form solution won.
    Found([f64; DOF]),
    /// The predictor's solution won (it competes with the same cost).
    Predicted([f64; DOF]),
    /// Solutions exist but the nearest moves `joint` by `size` > max_joint_step.
    OnlyJumps {
        joint: usize,
        size: f64,
    },
    Nothing,
}

/// The best candidate: closed-form solutions with q7 within the window around `centre` (plus
/// the previous q7 itself, plain continuation), and the predictor's solution, which competes
/// on the same cost (near singularities of the q7 parametrisation, e.g. the J1 singularity, the
/// closed-form solutions move fast with q7 and the predictor's minimum-norm motion wins).
fn best_in_window(
    flange: &IsometryMatrix3<f64>,
    q_prev: &[f64; DOF],
    centre: f64,
    predicted: Option<[f64; DOF]>,
    limits: &JointLimits,
    tool: &Tool,
    config: &PathIkConfig,
) -> WindowResult {
    let predicted_cost = predicted.map(|q| (q, cost(&q, q_prev, limits, tool, config)));
    let mut search = WindowSearch {
        flange,
        q_prev,
        predicted,
        limits,
        tool,
        config,
        best: predicted_cost,
        nearest_jump: None,
    };
    // Coarse grid around the centre.
    let n = config.q7_steps as i64;
    let h = if n > 0 {
        config.q7_window / n as f64
    } else {
        0.0
    };
    let mut best_grid: Option<(f64, f64)> = None;
    let previous = (centre != q_prev[6]).then_some(q_prev[6]);
    for q7 in (-n..=n).map(|i| centre + h * i as f64).chain(previous) {
        let c = search.evaluate(q7);
        if c < best_grid.map_or(f64::INFINITY, |(_, bc)| bc) {
            best_grid = Some((q7, c));
        }
    }
    // Golden-section refinement between the best grid point's neighbours (inside the window).
    if let Some((q7_best, _)) = best_grid
        && h > 0.0
        && config.q7_refine_iterations > 0
    {
        let lo = (q7_best - h).max(centre - config.q7_window);
        let hi = (q7_best + h).min(centre + config.q7_window);
        golden_section(lo, hi, config.q7_refine_iterations, |q7| {
            search.evaluate(q7)
        });
    }
    match (search.best, search.nearest_jump) {
        (Some((q, _)), _) if Some(q) == predicted => WindowResult::Predicted(q),
        (Some((q, _)), _) => WindowResult::Found(q),
        (None, Some((joint, size))) => WindowResult::OnlyJumps { joint, size },
        (None, None) => WindowResult::Nothing,
    }
}

/// The state of one sample's q7 search: the best candidate so far and, for the error message,
/// the smallest rejected jump.
struct WindowSearch<'a> {
    flange: &'a IsometryMatrix3<f64>,
    q_prev: &'a [f64; DOF],
    predicted: Option<[f64; DOF]>,
    limits: &'a JointLimits,
    tool: &'a Tool,
    config: &'a PathIkConfig,
    best: Option<([f64; DOF], f64)>,
    nearest_jump: Option<(usize, f64)>,
}

impl WindowSearch<'_> {
    /// The lowest cost over this q7's solutions within the step bound (∞ if none), recording
    /// the overall best.
    fn evaluate(&mut self, q7: f64) -> f64 {
        let mut lowest = f64::INFINITY;
        for s in solve_flange_unchecked(self.flange, q7, self.limits, self.q_prev).iter() {
            let (joint, step) = largest_step(&s.q, self.q_prev);
            if step > self.config.max_joint_step {
                if self.nearest_jump.is_none_or(|(_, size)| step < size) {
                    self.nearest_jump = Some((joint, step));
                }
                continue;
            }
            if let Some(p) = &self.predicted
                && largest_step(&s.q, p).1 > self.config.null_space_step
            {
                continue;
            }
            let c = cost(&s.q, self.q_prev, self.limits, self.tool, self.config);
            lowest = lowest.min(c);
            if self.best.is_none_or(|(_, bc)| c < bc) {
                self.best = Some((s.q, c));
            }
        }
        lowest
    }
}

/// Golden-section search for a minimum of `f` on `[lo, hi]` (the caller keeps the best point
/// through `f`'s side effects, so only the evaluations matter here).
fn golden_section(mut lo: f64, mut hi: f64, iterations: usize, mut f: impl FnMut(f64) -> f64) {
    const INV_PHI: f64 = 0.618_033_988_749_894_9;
    let mut x1 = hi - INV_PHI * (hi - lo);
    let mut x2 = lo + INV_PHI * (hi - lo);
    let mut f1 = f(x1);
    let mut f2 = f(x2);
    for _ in 0..iterations {
        if f1 <= f2 {
            hi = x2;
            x2 = x1;
            f2 = f1;
            x1 = hi - INV_PHI * (hi - lo);
            f1 = f(x1);
        } else {
            lo = x1;
            x1 = x2;
            f1 = f2;
            x2 = lo + INV_PHI * (hi - lo);
            f2 = f(x2);
        }
    }
}

#[allow(clippy::too_many_arguments)]
fn fallback(
    target: &IsometryMatrix3<f64>,
    q_prev: &[f64; DOF],
    tool: &Tool,
    limits: &JointLimits,
    config: &PathIkConfig,
    index: usize,
    pose: &Isometry3<f64>,
    out: &mut PathIkSolution,
) -> Result<[f64; DOF], KinematicsError> {
    match solve_dls_unchecked(target, q_prev, tool, limits, &config.dls) {
        Ok(sol) => {
            let (joint, size) = largest_step(&sol.q, q_prev);
            if size > config.max_joint_step {
                return Err(KinematicsError::BranchJump {
                    index,
                    joint,
                    size,
                    max_step: config.max_joint_step,
                });
            }
            out.dls_samples.push(index);
            Ok(sol.q)
        }
        Err(e) => Err(KinematicsError::Unreachable {
            index,
            pose: *pose,
            detail: format!(
                "no closed-form solution within the q7 window of ±{} rad, and the fallback failed: {e}",
                config.q7_window
            ),
        }),
    }
}

/// When closed-form solutions existed but all jumped and the fallback failed, the jump is the
/// more useful diagnosis.
fn prefer_jump(
    e: KinematicsError,
    index: usize,
    joint: usize,
    size: f64,
    config: &PathIkConfig,
) -> KinematicsError {
    match e {
        KinematicsError::Unreachable { .. } => KinematicsError::BranchJump {
            index,
            joint,
            size,
            max_step: config.max_joint_step,
        },
        other => other,
    }
}

fn cost(
    q: &[f64; DOF],
    q_prev: &[f64; DOF],
    limits: &JointLimits,
    tool: &Tool,
    config: &PathIkConfig,
) -> f64 {
    let mut distance = 0.0;
    let mut proximity = 0.0;
    for j in 0..DOF {
        let d = q[j] - q_prev[j];
        distance += d * d;
        proximity += band_cost(limits, j, q[j], config);
    }
    let mut singular = 0.0;
    if config.singularity_weight > 0.0 {
        let sigma = smallest_singular_value(q, tool);
        if sigma < config.singularity_band {
            let x = (config.singularity_band - sigma) / config.singularity_band;
            singular = x * x;
        }
    }
    config.distance_weight * distance
        + config.limit_weight * proximity
        + config.singularity_weight * singular
}

/// `φ(m)` of joint `j` at `value`: 0 outside the limit band, rising to 1 at the limit.
fn band_cost(limits: &JointLimits, j: usize, value: f64, config: &PathIkConfig) -> f64 {
    let margin = (value - limits.q_min[j]).min(limits.q_max[j] - value);
    if margin < config.limit_band {
        let x = ((config.limit_band - margin) / config.limit_band).min(1.0);
        x * x
    } else {
        0.0
    }
}

/// `σ_min(J(q))`, as the square root of the smallest eigenvalue of the 6×6 `J Jᵀ` (cheaper
/// than the SVD of J). Iterations are capped: nalgebra's default is unbounded.
fn smallest_singular_value(q: &[f64; DOF], tool: &Tool) -> f64 {
    let j = jacobian(q, tool);
    match SymmetricEigen::try_new(j * j.transpose(), f64::EPSILON, 1000) {
        Some(eig) => eig.eigenvalues.min().max(0.0).sqrt(),
        None => 0.0,
    }
}

/// The joint with the largest absolute change, and that change.
fn largest_step(q: &[f64; DOF], q_prev: &[f64; DOF]) -> (usize, f64) {
    (0..DOF)
        .map(|j| (j, (q[j] - q_prev[j]).abs()))
        .fold((0, 0.0), |acc, x| if x.1 > acc.1 { x } else { acc })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::forward::{tcp_pose, tcp_pose_matrix};

    fn straight_line_path(q0: &[f64; DOF], tool: &Tool, dx: f64, n: usize) -> Vec<Isometry3<f64>> {
        let start = tcp_pose(q0, tool);
        (0..n)
            .map(|i| {
                let mut p = start;
                p.translation.x += dx * (i as f64 + 1.0) / n as f64;
                p
            })
            .collect()
    }

    #[test]
    fn a_straight_line_becomes_a_continuous_joint_path() {
        let tool = Tool::franka_hand();
        let q0 = [0.0, -0.3, 0.0, -2.2, 0.0, 2.0, 0.8];
        let poses = straight_line_path(&q0, &tool, 0.2, 400);
        let config = PathIkConfig::new(0.01, q0);
        let sol = solve_path(&poses, &q0, &tool, &JointLimits::FER, &config).unwrap();
        assert_eq!(sol.joints.len(), poses.len());
        assert!(sol.largest_step <= 0.01);
        for (q, pose) in sol.joints.iter().zip(&poses) {
            let err =
                (tcp_pose_matrix(q, &tool).translation.vector - pose.translation.vector).norm();
            assert!(err < 1e-9, "{err}");
        }
    }

    #[test]
    fn a_1khz_circle_with_turning_orientation_is_followed() {
        // 1 s at 1 kHz: a 5 cm circle while the hand turns 0.5 rad about the base z axis.
        let tool = Tool::franka_hand();
        let q0 = [0.2, -0.4, 0.1, -2.1, 0.1, 1.8, 0.6];
        let start = tcp_pose(&q0, &tool);
        let poses: Vec<_> = (1..=1000)
            .map(|k| {
                let s = k as f64 / 1000.0;
                let a = std::f64::consts::TAU * s;
                let mut p = start;
                p.translation.x += 0.05 * (a.cos() - 1.0);
                p.translation.y += 0.05 * a.sin();
                p.rotation = nalgebra::UnitQuaternion::from_axis_angle(
                    &nalgebra::Vector3::z_axis(),
                    0.5 * s,
                ) * start.rotation;
                p
            })
            .collect();
        // 0.005 rad per ms = 5 rad/s, twice the arms' joint speed limit.
        let config = PathIkConfig::new(0.005, q0);
        let sol = solve_path(&poses, &q0, &tool, &JointLimits::FR3, &config).unwrap();
        assert!(sol.largest_step <= 0.005);
        for (q, pose) in sol.joints.iter().zip(&poses) {
            let t = tcp_pose(q, &tool);
            assert!((t.translation.vector - pose.translation.vector).norm() < 1e-9);
            assert!(t.rotation.angle_to(&pose.rotation) < 1e-9);
        }
    }

    #[test]
    fn a_teleport_is_a_branch_jump_or_unreachable_with_its_index() {
        let tool = Tool::franka_hand();
        let q0 = [0.0, -0.3, 0.0, -2.2, 0.0, 2.0, 0.8];
        let mut poses = straight_line_path(&q0, &tool, 0.05, 50);
        // Sample 30 jumps to a far-away but reachable pose.
        poses[30] = tcp_pose(&[1.2, 0.3, 0.2, -1.5, 0.3, 1.5, 0.2], &tool);
        let config = PathIkConfig::new(0.01, q0);
        let err = solve_path(&poses, &q0, &tool, &JointLimits::FER, &config).unwrap_err();
        assert!(
            matches!(err, KinematicsError::BranchJump { index: 30, .. }),
            "{err}"
        );
        // An unreachable pose at sample 10.
        let mut poses = straight_line_path(&q0, &tool, 0.05, 50);
        poses[10].translation.x = 3.0;
        let err = solve_path(&poses, &q0, &tool, &JointLimits::FER, &config).unwrap_err();
        assert!(
            matches!(err, KinematicsError::Unreachable { index: 10, .. }),
            "{err}"
        );
        assert!(err.to_string().contains("path sample 10"));
    }

    #[test]
    fn bad_input_is_rejected_before_solving() {
        let tool = Tool::franka_hand();
        let q0 = [0.0, -0.3, 0.0, -2.2, 0.0, 2.0, 0.8];
        let mut poses = straight_line_path(&q0, &tool, 0.05, 5);
        let config = PathIkConfig::new(0.01, q0);
        poses[3].translation.y = f64::NAN;
        assert!(matches!(
            solve_path(&poses, &q0, &tool, &JointLimits::FER, &config),
            Err(KinematicsError::NonFinite { index: Some(3), .. })
        ));
        let mut q_bad = q0;
        q_bad[3] = 0.5;
        assert!(matches!(
            solve_path(&poses[..2], &q_bad, &tool, &JointLimits::FER, &config),
            Err(KinematicsError::JointLimitViolation { joint: 3, .. })
        ));
        let mut bad_config = config;
        bad_config.q7_window = 1.0;
        assert!(matches!(
            solve_path(&poses[..2], &q0, &tool, &JointLimits::FER, &bad_config),
            Err(KinematicsError::InvalidParameter {
                what: "q7_window",
                ..
            })
        ));
        assert!(
            solve_path(&[], &q0, &tool, &JointLimits::FER, &config)
                .unwrap()
                .joints
                .is_empty()
        );
    }

    #[test]
    fn q7_moves_away_from_its_limit() {
        // Start with q7 just inside its upper limit and hold the pose: the limit cost should
        // walk q7 out of the band while the TCP stays put.
        let tool = Tool::franka_hand();
        let limits = JointLimits::FER;
        let q0 = [0.0, -0.3, 0.0, -2.2, 0.0, 2.0, limits.q_max[6] - 0.01];
        let poses = vec![tcp_pose(&q0, &tool); 400];
        let config = PathIkConfig::new(0.01, q0);
        let sol = solve_path(&poses, &q0, &tool, &limits, &config).unwrap();
        let last = sol.joints[sol.joints.len() - 1];
        assert!(limits.q_max[6] - last[6] > 0.2, "q7 stayed at {}", last[6]);
        assert!(sol.largest_step <= 0.01);
    }

    #[test]
    fn best_solution_prefers_the_seed_branch() {
        let tool = Tool::franka_hand();
        let q = [0.5, -0.6, 0.3, -2.0, 0.4, 1.8, -0.3];
        let pose = tcp_pose(&q, &tool);
        let config = PathIkConfig::new(0.01, q);
        let best = best_solution(&pose, &q, &tool, &JointLimits::FER, &config, 200).unwrap();
        let d = best
            .iter()
            .zip(&q)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(d < 0.05, "{best:?}");
    }
}
