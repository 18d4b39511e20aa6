//! The writer: one MCAP file per episode, written from the control's non-real-time recorder
//! thread (the real-time threads hand their samples over through a ring and never touch this).
//!
//! Layout of a file: header; the schemas and channels of every [`Topic`] and the
//! `bilbo.episode` metadata, flushed at once (so even a file killed in its first millisecond
//! says what it is); the configuration as the attachment `config.toml`; then the messages in
//! chunks, flushed per [`RecorderOptions`]; at [`Recorder::finish`] the summary and footer.
//!
//! Memory is bounded: the MCAP writer streams the open chunk to the file (it holds the
//! compressor state and the chunk's message index, 16 B per message), so at most one chunk's
//! index is in memory, plus one reused JSON buffer.

use std::borrow::Cow;
use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufWriter, Seek, Write};
use std::path::Path;

use bilbo_config::BilboConfig;
use bilbo_shm_types::{Arm, ArmState, BagMetricsMsg, EpisodeEvent, JointSetpoint, MarkerFrame};
use mcap::records::{MessageHeader, Metadata};
use serde::Serialize;

use crate::error::RecordError;
use crate::options::{Compression, RecorderOptions};
use crate::records::{
    ArmStateRecord, BagMetricsRecord, Decision, EpisodeEventRecord, EpisodeInfo, Fault,
    MarkerFrameRecord, Outcome, PlanRecord, SetpointRecord, episode_info,
};
use crate::topics::{MESSAGE_ENCODING, SCHEMA_ENCODING, Topic};

/// The attachment holding the configuration the episode ran with (TOML).
pub const CONFIG_ATTACHMENT: &str = "config.toml";
/// The metadata record written by [`Recorder::outcome`].
pub const OUTCOME_METADATA: &str = "bilbo.outcome";
/// The MCAP header's profile.
pub const PROFILE: &str = "bilbo";

/// How much was written.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct RecorderStats {
    /// Messages per topic, in [`Topic::ALL`] order.
    pub messages: [u64; Topic::ALL.len()],
    /// Flushes done (each finishes a chunk).
    pub flushes: u64,
    /// Messages written since the last flush (lost if the process dies now).
    pub unflushed: u32,
}

impl RecorderStats {
    /// Messages on all topics.
    pub fn total(&self) -> u64 {
        self.messages.iter().sum()
    }
}

/// Writes one episode's recording. See the module docs.
pub struct Recorder<W: Write + Seek> {
    mcap: Option<mcap::Writer<W>>,
    name: String,
    channels: [u16; Topic::ALL.len()],
    options: RecorderOptions,
    stats: RecorderStats,
    last_flush_ns: u64,
    json: Vec<u8>,
}

impl<W: Write + Seek> std::fmt::Debug for Recorder<W> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Recorder")
            .field("name", &self.name)
            .field("options", &self.options)
            .field("stats", &self.stats)
            .finish_non_exhaustive()
    }
}

impl Recorder<BufWriter<File>> {
    /// Creates (or truncates) `path` and writes the start of the recording: schemas, channels,
    /// the episode's metadata and the configuration, flushed. `now_ns` (CLOCK_MONOTONIC) starts
    /// the flush clock and stamps the attachment.
    pub fn create(
        path: &Path,
        info: &EpisodeInfo,
        config: &BilboConfig,
        options: RecorderOptions,
        now_ns: u64,
    ) -> Result<Self, RecordError> {
        let file = File::create(path).map_err(|source| RecordError::Create {
            path: path.to_path_buf(),
            source,
        })?;
        Self::new(
            BufWriter::with_capacity(64 * 1024, file),
            path.display().to_string(),
            info,
            config,
            options,
            now_ns,
        )
    }
}

