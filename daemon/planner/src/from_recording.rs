//! A two-hand motion-capture recording → joint-space demonstrations for both arms: read the
//! recording, clean it into a bimanual hand path in each arm's base frame
//! (`bilbo-demonstration`), and follow each hand with its arm's gripper by path IK
//! (`bilbo-kinematics`) inside the arm's planner envelope.

use std::path::Path;
use std::time::Instant;

use bilbo_config::BilboConfig;
use bilbo_demonstration::{BimanualHandPath, Pipeline};
use bilbo_kinematics::global_path_ik::{GlobalPathIkConfig, solve_path_global};
use bilbo_kinematics::path_ik::{PathIkConfig, best_solution, solve_path};
use bilbo_kinematics::{JointLimits as IkLimits, KinematicsError, Tool};
use bilbo_mocap::{RigidBodyOptions, RigidBodyRecording, read_motive_csv};
use bilbo_trajectory::{JointDemo, Joints};
use serde::Serialize;

use crate::error::PlanError;
use crate::workspace_fit::{Fit, FitProblem};

/// Both arms' joint-space demonstrations and what it took to get them.
#[derive(Debug, Clone)]
pub struct JointDemos {
    /// The left arm.
    pub left: JointDemo,
    /// The right arm.
    pub right: JointDemo,
    /// Hand distance / its maximum, per sample (sets the gripper distance for a bag's width).
    pub hand_distance_fraction: Vec<f64>,
    /// Summary for `plan.json`.
    pub summary: DemonstrationSummary,
}

/// What processing and IK did, for `plan.json`.
#[derive(Debug, Clone, Serialize)]
pub struct DemonstrationSummary {
    /// Samples and rate of the joint demos.
    pub samples: usize,
    /// Rate (Hz).
    pub rate_hz: f64,
    /// Largest rotation removed by the main-axis filter per hand (rad).
    pub removed_rotation_peak_rad: [f64; 2],
    /// Amplitude factor applied to stay within reach (1 = none).
    pub reach_scale_factor: f64,
    /// Largest hand distance (m), what fraction 1 means.
    pub max_hand_distance_m: f64,
    /// Largest per-sample joint step of the IK path, per arm (rad).
    pub ik_largest_step_rad: [f64; 2],
    /// The fastest joint motion of the IK path, per arm (rad/s of demonstration time).
    pub ik_largest_velocity_rad_s: [f64; 2],
    /// Samples solved by the damped-least-squares fallback, per arm.
    pub ik_dls_samples: [usize; 2],
    /// The transform that fitted the take into the arms' workspace (`None`: used as it is).
    pub fit: Option<Fit>,
    /// Time to read + process + IK (ms).
    pub elapsed_ms: f64,
}

/// Reads a Motive CSV recording with the configured hand names and converts it.
pub fn joint_demos_from_motive(path: &Path, config: &BilboConfig) -> Result<JointDemos, PlanError> {
    let started = Instant::now();
    let names = [
        config.demonstration.left_body.clone(),
        config.demonstration.right_body.clone(),
    ];
    let recording = read_motive_csv(path, &RigidBodyOptions::bodies(names))?;
    joint_demos_from_recording(&recording, config, started)
}

/// Converts a rigid-body recording (Motive, C3D or the synthetic fling).
pub fn joint_demos_from_recording(
    recording: &RigidBodyRecording,
    config: &BilboConfig,
    started: Instant,
) -> Result<JointDemos, PlanError> {
    let path = Pipeline::new(config.demonstration.clone())?.run(recording)?;
    joint_demos_from_path(&path, config, started)
}

