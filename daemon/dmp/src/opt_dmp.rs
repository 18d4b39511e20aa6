//! Opt-DMP (Sidiropoulos, Papageorgiou & Doulgeri 2023) as BILBO used it: the GMP weights of each
//! joint re-optimised by a QP that stays close to the unconstrained reproduction while respecting
//! the limits, one QP per joint (the coupled problem is block-diagonal), joints in parallel,
//! solved with Clarabel.
//!
//! What makes it exact and fast (`docs/dmps.md`, "Opt-DMP"):
//! - **Whitening.** Clarabel stalls on the literal QP (Hessian eigenvalues span 1e-8..1e2). With
//!   the objective's regressor Po = U S Vᵀ and u = T z, T = V (S² + ε)^(−1/2), the Hessian becomes
//!   the identity and the problem solves in a few interior-point iterations to the same optimum.
//! - **Constraint generation.** Few rows are active at the optimum; start from the six endpoint
//!   equalities, add the worst sample of each run of violations, re-solve until none is left.
//!   A row found 5 % or more inside its limit after a round has a zero multiplier and is left
//!   out of the next QPs (once; it returns if violated), so the QPs stay small.
//! - **The equalities eliminated.** z = E⁺e + N y with N an orthonormal basis of the null space
//!   of the six endpoint rows: each QP has 74 unknowns, no equality rows, and still P = I. The
//!   interior-point cost is the factorisation of a KKT matrix whose constraint block is dense,
//!   growing with (unknowns) × (rows)², so both of these count.
//! - **The execution grid.** By default the constraints are the quantities the Franka controller
//!   computes — positions and backward-difference velocity, acceleration and jerk at every 1 ms
//!   sample, including the step in from rest and the stop — plus the FR3's position-dependent
//!   velocity curve, linearised at each violation (it bounds a convex set, so the cuts converge).
//!   The paper's formulation (analytic derivatives at M_c points) is available for comparison.
//! - **The end at rest.** The controller wants the motion to end at rest; on the 1 kHz grid the
//!   last sample's backward-difference velocity and acceleration are bounded by the verifier's
//!   rest band. Those two rows are part of the problem (added like any other violated row), so
//!   a plan ends inside the band by construction rather than by luck.
//!
//! **Recovery.** An interior-point solve can stop without an answer (MaxIterations, a numerical
//! failure, too little progress) on a problem that has one. Such a joint is solved again with
//! four times the iterations and iterative refinement on; if that fails too, or the problem is
//! infeasible, or constraint generation does not converge, τ is lengthened (a slower motion is
//! always easier) and all joints are solved again, up to `max_tau_factor`. Every recovery is a
//! warning in the plan, so `plan.json` says what it took.

use std::collections::HashSet;

use bilbo_config::{
    ConstraintGrid, ConstraintStrategy, JOINTS, JointLimits, OptConfig, OptObjective,
};
use bilbo_trajectory::{DT, JointDemo, JointTrajectory, Joints, RestTolerance};
use clarabel::solver::SolverStatus;
use nalgebra::{DMatrix, DVector};
use rayon::prelude::*;
use serde::Serialize;

use crate::error::DmpError;
use crate::gmp::{GmpBasis, linspace};
use crate::opt_qp::{self, Effort, QpAnswer};

/// Ridge of the objective (as the authors' code): keeps the Hessian positive definite.
const RIDGE: f64 = 1e-8;
/// Constraint rows aim this far inside each limit, so solver tolerance can never push a sample
/// over it.
const INNER: f64 = 1e-6;

/// The GMP fitted to a demonstration: the unconstrained reproduction and the basis to optimise.
///
/// Fit once with [`OptDmp::fit`], then [`OptDmp::plan`] against the planner's envelope; the plan
/// passes the controller's check on every 1 ms sample, where the demonstration itself may not:
///
/// ```
/// use bilbo_config::{RobotModel, scaled};
/// use bilbo_dmp::OptDmp;
/// use bilbo_trajectory::{JointDemo, Quantity, RestTolerance, verify};
///
/// // An FER's joint 1 swings 1 rad in 0.8 s (minimum jerk, 200 Hz). Its peak speed, 2.34 rad/s,
/// // is above the 2.13 rad/s of the 98 % envelope.
/// let n = 161;
/// let positions = (0..n)
///     .map(|k| {
///         let s = k as f64 / (n - 1) as f64;
///         let mut q = [0.0, 0.0, 0.0, -1.5, 0.0, 1.5, 0.0];
///         q[0] = s * s * s * (10.0 - 15.0 * s + 6.0 * s * s);
///         q
///     })
///     .collect();
/// let demo = JointDemo::new(200.0, positions)?;
/// let cfg = bilbo_config::defaults()?.planner.opt;
/// let robot = RobotModel::Fer.limits();
/// let envelope = scaled(&robot, 0.98);
/// let rest = RestTolerance::default();
///
/// let dmp = OptDmp::fit(&demo, &cfg)?;
/// // Reproduced as demonstrated, the swing is too fast for the envelope ...
/// let free = dmp.unconstrained(demo.duration(), None);
/// let too_fast = verify(&free.positions, &envelope, rest, None);
/// assert_eq!(too_fast.first_violation.map(|v| v.quantity), Some(Quantity::Velocity));
///
/// // ... the constrained plan reaches the same goal within it, and within the robot's limits.
/// let plan = dmp.plan(&envelope, rest, &cfg, None, None)?;
/// assert!(verify(&plan.trajectory.positions, &envelope, rest, None).passed());
/// assert!(verify(&plan.trajectory.positions, &robot, rest, None).passed());
/// let last = plan.trajectory.positions.last().expect("samples");
/// assert!((last[0] - dmp.goal[0]).abs() < 1e-6);
/// assert!(plan.tau >= demo.duration());
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Debug, Clone)]
pub struct OptDmp {
    /// The basis.
    pub basis: GmpBasis,
    /// Unconstrained weights per joint.
    pub weights: Vec<DVector<f64>>,
    /// The demonstration's duration (s).
    pub demo_duration: f64,
    /// The learned start Wφ(0).
    pub start: Joints,
    /// The learned goal Wφ(1).
    pub goal: Joints,
}

/// How one joint's QP went.
#[derive(Debug, Clone, Serialize)]
pub struct JointSolve {
    /// 1-based joint.
    pub joint: usize,
    /// Final solver status (`Solved` or `AlmostSolved`).
    pub status: String,
    /// Constraint-generation rounds (QP solves).
    pub rounds: usize,
    /// Inequality rows in the last QP.
    pub rows: usize,
    /// Interior-point iterations over all rounds.
    pub iterations: u32,
    /// Time spent inside Clarabel (s).
    pub solver_time: f64,
    /// Rounds whose QP the dual form did not settle and the primal form solved.
    pub primal_rounds: usize,
}

