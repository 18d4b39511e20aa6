#!/usr/bin/env python3
"""Peer comparison for the bilbo-dmp Opt-DMP / DMP benchmarks: the same Opt-DMP QP as
`daemon/dmp/src/opt_dmp.rs` (paper formulation: analytic bounds at 400 phase points, dense, with
jerk rows, in whitened variables) built with numpy and solved with the PyPI `clarabel` and `osqp`
packages, plus the unconstrained rollouts of two Python DMP libraries on the same demo.

Install the exact versions this was measured with (a venv outside the repo, e.g. ../venv-peers):

    python3 -m venv ../venv-peers
    ../venv-peers/bin/pip install -r daemon/dmp/peers/requirements.txt
    # i.e. pip install numpy==2.4.6 scipy==1.17.1 clarabel==0.11.1 osqp==1.1.3 \
    #      movement-primitives==0.9.1 pytransform3d==3.18.0 pydmps==0.2 threadpoolctl==3.8.0

(On Python 3.11 pip resolves numpy 2.4.6 / scipy 1.17.1, the newest releases for 3.11;
movement-primitives 0.9.1 is an sdist that pip builds with its Cython extension, and its `dmp`
package imports pytransform3d, which it declares only under the "all" extra.)
pydmps is GPL-3.0: it is used here only as an external peer run in its own venv; the project
never imports, vendors or links it.

Run:

    ../venv-peers/bin/python daemon/dmp/peers/peers.py --data-dir ../shared/data --repeats 5

Prints one JSON object on stdout (progress goes to stderr). Every `*_ms` figure is the median of
`--repeats` runs of that stage (all repeats are under "repeats_ms"). What is timed:
- fit_ms: basis matrix at 5001 phases + Householder QR least squares (no rank truncation, as
  MATLAB's `\\`, docs/dmps.md) of all 7 joints of A_UC_Opt_joint_10l_bag_flip.csv.
- qp_build_ms: basis + derivatives at 200/400/2 phases, SVD whitening, per-joint A_z, b, q_z and
  their CSC forms for both solvers, 7 joints (qp_build_both_arms_ms: 14).
- clarabel_ms: DefaultSolver setup + solve of the 7 whitened QPs (6 equalities + 3200
  inequalities each), qdldl, equilibration on, max_iter 200; clarabel_both_arms_ms: 14 QPs.
- osqp_ms: OSQP setup + solve of the same QPs in OSQP's two-sided form l <= A z <= u (each
  +-pair of rows merged into one row: 6 + 1600 rows, same feasible set), eps_abs 1e-4,
  eps_rel 1e-5 (the authors'), max_iter 20000 (BILBO's), cold start; osqp_both_arms_ms: 14.
  osqp_unwhitened_ms (extra): the same QP posed in the original weights u, as the authors pose
  it (P = PoᵀPo + 1e-8 I), same rows and settings, to show what the whitening does to OSQP.
- mp_rollout_ms / pydmps_rollout_ms: imitate + unconstrained 5 s rollout at 1 ms of the 120 Hz
  demo (tc-dmp-golden/case2_demo.csv), with the split into imitate/rollout alongside.
BLAS threads are limited to --blas-threads (default 1) with threadpoolctl; the kernel OpenBLAS
runs is reported under "environment". This script does not touch OPENBLAS_CORETYPE /
OPENBLAS_L2_SIZE (see README.md).
"""

import argparse
import json
import os
import platform
import statistics
import sys
import time
from importlib import metadata

import numpy as np
import scipy.linalg
import scipy.sparse

# --- The problem, exactly as daemon/dmp/src/gmp.rs + opt_dmp.rs (paper formulation) -------------
KERNELS = 80  # N
WIDTH = 4.0  # s_sigma: h = 1/(s_sigma * dc)^2
OBJECTIVE_POINTS = 200  # M_o, position objective (w_p = 1)
CONSTRAINT_POINTS = 400  # M_c
TAU = 5.0  # s
RIDGE = 1e-8  # objective ridge, T = V (S^2 + RIDGE)^(-1/2)
INNER = 1e-6  # rows aim this fraction inside each limit
DT = 1e-3  # execution grid
FLIPPED = [0, 2, 4, 6]  # joints 1, 3, 5, 7 (0-based): sign-flipped for the second arm

