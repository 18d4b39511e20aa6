//! A live OptiTrack Motive stream: NatNet datagrams in, checked marker frames out.
//!
//! # Why the `natnet` crate and not an own parser
//!
//! `natnet` 0.1.0 (`docs/natnet.md`) decodes NatNet 3.0, 3.1, 4.0 and 4.1 frame-of-data
//! packets (the layouts Motive 2.x–3.x streams), unicast and multicast alike, labeled and
//! unlabeled markers, with a bounds-checked reader: every count is checked against the bytes
//! left before anything is allocated, truncated or garbage input is an [`natnet::Error`], never
//! a panic (`#![forbid(unsafe_code)]`). Its labeled-marker layout is marked "spec-derived" by
//! its author, so the tests of this crate and of bilbo-natnet build their packets byte by byte
//! from the layout of the NatNet SDK (not with the crate's encoder) and check that the crate
//! reads them; a random-bytes property test checks that nothing panics.
//!
//! # What this adds to the decoder
//!
//! [`NatNetStream::accept`] is the whole per-datagram policy of the live source, pure (the
//! receive time is a parameter):
//!
//! 1. **Access control**: only datagrams whose source IP is the configured server are looked
//!    at; everything else is [`DatagramRejection::ForeignSender`]. The port is not compared: a
//!    multicast stream comes from the server's ephemeral data socket. (Hygiene, not
//!    authentication: NatNet has none, and a sender on the LAN can forge its source address.)
//! 2. **Decoding** with [`crate::decode_frame`]: NatNet 4.0 frames with or without the
//!    8-byte precision timestamp (the length decides, `docs/natnet.md`), everything else with
//!    [`natnet::ParsePolicy::Compatible`], so an extension a newer Motive appends inside a
//!    sized section does not drop every frame; the declared payload size of the header is
//!    ignored (the crate treats it as telemetry: all datagram bytes are the payload). Messages
//!    other than frame-of-data (MODELDEF, message strings, replies on the unicast command
//!    socket) are [`Datagram::Other`], not errors.
//! 3. **Markers**: every entry of the frame's labeled-marker list — labeled and unlabeled
//!    (params bit `0x10`), as the authors' ROS driver did — or only one kind
//!    ([`MarkerSelection`]). Entries flagged occluded (params bit `0x01`) are skipped and
//!    counted: their position is Motive's guess, not a measurement. The legacy "other markers"
//!    list is not used (NatNet 3+ reports unlabeled markers in the labeled list; using both
//!    would count them twice).
//! 4. **Frame checks** ([`crate::check_points`]): NaN/infinite, absurd (e.g. Motive streaming
//!    in millimetres) or too many markers reject the frame with the reason.
//! 5. **Frame numbers**: NatNet's wrapping `i32` counter becomes a strictly increasing `u64`.
//!    A repeated or slightly older frame (UDP reordering) is rejected as out of order; a
//!    backward jump of more than [`NatNetStreamConfig::restart_gap_frames`] is a restart of
//!    the server's counter (Motive switched between live and edit, a take looped) and is
//!    counted, and the published numbers simply continue, so perception's order check never
//!    locks out a restarted server.
//! 6. **Time stamp**: the CLOCK_MONOTONIC receive time minus the latency the server itself
//!    reports (transmit − camera mid-exposure, in its high-resolution clock ticks), so `t_ns`
//!    is close to when the cameras saw the markers; kept strictly increasing.

use std::net::{IpAddr, SocketAddr};

use natnet::{FrameOfData, MessageHeader, NAT_FRAMEOFDATA, Version};

use crate::frame_check::{FrameDefect, FrameLimits, check_points};
use crate::natnet_frame::{FrameSuffix, decode_frame};

/// Labeled-marker `params` bit: the marker is occluded this frame (NatNet SDK `NatNetTypes.h`).
pub const MARKER_OCCLUDED: u16 = 0x01;
/// Labeled-marker `params` bit: the marker is unlabeled (the bit the BILBO ROS driver tests).
pub const MARKER_UNLABELED: u16 = 0x10;
/// A server-reported latency above this is not believed (clock fields garbage or unset).
const MAX_BELIEVED_LATENCY_NS: u64 = 1_000_000_000;