/// A constrained Opt-DMP trajectory.
#[derive(Debug, Clone)]
pub struct OptPlan {
    /// The trajectory on the 1 kHz grid.
    pub trajectory: JointTrajectory,
    /// Duration τ used (s): the demonstration's unless infeasibility lengthened it.
    pub tau: f64,
    /// Per-joint solver reports.
    pub joints: Vec<JointSolve>,
    /// Max |y − y_unconstrained| per joint at equal phase (rad).
    pub max_deviation: Joints,
    /// Non-fatal notes (AlmostSolved, τ lengthened).
    pub warnings: Vec<String>,
}

impl OptDmp {
    /// Fits the GMP basis (N kernels, width factor s_σ) to `demo` by least squares.
    pub fn fit(demo: &JointDemo, cfg: &OptConfig) -> Result<Self, DmpError> {
        let n = demo.positions.len();
        if n < cfg.kernels {
            return Err(DmpError::Demo(format!(
                "{n} samples cannot determine {} GMP weights; lower planner.opt.kernels",
                cfg.kernels
            )));
        }
        let basis = GmpBasis::new(cfg.kernels, cfg.width);
        let xs = linspace(n);
        let ys: Vec<DVector<f64>> = (0..JOINTS)
            .map(|j| DVector::from_iterator(n, demo.positions.iter().map(|r| r[j])))
            .collect();
        let weights = basis
            .fit(&xs, &ys)
            .ok_or_else(|| DmpError::Demo("the least-squares fit is singular".into()))?;
        if weights.iter().any(|w| w.iter().any(|v| !v.is_finite())) {
            return Err(DmpError::Demo("the least-squares fit is not finite".into()));
        }
        let phi0 = DVector::from_vec(basis.phi(0.0));
        let phi1 = DVector::from_vec(basis.phi(1.0));
        let start = std::array::from_fn(|j| phi0.dot(&weights[j]));
        let goal = std::array::from_fn(|j| phi1.dot(&weights[j]));
        Ok(OptDmp {
            basis,
            weights,
            demo_duration: demo.duration(),
            start,
            goal,
        })
    }

    /// The unconstrained reproduction at duration `tau`, shifted to start at `start`
    /// (default: the learned start).
    pub fn unconstrained(&self, tau: f64, start: Option<&Joints>) -> JointTrajectory {
        let offset = self.offset(start);
        let n = samples(tau);
        let mut t = JointTrajectory {
            positions: vec![[0.0; JOINTS]; n],
            velocities: vec![[0.0; JOINTS]; n],
            accelerations: vec![[0.0; JOINTS]; n],
        };
        for k in 0..n {
            let r = self.basis.row(phase(k, n));
            for j in 0..JOINTS {
                let w = &self.weights[j];
                let dot = |v: &[f64]| v.iter().zip(w.iter()).map(|(a, b)| a * b).sum::<f64>();
                t.positions[k][j] = dot(&r.phi) + offset[j];
                t.velocities[k][j] = dot(&r.d1) / tau;
                t.accelerations[k][j] = dot(&r.d2) / (tau * tau);
            }
        }
        t
    }

    fn offset(&self, start: Option<&Joints>) -> Joints {
        match start {
            Some(s) => std::array::from_fn(|j| s[j] - self.start[j]),
            None => [0.0; JOINTS],
        }
    }

    /// Solves the constrained problem against `limits` (the planner envelope) for duration
    /// `tau` (default: the demonstration's), ending inside `rest`, recovering from solver
    /// failures and lengthening τ when the QP is infeasible (see the module docs).
    ///
    /// # Errors
    /// [`DmpError::Infeasible`] when no τ up to `max_tau_factor` times the nominal one gives a
    /// solution, naming the joint and the last failure.
    pub fn plan(
        &self,
        limits: &JointLimits,
        rest: RestTolerance,
        cfg: &OptConfig,
        tau: Option<f64>,
        start: Option<&Joints>,
    ) -> Result<OptPlan, DmpError> {
        let mut plans = plan_together(&[(self, limits)], rest, cfg, tau, start)?;
        Ok(plans.remove(0))
    }
}

/// Plans several primitives (the arms of a bimanual motion) on one timeline: every joint of
/// every arm is solved in one parallel pass at one τ, and a failure of any lengthens τ for all,
/// so the arms stay synchronised without re-solving one of them. Primitives that share the
/// basis (the same kernels and width) share the per-τ matrices. `start` (the commanded
/// position to start from) applies to every arm; the planner passes it for one arm only.
///
/// # Errors
/// As [`OptDmp::plan`].
pub fn plan_together(
    arms: &[(&OptDmp, &JointLimits)],
    rest: RestTolerance,
    cfg: &OptConfig,
    tau: Option<f64>,
    start: Option<&Joints>,
) -> Result<Vec<OptPlan>, DmpError> {
    let Some((first, _)) = arms.first() else {
        return Ok(Vec::new());
    };
    let nominal = tau.unwrap_or_else(|| {
        arms.iter()
            .map(|(d, _)| d.demo_duration)
            .fold(first.demo_duration, f64::max)
    });
    let max_tau = nominal * cfg.max_tau_factor;
    let offsets: Vec<Joints> = arms.iter().map(|(d, _)| d.offset(start)).collect();
    let mut tau = nominal;
    let mut warnings = Vec::new();
    loop {
        let shared = Problem::new(&first.basis, tau, cfg, rest);
        let own: Vec<Option<Problem>> = arms
            .iter()
            .map(|(d, _)| (d.basis != first.basis).then(|| Problem::new(&d.basis, tau, cfg, rest)))
            .collect();
        let problem = |a: usize| own[a].as_ref().unwrap_or(&shared);
        // The first joint that fails at this τ decides it: every joint is solved again at the
        // longer τ, so the others' answers at this one are not needed, and collecting into a
        // `Result` stops the pass from starting more joints (those running finish).
        let results: Result<Vec<Solved>, DmpError> = (0..arms.len() * JOINTS)
            .into_par_iter()
            .map(|k| {
                let (a, j) = (k / JOINTS, k % JOINTS);
                let (dmp, limits) = arms[a];
                problem(a).solve_joint_recovering(j, &dmp.weights[j], offsets[a][j], limits, cfg)
            })
            .collect();
        let results = match results {
            Ok(results) => results,
            Err(
                e @ (DmpError::Infeasible { joint, .. }
                | DmpError::Solver { joint, .. }
                | DmpError::NoConvergence { joint, .. }),
            ) => {
                let reason = e.to_string();
                let next = tau * cfg.tau_growth;
                if next > max_tau + 1e-9 {
                    return Err(DmpError::Infeasible { joint, tau, reason });
                }
                warnings.push(format!(
                    "recovered: {reason} at tau = {tau:.3} s; lengthened tau to {next:.3} s"
                ));
                tau = next;
                continue;
            }
            Err(e) => return Err(e),
        };
        let mut plans = Vec::with_capacity(arms.len());
        let mut results = results.into_iter();
        for (a, (dmp, _)) in arms.iter().enumerate() {
            let mut solved = Vec::with_capacity(JOINTS);
            let mut arm_warnings = warnings.clone();
            for r in results.by_ref().take(JOINTS) {
                if let Some(note) = r.recovery {
                    arm_warnings.push(note);
                }
                solved.push((r.weights, r.report));
            }
            plans.push(problem(a).assemble(solved, &dmp.weights, offsets[a], start, arm_warnings));
        }
        return Ok(plans);
    }
}

