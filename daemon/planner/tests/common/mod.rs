//! Shared by the planner's integration tests.
pub mod families;
pub mod moves;
