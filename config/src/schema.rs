//! The typed configuration tree. Every struct denies unknown keys: a misspelt key is an error, not
//! a silently ignored setting. Defaults live in `defaults/bilbo.toml`, embedded in every binary.

use serde::{Deserialize, Serialize};

use crate::robot::RobotModel;

/// The whole configuration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BilboConfig {
    /// The two arms.
    pub arms: Arms,
    /// How the planner's limit envelope is derived from the arms' limits.
    pub limits: LimitsConfig,
    /// Trajectory generation.
    pub planner: PlannerConfig,
    /// Bag metrics.
    pub perception: PerceptionConfig,
    /// Human demonstration → cleaned bimanual hand path (the recording's processing).
    pub demonstration: bilbo_demonstration::PipelineConfig,
    /// Inverse kinematics of the hand path for both arms.
    pub ik: IkConfig,
    /// User-defined bags beside the built-in A–E (`[[bags]]` tables).
    pub bags: Vec<bilbo_metrics::BagProfile>,
    /// The control daemon: real-time threads and supervision bounds.
    pub control: ControlConfig,
    /// Episodes: action budgets, targets, the refinement step, settling.
    pub episode: bilbo_episode::EpisodeSettings,
    /// Who may run the stack's processes and command it.
    pub access: AccessConfig,
}

/// Who may join the stack (bilbo-process's `access` module: iceoryx2 0.10 lets only the user
/// that created a stack open it, so the stack's boundary is one Unix user).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AccessConfig {
    /// The user every process and bilboctl must run as (a name from /etc/passwd or a uid);
    /// empty: whoever starts the stack.
    pub user: String,
}

/// bilbo-control's real-time threads and supervision.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControlConfig {
    /// SCHED_FIFO priority of the two arm threads (1–99; 0 keeps SCHED_OTHER).
    pub rt_priority: i32,
    /// CPU each arm thread is pinned to, left then right (-1: not pinned).
    pub cpu: [i32; 2],
    /// Lock the daemon's memory (`mlockall`) at start.
    pub lock_memory: bool,
    /// Hold `/dev/cpu_dma_latency` at 0 while running (as cyclictest does).
    pub cpu_dma_latency: bool,
    /// A wake-up later than this counts as a missed deadline (µs).
    pub deadline_budget_us: u64,
    /// Largest age of an arm's state before both arms are stopped (ms).
    pub max_arm_state_age_ms: u64,
    /// Largest age of the planner's heartbeat while an episode needs it (ms).
    pub max_planner_age_ms: u64,
    /// Largest age of perception's heartbeat while an episode needs it (ms).
    pub max_perception_age_ms: u64,
    /// Largest difference of the two arms' plan indices (samples).
    pub max_index_divergence: u64,
    /// Setpoints each arm thread keeps written ahead of what its robot has consumed (the
    /// robot's clock sets the pace; see bilbo-control-core's `pacing`): how long the daemon
    /// may stall before a robot misses a cycle, and how much later a stop reaches it (ms).
    pub setpoint_lead: u64,
    /// How far ahead of "now" an accepted plan starts, so both arm threads have it (ms).
    pub start_delay_ms: u64,
    /// Fraction of the acceleration limit the synchronised stop may use (0, 1].
    pub stop_acceleration_fraction: f64,
    /// Fraction of the jerk limit the synchronised stop may use (0, 1].
    pub stop_jerk_fraction: f64,
    /// How long the arm threads wait for their bilbo-arm's first state at start (ms).
    pub arm_wait_ms: u64,
    /// Where each episode's MCAP recording is written (created if missing).
    pub recording_dir: String,
}

/// Inverse kinematics of a demonstration's hand path.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct IkConfig {
    /// Fastest joint motion (rad/s) a demonstration may ask for between two samples; a larger
    /// step is an IK branch jump and an error. The human fling exceeds the robots' limits (the
    /// constrained DMP fixes that), so this is well above them.
    pub max_joint_velocity: f64,
    /// Configuration near which the left arm's first pose is solved (rad).
    pub seed_left: [f64; 7],
    /// Configuration near which the right arm's first pose is solved (rad).
    pub seed_right: [f64; 7],
    /// Weight of the singularity-distance term of the path IK (0 turns it off, ~5x faster).
    pub singularity_weight: f64,
    /// q7 values per knot over which the path IK chooses the arm configuration for the whole
    /// path.
    pub q7_grid: usize,
    /// Highest rate (Hz) of the knots of that global choice (the dense pass runs at the
    /// demonstration's own rate).
    pub knot_rate_hz: f64,
    /// Fit a take that leaves either arm's workspace into it (translate, turn about the
    /// vertical, scale), reported in `plan.json` as `demonstration.fit`.
    pub workspace_fit: bool,
    /// Try the sample-by-sample path IK first (the joint demonstrations the surrogate bag and
    /// the recorded experiment figures were calibrated with) and choose the configuration for
    /// the whole path only where it fails; false: always the whole-path choice.
    pub local_first: bool,
    /// The sample-by-sample IK's speed bound (rad/s of demonstration time).
    pub local_max_joint_velocity: f64,
}

