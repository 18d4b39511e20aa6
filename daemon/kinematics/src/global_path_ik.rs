//! IK of a whole TCP path with the arm configuration chosen for the whole path at once.
//!
//! A sample-by-sample IK picks the redundancy (q7) and the analytical branch from the previous
//! sample only. On a fast or large take that local choice can paint itself into a corner: a few
//! samples later the only solutions left are far away, and the path fails with a "jump" that a
//! different choice much earlier would have avoided. This solver makes the choice globally:
//!
//! 1. **Knots.** The path is looked at on knots at most `knot_rate_hz` apart in time (every
//!    sample of a 60 Hz take, every 6th of a 360 Hz one), so the cost does not grow with the
//!    export rate and the bounds are per second of demonstration, not per sample.
//! 2. **Candidates.** At every knot, the closed-form solver runs for `q7_grid` values of q7
//!    spread over its range; every valid solution of every elbow/wrist/shoulder branch is a
//!    candidate configuration.
//! 3. **Dynamic programming.** A shortest path through the candidates, knot to knot, minimises
//!    `Σ |Δq|² / Δt` (the time integral of the squared joint speed: the least joint motion)
//!    plus `Σ w_l · φ(q) · Δt` (time spent in a band next to a joint limit) plus, at the first
//!    knot, `w_s · |q − seed|²` (a mild preference for the configured start posture). A step
//!    faster than `max_joint_velocity` on any joint is not allowed: that is a jump between
//!    branches or through a singularity. Transitions move q7 by at most the distance the speed
//!    bound allows (at least one grid cell), and may change branch where two branches meet.
//! 4. **Dense pass.** The chosen q7 per knot, interpolated and smoothed (a Gaussian of
//!    `smoothing_s`), guides every sample: the valid solution at the guide's q7 nearest to the
//!    previous sample is taken. Where the guide's q7 has no solution within the speed bound, a
//!    small search around it is tried, then damped least squares from the previous sample (the
//!    fallback, counted in [`PathIkSolution::dls_samples`]).
//! 5. **Finer knots if needed.** A path can need between two knots what the knots did not
//!    show (a singularity passed between them). When the dense pass fails on knots coarser
//!    than the samples, the choice is made again with a knot on every sample.
//!
//! Errors name the sample and the reason: no q7 reaches the pose within the joint limits
//! ([`KinematicsError::Unreachable`]), or every way through needs a joint faster than the bound
//! ([`KinematicsError::TooFast`]).
//!
//! Offline planner code: it allocates per path, never per sample in a loop that matters.

use nalgebra::{Isometry3, IsometryMatrix3};

use crate::KinematicsError;
use crate::analytic_ik::{solve_flange_unchecked, validate_pose};
use crate::dh::DOF;
use crate::dls_ik::{DlsConfig, solve_dls_unchecked};
use crate::forward::to_isometry_matrix;
use crate::limits::JointLimits;
use crate::path_ik::PathIkSolution;
use crate::tool::Tool;

/// Tuning of [`solve_path_global`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GlobalPathIkConfig {
    /// Fastest joint motion (rad/s of demonstration time) the path may ask for; faster is a
    /// jump between branches or through a singularity, which no robot follows.
    pub max_joint_velocity: f64,
    /// q7 values per knot for the global choice (their spacing is the guide's resolution).
    pub q7_grid: usize,
    /// Highest knot rate (Hz) of the global choice.
    pub knot_rate_hz: f64,
    /// Width (rad) of the band inside each limit where the limit cost rises from 0 to 1.
    pub limit_band: f64,
    /// `w_l`, weight of time spent in a limit band (rad²/s per unit of band cost).
    pub limit_weight: f64,
    /// `w_s`, weight of the first knot's distance from the seed (1/rad²).
    pub seed_weight: f64,
    /// Weight of time spent near a singularity (`ψ(σ_min)`, as in [`crate::path_ik`]); 0 turns
    /// it off and saves an eigen-decomposition per candidate.
    pub singularity_weight: f64,
    /// `σ_0` (m/rad): below this smallest Jacobian singular value the singularity cost rises
    /// from 0 to 1.
    pub singularity_band: f64,
    /// Standard deviation (s) of the Gaussian that smooths the q7 guide.
    pub smoothing_s: f64,
    /// Half-width (rad) of the search around the guide's q7 when the guide itself fails.
    pub refine_window: f64,
    /// q7 values tried on each side in that search.
    pub refine_steps: usize,
    /// The damped-least-squares fallback (its `rest` is the posture its null space pulls
    /// toward).
    pub dls: DlsConfig,
}

