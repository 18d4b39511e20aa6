//! `bilboctl demo`: the whole system in simulation, on the embedded defaults — a private stack,
//! one full BILBO episode on a hard-state bag with a live display, the record and a summary in
//! `--out DIR`, then a clean shutdown that leaves no process or shared-memory file behind.
//!
//! The bag is a surrogate (daemon/surrogate): a seeded model with the right directions, not a
//! physics simulation. Results on it say nothing about real bags.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use bilbo_process::{StackArgs, Termination};
use bilbo_shm_types::{EpisodeCommand, EpisodeEvent, EpisodePhase, ReplyStatus};
use clap::Args;

use crate::cmd_episode::{MethodArg, ModeArg, StartSpec, StateArg};
use crate::cmd_watch::{event_json, watch};
use crate::failure::Failure;
use crate::procs::StackSpec;
use crate::stack::Stack;

/// `bilboctl demo`.
#[derive(Debug, Args)]
pub struct DemoArgs {
    /// Output directory (default `./bilbo-runs/<UTC timestamp>/`).
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    /// A Motive recording (CSV) for the planner instead of the embedded synthetic fling.
    #[arg(long, value_name = "FILE.csv")]
    demo: Option<PathBuf>,
    /// The bag (A–E).
    #[arg(long, default_value = "A")]
    bag: String,
    /// The constrained DMP of the fling.
    #[arg(long, value_enum, default_value = "opt")]
    method: MethodArg,
    /// Seed of the simulated bag.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Configuration file layered over the embedded defaults.
    #[arg(long, value_name = "FILE")]
    config: Option<PathBuf>,
    /// Change one configuration key (repeatable; wins over the `dev-host` profile the demo
    /// runs with).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    overrides: Vec<String>,
}

/// `YYYYMMDD-HHMMSS` (UTC) of now.
pub(crate) fn timestamp() -> String {
    let secs = SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    let (days, rem) = (secs / 86_400, secs % 86_400);
    // Civil date from days since 1970-01-01 (Howard Hinnant's algorithm).
    let z = days as i64 + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    format!(
        "{y:04}{m:02}{d:02}-{:02}{:02}{:02}",
        rem / 3600,
        (rem % 3600) / 60,
        rem % 60
    )
}

fn leftover_shm(domain: &str) -> Vec<PathBuf> {
    std::fs::read_dir("/dev/shm")
        .map(|rd| {
            rd.flatten()
                .filter(|e| e.file_name().to_string_lossy().starts_with(domain))
                .map(|e| e.path())
                .collect()
        })
        .unwrap_or_default()
}

fn with_id(mut cmd: EpisodeCommand, id: u64) -> EpisodeCommand {
    cmd.request_id = id;
    cmd
}

/// Runs `bilboctl demo`.
pub fn run(a: DemoArgs) -> Result<ExitCode, Failure> {
    let started = Instant::now();
    let out = a
        .out
        .clone()
        .unwrap_or_else(|| Path::new("bilbo-runs").join(timestamp()));
    std::fs::create_dir_all(&out)
        .map_err(|e| Failure::Input(format!("--out {}: {e}", out.display())))?;
    let domain = format!("bilbo_demo{}_", std::process::id());
    // The demo runs on the machine at hand, not on a robot PC: the daemon runs with the
    // `dev-host` profile (its wide supervision bounds and 50-setpoint lead:
    // config/profiles/dev-host.toml), and the simulated arms buffer 50 ms of setpoints
    // (production: 2 ms) and tolerate 200 ms without a new setpoint before the lost-packet stop
    // (Franka: 20 ms); every setpoint is still checked against the limits exactly as the
    // Franka controller does.
    let mut overrides = a.overrides.clone();
    overrides.push(format!("control.recording_dir={}", out.display()));
    let stack_args = StackArgs {
        domain: Some(domain.clone()),
        prefix: "bilbo".into(),
        config: a.config.clone(),
        profile: Some(bilbo_config::DEV_HOST.into()),
        overrides: overrides.clone(),
    };
    let config = stack_args.load_config()?.config;
    let stop = Termination::register()?;
    println!(
        "bilbo demo: a simulated stack (two simulated Franka arms, a surrogate bag — a seeded \
         model, not a physics simulation) on bag {} in the hard state; output in {}",
        a.bag,
        out.display()
    );
    // Other tools join the demo's private domain by name (`bilboctl watch`, `bilbo-live`).
    println!("bilbo demo: iceoryx2 domain {domain} (join it with `--domain {domain}`)");
    let spec = StackSpec {
        domain: Some(domain.clone()),
        prefix: "bilbo".into(),
        config: a.config.clone(),
        profile: Some(bilbo_config::DEV_HOST.into()),
        overrides,
        bag: a.bag.clone(),
        state: "hard".into(),
        seed: a.seed,
        demo: a.demo.clone(),
        log_dir: out.join("logs"),
        arm_flags: ["--jitter-depth", "50", "--lost-packet-limit", "200"]
            .map(str::to_owned)
            .to_vec(),
    };
    let stack = Stack::join(&stack_args)?;
    let mut procs = spec.start()?;
    let result = procs
        .wait_ready(&stack, Duration::from_secs(60))
        .and_then(|()| {
            println!("stack ready after {:.1} s", started.elapsed().as_secs_f64());
            run_episode(&stack, &a, &out, &config, &stop)
        });
    stop_stack(procs, stack, &domain);
    let phase = result?;
    render_report(&out);
    println!(
        "demo finished in {:.1} s: {} — events, summary and logs in {}",
        started.elapsed().as_secs_f64(),
        phase.map_or("interrupted", EpisodePhase::name),
        out.display()
    );
    Ok(match phase {
        Some(EpisodePhase::Succeeded) => ExitCode::SUCCESS,
        _ => ExitCode::from(1),
    })
}

