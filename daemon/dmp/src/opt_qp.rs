//! The QP of one Opt-DMP constraint-generation round, `min ½|y|² + cᵀy  s.t.  A y ≤ b` (the
//! endpoint equalities already eliminated, so the Hessian is the identity), solved by Clarabel.
//!
//! **The dual first, while it is the smaller problem.** With the identity Hessian the problem
//! has the exact dual
//! `min ½ λᵀ(A Aᵀ)λ + (A c + b)ᵀλ  s.t.  λ ≥ 0`, with `y = −c − Aᵀλ`. A round has a few dozen
//! rows against ~75 unknowns, so the dual's KKT system is smaller than the primal's, and, above
//! all, its factorisation does not fill in the primal's dense `A` block: on the benchmark take
//! it takes Clarabel's factorisation from a third of Opt-DMP's instructions to an eighth. The
//! primal's stationarity holds by construction and its rows to the dual's optimality tolerance,
//! which the rows' inward margin absorbs (the next round checks every sample again). The dual
//! is always feasible (λ = 0); it is unbounded exactly when the rows are infeasible, which is
//! reported as the primal's infeasibility. A round with more rows than unknowns (a take that
//! presses against a limit for a long stretch) is solved in the primal form from the start:
//! the dual's `A Aᵀ` is then a dense m × m matrix, larger than the primal's system.
//!
//! **The primal when the dual struggles.** Rows that are nearly parallel (a velocity cut
//! re-linearised at the same sample, neighbouring jerk rows) make `A Aᵀ` nearly singular and
//! the multipliers nearly non-unique; the dual can then run out of iterations where the
//! strongly convex primal does not. Such a round is solved again in the primal form, and the
//! answer says so.

use std::time::Instant;

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSettingsBuilder, DefaultSolver, IPSolver, NonnegativeConeT,
    SolverStatus,
};
use nalgebra::{DMatrix, DVector};

use crate::error::DmpError;

/// How hard a QP is tried.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Effort {
    pub max_iter: u32,
    pub refinement: bool,
    /// Clarabel's gap and feasibility tolerances (its defaults are 1e-8).
    pub tolerance: f64,
}

/// Clarabel's Ruiz equilibration passes (its default is 10): the rows are already scaled to
/// O(1), three passes reach the same scaling to a few per cent at a third of the cost.
const EQUILIBRATE_ITERATIONS: u32 = 3;

/// Iterations the dual form gets before the primal form is tried (a round takes ~8).
const DUAL_MAX_ITER: u32 = 40;

/// A round's answer.
#[derive(Debug)]
pub(crate) struct QpAnswer {
    pub y: DVector<f64>,
    /// The primal problem's status.
    pub status: SolverStatus,
    /// Interior-point iterations, both forms together when the primal was needed.
    pub iterations: u32,
    /// Seconds inside Clarabel.
    pub time: f64,
    /// The dual did not settle and the primal form answered.
    pub primal_fallback: bool,
}

/// Solves `min ½|y|² + cᵀy  s.t.  a y ≤ b` (see the module docs).
///
/// # Errors
/// [`DmpError::Solver`] when Clarabel refuses the settings or the problem data.
pub(crate) fn solve_round(
    a: &DMatrix<f64>,
    c: &DVector<f64>,
    b: &[f64],
    effort: Effort,
) -> Result<QpAnswer, DmpError> {
    if a.nrows() == 0 {
        return Ok(QpAnswer {
            y: -c,
            status: SolverStatus::Solved,
            iterations: 0,
            time: 0.0,
            primal_fallback: false,
        });
    }
    if a.nrows() > a.ncols() {
        // More rows than unknowns: the dual's dense m × m system is the larger one.
        return solve_primal(a, c, b, effort);
    }
    let quick = Effort {
        max_iter: effort.max_iter.min(DUAL_MAX_ITER),
        ..effort
    };
    let dual = solve_dual(a, c, b, quick)?;
    if matches!(
        dual.status,
        SolverStatus::Solved | SolverStatus::PrimalInfeasible
    ) {
        return Ok(dual);
    }
    let mut primal = solve_primal(a, c, b, effort)?;
    primal.iterations += dual.iterations;
    primal.time += dual.time;
    primal.primal_fallback = true;
    Ok(primal)
}

fn solve_dual(
    a: &DMatrix<f64>,
    c: &DVector<f64>,
    b: &[f64],
    effort: Effort,
) -> Result<QpAnswer, DmpError> {
    let m = a.nrows();
    let q: Vec<f64> = (a * c).iter().zip(b).map(|(ac, b)| ac + b).collect();
    let p = upper_triangle_csc(&(a * a.transpose()));
    let minus_identity = CscMatrix::new(m, m, (0..=m).collect(), (0..m).collect(), vec![-1.0; m]);
    let (x, status, iterations, time) =
        run(&p, &q, &minus_identity, &vec![0.0; m], m, settings(effort)?)?;
    // The dual unbounded below is the primal infeasible.
    let status = match status {
        SolverStatus::DualInfeasible => SolverStatus::PrimalInfeasible,
        SolverStatus::AlmostDualInfeasible => SolverStatus::AlmostPrimalInfeasible,
        other => other,
    };
    let lambda = DVector::from_vec(x);
    Ok(QpAnswer {
        y: -(c + a.tr_mul(&lambda)),
        status,
        iterations,
        time,
        primal_fallback: false,
    })
}