/// IK of both hands of a processed hand path; a take that either arm cannot follow is fitted
/// into the workspace first (when `ik.workspace_fit` is on) and solved again.
pub fn joint_demos_from_path(
    path: &BimanualHandPath,
    config: &BilboConfig,
    started: Instant,
) -> Result<JointDemos, PlanError> {
    let (left_env, right_env) = config.planner_envelopes();
    let limits = |arm: &'static str, env: &bilbo_config::JointLimits| {
        IkLimits::new(env.q_min, env.q_max).map_err(|source| PlanError::Kinematics { arm, source })
    };
    let limits = [limits("left", &left_env)?, limits("right", &right_env)?];
    let tool = Tool::franka_hand();
    let (mut solved, mut fit) = (solve_both(path, config, &limits, &tool), None);
    let mut fitted_path = None;
    let first_failure = match &solved {
        Err(PlanError::Kinematics { arm, source }) if config.ik.workspace_fit => {
            failed_sample(source).map(|i| (*arm, source.clone(), i))
        }
        _ => None,
    };
    if let Some((arm, source, index)) = first_failure {
        let frames = config.demonstration.frames.resolve()?;
        let problem = FitProblem {
            path,
            frames: &frames,
            limits: [&limits[0], &limits[1]],
            tool: &tool,
            shoulder_height_m: config.demonstration.reach.shoulder_height_m,
        };
        let reason = format!("as recorded, the {arm} arm cannot follow it: {source}");
        // The fit checks samples at 15 Hz plus every sample the IK has failed at; a fitted
        // take that fails at another sample is fitted again with that sample too.
        let mut failed_at = vec![index];
        for _ in 0..FIT_ATTEMPTS {
            let (moved, applied) = problem.fit(&reason, &failed_at)?;
            solved = solve_both(&moved, config, &limits, &tool);
            fit = Some(applied);
            fitted_path = Some(moved);
            match &solved {
                Err(PlanError::Kinematics { source, .. }) => match failed_sample(source) {
                    Some(i) if !failed_at.contains(&i) => failed_at.push(i),
                    _ => break,
                },
                _ => break,
            }
        }
    }
    let [(left, left_sol), (right, right_sol)] = solved?;
    let path = fitted_path.as_ref().unwrap_or(path);
    let left_step = left_sol.0;
    let right_step = right_sol.0;
    let (left_dls, right_dls) = (left_sol.1, right_sol.1);
    let demo = |rows: Vec<Joints>| {
        JointDemo::new(path.rate_hz, rows)
            .map_err(|reason| PlanError::Dmp(bilbo_dmp::DmpError::Demo(reason)))
    };
    let report = &path.report;
    Ok(JointDemos {
        summary: DemonstrationSummary {
            samples: left.len(),
            rate_hz: path.rate_hz,
            removed_rotation_peak_rad: report.removed_rotation_peak_rad,
            reach_scale_factor: report.reach_scale_factor,
            max_hand_distance_m: report.max_hand_distance_m,
            ik_largest_step_rad: [left_step, right_step],
            ik_largest_velocity_rad_s: [left_step * path.rate_hz, right_step * path.rate_hz],
            ik_dls_samples: [left_dls, right_dls],
            fit,
            elapsed_ms: started.elapsed().as_secs_f64() * 1e3,
        },
        left: demo(left)?,
        right: demo(right)?,
        hand_distance_fraction: path.hand_distance_fraction.clone(),
    })
}

/// How often a take is fitted again when the fitted take fails at a sample the fit did not
/// check.
const FIT_ATTEMPTS: usize = 4;

/// The sample a path-IK failure is at, if it is one the workspace fit can act on.
fn failed_sample(e: &KinematicsError) -> Option<usize> {
    match e {
        KinematicsError::Unreachable { index, .. } | KinematicsError::TooFast { index, .. } => {
            Some(*index)
        }
        _ => None,
    }
}

/// Each arm's joint path (both arms on two cores), with its largest step and DLS sample count.
#[allow(clippy::type_complexity)]
fn solve_both(
    path: &BimanualHandPath,
    config: &BilboConfig,
    limits: &[IkLimits; 2],
    tool: &Tool,
) -> Result<[(Vec<Joints>, (f64, usize)); 2], PlanError> {
    let solve = |arm: &'static str, poses: &[nalgebra::Isometry3<f64>], limits, seed: &Joints| {
        if config.ik.local_first
            && let Some(sol) = solve_local(poses, path.rate_hz, seed, tool, limits, config)
        {
            return Ok((sol.joints, (sol.largest_step, sol.dls_samples.len())));
        }
        let mut ik = GlobalPathIkConfig::new(config.ik.max_joint_velocity, *seed);
        ik.q7_grid = config.ik.q7_grid;
        ik.knot_rate_hz = config.ik.knot_rate_hz;
        ik.singularity_weight = config.ik.singularity_weight;
        solve_path_global(poses, path.rate_hz, seed, tool, limits, &ik)
            .map(|sol| (sol.joints, (sol.largest_step, sol.dls_samples.len())))
            .map_err(|source| PlanError::Kinematics { arm, source })
    };
    let (left, right) = rayon::join(
        || solve("left", &path.left, &limits[0], &config.ik.seed_left),
        || solve("right", &path.right, &limits[1], &config.ik.seed_right),
    );
    Ok([left?, right?])
}

/// The sample-by-sample path IK from the best start near the seed, or `None` where it fails
/// (the whole-path choice then takes over).
fn solve_local(
    poses: &[nalgebra::Isometry3<f64>],
    rate_hz: f64,
    seed: &Joints,
    tool: &Tool,
    limits: &IkLimits,
    config: &BilboConfig,
) -> Option<bilbo_kinematics::path_ik::PathIkSolution> {
    let mut ik = PathIkConfig::new(config.ik.local_max_joint_velocity / rate_hz, *seed);
    ik.singularity_weight = config.ik.singularity_weight;
    let q0 = best_solution(poses.first()?, seed, tool, limits, &ik, 64).ok()?;
    solve_path(poses, &q0, tool, limits, &ik).ok()
}