/// Number of 1 kHz samples of a motion of duration `tau`.
fn samples(tau: f64) -> usize {
    (tau / DT).round() as usize + 1
}

/// Phase of sample k of n (exactly 1 at the last).
fn phase(k: usize, n: usize) -> f64 {
    if k + 1 == n {
        1.0
    } else {
        k as f64 / (n - 1) as f64
    }
}

/// What a constraint row bounds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
enum Kind {
    Position,
    Velocity,
    Acceleration,
    Jerk,
}

/// The per-τ matrices shared by all joints, in whitened coordinates z (u = T z).
struct Problem {
    tau: f64,
    /// T.
    whiten: DMatrix<f64>,
    /// (Po T)ᵀ: maps objective targets to −q_z.
    objective_t: DMatrix<f64>,
    /// Po (unwhitened), to evaluate the targets of each joint.
    objective: DMatrix<f64>,
    /// The endpoint equalities E z = e (6 × N, in z), eliminated: z = E⁺ e + N y with N an
    /// orthonormal basis of E's null space, so each QP has N − 6 unknowns, no equality rows and
    /// still the identity Hessian.
    eliminated: Eliminated,
    /// Candidate rows: positions at every sample (execution) or analytic rows at M_c points.
    grid: Grid,
    /// Unwhitened positions on the execution grid (for the deviation report and output).
    exec_phi: DMatrix<f64>,
    exec_d1: DMatrix<f64>,
    exec_d2: DMatrix<f64>,
    /// The last sample's backward-difference velocity and acceleration rows in z, and the
    /// rest band they must stay in.
    rest_rows: [Vec<f64>; 2],
    rest: RestTolerance,
}

/// Which sample and side a row bounds.
type Key = (Kind, usize, bool);

/// The inequality rows of a QP, `g·z ≤ h` scaled so the bound is O(1), with what each bounds.
#[derive(Default)]
struct Rows {
    list: Vec<(Vec<f64>, f64)>,
    keys: Vec<Key>,
}

impl Rows {
    fn push(&mut self, key: Key, row: (Vec<f64>, f64)) {
        self.list.push(row);
        self.keys.push(key);
    }

    fn len(&self) -> usize {
        self.list.len()
    }

    /// Removes the rows with a slack above `slack` at `z` (inactive: zero multiplier) that have
    /// not been removed before; they may come back when violated.
    fn drop_slack(
        &mut self,
        z: &DVector<f64>,
        slack: f64,
        seen: &mut HashSet<Key>,
        dropped: &mut HashSet<Key>,
    ) {
        let mut k = 0;
        while k < self.list.len() {
            let (g, h) = &self.list[k];
            let value: f64 = g.iter().zip(z.iter()).map(|(a, b)| a * b).sum();
            let key = self.keys[k];
            if h - value > slack && !dropped.contains(&key) {
                dropped.insert(key);
                seen.remove(&key);
                self.list.swap_remove(k);
                self.keys.swap_remove(k);
            } else {
                k += 1;
            }
        }
    }
}

/// The endpoint equalities E z = e eliminated: every solution is z = `particular` e + `null` y.
struct Eliminated {
    /// E⁺ (N × 6), the minimum-norm solution of E z = e; orthogonal to the null space, so the
    /// objective in y keeps the identity Hessian.
    particular: DMatrix<f64>,
    /// An orthonormal basis of the null space of E (N × (N − rank E)).
    null: DMatrix<f64>,
}

impl Eliminated {
    fn new(e: &DMatrix<f64>) -> Self {
        let n = e.ncols();
        let svd = e.clone().svd(true, true);
        let s = &svd.singular_values;
        let tol = s.iter().copied().fold(0.0, f64::max) * 1e-12 * n as f64;
        let (Some(u), Some(v_t)) = (svd.u.as_ref(), svd.v_t.as_ref()) else {
            // nalgebra returns both when asked; without them keep z free of the equalities.
            return Eliminated {
                particular: DMatrix::zeros(n, e.nrows()),
                null: DMatrix::identity(n, n),
            };
        };
        let mut particular = DMatrix::zeros(n, e.nrows());
        let mut range = Vec::new();
        for (k, &sk) in s.iter().enumerate() {
            if sk > tol {
                let v = v_t.row(k).transpose();
                particular += (v / sk) * u.column(k).transpose();
                range.push(k);
            }
        }
        // I − V Vᵀ projects onto the null space; its eigenvectors of eigenvalue 1 span it.
        let mut projector = DMatrix::identity(n, n);
        for &k in &range {
            let v = v_t.row(k).transpose();
            projector -= &v * v.transpose();
        }
        let eig = projector.symmetric_eigen();
        let keep: Vec<usize> = (0..n).filter(|&c| eig.eigenvalues[c] > 0.5).collect();
        let null = DMatrix::from_fn(n, keep.len(), |r, c| eig.eigenvectors[(r, keep[c])]);
        Eliminated { particular, null }
    }
}

/// One joint's solution, with the note of a recovery it took.
struct Solved {
    weights: DVector<f64>,
    report: JointSolve,
    recovery: Option<String>,
}

