//! Fitting a take into the arms' workspace.
//!
//! A take is recorded wherever the person stood. The pipeline places the hands' starting
//! midpoint at a configured point between the arms, but a take that is larger, turned, or
//! simply recorded by a taller person can still leave an arm's reachable, well-conditioned
//! region. Rather than refuse it, the planner moves the demonstration as a whole: translate it,
//! turn it about the vertical through the hands' starting midpoint (positions and gripper
//! orientations together), and, if that is not enough, scale each hand's motion about its own
//! start. The hands keep their relation at the start, and the gripper distance for a bag comes
//! from the hand distance *fraction*, which none of these change.
//!
//! The search minimises a reachability deficit: on samples of the path (about `EVAL_RATE_HZ`),
//! each arm's best joint-limit margin over a coarse q7 sweep of the closed-form IK, counted
//! where it falls short of `MARGIN_RAD` (a sample with no solution counts as a full radian
//! short). A pattern search from "no change" tries one parameter at a time, halves its steps
//! when nothing improves, and stops at the first transform without deficit — so the fit is the
//! small change that makes the take reachable, not an arbitrary one. A tiny penalty on the size
//! of the change breaks ties toward "less".

use bilbo_demonstration::{BimanualHandPath, Frames};
use bilbo_kinematics::analytic_ik::solve;
use bilbo_kinematics::{JointLimits, Tool};
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use serde::Serialize;

/// The margin (rad, to the nearest joint limit of the planner envelope) a fitted take keeps.
pub const MARGIN_RAD: f64 = 0.1;
/// Samples per second of the path on which reachability is evaluated.
pub const EVAL_RATE_HZ: f64 = 15.0;
/// q7 values per evaluated sample.
const Q7_SWEEP: usize = 24;
/// The search's bounds: translation per axis (m), turn (degrees), smallest scale.
pub const MAX_SHIFT_M: f64 = 0.25;
/// Largest turn about the vertical (degrees).
pub const MAX_TURN_DEG: f64 = 45.0;
/// Smallest scale of the hands' motion.
pub const MIN_SCALE: f64 = 0.7;

/// The transform applied to a take, for `plan.json`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Fit {
    /// Translation in the world frame (m; z is up).
    pub translation_m: [f64; 3],
    /// Turn about the vertical through the hands' starting midpoint (degrees).
    pub rotation_deg: f64,
    /// Scale of each hand's motion about its start (1 = none).
    pub scale: f64,
    /// Why the take needed it.
    pub reason: String,
}

/// Why no fit exists.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error(
    "the take cannot be fitted into the arms' workspace: at sample {sample} the {arm} hand is {distance_m:.3} m from its shoulder ({detail}), even after the best placement found (shift [{:.3}, {:.3}, {:.3}] m, turn {turn_deg:.1} deg, scale {scale:.2}; the search allows ±{MAX_SHIFT_M} m, ±{MAX_TURN_DEG} deg, scale >= {MIN_SCALE})",
    shift_m[0], shift_m[1], shift_m[2]
)]
pub struct NoFit {
    /// The worst sample after the best fit.
    pub sample: usize,
    /// "left" / "right".
    pub arm: &'static str,
    /// Its hand's distance from the arm's shoulder (m).
    pub distance_m: f64,
    /// What is wrong there.
    pub detail: String,
    /// The best transform found.
    pub shift_m: [f64; 3],
    /// Its turn (degrees).
    pub turn_deg: f64,
    /// Its scale.
    pub scale: f64,
}

/// Transform parameters: shift x, y, z (m), turn (rad), scale.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Params([f64; 5]);

impl Params {
    const IDENTITY: Params = Params([0.0, 0.0, 0.0, 0.0, 1.0]);

    fn size(&self) -> f64 {
        let [x, y, z, turn, scale] = self.0;
        (x * x + y * y + z * z).sqrt() / 0.1 + turn.abs() / 20f64.to_radians() + (1.0 - scale) / 0.1
    }

