//! bilbo-mocap-replay: replays a recorded marker file — a Motive CSV marker export or a C3D
//! file — as [`MarkerFrame`]s on `<prefix>/v1/markers`, at the recording's rate (or as fast as
//! possible with `--fast`), and publishes `<prefix>/v1/heartbeat/mocap`.
//!
//! Each frame carries the visible markers (occluded ones are left out, as a live source does),
//! the recording's frame number and, as `t_ns`, its time in the recording (`--stamp recording`,
//! the default) or the CLOCK_MONOTONIC time it is published at (`--stamp monotonic`, so that a
//! controller's settled requests, which name a CLOCK_MONOTONIC time, find the frames). A frame
//! with more markers than a wire frame holds is skipped and counted. The marker service keeps
//! no history, so `--wait-subscribers N` holds the replay until N subscribers (e.g.
//! bilbo-perception) are connected. At the end it reports how many frames it published and how
//! many of them reached at least one subscriber.

mod shell;

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::{Duration, Instant};

use bilbo_mocap::{
    FrameLimits, MarkerOptions, MarkerRecording, check_points, read_c3d_markers,
    read_motive_marker_csv,
};
use bilbo_perception::Health;
use bilbo_process::{LogThrottle, PortResult, Termination};
use bilbo_shm_types::bounds::MAX_ABS_MARKER_M;
use bilbo_shm_types::{
    Heartbeat, MAX_MARKERS, MarkerFrame, MarkerSource, ProcessKind, ServiceNames, open, qos,
};
use clap::{Parser, ValueEnum};
use iceoryx2::port::publisher::Publisher;
use iceoryx2::prelude::{PortFactory, ipc};
use shell::{ShellError, create_node, heartbeat_publisher, keep_running, monotonic_ns};

/// The file formats the replay reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum Format {
    /// A Motive CSV export with marker columns.
    Csv,
    /// A C3D file (points).
    C3d,
}

/// What `t_ns` of a replayed frame is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum Stamp {
    /// The frame's time in the recording (first frame at its recorded time, usually 0).
    Recording,
    /// CLOCK_MONOTONIC when the frame is published.
    Monotonic,
}

/// Replay a recorded marker file (Motive CSV or C3D) on the marker service.
#[derive(Debug, Parser)]
#[command(version)]
struct Args {
    /// The recording: a Motive CSV marker export (`.csv`) or a C3D file (`.c3d`).
    file: PathBuf,
    /// The file format; by default from the file's extension.
    #[arg(long, value_enum)]
    format: Option<Format>,
    /// iceoryx2 domain prefix (`global.prefix`); iceoryx2's default domain when absent.
    #[arg(long)]
    domain: Option<String>,
    /// Service-name prefix (`<prefix>/v1/markers`).
    #[arg(long, default_value = bilbo_shm_types::services::DEFAULT_PREFIX)]
    prefix: String,
    /// Publish as fast as possible instead of at the recording's rate.
    #[arg(long)]
    fast: bool,
    /// Wait until the marker service has this many subscribers before the first frame.
    #[arg(long, default_value_t = 0)]
    wait_subscribers: usize,
    /// What each frame's `t_ns` is.
    #[arg(long, value_enum, default_value = "recording")]
    stamp: Stamp,
}

fn main() -> ExitCode {
    match run(&Args::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("bilbo-mocap-replay: {e}");
            ExitCode::FAILURE
        }
    }
}

/// Seconds of recording time as nanoseconds (negative or non-finite times do not occur in a
/// validated recording; they would map to 0).
fn ns(seconds: f64) -> u64 {
    let ns = (seconds * 1e9).round();
    if ns.is_finite() && ns > 0.0 {
        ns as u64
    } else {
        0
    }
}

fn format_of(path: &Path, explicit: Option<Format>) -> Result<Format, ShellError> {
    if let Some(format) = explicit {
        return Ok(format);
    }
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    match ext.as_deref() {
        Some("csv") => Ok(Format::Csv),
        Some("c3d") => Ok(Format::C3d),
        _ => Err(ShellError::Argument {
            flag: "FILE",
            value: path.display().to_string(),
            expected: "cannot tell the format from the extension (expected .csv or .c3d); pass \
                       --format csv|c3d",
        }),
    }
}

fn read(path: &Path, format: Format) -> Result<MarkerRecording, ShellError> {
    let options = MarkerOptions::default();
    Ok(match format {
        Format::Csv => read_motive_marker_csv(path, &options),
        Format::C3d => read_c3d_markers(path, &options),
    }?)
}

