//! Reading a recording back, including one whose writer was killed.
//!
//! The file is read as a stream of top-level MCAP records (opcode, length, body; the framing of
//! the MCAP specification), one record in memory at a time; each body is parsed with the `mcap`
//! crate (`parse_record`, `ChunkReader` with CRC checks). Reading stops with a
//! [`ReadWarning::Truncated`] — not an error — where the data ends early:
//!
//! - the file ends between two records without the footer (the writer never finished);
//! - a record's header or body runs past the end of the file (a chunk still being written has
//!   a placeholder length of 2⁶⁴ − 1, so a killed writer's open chunk lands here);
//! - the *last* record of the file is unreadable (a chunk whose header patch or CRC did not
//!   make it to disk before the kill). The same failure anywhere else is corruption, an error.
//!
//! Everything before that point is returned. A chunk is taken whole or not at all.
//! Errors ([`ReadError`]) are for files that are not recordings: no MCAP magic, a malformed
//! record in the middle, a channel with the wrong schema for its topic, a message that does not
//! parse as its channel's record — each naming file, channel (if any) and byte offset.

use std::collections::HashMap;
use std::fmt;
use std::fs::File;
use std::io::{BufReader, Read};
use std::path::{Path, PathBuf};

use mcap::records::{Record, op};
use serde::de::DeserializeOwned;

use crate::error::ReadError;
use crate::recorder::CONFIG_ATTACHMENT;
use crate::records::{
    ArmStateRecord, BagMetricsRecord, Decision, EpisodeEventRecord, EpisodeInfo, Fault,
    MarkerFrameRecord, Outcome, PlanRecord, SetpointRecord, episode_info,
};
use crate::topics::{MESSAGE_ENCODING, SCHEMA_ENCODING, Topic};

/// The largest uncompressed chunk accepted (the recorder writes chunks of
/// [`crate::RecorderOptions::chunk_size_bytes`], 1 MiB by default).
pub const MAX_CHUNK_BYTES: u64 = 256 << 20;

/// Something about a recording worth knowing that does not stop it from being read.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum ReadWarning {
    /// The data ends at `at_byte` of `file_len`: everything before was read.
    Truncated {
        /// Where the readable data ends (the offset of the first record not read).
        at_byte: u64,
        /// The file's size.
        file_len: u64,
        /// Why reading stopped there.
        reason: String,
    },
    /// Messages on a topic this reader does not know were skipped.
    UnknownTopic {
        /// The topic.
        topic: String,
        /// Messages skipped.
        messages: u64,
    },
}

impl fmt::Display for ReadWarning {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ReadWarning::Truncated {
                at_byte,
                file_len,
                reason,
            } => write!(
                f,
                "truncated at byte {at_byte} of {file_len}: {reason}; everything before was read"
            ),
            ReadWarning::UnknownTopic { topic, messages } => {
                write!(f, "skipped {messages} messages on unknown topic {topic}")
            }
        }
    }
}

/// A recording, read into memory.
#[derive(Debug, Clone, Default)]
pub struct Recording {
    /// The file.
    pub path: PathBuf,
    /// The MCAP header's profile (`bilbo` for files of this crate).
    pub profile: String,
    /// The `bilbo.episode` metadata, if present.
    pub info: Option<EpisodeInfo>,
    /// The `config.toml` attachment, if present.
    pub config_toml: Option<String>,
    /// Setpoints per arm (left, right), in file order.
    pub setpoints: [Vec<SetpointRecord>; 2],
    /// Arm states per arm (left, right).
    pub states: [Vec<ArmStateRecord>; 2],
    /// Mocap frames.
    pub markers: Vec<MarkerFrameRecord>,
    /// Bag metrics.
    pub bag_metrics: Vec<BagMetricsRecord>,
    /// The episode's timeline (events, decisions, the outcome).
    pub events: Vec<EpisodeEventRecord>,
    /// Faults.
    pub faults: Vec<Fault>,
    /// Accepted plans.
    pub plans: Vec<PlanRecord>,
    /// The file ended with its footer and magic (the writer finished).
    pub complete: bool,
    /// Warnings (truncation, skipped topics).
    pub warnings: Vec<ReadWarning>,
    /// The file's size in bytes.
    pub file_len: u64,
}

impl Recording {
    /// The logic's decisions, in order.
    pub fn decisions(&self) -> impl Iterator<Item = &Decision> {
        self.events.iter().filter_map(|e| e.decision.as_ref())
    }