/// The tolerance of the constraint-generation rounds that only locate violations: they need
/// the solution's shape, not its last digits. The round that ends the loop is solved again at
/// [`FINAL_TOLERANCE`] and checked again.
const SEARCH_TOLERANCE: f64 = 1e-5;
/// A row whose slack exceeds this (in units of its limit: 5 % below it) has a zero multiplier,
/// and is left out of the next QPs; a row is left out once at most, and comes back when violated.
/// The QP's cost grows with the square of its rows, and most rows added early are inactive at
/// the optimum.
const DROP_SLACK: f64 = 0.05;
/// The tolerance of the solution that is returned (Clarabel's default).
const FINAL_TOLERANCE: f64 = 1e-8;

enum Grid {
    /// Positions of every 1 kHz sample in z (rows), differenced on demand.
    Execution { positions: DMatrix<f64> },
    /// Analytic position and derivatives at M_c phases in z (time derivatives).
    Points { rows: [DMatrix<f64>; 4] },
}

impl Problem {
    fn new(basis: &GmpBasis, tau: f64, cfg: &OptConfig, rest: RestTolerance) -> Self {
        let n = basis.len();
        let xo = linspace(cfg.objective_points);
        let (wp, wv) = match cfg.objective {
            OptObjective::Position => (1.0, 0.0),
            OptObjective::Velocity => (0.0, 1.0),
            OptObjective::Blend => (cfg.blend, 1.0 - cfg.blend),
        };
        let mut blocks = Vec::new();
        if wp > 0.0 {
            blocks.push((wp.sqrt(), 0usize));
        }
        if wv > 0.0 {
            blocks.push((wv.sqrt() / tau, 1usize));
        }
        let m_o = xo.len();
        let mut po = DMatrix::zeros(m_o * blocks.len(), n);
        for (b, (scale, deriv)) in blocks.iter().enumerate() {
            for (k, &x) in xo.iter().enumerate() {
                let r = basis.row(x);
                let src = if *deriv == 0 { &r.phi } else { &r.d1 };
                for i in 0..n {
                    po[(b * m_o + k, i)] = scale * src[i];
                }
            }
        }
        let svd = po.clone().svd(true, true);
        let (u, v_t) = match (svd.u, svd.v_t) {
            (Some(u), Some(v_t)) => (u, v_t),
            // nalgebra returns both when asked; keep a defined fallback anyway.
            _ => (DMatrix::identity(po.nrows(), n), DMatrix::identity(n, n)),
        };
        let s = svd.singular_values;
        let mut whiten = v_t.transpose();
        let mut objective_t = u.transpose();
        for c in 0..s.len() {
            let d = (s[c] * s[c] + RIDGE).sqrt();
            whiten.column_mut(c).scale_mut(1.0 / d);
            objective_t.row_mut(c).scale_mut(s[c] / d);
        }

        let r0 = basis.row(0.0);
        let r1 = basis.row(1.0);
        let eq_rows: [&Vec<f64>; 6] = [&r0.phi, &r1.phi, &r0.d1, &r1.d1, &r0.d2, &r1.d2];
        let mut eq = DMatrix::zeros(6, n);
        for (r, src) in eq_rows.iter().enumerate() {
            for i in 0..n {
                eq[(r, i)] = src[i];
            }
        }
        let eliminated = Eliminated::new(&(eq * &whiten));

        let ns = samples(tau);
        let mut exec_phi = DMatrix::zeros(ns, n);
        let mut exec_d1 = DMatrix::zeros(ns, n);
        let mut exec_d2 = DMatrix::zeros(ns, n);
        for k in 0..ns {
            let r = basis.row(phase(k, ns));
            for i in 0..n {
                exec_phi[(k, i)] = r.phi[i];
                exec_d1[(k, i)] = r.d1[i];
                exec_d2[(k, i)] = r.d2[i];
            }
        }
        let rest_rows = {
            let tail = exec_phi.rows(ns.saturating_sub(3), ns.min(3)).into_owned() * &whiten;
            [Kind::Velocity, Kind::Acceleration]
                .map(|kind| difference_row(&tail, kind, tail.nrows() - 1))
        };
        let grid = match cfg.constraint_grid {
            ConstraintGrid::Execution => Grid::Execution {
                positions: &exec_phi * &whiten,
            },
            ConstraintGrid::Points => {
                let xc = linspace(cfg.constraint_points);
                let mut rows: [DMatrix<f64>; 4] =
                    std::array::from_fn(|_| DMatrix::zeros(xc.len(), n));
                for (k, &x) in xc.iter().enumerate() {
                    let r = basis.row(x);
                    for i in 0..n {
                        rows[0][(k, i)] = r.phi[i];
                        rows[1][(k, i)] = r.d1[i] / tau;
                        rows[2][(k, i)] = r.d2[i] / (tau * tau);
                        rows[3][(k, i)] = r.d3[i] / (tau * tau * tau);
                    }
                }
                Grid::Points {
                    rows: rows.map(|m| m * &whiten),
                }
            }
        };
        Problem {
            tau,
            whiten,
            objective_t,
            objective: po,
            eliminated,
            grid,
            exec_phi,
            exec_d1,
            exec_d2,
            rest_rows,
            rest,
        }
    }

    /// [`Self::solve_joint`], and on a solver failure once more with more effort.
    fn solve_joint_recovering(
        &self,
        j: usize,
        w0: &DVector<f64>,
        offset: f64,
        limits: &JointLimits,
        cfg: &OptConfig,
    ) -> Result<Solved, DmpError> {
        let normal = Effort {
            max_iter: cfg.max_iter,
            refinement: false,
            tolerance: FINAL_TOLERANCE,
        };
        match self.solve_joint(j, w0, offset, limits, cfg, normal) {
            Err(first @ DmpError::Solver { .. }) => {
                let careful = Effort {
                    max_iter: cfg.max_iter.saturating_mul(4),
                    refinement: true,
                    tolerance: FINAL_TOLERANCE,
                };
                let (weights, report) = self.solve_joint(j, w0, offset, limits, cfg, careful)?;
                Ok(Solved {
                    weights,
                    report,
                    recovery: Some(format!(
                        "recovered: {first} at tau = {:.3} s; solved again with {} iterations and iterative refinement",
                        self.tau, careful.max_iter
                    )),
                })
            }
            other => other.map(|(weights, report)| Solved {
                weights,
                report,
                recovery: None,
            }),
        }
    }