fn run(args: &Args) -> Result<(), ShellError> {
    let format = format_of(&args.file, args.format)?;
    let recording = read(&args.file, format)?;
    let names = ServiceNames::new(&args.prefix)?;
    let stop = Termination::register()?;
    let node = create_node(args.domain.as_deref(), "bilbo-mocap-replay")?;
    let service = open::markers(&node, &names)?;
    let publisher = open::publisher(&service, &qos::MARKERS)?;
    let mut beats = Beats {
        heartbeat: heartbeat_publisher(&node, &names, ProcessKind::Mocap)?,
        health: Health::new(ProcessKind::Mocap, std::process::id(), monotonic_ns()),
    };
    while service.dynamic_config().number_of_subscribers() < args.wait_subscribers {
        beats.beat()?;
        if !keep_running(&stop, Duration::from_millis(10)) {
            beats.stop();
            return Ok(());
        }
    }
    eprintln!(
        "bilbo-mocap-replay: {} frames at {} Hz ({} marker labels, {:?}) → {}",
        recording.frames.len(),
        recording.rate_hz,
        recording.labels.len(),
        format,
        names.markers().as_str()
    );
    let limits = FrameLimits {
        max_markers: MAX_MARKERS,
        max_abs_coordinate_m: MAX_ABS_MARKER_M,
    };
    let mut skipped = LogThrottle::new(1_000_000_000);
    let (mut published, mut delivered, mut rejected) = (0u64, 0u64, 0u64);
    let start = Instant::now();
    let t0 = recording.frames.first().map_or(0.0, |f| f.time_s);
    let mut points = Vec::new();
    for frame in &recording.frames {
        let due = Duration::from_secs_f64((frame.time_s - t0).max(0.0));
        if !wait_until(&stop, &mut beats, start, due, args.fast)? {
            break;
        }
        points.clear();
        points.extend(frame.visible());
        if let Err(defect) = check_points(&points, &limits) {
            rejected += 1;
            if let Some(more) = skipped.allow(monotonic_ns()) {
                eprintln!(
                    "bilbo-mocap-replay: frame {} skipped: {defect} ({more} more skipped since the last report)",
                    frame.frame_number
                );
            }
            continue;
        }
        let t_ns = match args.stamp {
            Stamp::Recording => ns(frame.time_s),
            Stamp::Monotonic => monotonic_ns(),
        };
        let msg = MarkerFrame::from_points(frame.frame_number, t_ns, MarkerSource::Replay, &points)
            .map_err(|source| ShellError::Frame {
                frame: frame.frame_number,
                source,
            })?;
        let reached = publisher.send_copy(msg).port("publish a marker frame")?;
        published += 1;
        delivered += u64::from(reached > 0);
        beats.health.input(monotonic_ns());
    }
    beats.stop();
    eprintln!(
        "bilbo-mocap-replay: done after {:.3} s; published={published} delivered={delivered} skipped={rejected} of {} frames",
        start.elapsed().as_secs_f64(),
        recording.frames.len()
    );
    Ok(())
}

/// The heartbeat and the health it reports.
struct Beats {
    heartbeat: Publisher<ipc::Service, Heartbeat, ()>,
    health: Health,
}

impl Beats {
    /// The heartbeat, when due.
    fn beat(&mut self) -> Result<(), ShellError> {
        if let Some(b) = self.health.poll(monotonic_ns()) {
            self.heartbeat.send_copy(b).port("publish heartbeat")?;
        }
        Ok(())
    }

    /// The last heartbeat (best effort: the process is leaving).
    fn stop(&mut self) {
        let _ = self
            .heartbeat
            .send_copy(self.health.stopping(monotonic_ns()));
    }
}

/// Waits (beating) until `due` after `start`, or not at all when `fast`; false: the process is
/// asked to end.
fn wait_until(
    stop: &Termination,
    beats: &mut Beats,
    start: Instant,
    due: Duration,
    fast: bool,
) -> Result<bool, ShellError> {
    loop {
        beats.beat()?;
        let now = start.elapsed();
        let wait = if fast || due <= now {
            Duration::ZERO
        } else {
            (due - now).min(Duration::from_millis(10))
        };
        if !keep_running(stop, wait) {
            return Ok(false);
        }
        if fast || start.elapsed() >= due {
            return Ok(true);
        }
    }
}
