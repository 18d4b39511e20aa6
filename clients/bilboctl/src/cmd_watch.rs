//! `bilboctl watch`: a live view of the episode — every event as it happens (action count,
//! stage, area/volume/elongation against their targets) and a progress bar while a motion runs.

use std::io::Write;
use std::process::ExitCode;
use std::time::{Duration, Instant};

use bilbo_process::{StackArgs, Termination};
use bilbo_shm_types::{
    EpisodeEvent, EpisodePhase, EpisodeStage, EventKind, LoopMode, Metric, open,
};
use clap::Args;
use serde_json::json;

use crate::failure::Failure;
use crate::stack::Stack;

/// `bilboctl watch`.
#[derive(Debug, Args)]
pub struct WatchArgs {
    #[command(flatten)]
    stack: StackArgs,
    /// Stop when the running (or next) episode ends; exit 0 if it succeeded, 1 otherwise.
    #[arg(long)]
    until_end: bool,
    /// One JSON object per event instead of lines.
    #[arg(long)]
    json: bool,
}

/// An event as JSON.
pub fn event_json(e: &EpisodeEvent) -> serde_json::Value {
    let m = e.metrics();
    let metric = |k| m.and_then(|m| m.get(k));
    json!({
        "seq": e.seq, "t_ns": e.t_ns, "episode_id": e.episode_id,
        "kind": EventKind::from_code(e.kind).map_or("unknown", EventKind::name),
        "stage": EpisodeStage::from_code(e.stage).map_or("unknown", EpisodeStage::name),
        "actions_done": e.action_index,
        "area_ratio": metric(Metric::AreaRatio),
        "volume_ratio": metric(Metric::VolumeRatio),
        "elongation": metric(Metric::Elongation),
        "text": e.text.as_str().unwrap_or(""),
    })
}

fn fmt_opt(v: Option<f64>) -> String {
    v.map_or_else(|| "  -  ".to_owned(), |v| format!("{v:5.2}"))
}

/// The human line of an event.
pub fn event_line(e: &EpisodeEvent, targets: (f64, f64, f64)) -> String {
    let kind = EventKind::from_code(e.kind).map_or("unknown", EventKind::name);
    let mut line = format!("{} {kind}: ", e.context_label());
    if let Some(m) = e.metrics() {
        let (a, v, tol) = targets;
        line.push_str(&format!(
            "area {} (≥{a}) volume {} (≥{v}) E {} (|1−E|≤{tol}) · ",
            fmt_opt(m.get(Metric::AreaRatio)),
            fmt_opt(m.get(Metric::VolumeRatio)),
            fmt_opt(m.get(Metric::Elongation)),
        ));
    }
    line.push_str(e.text.as_str().unwrap_or(""));
    line
}

/// Watches until `stop()` or, with `until_end`, the end of an episode; calls `sink` with every
/// event. Returns the phase the episode ended in (None if it did not end).
pub fn watch(
    stack: &Stack,
    until_end: bool,
    json_out: bool,
    targets: (f64, f64, f64),
    timeout: Option<Duration>,
    mut sink: impl FnMut(&EpisodeEvent),
    stop: &Termination,
) -> Result<Option<EpisodePhase>, Failure> {
    let service =
        open::events(&stack.node, &stack.names).map_err(|e| Failure::Unavailable(e.to_string()))?;
    let sub = service
        .subscriber_builder()
        .create()
        .map_err(|e| Failure::Unavailable(format!("events subscriber: {e}")))?;
    let started = Instant::now();
    let mut bar = ProgressBar::new(!json_out);
    let mut invalid = 0u64;
    loop {
        if stop.requested().is_some() {
            return Ok(None);
        }
        if let Some(t) = timeout
            && started.elapsed() > t
        {
            return Err(Failure::Negative(format!(
                "the episode did not end within {t:?}"
            )));
        }
        while let Some(sample) = sub
            .receive()
            .map_err(|e| Failure::Unavailable(format!("events: {e}")))?
        {
            let e = *sample.payload();
            bar.clear();
            // The events service is shared memory: a sample that does not validate is not
            // shown as if it were the daemon's, but it is said, not silently dropped.
            if let Err(why) = e.validate() {
                invalid += 1;
                eprintln!("bilboctl watch: skipped invalid event #{invalid}: {why}");
                continue;
            }
            sink(&e);
            if json_out {
                println!("{}", event_json(&e));
            } else {
                println!("{}", event_line(&e, targets));
            }
            let phase = match EventKind::from_code(e.kind) {
                Some(EventKind::EpisodeSucceeded) => Some(EpisodePhase::Succeeded),
                Some(EventKind::EpisodeFailed) => Some(EpisodePhase::Failed),
                Some(EventKind::EpisodeAborted) => Some(EpisodePhase::Aborted),
                _ => None,
            };
            if until_end && phase.is_some() {
                return Ok(phase);
            }
        }
        bar.refresh(stack);
        std::thread::sleep(Duration::from_millis(5));
    }
}

/// The left arm's motion progress on stderr between events, on a terminal only (not with
/// `--json`, whose output a program reads).
struct ProgressBar {
    enabled: bool,
    last: Instant,
    shown: bool,
}

impl ProgressBar {
    const WIDTH: usize = 30;

    fn new(enabled: bool) -> ProgressBar {
        ProgressBar {
            enabled,
            last: Instant::now(),
            shown: false,
        }
    }

    /// Clears the bar's line before an event line is printed.
    fn clear(&mut self) {
        if self.shown {
            eprint!("\r\x1b[2K");
            self.shown = false;
        }
    }

    /// Redraws the bar every 200 ms while the left arm streams a motion.
    fn refresh(&mut self, stack: &Stack) {
        if !self.enabled || self.last.elapsed() <= Duration::from_millis(200) {
            return;
        }
        self.last = Instant::now();
        let Ok(s) = stack.status() else {
            return;
        };
        let a = &s.arms[0];
        if a.mode != LoopMode::Streaming.code() || a.samples == 0 {
            return;
        }
        let frac = f64::from(a.sample) / f64::from(a.samples);
        let n = ((frac * Self::WIDTH as f64).round() as usize).min(Self::WIDTH);
        eprint!(
            "\r\x1b[2K  motion {} [{}{}] {:3.0} %",
            a.plan_id,
            "#".repeat(n),
            " ".repeat(Self::WIDTH - n),
            frac * 100.0
        );
        let _ = std::io::stderr().flush();
        self.shown = true;
    }
}

/// Runs `bilboctl watch`.
pub fn run(a: WatchArgs) -> Result<ExitCode, Failure> {
    let stack = Stack::join(&a.stack)?;
    let config = a.stack.load_config()?.config;
    let e = &config.episode;
    let stop = Termination::register()?;
    let phase = watch(
        &stack,
        a.until_end,
        a.json,
        (
            e.open_area_ratio,
            e.open_volume_ratio,
            e.elongation_tolerance,
        ),
        None,
        |_| {},
        &stop,
    )?;
    Ok(match phase {
        Some(EpisodePhase::Succeeded) | None => ExitCode::SUCCESS,
        Some(_) => ExitCode::from(1),
    })
}
