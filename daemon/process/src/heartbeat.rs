//! Heartbeats: one's own, and watching the peers'.
//!
//! A heartbeat is a pub/sub sample (one allocation per send in iceoryx2 0.10), so it is sent
//! from a non-real-time thread, every [`qos::HEARTBEAT_PERIOD_NS`].

use std::collections::HashMap;

use bilbo_shm_types::open::{self, OpenError};
use bilbo_shm_types::{HealthStatus, Heartbeat, ProcessKind, ServiceNames, qos};
use iceoryx2::node::Node;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::ipc;

/// A heartbeat could not be sent, or a peer's not watched.
#[derive(Debug, thiserror::Error)]
pub enum HeartbeatError {
    /// A heartbeat service could not be opened.
    #[error(transparent)]
    Open(#[from] OpenError),
    /// Sending one's own heartbeat failed.
    #[error("heartbeat of {process}: {source}")]
    Send {
        /// This process.
        process: &'static str,
        /// iceoryx2's error.
        #[source]
        source: iceoryx2::port::SendError,
    },
    /// A peer's heartbeat subscriber could not be created.
    #[error("heartbeat subscriber of {process}: {source}")]
    Subscriber {
        /// The peer.
        process: &'static str,
        /// iceoryx2's error.
        #[source]
        source: iceoryx2::port::subscriber::SubscriberCreateError,
    },
}

/// Publishes this process's heartbeat.
pub struct HeartbeatSender {
    publisher: Publisher<ipc::Service, Heartbeat, ()>,
    process: ProcessKind,
    pid: u32,
    seq: u64,
    last_sent_ns: Option<u64>,
}

impl std::fmt::Debug for HeartbeatSender {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("HeartbeatSender")
            .field("process", &self.process)
            .field("seq", &self.seq)
            .finish()
    }
}

impl HeartbeatSender {
    /// Opens `<prefix>/v1/heartbeat/<process>` and its publisher.
    pub fn new(
        node: &Node<ipc::Service>,
        names: &ServiceNames,
        process: ProcessKind,
    ) -> Result<HeartbeatSender, OpenError> {
        let service = open::heartbeat(node, names, process)?;
        let publisher = open::publisher(&service, &qos::HEARTBEAT)?;
        Ok(HeartbeatSender {
            publisher,
            process,
            pid: std::process::id(),
            seq: 0,
            last_sent_ns: None,
        })
    }

    /// Sends a heartbeat now with `status`.
    pub fn send(&mut self, status: HealthStatus, now_ns: u64) -> Result<(), HeartbeatError> {
        self.seq += 1;
        let hb = Heartbeat::new(self.process, status, self.pid, self.seq, now_ns);
        self.publisher
            .send_copy(hb)
            .map_err(|source| HeartbeatError::Send {
                process: self.process.name(),
                source,
            })?;
        self.last_sent_ns = Some(now_ns);
        Ok(())
    }

    /// Sends a heartbeat if a period has passed since the last one; true if it sent.
    pub fn tick(&mut self, status: HealthStatus, now_ns: u64) -> Result<bool, HeartbeatError> {
        match self.last_sent_ns {
            Some(t) if now_ns.saturating_sub(t) < qos::HEARTBEAT_PERIOD_NS => Ok(false),
            _ => self.send(status, now_ns).map(|()| true),
        }
    }
}

/// The newest heartbeat of one peer, and when it was received.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PeerBeat {
    /// The heartbeat (validated).
    pub heartbeat: Heartbeat,
    /// When this process received it (CLOCK_MONOTONIC, ns).
    pub received_ns: u64,
}

/// Watches the heartbeats of some peers.
pub struct PeerWatch {
    subscribers: Vec<(ProcessKind, Subscriber<ipc::Service, Heartbeat, ()>)>,
    last: HashMap<u8, PeerBeat>,
    rejected: u64,
}

impl std::fmt::Debug for PeerWatch {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("PeerWatch")
            .field("last", &self.last)
            .field("rejected", &self.rejected)
            .finish()
    }
}

impl PeerWatch {
    /// Subscribes to the heartbeats of `peers`.
    pub fn new(
        node: &Node<ipc::Service>,
        names: &ServiceNames,
        peers: &[ProcessKind],
    ) -> Result<PeerWatch, HeartbeatError> {
        let mut subscribers = Vec::new();
        for &p in peers {
            let service = open::heartbeat(node, names, p)?;
            let sub = service.subscriber_builder().create().map_err(|source| {
                HeartbeatError::Subscriber {
                    process: p.name(),
                    source,
                }
            })?;
            subscribers.push((p, sub));
        }
        Ok(PeerWatch {
            subscribers,
            last: HashMap::new(),
            rejected: 0,
        })
    }

    /// Takes every heartbeat that arrived; invalid ones, or ones claiming to be another
    /// process, are counted and dropped.
    pub fn poll(&mut self, now_ns: u64) {
        for (kind, sub) in &self.subscribers {
            loop {
                match sub.receive() {
                    Ok(Some(sample)) => {
                        let hb = *sample.payload();
                        if hb.validate().is_err() || hb.process != kind.code() {
                            self.rejected += 1;
                            continue;
                        }
                        let newer = self
                            .last
                            .get(&kind.code())
                            .is_none_or(|b| hb.seq > b.heartbeat.seq || hb.pid != b.heartbeat.pid);
                        if newer {
                            self.last.insert(
                                kind.code(),
                                PeerBeat {
                                    heartbeat: hb,
                                    received_ns: now_ns,
                                },
                            );
                        } else {
                            self.rejected += 1;
                        }
                    }
                    Ok(None) => break,
                    Err(_) => {
                        self.rejected += 1;
                        break;
                    }
                }
            }
        }
    }

    /// The newest heartbeat of `peer`.
    pub fn last(&self, peer: ProcessKind) -> Option<&PeerBeat> {
        self.last.get(&peer.code())
    }

    /// Heartbeats dropped as invalid, misaddressed or replayed.
    pub fn rejected(&self) -> u64 {
        self.rejected
    }
}
