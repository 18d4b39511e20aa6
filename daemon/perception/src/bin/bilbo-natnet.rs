//! bilbo-natnet: the live OptiTrack Motive source. Connects to a NatNet server, receives its
//! frames (unicast or multicast, as the server announces), publishes them as [`MarkerFrame`]s
//! (source `natnet`) on `<prefix>/v1/markers`, and publishes `<prefix>/v1/heartbeat/mocap`.
//!
//! A thin shell around [`bilbo_mocap::NatNetSession`] (when to connect, keep alive, give up)
//! and [`bilbo_mocap::NatNetStream`] (access control, decoding, marker selection, frame
//! checks, frame numbering, time stamps) — both pure and tested there:
//!
//! 1. NAT_CONNECT to `--server` (command port 1510 unless given) → SERVERINFO: the bitstream
//!    version, the clock, unicast or multicast, data port and group. No answer, or a version
//!    without a decoder layout → logged, retried every second; the process keeps running
//!    (heartbeat `degraded` after a second without frames).
//! 2. Unicast: frames arrive on the command socket, which sends NAT_KEEPALIVE every 250 ms
//!    (as the NatNet SDK sample client does). Multicast: a data socket joins the group on
//!    `--interface`.
//! 3. Every datagram goes through the stream: frames from the server are published, everything
//!    else is counted and dropped with its reason (one log line a second at most).
//! 4. No datagram from the server for 2 s → reconnect (Motive restarted or stopped streaming).
//! 5. SIGTERM/SIGINT → NAT_DISCONNECT (unicast), a last `stopping` heartbeat, a summary line
//!    with every count, exit 0.

mod shell;

use std::io;
use std::net::{IpAddr, Ipv4Addr, SocketAddr, SocketAddrV4};
use std::process::ExitCode;
use std::time::Duration;

use bilbo_mocap::{
    DEFAULT_RESTART_GAP_FRAMES, Datagram, FrameLimits, MarkerSelection, NatNetSession,
    NatNetStream, NatNetStreamConfig, SessionAction, SessionTiming,
};
use bilbo_perception::Health;
use bilbo_process::{LogThrottle, PortResult, Termination};
use bilbo_shm_types::bounds::MAX_ABS_MARKER_M;
use bilbo_shm_types::{
    MAX_MARKERS, MarkerFrame, MarkerSource, ProcessKind, ServiceNames, open, qos,
};
use clap::{Parser, ValueEnum};
use natnet::ServerInfo;
use natnet::command;
use natnet::net::{CommandClient, DataClient, MIN_DATA_BUFFER, RawCommandClient};
use shell::{ShellError, create_node, heartbeat_publisher, monotonic_ns};

/// NatNet's default command port.
const COMMAND_PORT: u16 = 1510;
/// How long one NAT_CONNECT waits for SERVERINFO.
const HANDSHAKE_TIMEOUT: Duration = Duration::from_millis(500);
/// Longest blocking receive, so signals and heartbeats are served in time.
const RECEIVE_TIMEOUT: Duration = Duration::from_millis(10);

/// Which entries of the frame's labeled-marker list are published.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum Markers {
    /// Labeled and unlabeled (what BILBO's pipeline consumed).
    All,
    /// Only markers Motive assigned to a marker set or asset.
    Labeled,
    /// Only unlabeled markers.
    Unlabeled,
}

/// Stream markers from OptiTrack Motive (NatNet) onto the marker service.
#[derive(Debug, Parser)]
#[command(version)]
struct Args {
    /// The NatNet server (Motive): IPv4 address, optionally with its command port
    /// (default 1510). Only datagrams from this address are accepted.
    #[arg(long)]
    server: String,
    /// Local IPv4 interface for the command socket and the multicast join (0.0.0.0: the
    /// operating system's choice).
    #[arg(long, default_value = "0.0.0.0")]
    interface: Ipv4Addr,
    /// Which markers of each frame to publish.
    #[arg(long, value_enum, default_value = "all")]
    markers: Markers,
    /// iceoryx2 domain prefix (`global.prefix`); iceoryx2's default domain when absent.
    #[arg(long)]
    domain: Option<String>,
    /// Service-name prefix (`<prefix>/v1/markers`).
    #[arg(long, default_value = bilbo_shm_types::services::DEFAULT_PREFIX)]
    prefix: String,
}