/// Which entries of the labeled-marker list make up the cloud.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum MarkerSelection {
    /// Labeled and unlabeled markers (what BILBO's pipeline consumed).
    #[default]
    All,
    /// Only markers Motive assigned to a marker set or asset.
    Labeled,
    /// Only unlabeled markers (params bit 0x10).
    Unlabeled,
}

/// How the stream is read.
#[derive(Debug, Clone, PartialEq)]
pub struct NatNetStreamConfig {
    /// The only source IP whose datagrams are accepted.
    pub server: IpAddr,
    /// The bitstream version the server streams (from its SERVERINFO reply).
    pub version: Version,
    /// Ticks per second of the server's high-resolution clock (SERVERINFO); 0 = unknown, then
    /// no latency correction is applied.
    pub high_res_clock_frequency: u64,
    /// Which markers form the cloud.
    pub markers: MarkerSelection,
    /// Count and coordinate limits of a published frame.
    pub limits: FrameLimits,
    /// A backward frame-number jump larger than this is a server restart, not reordering.
    pub restart_gap_frames: u32,
}

/// [`NatNetStreamConfig::restart_gap_frames`] default: 1 s at 120 Hz. UDP on a LAN reorders
/// by a frame or two; a counter going back further than this was reset.
pub const DEFAULT_RESTART_GAP_FRAMES: u32 = 120;

/// Why a stream cannot be set up.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum NatNetStreamError {
    /// The server streams a bitstream version the decoder has no layout for.
    #[error("NatNet bitstream {version} is not supported (supported: 3.0, 3.1, 4.0, 4.1): {error}")]
    UnsupportedVersion {
        /// The server's version.
        version: Version,
        /// The decoder's refusal.
        error: natnet::Error,
    },
}

/// One accepted frame.
#[derive(Debug, Clone, PartialEq)]
pub struct StreamFrame {
    /// Strictly increasing frame number (NatNet's counter, unwrapped; continued after a restart).
    pub frame_number: u64,
    /// The frame number as the server sent it.
    pub natnet_frame_number: i32,
    /// CLOCK_MONOTONIC capture time estimate (ns): receive time − server latency.
    pub t_ns: u64,
    /// The selected, visible markers (m, server frame, f32 widened to f64).
    pub points: Vec<[f64; 3]>,
    /// Labeled-marker entries skipped because they were flagged occluded.
    pub occluded_skipped: usize,
    /// The latency the server reported for this frame (ns), if it was believable.
    pub server_latency_ns: Option<u64>,
}

/// What a datagram from the server was.
#[derive(Debug, Clone, PartialEq)]
pub enum Datagram {
    /// A frame of data, checked and accepted.
    Frame(StreamFrame),
    /// Another NatNet message (ignored; not an error).
    Other {
        /// Its message id.
        message_id: u16,
    },
}

/// Why a datagram was dropped.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DatagramRejection {
    /// It did not come from the configured server.
    #[error("datagram from {from}, not from the server {server}: dropped")]
    ForeignSender {
        /// Its source.
        from: SocketAddr,
        /// The configured server.
        server: IpAddr,
    },
    /// It is not a decodable NatNet message of the server's version.
    #[error("undecodable {len}-byte datagram (NatNet {version}): {error}")]
    Undecodable {
        /// Datagram length.
        len: usize,
        /// The version it was decoded as.
        version: Version,
        /// The decoder's error (names the offset and field).
        error: natnet::Error,
    },
    /// A decoded frame whose markers cannot be published.
    #[error("NatNet frame {natnet_frame_number}: {defect}")]
    Defect {
        /// The frame.
        natnet_frame_number: i32,
        /// What is wrong.
        defect: FrameDefect,
    },
    /// A frame number not after the last accepted one (duplicate or reordered datagram).
    #[error("NatNet frame {natnet_frame_number} arrived after frame {last_natnet_frame_number}")]
    OutOfOrder {
        /// The frame.
        natnet_frame_number: i32,
        /// The last accepted frame.
        last_natnet_frame_number: i32,
    },
}

