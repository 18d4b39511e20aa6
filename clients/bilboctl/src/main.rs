//! `bilboctl`: the operator's command-line tool. Each subcommand is a thin shell over a library.
//!
//! Exit codes: 0 success; 1 the request was understood but its result is negative (a trajectory
//! violates a limit, a plan cannot be made executable, a command was rejected, an episode did not
//! succeed); 2 bad input (arguments, files, config); 3 the stack is not there or did not answer;
//! 4 this user may not command the stack (another user's stack, or not `access.user`).

mod cmd_arm;
mod cmd_config;
mod cmd_demo;
mod cmd_episode;
mod cmd_experiment;
mod cmd_metrics;
mod cmd_plan;
mod cmd_report;
mod cmd_status;
mod cmd_up;
mod cmd_verify;
mod cmd_watch;
mod failure;
mod procs;
mod stack;

use std::path::PathBuf;
use std::process::ExitCode;

use bilbo_shm_types::CommandCode;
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
    /// Figures and a summary from episode recordings (MCAP).
    Report(cmd_report::ReportArgs),
    /// The simulated bag-opening demo: a private stack, one BILBO episode, a record, a summary.
    Demo(cmd_demo::DemoArgs),
    /// The paper's experiment protocol on the surrogate bag, offline: figures and tables.
    Experiment(cmd_experiment::ExperimentArgs),
    /// Start a whole stack in the foreground and supervise it.
    Up(cmd_up::UpArgs),
    /// Stop the stack `up` started.
    Down(cmd_up::DownArgs),
    /// Start, abort or query an episode.
    Episode(cmd_episode::EpisodeArgs),
    /// Stream the newest trajectory on the trajectory service (operator-planned motions).
    Execute(cmd_episode::CommandArgs),
    /// Ask the running stack's arms for Franka's error recovery (automatic_error_recovery),
    /// without stopping the stack; an arm without an error does nothing.
    Recover(cmd_episode::CommandArgs),
    /// The control daemon's status: arm loops, latencies, faults.
    Status(cmd_status::StatusArgs),
    /// A live view of the episode.
    Watch(cmd_watch::WatchArgs),
    /// A real arm before the stack drives it: check the connection, recover from a reflex.
    Arm(cmd_arm::ArmArgs),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Plan(a) => cmd_plan::run(a),
        Command::Verify(a) => cmd_verify::run(a),
        Command::Config(a) => cmd_config::run(a),
        Command::Metrics(a) => cmd_metrics::run(a),
        Command::Demo(a) => cmd_demo::run(a),
        Command::Report(a) => cmd_report::run(a),
        Command::Experiment(a) => cmd_experiment::run(a),
        Command::Up(a) => cmd_up::run_up(a),
        Command::Down(a) => cmd_up::run_down(a),
        Command::Episode(a) => cmd_episode::run(a),
        Command::Execute(a) => cmd_episode::run_simple(a, CommandCode::Execute),
        Command::Recover(a) => cmd_episode::run_simple(a, CommandCode::Recover),
        Command::Status(a) => cmd_status::run(a),
        Command::Watch(a) => cmd_watch::run(a),
        Command::Arm(a) => cmd_arm::run(a),
    };
    match result {
        Ok(code) => code,
        Err(f) => {
            eprintln!("bilboctl: {f}");
            f.exit_code()
        }
    }
}

#[cfg(test)]
mod tests {
    use clap::Parser;

    use super::{Cli, Command};

    #[test]
    fn the_command_line_is_consistent() {
        use clap::CommandFactory;
        Cli::command().debug_assert();
    }

    #[test]
    fn the_stack_flags_are_taken_after_the_subcommand_too() {
        for args in [
            &[
                "bilboctl", "episode", "start", "--domain", "D", "--prefix", "p", "--set", "a=b",
                "--json",
            ][..],
            &[
                "bilboctl", "episode", "--domain", "D", "--prefix", "p", "--set", "a=b", "start",
                "--json",
            ][..],
        ] {
            let cli = Cli::try_parse_from(args).unwrap_or_else(|e| panic!("{args:?}: {e}"));
            let Command::Episode(a) = cli.command else {
                panic!("{args:?}: not the episode command");
            };
            let stack = &a.stack;
            assert_eq!(stack.domain.as_deref(), Some("D"), "{args:?}");
            assert_eq!(stack.prefix, "p", "{args:?}");
            assert_eq!(stack.overrides, ["a=b"], "{args:?}");
        }
    }
}
