//! The planner: the demonstration's fling planned once per method and kept, and each checked
//! request turned into a verified motion.
//!
//! - **Dynamic primitive** (method m): the fling of method m (planned by
//!   [`bilbo_motion_planning::plan_bimanual`] on first use and kept, failures too: planning is
//!   deterministic, so a method that failed once fails again), preceded by the slow
//!   [`crate::approach`] from the request's start to the fling's first sample. The approach ends
//!   at rest exactly on that sample and the fling starts from rest there, so the two are joined
//!   on it (it appears once). A start already equal to the fling's first sample (to 1e-9 rad,
//!   the verifier's start tolerance) gets no approach; its first sample is then set to the
//!   request's start exactly, so header and first sample agree bit for bit.
//! - **Refinement step**: [`bilbo_motion_planning::plan_refinement_move`] — each gripper moves half the
//!   step along world x, in opposite directions, orientation kept, quasi-static.
//!
//! Either way the whole motion is verified for both arms against their own limits from the
//! request's start ([`Motion::verify`]) before it can be published.
//!
//! The bag is checked ([`crate::check_request`]) but does not change the plan: the planner
//! library has one primitive per demonstration, whatever the bag.

use std::collections::HashMap;

use bilbo_config::{BilboConfig, JOINTS, JointLimits, Method};
use bilbo_motion_planning::from_recording::JointDemos;
use bilbo_motion_planning::{
    GripperFrames, MoveError, MoveSettings, PlanError, plan_bimanual, plan_refinement_move,
    rest_tolerance,
};
use bilbo_shm_types::RobotModelCode;
use bilbo_trajectory::{Joints, RestTolerance};

use crate::approach::{ApproachError, ApproachSettings, MIDPOINT_SPEED_BOUND_M_S, plan_approach};
use crate::codes::{method_code, model_code};
use crate::error::ServeError;
use crate::motion::{Motion, VerifiedMotion};
use crate::request::{CheckedRequest, Task};

/// A start this close to the fling's first sample (rad, every joint) needs no approach: the
/// verifier's own start-pose tolerance.
pub const SAME_POSE_RAD: f64 = 1e-9;

/// The fling of one method, as planned from the demonstration.
#[derive(Debug, Clone, PartialEq)]
pub struct Fling {
    /// The method.
    pub method: Method,
    /// Left arm positions (1 kHz).
    pub left: Vec<Joints>,
    /// Right arm positions (1 kHz).
    pub right: Vec<Joints>,
    /// Its duration (s).
    pub duration_s: f64,
    /// How long planning it took (ms, the planner's own timing).
    pub planning_ms: f64,
    /// The planner's warnings, each prefixed with its arm.
    pub warnings: Vec<String>,
}

/// How the small moves are timed.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Settings {
    /// The approach before a fling.
    pub approach: ApproachSettings,
    /// The refinement moves (only the `refinement_*` and `max_refinement_delta_m` keys are used).
    pub refinement: MoveSettings,
}

/// The planner cannot start.
#[derive(Debug, Clone, thiserror::Error)]
pub enum SetupError {
    /// The configuration's frames cannot be resolved.
    #[error("gripper frames: {0}")]
    Frames(MoveError),
    /// A move setting is out of its domain.
    #[error("move settings: {0}")]
    Moves(MoveError),
    /// The approach's speed target is out of its domain.
    #[error("approach settings: {0}")]
    Approach(ApproachError),
}

/// The planner: configuration, demonstration, the flings planned so far.
#[derive(Debug)]
pub struct PlannerService {
    config: BilboConfig,
    demos: JointDemos,
    settings: Settings,
    frames: GripperFrames,
    limits: [JointLimits; 2],
    robots: [RobotModelCode; 2],
    rest: RestTolerance,
    flings: HashMap<Method, Result<Fling, ServeError>>,
}