fn main() -> ExitCode {
    match run(&Args::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("bilbo-natnet: {e}");
            ExitCode::FAILURE
        }
    }
}

fn parse_server(text: &str) -> Result<SocketAddrV4, ShellError> {
    if let Ok(addr) = text.parse::<SocketAddrV4>() {
        return Ok(addr);
    }
    text.parse::<Ipv4Addr>()
        .map(|ip| SocketAddrV4::new(ip, COMMAND_PORT))
        .map_err(|_| ShellError::Argument {
            flag: "--server",
            value: text.to_owned(),
            expected: "expected an IPv4 address, optionally with :port (e.g. 192.168.1.10 or \
                       192.168.1.10:1510)",
        })
}

/// Where the frames come from.
enum Link {
    /// The command socket that connected (unicast data comes back on it).
    Unicast(RawCommandClient),
    /// The joined multicast data socket.
    Multicast(DataClient),
}

impl Link {
    fn receive(&self, buf: &mut [u8]) -> io::Result<(usize, SocketAddr)> {
        match self {
            Link::Unicast(c) => c.recv(buf),
            Link::Multicast(d) => d.recv(buf),
        }
    }

    fn keepalive(&self) -> io::Result<()> {
        if let Link::Unicast(c) = self {
            c.send(&command::keepalive_datagram())?;
        }
        Ok(())
    }

    fn disconnect(&self) {
        if let Link::Unicast(c) = self {
            let _ = c.send(&command::disconnect_datagram());
        }
    }
}