    fn clamped(mut self) -> Params {
        for v in &mut self.0[..3] {
            *v = v.clamp(-MAX_SHIFT_M, MAX_SHIFT_M);
        }
        let turn = MAX_TURN_DEG.to_radians();
        self.0[3] = self.0[3].clamp(-turn, turn);
        self.0[4] = self.0[4].clamp(MIN_SCALE, 1.0);
        self
    }
}

/// What the fit works on: each hand's world poses and the arms' frames and limits.
pub struct FitProblem<'a> {
    /// The processed take.
    pub path: &'a BimanualHandPath,
    /// World ← each arm's base.
    pub frames: &'a Frames,
    /// Each arm's planner-envelope joint limits (left, right).
    pub limits: [&'a JointLimits; 2],
    /// The gripper.
    pub tool: &'a Tool,
    /// Height of the shoulder above the base (m), for messages.
    pub shoulder_height_m: f64,
}

impl std::fmt::Debug for FitProblem<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("FitProblem").finish_non_exhaustive()
    }
}

/// The deficit of one arm at one sample, and why.
struct Shortfall {
    deficit: f64,
    detail: String,
}

impl FitProblem<'_> {
    fn bases(&self) -> [&Isometry3<f64>; 2] {
        [
            &self.frames.world_from_left_base,
            &self.frames.world_from_right_base,
        ]
    }

    fn hands(&self) -> [&Vec<Isometry3<f64>>; 2] {
        [&self.path.left, &self.path.right]
    }

    /// The hand path transformed by `p`, in each arm's base frame.
    fn transformed(&self, p: &Params) -> [Vec<Isometry3<f64>>; 2] {
        let bases = self.bases();
        let hands = self.hands();
        let world_start = |h: usize| bases[h] * Point3::from(hands[h][0].translation.vector);
        let centre = Point3::from(0.5 * (world_start(0).coords + world_start(1).coords));
        let [x, y, z, turn, scale] = p.0;
        let rot = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), turn);
        let shift = Vector3::new(x, y, z);
        std::array::from_fn(|h| {
            let start = world_start(h);
            hands[h]
                .iter()
                .map(|pose| {
                    let world = bases[h] * pose;
                    let p = start + scale * (Point3::from(world.translation.vector) - start);
                    let p = centre + rot * (p - centre) + shift;
                    let moved =
                        Isometry3::from_parts(Translation3::from(p.coords), rot * world.rotation);
                    bases[h].inverse() * moved
                })
                .collect()
        })
    }

    /// The evaluated samples' indices.
    fn samples(&self) -> Vec<usize> {
        let n = self.path.left.len();
        let stride = ((self.path.rate_hz / EVAL_RATE_HZ).ceil() as usize).max(1);
        let mut out: Vec<usize> = (0..n).step_by(stride).collect();
        if n > 0 && out.last() != Some(&(n - 1)) {
            out.push(n - 1);
        }
        out
    }

    fn shortfall(&self, arm: usize, pose: &Isometry3<f64>) -> Shortfall {
        let limits = self.limits[arm];
        let (lo, hi) = (limits.q_min[6], limits.q_max[6]);
        let mid: [f64; 7] = std::array::from_fn(|j| 0.5 * (limits.q_min[j] + limits.q_max[j]));
        let mut best: Option<f64> = None;
        for k in 0..Q7_SWEEP {
            let q7 = lo + (hi - lo) * (k as f64 + 0.5) / Q7_SWEEP as f64;
            if let Ok(solutions) = solve(pose, q7, self.tool, limits, &mid) {
                for s in solutions.iter() {
                    let m = limits.margin(&s.q);
                    best = Some(best.map_or(m, |b: f64| b.max(m)));
                }
            }
        }
        match best {
            None => Shortfall {
                deficit: 1.0 + MARGIN_RAD,
                detail: "no joint configuration within the limits reaches that pose".into(),
            },
            Some(m) if m < MARGIN_RAD => Shortfall {
                deficit: MARGIN_RAD - m,
                detail: format!(
                    "reachable only {m:.3} rad from a joint limit, less than the {MARGIN_RAD} rad kept"
                ),
            },
            Some(_) => Shortfall {
                deficit: 0.0,
                detail: String::new(),
            },
        }
    }

    /// Total deficit, and the worst (sample, arm, shortfall).
    fn evaluate(&self, p: &Params, samples: &[usize]) -> (f64, Option<(usize, usize, Shortfall)>) {
        let paths = self.transformed(p);
        let mut total = 0.0;
        let mut worst: Option<(usize, usize, Shortfall)> = None;
        for &i in samples {
            for (arm, path) in paths.iter().enumerate() {
                let s = self.shortfall(arm, &path[i]);
                total += s.deficit;
                if s.deficit > 0.0 && worst.as_ref().is_none_or(|w| s.deficit > w.2.deficit) {
                    worst = Some((i, arm, s));
                }
            }
        }
        (total, worst)
    }

    /// Whether the take as it is already keeps the margin everywhere.
    pub fn fits_as_is(&self) -> bool {
        self.evaluate(&Params::IDENTITY, &self.samples()).0 == 0.0
    }

    /// Searches the smallest transform that makes the take reachable with margin, and applies
    /// it to a copy of the path. `reason` says why the fit was asked for; `also` are samples to
    /// evaluate besides the regular ones (the sample the IK failed at).
    ///
    /// # Errors
    /// [`NoFit`] naming the worst sample, arm and reason after the best transform found.
    pub fn fit(&self, reason: &str, also: &[usize]) -> Result<(BimanualHandPath, Fit), NoFit> {
        let mut samples = self.samples();
        let n = self.path.left.len();
        samples.extend(also.iter().copied().filter(|&i| i < n));
        samples.sort_unstable();
        samples.dedup();
        let objective = |p: &Params| {
            let (deficit, _) = self.evaluate(p, &samples);
            (deficit, deficit + 1e-3 * p.size())
        };
        let mut best = Params::IDENTITY;
        let (mut deficit, mut value) = objective(&best);
        let mut steps = [0.08, 0.08, 0.08, 10f64.to_radians(), 0.05];
        let floor = [0.005, 0.005, 0.005, 0.5f64.to_radians(), 0.005];
        while deficit > 0.0 && steps.iter().zip(&floor).any(|(s, f)| s >= f) {
            let mut improved = None;
            for d in 0..5 {
                if steps[d] < floor[d] {
                    continue;
                }
                for sign in [-1.0, 1.0] {
                    let mut c = best;
                    c.0[d] += sign * steps[d];
                    let c = c.clamped();
                    if c == best {
                        continue;
                    }
                    let (cd, cv) = objective(&c);
                    if cv < improved.map_or(value, |(_, _, v)| v) {
                        improved = Some((c, cd, cv));
                    }
                }
            }
            match improved {
                Some((c, cd, cv)) => {
                    best = c;
                    deficit = cd;
                    value = cv;
                }
                None => steps.iter_mut().for_each(|s| *s *= 0.5),
            }
        }
        if deficit > 0.0 {
            let (_, worst) = self.evaluate(&best, &samples);
            let (sample, arm, shortfall) = worst.unwrap_or((
                0,
                0,
                Shortfall {
                    deficit,
                    detail: "unreachable".into(),
                },
            ));
            let paths = self.transformed(&best);
            let hand = paths[arm][sample].translation.vector;
            let shoulder = Vector3::new(0.0, 0.0, self.shoulder_height_m);
            let [x, y, z, turn, scale] = best.0;
            return Err(NoFit {
                sample,
                arm: if arm == 0 { "left" } else { "right" },
                distance_m: (hand - shoulder).norm(),
                detail: shortfall.detail,
                shift_m: [x, y, z],
                turn_deg: turn.to_degrees(),
                scale,
            });
        }
        let [left, right] = self.transformed(&best);
        let mut path = self.path.clone();
        path.left = left;
        path.right = right;
        let [x, y, z, turn, scale] = best.0;
        Ok((
            path,
            Fit {
                translation_m: [x, y, z],
                rotation_deg: turn.to_degrees(),
                scale,
                reason: reason.to_string(),
            },
        ))
    }
}
