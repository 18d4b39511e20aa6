//! TC-DMP: temporal coupling of the classical DMP (Dahlin & Karayiannidis 2021) for velocity and
//! acceleration limits, reproduced in structure from the authors' discrete law (`docs/dmps.md`,
//! "TC-DMP"; the "law-first" order of their MATLAB simulation), and the offline search BILBO
//! did by hand: raise γ_a until the executed trajectory violates nothing.
//!
//! The law only re-times the DMP's path; it bounds velocity exactly and acceleration only when
//! the bounds are compatible, which is why the result is verified and γ_a searched.
//!
//! **Jerk.** The law sees velocity and acceleration only. A classical DMP starts with a jump of
//! its acceleration, `h(0)/τ²` (its spring pulls toward the goal from the first instant), and
//! on the 1 ms grid that jump is a jerk of `h(0)/(τ² Δt)`. The planner therefore starts the
//! rollout at `τ_start = max(τ0, max_j √(|h_j(0)| / (J_j Δt)))`, the smallest τ at which that
//! first step is within every joint's jerk bound `J_j`, and lets the law's nominal part
//! (`γ_nom (τ0 − τ)`) bring τ back down: the acceleration then ramps up smoothly instead of
//! jumping. The rest of the rollout is verified like everything else (jerk included), and a
//! jerk violation in the first samples raises τ_start by 30 % (a few times) before γ_a is
//! raised. The law itself is unchanged (the golden test compares it with Dahlin's code).
//!
//! Along the rollout the law switches τ̇ between its bounds, and each switch is a step of the
//! acceleration, i.e. a jerk spike. The planner therefore adds one bound to the law (optional,
//! [`TcLimits::jerk`]; off, the law is Dahlin's): τ̇ is kept where every moving joint's
//! acceleration changes by at most 90 % of its jerk limit times Δt from the last sample,
//! before the law's own upper and lower bounds, which win when they conflict.
//!
//! **Acceleration.** Where the velocity and acceleration bounds are incompatible, the law keeps
//! acceleration within its bound only approximately. On an acceleration violation the planner
//! gives the law 85 % of the bound it had (down to half the limit) before raising γ_a.
//!
//! **Rounding.** The law makes the velocity equal its bound where the bound is active; the
//! verifier's backward difference of the positions can then come out a few ulps above it. The
//! planner hands the law bounds shrunk by [`ROUNDING_MARGIN`] (relative), so that "at the
//! limit" by the law is within the limit by the verifier's exact comparison.

use bilbo_config::{JOINTS, TcConfig};
use bilbo_trajectory::{DT, JointTrajectory, Quantity, RestTolerance, Verification};

use crate::arms::{ArmSlot, verify_arms};
use crate::classical::rollout::stopped;
use crate::classical::{ClassicalDmp, Rollout, RolloutSample, StopRule};
use crate::error::DmpError;

/// The law's gains.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TcParams {
    /// γ_nom.
    pub gamma_nominal: f64,
    /// γ_a.
    pub gamma_a: f64,
    /// ε.
    pub eps: f64,
}

/// The limits the law enforces: velocity bounds as a function of (joint, position) — constant
/// for a box, the FR3 curve otherwise — and symmetric acceleration bounds.
#[derive(Clone, Copy)]
pub struct TcLimits<'a, const N: usize> {
    /// (lower ≤ 0, upper ≥ 0) velocity bound of joint j at position q.
    pub velocity: &'a dyn Fn(usize, f64) -> (f64, f64),
    /// Acceleration bound per joint.
    pub acceleration: [f64; N],
    /// Jerk bound per joint: an addition to Dahlin's law (`None` is the law as published), see
    /// the module docs.
    pub jerk: Option<[f64; N]>,
}

impl<const N: usize> std::fmt::Debug for TcLimits<'_, N> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("TcLimits")
            .field("acceleration", &self.acceleration)
            .finish_non_exhaustive()
    }
}