impl GlobalPathIkConfig {
    /// Defaults for a speed bound, with `seed` as the preferred start and the fallback's rest.
    pub fn new(max_joint_velocity: f64, seed: [f64; DOF]) -> Self {
        GlobalPathIkConfig {
            max_joint_velocity,
            q7_grid: 72,
            knot_rate_hz: 60.0,
            limit_band: 0.3,
            limit_weight: 1.0,
            seed_weight: 0.05,
            singularity_weight: 0.0,
            singularity_band: 0.06,
            smoothing_s: 0.03,
            refine_window: 0.1,
            refine_steps: 6,
            dls: DlsConfig::with_rest(seed),
        }
    }

    /// Checks the parameters.
    ///
    /// # Errors
    /// [`KinematicsError::InvalidParameter`] naming the first bad field.
    pub fn validate(&self) -> Result<(), KinematicsError> {
        let positive = [
            ("max_joint_velocity", self.max_joint_velocity),
            ("knot_rate_hz", self.knot_rate_hz),
            ("limit_band", self.limit_band),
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
            ("limit_weight", self.limit_weight),
            ("seed_weight", self.seed_weight),
            ("singularity_weight", self.singularity_weight),
            ("smoothing_s", self.smoothing_s),
            ("refine_window", self.refine_window),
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
        if !(8..=2000).contains(&self.q7_grid) {
            return Err(KinematicsError::InvalidParameter {
                what: "q7_grid",
                value: self.q7_grid as f64,
                why: "must be in 8..=2000",
            });
        }
        if self.refine_steps > 100 {
            return Err(KinematicsError::InvalidParameter {
                what: "refine_steps",
                value: self.refine_steps as f64,
                why: "must be <= 100",
            });
        }
        self.dls.validate()
    }
}

/// One candidate configuration at a knot.
#[derive(Debug, Clone, Copy)]
struct Node {
    /// Its q7 grid cell.
    cell: usize,
    q: [f64; DOF],
    /// Limit-band cost φ summed over the joints, plus the weighted singularity cost.
    band: f64,
}

/// Solves `poses` (TCP poses of `tool`, base frame, sampled at `rate_hz`) into a continuous
/// joint path, choosing the configuration for the whole path (see the module docs).
///
/// # Errors
/// - [`KinematicsError::NonFinite`] for a non-finite pose (with its index), seed or rate;
/// - the errors of [`GlobalPathIkConfig::validate`] and [`JointLimits::validate`];
/// - [`KinematicsError::Unreachable`] for a sample that no q7 reaches within the limits;
/// - [`KinematicsError::TooFast`] for the first sample that every way through can only follow
///   faster than the speed bound.
pub fn solve_path_global(
    poses: &[Isometry3<f64>],
    rate_hz: f64,
    seed: &[f64; DOF],
    tool: &Tool,
    limits: &JointLimits,
    config: &GlobalPathIkConfig,
) -> Result<PathIkSolution, KinematicsError> {
    config.validate()?;
    limits.validate()?;
    if !(rate_hz.is_finite() && rate_hz > 0.0) {
        return Err(KinematicsError::InvalidParameter {
            what: "rate_hz",
            value: rate_hz,
            why: "must be finite and > 0",
        });
    }
    if !seed.iter().all(|v| v.is_finite()) {
        return Err(KinematicsError::NonFinite {
            what: "seed",
            index: None,
        });
    }
    for (i, pose) in poses.iter().enumerate() {
        validate_pose(pose, Some(i))?;
    }
    if poses.is_empty() {
        return Ok(PathIkSolution {
            joints: Vec::new(),
            dls_samples: Vec::new(),
            largest_step: 0.0,
            smallest_limit_margin: f64::INFINITY,
        });
    }
    let flanges: Vec<IsometryMatrix3<f64>> = poses
        .iter()
        .map(|p| to_isometry_matrix(p) * tool.tcp_to_flange())
        .collect();
    let attempt = |knot_rate_hz: f64| {
        let knots = knot_indices(poses.len(), rate_hz, knot_rate_hz);
        let grid = Q7Grid::new(limits, config.q7_grid);
        let candidates = knots
            .iter()
            .map(|&i| {
                let nodes = candidates_at(&flanges[i], &grid, tool, limits, seed, config);
                if nodes.is_empty() {
                    Err(KinematicsError::Unreachable {
                        index: i,
                        pose: poses[i],
                        detail: format!(
                            "no q7 in [{:.4}, {:.4}] rad gives a solution within the joint limits",
                            grid.lo, grid.hi
                        ),
                    })
                } else {
                    Ok(nodes)
                }
            })
            .collect::<Result<Vec<_>, _>>()?;
        let chosen = shortest_path(&knots, &candidates, rate_hz, &grid, seed, config)?;
        let guide = q7_guide(&knots, &chosen, poses.len(), rate_hz, config.smoothing_s);
        dense_pass(
            poses, &flanges, &guide, &chosen[0], rate_hz, tool, limits, config,
        )
    };
    match attempt(config.knot_rate_hz) {
        // Between knots the path may need what the knots did not show (a singularity passed
        // between two of them): choose again on every sample.
        Err(_) if rate_hz > config.knot_rate_hz => attempt(rate_hz),
        result => result,
    }
}

/// Sample indices of the knots: evenly spaced at most `1 / knot_rate` apart, first and last
/// sample included.
fn knot_indices(n: usize, rate_hz: f64, knot_rate_hz: f64) -> Vec<usize> {
    let stride = ((rate_hz / knot_rate_hz).ceil() as usize).max(1);
    let mut out: Vec<usize> = (0..n).step_by(stride).collect();
    if out.last() != Some(&(n - 1)) {
        out.push(n - 1);
    }
    out
}

/// The q7 values of the global choice: cell centres over the joint's range.
struct Q7Grid {
    lo: f64,
    hi: f64,
    cells: usize,
}

impl Q7Grid {
    fn new(limits: &JointLimits, cells: usize) -> Self {
        Q7Grid {
            lo: limits.q_min[6],
            hi: limits.q_max[6],
            cells,
        }
    }

