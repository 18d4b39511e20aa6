//! Motion-capture recordings for bilbo: the human demonstration (rigid bodies `left_hand`,
//! `right_hand`) and marker clouds (the bag), read from OptiTrack Motive CSV exports and C3D
//! files, written to C3D.
//!
//! * [`read_motive_csv`]: rigid bodies from a Motive CSV export (format 1.2x, quaternions), any
//!   names, any header layout Motive writes, metres/cm/mm, missing frames by the [`GapRule`].
//! * [`read_motive_marker_csv`]: marker columns of a Motive CSV export.
//! * [`read_c3d_markers`], [`write_c3d_markers`], [`read_c3d_rigid_bodies`],
//!   [`write_c3d_rigid_bodies`]: C3D through `c3dio` (rigid bodies as axis points, see [`c3d`]).
//!
//! Every error is a [`MocapError`] naming the file, the place (line and column, or frame and
//! point) and the reason. Pure library: no threads, no clocks, no IPC.

pub mod c3d;
mod error;
mod gaps;
mod motive_csv;
mod motive_table;
mod options;
mod recording;

pub use c3d::{
    AXIS_POINT_ARM_M, AXIS_POINT_SUFFIXES, read_c3d_markers, read_c3d_rigid_bodies,
    write_c3d_markers, write_c3d_rigid_bodies,
};
pub use error::{ErrorKind, Location, MocapError};
pub use gaps::{DEFAULT_MAX_GAP_FRAMES, EdgeRule, GapRule};
pub use motive_csv::{read_motive_csv, read_motive_marker_csv};
pub use options::{
    DEFAULT_MAX_ABS_POSITION_M, DEFAULT_QUATERNION_NORM_TOLERANCE, MarkerOptions, RigidBodyOptions,
};
pub use recording::{
    FilledGap, LengthUnit, MarkerFrame, MarkerRecording, Pose, Provenance, RigidBodyRecording,
    RigidBodyTrack,
};