impl<W: Write + Seek> Recorder<W> {
    /// Like [`Recorder::create`] on any seekable stream; `name` is used in errors.
    pub fn new(
        stream: W,
        name: String,
        info: &EpisodeInfo,
        config: &BilboConfig,
        options: RecorderOptions,
        now_ns: u64,
    ) -> Result<Self, RecordError> {
        let mcap_err = |what: &str| {
            let name = name.clone();
            let what = what.to_string();
            move |source| RecordError::Mcap {
                path: name,
                what,
                source,
            }
        };
        let (compression, level) = match options.compression {
            Compression::None => (None, 0),
            Compression::Zstd { level } => (Some(mcap::Compression::Zstd), level.max(1)),
        };
        let mut mcap = mcap::WriteOptions::new()
            .profile(PROFILE)
            .library(format!(
                "bilbo-recording/{} {}",
                env!("CARGO_PKG_VERSION"),
                mcap::LIBRARY_IDENTIFIER
            ))
            .compression(compression)
            .compression_level(level)
            .compression_threads(0)
            .chunk_size(Some(options.chunk_size_bytes))
            .create(stream)
            .map_err(mcap_err("header"))?;

        let mut channels = [0u16; Topic::ALL.len()];
        let mut schema_ids: BTreeMap<&str, u16> = BTreeMap::new();
        for topic in Topic::ALL {
            let schema_id = match schema_ids.get(topic.schema_name()) {
                Some(&id) => id,
                None => {
                    let id = mcap
                        .add_schema(
                            topic.schema_name(),
                            SCHEMA_ENCODING,
                            topic.schema_json().as_bytes(),
                        )
                        .map_err(mcap_err(&format!("schema of {}", topic.name())))?;
                    schema_ids.insert(topic.schema_name(), id);
                    id
                }
            };
            channels[topic.index()] = mcap
                .add_channel(schema_id, topic.name(), MESSAGE_ENCODING, &BTreeMap::new())
                .map_err(mcap_err(&format!("channel {}", topic.name())))?;
        }
        mcap.write_metadata(&Metadata {
            name: episode_info::METADATA_NAME.to_string(),
            metadata: info.to_metadata(),
        })
        .map_err(mcap_err("episode metadata"))?;
        let toml = toml::to_string(config).map_err(|e| RecordError::Encode {
            path: name.clone(),
            what: "the configuration as TOML".into(),
            reason: e.to_string(),
        })?;
        mcap.attach(&mcap::Attachment {
            log_time: now_ns,
            create_time: now_ns,
            name: CONFIG_ATTACHMENT.to_string(),
            media_type: "application/toml".to_string(),
            data: Cow::Borrowed(toml.as_bytes()),
        })
        .map_err(mcap_err("config attachment"))?;
        mcap.flush().map_err(mcap_err("flush"))?;
        Ok(Recorder {
            mcap: Some(mcap),
            name,
            channels,
            options,
            stats: RecorderStats {
                flushes: 1,
                ..RecorderStats::default()
            },
            last_flush_ns: now_ns,
            json: Vec::with_capacity(4096),
        })
    }

    /// A setpoint the control sent to `arm`.
    pub fn setpoint(&mut self, arm: Arm, s: &JointSetpoint) -> Result<(), RecordError> {
        self.setpoint_record(arm, &SetpointRecord::from(s))
    }

    /// A setpoint already in its recorded form (what a writer that buffers setpoints keeps).
    pub fn setpoint_record(&mut self, arm: Arm, s: &SetpointRecord) -> Result<(), RecordError> {
        let topic = match arm {
            Arm::Left => Topic::SetpointLeft,
            Arm::Right => Topic::SetpointRight,
        };
        self.write(topic, s.t_ns, s)
    }

    /// A state `arm` reported (the arm whose service it was read from).
    pub fn arm_state(&mut self, arm: Arm, s: &ArmState) -> Result<(), RecordError> {
        let topic = match arm {
            Arm::Left => Topic::StateLeft,
            Arm::Right => Topic::StateRight,
        };
        self.write(topic, s.t_ns, &ArmStateRecord::from(s))
    }

    /// A mocap frame.
    pub fn markers(&mut self, f: &MarkerFrame) -> Result<(), RecordError> {
        self.write(Topic::Markers, f.t_ns, &MarkerFrameRecord::from(f))
    }

    /// Bag metrics.
    pub fn bag_metrics(&mut self, m: &BagMetricsMsg) -> Result<(), RecordError> {
        self.write(Topic::BagMetrics, m.t_ns, &BagMetricsRecord::from(m))
    }

    /// An episode event the control published.
    pub fn episode_event(&mut self, e: &EpisodeEvent) -> Result<(), RecordError> {
        self.write(Topic::EpisodeEvents, e.t_ns, &EpisodeEventRecord::from(e))
    }

    /// A decision of the episode logic, with the observation that caused it.
    pub fn decision(&mut self, d: &Decision) -> Result<(), RecordError> {
        self.write(Topic::EpisodeEvents, d.t_ns, &EpisodeEventRecord::from(d))
    }