/// Why a connection attempt failed (it is retried).
#[derive(Debug, thiserror::Error)]
enum ConnectError {
    #[error("command socket on {interface}: {source}")]
    CommandSocket {
        interface: Ipv4Addr,
        #[source]
        source: io::Error,
    },
    #[error("NAT_CONNECT to {server}: {source}")]
    Handshake {
        server: SocketAddrV4,
        #[source]
        source: natnet::net::HandshakeError,
    },
    #[error("join multicast {group}:{port} on {interface}: {source}")]
    Multicast {
        group: Ipv4Addr,
        port: u16,
        interface: Ipv4Addr,
        #[source]
        source: io::Error,
    },
    #[error("receive timeout of the data socket: {0}")]
    ReadTimeout(#[source] io::Error),
    #[error(transparent)]
    Stream(#[from] bilbo_mocap::NatNetStreamError),
}

/// NAT_CONNECT → SERVERINFO, then the data link the server announced.
fn connect(server: SocketAddrV4, interface: Ipv4Addr) -> Result<(ServerInfo, Link), ConnectError> {
    let mut client = CommandClient::bind(interface, server)
        .map_err(|source| ConnectError::CommandSocket { interface, source })?;
    let info = client
        .connect_handshake(HANDSHAKE_TIMEOUT)
        .map_err(|source| ConnectError::Handshake { server, source })?;
    let link = if info.connection.multicast {
        let group = Ipv4Addr::from(info.connection.multicast_group);
        let port = info.connection.data_port;
        let data = DataClient::bind_multicast(interface, group, port).map_err(|source| {
            ConnectError::Multicast {
                group,
                port,
                interface,
                source,
            }
        })?;
        data.set_read_timeout(Some(RECEIVE_TIMEOUT))
            .map_err(ConnectError::ReadTimeout)?;
        Link::Multicast(data)
    } else {
        let raw = client.into_raw();
        raw.set_read_timeout(Some(RECEIVE_TIMEOUT))
            .map_err(ConnectError::ReadTimeout)?;
        Link::Unicast(raw)
    };
    Ok((info, link))
}

fn stream_config(args: &Args, server: IpAddr, info: &ServerInfo) -> NatNetStreamConfig {
    NatNetStreamConfig {
        server,
        version: info.protocol_version,
        high_res_clock_frequency: info.high_res_clock_frequency,
        markers: match args.markers {
            Markers::All => MarkerSelection::All,
            Markers::Labeled => MarkerSelection::Labeled,
            Markers::Unlabeled => MarkerSelection::Unlabeled,
        },
        limits: FrameLimits {
            max_markers: MAX_MARKERS,
            max_abs_coordinate_m: MAX_ABS_MARKER_M,
        },
        restart_gap_frames: DEFAULT_RESTART_GAP_FRAMES,
    }
}

fn describe(info: &ServerInfo) -> String {
    let c = &info.connection;
    let mode = if c.multicast {
        format!(
            "multicast {}:{}",
            Ipv4Addr::from(c.multicast_group),
            c.data_port
        )
    } else {
        "unicast".to_owned()
    };
    format!(
        "{} {} (NatNet {}), {mode}",
        info.application_name, info.server_version, info.protocol_version
    )
}

fn run(args: &Args) -> Result<(), ShellError> {
    let server = parse_server(&args.server)?;
    let names = ServiceNames::new(&args.prefix)?;
    let stop = Termination::register()?;
    let node = create_node(args.domain.as_deref(), "bilbo-natnet")?;
    let service = open::markers(&node, &names)?;
    let publisher = open::publisher(&service, &qos::MARKERS)?;
    let heartbeat = heartbeat_publisher(&node, &names, ProcessKind::Mocap)?;
    eprintln!(
        "bilbo-natnet: server {server}, interface {}, markers {:?} → {}",
        args.interface,
        args.markers,
        names.markers().as_str()
    );
    let mut health = Health::new(ProcessKind::Mocap, std::process::id(), monotonic_ns());
    let mut bridge = Bridge::new(server);
    while stop.requested().is_none() {
        let now = monotonic_ns();
        if let Some(beat) = health.poll(now) {
            heartbeat.send_copy(beat).port("publish heartbeat")?;
        }
        if let Some(frame) = bridge.turn(args, now)? {
            publisher.send_copy(frame).port("publish a marker frame")?;
            bridge.published += 1;
            health.input(monotonic_ns());
        }
    }
    if let Some(link) = &bridge.link {
        link.disconnect();
    }
    let _ = heartbeat.send_copy(health.stopping(monotonic_ns()));
    bridge.log_summary();
    Ok(())
}

/// The NatNet side: the session's policy ([`NatNetSession`]: when to connect, keep alive,
/// give up), the link it made (None: to be made), the decoder of its stream, and what
/// happened, for the summary.
struct Bridge {
    server: SocketAddrV4,
    session: NatNetSession,
    link: Option<Link>,
    stream: Option<NatNetStream>,
    published: u64,
    connect_log: LogThrottle,
    reject_log: LogThrottle,
    buf: Vec<u8>,
}

impl Bridge {
    fn new(server: SocketAddrV4) -> Bridge {
        Bridge {
            server,
            session: NatNetSession::new(SessionTiming::default()),
            link: None,
            stream: None,
            published: 0,
            connect_log: LogThrottle::new(10_000_000_000),
            reject_log: LogThrottle::new(1_000_000_000),
            buf: vec![0u8; MIN_DATA_BUFFER],
        }
    }

    /// Does what the session says is next: the marker frame a received datagram carried, if
    /// it was one.
    fn turn(&mut self, args: &Args, now: u64) -> Result<Option<MarkerFrame>, ShellError> {
        let server = self.server;
        match self.session.next(now) {
            SessionAction::Wait { .. } => std::thread::sleep(RECEIVE_TIMEOUT),
            SessionAction::Connect => self.try_connect(args, now),
            SessionAction::SendKeepalive => match self.link.as_ref().map(Link::keepalive) {
                Some(Ok(())) => self.session.keepalive_sent(now),
                Some(Err(e)) => {
                    eprintln!("bilbo-natnet: keep-alive to {server}: {e}; reconnecting");
                    self.drop_link(now);
                }
                None => self.drop_link(now),
            },
            SessionAction::GiveUpSilent => {
                eprintln!("bilbo-natnet: nothing from {server} for 2 s; reconnecting");
                if let Some(link) = self.link.take() {
                    link.disconnect();
                }
            }
            SessionAction::Receive => return self.receive(),
        }
        Ok(None)
    }

    fn drop_link(&mut self, now: u64) {
        self.link = None;
        self.session.link_failed(now);
    }

    /// One connection attempt; the session says when to retry a failure.
    fn try_connect(&mut self, args: &Args, now: u64) {
        let server = self.server;
        let stream = &mut self.stream;
        let attempt = connect(server, args.interface).and_then(|(info, link)| {
            match stream.as_mut() {
                Some(s) => s.reconnected(info.protocol_version, info.high_res_clock_frequency)?,
                None => {
                    *stream = Some(NatNetStream::new(stream_config(
                        args,
                        IpAddr::V4(*server.ip()),
                        &info,
                    ))?)
                }
            }
            Ok((info, link))
        });
        match attempt {
            Ok((info, link)) => {
                eprintln!("bilbo-natnet: connected to {}", describe(&info));
                self.session
                    .connected(monotonic_ns(), matches!(link, Link::Unicast(_)));
                self.link = Some(link);
            }
            Err(e) => {
                self.session.connect_failed(monotonic_ns());
                if let Some(more) = self.connect_log.allow(now) {
                    eprintln!(
                        "bilbo-natnet: {e}; retrying every second ({more} more failures since the last report)"
                    );
                }
            }
        }
    }

    /// Takes one datagram: the marker frame it carried, if it was one. A failed socket drops
    /// the link (the session reconnects).
    fn receive(&mut self) -> Result<Option<MarkerFrame>, ShellError> {
        let server = self.server;
        let (Some(link), Some(stream)) = (self.link.as_ref(), self.stream.as_mut()) else {
            self.drop_link(monotonic_ns());
            return Ok(None);
        };
        let (len, from) = match link.receive(&mut self.buf) {
            Ok(got) => got,
            // Nothing within the receive timeout, or a signal (SIGTERM: the loop ends next turn).
            Err(e)
                if matches!(
                    e.kind(),
                    io::ErrorKind::WouldBlock
                        | io::ErrorKind::TimedOut
                        | io::ErrorKind::Interrupted
                ) =>
            {
                return Ok(None);
            }
            Err(e) => {
                eprintln!("bilbo-natnet: receive: {e}; reconnecting");
                self.drop_link(monotonic_ns());
                return Ok(None);
            }
        };
        let recv_ns = monotonic_ns();
        let datagram = &self.buf[..len.min(self.buf.len())];
        match stream.accept(datagram, from, recv_ns) {
            Ok(accepted) => {
                self.session.heard_from_server(recv_ns);
                let Datagram::Frame(f) = accepted else {
                    return Ok(None);
                };
                let msg = MarkerFrame::from_points(
                    f.frame_number,
                    f.t_ns,
                    MarkerSource::NatNet,
                    &f.points,
                )
                .map_err(|source| ShellError::Frame {
                    frame: f.frame_number,
                    source,
                })?;
                Ok(Some(msg))
            }
            Err(rejection) => {
                if from.ip() == IpAddr::V4(*server.ip()) {
                    self.session.heard_from_server(recv_ns);
                }
                if let Some(more) = self.reject_log.allow(recv_ns) {
                    eprintln!(
                        "bilbo-natnet: {rejection} ({more} more dropped since the last report)"
                    );
                }
                Ok(None)
            }
        }
    }

    fn log_summary(&self) {
        let c = self
            .stream
            .as_ref()
            .map(|s| *s.counts())
            .unwrap_or_default();
        eprintln!(
            "bilbo-natnet: terminating; published={} frames={} other_messages={} foreign={} undecodable={} too_many_markers={} non_finite={} absurd_coordinate={} out_of_order={} restarts={} occluded_skipped={} precision_in_4_0={} connects={} connect_failures={} silent_disconnects={} link_failures={}",
            self.published,
            c.frames,
            c.other_messages,
            c.foreign,
            c.undecodable,
            c.too_many_markers,
            c.non_finite,
            c.absurd_coordinate,
            c.out_of_order,
            c.restarts,
            c.occluded_skipped,
            c.precision_in_4_0,
            self.session.counts().connects,
            self.session.counts().connect_failures,
            self.session.counts().silent_disconnects,
            self.session.counts().link_failures
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn server_addresses() {
        assert_eq!(
            parse_server("10.0.0.5").unwrap(),
            "10.0.0.5:1510".parse().unwrap()
        );
        assert_eq!(
            parse_server("10.0.0.5:3000").unwrap(),
            "10.0.0.5:3000".parse().unwrap()
        );
        assert!(parse_server("motive.local").is_err());
        assert!(parse_server("::1").is_err());
    }
}