# Strictest of FER and FR3 (config/src/robot.rs), 98 %: positions shrunk about the range centre.
_Q_MAX = np.array([2.7437, 1.7628, 2.8973, -0.1518, 2.8065, 3.7525, 2.8973])
_Q_MIN = np.array([-2.7437, -1.7628, -2.8973, -3.0421, -2.8065, 0.5445, -2.8973])
MARGIN = 0.98
_CENTRE = 0.5 * (_Q_MAX + _Q_MIN)
_HALF = 0.5 * (_Q_MAX - _Q_MIN) * MARGIN
Q_MIN = _CENTRE - _HALF
Q_MAX = _CENTRE + _HALF
DQ_MAX = MARGIN * np.array([2.175] * 4 + [2.61] * 3)
DDQ_MAX = MARGIN * np.array([10.0, 7.5, 10.0, 10.0, 10.0, 10.0, 10.0])
DDDQ_MAX = MARGIN * np.array([5000.0, 3750.0, 5000.0, 5000.0, 5000.0, 5000.0, 5000.0])
JOINTS = 7

CLARABEL_MAX_ITER = 200
OSQP_SETTINGS = dict(eps_abs=1e-4, eps_rel=1e-5, max_iter=20000, verbose=False)


def log(msg):
    print(msg, file=sys.stderr, flush=True)


def basis(xs, n=KERNELS, width=WIDTH):
    """phi and its first three phase derivatives at phases xs, each len(xs) x n (gmp.rs `row`)."""
    xs = np.asarray(xs, dtype=float)
    dc = 1.0 / (n - 1)
    centres = np.arange(n) * dc
    h = 1.0 / (width * dc) ** 2
    a = xs[:, None] - centres[None, :]
    e = np.exp(-h * a * a)
    p1 = -2.0 * h * a * e
    p2 = (4.0 * h * h * a * a - 2.0 * h) * e
    p3 = (-8.0 * h**3 * a**3 + 12.0 * h * h * a) * e
    s = e.sum(axis=1, keepdims=True)
    s1 = p1.sum(axis=1, keepdims=True)
    s2 = p2.sum(axis=1, keepdims=True)
    s3 = p3.sum(axis=1, keepdims=True)
    phi = e / s
    d1 = (p1 - phi * s1) / s
    d2 = (p2 - 2.0 * d1 * s1 - phi * s2) / s
    d3 = (p3 - 3.0 * d2 * s1 - 3.0 * d1 * s2 - phi * s3) / s
    return phi, d1, d2, d3


def phi_only(xs, n=KERNELS, width=WIDTH):
    """phi alone (gmp.rs `phi` / `matrix`)."""
    xs = np.asarray(xs, dtype=float)
    dc = 1.0 / (n - 1)
    centres = np.arange(n) * dc
    h = 1.0 / (width * dc) ** 2
    a = xs[:, None] - centres[None, :]
    # Same expression (and rounding) as `basis`: with weights ~4e10, a different
    # rounding of phi between fit and evaluation alone shows up as ~1e-6 rad.
    e = np.exp(-h * a * a)
    return e / e.sum(axis=1, keepdims=True)


def fit(positions):
    """Least-squares GMP weights (n x joints) of samples at linspace(0, 1, len): Householder QR
    (LAPACK dgeqrf, no pivoting, no rank cut) + back substitution (docs/dmps.md, "Opt-DMP")."""
    xs = np.linspace(0.0, 1.0, positions.shape[0])
    a = phi_only(xs)
    q, r = scipy.linalg.qr(a, mode="economic")
    return scipy.linalg.solve_triangular(r, q.T @ positions, lower=False)


