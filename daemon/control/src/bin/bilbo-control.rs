//! bilbo-control: the daemon. See the crate docs and the README ("Running on the robot PC").

use std::process::ExitCode;

use bilbo_control::{Daemon, DaemonOptions};
use bilbo_process::{StackArgs, Termination};
use clap::Parser;

/// The bilbo control daemon: streams verified trajectories to both arms at 1 kHz.
#[derive(Debug, Parser)]
#[command(version)]
struct Args {
    #[command(flatten)]
    stack: StackArgs,
}

fn main() -> ExitCode {
    bilbo_process::log::init("bilbo-control");
    let args = Args::parse();
    match run(&args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            tracing::error!("{e}");
            bilbo_process::notify::stopping(&format!("failed: {e}"));
            ExitCode::FAILURE
        }
    }
}

fn run(args: &Args) -> Result<(), String> {
    let termination = Termination::register()?;
    let loaded = args.stack.load_config()?;
    let options = DaemonOptions {
        domain: args.stack.domain.clone(),
        names: args.stack.names()?,
        config: loaded.config,
    };
    let daemon = Daemon::start(options, termination)?;
    daemon.run()
}