/// Perception settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PerceptionConfig {
    /// The metric pipeline (BILBO-compatible by default) and its thresholds.
    pub metrics: bilbo_metrics::MetricsConfig,
}

/// The two arms of the bimanual set-up.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Arms {
    /// The left arm.
    pub left: ArmConfig,
    /// The right arm.
    pub right: ArmConfig,
}

/// One arm.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ArmConfig {
    /// The robot's limit profile.
    pub robot: RobotModel,
    /// `sim` (the simulated Franka) or `franka` (a real arm over FCI at `address`).
    pub backend: ArmBackendKind,
    /// The control box's IP address (`franka` backend), e.g. "172.16.0.2".
    pub address: String,
    /// Where the simulated arm starts (rad).
    pub start_q: [f64; 7],
    /// Whether the `franka` backend insists on a real-time kernel (see [`RealtimePolicy`]).
    pub realtime: RealtimePolicy,
    /// The simulated arm's clock rate relative to nominal 1 kHz (`sim` backend): a real
    /// controller's clock is its own, close to but never exactly the PC's, and this lets the
    /// whole stack be run against a robot clock that is off (e.g. 0.95 or 1.04).
    pub sim_clock_rate: f64,
}

/// What the `franka` backend does about real-time scheduling (franka-rs's `RealtimeConfig`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RealtimePolicy {
    /// Refuse to connect unless the kernel is PREEMPT_RT and the control thread can be made
    /// SCHED_FIFO (Franka's requirement for a real arm).
    Enforce,
    /// Connect on any kernel (a simulator, a first trial): the loop may then miss the robot's
    /// 1 ms cycles under load.
    Ignore,
}

/// Which arm driver a bilbo-arm runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ArmBackendKind {
    /// The simulated Franka (the default: everything runs without a lab).
    Sim,
    /// A real FER or FR3 over FCI (franka-rs).
    Franka,
}

/// Which limits the planner plans against.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum EnvelopeKind {
    /// One envelope for both arms: the element-wise strictest of the two (the paper's choice,
    /// so the same primitive can be mirrored to either arm).
    #[serde(rename = "strictest")]
    Strictest,
    /// Each arm's own limits.
    #[serde(rename = "per-arm")]
    PerArm,
}

/// Limit envelope settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LimitsConfig {
    /// Fraction of the limits the planner may use, in (0, 1]; positions shrink about the centre.
    pub margin: f64,
    /// Strictest-of-both or per-arm.
    pub envelope: EnvelopeKind,
    /// How far (rad) the robot's measured joint position may lead the planned one, for the
    /// FR3's position-dependent velocity limit: the planner keeps every velocity under the curve
    /// at a position this much closer to the joint's limit than planned. A controller that
    /// judges the commanded velocity at the *measured* position (franka-sim does) then accepts
    /// the plan while the arm tracks within this distance. 0 plans on the curve at the planned
    /// position. No effect on a FER (no curve).
    pub curve_tracking_rad: f64,
    /// Largest |velocity| (rad/s, backward difference) accepted as "at rest" at the start and end.
    pub rest_velocity: f64,
    /// Largest |acceleration| (rad/s², backward difference) accepted as "at rest".
    pub rest_acceleration: f64,
}

/// The constrained method (the paper's three, plus the unconstrained reproduction).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Hash)]
pub enum Method {
    /// The unconstrained reproduction of the demonstration (Opt-DMP basis without limits).
    #[serde(rename = "none")]
    None,
    /// Uniform slow-down of a classical DMP until the limits hold.
    #[serde(rename = "tau")]
    Tau,
    /// Temporal coupling (Dahlin & Karayiannidis 2021).
    #[serde(rename = "tc")]
    Tc,
    /// Optimisation-based DMP (Sidiropoulos et al. 2023), solved with Clarabel.
    #[serde(rename = "opt")]
    Opt,
}

impl Method {
    /// All methods.
    pub const ALL: [Method; 4] = [Method::None, Method::Tau, Method::Tc, Method::Opt];

    /// The config/CLI name.
    pub fn name(self) -> &'static str {
        match self {
            Method::None => "none",
            Method::Tau => "tau",
            Method::Tc => "tc",
            Method::Opt => "opt",
        }
    }
}

