//! Seeded families of ordinary planner inputs, for tests and sweeps: a planner is only as good
//! as its rate on inputs nobody tuned it to.
//!
//! - [`joint_demos`]: one-arm joint demonstrations (minimum-jerk moves, bumps, returns, rates
//!   from 60 Hz to 1 kHz, out to the edge of the envelope).
//! - [`takes`]: two-hand Motive takes derived from a real one (speed, size, place, heading,
//!   noise, gaps, export rate, units).
//!
//! Everything is deterministic in its seed: a failing case is reproduced by its name.

pub mod joint_demos;
pub mod takes;

pub use joint_demos::{JointDemoCase, joint_demo_family};
pub use takes::{TakeCase, TakeVariant, Units, one_change_variants, take_family, write_variant};
