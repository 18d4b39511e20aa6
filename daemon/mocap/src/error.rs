//! The one error type of the crate: every failure names the file, where in it (line and column
//! for CSV, frame and point label for C3D) and why, so an operator can open the file and see the
//! problem without reading code.

use std::fmt;
use std::path::PathBuf;

/// Where in a file a problem is. Lines and columns are 1-based, as a text editor or a
/// spreadsheet shows them (column 1 is Motive's `Frame` column).
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Location {
    /// The file as a whole (cannot be opened, is empty, ...).
    File,
    /// A whole line of a CSV file.
    Line { line: u64 },
    /// One cell of a CSV file.
    Cell { line: u64, column: usize },
    /// One frame of a C3D file (0-based index into the frames), optionally one point label.
    Frame { index: usize, label: Option<String> },
}

impl fmt::Display for Location {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Location::File => write!(f, "whole file"),
            Location::Line { line } => write!(f, "line {line}"),
            Location::Cell { line, column } => write!(f, "line {line}, column {column}"),
            Location::Frame {
                index,
                label: Some(label),
            } => write!(f, "frame index {index}, point {label:?}"),
            Location::Frame { index, label: None } => write!(f, "frame index {index}"),
        }
    }
}

/// What is wrong. Each variant carries the values needed to fix the file.
#[derive(Debug, thiserror::Error)]
pub enum ErrorKind {
    #[error("cannot read the file: {0}")]
    Io(#[source] std::io::Error),
    #[error(
        "not a Motive CSV export: the first line must start with \"Format Version\", found {found:?}"
    )]
    NotMotiveCsv { found: String },
    #[error("the header line has no {key:?} entry (export with 'Header information' enabled)")]
    MissingHeaderKey { key: &'static str },
    #[error("header entry {key:?} has the unusable value {value:?}: {why}")]
    BadHeaderValue {
        key: &'static str,
        value: String,
        why: &'static str,
    },
    #[error("length unit {unit:?} is not supported (metres, centimetres or millimetres)")]
    UnsupportedLengthUnit { unit: String },
    #[error(
        "rotation type {rotation_type:?} is not supported: export rigid bodies with Rotation Type = Quaternion"
    )]
    UnsupportedRotationType { rotation_type: String },
    #[error("the {row} header row was not found before the data")]
    MissingHeaderRow { row: &'static str },
    #[error("rigid body {name:?} is not in the file (rigid bodies found: {available:?})")]
    MissingBody {
        name: String,
        available: Vec<String>,
    },
    #[error("rigid body {name:?} appears more than once in the header")]
    DuplicateBody { name: String },
    #[error("rigid body {body:?} has no {component} column")]
    MissingComponent {
        body: String,
        component: &'static str,
    },
    #[error("malformed CSV: {0}")]
    Csv(String),
    #[error("the row has {cells} cells but the header has {expected} columns (truncated row?)")]
    TruncatedRow { cells: usize, expected: usize },
    #[error("the row has {cells} cells but the header has only {expected} columns")]
    ExtraCells { cells: usize, expected: usize },
    #[error("{cell:?} is not a number")]
    NotANumber { cell: String },
    #[error("{cell:?} is not a finite number")]
    NonFinite { cell: String },
    #[error("rigid body {body:?} has some but not all of its 7 values in this frame")]
    PartialSample { body: String },
    #[error("marker {label:?} has some but not all of its 3 coordinates in this frame")]
    PartialMarker { label: String },
    #[error("quaternion norm {norm} is not 1 (expected within {tolerance}): not a rotation")]
    NotUnitQuaternion { norm: f64, tolerance: f64 },
    #[error(
        "position {value_m} m is beyond the plausible capture volume (|x| <= {limit_m} m): wrong length units?"
    )]
    ImplausiblePosition { value_m: f64, limit_m: f64 },
    #[error("frame number {found} follows {previous}: frames must be consecutive")]
    FrameNumberNotConsecutive { previous: u64, found: u64 },
    #[error("time {time_s} s disagrees with frame rate {rate_hz} Hz (expected {expected_s} s)")]
    TimeMismatch {
        time_s: f64,
        expected_s: f64,
        rate_hz: f64,
    },
    #[error(
        "rigid body {body:?} is missing for {frames} consecutive frames, more than the {max_frames} the gap rule interpolates"
    )]
    GapTooLong {
        body: String,
        frames: usize,
        max_frames: usize,
    },
    #[error(
        "rigid body {body:?} is missing in the first/last {frames} frames and the gap rule rejects missing ends"
    )]
    MissingAtEdge { body: String, frames: usize },
    #[error("rigid body {body:?} is never tracked in the file")]
    NeverTracked { body: String },
    #[error("only {found} usable frames, at least {needed} needed")]
    TooFewFrames { found: usize, needed: usize },
    #[error("c3dio could not parse the file: {0}")]
    C3dParse(String),
    #[error("c3dio panicked while parsing the file (malformed C3D)")]
    C3dPanicked,
    #[error("c3dio could not write the file: {0}")]
    C3dWrite(String),
    #[error("point {label:?} is not in the C3D file (points found: {available:?})")]
    MissingPoint {
        label: String,
        available: Vec<String>,
    },
    #[error(
        "the axis points of rigid body {body:?} do not form an orthogonal triad of equal arms ({why})"
    )]
    NotAnAxisTriad { body: String, why: String },
    #[error("the recording cannot be written: {reason}")]
    InvalidRecording { reason: String },
}

/// A failure reading or writing a recording: file, place and reason.
#[derive(Debug, thiserror::Error)]
#[error("{}: {location}: {kind}", path.display())]
pub struct MocapError {
    pub path: PathBuf,
    pub location: Location,
    /// Not marked `#[source]`: the message already contains it, and a chain printer would repeat it.
    pub kind: ErrorKind,
}

impl MocapError {
    pub(crate) fn new(path: impl Into<PathBuf>, location: Location, kind: ErrorKind) -> Self {
        MocapError {
            path: path.into(),
            location,
            kind,
        }
    }

    pub(crate) fn cell(
        path: impl Into<PathBuf>,
        line: u64,
        column: usize,
        kind: ErrorKind,
    ) -> Self {
        MocapError::new(path, Location::Cell { line, column }, kind)
    }
}