/// Relative inward margin of the bounds the planner gives the law (see the module docs).
pub const ROUNDING_MARGIN: f64 = 1e-9;

/// Rolls out the temporally coupled DMP until `rule` holds (or `max_duration` passes), from
/// τ = τ0 as Dahlin's simulation does.
pub fn rollout_tc<const N: usize>(
    dmp: &ClassicalDmp<N>,
    limits: &TcLimits<'_, N>,
    params: TcParams,
    rule: StopRule,
    max_duration: f64,
) -> Result<Rollout<N>, DmpError> {
    rollout_tc_from(dmp, limits, params, dmp.tau0, rule, max_duration)
}

/// The smallest τ at which the DMP's first step is within the jerk bounds `jerk` (and never
/// below τ0): see the module docs.
pub fn jerk_bounded_start<const N: usize>(dmp: &ClassicalDmp<N>, jerk: &[f64; N]) -> f64 {
    let mut psi = vec![0.0; dmp.kernels.len()];
    let h0 = dmp.h(&dmp.initial_state(), &mut psi);
    (0..N)
        .map(|j| (h0[j].abs() / (jerk[j] * DT)).sqrt())
        .fold(dmp.tau0, f64::max)
}

/// [`rollout_tc`] starting at τ = `tau_start` (≥ τ0; the law brings τ back toward τ0).
pub fn rollout_tc_from<const N: usize>(
    dmp: &ClassicalDmp<N>,
    limits: &TcLimits<'_, N>,
    params: TcParams,
    tau_start: f64,
    rule: StopRule,
    max_duration: f64,
) -> Result<Rollout<N>, DmpError> {
    let tau0 = dmp.tau0;
    let amax = limits.acceleration;
    let mut psi = vec![0.0; dmp.kernels.len()];
    let mut state = dmp.initial_state();
    let mut tau = tau_start.max(tau0);
    let mut h = dmp.h(&state, &mut psi);
    // The model acceleration of the previous sample (at rest before the first).
    let mut ydd_prev = [0.0; N];
    let max_steps = (max_duration / DT).ceil() as usize;
    let mut out = Rollout {
        samples: Vec::with_capacity((2.0 * tau0 / DT) as usize),
    };
    for step in 0..=max_steps {
        // 1. Acceleration bounds on the current state: rows A τ̇ + B τ² + C ≤ 0 with
        //    A = [−z; z], B = [−ā; −ā], C = [h; −h].
        let mut lo_a = f64::NEG_INFINITY;
        let mut hi_a = f64::INFINITY;
        for j in 0..N {
            for (a, c) in [(-state.z[j], h[j]), (state.z[j], -h[j])] {
                let bound = -(-amax[j] * tau * tau + c) / a;
                if a < 0.0 {
                    lo_a = lo_a.max(bound);
                } else if a > 0.0 {
                    hi_a = hi_a.min(bound);
                }
            }
        }
        // 2. Velocity bound from the Euler prediction (z⁺ does not depend on τ̇).
        let next = dmp.step(&state, &h, tau, DT);
        let mut tau_v = f64::NEG_INFINITY;
        for j in 0..N {
            let zj = next.z[j];
            // The velocity this bounds, z⁺/τ⁺, carries the position from y⁺ to y⁺ + z⁺/τ⁺ Δt,
            // and a position-dependent bound (the FR3 curve) must hold at both ends, as the
            // verifier checks it; the far end is taken at the current τ (τ⁺ ≥ τ where the
            // bound is active, so it is no nearer). A constant bound (Dahlin's) is unchanged.
            let (l_here, u_here) = (limits.velocity)(j, next.y[j]);
            let (l_ahead, u_ahead) = (limits.velocity)(j, next.y[j] + zj / tau * DT);
            let (lower, upper) = (l_here.max(l_ahead), u_here.min(u_ahead));
            let bound = if zj >= 0.0 { upper } else { -lower };
            tau_v = tau_v.max(zj.abs() / bound.max(f64::MIN_POSITIVE));
        }
        let lo_v = (tau_v - tau) / DT;
        // 3. Feasibility of the next step's acceleration interval.
        let h_next = dmp.h(&next, &mut psi);
        let mut tau_f = f64::NEG_INFINITY;
        for i in 0..2 * N {
            let (ai, ci, bi) = row(&next.z, &h_next, &amax, i);
            if ai >= 0.0 {
                continue;
            }
            for k in 0..2 * N {
                let (ak, ck, bk) = row(&next.z, &h_next, &amax, k);
                if ak <= 0.0 {
                    continue;
                }
                let num = ci * ak.abs() + ck * ai.abs();
                if num > 0.0 {
                    let den = (bi * ak).abs() + (bk * ai).abs();
                    tau_f = tau_f.max((num / den).sqrt());
                }
            }
        }
        let lo_f = (tau_f - tau) / DT;
        // 4. Never faster than nominal.
        let lo_nom = (tau0 - tau) / DT;
        // 5. Nominal law with the capped barrier on the nominal accelerations.
        let mut sigma = 0.0;
        for j in 0..N {
            let ybar = h[j] / (tau * tau * amax[j]);
            let y2 = ybar * ybar;
            sigma += y2 / (1.0 - y2).max(params.gamma_a * params.eps);
        }
        sigma *= params.gamma_a;
        let tau_dot0 = params.gamma_nominal * (tau0 - tau) + tau * sigma;
        // 6. (Not in Dahlin's law.) Jerk: keep each joint's acceleration within J·Δt of the
        //    last one, where τ̇ can (z ≠ 0); joints asking for incompatible τ̇ meet halfway.
        let tau_dot0 = match limits.jerk {
            None => tau_dot0,
            Some(jmax) => {
                let (mut lo_j, mut hi_j) = (f64::NEG_INFINITY, f64::INFINITY);
                for j in 0..N {
                    let z = state.z[j];
                    if z.abs() < 1e-12 {
                        continue;
                    }
                    let reach = jmax[j] * DT;
                    // (h − τ̇ z)/τ² ∈ [a − reach, a + reach]  ⇔  τ̇ z ∈ [h − τ²(a + reach), h − τ²(a − reach)].
                    let a = h[j] - tau * tau * (ydd_prev[j] + reach);
                    let b = h[j] - tau * tau * (ydd_prev[j] - reach);
                    let (l, u) = if z > 0.0 {
                        (a / z, b / z)
                    } else {
                        (b / z, a / z)
                    };
                    lo_j = lo_j.max(l);
                    hi_j = hi_j.min(u);
                }
                if lo_j <= hi_j {
                    tau_dot0.clamp(lo_j, hi_j)
                } else {
                    0.5 * (lo_j + hi_j)
                }
            }
        };
        // 7. Upper bound first, then the lower bounds win.
        let tau_dot = tau_dot0.min(hi_a).max(lo_a.max(lo_v).max(lo_f).max(lo_nom));

        let mut yd = [0.0; N];
        let mut ydd = [0.0; N];
        for j in 0..N {
            yd[j] = state.z[j] / tau;
            ydd[j] = (h[j] - tau_dot * state.z[j]) / (tau * tau);
        }
        ydd_prev = ydd;
        out.samples.push(RolloutSample {
            s: state.s,
            tau,
            tau_dot,
            y: state.y,
            yd,
            ydd,
        });
        if stopped(dmp, &state, tau, rule, step) {
            return Ok(out);
        }
        // 8. Integrate with the old τ, then update τ.
        state = next;
        h = h_next;
        tau += tau_dot * DT;
    }
    Err(DmpError::NotSettled {
        max_duration,
        error: dmp.goal_error(&state.y).0,
    })
}

