//! `bilboctl`: the operator's command-line tool. Each subcommand is a thin shell over a library.
//!
//! Exit codes: 0 success; 1 the request was understood but its result is negative (a trajectory
//! violates a limit, a plan cannot be made executable); 2 bad input (arguments, files, config).

mod cmd_config;
mod cmd_metrics;
mod cmd_plan;
mod cmd_verify;
mod failure;

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Args, Parser, Subcommand};

/// bilbo: bimanual dynamic bag opening with two Franka arms.
#[derive(Debug, Parser)]
#[command(name = "bilboctl", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

/// Configuration options shared by every subcommand that reads the configuration.
#[derive(Debug, Args)]
pub struct ConfigArgs {
    /// A TOML file with the keys to change from the embedded defaults.
    #[arg(long, value_name = "FILE")]
    config: Option<PathBuf>,
    /// Change one key, e.g. `--set planner.opt.kernels=100` (repeatable; wins over --config).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Plan a constrained trajectory from a joint-space demonstration.
    Plan(cmd_plan::PlanArgs),
    /// Check a trajectory CSV exactly as the Franka controller would.
    Verify(cmd_verify::VerifyArgs),
    /// Show or check the configuration.
    Config(cmd_config::ConfigCmd),
    /// Bag metrics of one marker frame.
    Metrics(cmd_metrics::MetricsArgs),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Plan(a) => cmd_plan::run(a),
        Command::Verify(a) => cmd_verify::run(a),
        Command::Config(a) => cmd_config::run(a),
        Command::Metrics(a) => cmd_metrics::run(a),
    };
    match result {
        Ok(code) => code,
        Err(f) => {
            eprintln!("bilboctl: {f}");
            f.exit_code()
        }
    }
}