    /// Solves joint `j` (0-based) by constraint generation (or all rows at once).
    fn solve_joint(
        &self,
        j: usize,
        w0: &DVector<f64>,
        offset: f64,
        limits: &JointLimits,
        cfg: &OptConfig,
        effort: Effort,
    ) -> Result<(DVector<f64>, JointSolve), DmpError> {
        let targets = &self.objective * w0;
        let q: Vec<f64> = (-(&self.objective_t * targets)).iter().copied().collect();
        let phi0 = DVector::from_vec(self.exec_phi.row(0).iter().copied().collect());
        let start = phi0.dot(w0);
        let last = self.exec_phi.nrows() - 1;
        let goal = self.exec_phi.row(last).transpose().dot(w0);
        let eq_b = [start, goal, 0.0, 0.0, 0.0, 0.0];

        let mut rows = Rows::default();
        let mut seen: HashSet<(Kind, usize, bool)> = HashSet::new();
        if cfg.strategy == ConstraintStrategy::Dense {
            self.all_rows(j, offset, limits, cfg, &mut rows);
        }
        let mut report = JointSolve {
            joint: j + 1,
            status: String::new(),
            rounds: 0,
            rows: 0,
            iterations: 0,
            solver_time: 0.0,
            primal_rounds: 0,
        };
        // Rounds that locate violations run at a looser tolerance; the last one is repeated
        // at the final tolerance and checked again.
        let mut searching = true;
        let mut dropped: HashSet<Key> = HashSet::new();
        loop {
            report.rounds += 1;
            let round = Effort {
                tolerance: if searching {
                    effort.tolerance.max(SEARCH_TOLERANCE)
                } else {
                    effort.tolerance
                },
                ..effort
            };
            let (z, answer) = self.solve_qp(&q, &eq_b, &rows.list, round)?;
            let status = answer.status;
            report.iterations += answer.iterations;
            report.solver_time += answer.time;
            report.primal_rounds += usize::from(answer.primal_fallback);
            match status {
                SolverStatus::Solved | SolverStatus::AlmostSolved => {}
                SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => {
                    return Err(DmpError::Infeasible {
                        joint: j + 1,
                        tau: self.tau,
                        reason: format!("{status:?} with {} rows", rows.len()),
                    });
                }
                other => {
                    return Err(DmpError::Solver {
                        joint: j + 1,
                        status: format!("{other:?}"),
                        iterations: report.iterations,
                    });
                }
            }
            report.status = format!("{status:?}");
            if cfg.strategy == ConstraintStrategy::Lazy {
                rows.drop_slack(&z, DROP_SLACK, &mut seen, &mut dropped);
            }
            let before = rows.len();
            let violated = self.add_violations(j, &z, offset, limits, cfg, &mut rows, &mut seen)
                | self.add_rest_violations(&z, &mut rows, &mut seen);
            report.rows = rows.len();
            if !violated {
                if searching {
                    searching = false;
                    continue;
                }
                return Ok((&self.whiten * z, report));
            }
            if rows.len() == before || report.rounds >= cfg.max_rounds {
                return Err(DmpError::NoConvergence {
                    joint: j + 1,
                    rounds: report.rounds,
                });
            }
        }
    }

    /// min ½|z|² + qᵀz  s.t.  E z = e,  G z ≤ h, solved in the null space of E (see
    /// [`Eliminated`]): min ½|y|² + (Nᵀq)ᵀy  s.t.  (G N) y ≤ h − G z_p ([`opt_qp`]).
    fn solve_qp(
        &self,
        q: &[f64],
        eq_b: &[f64; 6],
        rows: &[(Vec<f64>, f64)],
        effort: Effort,
    ) -> Result<(DVector<f64>, QpAnswer), DmpError> {
        let el = &self.eliminated;
        let z_p = &el.particular * DVector::from_column_slice(eq_b);
        let c = el.null.tr_mul(&DVector::from_column_slice(q));
        let g = DMatrix::from_fn(rows.len(), el.null.nrows(), |r, col| rows[r].0[col]);
        let gz = &g * &z_p;
        let b: Vec<f64> = rows
            .iter()
            .zip(gz.iter())
            .map(|((_, h), v)| h - v)
            .collect();
        let answer = opt_qp::solve_round(&(&g * &el.null), &c, &b, effort)?;
        Ok((z_p + &el.null * &answer.y, answer))
    }

    /// Every candidate row (the dense strategy).
    fn all_rows(
        &self,
        j: usize,
        offset: f64,
        limits: &JointLimits,
        cfg: &OptConfig,
        rows: &mut Rows,
    ) {
        let bounds = Bounds::of(j, limits);
        let kinds = kinds(cfg);
        match &self.grid {
            Grid::Points { rows: m } => {
                for kind in kinds {
                    let mat = &m[kind as usize];
                    for k in 0..mat.nrows() {
                        let r: Vec<f64> = mat.row(k).iter().copied().collect();
                        for upper in [true, false] {
                            rows.push((kind, k, upper), bounds.row(kind, &r, upper, offset));
                        }
                    }
                }
            }
            Grid::Execution { positions } => {
                let n = positions.nrows();
                for kind in kinds {
                    for p in first_sample(kind)..n + padding(kind) {
                        let r = difference_row(positions, kind, p);
                        for upper in [true, false] {
                            rows.push((kind, p, upper), bounds.row(kind, &r, upper, offset));
                        }
                    }
                }
            }
        }
    }