    /// The episode's end: an entry on `/episode/events`, and the `bilbo.outcome` metadata
    /// record (for viewers); flushed at once.
    pub fn outcome(&mut self, o: &Outcome) -> Result<(), RecordError> {
        self.write(Topic::EpisodeEvents, o.t_ns, &EpisodeEventRecord::from(o))?;
        let mut m = BTreeMap::new();
        m.insert("result".to_string(), o.result.name().to_string());
        m.insert("reason".to_string(), o.reason.clone());
        m.insert("actions".to_string(), o.actions.to_string());
        m.insert("t_ns".to_string(), o.t_ns.to_string());
        let name = self.name.clone();
        let mcap = self.live()?;
        let r = mcap
            .write_metadata(&Metadata {
                name: OUTCOME_METADATA.to_string(),
                metadata: m,
            })
            .and_then(|()| mcap.flush());
        self.check(r, "outcome metadata", &name)?;
        self.stats.flushes += 1;
        self.stats.unflushed = 0;
        self.last_flush_ns = o.t_ns.max(self.last_flush_ns);
        Ok(())
    }

    /// A fault.
    pub fn fault(&mut self, f: &Fault) -> Result<(), RecordError> {
        self.write(Topic::Faults, f.t_ns, f)
    }

    /// An accepted plan.
    pub fn plan(&mut self, p: &PlanRecord) -> Result<(), RecordError> {
        self.write(Topic::Trajectory, p.t_ns, p)
    }

    /// Flushes if [`RecorderOptions::flush_interval_ns`] has passed since the last flush and
    /// something is pending. Returns whether it flushed. Call it at least that often.
    pub fn flush_if_due(&mut self, now_ns: u64) -> Result<bool, RecordError> {
        if self.stats.unflushed == 0
            || now_ns.saturating_sub(self.last_flush_ns) < self.options.flush_interval_ns
        {
            return Ok(false);
        }
        self.flush()?;
        self.last_flush_ns = now_ns;
        Ok(true)
    }

    /// Finishes the open chunk and hands everything to the kernel: after this returns, a kill
    /// loses nothing written so far.
    pub fn flush(&mut self) -> Result<(), RecordError> {
        let name = self.name.clone();
        let r = self.live()?.flush();
        self.check(r, "flush", &name)?;
        self.stats.flushes += 1;
        self.stats.unflushed = 0;
        Ok(())
    }

    /// What has been written so far.
    pub fn stats(&self) -> RecorderStats {
        self.stats
    }

    /// Writes the summary and footer and flushes: the file is complete.
    pub fn finish(mut self) -> Result<RecorderStats, RecordError> {
        let name = self.name.clone();
        let r = self.live()?.finish().map(|_| ());
        self.check(r, "summary and footer", &name)?;
        if let Some(w) = self.mcap.take() {
            w.into_inner().flush().map_err(|e| RecordError::Mcap {
                path: name,
                what: "flush".into(),
                source: e.into(),
            })?;
        }
        self.stats.unflushed = 0;
        Ok(self.stats)
    }

    fn live(&mut self) -> Result<&mut mcap::Writer<W>, RecordError> {
        self.mcap.as_mut().ok_or_else(|| RecordError::Poisoned {
            path: self.name.clone(),
        })
    }

    /// Turns a writer error into ours, and stops further writing after one (the file's state is
    /// unknown, and the mcap writer may panic if used after a failed chunk).
    fn check(
        &mut self,
        r: mcap::McapResult<()>,
        what: &str,
        name: &str,
    ) -> Result<(), RecordError> {
        r.map_err(|source| {
            // Dropping the writer makes a best-effort attempt to finish the file (mcap's
            // writer refuses writes after a failure and never panics in drop).
            self.mcap = None;
            RecordError::Mcap {
                path: name.to_string(),
                what: what.to_string(),
                source,
            }
        })
    }

    fn write<T: Serialize>(
        &mut self,
        topic: Topic,
        log_time: u64,
        record: &T,
    ) -> Result<(), RecordError> {
        self.json.clear();
        serde_json::to_writer(&mut self.json, record).map_err(|e| RecordError::Encode {
            path: self.name.clone(),
            what: format!("a message on {}", topic.name()),
            reason: e.to_string(),
        })?;
        let i = topic.index();
        let header = MessageHeader {
            channel_id: self.channels[i],
            sequence: self.stats.messages[i] as u32,
            log_time,
            publish_time: log_time,
        };
        let name = self.name.clone();
        let json = std::mem::take(&mut self.json);
        let r = self.live()?.write_to_known_channel(&header, &json);
        self.json = json;
        self.check(r, &format!("message on {}", topic.name()), &name)?;
        self.stats.messages[i] += 1;
        self.stats.unflushed += 1;
        if self.stats.unflushed >= self.options.flush_messages {
            self.flush()?;
        }
        Ok(())
    }
}