    /// The episode's outcome (the last one, if several were recorded).
    pub fn outcome(&self) -> Option<&Outcome> {
        self.events.iter().rev().find_map(|e| e.outcome.as_ref())
    }

    /// Where the data was cut off, if it was.
    pub fn truncated_at(&self) -> Option<u64> {
        self.warnings.iter().find_map(|w| match w {
            ReadWarning::Truncated { at_byte, .. } => Some(*at_byte),
            _ => None,
        })
    }

    /// Messages read on all known topics.
    pub fn message_count(&self) -> usize {
        self.setpoints.iter().map(Vec::len).sum::<usize>()
            + self.states.iter().map(Vec::len).sum::<usize>()
            + self.markers.len()
            + self.bag_metrics.len()
            + self.events.len()
            + self.faults.len()
            + self.plans.len()
    }
}

/// Reads the recording at `path`. See the module docs for what is a warning and what an error.
pub fn read_recording(path: &Path) -> Result<Recording, ReadError> {
    let io = |source| ReadError::Io {
        path: path.to_path_buf(),
        source,
    };
    let file = File::open(path).map_err(io)?;
    let file_len = file.metadata().map_err(io)?.len();
    let mut input = BufReader::with_capacity(256 * 1024, file);
    let mut reader = Reader {
        rec: Recording {
            path: path.to_path_buf(),
            file_len,
            ..Recording::default()
        },
        schemas: HashMap::new(),
        channels: HashMap::new(),
        unknown: Vec::new(),
    };

    let mut magic = vec![0u8; mcap::MAGIC.len().min(file_len as usize)];
    input.read_exact(&mut magic).map_err(io)?;
    if magic != mcap::MAGIC {
        return Err(ReadError::NotMcap {
            path: path.to_path_buf(),
            found: magic,
            expected: mcap::MAGIC.to_vec(),
        });
    }
    let mut offset = mcap::MAGIC.len() as u64;
    let mut body = Vec::new();
    loop {
        let remaining = file_len - offset;
        if remaining == 0 {
            reader.truncated(
                offset,
                "the file ends without the summary and footer (the writer did not finish)",
            );
            break;
        }
        if remaining < 9 {
            reader.truncated(
                offset,
                &format!("a record header is cut off ({remaining} of 9 bytes)"),
            );
            break;
        }
        let mut head = [0u8; 9];
        input.read_exact(&mut head).map_err(io)?;
        let opcode = head[0];
        let len = u64::from_le_bytes([
            head[1], head[2], head[3], head[4], head[5], head[6], head[7], head[8],
        ]);
        if len > remaining - 9 {
            reader.truncated(
                offset,
                &format!(
                    "record 0x{opcode:02x} claims {len} bytes, {} remain (a record still being written)",
                    remaining - 9
                ),
            );
            break;
        }
        body.resize(len as usize, 0);
        input.read_exact(&mut body).map_err(io)?;
        let end = offset + 9 + len;
        match reader.record(opcode, &body, offset) {
            Ok(()) => {}
            Err(e) if end == file_len => {
                reader.truncated(offset, &format!("the last record is unreadable: {e}"));
                break;
            }
            Err(e) => return Err(e),
        }
        offset = end;
        if opcode == op::FOOTER {
            let mut tail = Vec::new();
            input.read_to_end(&mut tail).map_err(io)?;
            if tail == mcap::MAGIC {
                reader.rec.complete = true;
            } else {
                reader.truncated(offset, "the footer is not followed by the closing magic");
            }
            break;
        }
    }
    let mut rec = reader.rec;
    for (topic, messages) in reader.unknown {
        if messages > 0 {
            rec.warnings
                .push(ReadWarning::UnknownTopic { topic, messages });
        }
    }
    Ok(rec)
}

/// The records inside the chunk record `body`: decompressed and CRC-checked by mcap's sans-io
/// reader with a record length limit, so a corrupt length inside a chunk is an error rather than
/// an allocation of that size (mcap's `ChunkReader` has no limit).
fn chunk_records(opcode: u8, body: &[u8]) -> mcap::McapResult<Vec<(u8, Vec<u8>)>> {
    use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};
    let mut framed = Vec::with_capacity(9 + body.len());
    framed.push(opcode);
    framed.extend_from_slice(&(body.len() as u64).to_le_bytes());
    framed.extend_from_slice(body);
    let mut reader = LinearReader::new_with_options(
        LinearReaderOptions::default()
            .with_skip_start_magic(true)
            .with_skip_end_magic(true)
            .with_emit_chunks(false)
            .with_validate_chunk_crcs(true)
            .with_record_length_limit(MAX_CHUNK_BYTES as usize),
    );
    let mut input = &framed[..];
    let mut out = Vec::new();
    while let Some(event) = reader.next_event() {
        match event? {
            LinearReadEvent::ReadRequest(n) => {
                let n = n.min(input.len());
                reader.insert(n).copy_from_slice(&input[..n]);
                reader.notify_read(n);
                input = &input[n..];
            }
            LinearReadEvent::Record { opcode, data } => out.push((opcode, data.to_vec())),
        }
    }
    Ok(out)
}