/// Datagrams seen, per outcome.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct StreamCounts {
    /// Frames accepted.
    pub frames: u64,
    /// Other NatNet messages from the server.
    pub other_messages: u64,
    /// [`DatagramRejection::ForeignSender`].
    pub foreign: u64,
    /// [`DatagramRejection::Undecodable`].
    pub undecodable: u64,
    /// [`FrameDefect::TooManyMarkers`].
    pub too_many_markers: u64,
    /// [`FrameDefect::NonFinite`].
    pub non_finite: u64,
    /// [`FrameDefect::AbsurdCoordinate`].
    pub absurd_coordinate: u64,
    /// [`DatagramRejection::OutOfOrder`].
    pub out_of_order: u64,
    /// Server counter restarts (accepted frames that began a new count).
    pub restarts: u64,
    /// Occluded marker entries skipped in accepted frames.
    pub occluded_skipped: u64,
    /// Accepted NatNet 4.0 frames that carried the 8-byte precision timestamp
    /// ([`FrameSuffix::PrecisionIn4_0`]).
    pub precision_in_4_0: u64,
}

impl StreamCounts {
    /// Datagrams dropped for any reason.
    pub fn rejected(&self) -> u64 {
        self.foreign
            + self.undecodable
            + self.too_many_markers
            + self.non_finite
            + self.absurd_coordinate
            + self.out_of_order
    }
}

#[derive(Debug, Clone, Copy)]
struct LastFrame {
    natnet: i32,
    published: u64,
    t_ns: u64,
}

/// The live stream's state: configuration, the last accepted frame, the counts.
#[derive(Debug, Clone)]
pub struct NatNetStream {
    config: NatNetStreamConfig,
    last: Option<LastFrame>,
    counts: StreamCounts,
}

impl NatNetStream {
    /// A stream for `config`; fails if the decoder has no layout for its version.
    pub fn new(config: NatNetStreamConfig) -> Result<Self, NatNetStreamError> {
        config
            .version
            .validate()
            .map_err(|error| NatNetStreamError::UnsupportedVersion {
                version: config.version,
                error,
            })?;
        Ok(NatNetStream {
            config,
            last: None,
            counts: StreamCounts::default(),
        })
    }

    /// Takes the server's SERVERINFO after a reconnect (the server may have restarted, with
    /// another version or clock). The frame numbering and the counts carry on, so the
    /// published frame numbers and time stamps stay increasing across reconnects.
    pub fn reconnected(
        &mut self,
        version: Version,
        high_res_clock_frequency: u64,
    ) -> Result<(), NatNetStreamError> {
        version
            .validate()
            .map_err(|error| NatNetStreamError::UnsupportedVersion { version, error })?;
        self.config.version = version;
        self.config.high_res_clock_frequency = high_res_clock_frequency;
        Ok(())
    }

    /// The configuration.
    pub fn config(&self) -> &NatNetStreamConfig {
        &self.config
    }

    /// The counts so far.
    pub fn counts(&self) -> &StreamCounts {
        &self.counts
    }

    /// Handles one datagram received from `from` at `recv_ns` (CLOCK_MONOTONIC); every
    /// outcome is counted.
    pub fn accept(
        &mut self,
        datagram: &[u8],
        from: SocketAddr,
        recv_ns: u64,
    ) -> Result<Datagram, DatagramRejection> {
        let result = self.try_accept(datagram, from, recv_ns);
        let c = &mut self.counts;
        match &result {
            Ok(Datagram::Frame(f)) => {
                c.frames += 1;
                c.occluded_skipped += f.occluded_skipped as u64;
            }
            Ok(Datagram::Other { .. }) => c.other_messages += 1,
            Err(DatagramRejection::ForeignSender { .. }) => c.foreign += 1,
            Err(DatagramRejection::Undecodable { .. }) => c.undecodable += 1,
            Err(DatagramRejection::OutOfOrder { .. }) => c.out_of_order += 1,
            Err(DatagramRejection::Defect { defect, .. }) => match defect {
                FrameDefect::TooManyMarkers { .. } => c.too_many_markers += 1,
                FrameDefect::NonFinite { .. } => c.non_finite += 1,
                FrameDefect::AbsurdCoordinate { .. } => c.absurd_coordinate += 1,
            },
        }
        result
    }

