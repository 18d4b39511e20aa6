//! A surrogate bag for closed-loop simulation — **not a physics simulation**.
//!
//! No simulator models a plastic bag faithfully (the BILBO paper says so: the air drag and the
//! material are beyond it), so this is a small, seeded, documented state model whose responses
//! have the right *direction* and *structure*, enough to run perception, the episode logic,
//! refinement and recording end to end and to compare the methods qualitatively. It says
//! nothing about real bags; everything that reports its results must say they are simulated
//! (the model in full: `docs/surrogate.md`).
//!
//! # Model
//!
//! * **State** ([`BagState`]): crumple `c`, openness `o`, extension `e` in [0, 1], and the
//!   gripper distance `d` read from the grippers' *executed* positions. Initial states
//!   ([`InitialState`]): easy (c 0.1, o 0.05, e 0.9) and hard (c 0.9, o 0, e 0.3), each varied
//!   by a seeded ±0.05.
//! * **Motions** ([`motion`]): the rim's centre is the midpoint of the two TCPs; a motion starts
//!   and ends at speed thresholds; its peak speed and acceleration are kept. A motion slower
//!   than `fling_min_speed` is quasi-static and changes only `d`.
//! * **Fling** ([`fling`]): intensity `S = (v_pk/v_ref)² · min(1, a_pk/a_ref) · LN(0, σ)`, then
//!   `c ← c·e^{−S/s_c}`, `o ← o + (1 − o)(1 − e^{−S(1 − c)/s_o})`,
//!   `e ← e + (1 − e)(1 − e^{−S/s_e})`, and after the motion settles `o ← o(1 − k(1 − r))`.
//! * **Rim** ([`rim`]): an ellipse with `a = d/2`, the perimeter `P = 2w` kept (Ramanujan),
//!   squashed across by openness. `d` is drawn within the bag's range.
//! * **Markers** ([`markers`]): rim, inside-rim and bottom markers at places fixed per episode,
//!   with Gaussian noise, occlusion and rare outliers, in the mocap frame (Y up), the inverse of
//!   the metrics' BILBO axis swap.
//!
//! # Properties (each has a test)
//!
//! 1. Deterministic for a seed: one ChaCha8 generator per episode (two streams of it, see
//!    [`SurrogateBag`]).
//! 2. Monotone: a more intense fling never leaves the bag less open (pathwise for one seed,
//!    hence in expectation).
//! 3. Reversible refinement: `d → d + δ → d` restores the state and the noise-free markers
//!    exactly.
//! 4. The rim's perimeter is `P` for every `d`.
//! 5. Driven by what the arms executed: a stopped or slowed arm lowers the intensity.
//! 6. Calibrated so that, with the default synthetic demonstration and Opt-DMP, a hard-state
//!    bag A opens in a few flings while a 4x slower execution of the same fling rarely opens it —
//!    the paper's qualitative finding, **built into the surrogate by choosing `v_ref`, `a_ref`
//!    and the stiffnesses, not evidence for it** (`tests/calibration.rs`).
//!
//! # Calibration
//!
//! Property 6 is kept by `tests/calibration.rs`; `docs/surrogate.md`, "Calibration", says what
//! the calibration gives and what it does not mean.
//!
//! # Use
//!
//! ```
//! use bilbo_surrogate::{InitialState, SurrogateBag, default_params};
//!
//! let params = default_params("A").expect("a paper bag");
//! let mut bag = SurrogateBag::new(&params, InitialState::Hard, 42).expect("valid params");
//! // Each 1 ms: the TCPs the simulated arms executed (world frame, Z up), e.g. from
//! // `tcp_positions_world(q_left, q_right, &frames)`.
//! bag.observe_grippers(0.0, [-0.18, 0.05, 0.4], [0.18, 0.05, 0.4]);
//! // At the mocap rate: a frame in the mocap frame (Y up) for the perception process.
//! let mut frame = Vec::new();
//! let n = bag.markers(1.0 / 120.0, &mut frame);
//! assert_eq!(n, frame.len());
//! let state = bag.state(); // simulated: a surrogate's state, not a measurement
//! assert!(state.crumple > 0.8 && state.flings == 0);
//! ```
//!
//! Pure library: no IPC, no threads, no clocks; time is a parameter of every call.

mod bag;
mod error;
pub mod fling;
pub mod markers;
pub mod motion;
mod params;
pub mod rim;
mod tcp;

pub use bag::{BagState, FlingRecord, InitialState, SurrogateBag};
pub use error::SurrogateError;
pub use fling::Shape;
pub use markers::mocap_from_world;
pub use motion::Motion;
pub use params::{
    DEFAULT_INITIAL_JITTER, IntensityParams, MarkerParams, MotionDetection, Stiffness,
    SurrogateParams, default_params,
};
pub use tcp::{gripper_distance_m, tcp_positions_world};