def shared_matrices():
    """Per-tau matrices shared by all joints, in whitened z (u = T z)."""
    po, _, _, _ = basis(np.linspace(0.0, 1.0, OBJECTIVE_POINTS))
    u, s, vt = np.linalg.svd(po, full_matrices=False)
    d = np.sqrt(s * s + RIDGE)
    whiten = vt.T / d[None, :]  # T
    objective_t = (s / d)[:, None] * u.T  # (Po T)^T
    e_phi, e_d1, e_d2, _ = basis(np.array([0.0, 1.0]))
    eq = np.vstack([e_phi[0], e_phi[1], e_d1[0], e_d1[1], e_d2[0], e_d2[1]]) @ whiten
    c_phi, c_d1, c_d2, c_d3 = basis(np.linspace(0.0, 1.0, CONSTRAINT_POINTS))
    rows = [
        c_phi @ whiten,
        (c_d1 / TAU) @ whiten,
        (c_d2 / TAU**2) @ whiten,
        (c_d3 / TAU**3) @ whiten,
    ]
    eq_u = np.vstack([e_phi[0], e_phi[1], e_d1[0], e_d1[1], e_d2[0], e_d2[1]])
    rows_u = [c_phi, c_d1 / TAU, c_d2 / TAU**2, c_d3 / TAU**3]
    return dict(
        po=po,
        whiten=whiten,
        objective_t=objective_t,
        eq=eq,
        ends=e_phi,
        rows=rows,
        eq_u=eq_u,
        rows_u=rows_u,
    )


def dense_csc(a):
    """A dense matrix as CSC with every entry stored (as opt_dmp.rs `solve_qp` builds it)."""
    m, n = a.shape
    return scipy.sparse.csc_matrix(
        (np.asfortranarray(a).ravel(order="F"), np.tile(np.arange(m, dtype=np.int64), n),
         np.arange(0, m * n + 1, m, dtype=np.int64)),
        shape=(m, n),
    )


def joint_problem(sh, w0, j, space="z"):
    """One joint's QP in whitened z (or, with space="u", in the original weights u). One-sided
    (Clarabel): [E; G] z + s = [e; h], s in {0}^6 x R+^3200, rows ordered as opt_dmp.rs
    `all_rows` (kind, point, upper then lower), each scaled by 1/limit (positions: 1/half-range)
    and aimed INNER inside it. Two-sided (OSQP): the same bounds with each +- pair merged,
    l <= [E; G2] z <= u."""
    if space == "z":
        q = -(sh["objective_t"] @ (sh["po"] @ w0))
        eq_rows, bound_rows = sh["eq"], sh["rows"]
    else:
        q = -(sh["po"].T @ (sh["po"] @ w0))
        eq_rows, bound_rows = sh["eq_u"], sh["rows_u"]
    ends = sh["ends"]  # phi(0), phi(1): the learned start and goal of w0 are the targets
    e = np.array([ends[0] @ w0, ends[1] @ w0, 0.0, 0.0, 0.0, 0.0])
    half = 0.5 * (Q_MAX[j] - Q_MIN[j])
    mags = [half, DQ_MAX[j], DDQ_MAX[j], DDDQ_MAX[j]]
    g_blocks, h_blocks, g2_blocks, lo_blocks, hi_blocks = [], [], [], [], []
    for kind, (mat, mag) in enumerate(zip(bound_rows, mags)):
        scaled = mat / mag
        m = mat.shape[0]
        if kind == 0:
            upper = np.full(m, (Q_MAX[j] - INNER * mag) / mag)
            lower = np.full(m, (-Q_MIN[j] - INNER * mag) / mag)  # -r z <= lower
        else:
            upper = np.full(m, 1.0 - INNER)
            lower = np.full(m, 1.0 - INNER)
        g = np.empty((2 * m, mat.shape[1]))
        g[0::2] = scaled
        g[1::2] = -scaled
        hh = np.empty(2 * m)
        hh[0::2] = upper
        hh[1::2] = lower
        g_blocks.append(g)
        h_blocks.append(hh)
        g2_blocks.append(scaled)
        lo_blocks.append(-lower)
        hi_blocks.append(upper)
    a1 = np.vstack([eq_rows] + g_blocks)
    b1 = np.concatenate([e] + h_blocks)
    a2 = np.vstack([eq_rows] + g2_blocks)
    lo = np.concatenate([e] + lo_blocks)
    hi = np.concatenate([e] + hi_blocks)
    n_in = b1.size - 6
    return dict(
        q=q,
        a_csc=dense_csc(a1),
        b=b1,
        n_in=n_in,
        a2_csc=dense_csc(a2),
        lo=lo,
        hi=hi,
    )


def build_arms(w_arms):
    """Shared matrices once, then every joint of every arm (joint index modulo 7 picks limits)."""
    sh = shared_matrices()
    problems = []
    for w in w_arms:
        for j in range(JOINTS):
            problems.append(joint_problem(sh, w[:, j], j))
    return sh, problems