    fn try_accept(
        &mut self,
        datagram: &[u8],
        from: SocketAddr,
        recv_ns: u64,
    ) -> Result<Datagram, DatagramRejection> {
        if from.ip() != self.config.server {
            return Err(DatagramRejection::ForeignSender {
                from,
                server: self.config.server,
            });
        }
        let undecodable = |error| DatagramRejection::Undecodable {
            len: datagram.len(),
            version: self.config.version,
            error,
        };
        let header = MessageHeader::parse(datagram).map_err(undecodable)?;
        if header.message_id != NAT_FRAMEOFDATA {
            return Ok(Datagram::Other {
                message_id: header.message_id,
            });
        }
        let decoded = decode_frame(datagram, self.config.version).map_err(undecodable)?;
        let frame = decoded.frame;
        let natnet_frame_number = frame.frame_number;

        let mut points = Vec::with_capacity(frame.labeled_markers.len());
        let mut occluded_skipped = 0;
        for m in &frame.labeled_markers {
            if m.params & MARKER_OCCLUDED != 0 {
                occluded_skipped += 1;
                continue;
            }
            let unlabeled = m.params & MARKER_UNLABELED != 0;
            let wanted = match self.config.markers {
                MarkerSelection::All => true,
                MarkerSelection::Labeled => !unlabeled,
                MarkerSelection::Unlabeled => unlabeled,
            };
            if wanted {
                points.push(m.position.map(f64::from));
            }
        }
        check_points(&points, &self.config.limits).map_err(|defect| DatagramRejection::Defect {
            natnet_frame_number,
            defect,
        })?;

        let (frame_number, restarted) = self.next_frame_number(natnet_frame_number)?;
        let server_latency_ns = self.server_latency_ns(&frame);
        let mut t_ns = recv_ns.saturating_sub(server_latency_ns.unwrap_or(0));
        if let Some(last) = self.last
            && t_ns <= last.t_ns
        {
            t_ns = last.t_ns + 1;
        }
        if restarted {
            self.counts.restarts += 1;
        }
        if decoded.suffix == FrameSuffix::PrecisionIn4_0 {
            self.counts.precision_in_4_0 += 1;
        }
        self.last = Some(LastFrame {
            natnet: natnet_frame_number,
            published: frame_number,
            t_ns,
        });
        Ok(Datagram::Frame(StreamFrame {
            frame_number,
            natnet_frame_number,
            t_ns,
            points,
            occluded_skipped,
            server_latency_ns,
        }))
    }

    /// The published number of a frame with NatNet number `natnet`, and whether it starts a
    /// new count (see the module docs, step 5).
    fn next_frame_number(&self, natnet: i32) -> Result<(u64, bool), DatagramRejection> {
        let Some(last) = self.last else {
            return Ok((u64::from(natnet as u32), false));
        };
        // Signed distance on the wrapping 32-bit counter.
        let step = (natnet as u32).wrapping_sub(last.natnet as u32) as i32;
        if step > 0 {
            Ok((last.published + step as u64, false))
        } else if step.unsigned_abs() <= self.config.restart_gap_frames {
            Err(DatagramRejection::OutOfOrder {
                natnet_frame_number: natnet,
                last_natnet_frame_number: last.natnet,
            })
        } else {
            Ok((last.published + 1, true))
        }
    }

    /// Transmit − camera mid-exposure in ns, if the clock is known and the value believable.
    fn server_latency_ns(&self, frame: &FrameOfData) -> Option<u64> {
        let freq = self.config.high_res_clock_frequency;
        let ticks = frame
            .timing
            .transmit
            .checked_sub(frame.timing.camera_mid_exposure)?;
        if freq == 0 || frame.timing.camera_mid_exposure == 0 {
            return None;
        }
        let ns = u128::from(ticks) * 1_000_000_000 / u128::from(freq);
        u64::try_from(ns)
            .ok()
            .filter(|&ns| ns < MAX_BELIEVED_LATENCY_NS)
    }
}
