//! `bilboctl up` / `bilboctl down`: a whole stack (control, planner, perception, simulated
//! mocap source, both arms — simulated by default, real backends by configuration) in the
//! foreground, supervised until `down`, SIGTERM or Ctrl-C; then stopped in order.

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::{Duration, Instant};

use bilbo_process::{StackArgs, Termination};
use clap::Args;

use crate::failure::Failure;
use crate::procs::{StackSpec, signal};
use crate::stack::Stack;

/// `bilboctl up`.
#[derive(Debug, Args)]
pub struct UpArgs {
    #[command(flatten)]
    stack: StackArgs,
    /// The bag the simulated mocap source and perception use.
    #[arg(long, default_value = "A")]
    bag: String,
    /// The simulated bag's initial state (easy | hard).
    #[arg(long, default_value = "hard")]
    state: String,
    /// Seed of the simulated bag.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// A Motive recording (CSV) for the planner instead of the embedded synthetic fling.
    #[arg(long, value_name = "FILE.csv")]
    demo: Option<PathBuf>,
    /// Where the pid file and the processes' logs go.
    #[arg(long, value_name = "DIR")]
    run_dir: Option<PathBuf>,
}

/// `bilboctl down`.
#[derive(Debug, Args)]
pub struct DownArgs {
    /// Service-name prefix of the stack to stop.
    #[arg(long, default_value = bilbo_shm_types::services::DEFAULT_PREFIX)]
    prefix: String,
    /// The run directory `up` used.
    #[arg(long, value_name = "DIR")]
    run_dir: Option<PathBuf>,
}

/// The default run directory: `$XDG_RUNTIME_DIR/bilbo`, else `/tmp/bilbo-<uid>`.
pub fn default_run_dir() -> PathBuf {
    match std::env::var_os("XDG_RUNTIME_DIR") {
        Some(d) => PathBuf::from(d).join("bilbo"),
        None => {
            #[allow(unsafe_code)]
            // SAFETY: getuid has no preconditions and cannot fail.
            let uid = unsafe { libc::getuid() };
            PathBuf::from(format!("/tmp/bilbo-{uid}"))
        }
    }
}

fn pid_file(run_dir: &std::path::Path, prefix: &str) -> PathBuf {
    run_dir.join(format!("{}.pid", prefix.replace('/', "_")))
}

/// Runs `bilboctl up`.
pub fn run_up(a: UpArgs) -> Result<ExitCode, Failure> {
    let run_dir = a.run_dir.clone().unwrap_or_else(default_run_dir);
    std::fs::create_dir_all(&run_dir)
        .map_err(|e| Failure::Input(format!("run directory {}: {e}", run_dir.display())))?;
    let pid_path = pid_file(&run_dir, &a.stack.prefix);
    if let Ok(old) = std::fs::read_to_string(&pid_path)
        && let Ok(pid) = old.trim().parse::<i32>()
        && std::path::Path::new(&format!("/proc/{pid}")).exists()
    {
        return Err(Failure::Negative(format!(
            "a stack on prefix {:?} is already up (bilboctl pid {pid}); `bilboctl down` first",
            a.stack.prefix
        )));
    }
    a.stack.load_config()?;
    let stop = Termination::register()?;
    let spec = StackSpec {
        domain: a.stack.domain.clone(),
        prefix: a.stack.prefix.clone(),
        config: a.stack.config.clone(),
        profile: a.stack.profile.clone(),
        overrides: a.stack.overrides.clone(),
        bag: a.bag.clone(),
        state: a.state.clone(),
        seed: a.seed,
        demo: a.demo.clone(),
        log_dir: run_dir.join("logs"),
        arm_flags: Vec::new(),
    };
    let stack = Stack::join(&a.stack)?;
    let mut procs = spec.start()?;
    if let Err(e) = procs.wait_ready(&stack, Duration::from_secs(60)) {
        procs.stop(Duration::from_secs(10));
        return Err(e);
    }
    std::fs::write(&pid_path, format!("{}\n", std::process::id()))
        .map_err(|e| Failure::Input(format!("{}: {e}", pid_path.display())))?;
    println!(
        "bilbo stack up on prefix {:?} (logs in {}); `bilboctl down` or Ctrl-C stops it",
        a.stack.prefix,
        spec.log_dir.display()
    );
    let mut result = Ok(ExitCode::SUCCESS);
    while stop.requested().is_none() {
        if let Some(why) = procs.exited() {
            eprintln!("bilboctl: {why}; stopping the stack");
            result = Err(Failure::Unavailable(why));
            break;
        }
        std::thread::sleep(Duration::from_millis(100));
    }
    let killed = procs.stop(Duration::from_secs(15));
    let _ = std::fs::remove_file(&pid_path);
    if !killed.is_empty() {
        eprintln!("bilboctl: needed SIGKILL: {}", killed.join(", "));
    }
    println!("bilbo stack down");
    result
}

/// Runs `bilboctl down`.
pub fn run_down(a: DownArgs) -> Result<ExitCode, Failure> {
    let run_dir = a.run_dir.unwrap_or_else(default_run_dir);
    let pid_path = pid_file(&run_dir, &a.prefix);
    let text = std::fs::read_to_string(&pid_path).map_err(|e| {
        Failure::Unavailable(format!(
            "no stack is up on prefix {:?} ({}: {e})",
            a.prefix,
            pid_path.display()
        ))
    })?;
    let pid: u32 = text
        .trim()
        .parse()
        .map_err(|_| Failure::Input(format!("{}: not a pid: {text:?}", pid_path.display())))?;
    signal(pid, libc::SIGTERM);
    let deadline = Instant::now() + Duration::from_secs(60);
    while std::path::Path::new(&format!("/proc/{pid}")).exists() {
        if Instant::now() > deadline {
            return Err(Failure::Negative(format!(
                "bilboctl up (pid {pid}) did not stop within 60 s"
            )));
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    println!("stack on prefix {:?} stopped", a.prefix);
    Ok(ExitCode::SUCCESS)
}
