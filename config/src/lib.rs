//! bilbo's typed configuration.
//!
//! - [`robot`]: the Franka limit profiles (FER, FR3 2024, FR3 2025-10) with the FR3's
//!   position-dependent velocity curves.
//! - [`envelope`]: the planner's envelope, "strictest of both arms at 98 %".
//! - [`schema`]: the configuration tree; [`load`] layers embedded defaults, a file and
//!   `--set KEY=VALUE` overrides, and reports bad input with file, key, value and expectation;
//!   [`load_with_profile`] adds a named [`profile`] (`dev-host`) between the file and `--set`.

pub mod envelope;
pub mod error;
pub mod load;
pub mod profile;
pub mod robot;
pub mod schema;
pub mod validate;

pub use envelope::{scaled, strictest, with_curve_tracking};
pub use error::ConfigError;
pub use load::{DEFAULT_TOML, LoadedConfig, defaults, load, load_with_profile};
pub use profile::{DEV_HOST, PROFILES, Profile, profile};
pub use robot::{JOINTS, JointLimits, RobotModel, VelocityCurve};
pub use schema::*;

impl BilboConfig {
    /// A bag by name: built-in A–E first, then the user-defined ones (case-insensitive).
    pub fn bag(&self, name: &str) -> Option<bilbo_metrics::BagProfile> {
        bilbo_metrics::BagProfile::builtin(name)
            .cloned()
            .or_else(|| {
                self.bags
                    .iter()
                    .find(|b| b.name.eq_ignore_ascii_case(name))
                    .cloned()
            })
    }

    /// Every bag name the configuration knows.
    pub fn bag_names(&self) -> Vec<String> {
        bilbo_metrics::BUILTIN_BAGS
            .iter()
            .chain(self.bags.iter())
            .map(|b| b.name.to_string())
            .collect()
    }

    /// The limits each arm's controller enforces (100 %): what the verifier checks a trajectory
    /// against before it is accepted for that arm.
    pub fn arm_limits(&self) -> (JointLimits, JointLimits) {
        (
            self.arms.left.robot.limits(),
            self.arms.right.robot.limits(),
        )
    }

    /// The planner's envelope for (left, right): both the same under `strictest`; the FR3's
    /// velocity curve moved by `limits.curve_tracking_rad` towards the joint limits.
    pub fn planner_envelopes(&self) -> (JointLimits, JointLimits) {
        let (l, r) = self.arm_limits();
        let (l, r) = match self.limits.envelope {
            EnvelopeKind::Strictest => {
                let e = strictest(&[&l, &r], self.limits.margin);
                (e.clone(), e)
            }
            EnvelopeKind::PerArm => (
                scaled(&l, self.limits.margin),
                scaled(&r, self.limits.margin),
            ),
        };
        let tracking = self.limits.curve_tracking_rad;
        (
            with_curve_tracking(&l, tracking),
            with_curve_tracking(&r, tracking),
        )
    }

    /// Each arm's robot limits with the velocity curve moved by `limits.curve_tracking_rad`:
    /// what a plan must meet for the arm to accept it while its measured position leads the
    /// planned one by up to that distance.
    pub fn tracked_arm_limits(&self) -> (JointLimits, JointLimits) {
        let (l, r) = self.arm_limits();
        let tracking = self.limits.curve_tracking_rad;
        (
            with_curve_tracking(&l, tracking),
            with_curve_tracking(&r, tracking),
        )
    }
}
