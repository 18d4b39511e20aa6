//! Motion-capture input for bilbo: the human demonstration (rigid bodies `left_hand`,
//! `right_hand`) and marker clouds (the bag), read from OptiTrack Motive CSV exports and C3D
//! files, written to C3D, and the live Motive stream (NatNet datagrams → checked marker frames).
//!
//! * [`read_motive_csv`]: rigid bodies from a Motive CSV export (format 1.2x, quaternions), any
//!   names, any header layout Motive writes, metres/cm/mm, missing frames by the [`GapRule`].
//! * [`read_motive_marker_csv`]: marker columns of a Motive CSV export.
//! * [`read_c3d_markers`], [`write_c3d_markers`], [`read_c3d_rigid_bodies`],
//!   [`write_c3d_rigid_bodies`]: C3D through `c3dio` (rigid bodies as axis points, see [`c3d`]).
//! * [`NatNetStream`]: one NatNet datagram → a checked marker frame (access control, decoding
//!   with the `natnet` crate through [`decode_frame`], which settles the NatNet 4.0 frame
//!   suffix, labeled/unlabeled/occluded markers, frame checks, frame-number unwrapping, capture
//!   time stamp); [`natnet_synthetic`] writes datagrams from the SDK layout for synthetic
//!   servers.
//! * [`NatNetSession`]: when a live source connects, sends keep-alives and gives up on a
//!   silent server.
//! * [`check_points`]: the checks every published frame passes (count, finite, plausible).
//!
//! Every file error is a [`MocapError`] naming the file, the place (line and column, or frame and
//! point) and the reason. Pure library: no threads, no clocks, no IPC.

pub mod c3d;
mod error;
mod frame_check;
mod gaps;
mod motive_csv;
mod motive_table;
mod natnet_frame;
mod natnet_session;
mod natnet_stream;
pub mod natnet_synthetic;
mod options;
mod recording;

pub use c3d::{
    AXIS_POINT_ARM_M, AXIS_POINT_SUFFIXES, read_c3d_markers, read_c3d_rigid_bodies,
    write_c3d_markers, write_c3d_rigid_bodies,
};
pub use error::{ErrorKind, Location, MocapError};
pub use frame_check::{FrameDefect, FrameLimits, check_points};
pub use gaps::{DEFAULT_MAX_GAP_FRAMES, EdgeRule, GapRule};
pub use motive_csv::{read_motive_csv, read_motive_marker_csv};
pub use natnet_frame::{DecodedFrame, FrameSuffix, decode_frame};
pub use natnet_session::{NatNetSession, SessionAction, SessionCounts, SessionTiming};
pub use natnet_stream::{
    DEFAULT_RESTART_GAP_FRAMES, Datagram, DatagramRejection, MARKER_OCCLUDED, MARKER_UNLABELED,
    MarkerSelection, NatNetStream, NatNetStreamConfig, NatNetStreamError, StreamCounts,
    StreamFrame,
};
pub use options::{
    DEFAULT_MAX_ABS_POSITION_M, DEFAULT_QUATERNION_NORM_TOLERANCE, MarkerOptions, RigidBodyOptions,
};
pub use recording::{
    FilledGap, LengthUnit, MarkerFrame, MarkerRecording, Pose, Provenance, RigidBodyRecording,
    RigidBodyTrack,
};
