//! `bilboctl config show|check`.

use std::process::ExitCode;

use clap::{Args, Subcommand};

use crate::ConfigArgs;
use crate::failure::Failure;

/// `config` subcommands.
#[derive(Debug, Args)]
pub struct ConfigCmd {
    #[command(subcommand)]
    action: ConfigAction,
}

#[derive(Debug, Subcommand)]
enum ConfigAction {
    /// Print the effective configuration (defaults ← file ← --set) as TOML.
    Show(ConfigArgs),
    /// Load and validate the configuration; exit 0 when it is usable.
    Check(ConfigArgs),
}

/// Runs it.
pub fn run(cmd: ConfigCmd) -> Result<ExitCode, Failure> {
    match cmd.action {
        ConfigAction::Show(a) => {
            let loaded = bilbo_config::load(a.config.as_deref(), &a.set)?;
            let text = toml::to_string_pretty(&loaded.config)
                .map_err(|e| Failure::Input(format!("cannot render the configuration: {e}")))?;
            print!("{text}");
        }
        ConfigAction::Check(a) => {
            let loaded = bilbo_config::load(a.config.as_deref(), &a.set)?;
            let (l, r) = loaded.config.planner_envelopes();
            println!(
                "configuration OK: left {} , right {}, planner envelope {} / {}",
                loaded.config.arms.left.robot, loaded.config.arms.right.robot, l.name, r.name
            );
        }
    }
    Ok(ExitCode::SUCCESS)
}