/// How the classical DMP's forcing term is scaled (`docs/dmps.md`, "The classical DMP"): the
/// `g − y0` factor explodes when the goal is near the start, where reference code silently
/// zeroes the joint.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum ForcingScaling {
    /// Ijspeert's `x (g − y0)`. A joint with |g − y0| below `min_goal_offset` is an error.
    #[serde(rename = "goal-offset")]
    GoalOffset,
    /// `x · range`, the demonstration's range of the joint (dmpbbo's amplitude scaling): robust
    /// when g ≈ y0, and identical in shape for unchanged goals.
    #[serde(rename = "amplitude")]
    Amplitude,
    /// `x` alone (Hoffmann et al. 2009 style).
    #[serde(rename = "none")]
    Unscaled,
}

/// Objective of the Opt-DMP QP.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum OptObjective {
    /// Stay close to the unconstrained positions (the paper's choice).
    #[serde(rename = "position")]
    Position,
    /// Stay close to the unconstrained velocities (Sidiropoulos' DMP*_v).
    #[serde(rename = "velocity")]
    Velocity,
    /// `blend · J_position + (1 − blend) · J_velocity`.
    #[serde(rename = "blend")]
    Blend,
}

/// Where the Opt-DMP constraints are imposed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum ConstraintGrid {
    /// On every 1 ms sample, on the backward differences the Franka controller computes: the
    /// result is exactly what the robot checks (the default).
    #[serde(rename = "execution")]
    Execution,
    /// On `constraint_points` evenly spaced phase points, on the analytic derivatives (the
    /// paper's formulation; can overshoot between points).
    #[serde(rename = "points")]
    Points,
}

/// How the Opt-DMP QP is assembled.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum ConstraintStrategy {
    /// Constraint generation: start from the equalities, add the worst violated sample of each
    /// run of violations, re-solve until none is left (the same optimum, far fewer rows).
    #[serde(rename = "lazy")]
    Lazy,
    /// Every candidate row at once (the paper's literal QP; slow).
    #[serde(rename = "dense")]
    Dense,
}

/// Planner settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlannerConfig {
    /// The default method.
    pub method: Method,
    /// The classical DMP used by tau-DMP and TC-DMP.
    pub classical: ClassicalConfig,
    /// tau-DMP.
    pub tau: TauConfig,
    /// TC-DMP.
    pub tc: TcConfig,
    /// Opt-DMP.
    pub opt: OptConfig,
}

/// Classical (Ijspeert/Dahlin) DMP.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ClassicalConfig {
    /// Number of kernels H.
    pub kernels: usize,
    /// Spring constant K = α_z β_z.
    pub stiffness: f64,
    /// Damping D = α_z.
    pub damping: f64,
    /// Phase decay α_s.
    pub alpha_s: f64,
    /// Forcing-term scaling.
    pub scaling: ForcingScaling,
    /// With `goal-offset` scaling, |g − y0| (rad) below which a joint is rejected.
    pub min_goal_offset: f64,
    /// The rollout continues until every joint is within this distance of the goal (rad) ...
    pub settle_position: f64,
    /// ... and slower than this (rad/s), so the trajectory ends at rest.
    pub settle_velocity: f64,
    /// Longest rollout at nominal speed (s) before the planner gives up; a rollout slowed down
    /// by k may take k times as long.
    pub max_duration: f64,
}

/// tau-DMP.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TauConfig {
    /// Relative increase of τ after a failed verification.
    pub step: f64,
    /// Largest slow-down factor τ/τ_demo tried.
    pub max_factor: f64,
}

/// TC-DMP.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TcConfig {
    /// γ_nom: rate at which τ returns to τ0.
    pub gamma_nominal: f64,
    /// Initial γ_a of the acceleration potential.
    pub gamma_a: f64,
    /// ε of the capped barrier.
    pub eps: f64,
    /// Increment of γ_a in the offline search.
    pub gamma_a_step: f64,
    /// Largest γ_a the search tries.
    pub gamma_a_max: f64,
}

/// Opt-DMP.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OptConfig {
    /// Number of GMP kernels N.
    pub kernels: usize,
    /// Kernel width factor s_σ.
    pub width: f64,
    /// Objective evaluation points M_o.
    pub objective_points: usize,
    /// Objective.
    pub objective: OptObjective,
    /// Position weight of the `blend` objective, in [0, 1].
    pub blend: f64,
    /// Where constraints are imposed.
    pub constraint_grid: ConstraintGrid,
    /// Constraint points M_c for the `points` grid.
    pub constraint_points: usize,
    /// Lazy (constraint generation) or dense assembly.
    pub strategy: ConstraintStrategy,
    /// Impose the jerk limit too (FCI rejects jerk violations).
    pub jerk: bool,
    /// Largest number of constraint-generation rounds per joint.
    pub max_rounds: usize,
    /// When the QP is infeasible, lengthen τ by this factor and retry ...
    pub tau_growth: f64,
    /// ... up to this multiple of the demonstration's duration.
    pub max_tau_factor: f64,
    /// Clarabel's iteration limit.
    pub max_iter: u32,
}
