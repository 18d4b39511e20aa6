//! `bilboctl episode start|abort|status`, `bilboctl execute` and `bilboctl recover`.

use std::process::ExitCode;
use std::time::Duration;

use bilbo_process::StackArgs;
use bilbo_shm_types::{
    CommandCode, EpisodeCommand, EpisodeMode, EpisodePhase, EpisodeReply, EpisodeStage,
    InitialState, MethodCode, Name, ReplyStatus,
};
use clap::{Args, Subcommand, ValueEnum};
use serde_json::json;

use crate::failure::Failure;
use crate::stack::Stack;

/// The bag's initial state.
#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum StateArg {
    /// Hanging extended, rim closed.
    Easy,
    /// Bottom crumpled and folded in, rim pressed shut.
    Hard,
}

/// The episode scheme.
#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum ModeArg {
    /// Fling until open, then refine until round (20 actions in all).
    Bilbo,
    /// Fling until open (at most 10).
    DynamicOnly,
    /// Refinement alone (at most 20).
    RefineOnly,
}

/// The constrained DMP of the fling.
#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum MethodArg {
    /// Opt-DMP.
    Opt,
    /// tau-DMP.
    Tau,
    /// TC-DMP.
    Tc,
}

/// What `episode start` asks for.
#[derive(Debug, Args, Clone)]
pub struct StartSpec {
    /// The bag: A–E or a `[[bags]]` name of the configuration.
    #[arg(long, default_value = "A")]
    pub bag: String,
    /// Its initial state.
    #[arg(long, value_enum, default_value = "hard")]
    pub state: StateArg,
    /// The scheme.
    #[arg(long, value_enum, default_value = "bilbo")]
    pub mode: ModeArg,
    /// The fling's DMP.
    #[arg(long, value_enum, default_value = "opt")]
    pub method: MethodArg,
}

impl StartSpec {
    /// The wire command.
    pub fn command(&self, request_id: u64) -> Result<EpisodeCommand, Failure> {
        let bag = Name::new_name(&self.bag)
            .map_err(|e| Failure::Input(format!("--bag {:?}: {e}", self.bag)))?;
        let mode = match self.mode {
            ModeArg::Bilbo => EpisodeMode::Bilbo,
            ModeArg::DynamicOnly => EpisodeMode::DynamicOnly,
            ModeArg::RefineOnly => EpisodeMode::RefinementOnly,
        };
        // A refine-only episode never flings: its method on the wire is the linear one.
        let method = match (self.mode, self.method) {
            (ModeArg::RefineOnly, _) => MethodCode::Linear,
            (_, MethodArg::Opt) => MethodCode::Opt,
            (_, MethodArg::Tau) => MethodCode::Tau,
            (_, MethodArg::Tc) => MethodCode::Tc,
        };
        let state = match self.state {
            StateArg::Easy => InitialState::Easy,
            StateArg::Hard => InitialState::Hard,
        };
        Ok(EpisodeCommand::start(request_id, bag, state, mode, method))
    }
}

#[derive(Debug, Subcommand)]
enum EpisodeCmd {
    /// Start an episode.
    Start(StartSpec),
    /// Abort the running episode: both arms stop together.
    Abort,
    /// The current (or last) episode.
    Status,
}

/// `bilboctl episode`.
#[derive(Debug, Args)]
pub struct EpisodeArgs {
    #[command(subcommand)]
    cmd: EpisodeCmd,
    #[command(flatten)]
    pub(crate) stack: StackArgs,
    /// One JSON object instead of a line.
    #[arg(long, global = true)]
    json: bool,
}

/// `bilboctl execute` and `bilboctl recover`: a command without parameters.
#[derive(Debug, Args)]
pub struct CommandArgs {
    #[command(flatten)]
    stack: StackArgs,
    /// One JSON object instead of a line.
    #[arg(long)]
    json: bool,
}

/// The reply as JSON.
pub fn reply_json(r: &EpisodeReply) -> serde_json::Value {
    json!({
        "status": ReplyStatus::from_code(r.status).map_or("unknown", ReplyStatus::name),
        "phase": EpisodePhase::from_code(r.phase).map_or("unknown", EpisodePhase::name),
        "stage": EpisodeStage::from_code(r.stage).map_or("unknown", EpisodeStage::name),
        "episode_id": r.episode_id,
        "actions_done": r.actions_done,
        "text": r.text.as_str().unwrap_or(""),
    })
}

fn report(r: &EpisodeReply, json: bool) -> Result<ExitCode, Failure> {
    if json {
        println!("{}", reply_json(r));
    } else {
        println!("{}", r.text.as_str().unwrap_or(""));
    }
    if r.status == ReplyStatus::Rejected.code() {
        Ok(ExitCode::from(1))
    } else {
        Ok(ExitCode::SUCCESS)
    }
}

const REPLY_TIMEOUT: Duration = Duration::from_secs(10);

/// Runs `bilboctl episode`.
pub fn run(a: EpisodeArgs) -> Result<ExitCode, Failure> {
    let stack = Stack::join(&a.stack)?;
    let reply = match &a.cmd {
        EpisodeCmd::Start(spec) => {
            let cmd = spec.command(1)?;
            stack.command(
                |id| {
                    let mut c = cmd;
                    c.request_id = id;
                    c
                },
                REPLY_TIMEOUT,
            )?
        }
        EpisodeCmd::Abort => stack.command(
            |id| EpisodeCommand::simple(id, CommandCode::Abort),
            REPLY_TIMEOUT,
        )?,
        EpisodeCmd::Status => stack.command(
            |id| EpisodeCommand::simple(id, CommandCode::Status),
            REPLY_TIMEOUT,
        )?,
    };
    report(&reply, a.json)
}

/// Runs `bilboctl execute` (`CommandCode::Execute`) or `bilboctl recover`
/// (`CommandCode::Recover`).
pub fn run_simple(a: CommandArgs, code: CommandCode) -> Result<ExitCode, Failure> {
    let stack = Stack::join(&a.stack)?;
    let reply = stack.command(|id| EpisodeCommand::simple(id, code), REPLY_TIMEOUT)?;
    report(&reply, a.json)
}