/// What a channel id stands for: a known topic, or the index of an unknown one.
#[derive(Debug, Clone, Copy)]
enum Target {
    Known(Topic),
    Unknown(usize),
}

struct Reader {
    rec: Recording,
    /// Schema id → (name, encoding).
    schemas: HashMap<u16, (String, String)>,
    channels: HashMap<u16, (String, Target)>,
    /// Unknown topics and how many messages they had.
    unknown: Vec<(String, u64)>,
}

impl Reader {
    fn truncated(&mut self, at_byte: u64, reason: &str) {
        self.rec.warnings.push(ReadWarning::Truncated {
            at_byte,
            file_len: self.rec.file_len,
            reason: reason.to_string(),
        });
    }

    fn malformed(&self, offset: u64, opcode: u8, reason: impl fmt::Display) -> ReadError {
        ReadError::Record {
            path: self.rec.path.clone(),
            offset,
            opcode,
            reason: reason.to_string(),
        }
    }

    /// One top-level record at `offset`.
    fn record(&mut self, opcode: u8, body: &[u8], offset: u64) -> Result<(), ReadError> {
        let record =
            mcap::parse_record(opcode, body).map_err(|e| self.malformed(offset, opcode, e))?;
        match record {
            Record::Header(h) => self.rec.profile = h.profile,
            Record::Chunk { header, .. } => {
                // A corrupt size would make the decompressor reserve it up front.
                if header.uncompressed_size > MAX_CHUNK_BYTES {
                    return Err(self.malformed(
                        offset,
                        opcode,
                        format!(
                            "chunk claims {} uncompressed bytes, more than the {MAX_CHUNK_BYTES} this reader accepts",
                            header.uncompressed_size
                        ),
                    ));
                }
                // Decode the whole chunk before taking anything from it: a chunk is all or
                // nothing (its CRC is checked at its end).
                let inner = chunk_records(opcode, body)
                    .map_err(|e| self.malformed(offset, opcode, format!("chunk: {e}")))?;
                let mut staged = self.stage();
                for (op, data) in inner {
                    let r = mcap::parse_record(op, &data).map_err(|e| {
                        self.malformed(offset, opcode, format!("chunk: record 0x{op:02x}: {e}"))
                    })?;
                    staged.inner(r, offset)?;
                }
                staged.commit(self);
            }
            Record::Attachment { header, data, .. } if header.name == CONFIG_ATTACHMENT => {
                let text = String::from_utf8(data.into_owned()).map_err(|e| {
                    self.malformed(
                        offset,
                        opcode,
                        format!("{CONFIG_ATTACHMENT} is not UTF-8: {e}"),
                    )
                })?;
                self.rec.config_toml = Some(text);
            }
            Record::Metadata(m) if m.name == episode_info::METADATA_NAME => {
                let info = EpisodeInfo::from_metadata(&m.metadata).map_err(|(key, reason)| {
                    ReadError::Metadata {
                        path: self.rec.path.clone(),
                        name: m.name.clone(),
                        offset,
                        key,
                        reason,
                    }
                })?;
                self.rec.info = Some(info);
            }
            other => {
                let mut staged = self.stage();
                staged.inner(other, offset)?;
                staged.commit(self);
            }
        }
        Ok(())
    }

    fn stage(&self) -> Staged {
        Staged {
            path: self.rec.path.clone(),
            schemas: self.schemas.clone(),
            channels: self.channels.clone(),
            unknown: self.unknown.clone(),
            out: Recording::default(),
        }
    }
}

/// Records read from one top-level record, applied to the [`Reader`] only when all of it read.
struct Staged {
    path: PathBuf,
    schemas: HashMap<u16, (String, String)>,
    channels: HashMap<u16, (String, Target)>,
    unknown: Vec<(String, u64)>,
    out: Recording,
}

