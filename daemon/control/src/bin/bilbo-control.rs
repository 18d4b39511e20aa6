//! bilbo-control: the daemon. See the crate docs and the README ("Running on the robot PC").

use std::process::ExitCode;

use bilbo_control::{ControlError, Daemon, DaemonOptions};
use bilbo_process::{StackArgs, Termination};
use bilbo_shm_types::InitialState;
use clap::Parser;

/// The bilbo control daemon: streams verified trajectories to both arms at 1 kHz.
#[derive(Debug, Parser)]
#[command(version)]
struct Args {
    #[command(flatten)]
    stack: StackArgs,
    /// The bag this stack's perception measures (its `--bag`): an episode for another bag is
    /// refused, since its metrics would be ratios against the wrong bag's demonstration.
    #[arg(long, value_name = "NAME")]
    bag: Option<String>,
    /// The simulated bag's initial state (bilbo-sim-mocap's `--state`): an episode asking for
    /// the other state is refused. Absent with a real bag, whose state the operator arranges.
    #[arg(long, value_name = "easy|hard")]
    sim_state: Option<String>,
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

fn run(args: &Args) -> Result<(), ControlError> {
    let termination = Termination::register()?;
    let loaded = args.stack.load_config()?;
    let options = DaemonOptions {
        domain: args.stack.domain.clone(),
        names: args.stack.names()?,
        config: loaded.config,
        stack_bag: args.bag.clone(),
        sim_state: args
            .sim_state
            .as_deref()
            .map(|s| {
                InitialState::from_name(s).ok_or_else(|| ControlError::SimState {
                    given: s.to_owned(),
                })
            })
            .transpose()?,
    };
    let daemon = Daemon::start(options, termination)?;
    daemon.run()
}
