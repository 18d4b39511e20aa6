//! One surrogate bag for one episode: its state, what the grippers do to it, and its markers.

use chacha20::ChaCha8Rng;
use rand::{RngExt, SeedableRng};
use rand_distr::{Distribution, LogNormal};
use serde::{Deserialize, Serialize};

use crate::error::SurrogateError;
use crate::fling::{Shape, after_fling, raw_intensity};
use crate::markers::{BagGeometry, MarkerLayout, render_frame};
use crate::motion::{Motion, MotionDetector};
use crate::params::SurrogateParams;

/// The paper's two initial states (`docs/surrogate.md`, "State").
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum InitialState {
    /// Hanging extended, rim shut: c 0.1, o 0.05, e 0.9.
    Easy,
    /// Bottom crumpled and folded in, rim shut: c 0.9, o 0.0, e 0.3.
    Hard,
}

impl InitialState {
    /// The nominal state, before the seeded variation.
    pub fn nominal(self) -> Shape {
        match self {
            InitialState::Easy => Shape {
                crumple: 0.1,
                openness: 0.05,
                extension: 0.9,
            },
            InitialState::Hard => Shape {
                crumple: 0.9,
                openness: 0.0,
                extension: 0.3,
            },
        }
    }
}

/// The last fling and what it did.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FlingRecord {
    /// The motion, with its peaks.
    pub motion: Motion,
    /// Its intensity before the seeded factor, `(v_pk/v_ref)² · min(1, a_pk/a_ref)`.
    pub raw_intensity: f64,
    /// The seeded log-normal factor.
    pub factor: f64,
    /// The intensity applied, `raw_intensity · factor`.
    pub intensity: f64,
}

/// What the bag's state is now (for the recording and for tests). Simulated: a surrogate's
/// state, not a measurement of a bag.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct BagState {
    /// Crumple `c` ∈ [0, 1].
    pub crumple: f64,
    /// Openness `o` ∈ [0, 1].
    pub openness: f64,
    /// Extension `e` ∈ [0, 1].
    pub extension: f64,
    /// The gripper distance along the robots' x-axis last observed (m), `None` before the first
    /// observation.
    pub gripper_distance_m: Option<f64>,
    /// That distance was outside the bag's range: the rim is drawn at the nearest end of it.
    pub gripper_distance_out_of_range: bool,
    /// A motion is under way.
    pub moving: bool,
    /// Flings applied so far.
    pub flings: u32,
    /// Quasi-static motions seen so far (peak below the fling threshold: only `d` changed).
    pub quasi_static_motions: u32,
    /// The last fling, if any.
    pub last_fling: Option<FlingRecord>,
    /// Gripper observations ignored because a coordinate or the time was not finite.
    pub ignored_observations: u64,
}

/// One bag, one episode. Pure: time is a parameter, nothing runs on its own.
///
/// Randomness: one seed per episode drives one ChaCha8 generator, in two streams of it — stream
/// 0 for the initial state, the marker layout and each fling's factor, stream 1 for the
/// per-frame noise, occlusion and outliers — so the bag's state does not depend on how many
/// frames were asked for between two flings (a real-time mocap source and an offline experiment
/// see the same bag).
#[derive(Debug)]
pub struct SurrogateBag {
    params: SurrogateParams,
    shape: Shape,
    layout: MarkerLayout,
    dynamics_rng: ChaCha8Rng,
    frame_rng: ChaCha8Rng,
    intensity_factor: LogNormal<f64>,
    detector: MotionDetector,
    /// Last observed TCPs' midpoint (world, m) and gripper distance (m).
    grippers: Option<([f64; 3], f64)>,
    flings: u32,
    quasi_static_motions: u32,
    last_fling: Option<FlingRecord>,
    ignored_observations: u64,
}

/// Stream of the dynamics (state, layout, fling factors).
const DYNAMICS_STREAM: u64 = 0;
/// Stream of the per-frame draws.
const FRAME_STREAM: u64 = 1;

/// The episode's generator, seeded once, as its two streams.
fn generators(seed: u64) -> (ChaCha8Rng, ChaCha8Rng) {
    let mut dynamics = ChaCha8Rng::seed_from_u64(seed);
    dynamics.set_stream(DYNAMICS_STREAM);
    let mut frames = ChaCha8Rng::seed_from_u64(seed);
    frames.set_stream(FRAME_STREAM);
    (dynamics, frames)
}

impl SurrogateBag {
    /// A bag in `initial` state (with the seeded variation), its markers stuck on at seeded
    /// places. Errors if `params` do not validate.
    pub fn new(
        params: &SurrogateParams,
        initial: InitialState,
        seed: u64,
    ) -> Result<Self, SurrogateError> {
        params.validate()?;
        let (mut dynamics_rng, frame_rng) = generators(seed);
        let j = params.initial_jitter;
        let nominal = initial.nominal();
        let mut vary = |v: f64| {
            let dv = if j > 0.0 {
                dynamics_rng.random_range(-j..j)
            } else {
                0.0
            };
            (v + dv).clamp(0.0, 1.0)
        };
        let shape = Shape {
            crumple: vary(nominal.crumple),
            openness: vary(nominal.openness),
            extension: vary(nominal.extension),
        };
        Self::build(params, shape, dynamics_rng, frame_rng)
    }