def build_unwhitened(w):
    """The same QP in the original weights u (P = PoᵀPo + 1e-8 I, q = -Poᵀ(Po w0), rows not
    whitened), two-sided, for OSQP only: Clarabel stalls on this form (docs/dmps.md, whitening)."""
    sh = shared_matrices()
    p = scipy.sparse.csc_matrix(np.triu(sh["po"].T @ sh["po"] + RIDGE * np.eye(KERNELS)))
    return p, [joint_problem(sh, w[:, j], j, space="u") for j in range(JOINTS)]


def solve_clarabel(problems, n):
    import clarabel

    p = scipy.sparse.identity(n, format="csc")
    out = []
    for pr in problems:
        settings = clarabel.DefaultSettings()
        settings.verbose = False
        settings.max_iter = CLARABEL_MAX_ITER
        settings.direct_solve_method = "qdldl"
        settings.equilibrate_enable = True
        cones = [clarabel.ZeroConeT(6), clarabel.NonnegativeConeT(pr["n_in"])]
        solver = clarabel.DefaultSolver(p, pr["q"], pr["a_csc"], pr["b"], cones, settings)
        sol = solver.solve()
        out.append(
            dict(
                z=np.array(sol.x),
                status=str(sol.status),
                iterations=int(sol.iterations),
                solve_time_s=float(sol.solve_time),
            )
        )
    return out


def solve_osqp(problems, n, p=None):
    import osqp

    if p is None:
        p = scipy.sparse.identity(n, format="csc")
    out = []
    for pr in problems:
        prob = osqp.OSQP()
        prob.setup(p, pr["q"], pr["a2_csc"], pr["lo"], pr["hi"], **OSQP_SETTINGS)
        res = prob.solve()
        out.append(
            dict(
                z=np.array(res.x),
                status=str(res.info.status),
                iterations=int(res.info.iter),
                solve_time_s=float(res.info.run_time),
            )
        )
    return out


def rmse_vs_demo(t_roll, y_roll, t_demo, y_demo):
    """RMSE per joint and overall of a rollout linearly interpolated at the demo times."""
    interp = np.column_stack(
        [np.interp(t_demo, t_roll, y_roll[:, d]) for d in range(y_demo.shape[1])]
    )
    err = interp - y_demo
    per = np.sqrt(np.mean(err**2, axis=0))
    return dict(
        rmse_rad=float(np.sqrt(np.mean(err**2))),
        rmse_per_joint_rad=[float(v) for v in per],
        max_abs_err_rad=float(np.max(np.abs(err))),
        final_err_rad=float(np.max(np.abs(y_roll[-1] - y_demo[-1]))),
    )


def run_mp(t_demo, y_demo, n_weights):
    from movement_primitives.dmp import DMP

    t0 = time.perf_counter()
    dmp = DMP(n_dims=y_demo.shape[1], execution_time=TAU, dt=DT, n_weights_per_dim=n_weights)
    dmp.imitate(t_demo, y_demo)
    t1 = time.perf_counter()
    t_roll, y_roll = dmp.open_loop()
    t2 = time.perf_counter()
    return (t1 - t0) * 1e3, (t2 - t1) * 1e3, t_roll, y_roll


def run_pydmps(y_demo, n_bfs):
    from pydmps.dmp_discrete import DMPs_discrete

    # pydmps runs on normalised time 1.0 with dt = 0.001 (imitate_path resamples the demo to
    # 1000 points); tau = 0.2 (< 1 runs slower) stretches it to 5000 steps of 1 ms = 5 s.
    steps = int(round(TAU / DT))
    t0 = time.perf_counter()
    dmp = DMPs_discrete(n_dmps=y_demo.shape[1], n_bfs=n_bfs, dt=DT)
    dmp.imitate_path(y_des=y_demo.T.copy())
    t1 = time.perf_counter()
    y, _, _ = dmp.rollout(timesteps=steps, tau=1.0 / TAU)
    t2 = time.perf_counter()
    # rollout returns the state after each step: sample k is at (k + 1) ms; prepend y0 at t = 0.
    t_roll = np.arange(steps + 1) * DT
    y_roll = np.vstack([y_demo[0], y])
    return (t1 - t0) * 1e3, (t2 - t1) * 1e3, t_roll, y_roll


