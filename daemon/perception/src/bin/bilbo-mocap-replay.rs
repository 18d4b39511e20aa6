//! bilbo-mocap-replay: replays a Motive marker CSV export as [`MarkerFrame`]s on
//! `<prefix>/v1/markers`, at the recording's rate (or as fast as possible with `--fast`).
//!
//! Each frame carries the visible markers (occluded ones are left out, as a live source does),
//! the recording's frame number and its time in the recording (ns) as `t_ns`, source `replay`.
//! The marker service keeps no history, so `--wait-subscribers N` holds the replay until N
//! subscribers (e.g. bilbo-perception) are connected.

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::{Duration, Instant};

use bilbo_mocap::{MarkerOptions, read_motive_marker_csv};
use bilbo_shm_types::domain::domain_config;
use bilbo_shm_types::{MarkerFrame, MarkerSource, ServiceNames, open, qos};
use clap::Parser;
use iceoryx2::prelude::{NodeBuilder, PortFactory, ipc};

/// Replay a Motive marker CSV export on the marker service.
#[derive(Debug, Parser)]
#[command(version)]
struct Args {
    /// The Motive CSV export.
    csv: PathBuf,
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

fn run(args: &Args) -> Result<(), String> {
    let recording =
        read_motive_marker_csv(&args.csv, &MarkerOptions::default()).map_err(|e| e.to_string())?;
    let names = ServiceNames::new(&args.prefix).map_err(|e| e.to_string())?;
    let mut builder = NodeBuilder::new();
    let domain;
    if let Some(prefix) = &args.domain {
        domain = domain_config(prefix).map_err(|e| e.to_string())?;
        builder = builder.config(&domain);
    }
    let node = builder
        .create::<ipc::Service>()
        .map_err(|e| format!("iceoryx2 node: {e:?}"))?;
    let service = open::markers(&node, &names).map_err(|e| e.to_string())?;
    let publisher = open::publisher(&service, &qos::MARKERS).map_err(|e| e.to_string())?;

    while service.dynamic_config().number_of_subscribers() < args.wait_subscribers {
        if node.wait(Duration::from_millis(10)).is_err() {
            return Ok(());
        }
    }
    eprintln!(
        "bilbo-mocap-replay: {} frames at {} Hz ({} marker labels) → {}",
        recording.frames.len(),
        recording.rate_hz,
        recording.labels.len(),
        names.markers().as_str()
    );

    let start = Instant::now();
    let t0 = recording.frames.first().map_or(0.0, |f| f.time_s);
    let mut points = Vec::new();
    for frame in &recording.frames {
        if !args.fast {
            let due = Duration::from_secs_f64((frame.time_s - t0).max(0.0));
            let now = start.elapsed();
            if due > now && node.wait(due - now).is_err() {
                return Ok(());
            }
        } else if node.wait(Duration::ZERO).is_err() {
            return Ok(());
        }
        points.clear();
        points.extend(frame.visible());
        let msg = MarkerFrame::from_points(
            frame.frame_number,
            ns(frame.time_s),
            MarkerSource::Replay,
            &points,
        )
        .map_err(|e| format!("frame {}: {e}", frame.frame_number))?;
        publisher
            .send_copy(msg)
            .map_err(|e| format!("publish frame {}: {e:?}", frame.frame_number))?;
    }
    eprintln!(
        "bilbo-mocap-replay: done after {:.3} s",
        start.elapsed().as_secs_f64()
    );
    Ok(())
}