impl Staged {
    fn commit(self, r: &mut Reader) {
        r.schemas = self.schemas;
        r.channels = self.channels;
        r.unknown = self.unknown;
        let o = self.out;
        let rec = &mut r.rec;
        for (dst, src) in rec.setpoints.iter_mut().zip(o.setpoints) {
            dst.extend(src);
        }
        for (dst, src) in rec.states.iter_mut().zip(o.states) {
            dst.extend(src);
        }
        rec.markers.extend(o.markers);
        rec.bag_metrics.extend(o.bag_metrics);
        rec.events.extend(o.events);
        rec.faults.extend(o.faults);
        rec.plans.extend(o.plans);
    }

    /// A schema, channel or message record (top level or inside the chunk at `offset`).
    fn inner(&mut self, record: Record<'_>, offset: u64) -> Result<(), ReadError> {
        match record {
            Record::Schema { header, .. } => {
                self.schemas
                    .insert(header.id, (header.name, header.encoding));
            }
            Record::Channel(c) => {
                let target = match Topic::from_name(&c.topic) {
                    Some(topic) => {
                        let found = match self.schemas.get(&c.schema_id) {
                            Some((name, enc)) => (name.as_str(), enc.as_str()),
                            None => ("(none)", ""),
                        };
                        if found != (topic.schema_name(), SCHEMA_ENCODING)
                            || c.message_encoding != MESSAGE_ENCODING
                        {
                            return Err(ReadError::WrongSchema {
                                path: self.path.clone(),
                                topic: c.topic.clone(),
                                offset,
                                found: format!(
                                    "{} ({} schema, {} messages)",
                                    found.0, found.1, c.message_encoding
                                ),
                                expected: format!(
                                    "{} ({SCHEMA_ENCODING} schema, {MESSAGE_ENCODING} messages)",
                                    topic.schema_name()
                                ),
                            });
                        }
                        Target::Known(topic)
                    }
                    None => {
                        let i = match self.unknown.iter().position(|(t, _)| *t == c.topic) {
                            Some(i) => i,
                            None => {
                                self.unknown.push((c.topic.clone(), 0));
                                self.unknown.len() - 1
                            }
                        };
                        Target::Unknown(i)
                    }
                };
                self.channels.insert(c.id, (c.topic, target));
            }
            Record::Message { header, data } => {
                let Some((topic_name, target)) = self.channels.get(&header.channel_id) else {
                    return Err(ReadError::UnknownChannel {
                        path: self.path.clone(),
                        offset,
                        channel_id: header.channel_id,
                    });
                };
                let topic = match *target {
                    Target::Known(t) => t,
                    Target::Unknown(i) => {
                        self.unknown[i].1 += 1;
                        return Ok(());
                    }
                };
                let ctx = MessageContext {
                    path: &self.path,
                    topic: topic_name,
                    offset,
                    sequence: header.sequence,
                    log_time_ns: header.log_time,
                };
                let o = &mut self.out;
                match topic {
                    Topic::SetpointLeft => o.setpoints[0].push(ctx.parse(&data)?),
                    Topic::SetpointRight => o.setpoints[1].push(ctx.parse(&data)?),
                    Topic::StateLeft => o.states[0].push(ctx.parse(&data)?),
                    Topic::StateRight => o.states[1].push(ctx.parse(&data)?),
                    Topic::Markers => o.markers.push(ctx.parse::<MarkerFrameRecord>(&data)?),
                    Topic::BagMetrics => o.bag_metrics.push(ctx.parse::<BagMetricsRecord>(&data)?),
                    Topic::EpisodeEvents => o.events.push(ctx.parse::<EpisodeEventRecord>(&data)?),
                    Topic::Faults => o.faults.push(ctx.parse::<Fault>(&data)?),
                    Topic::Trajectory => o.plans.push(ctx.parse::<PlanRecord>(&data)?),
                }
            }
            // Indexes, statistics, data end, summary offsets, unknown (private) records: the
            // linear read does not need them.
            _ => {}
        }
        Ok(())
    }
}

struct MessageContext<'a> {
    path: &'a Path,
    topic: &'a str,
    offset: u64,
    sequence: u32,
    log_time_ns: u64,
}

impl MessageContext<'_> {
    fn parse<T: DeserializeOwned>(&self, data: &[u8]) -> Result<T, ReadError> {
        let mut de = serde_json::Deserializer::from_slice(data);
        serde_path_to_error::deserialize(&mut de).map_err(|e| ReadError::Message {
            path: self.path.to_path_buf(),
            topic: self.topic.to_string(),
            offset: self.offset,
            sequence: self.sequence,
            log_time_ns: self.log_time_ns,
            reason: format!("field `{}`: {}", e.path(), e.inner()),
        })
    }
}