    /// A bag in exactly `shape` (no seeded variation), e.g. to measure the markers of a given
    /// state or to start an experiment from an open bag. Errors if `params` do not validate or
    /// a state variable is not in [0, 1].
    pub fn with_shape(
        params: &SurrogateParams,
        shape: Shape,
        seed: u64,
    ) -> Result<Self, SurrogateError> {
        params.validate()?;
        for (field, v) in [
            ("crumple", shape.crumple),
            ("openness", shape.openness),
            ("extension", shape.extension),
        ] {
            if !(0.0..=1.0).contains(&v) {
                return Err(SurrogateError::invalid(
                    &params.bag,
                    field,
                    v,
                    "a state variable must be in [0, 1]",
                ));
            }
        }
        let (dynamics_rng, frame_rng) = generators(seed);
        Self::build(params, shape, dynamics_rng, frame_rng)
    }

    fn build(
        params: &SurrogateParams,
        shape: Shape,
        mut dynamics_rng: ChaCha8Rng,
        frame_rng: ChaCha8Rng,
    ) -> Result<Self, SurrogateError> {
        let layout = MarkerLayout::draw(&params.markers, &mut dynamics_rng);
        let intensity_factor = LogNormal::new(0.0, params.intensity.log_sigma).map_err(|e| {
            SurrogateError::invalid(
                &params.bag,
                "intensity.log_sigma",
                params.intensity.log_sigma,
                e.to_string(),
            )
        })?;
        Ok(SurrogateBag {
            params: params.clone(),
            shape,
            layout,
            dynamics_rng,
            frame_rng,
            intensity_factor,
            detector: MotionDetector::new(params.motion),
            grippers: None,
            flings: 0,
            quasi_static_motions: 0,
            last_fling: None,
            ignored_observations: 0,
        })
    }

    /// The parameters this bag was made with.
    pub fn params(&self) -> &SurrogateParams {
        &self.params
    }

    /// The two grippers' executed TCP positions (world frame, metres, Z up, x along the line
    /// joining the robot bases) at time `t_s`, as the simulated arms report them (up to 1 kHz;
    /// any rate works). The rim follows them at all times: its centre is their midpoint, and
    /// the gripper distance `d = |x_right − x_left|`. Motions of the midpoint are detected
    /// here; a fling's effect is applied when it has settled. Non-finite input is counted in
    /// [`BagState::ignored_observations`] and otherwise ignored.
    pub fn observe_grippers(&mut self, t_s: f64, left: [f64; 3], right: [f64; 3]) {
        if !(t_s.is_finite() && left.iter().chain(&right).all(|v| v.is_finite())) {
            self.ignored_observations += 1;
            return;
        }
        let mid = [
            0.5 * (left[0] + right[0]),
            0.5 * (left[1] + right[1]),
            0.5 * (left[2] + right[2]),
        ];
        self.grippers = Some((mid, (right[0] - left[0]).abs()));
        if let Some(m) = self.detector.observe(t_s, mid) {
            self.motion_ended(m);
        }
    }

    /// Lets time pass without a gripper observation (a motion whose arms stopped reporting ends
    /// after the settle time). [`SurrogateBag::markers`] does this too.
    pub fn advance(&mut self, t_s: f64) {
        if t_s.is_finite()
            && let Some(m) = self.detector.poll(t_s)
        {
            self.motion_ended(m);
        }
    }

    fn motion_ended(&mut self, motion: Motion) {
        if motion.peak_speed_m_s < self.params.motion.fling_min_speed_m_s {
            self.quasi_static_motions += 1;
            return;
        }
        let raw = raw_intensity(
            &self.params.intensity,
            motion.peak_speed_m_s,
            motion.peak_acceleration_m_s2,
        );
        let factor = self.intensity_factor.sample(&mut self.dynamics_rng);
        let intensity = raw * factor;
        self.shape = after_fling(&self.params, self.shape, intensity);
        self.flings += 1;
        self.last_fling = Some(FlingRecord {
            motion,
            raw_intensity: raw,
            factor,
            intensity,
        });
    }

    /// The gripper distance the rim is drawn at: the observed one, within the bag's range.
    fn rim_distance(&self, observed: f64) -> f64 {
        let [lo, hi] = self.params.gripper_distance_range_m;
        observed.clamp(lo, hi)
    }

    /// The bag's geometry now, `None` before the grippers were first observed.
    pub fn geometry(&self) -> Option<BagGeometry> {
        let (centre, d) = self.grippers?;
        Some(BagGeometry::new(
            &self.params,
            self.shape,
            centre,
            self.rim_distance(d),
        ))
    }

    /// One marker frame at `t_s`: rim, inside-rim and bottom markers with noise, occlusion and
    /// outliers, in the mocap frame (Y up; see [`crate::markers`] for the transform). Replaces
    /// the contents of `out` and returns the marker count; 0 before the grippers were first
    /// observed (the bag is nowhere yet). Simulated markers of a surrogate bag.
    pub fn markers(&mut self, t_s: f64, out: &mut Vec<[f64; 3]>) -> usize {
        self.advance(t_s);
        out.clear();
        if let Some(g) = self.geometry() {
            render_frame(
                &self.params,
                &self.layout,
                &g,
                self.shape.openness,
                &mut self.frame_rng,
                out,
            );
        }
        out.len()
    }

    /// The state now.
    pub fn state(&self) -> BagState {
        let d = self.grippers.map(|(_, d)| d);
        BagState {
            crumple: self.shape.crumple,
            openness: self.shape.openness,
            extension: self.shape.extension,
            gripper_distance_m: d,
            gripper_distance_out_of_range: d.is_some_and(|d| self.rim_distance(d) != d),
            moving: self.detector.is_moving(),
            flings: self.flings,
            quasi_static_motions: self.quasi_static_motions,
            last_fling: self.last_fling,
            ignored_observations: self.ignored_observations,
        }
    }
}