fn solve_primal(
    a: &DMatrix<f64>,
    c: &DVector<f64>,
    b: &[f64],
    effort: Effort,
) -> Result<QpAnswer, DmpError> {
    let (m, n) = a.shape();
    // DMatrix is column-major: its storage is the CSC values of the dense matrix.
    let colptr: Vec<usize> = (0..=n).map(|col| col * m).collect();
    let rowval: Vec<usize> = (0..n).flat_map(|_| 0..m).collect();
    let a_csc = CscMatrix::new(m, n, colptr, rowval, a.as_slice().to_vec());
    let (x, status, iterations, time) = run(
        &CscMatrix::identity(n),
        c.as_slice(),
        &a_csc,
        b,
        m,
        settings(effort)?,
    )?;
    Ok(QpAnswer {
        y: DVector::from_vec(x),
        status,
        iterations,
        time,
        primal_fallback: false,
    })
}

/// One Clarabel solve of `min ½xᵀPx + qᵀx  s.t.  A x + s = b, s ≥ 0` (m rows).
fn run(
    p: &CscMatrix<f64>,
    q: &[f64],
    a: &CscMatrix<f64>,
    b: &[f64],
    m: usize,
    settings: DefaultSettings<f64>,
) -> Result<(Vec<f64>, SolverStatus, u32, f64), DmpError> {
    let started = Instant::now();
    let cones = [NonnegativeConeT(m)];
    let mut solver =
        DefaultSolver::new(p, q, a, b, &cones, settings).map_err(|e| DmpError::Solver {
            joint: 0,
            status: format!("setup: {e}"),
            iterations: 0,
        })?;
    solver.solve();
    let sol = &solver.solution;
    Ok((
        sol.x.clone(),
        sol.status,
        sol.iterations,
        started.elapsed().as_secs_f64(),
    ))
}

fn settings(effort: Effort) -> Result<DefaultSettings<f64>, DmpError> {
    // Iterative refinement off by default: with rows scaled to O(1) it changes no solution
    // beyond 1e-10 and costs ~40 % of the solve time; the recovery turns it on.
    DefaultSettingsBuilder::default()
        .verbose(false)
        .max_iter(effort.max_iter)
        .direct_solve_method("qdldl".to_string())
        .equilibrate_enable(true)
        .equilibrate_max_iter(EQUILIBRATE_ITERATIONS)
        .iterative_refinement_enable(effort.refinement)
        .tol_gap_abs(effort.tolerance)
        .tol_gap_rel(effort.tolerance)
        .tol_feas(effort.tolerance)
        .build()
        .map_err(|e| DmpError::Solver {
            joint: 0,
            status: format!("settings: {e}"),
            iterations: 0,
        })
}

/// The upper triangle (diagonal included) of a symmetric matrix, as Clarabel takes a QP's P.
fn upper_triangle_csc(m: &DMatrix<f64>) -> CscMatrix<f64> {
    let n = m.ncols();
    let mut colptr = Vec::with_capacity(n + 1);
    let mut rowval = Vec::with_capacity(n * (n + 1) / 2);
    let mut nzval = Vec::with_capacity(n * (n + 1) / 2);
    colptr.push(0);
    for col in 0..n {
        for row in 0..=col {
            rowval.push(row);
            nzval.push(m[(row, col)]);
        }
        colptr.push(rowval.len());
    }
    CscMatrix::new(n, n, colptr, rowval, nzval)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn effort() -> Effort {
        Effort {
            max_iter: 200,
            refinement: false,
            tolerance: 1e-8,
        }
    }

    /// The projection of −c onto a half-space has a closed form to hold both forms to.
    #[test]
    fn both_forms_find_the_projection_onto_a_half_space() {
        let a = DMatrix::from_row_slice(1, 3, &[1.0, 1.0, 0.0]);
        let c = DVector::from_vec(vec![-2.0, -2.0, 1.0]);
        let b = [1.0];
        // Unconstrained optimum (2, 2, −1) has a·y = 4 > 1: projected onto a·y = 1.
        let expected = [0.5, 0.5, -1.0];
        for answer in [
            solve_dual(&a, &c, &b, effort()).unwrap(),
            solve_primal(&a, &c, &b, effort()).unwrap(),
        ] {
            assert_eq!(answer.status, SolverStatus::Solved);
            for (y, e) in answer.y.iter().zip(expected) {
                assert!((y - e).abs() < 1e-7, "{:?}", answer.y);
            }
        }
    }

    #[test]
    fn contradictory_rows_are_reported_as_the_primal_infeasible() {
        // y₀ ≤ −1 and −y₀ ≤ −1 (y₀ ≥ 1).
        let a = DMatrix::from_row_slice(2, 2, &[1.0, 0.0, -1.0, 0.0]);
        let c = DVector::from_vec(vec![0.0, 0.0]);
        let answer = solve_round(&a, &c, &[-1.0, -1.0], effort()).unwrap();
        assert!(
            matches!(
                answer.status,
                SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible
            ),
            "{:?}",
            answer.status
        );
    }

    #[test]
    fn no_rows_is_the_unconstrained_optimum() {
        let a = DMatrix::zeros(0, 2);
        let c = DVector::from_vec(vec![1.0, -3.0]);
        let answer = solve_round(&a, &c, &[], effort()).unwrap();
        assert_eq!(answer.y.as_slice(), &[-1.0, 3.0]);
    }

    /// Two copies of a row make the dual's Hessian singular; the answer is still the primal
    /// optimum.
    #[test]
    fn duplicated_rows_still_give_the_primal_optimum() {
        let a = DMatrix::from_row_slice(2, 2, &[1.0, 0.0, 1.0, 0.0]);
        let c = DVector::from_vec(vec![-3.0, 0.5]);
        let answer = solve_round(&a, &c, &[1.0, 1.0], effort()).unwrap();
        assert!(
            (answer.y[0] - 1.0).abs() < 1e-7 && (answer.y[1] + 0.5).abs() < 1e-7,
            "{:?}",
            answer.y
        );
    }
}
