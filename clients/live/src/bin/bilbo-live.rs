//! `bilbo-live`: serves a running stack to the Foxglove app until SIGTERM or SIGINT.
//!
//! Exit codes: 0 after SIGTERM/SIGINT; 1 it could not start (the stack's domain refused this
//! user, the address is taken); 2 bad input (arguments, configuration).

use std::io::Write;
use std::process::ExitCode;

use bilbo_live::args::{self, LiveArgs};
use bilbo_live::metrics::Targets;
use bilbo_live::run::{self, Options};
use bilbo_live::server::LiveServer;
use bilbo_process::Termination;
use clap::Parser;

/// Why the live view ends other than by a signal.
enum Failure {
    /// Bad arguments or configuration (exit 2).
    Input(String),
    /// It could not start (exit 1).
    Start(String),
}

fn main() -> ExitCode {
    let args = LiveArgs::parse();
    bilbo_process::log::init("bilbo-live");
    match serve(&args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(Failure::Input(why)) => {
            eprintln!("bilbo-live: {why}");
            ExitCode::from(2)
        }
        Err(Failure::Start(why)) => {
            eprintln!("bilbo-live: {why}");
            ExitCode::from(1)
        }
    }
}

fn serve(a: &LiveArgs) -> Result<(), Failure> {
    let period = args::period(a.rate).map_err(|e| Failure::Input(e.to_string()))?;
    let names = a.stack.names().map_err(|e| Failure::Input(e.to_string()))?;
    let config = a
        .stack
        .load_config()
        .map_err(|e| Failure::Input(e.to_string()))?
        .config;
    let e = &config.episode;
    let targets = Targets::new(
        e.open_area_ratio,
        e.open_volume_ratio,
        e.elongation_tolerance,
    )
    .map_err(|e| Failure::Input(e.to_string()))?;
    let options = Options {
        domain: a.stack.domain.clone(),
        names,
        period,
        targets,
    };
    let stop = Termination::register().map_err(|e| Failure::Start(e.to_string()))?;
    // Join the domain first: a refused user should not have opened a port to the network.
    let mut readers = run::join(&options).map_err(|e| {
        Failure::Start(if e.denied() {
            format!("refused: {}", e.cause)
        } else {
            e.to_string()
        })
    })?;
    if !a.bind.ip().is_loopback() {
        tracing::warn!(
            "--bind {}: not a loopback address; the live view has no authentication, so anyone \
             who reaches it sees this stack's data",
            a.bind
        );
    }
    let domain = options.domain.as_deref().unwrap_or("default");
    let name = format!("bilbo {} ({domain} domain)", options.names.prefix());
    let (server, mut sink) =
        LiveServer::start(a.bind, &name).map_err(|e| Failure::Start(e.to_string()))?;
    let url = server.url();
    println!(
        "bilbo-live: serving prefix {:?} of iceoryx2 domain {domain} on {url} (Foxglove: Open \
         connection → Foxglove WebSocket → {url}); arm states at {} Hz; Ctrl-C to stop",
        options.names.prefix(),
        a.rate,
    );
    let _ = std::io::stdout().flush();
    run::run_with(&mut readers, &options, &mut sink, &stop);
    tracing::info!("stopping ({} client(s) connected)", server.clients());
    server.stop();
    Ok(())
}