def versions():
    out = {"python": platform.python_version()}
    for name in ["numpy", "scipy", "clarabel", "osqp", "movement-primitives", "pydmps", "threadpoolctl"]:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = None
    return out


def blas_info():
    try:
        from threadpoolctl import threadpool_info

        return [
            {k: d.get(k) for k in ("internal_api", "version", "num_threads", "architecture")}
            for d in threadpool_info()
        ]
    except ImportError:
        return None


def default_data_dir():
    env = os.environ.get("BILBO_DATA_DIR")
    if env:
        return env
    here = os.path.dirname(os.path.abspath(__file__))
    return os.path.normpath(os.path.join(here, "..", "..", "..", "..", "shared", "data"))


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--data-dir", default=default_data_dir(), help="the data folder")
    ap.add_argument("--repeats", type=int, default=5, help="timed repeats per stage (median)")
    ap.add_argument(
        "--mp-weights",
        type=int,
        default=100,
        help="movement_primitives n_weights_per_dim (its own default is 10)",
    )
    ap.add_argument("--pydmps-bfs", type=int, default=100, help="pydmps n_bfs")
    ap.add_argument(
        "--blas-threads",
        type=int,
        default=1,
        help="BLAS threads via threadpoolctl (0 = the library's default). Default 1: the Rust "
        "side is single-threaded per QP, and a multi-threaded OpenBLAS on a busy 2-core machine "
        "spin-waits (the QR fit measured 0.1-1.3 s with 2 threads vs ~20 ms with 1)",
    )
    args = ap.parse_args()
    if args.repeats < 1:
        ap.error("--repeats must be >= 1")
    if args.blas_threads < 0:
        ap.error("--blas-threads must be >= 0")
    if args.blas_threads > 0:
        from threadpoolctl import threadpool_limits

        limiter = threadpool_limits(limits=args.blas_threads, user_api="blas")  # noqa: F841
    load_before = os.getloadavg()

    def data(rel):
        path = os.path.join(args.data_dir, rel)
        if not os.path.isfile(path):
            sys.exit(f"peers.py: missing data file {path} (set --data-dir or BILBO_DATA_DIR)")
        return path

    uc = np.loadtxt(data("bilbo-demo/A_UC_Opt_joint_10l_bag_flip.csv"), delimiter=",")
    authors = np.loadtxt(data("bilbo-demo/A_Opt_DMP_joint_10l_bag_flip.csv"), delimiter=",")
    authors[:, FLIPPED] *= -1.0
    demo = np.loadtxt(data("tc-dmp-golden/case2_demo.csv"), delimiter=",", skiprows=1)
    t_demo, y_demo = demo[:, 0], demo[:, 1:]
    if uc.shape != (5001, JOINTS) or authors.shape != (5001, JOINTS) or y_demo.shape[1] != JOINTS:
        sys.exit(f"peers.py: unexpected shapes uc {uc.shape} authors {authors.shape} demo {demo.shape}")

    reps = {k: [] for k in [
        "fit_ms", "qp_build_ms", "qp_build_both_arms_ms", "clarabel_ms", "clarabel_both_arms_ms",
        "clarabel_internal_solve_ms", "osqp_ms", "osqp_both_arms_ms", "qp_build_unwhitened_ms",
        "osqp_unwhitened_ms", "mp_imitate_ms",
        "mp_open_loop_ms", "mp_rollout_ms", "pydmps_imitate_ms", "pydmps_rollout_only_ms",
        "pydmps_rollout_ms",
    ]}

    def timed(key, fn, *a):
        t0 = time.perf_counter()
        r = fn(*a)
        reps[key].append((time.perf_counter() - t0) * 1e3)
        log(f"  {key}: {reps[key][-1]:.1f}")
        return r

    for rep in range(args.repeats):
        log(f"repeat {rep + 1}/{args.repeats}")
        w = timed("fit_ms", fit, uc)
        w2 = w.copy()
        w2[:, FLIPPED] *= -1.0  # the LS fit is linear: the second arm's weights, exactly
        sh, probs = timed("qp_build_ms", build_arms, [w])
        _, probs2 = timed("qp_build_both_arms_ms", build_arms, [w, w2])
        cl = timed("clarabel_ms", solve_clarabel, probs, KERNELS)
        reps["clarabel_internal_solve_ms"].append(sum(c["solve_time_s"] for c in cl) * 1e3)
        cl2 = timed("clarabel_both_arms_ms", solve_clarabel, probs2, KERNELS)
        os_ = timed("osqp_ms", solve_osqp, probs, KERNELS)
        os2 = timed("osqp_both_arms_ms", solve_osqp, probs2, KERNELS)
        p_u, probs_u = timed("qp_build_unwhitened_ms", build_unwhitened, w)
        osu = timed("osqp_unwhitened_ms", solve_osqp, probs_u, KERNELS, p_u)
        mi, mo, mp_t, mp_y = run_mp(t_demo, y_demo, args.mp_weights)
        reps["mp_imitate_ms"].append(mi)
        reps["mp_open_loop_ms"].append(mo)
        reps["mp_rollout_ms"].append(mi + mo)
        pi, po, pd_t, pd_y = run_pydmps(y_demo, args.pydmps_bfs)
        reps["pydmps_imitate_ms"].append(pi)
        reps["pydmps_rollout_only_ms"].append(po)
        reps["pydmps_rollout_ms"].append(pi + po)

    # --- Checks on the last repeat's results (the computation is deterministic) -----------------
    xs = np.linspace(0.0, 1.0, 5001)
    e_phi, e_d1, e_d2, e_d3 = basis(xs)
    whiten = sh["whiten"]
    fit_err = np.max(np.abs(e_phi @ w - uc), axis=0)
    u_cl = np.column_stack([whiten @ c["z"] for c in cl])
    u_os = np.column_stack([whiten @ o["z"] for o in os_])
    y_cl = e_phi @ u_cl
    y_os = e_phi @ u_os
    osqp_vs_cl = np.max(np.abs(y_os - y_cl), axis=0)
    y_osu = e_phi @ np.column_stack([o["z"] for o in osu])
    osqp_u_vs_cl = np.max(np.abs(y_osu - y_cl), axis=0)
    vs_authors = np.max(np.abs(y_cl - authors), axis=0)
    # Second arm: its solution should be the mirror of the first arm's.
    u_cl_arm2 = np.column_stack([whiten @ c["z"] for c in cl2[JOINTS:]])
    mirror = u_cl_arm2.copy()
    mirror[:, FLIPPED] *= -1.0
    arm2_mirror_err = float(np.max(np.abs(e_phi @ (mirror - u_cl))))
    os_arm2 = np.column_stack([whiten @ o["z"] for o in os2[JOINTS:]])
    os_m = os_arm2.copy()
    os_m[:, FLIPPED] *= -1.0
    peaks = dict(
        velocity=float(np.max(np.abs(e_d1 @ u_cl / TAU) / DQ_MAX)),
        acceleration=float(np.max(np.abs(e_d2 @ u_cl / TAU**2) / DDQ_MAX)),
        jerk=float(np.max(np.abs(e_d3 @ u_cl / TAU**3) / DDDQ_MAX)),
    )
    eq_err = dict(
        start_goal_rad=float(max(np.max(np.abs(y_cl[0] - e_phi[0] @ w)),
                                 np.max(np.abs(y_cl[-1] - e_phi[-1] @ w)))),
        end_velocity=float(np.max(np.abs(e_d1[[0, -1]] @ u_cl / TAU))),
        end_acceleration=float(np.max(np.abs(e_d2[[0, -1]] @ u_cl / TAU**2))),
    )
    mp_fit = rmse_vs_demo(mp_t, mp_y, t_demo, y_demo)
    pd_fit = rmse_vs_demo(pd_t, pd_y, t_demo, y_demo)
    gmp_on_demo = rmse_vs_demo(xs * TAU, e_phi @ w, t_demo, y_demo)

    med = {k: round(statistics.median(v), 3) for k, v in reps.items()}
    out = dict(med)
    out.update(
        clarabel_status=[c["status"] for c in cl],
        clarabel_iterations=[c["iterations"] for c in cl],
        clarabel_both_arms_status=[c["status"] for c in cl2],
        osqp_status=[o["status"] for o in os_],
        osqp_iterations=[o["iterations"] for o in os_],
        osqp_both_arms_status=[o["status"] for o in os2],
        osqp_vs_clarabel_max_abs_pos_rad=float(np.max(osqp_vs_cl)),
        osqp_vs_clarabel_per_joint_rad=[float(v) for v in osqp_vs_cl],
        osqp_unwhitened_status=[o["status"] for o in osu],
        osqp_unwhitened_iterations=[o["iterations"] for o in osu],
        osqp_unwhitened_vs_clarabel_max_abs_pos_rad=float(np.max(osqp_u_vs_cl)),
        osqp_unwhitened_vs_clarabel_per_joint_rad=[float(v) for v in osqp_u_vs_cl],
        clarabel_max_abs_diff_vs_authors_rad=float(np.max(vs_authors)),
        clarabel_diff_vs_authors_per_joint_rad=[float(v) for v in vs_authors],
        clarabel_second_arm_mirror_err_rad=arm2_mirror_err,
        osqp_second_arm_mirror_err_rad=float(np.max(np.abs(e_phi @ (os_m - u_os)))),
        clarabel_peaks_over_98pct_limits_1khz=peaks,
        clarabel_endpoint_equality_err=eq_err,
        fit_max_abs_err_vs_uc_rad=float(np.max(fit_err)),
        fit_max_abs_weight=float(np.max(np.abs(w))),
        mp_vs_demo=mp_fit,
        pydmps_vs_demo=pd_fit,
        gmp_ls_fit_vs_demo=gmp_on_demo,
        settings=dict(
            repeats=args.repeats,
            gmp=dict(kernels=KERNELS, width=WIDTH, objective_points=OBJECTIVE_POINTS,
                     constraint_points=CONSTRAINT_POINTS, tau_s=TAU, ridge=RIDGE, inner=INNER,
                     objective="position", jerk_rows=True,
                     rows_per_joint=dict(equalities=6, inequalities=int(probs[0]["n_in"]),
                                         osqp_two_sided=int(probs[0]["a2_csc"].shape[0]))),
            limits=dict(q_min=Q_MIN.round(6).tolist(), q_max=Q_MAX.round(6).tolist(),
                        dq=DQ_MAX.round(6).tolist(), ddq=DDQ_MAX.round(6).tolist(),
                        dddq=DDDQ_MAX.round(6).tolist()),
            clarabel=dict(direct_solve_method="qdldl", equilibrate_enable=True,
                          max_iter=CLARABEL_MAX_ITER, tolerances="defaults"),
            osqp=dict(OSQP_SETTINGS, form="two-sided l <= A z <= u", warm_start="none (cold)",
                      other="OSQP 1.x defaults (adaptive rho, auto interval, no polishing)"),
            osqp_unwhitened="same bounds and objective in the weights u: P = triu(PoᵀPo + 1e-8 I), "
                            "q = -Poᵀ(Po w0), rows unwhitened; same OSQP settings",
            second_arm="joints 1,3,5,7 negated (weights negated: the LS fit is linear), same limits",
            movement_primitives=dict(n_weights_per_dim=args.mp_weights, execution_time=TAU, dt=DT,
                                     int_dt=0.001, step_function="rk4-cython (default)",
                                     alpha_y=25.0, beta_y=6.25, regularization=0.0),
            pydmps=dict(n_bfs=args.pydmps_bfs, dt=DT, rollout_tau=1.0 / TAU,
                        timesteps=int(round(TAU / DT)), ay=25.0, by=6.25, ax=1.0),
            demo="tc-dmp-golden/case2_demo.csv (601 samples at 120 Hz, 5 s)",
            rmse="rollout linearly interpolated at the 601 demo times",
        ),
        environment=dict(
            versions=versions(),
            machine=platform.machine(),
            cpus=os.cpu_count(),
            blas_threads_requested=args.blas_threads or "library default",
            loadavg_1_5_15_before=[round(v, 2) for v in load_before],
            loadavg_1_5_15_after=[round(v, 2) for v in os.getloadavg()],
            OPENBLAS_CORETYPE=os.environ.get("OPENBLAS_CORETYPE"),
            OPENBLAS_L2_SIZE=os.environ.get("OPENBLAS_L2_SIZE"),
            blas=blas_info(),
        ),
        repeats_ms={k: [round(x, 3) for x in v] for k, v in reps.items()},
    )
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