/// A jerk violation this early is the start's (see the module docs).
const START_SAMPLES: usize = 20;
/// How often the start may be slowed before γ_a is raised instead.
const MAX_START_RAISES: usize = 6;
/// The share of the jerk limit the law's jerk bound uses: the bound is on the model's
/// acceleration, the verifier differences positions, and the two differ by a step.
const JERK_SHARE: f64 = 0.9;
/// The smallest share of the acceleration limit the law is given after acceleration
/// violations (see the module docs).
const MIN_ACCELERATION_SHARE: f64 = 0.5;

/// Row i of (A, C, B) for state z and h: rows 0..N are (−z, h), rows N..2N are (z, −h).
fn row<const N: usize>(z: &[f64; N], h: &[f64; N], amax: &[f64; N], i: usize) -> (f64, f64, f64) {
    if i < N {
        (-z[i], h[i], -amax[i])
    } else {
        (z[i - N], -h[i - N], -amax[i - N])
    }
}

/// The offline search for a DMP driving one or more arms (`arms`: envelopes and DoF ranges):
/// rolls out with γ_a = `cfg.gamma_a`, `+ gamma_a_step`, ... up to `gamma_a_max` until every
/// arm's trajectory passes its envelope. One shared τ keeps the arms synchronised.
///
/// When no γ_a gives an executable trajectory (the law bounds acceleration only approximately
/// where the velocity and acceleration bounds conflict, and some demonstrations keep it over
/// at every γ_a), the search runs again on the same DMP with its nominal time scale τ0 made
/// [`SLOWDOWN`] times longer, up to [`MAX_SLOWDOWNS`] times: a slower nominal motion has
/// smaller accelerations everywhere, so the bounds conflict less. A path that leaves the
/// position limits is refused at once: no time scale changes the path.
pub fn plan_tc_arms<const N: usize>(
    dmp: &ClassicalDmp<N>,
    arms: &[ArmSlot<'_>],
    rest: RestTolerance,
    cfg: &TcConfig,
    settle: StopRule,
    max_duration: f64,
) -> Result<TcPlanArms, DmpError> {
    let mut slower = dmp.clone();
    let mut slowdowns = 0;
    loop {
        match search_gamma_a(&slower, arms, rest, cfg, settle, max_duration) {
            Ok(mut plan) => {
                plan.tau0_factor = slower.tau0 / dmp.tau0;
                return Ok(plan);
            }
            Err(DmpError::Unreachable { violation, .. })
                if violation.quantity != Quantity::Position && slowdowns < MAX_SLOWDOWNS =>
            {
                slowdowns += 1;
                slower.tau0 *= SLOWDOWN;
            }
            Err(e) => return Err(e),
        }
    }
}

/// How much longer τ0 becomes at each slowdown of [`plan_tc_arms`].
pub const SLOWDOWN: f64 = 1.25;
/// How many slowdowns [`plan_tc_arms`] tries (1.25⁶ ≈ 3.8 times the demonstration's duration).
pub const MAX_SLOWDOWNS: usize = 6;

/// The γ_a search of [`plan_tc_arms`] at the DMP's own τ0.
fn search_gamma_a<const N: usize>(
    dmp: &ClassicalDmp<N>,
    arms: &[ArmSlot<'_>],
    rest: RestTolerance,
    cfg: &TcConfig,
    settle: StopRule,
    max_duration: f64,
) -> Result<TcPlanArms, DmpError> {
    let slot_of = |j: usize| -> (&ArmSlot<'_>, usize) {
        let arm = arms
            .iter()
            .find(|a| a.dofs.contains(&j))
            .unwrap_or(&arms[0]);
        (arm, j.saturating_sub(arm.dofs.start).min(JOINTS - 1))
    };
    let inward = 1.0 - ROUNDING_MARGIN;
    let velocity = |j: usize, q: f64| {
        let (arm, k) = slot_of(j);
        (
            arm.envelope.velocity_lower(k, q) * inward,
            arm.envelope.velocity_upper(k, q) * inward,
        )
    };
    let acceleration: [f64; N] = std::array::from_fn(|j| {
        let (arm, k) = slot_of(j);
        arm.envelope.ddq_max[k] * inward
    });
    let jerk: [f64; N] = std::array::from_fn(|j| {
        let (arm, k) = slot_of(j);
        arm.envelope.dddq_max[k] * inward
    });
    let mut acceleration_share = 1.0;
    let mut tau_start = jerk_bounded_start(dmp, &jerk);
    let mut start_raises = 0;
    let mut gamma_a = cfg.gamma_a;
    let mut attempts = 0;
    let mut last = None;
    while gamma_a <= cfg.gamma_a_max + 1e-12 {
        attempts += 1;
        let params = TcParams {
            gamma_nominal: cfg.gamma_nominal,
            gamma_a,
            eps: cfg.eps,
        };
        let limits = TcLimits {
            velocity: &velocity,
            acceleration: acceleration.map(|a| a * acceleration_share),
            jerk: Some(jerk.map(|j| j * JERK_SHARE)),
        };
        let rollout = rollout_tc_from(dmp, &limits, params, tau_start, settle, max_duration)?;
        let results = verify_arms(arms, &rollout, rest);
        match results.iter().find_map(|(_, v)| v.first_violation.clone()) {
            None => {
                let max_tau = rollout.samples.iter().map(|s| s.tau).fold(0.0, f64::max);
                let (trajectories, verifications) = results.into_iter().unzip();
                return Ok(TcPlanArms {
                    trajectories,
                    verifications,
                    phases: rollout.samples.iter().map(|s| s.s).collect(),
                    gamma_a,
                    attempts,
                    max_tau,
                    tau_start,
                    tau0_factor: 1.0,
                });
            }
            Some(v)
                if v.quantity == Quantity::Jerk
                    && v.sample < START_SAMPLES
                    && start_raises < MAX_START_RAISES =>
            {
                // The start is not gentle enough yet: a slower start, same γ_a.
                start_raises += 1;
                tau_start *= 1.3;
                last = Some(v);
                continue;
            }
            Some(v)
                if v.quantity == Quantity::Acceleration
                    && acceleration_share > MIN_ACCELERATION_SHARE =>
            {
                // Where velocity and acceleration bounds are incompatible the law bounds
                // acceleration only approximately: give it room below the limit.
                acceleration_share = (acceleration_share * 0.85).max(MIN_ACCELERATION_SHARE);
                last = Some(v);
                continue;
            }
            Some(v) if v.quantity == Quantity::Position => {
                return Err(DmpError::Unreachable {
                    method: "TC-DMP",
                    reason: "the DMP's path leaves the position limits; re-timing cannot fix that"
                        .into(),
                    violation: v,
                });
            }
            Some(v) => last = Some(v),
        }
        gamma_a += cfg.gamma_a_step;
    }
    Err(DmpError::Unreachable {
        method: "TC-DMP",
        reason: format!(
            "no gamma_a in [{}, {}] (step {}) gives an executable trajectory",
            cfg.gamma_a, cfg.gamma_a_max, cfg.gamma_a_step
        ),
        violation: last.unwrap_or_else(crate::arms::no_violation),
    })
}

/// A verified TC-DMP plan for several arms.
#[derive(Debug, Clone)]
pub struct TcPlanArms {
    /// One trajectory per arm.
    pub trajectories: Vec<JointTrajectory>,
    /// Their verifications.
    pub verifications: Vec<Verification>,
    /// The DMP phase at each sample.
    pub phases: Vec<f64>,
    /// The γ_a that passed.
    pub gamma_a: f64,
    /// γ_a values tried.
    pub attempts: usize,
    /// Largest τ reached (s).
    pub max_tau: f64,
    /// τ at the start (s): τ0, or more where the jerk of the first step required it.
    pub tau_start: f64,
    /// How much longer than the demonstration's the nominal τ0 had to be (1: not slowed).
    pub tau0_factor: f64,
}