impl PlannerService {
    /// A planner for `demos` under `config`; nothing is planned yet.
    ///
    /// # Errors
    /// Unresolvable frames or settings out of their domain ([`SetupError`]).
    pub fn new(
        config: BilboConfig,
        demos: JointDemos,
        settings: Settings,
    ) -> Result<PlannerService, SetupError> {
        let frames = GripperFrames::from_config(&config).map_err(SetupError::Frames)?;
        settings.refinement.validate().map_err(SetupError::Moves)?;
        settings
            .approach
            .moves
            .validate()
            .map_err(SetupError::Moves)?;
        let speed = settings.approach.max_midpoint_speed_m_s;
        if !(speed.is_finite() && speed > 0.0 && speed <= MIDPOINT_SPEED_BOUND_M_S) {
            return Err(SetupError::Approach(ApproachError::InvalidSpeed(speed)));
        }
        let (left, right) = config.arm_limits();
        Ok(PlannerService {
            robots: [
                model_code(config.arms.left.robot),
                model_code(config.arms.right.robot),
            ],
            rest: rest_tolerance(&config),
            limits: [left, right],
            frames,
            flings: HashMap::new(),
            settings,
            demos,
            config,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &BilboConfig {
        &self.config
    }

    /// The joint-space demonstration.
    pub fn demos(&self) -> &JointDemos {
        &self.demos
    }

    /// The frames the midpoint and gripper distance are measured in.
    pub fn frames(&self) -> &GripperFrames {
        &self.frames
    }

    /// The robot models (left, right) every trajectory is verified for.
    pub fn robots(&self) -> [RobotModelCode; 2] {
        self.robots
    }

    /// Whether `method`'s fling has been planned (or has failed) already.
    pub fn has_fling(&self, method: Method) -> bool {
        self.flings.contains_key(&method)
    }

    /// `method`'s fling, planned now if it was not yet.
    ///
    /// # Errors
    /// [`ServeError::Fling`]: the planner's error (kept: the next call returns it again).
    pub fn fling(&mut self, method: Method) -> Result<&Fling, ServeError> {
        let (demos, config) = (&self.demos, &self.config);
        self.flings
            .entry(method)
            .or_insert_with(|| plan_fling(demos, method, config))
            .as_ref()
            .map_err(Clone::clone)
    }

    /// The verified motion for `request`.
    ///
    /// # Errors
    /// Any [`ServeError`] but the request checks': the fling's, the approach's or the
    /// refinement's failure, or the verification's first violation.
    pub fn plan(&mut self, request: &CheckedRequest) -> Result<VerifiedMotion, ServeError> {
        let motion = match request.task {
            Task::DynamicPrimitive(method) => self.dynamic_primitive(request, method)?,
            Task::Refinement { step_m } => {
                let [left, right] = plan_refinement_move(
                    request.start,
                    step_m,
                    &self.settings.refinement,
                    &self.config,
                )
                .map_err(|source| ServeError::Refinement { step_m, source })?;
                Motion {
                    request_id: request.request_id,
                    kind: request.kind(),
                    method: request.method(),
                    start: request.start,
                    left: left.positions,
                    right: right.positions,
                    approach_samples: 0,
                    approach_peak_midpoint_speed_m_s: None,
                }
            }
        };
        motion.verify([&self.limits[0], &self.limits[1]], self.rest)
    }

    fn dynamic_primitive(
        &mut self,
        request: &CheckedRequest,
        method: Method,
    ) -> Result<Motion, ServeError> {
        let (demos, config) = (&self.demos, &self.config);
        let fling = match self
            .flings
            .entry(method)
            .or_insert_with(|| plan_fling(demos, method, config))
        {
            Ok(f) => &*f,
            Err(e) => return Err(e.clone()),
        };
        let (Some(first_left), Some(first_right)) = (fling.left.first(), fling.right.first())
        else {
            return Err(ServeError::Fling {
                method: method.name(),
                reason: "the planner returned an empty trajectory".into(),
                not_executable: false,
            });
        };
        let goal = [*first_left, *first_right];
        let start = request.start;
        let same =
            (0..2).all(|a| (0..JOINTS).all(|j| (start[a][j] - goal[a][j]).abs() <= SAME_POSE_RAD));
        let (mut left, mut right, approach_samples, peak) = if same {
            (
                Vec::with_capacity(fling.left.len()),
                Vec::with_capacity(fling.right.len()),
                0,
                None,
            )
        } else {
            let a = plan_approach(
                start,
                goal,
                [&self.limits[0], &self.limits[1]],
                &self.frames,
                &self.settings.approach,
                self.rest,
            )?;
            let n = a.left.len();
            (a.left, a.right, n, Some(a.peak_midpoint_speed_m_s))
        };
        // The approach ends exactly on the fling's first sample: join on it.
        let skip = usize::from(!same);
        left.extend_from_slice(&fling.left[skip..]);
        right.extend_from_slice(&fling.right[skip..]);
        if same {
            left[0] = start[0];
            right[0] = start[1];
        }
        Ok(Motion {
            request_id: request.request_id,
            kind: request.kind(),
            method: method_code(method),
            start,
            left,
            right,
            approach_samples,
            approach_peak_midpoint_speed_m_s: peak,
        })
    }
}

fn plan_fling(
    demos: &JointDemos,
    method: Method,
    config: &BilboConfig,
) -> Result<Fling, ServeError> {
    match plan_bimanual(&demos.left, &demos.right, method, config) {
        Ok((left, right)) => {
            let mut warnings = Vec::new();
            for (arm, plan) in [("left", &left), ("right", &right)] {
                for w in &plan.report.warnings {
                    warnings.push(format!("{arm} arm: {w}"));
                }
            }
            Ok(Fling {
                method,
                duration_s: left.report.duration_s,
                planning_ms: left.report.timings.total_ms,
                warnings,
                left: left.trajectory.positions,
                right: right.trajectory.positions,
            })
        }
        Err(e) => Err(ServeError::Fling {
            method: method.name(),
            not_executable: matches!(e, PlanError::NotExecutable { .. }),
            reason: e.to_string(),
        }),
    }
}