    fn spacing(&self) -> f64 {
        (self.hi - self.lo) / self.cells as f64
    }

    fn value(&self, cell: usize) -> f64 {
        self.lo + (cell as f64 + 0.5) * self.spacing()
    }
}

fn candidates_at(
    flange: &IsometryMatrix3<f64>,
    grid: &Q7Grid,
    tool: &Tool,
    limits: &JointLimits,
    seed: &[f64; DOF],
    config: &GlobalPathIkConfig,
) -> Vec<Node> {
    let mut out = Vec::new();
    for cell in 0..grid.cells {
        push_solutions(
            &mut out,
            flange,
            grid.value(cell),
            cell,
            tool,
            limits,
            seed,
            config,
        );
    }
    if out.is_empty() {
        // The pose may be reachable only in a q7 band narrower than a cell: look closer
        // before calling it unreachable (rare, so the cost does not matter).
        for k in 0..grid.cells * FINE_SWEEP {
            let q7 = grid.lo + (k as f64 + 0.5) * grid.spacing() / FINE_SWEEP as f64;
            push_solutions(
                &mut out,
                flange,
                q7,
                k / FINE_SWEEP,
                tool,
                limits,
                seed,
                config,
            );
        }
    }
    out
}

/// Sub-cells per q7 cell of the closer look at a pose without candidates on the grid.
const FINE_SWEEP: usize = 16;

/// Every valid solution at one q7, as candidates of `cell`.
#[allow(clippy::too_many_arguments)]
fn push_solutions(
    out: &mut Vec<Node>,
    flange: &IsometryMatrix3<f64>,
    q7: f64,
    cell: usize,
    tool: &Tool,
    limits: &JointLimits,
    seed: &[f64; DOF],
    config: &GlobalPathIkConfig,
) {
    for s in solve_flange_unchecked(flange, q7, limits, seed).iter() {
        let mut band = band_cost(limits, &s.q, config.limit_band);
        if config.singularity_weight > 0.0 {
            let sigma = smallest_singular_value(&s.q, tool);
            if sigma < config.singularity_band {
                let x = (config.singularity_band - sigma) / config.singularity_band;
                band += config.singularity_weight / config.limit_weight.max(1e-12) * x * x;
            }
        }
        out.push(Node { cell, q: s.q, band });
    }
}

/// The cheapest way through the knots' candidates (see the module docs), one node per knot.
fn shortest_path(
    knots: &[usize],
    candidates: &[Vec<Node>],
    rate_hz: f64,
    grid: &Q7Grid,
    seed: &[f64; DOF],
    config: &GlobalPathIkConfig,
) -> Result<Vec<Node>, KinematicsError> {
    // cost[k][i]: cheapest way to node i of knot k; from[k][i]: its predecessor at knot k − 1.
    let mut cost: Vec<Vec<f64>> = Vec::with_capacity(knots.len());
    let mut from: Vec<Vec<u32>> = Vec::with_capacity(knots.len());
    let first_dt = knots.get(1).map_or(1.0, |&k| k as f64 / rate_hz);
    cost.push(
        candidates[0]
            .iter()
            .map(|n| {
                config.seed_weight * distance_squared(&n.q, seed)
                    + config.limit_weight * n.band * first_dt
            })
            .collect(),
    );
    from.push(vec![u32::MAX; candidates[0].len()]);
    for k in 1..knots.len() {
        let dt = (knots[k] - knots[k - 1]) as f64 / rate_hz;
        let max_step = config.max_joint_velocity * dt;
        // q7 may move by the speed bound, and always by one cell (the grid's resolution).
        let reach = ((max_step / grid.spacing()).ceil() as usize).max(1);
        let prev = &candidates[k - 1];
        let by_cell = cell_ranges(prev, grid.cells);
        let mut row_cost = Vec::with_capacity(candidates[k].len());
        let mut row_from = Vec::with_capacity(candidates[k].len());
        let mut nearest: Option<(usize, f64)> = None;
        for node in &candidates[k] {
            let mut best = (f64::INFINITY, u32::MAX);
            let lo = node.cell.saturating_sub(reach);
            let hi = (node.cell + reach).min(grid.cells - 1);
            for range in &by_cell[lo..=hi] {
                for a in range.clone() {
                    let before = cost[k - 1][a];
                    if !before.is_finite() {
                        continue;
                    }
                    let (joint, step) = largest_step(&node.q, &prev[a].q);
                    if step > max_step {
                        if nearest.is_none_or(|(_, s)| step < s) {
                            nearest = Some((joint, step));
                        }
                        continue;
                    }
                    let c = before + distance_squared(&node.q, &prev[a].q) / dt;
                    if c < best.0 {
                        best = (c, a as u32);
                    }
                }
            }
            row_cost.push(best.0 + config.limit_weight * node.band * dt);
            row_from.push(best.1);
        }
        if row_cost.iter().all(|c| !c.is_finite()) {
            let (joint, step) = nearest.unwrap_or((0, f64::INFINITY));
            return Err(KinematicsError::TooFast {
                index: knots[k],
                time_s: knots[k] as f64 / rate_hz,
                joint,
                velocity: step / dt,
                max_velocity: config.max_joint_velocity,
            });
        }
        cost.push(row_cost);
        from.push(row_from);
    }
    let last = knots.len() - 1;
    let mut i = cost[last]
        .iter()
        .enumerate()
        .min_by(|a, b| a.1.total_cmp(b.1))
        .map_or(0, |(i, _)| i);
    let mut chosen = vec![candidates[last][i]; knots.len()];
    for k in (1..=last).rev() {
        chosen[k] = candidates[k][i];
        i = from[k][i] as usize;
    }
    chosen[0] = candidates[0][i];
    Ok(chosen)
}

/// For each q7 cell, the index range of `nodes` (sorted by cell, as built) in it.
fn cell_ranges(nodes: &[Node], cells: usize) -> Vec<std::ops::Range<usize>> {
    let mut out = vec![0..0; cells];
    let mut start = 0;
    while start < nodes.len() {
        let cell = nodes[start].cell;
        let mut end = start;
        while end < nodes.len() && nodes[end].cell == cell {
            end += 1;
        }
        out[cell] = start..end;
        start = end;
    }
    out
}

/// q7 at every sample: the chosen knots' q7 interpolated linearly, then smoothed by a Gaussian
/// of `sigma_s` (edges held), so that the joint path does not kink at every grid step.
fn q7_guide(knots: &[usize], chosen: &[Node], n: usize, rate_hz: f64, sigma_s: f64) -> Vec<f64> {
    let mut raw = vec![0.0; n];
    for w in 0..knots.len().saturating_sub(1) {
        let (a, b) = (knots[w], knots[w + 1]);
        let (qa, qb) = (chosen[w].q[6], chosen[w + 1].q[6]);
        for (i, slot) in raw.iter_mut().enumerate().take(b + 1).skip(a) {
            let u = if b > a {
                (i - a) as f64 / (b - a) as f64
            } else {
                0.0
            };
            *slot = qa + (qb - qa) * u;
        }
    }
    if knots.len() == 1 {
        raw.fill(chosen[0].q[6]);
    }
    let sigma = sigma_s * rate_hz;
    if sigma < 0.5 {
        return raw;
    }
    let half = (3.0 * sigma).ceil() as isize;
    let weights: Vec<f64> = (-half..=half)
        .map(|d| (-0.5 * (d as f64 / sigma).powi(2)).exp())
        .collect();
    let total: f64 = weights.iter().sum();
    (0..n as isize)
        .map(|i| {
            weights
                .iter()
                .zip(-half..=half)
                .map(|(w, d)| w * raw[(i + d).clamp(0, n as isize - 1) as usize])
                .sum::<f64>()
                / total
        })
        .collect()
}

/// Every sample at the guide's q7, nearest to the previous sample (see the module docs).
#[allow(clippy::too_many_arguments)]
fn dense_pass(
    poses: &[Isometry3<f64>],
    flanges: &[IsometryMatrix3<f64>],
    guide: &[f64],
    start: &Node,
    rate_hz: f64,
    tool: &Tool,
    limits: &JointLimits,
    config: &GlobalPathIkConfig,
) -> Result<PathIkSolution, KinematicsError> {
    let max_step = config.max_joint_velocity / rate_hz;
    let mut out = PathIkSolution {
        joints: Vec::with_capacity(poses.len()),
        dls_samples: Vec::new(),
        largest_step: 0.0,
        smallest_limit_margin: f64::INFINITY,
    };
    let mut q_prev = start.q;
    for (i, flange) in flanges.iter().enumerate() {
        // The first sample has no predecessor: any step from the chosen start is fine, since
        // the robot moves there slowly before the motion.
        let bound = if i == 0 { f64::INFINITY } else { max_step };
        let q = match nearest_near_guide(flange, guide[i], &q_prev, bound, limits, config) {
            Some(q) => q,
            None => {
                let target = flange * tool.flange_to_tcp();
                let sol = solve_dls_unchecked(&target, &q_prev, tool, limits, &config.dls)
                    .map_err(|e| KinematicsError::Unreachable {
                        index: i,
                        pose: poses[i],
                        detail: format!(
                            "no solution near the chosen q7 {:.4} rad, and the fallback failed: {e}",
                            guide[i]
                        ),
                    })?;
                let (joint, step) = largest_step(&sol.q, &q_prev);
                if step > bound {
                    return Err(KinematicsError::TooFast {
                        index: i,
                        time_s: i as f64 / rate_hz,
                        joint,
                        velocity: step * rate_hz,
                        max_velocity: config.max_joint_velocity,
                    });
                }
                out.dls_samples.push(i);
                sol.q
            }
        };
        if i > 0 {
            out.largest_step = out.largest_step.max(largest_step(&q, &q_prev).1);
        }
        out.smallest_limit_margin = out.smallest_limit_margin.min(limits.margin(&q));
        out.joints.push(q);
        q_prev = q;
    }
    Ok(out)
}

/// The valid solution nearest to `q_prev` at q7 = `guide`, or else in a small search around it,
/// within `bound` (rad, any joint).
fn nearest_near_guide(
    flange: &IsometryMatrix3<f64>,
    guide: f64,
    q_prev: &[f64; DOF],
    bound: f64,
    limits: &JointLimits,
    config: &GlobalPathIkConfig,
) -> Option<[f64; DOF]> {
    let within = |q: &[f64; DOF]| largest_step(q, q_prev).1 <= bound;
    if let Some(s) = solve_flange_unchecked(flange, guide, limits, q_prev).nearest(q_prev)
        && within(&s.q)
    {
        return Some(s.q);
    }
    let steps = config.refine_steps.max(1);
    let mut best: Option<([f64; DOF], f64)> = None;
    for k in 1..=steps {
        let offset = config.refine_window * k as f64 / steps as f64;
        for q7 in [guide - offset, guide + offset] {
            if let Some(s) = solve_flange_unchecked(flange, q7, limits, q_prev).nearest(q_prev)
                && within(&s.q)
            {
                let d = distance_squared(&s.q, q_prev);
                if best.is_none_or(|(_, bd)| d < bd) {
                    best = Some((s.q, d));
                }
            }
        }
        if best.is_some() {
            break;
        }
    }
    best.map(|(q, _)| q)
}

/// Σ_j φ(m_j), `φ(m) = ((band − m) / band)²` for a margin `m < band` to the nearer limit.
fn band_cost(limits: &JointLimits, q: &[f64; DOF], band: f64) -> f64 {
    (0..DOF)
        .map(|j| {
            let margin = (q[j] - limits.q_min[j]).min(limits.q_max[j] - q[j]);
            if margin < band {
                let x = ((band - margin) / band).min(1.0);
                x * x
            } else {
                0.0
            }
        })
        .sum()
}

/// `σ_min(J(q))` from the smallest eigenvalue of `J Jᵀ` (iterations capped).
fn smallest_singular_value(q: &[f64; DOF], tool: &Tool) -> f64 {
    let j = crate::jacobian::jacobian(q, tool);
    match nalgebra::SymmetricEigen::try_new(j * j.transpose(), f64::EPSILON, 1000) {
        Some(eig) => eig.eigenvalues.min().max(0.0).sqrt(),
        None => 0.0,
    }
}

fn distance_squared(a: &[f64; DOF], b: &[f64; DOF]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum()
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
    use crate::forward::tcp_pose;

    /// A fast sweep of the hand that forces q7 to travel: the hand turns about its own axis by
    /// more than the wrist's range would allow without the other joints' help.
    fn sweep(q0: &[f64; DOF], tool: &Tool, n: usize, turn: f64, dx: f64) -> Vec<Isometry3<f64>> {
        let start = tcp_pose(q0, tool);
        (0..n)
            .map(|k| {
                let s = k as f64 / (n - 1) as f64;
                let u = s * s * (3.0 - 2.0 * s);
                let mut p = start;
                p.translation.x += dx * u;
                p.translation.z += 0.15 * (std::f64::consts::PI * u).sin();
                p.rotation = nalgebra::UnitQuaternion::from_axis_angle(
                    &nalgebra::Vector3::z_axis(),
                    turn * u,
                ) * start.rotation;
                p
            })
            .collect()
    }

    fn check_follows(sol: &PathIkSolution, poses: &[Isometry3<f64>], tool: &Tool) {
        for (q, pose) in sol.joints.iter().zip(poses) {
            let t = tcp_pose(q, tool);
            assert!((t.translation.vector - pose.translation.vector).norm() < 1e-6);
            assert!(t.rotation.angle_to(&pose.rotation) < 1e-6);
        }
    }

    #[test]
    fn a_smooth_path_is_followed_within_the_speed_bound() {
        let tool = Tool::franka_hand();
        let q0 = [0.2, -0.4, 0.1, -2.1, 0.1, 1.8, 0.6];
        let poses = sweep(&q0, &tool, 241, 0.8, 0.25);
        let config = GlobalPathIkConfig::new(6.0, q0);
        let sol = solve_path_global(&poses, 120.0, &q0, &tool, &JointLimits::FER, &config)
            .expect("solvable");
        assert_eq!(sol.joints.len(), poses.len());
        assert!(
            sol.largest_step * 120.0 <= 6.0 + 1e-12,
            "{}",
            sol.largest_step
        );
        check_follows(&sol, &poses, &tool);
    }

    #[test]
    fn the_same_path_at_another_rate_needs_the_same_joint_speed() {
        // The bound is per second: exporting the path at 3x the rate must not make it fail.
        let tool = Tool::franka_hand();
        let q0 = [0.0, -0.3, 0.0, -2.2, 0.0, 2.0, 0.8];
        let config = GlobalPathIkConfig::new(8.0, q0);
        let slow = sweep(&q0, &tool, 121, 1.0, 0.15);
        let fast = sweep(&q0, &tool, 361, 1.0, 0.15);
        let a = solve_path_global(&slow, 120.0, &q0, &tool, &JointLimits::FER, &config).unwrap();
        let b = solve_path_global(&fast, 360.0, &q0, &tool, &JointLimits::FER, &config).unwrap();
        let va = a.largest_step * 120.0;
        let vb = b.largest_step * 360.0;
        assert!((va - vb).abs() < 0.25 * va.max(vb), "{va} vs {vb} rad/s");
    }

    #[test]
    fn a_long_turn_of_the_hand_starting_near_the_q7_limit_is_followed() {
        // The seed has q7 next to its upper limit while the hand turns by 2.4 rad: the start is
        // chosen for the whole path, not from the seed alone.
        let tool = Tool::franka_hand();
        let limits = JointLimits::FER;
        let q0 = [0.0, -0.3, 0.0, -2.2, 0.0, 2.0, 2.8];
        let poses = sweep(&q0, &tool, 241, 2.4, 0.1);
        let config = GlobalPathIkConfig::new(6.0, q0);
        let sol = solve_path_global(&poses, 120.0, &q0, &tool, &limits, &config).unwrap();
        check_follows(&sol, &poses, &tool);
        assert!(sol.largest_step * 120.0 <= 6.0 + 1e-12);
    }

    #[test]
    fn an_unreachable_sample_is_named() {
        let tool = Tool::franka_hand();
        let q0 = [0.0, -0.3, 0.0, -2.2, 0.0, 2.0, 0.8];
        let mut poses = sweep(&q0, &tool, 60, 0.2, 0.05);
        poses[37].translation.x = 2.0;
        let config = GlobalPathIkConfig::new(6.0, q0);
        let err =
            solve_path_global(&poses, 60.0, &q0, &tool, &JointLimits::FER, &config).unwrap_err();
        assert!(
            matches!(err, KinematicsError::Unreachable { index: 37, .. }),
            "{err}"
        );
        assert!(err.to_string().contains("path sample 37"), "{err}");
    }

    #[test]
    fn a_teleport_is_too_fast_with_its_sample_and_speed() {
        let tool = Tool::franka_hand();
        let q0 = [0.0, -0.3, 0.0, -2.2, 0.0, 2.0, 0.8];
        let mut poses = sweep(&q0, &tool, 60, 0.2, 0.05);
        let far = tcp_pose(&[1.2, 0.3, 0.2, -1.5, 0.3, 1.5, 0.2], &tool);
        for p in poses.iter_mut().skip(30) {
            *p = far;
        }
        let config = GlobalPathIkConfig::new(6.0, q0);
        let err =
            solve_path_global(&poses, 60.0, &q0, &tool, &JointLimits::FER, &config).unwrap_err();
        match err {
            KinematicsError::TooFast {
                index,
                velocity,
                max_velocity,
                ..
            } => {
                assert_eq!(index, 30);
                assert!(velocity > max_velocity);
            }
            other => panic!("{other}"),
        }
    }

    #[test]
    fn bad_parameters_are_rejected() {
        let tool = Tool::franka_hand();
        let q0 = [0.0, -0.3, 0.0, -2.2, 0.0, 2.0, 0.8];
        let poses = sweep(&q0, &tool, 10, 0.1, 0.01);
        let mut config = GlobalPathIkConfig::new(6.0, q0);
        config.q7_grid = 2;
        assert!(matches!(
            solve_path_global(&poses, 60.0, &q0, &tool, &JointLimits::FER, &config),
            Err(KinematicsError::InvalidParameter {
                what: "q7_grid",
                ..
            })
        ));
        let config = GlobalPathIkConfig::new(6.0, q0);
        assert!(matches!(
            solve_path_global(&poses, f64::NAN, &q0, &tool, &JointLimits::FER, &config),
            Err(KinematicsError::InvalidParameter {
                what: "rate_hz",
                ..
            })
        ));
        let mut bad = poses.clone();
        bad[4].translation.y = f64::INFINITY;
        assert!(matches!(
            solve_path_global(&bad, 60.0, &q0, &tool, &JointLimits::FER, &config),
            Err(KinematicsError::NonFinite { index: Some(4), .. })
        ));
        assert!(
            solve_path_global(&[], 60.0, &q0, &tool, &JointLimits::FER, &config)
                .unwrap()
                .joints
                .is_empty()
        );
    }
}
