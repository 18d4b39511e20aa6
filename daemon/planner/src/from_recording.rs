//! A two-hand motion-capture recording → joint-space demonstrations for both arms: read the
//! recording, clean it into a bimanual hand path in each arm's base frame
//! (`bilbo-demonstration`), and follow each hand with its arm's gripper by path IK
//! (`bilbo-kinematics`) inside the arm's planner envelope.

use std::path::Path;
use std::time::Instant;

use bilbo_config::BilboConfig;
use bilbo_demonstration::{BimanualHandPath, Pipeline};
use bilbo_kinematics::path_ik::{PathIkConfig, best_solution, solve_path};
use bilbo_kinematics::{JointLimits as IkLimits, Tool};
use bilbo_mocap::{RigidBodyOptions, RigidBodyRecording, read_motive_csv};
use bilbo_trajectory::{JointDemo, Joints};
use serde::Serialize;

use crate::error::PlanError;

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
    /// Samples solved by the damped-least-squares fallback, per arm.
    pub ik_dls_samples: [usize; 2],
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

/// IK of both hands of a processed hand path.
pub fn joint_demos_from_path(
    path: &BimanualHandPath,
    config: &BilboConfig,
    started: Instant,
) -> Result<JointDemos, PlanError> {
    let (left_env, right_env) = config.planner_envelopes();
    let tool = Tool::franka_hand();
    let step = config.ik.max_joint_velocity / path.rate_hz;
    let solve = |arm: &'static str,
                 poses: &[nalgebra::Isometry3<f64>],
                 env: &bilbo_config::JointLimits,
                 seed: &Joints|
     -> Result<(Vec<Joints>, f64, usize), PlanError> {
        let err = |source| PlanError::Kinematics { arm, source };
        let limits = IkLimits::new(env.q_min, env.q_max).map_err(err)?;
        let mut ik = PathIkConfig::new(step, *seed);
        ik.singularity_weight = config.ik.singularity_weight;
        let first = poses.first().ok_or_else(|| {
            PlanError::Dmp(bilbo_dmp::DmpError::Demo("the hand path is empty".into()))
        })?;
        let q0 = best_solution(first, seed, &tool, &limits, &ik, 64).map_err(err)?;
        let sol = solve_path(poses, &q0, &tool, &limits, &ik).map_err(err)?;
        Ok((sol.joints, sol.largest_step, sol.dls_samples.len()))
    };
    // The arms are independent: solve them on two cores.
    let (left, right) = rayon::join(
        || solve("left", &path.left, &left_env, &config.ik.seed_left),
        || solve("right", &path.right, &right_env, &config.ik.seed_right),
    );
    let (left, left_step, left_dls) = left?;
    let (right, right_step, right_dls) = right?;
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
            ik_dls_samples: [left_dls, right_dls],
            elapsed_ms: started.elapsed().as_secs_f64() * 1e3,
        },
        left: demo(left)?,
        right: demo(right)?,
        hand_distance_fraction: path.hand_distance_fraction.clone(),
    })
}
