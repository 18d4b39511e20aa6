//! The Foxglove WebSocket server (feature `foxglove`): every topic of [`crate::topics`] as a
//! channel of the Foxglove SDK, and [`FoxgloveSink`], which logs the live view's messages on
//! them.
//!
//! The server runs on a tokio runtime of its own with one worker thread (the SDK would
//! otherwise start one per core), on a [`Context`] of its own (not the SDK's process-wide
//! default, so two servers in one process — tests — never share channels). The SDK queues
//! messages per client and drops a slow client's oldest ones, so logging never blocks the
//! shared-memory loop. It negotiates the WebSocket subprotocols `foxglove.sdk.v1` and
//! `foxglove.sdk.v1.1` (the Foxglove app offers them).

use std::net::SocketAddr;
use std::sync::Arc;

use bilbo_shm_types::Arm;
use foxglove::schemas::packed_element_field::NumericType;
use foxglove::schemas::{
    FrameTransform, FrameTransforms, Log, PackedElementField, PointCloud, Pose, Quaternion,
    Timestamp, Vector3, log,
};
use foxglove::{Channel, Context, RawChannel, Schema, WebSocketServer, WebSocketServerHandle};
use serde::Serialize;

use crate::events::{EventView, LogLevel, LogLine};
use crate::joints::JointStateView;
use crate::markers::{
    MOCAP_FRAME, MOCAP_IN_WORLD, MarkerCloud, POINT_FIELDS, POINT_STRIDE, WORLD_FRAME,
};
use crate::metrics::MetricsView;
use crate::sink::Sink;
use crate::stats::StatsView;
use crate::status::StatusView;
use crate::topics;

/// The server could not start.
#[derive(Debug, thiserror::Error)]
pub enum ServerError {
    /// The runtime could not be built (no threads?).
    #[error("the WebSocket server's runtime: {0}")]
    Runtime(std::io::Error),
    /// A channel could not be made.
    #[error("channel {topic}: {reason}")]
    Channel {
        /// The topic.
        topic: &'static str,
        /// The SDK's error.
        reason: String,
    },
    /// The address is taken or not ours.
    #[error(
        "--bind {addr}: {reason} (is another bilbo-live or Foxglove bridge running? pick another port with --bind)"
    )]
    Bind {
        /// The address.
        addr: SocketAddr,
        /// The SDK's error.
        reason: String,
    },
}

/// The running server. Dropping it without [`LiveServer::stop`] aborts the client tasks.
pub struct LiveServer {
    handle: Option<WebSocketServerHandle>,
    runtime: tokio::runtime::Runtime,
    addr: SocketAddr,
}

impl std::fmt::Debug for LiveServer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LiveServer")
            .field("addr", &self.addr)
            .finish_non_exhaustive()
    }
}

impl LiveServer {
    /// Makes every channel and starts serving on `bind` (port 0: any free port). `name` is what
    /// the Foxglove app shows for the connection.
    pub fn start(bind: SocketAddr, name: &str) -> Result<(LiveServer, FoxgloveSink), ServerError> {
        let ctx = Context::new();
        let sink = FoxgloveSink::new(&ctx)?;
        let runtime = tokio::runtime::Builder::new_multi_thread()
            .worker_threads(1)
            .thread_name("bilbo-live-ws")
            .enable_all()
            .build()
            .map_err(ServerError::Runtime)?;
        let server = WebSocketServer::new()
            .name(name)
            .bind(crate::args::host(&bind), bind.port())
            .context(&ctx)
            .tokio_runtime(runtime.handle());
        let handle = runtime
            .block_on(server.start())
            .map_err(|e| ServerError::Bind {
                addr: bind,
                reason: e.to_string(),
            })?;
        let addr = SocketAddr::new(bind.ip(), handle.port());
        Ok((
            LiveServer {
                handle: Some(handle),
                runtime,
                addr,
            },
            sink,
        ))
    }

    /// Where it listens (with the real port when `--bind` said 0).
    pub fn addr(&self) -> SocketAddr {
        self.addr
    }

    /// The URL to give the Foxglove app.
    pub fn url(&self) -> String {
        format!(
            "ws://{}:{}",
            crate::args::host(&self.addr),
            self.addr.port()
        )
    }

    /// Clients connected now.
    pub fn clients(&self) -> usize {
        self.handle
            .as_ref()
            .map_or(0, WebSocketServerHandle::client_count)
    }

    /// Closes every connection and waits for the server's tasks to end.
    pub fn stop(mut self) {
        if let Some(handle) = self.handle.take() {
            let shutdown = handle.stop();
            self.runtime.block_on(async move {
                // The SDK's `wait` is async; on our own runtime it must be awaited there.
                shutdown.wait().await;
            });
        }
    }
}