    /// Evaluates z on the grid, adds one row for the worst sample of each run of violations;
    /// returns whether anything was violated.
    #[allow(clippy::too_many_arguments)]
    fn add_violations(
        &self,
        j: usize,
        z: &DVector<f64>,
        offset: f64,
        limits: &JointLimits,
        cfg: &OptConfig,
        rows: &mut Rows,
        seen: &mut HashSet<(Kind, usize, bool)>,
    ) -> bool {
        let bounds = Bounds::of(j, limits);
        let mut violated = false;
        match &self.grid {
            Grid::Points { rows: m } => {
                for kind in kinds(cfg) {
                    let mat = &m[kind as usize];
                    let values = mat * z;
                    let shift = if kind == Kind::Position { offset } else { 0.0 };
                    for upper in [true, false] {
                        let excess = |k: usize| bounds.excess(kind, values[k] + shift, upper);
                        for k in worst_of_runs(mat.nrows(), excess) {
                            violated = true;
                            if seen.insert((kind, k, upper)) {
                                let r: Vec<f64> = mat.row(k).iter().copied().collect();
                                rows.push((kind, k, upper), bounds.row(kind, &r, upper, offset));
                            }
                        }
                    }
                }
            }
            Grid::Execution { positions } => {
                // The positions padded with three clamped samples either side (at rest before
                // the start and after the stop), so every backward difference is a plain window.
                let y = mul_vec(positions, z);
                let n = y.len();
                let mut padded = Vec::with_capacity(n + 6);
                padded.extend([y[0] + offset; 3]);
                padded.extend(y.iter().map(|v| v + offset));
                padded.extend([y[n - 1] + offset; 3]);
                let at = |p: isize| padded[(p + 3).clamp(0, n as isize + 5) as usize];
                let total = n + 3;
                let series = |kind: Kind| -> Vec<f64> {
                    let w = &padded[..];
                    match kind {
                        Kind::Position => w[3..3 + total].to_vec(),
                        Kind::Velocity => (0..total).map(|p| (w[p + 3] - w[p + 2]) / DT).collect(),
                        Kind::Acceleration => (0..total)
                            .map(|p| (w[p + 3] - 2.0 * w[p + 2] + w[p + 1]) / (DT * DT))
                            .collect(),
                        Kind::Jerk => (0..total)
                            .map(|p| {
                                (w[p + 3] - 3.0 * w[p + 2] + 3.0 * w[p + 1] - w[p]) / (DT * DT * DT)
                            })
                            .collect(),
                    }
                };
                for kind in kinds(cfg) {
                    let values = series(kind);
                    let len = if kind == Kind::Position { n } else { total };
                    for upper in [true, false] {
                        let excess = |p: usize| {
                            if kind == Kind::Velocity {
                                bounds.velocity_excess(
                                    limits,
                                    j,
                                    values[p],
                                    at(p as isize),
                                    at(p as isize - 1),
                                    upper,
                                )
                            } else {
                                bounds.excess(kind, values[p], upper)
                            }
                        };
                        for p in worst_of_runs(len, excess) {
                            violated = true;
                            // A curve cut is re-linearised while it is violated; any other row
                            // is added once.
                            if !seen.insert((kind, p, upper)) && kind != Kind::Velocity {
                                continue;
                            }
                            let r = difference_row(positions, kind, p);
                            if kind == Kind::Velocity && limits.velocity_curve.is_some() {
                                let row = bounds.curve_row(
                                    limits,
                                    j,
                                    &r,
                                    positions,
                                    p,
                                    at(p as isize),
                                    at(p as isize - 1),
                                    upper,
                                    offset,
                                );
                                rows.push((kind, p, upper), row);
                            } else {
                                rows.push((kind, p, upper), bounds.row(kind, &r, upper, offset));
                            }
                        }
                    }
                }
            }
        }
        violated
    }

    /// Adds the rest-band rows of the last sample where `z` leaves the band; returns whether
    /// it did.
    fn add_rest_violations(
        &self,
        z: &DVector<f64>,
        rows: &mut Rows,
        seen: &mut HashSet<(Kind, usize, bool)>,
    ) -> bool {
        let mut violated = false;
        let bands = [self.rest.velocity, self.rest.acceleration];
        for (k, (row, band)) in self.rest_rows.iter().zip(bands).enumerate() {
            let value: f64 = row.iter().zip(z.iter()).map(|(a, b)| a * b).sum();
            for upper in [true, false] {
                let excess = if upper { value - band } else { -band - value };
                if excess <= 0.0 {
                    continue;
                }
                violated = true;
                // Rest rows are keyed past the end of the grid so they never clash with the
                // limit rows of the same sample.
                if seen.insert((Kind::Position, usize::MAX - k, upper)) {
                    let sign = if upper { 1.0 } else { -1.0 };
                    let scale = 1.0 / band;
                    rows.push(
                        (Kind::Position, usize::MAX - k, upper),
                        (row.iter().map(|v| sign * v * scale).collect(), 1.0 - INNER),
                    );
                }
            }
        }
        violated
    }

    fn assemble(
        &self,
        solved: Vec<(DVector<f64>, JointSolve)>,
        w0: &[DVector<f64>],
        offset: Joints,
        start: Option<&Joints>,
        mut warnings: Vec<String>,
    ) -> OptPlan {
        let n = self.exec_phi.nrows();
        let tau = self.tau;
        let mut t = JointTrajectory {
            positions: vec![[0.0; JOINTS]; n],
            velocities: vec![[0.0; JOINTS]; n],
            accelerations: vec![[0.0; JOINTS]; n],
        };
        let mut max_deviation = [0.0; JOINTS];
        let mut joints = Vec::with_capacity(JOINTS);
        for (j, (u, report)) in solved.into_iter().enumerate() {
            let y = mul_vec(&self.exec_phi, &u);
            let yd = mul_vec(&self.exec_d1, &u);
            let ydd = mul_vec(&self.exec_d2, &u);
            let y_uc = mul_vec(&self.exec_phi, &w0[j]);
            for k in 0..n {
                t.positions[k][j] = y[k] + offset[j];
                t.velocities[k][j] = yd[k] / tau;
                t.accelerations[k][j] = ydd[k] / (tau * tau);
                max_deviation[j] = f64::max(max_deviation[j], (y[k] - y_uc[k]).abs());
            }
            if report.status != "Solved" {
                warnings.push(format!("joint {}: solver status {}", j + 1, report.status));
            }
            joints.push(report);
        }
        // The endpoint equalities hold to solver tolerance (~1e-10 rad); the first sample must
        // be the commanded start exactly, or the controller rejects the start pose.
        if let (Some(s), Some(first)) = (start, t.positions.first_mut()) {
            *first = *s;
        }
        OptPlan {
            trajectory: t,
            tau,
            joints,
            max_deviation,
            warnings,
        }
    }
}

fn kinds(cfg: &OptConfig) -> Vec<Kind> {
    let mut k = vec![Kind::Position, Kind::Velocity, Kind::Acceleration];
    if cfg.jerk {
        k.push(Kind::Jerk);
    }
    k
}

/// First padded sample at which a backward difference of this order can be non-zero.
fn first_sample(kind: Kind) -> usize {
    match kind {
        Kind::Position => 0,
        _ => 1,
    }
}

/// How many samples past the end the difference still sees motion (the stop).
fn padding(kind: Kind) -> usize {
    match kind {
        Kind::Position => 0,
        Kind::Velocity => 1,
        Kind::Acceleration => 2,
        Kind::Jerk => 3,
    }
}

/// The z-row of the backward difference of `kind` at padded sample p (positions clamp to the
/// first/last sample outside the motion).
fn difference_row(positions: &DMatrix<f64>, kind: Kind, p: usize) -> Vec<f64> {
    let n = positions.nrows();
    let cols = positions.ncols();
    let coeffs: &[f64] = match kind {
        Kind::Position => &[1.0],
        Kind::Velocity => &[1.0, -1.0],
        Kind::Acceleration => &[1.0, -2.0, 1.0],
        Kind::Jerk => &[1.0, -3.0, 3.0, -1.0],
    };
    let scale = DT.powi(coeffs.len() as i32 - 1);
    let mut out = vec![0.0; cols];
    for (back, c) in coeffs.iter().enumerate() {
        let idx = (p as isize - back as isize).clamp(0, n as isize - 1) as usize;
        for (o, v) in out.iter_mut().zip(positions.row(idx).iter()) {
            *o += c * v / scale;
        }
    }
    out
}

