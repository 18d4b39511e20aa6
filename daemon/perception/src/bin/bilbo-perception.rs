//! bilbo-perception: subscribes to `<prefix>/v1/markers`, publishes `<prefix>/v1/bag_metrics`.
//!
//! A thin shell around [`bilbo_perception::Perception`]: poll the marker subscriber, process
//! every frame, publish the accepted ones, wait 1 ms on the node (which returns on SIGTERM or
//! SIGINT, so the process ends cleanly and exits 0). Rejected frames are logged and counted.

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

use bilbo_perception::Perception;
use bilbo_shm_types::domain::domain_config;
use bilbo_shm_types::{ServiceNames, open, qos};
use clap::Parser;
use iceoryx2::prelude::{NodeBuilder, ipc};

/// The perception process: marker frames in, bag metrics out.
#[derive(Debug, Parser)]
#[command(version)]
struct Args {
    /// iceoryx2 domain prefix (`global.prefix`); iceoryx2's default domain when absent.
    #[arg(long)]
    domain: Option<String>,
    /// Service-name prefix (`<prefix>/v1/markers`, `<prefix>/v1/bag_metrics`).
    #[arg(long, default_value = bilbo_shm_types::services::DEFAULT_PREFIX)]
    prefix: String,
    /// The bag (built-in A–E or a `[[bags]]` entry of the configuration).
    #[arg(long)]
    bag: String,
    /// Configuration file layered over the embedded defaults.
    #[arg(long)]
    config: Option<PathBuf>,
}

fn main() -> ExitCode {
    match run(&Args::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("bilbo-perception: {e}");
            ExitCode::FAILURE
        }
    }
}

fn run(args: &Args) -> Result<(), String> {
    let loaded = bilbo_config::load(args.config.as_deref(), &[]).map_err(|e| e.to_string())?;
    let config = loaded.config;
    let bag = config.bag(&args.bag).ok_or_else(|| {
        format!(
            "unknown bag {:?}; known: {}",
            args.bag,
            config.bag_names().join(", ")
        )
    })?;
    let mut perception =
        Perception::new(bag, config.perception.metrics.clone()).map_err(|e| e.to_string())?;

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
    // Publisher first: once a marker source sees our subscriber, the metrics service exists.
    let metrics_service = open::bag_metrics(&node, &names).map_err(|e| e.to_string())?;
    let publisher =
        open::publisher(&metrics_service, &qos::BAG_METRICS).map_err(|e| e.to_string())?;
    let marker_service = open::markers(&node, &names).map_err(|e| e.to_string())?;
    let subscriber = marker_service
        .subscriber_builder()
        .create()
        .map_err(|e| format!("marker subscriber: {e:?}"))?;
    eprintln!(
        "bilbo-perception: bag {} ({:?}), {} → {}",
        perception.bag().name,
        perception.config().mode,
        names.markers().as_str(),
        names.bag_metrics().as_str()
    );

    loop {
        while let Some(sample) = subscriber
            .receive()
            .map_err(|e| format!("receive marker frame: {e:?}"))?
        {
            match perception.process(&sample) {
                Ok(msg) => {
                    publisher
                        .send_copy(msg)
                        .map_err(|e| format!("publish bag metrics: {e:?}"))?;
                }
                Err(rejection) => eprintln!("bilbo-perception: rejected: {rejection}"),
            }
        }
        if node.wait(Duration::from_millis(1)).is_err() {
            break;
        }
    }
    let r = perception.rejected();
    eprintln!(
        "bilbo-perception: terminating; {} frames published, {} rejected ({r:?})",
        perception.accepted(),
        r.total()
    );
    Ok(())
}