/// Logs the live view's messages on the server's channels.
pub struct FoxgloveSink {
    /// The channels' context: the SDK disconnects every channel when its context is dropped.
    _context: Arc<Context>,
    arms: [Arc<RawChannel>; 2],
    metrics: Arc<RawChannel>,
    events: Arc<RawChannel>,
    status: Arc<RawChannel>,
    live: Arc<RawChannel>,
    markers: Channel<PointCloud>,
    log: Channel<Log>,
    frames: Channel<FrameTransforms>,
}

impl std::fmt::Debug for FoxgloveSink {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("FoxgloveSink").finish_non_exhaustive()
    }
}

impl FoxgloveSink {
    fn new(ctx: &Arc<Context>) -> Result<Self, ServerError> {
        let json = topics::json_topics();
        let raw = |topic: &'static str| -> Result<Arc<RawChannel>, ServerError> {
            let spec = json
                .iter()
                .find(|t| t.topic == topic)
                .ok_or(ServerError::Channel {
                    topic,
                    reason: "no JSON schema for it".into(),
                })?;
            let schema = serde_json::to_vec(&spec.schema).map_err(|e| ServerError::Channel {
                topic,
                reason: e.to_string(),
            })?;
            ctx.channel_builder(topic)
                .message_encoding("json")
                .schema(Schema::new(spec.schema_name, "jsonschema", schema))
                .build_raw()
                .map_err(|e| ServerError::Channel {
                    topic,
                    reason: e.to_string(),
                })
        };
        Ok(FoxgloveSink {
            _context: Arc::clone(ctx),
            arms: [raw(topics::ARM_LEFT)?, raw(topics::ARM_RIGHT)?],
            metrics: raw(topics::METRICS)?,
            events: raw(topics::EVENTS)?,
            status: raw(topics::STATUS)?,
            live: raw(topics::LIVE)?,
            markers: ctx.channel_builder(topics::MARKERS).build(),
            log: ctx.channel_builder(topics::LOG).build(),
            frames: ctx.channel_builder(topics::FRAMES).build(),
        })
    }
}

/// Logs `view` as JSON on `channel` (only when a client listens: the SDK skips channels with
/// no subscriber, and so does this, before serialising).
fn log_json(channel: &RawChannel, view: &impl Serialize) {
    if !channel.has_sinks() {
        return;
    }
    match serde_json::to_vec(view) {
        Ok(bytes) => channel.log(&bytes),
        Err(e) => tracing::warn!("{}: not serialisable: {e}", channel.topic()),
    }
}

impl Sink for FoxgloveSink {
    fn joint_state(&mut self, view: &JointStateView) {
        // The view names its arm; the translation made the name from an `Arm`.
        let i = Arm::from_name(view.arm).map_or(0, Arm::index);
        log_json(&self.arms[i], view);
    }

    fn markers(&mut self, cloud: &MarkerCloud) {
        if !self.markers.has_sinks() {
            return;
        }
        self.markers.log(&PointCloud {
            timestamp: Some(Timestamp::now()),
            frame_id: MOCAP_FRAME.to_owned(),
            pose: Some(identity()),
            point_stride: POINT_STRIDE,
            fields: POINT_FIELDS
                .iter()
                .map(|&(name, offset)| PackedElementField {
                    name: name.to_owned(),
                    offset,
                    r#type: NumericType::Float64 as i32,
                })
                .collect(),
            data: foxglove::bytes::Bytes::from(cloud.data.clone()),
        });
    }

    fn metrics(&mut self, view: &MetricsView) {
        log_json(&self.metrics, view);
    }

    fn event(&mut self, view: &EventView, line: &LogLine) {
        log_json(&self.events, view);
        if self.log.has_sinks() {
            let level = match line.level {
                LogLevel::Info => log::Level::Info,
                LogLevel::Warning => log::Level::Warning,
                LogLevel::Error => log::Level::Error,
            };
            self.log.log(&Log {
                timestamp: Some(Timestamp::now()),
                level: level as i32,
                message: line.message.clone(),
                name: line.name.to_owned(),
                file: String::new(),
                line: 0,
            });
        }
    }

    fn status(&mut self, view: &StatusView) {
        log_json(&self.status, view);
    }

    fn stats(&mut self, view: &StatsView) {
        log_json(&self.live, view);
        if self.frames.has_sinks() {
            let [x, y, z, w] = MOCAP_IN_WORLD;
            self.frames.log(&FrameTransforms {
                transforms: vec![FrameTransform {
                    timestamp: Some(Timestamp::now()),
                    parent_frame_id: WORLD_FRAME.to_owned(),
                    child_frame_id: MOCAP_FRAME.to_owned(),
                    translation: Some(Vector3 {
                        x: 0.0,
                        y: 0.0,
                        z: 0.0,
                    }),
                    rotation: Some(Quaternion { x, y, z, w }),
                }],
            });
        }
    }
}

fn identity() -> Pose {
    Pose {
        position: Some(Vector3 {
            x: 0.0,
            y: 0.0,
            z: 0.0,
        }),
        orientation: Some(Quaternion {
            x: 0.0,
            y: 0.0,
            z: 0.0,
            w: 1.0,
        }),
    }
}