/// One BILBO episode on the ready stack, watched to its end: `events.jsonl` and `summary.md`
/// in `out`. None: interrupted.
fn run_episode(
    stack: &Stack,
    a: &DemoArgs,
    out: &Path,
    config: &bilbo_config::BilboConfig,
    stop: &Termination,
) -> Result<Option<EpisodePhase>, Failure> {
    let spec = StartSpec {
        bag: a.bag.clone(),
        state: StateArg::Hard,
        mode: ModeArg::Bilbo,
        method: a.method,
    };
    let cmd = spec.command(1)?;
    let reply = stack.command(|id| with_id(cmd, id), Duration::from_secs(10))?;
    println!("{}", reply.text.as_str().unwrap_or(""));
    if reply.status != ReplyStatus::Accepted.code() {
        return Err(Failure::Negative(
            reply.text.as_str().unwrap_or("rejected").to_owned(),
        ));
    }
    let events_path = out.join("events.jsonl");
    let mut events = std::fs::File::create(&events_path)
        .map_err(|e| Failure::Input(format!("{}: {e}", events_path.display())))?;
    let mut lines: Vec<EpisodeEvent> = Vec::new();
    let e = &config.episode;
    let targets = (
        e.open_area_ratio,
        e.open_volume_ratio,
        e.elongation_tolerance,
    );
    let phase = watch(
        stack,
        true,
        false,
        targets,
        Some(Duration::from_secs(600)),
        |ev| {
            let _ = writeln!(events, "{}", event_json(ev));
            lines.push(*ev);
        },
        stop,
    )?;
    let status = stack.status().ok();
    write_summary(out, a, phase, &lines, targets, status.as_ref())?;
    Ok(phase)
}

/// `summary.md`: the run, every event, the control loop's status.
fn write_summary(
    out: &Path,
    a: &DemoArgs,
    phase: Option<EpisodePhase>,
    lines: &[EpisodeEvent],
    targets: (f64, f64, f64),
    status: Option<&bilbo_shm_types::ControlStatus>,
) -> Result<(), Failure> {
    let summary = out.join("summary.md");
    let mut s = String::new();
    s.push_str("# bilbo demo\n\n");
    s.push_str(&format!(
        "- bag {} (hard state), mode bilbo, method {:?}, seed {}\n- outcome: {}\n- actions: {}\n\n",
        a.bag,
        a.method,
        a.seed,
        phase.map_or("interrupted", EpisodePhase::name),
        lines.last().map_or(0, |l| l.action_index)
    ));
    s.push_str(
        "The bag is the surrogate of daemon/surrogate: a seeded model whose responses have \
         the right direction, not a physics simulation; these numbers say nothing about \
         real bags.\n\n## Events\n\n",
    );
    for ev in lines {
        s.push_str(&format!(
            "- {}\n",
            crate::cmd_watch::event_line(ev, targets)
        ));
    }
    if let Some(st) = status {
        s.push_str(&format!(
            "\n## Control loop\n\n```\n{}\n```\n",
            crate::cmd_status::status_json(st)
        ));
    }
    std::fs::write(&summary, s).map_err(|e| Failure::Input(format!("{}: {e}", summary.display())))
}

/// Stops the stack and removes what its processes left in shared memory.
fn stop_stack(mut procs: crate::procs::Procs, stack: Stack, domain: &str) {
    let killed = procs.stop(Duration::from_secs(15));
    drop(stack);
    drop(procs);
    let leftovers = leftover_shm(domain);
    for f in &leftovers {
        let _ = std::fs::remove_file(f);
    }
    if !killed.is_empty() {
        eprintln!("bilboctl: needed SIGKILL to stop: {}", killed.join(", "));
    }
    // iceoryx2 leaves each domain's 16-byte `global_mgmt` file behind after its last node
    // (`docs/shared-memory.md`, "Cleanup, permissions, restarts"); anything else here was left
    // by a process that had to be killed.
    let others = leftovers
        .iter()
        .filter(|p| !p.to_string_lossy().ends_with("global_mgmt"))
        .count();
    if others > 0 {
        eprintln!("bilboctl: removed {others} shared-memory file(s) a killed process left behind");
    }
}

/// The paper-style figures from the episode's recording, in `out/report`.
fn render_report(out: &Path) {
    let recordings: Vec<PathBuf> = std::fs::read_dir(out)
        .map(|rd| {
            rd.flatten()
                .map(|e| e.path())
                .filter(|p| p.extension().is_some_and(|x| x == "mcap"))
                .collect()
        })
        .unwrap_or_default();
    if recordings.is_empty() {
        eprintln!("bilboctl: no recording was written (see logs/control.log)");
        return;
    }
    match bilbo_recording::report::render(
        &recordings,
        &out.join("report"),
        &bilbo_recording::report::ReportOptions::default(),
    ) {
        Ok(_) => println!("report in {}", out.join("report").display()),
        Err(e) => eprintln!("bilboctl: report: {e}"),
    }
}
