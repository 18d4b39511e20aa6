//! The flags every process of a stack takes, so `bilboctl up` starts them all the same way.

use std::path::PathBuf;

use bilbo_shm_types::ServiceNames;
use bilbo_shm_types::services::PrefixError;
use clap::Args;

/// Which stack a process belongs to and how it is configured. The flags are global: a command
/// with subcommands takes them before or after the subcommand (`bilboctl episode start
/// --domain D` and `bilboctl episode --domain D start` are the same).
#[derive(Debug, Clone, Args)]
pub struct StackArgs {
    /// iceoryx2 domain (its `global.prefix`): processes in different domains never see each
    /// other. iceoryx2's default domain when absent.
    #[arg(long, value_name = "NAME", global = true)]
    pub domain: Option<String>,
    /// Service-name prefix (`<prefix>/v1/...`).
    #[arg(
        long,
        default_value = bilbo_shm_types::services::DEFAULT_PREFIX,
        value_name = "PREFIX",
        global = true
    )]
    pub prefix: String,
    /// Configuration file layered over the embedded defaults.
    #[arg(long, value_name = "FILE", global = true)]
    pub config: Option<PathBuf>,
    /// A named configuration profile layered over `--config` and under `--set`
    /// (`dev-host`: a development machine's wide supervision bounds; never for a real robot).
    #[arg(long, value_name = "NAME", global = true)]
    pub profile: Option<String>,
    /// Change one configuration key (`--set planner.method=tau`); repeatable.
    #[arg(long = "set", value_name = "KEY=VALUE", global = true)]
    pub overrides: Vec<String>,
}

/// Why the stack flags cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum StackArgsError {
    /// `--prefix` breaks the naming rules.
    #[error("--prefix {prefix:?}: {source}")]
    Prefix {
        /// The prefix given.
        prefix: String,
        /// Which rule.
        #[source]
        source: PrefixError,
    },
    /// The configuration (defaults, `--config`, `--profile`, `--set`) does not load.
    #[error(transparent)]
    Config(#[from] bilbo_config::ConfigError),
    /// This process runs as another user than the configuration's `access.user`.
    #[error(transparent)]
    Access(#[from] crate::access::AccessError),
}

impl StackArgs {
    /// The service names under `--prefix`.
    pub fn names(&self) -> Result<ServiceNames, StackArgsError> {
        ServiceNames::new(&self.prefix).map_err(|source| StackArgsError::Prefix {
            prefix: self.prefix.clone(),
            source,
        })
    }

    /// The configuration: embedded defaults, then `--config`, then `--profile`, then each
    /// `--set`; and this process must run as its `access.user` when one is set
    /// ([`crate::access`]).
    pub fn load_config(&self) -> Result<bilbo_config::LoadedConfig, StackArgsError> {
        let loaded = bilbo_config::load_with_profile(
            self.config.as_deref(),
            self.profile.as_deref(),
            &self.overrides,
        )?;
        crate::access::check_configured_user(&loaded.config.access.user)?;
        Ok(loaded)
    }
}