/// `m z` as a plain vector: column by column, which the compiler vectorises (the generic
/// product does not, and this is evaluated on every 1 kHz sample in every round).
fn mul_vec(m: &DMatrix<f64>, z: &DVector<f64>) -> Vec<f64> {
    let rows = m.nrows();
    let mut out = vec![0.0; rows];
    if rows == 0 {
        return out;
    }
    // DMatrix is column-major and contiguous.
    for (col, &zc) in m.as_slice().chunks_exact(rows).zip(z.iter()) {
        for (o, &v) in out.iter_mut().zip(col) {
            *o += zc * v;
        }
    }
    out
}

/// Indices of the worst sample in each maximal run of samples with positive excess.
fn worst_of_runs(len: usize, excess: impl Fn(usize) -> f64) -> Vec<usize> {
    let mut out = Vec::new();
    let mut best: Option<(usize, f64)> = None;
    for k in 0..len {
        let e = excess(k);
        if e > 0.0 {
            if best.is_none_or(|(_, b)| e > b) {
                best = Some((k, e));
            }
        } else if let Some((i, _)) = best.take() {
            out.push(i);
        }
    }
    if let Some((i, _)) = best {
        out.push(i);
    }
    out
}

/// One joint's bounds.
struct Bounds {
    q_min: f64,
    q_max: f64,
    v: f64,
    a: f64,
    jerk: f64,
}

impl Bounds {
    fn of(j: usize, l: &JointLimits) -> Self {
        Bounds {
            q_min: l.q_min[j],
            q_max: l.q_max[j],
            v: l.dq_max[j],
            a: l.ddq_max[j],
            jerk: l.dddq_max[j],
        }
    }

    fn magnitude(&self, kind: Kind) -> f64 {
        match kind {
            Kind::Position => 0.5 * (self.q_max - self.q_min),
            Kind::Velocity => self.v,
            Kind::Acceleration => self.a,
            Kind::Jerk => self.jerk,
        }
    }

    /// Relative excess of a box-bounded value (positive = violated).
    fn excess(&self, kind: Kind, value: f64, upper: bool) -> f64 {
        let bound = match (kind, upper) {
            (Kind::Position, true) => self.q_max,
            (Kind::Position, false) => self.q_min,
            (_, true) => self.magnitude(kind),
            (_, false) => -self.magnitude(kind),
        };
        let e = if upper { value - bound } else { bound - value };
        e / self.magnitude(kind)
    }

    /// Excess of a backward-difference velocity against the box and, for the FR3, the curve at
    /// both positions it spans (as the verifier checks it).
    fn velocity_excess(
        &self,
        limits: &JointLimits,
        j: usize,
        v: f64,
        q: f64,
        q_prev: f64,
        upper: bool,
    ) -> f64 {
        // The upper limit is never negative and the lower never positive.
        if (upper && v <= 0.0) || (!upper && v >= 0.0) {
            return -1.0;
        }
        let e = if upper {
            v - limits
                .velocity_upper(j, q)
                .min(limits.velocity_upper(j, q_prev))
        } else {
            limits
                .velocity_lower(j, q)
                .max(limits.velocity_lower(j, q_prev))
                - v
        };
        e / self.v
    }

    /// The scaled row `±r·z ≤ bound` (tightened by INNER), with the position offset folded in.
    fn row(&self, kind: Kind, r: &[f64], upper: bool, offset: f64) -> (Vec<f64>, f64) {
        let scale = 1.0 / self.magnitude(kind);
        let (sign, bound) = match (kind, upper) {
            (Kind::Position, true) => (1.0, self.q_max - offset - INNER * self.magnitude(kind)),
            (Kind::Position, false) => {
                (-1.0, -(self.q_min - offset) - INNER * self.magnitude(kind))
            }
            (_, _) => (
                if upper { 1.0 } else { -1.0 },
                self.magnitude(kind) * (1.0 - INNER),
            ),
        };
        (r.iter().map(|v| sign * v * scale).collect(), bound * scale)
    }

