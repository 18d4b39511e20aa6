//! Named configuration profiles: a TOML overlay embedded in every binary, chosen with
//! `--profile NAME`, for a kind of machine rather than for one stack.
//!
//! A profile is layered like a file (defaults ← `--config` ← profile ← `--set`), so a `--set`
//! still wins over it and `bilboctl config show` names it as the origin of its keys. Its keys
//! are type-checked and validated with the rest of the configuration.

use crate::error::ConfigError;

/// One embedded profile.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Profile {
    /// The name given to `--profile`.
    pub name: &'static str,
    /// What kind of machine it is for, in one line.
    pub summary: &'static str,
    /// The overlay (TOML, the same keys as a configuration file).
    pub toml: &'static str,
}

/// The name of the development-machine profile (`bilboctl demo` and the test harness run
/// their stacks with it).
pub const DEV_HOST: &str = "dev-host";

/// Every profile, by name.
pub const PROFILES: &[Profile] = &[Profile {
    name: DEV_HOST,
    summary: "a development machine without PREEMPT_RT or an isolated core: wide supervision \
              bounds and a 50-setpoint lead (never for a real robot)",
    toml: include_str!("../profiles/dev-host.toml"),
}];

/// The profile called `name`.
///
/// # Errors
/// [`ConfigError::UnknownProfile`], listing the known names.
pub fn profile(name: &str) -> Result<&'static Profile, ConfigError> {
    PROFILES
        .iter()
        .find(|p| p.name == name)
        .ok_or_else(|| ConfigError::UnknownProfile {
            name: name.to_owned(),
            known: PROFILES
                .iter()
                .map(|p| p.name)
                .collect::<Vec<_>>()
                .join(", "),
        })
}