    /// A cut for the FR3 velocity curve at padded sample p: the curve linearised at the position
    /// (of the two the difference spans) where it is strictest, or the box where the box binds.
    #[allow(clippy::too_many_arguments)]
    fn curve_row(
        &self,
        limits: &JointLimits,
        j: usize,
        r: &[f64],
        positions: &DMatrix<f64>,
        p: usize,
        q: f64,
        q_prev: f64,
        upper: bool,
        offset: f64,
    ) -> (Vec<f64>, f64) {
        let Some(curve) = limits.velocity_curve.as_ref() else {
            return self.row(Kind::Velocity, r, upper, offset);
        };
        let n = positions.nrows();
        let (value_at, index) = if upper {
            if curve.upper(j, q) <= curve.upper(j, q_prev) {
                (q, p)
            } else {
                (q_prev, p.saturating_sub(1))
            }
        } else if curve.lower(j, q) >= curve.lower(j, q_prev) {
            (q, p)
        } else {
            (q_prev, p.saturating_sub(1))
        };
        let (limit, slope) = if upper {
            (curve.upper(j, value_at), curve.upper_slope(j, value_at))
        } else {
            (curve.lower(j, value_at), curve.lower_slope(j, value_at))
        };
        if limit.abs() >= self.v {
            return self.row(Kind::Velocity, r, upper, offset);
        }
        // v ≤ U* + U'(y − y*) with y = P z + offset  →  (r − U' P) z ≤ U* + U'(offset − y*)
        // (and mirrored for the lower curve: −v ≤ −L* − L'(y − y*)).
        let pos_row = positions.row(index.min(n - 1));
        let scale = 1.0 / self.v;
        let tighten = INNER * self.v;
        if upper {
            let row = r
                .iter()
                .zip(pos_row.iter())
                .map(|(a, b)| (a - slope * b) * scale)
                .collect();
            let bound = limit + slope * (offset - value_at) - tighten;
            (row, bound * scale)
        } else {
            let row = r
                .iter()
                .zip(pos_row.iter())
                .map(|(a, b)| (-a + slope * b) * scale)
                .collect();
            let bound = -limit - slope * (offset - value_at) - tighten;
            (row, bound * scale)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use bilbo_config::RobotModel;

    #[test]
    fn a_value_equal_to_its_limit_is_not_a_violation() {
        let fer = RobotModel::Fer.limits();
        let b = Bounds::of(0, &fer);
        assert_eq!(b.excess(Kind::Position, fer.q_max[0], true), 0.0);
        assert_eq!(b.excess(Kind::Position, fer.q_min[0], false), 0.0);
        for kind in [Kind::Velocity, Kind::Acceleration, Kind::Jerk] {
            let m = b.magnitude(kind);
            assert_eq!(b.excess(kind, m, true), 0.0, "{kind:?}");
            assert_eq!(b.excess(kind, -m, false), 0.0, "{kind:?}");
            assert!(b.excess(kind, m * (1.0 + 1e-12), true) > 0.0, "{kind:?}");
        }
        // worst_of_runs only reports positive excess.
        assert!(worst_of_runs(5, |_| 0.0).is_empty());
        assert_eq!(
            worst_of_runs(5, |k| if k == 3 { 1e-15 } else { 0.0 }),
            vec![3]
        );
        let fr3 = RobotModel::Fr3.limits();
        let q = 0.3;
        let v = fr3.velocity_upper(1, q);
        let b = Bounds::of(1, &fr3);
        assert_eq!(b.velocity_excess(&fr3, 1, v, q, q, true), 0.0);
    }

    /// The eliminated equalities: z = E⁺e + N y satisfies E z = e for every y, and N is an
    /// orthonormal basis of the whole null space (74 of the 80 directions).
    #[test]
    fn the_eliminated_equalities_hold_for_every_step_in_the_null_space() {
        let cfg = bilbo_config::defaults().unwrap().planner.opt;
        let basis = GmpBasis::new(cfg.kernels, cfg.width);
        let p = Problem::new(&basis, 2.0, &cfg, RestTolerance::default());
        let el = &p.eliminated;
        assert_eq!(el.null.ncols(), cfg.kernels - 6);
        let e = {
            let r0 = basis.row(0.0);
            let r1 = basis.row(1.0);
            let rows = [&r0.phi, &r1.phi, &r0.d1, &r1.d1, &r0.d2, &r1.d2];
            DMatrix::from_fn(6, cfg.kernels, |r, c| rows[r][c]) * &p.whiten
        };
        let orthonormal =
            el.null.tr_mul(&el.null) - DMatrix::identity(el.null.ncols(), el.null.ncols());
        assert!(orthonormal.amax() < 1e-12, "{}", orthonormal.amax());
        assert!((&e * &el.null).amax() < 1e-9 * e.amax());
        let b = DVector::from_column_slice(&[0.3, -1.2, 0.0, 0.0, 0.0, 0.0]);
        let y = DVector::from_fn(el.null.ncols(), |k, _| (k as f64 * 0.37).sin());
        let z = &el.particular * &b + &el.null * y;
        assert!((&e * z - b).amax() < 1e-9, "E z differs from e");
    }

    /// Constraint generation with inactive rows left out reaches the optimum of the QP with
    /// every row in it (the paper's 400-point problem, small enough to solve densely).
    #[test]
    fn leaving_inactive_rows_out_keeps_the_optimum_of_the_dense_problem() {
        // 0.8 s: joint 1's peak speed as demonstrated, 2.8 rad/s, is above the envelope's 2.13.
        let n = 161;
        let rows: Vec<Joints> = (0..n)
            .map(|k| {
                let s = k as f64 / (n - 1) as f64;
                let m = s * s * s * (10.0 - 15.0 * s + 6.0 * s * s);
                [
                    1.2 * m,
                    0.1,
                    0.4 * m,
                    -1.5 - 0.5 * m,
                    0.0,
                    1.5 + 0.3 * m,
                    0.9 * m,
                ]
            })
            .collect();
        let demo = JointDemo::new(200.0, rows).unwrap();
        let mut cfg = bilbo_config::defaults().unwrap().planner.opt;
        cfg.constraint_grid = ConstraintGrid::Points;
        cfg.constraint_points = 150;
        cfg.jerk = false;
        let env = bilbo_config::scaled(&RobotModel::Fer.limits(), 0.98);
        let dmp = OptDmp::fit(&demo, &cfg).unwrap();
        let lazy = dmp
            .plan(&env, RestTolerance::default(), &cfg, None, None)
            .unwrap();
        cfg.strategy = ConstraintStrategy::Dense;
        let dense = dmp
            .plan(&env, RestTolerance::default(), &cfg, None, None)
            .unwrap();
        assert_eq!(lazy.trajectory.len(), dense.trajectory.len());
        // The limits bind (the swing is too fast for the envelope as demonstrated) ...
        assert!(lazy.max_deviation.iter().any(|d| *d > 1e-3));
        // ... and both strategies find the same optimum.
        let worst = lazy
            .trajectory
            .positions
            .iter()
            .zip(&dense.trajectory.positions)
            .flat_map(|(a, b)| a.iter().zip(b).map(|(x, y)| (x - y).abs()))
            .fold(0.0, f64::max);
        assert!(
            worst < 1e-5,
            "lazy and dense optima differ by {worst:.2e} rad"
        );
    }

    /// A demonstration whose unconstrained reproduction ends with a backward-difference
    /// acceleration beyond the rest band: the rest rows must bring it inside.
    #[test]
    fn the_plan_ends_inside_the_rest_band_by_construction() {
        let rate = 120.0;
        let n = 150;
        let rows: Vec<Joints> = (0..=n)
            .map(|k| {
                let u = k as f64 / n as f64;
                // Ends with a steep approach (large end jerk in the fitted basis).
                let s = 1.0 - (1.0 - u).powi(3);
                std::array::from_fn(|j| 0.1 * j as f64 - 0.5 + 0.8 * s)
            })
            .map(|mut q: Joints| {
                q[3] = q[3].min(-0.2) - 1.5;
                q[5] += 1.5;
                q
            })
            .collect();
        let demo = JointDemo::new(rate, rows).unwrap();
        let cfg = bilbo_config::defaults().unwrap().planner.opt;
        let env = RobotModel::Fer.limits();
        let dmp = OptDmp::fit(&demo, &cfg).unwrap();
        let rest = RestTolerance {
            velocity: 5e-3,
            acceleration: 0.05,
        };
        let plan = dmp.plan(&env, rest, &cfg, None, None).unwrap();
        let v = bilbo_trajectory::verify(&plan.trajectory.positions, &env, rest, None);
        assert!(v.passed(), "{:?}", v.first_violation);
    }
}
